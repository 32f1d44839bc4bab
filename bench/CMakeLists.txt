find_package(benchmark REQUIRED)

foreach(bench bench_kernels bench_bonds bench_fluid)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE breccia::breccia benchmark::benchmark)
  target_include_directories(${bench} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  breccia_set_warnings(${bench})
endforeach()

# The unbonded slab written as a LIGGGHTS case (scripts/compare-liggghts times the two codes on it).
add_executable(liggghts_slab liggghts_slab.cpp)
target_link_libraries(liggghts_slab PRIVATE breccia::breccia)
target_include_directories(liggghts_slab PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
breccia_set_warnings(liggghts_slab)

if(BRECCIA_BUILD_TESTS)
  # Smoke run: every benchmark runs once, briefly (the figures come from full runs, see docs/performance.md).
  add_test(NAME "bench: kernels run" COMMAND bench_kernels --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: kernels run" PROPERTIES LABELS bench)
  add_test(NAME "bench: bonds run" COMMAND bench_bonds --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: bonds run" PROPERTIES LABELS bench)
  add_test(NAME "bench: fluid run" COMMAND bench_fluid --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: fluid run" PROPERTIES LABELS bench)
  add_test(NAME "bench: LIGGGHTS case of the slab"
           COMMAND ${CMAKE_COMMAND} -DEXPORTER=$<TARGET_FILE:liggghts_slab> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/liggghts_check
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_liggghts_slab.cmake)
  set_tests_properties("bench: LIGGGHTS case of the slab" PROPERTIES LABELS bench)
endif()
