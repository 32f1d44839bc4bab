find_package(benchmark REQUIRED)

foreach(bench bench_kernels bench_bonds bench_fluid)
  add_executable(${bench} ${bench}.cpp)
  target_link_libraries(${bench} PRIVATE breccia::breccia benchmark::benchmark)
  target_include_directories(${bench} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
  breccia_set_warnings(${bench})
endforeach()

if(BRECCIA_BUILD_TESTS)
  # Smoke run: every benchmark runs once, briefly (the figures come from full runs, see README).
  add_test(NAME "bench: kernels run" COMMAND bench_kernels --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: kernels run" PROPERTIES LABELS bench)
  add_test(NAME "bench: bonds run" COMMAND bench_bonds --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: bonds run" PROPERTIES LABELS bench)
  add_test(NAME "bench: fluid run" COMMAND bench_fluid --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: fluid run" PROPERTIES LABELS bench)
endif()
