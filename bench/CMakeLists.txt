find_package(benchmark REQUIRED)

add_executable(bench_kernels bench_kernels.cpp)
target_link_libraries(bench_kernels PRIVATE breccia::breccia benchmark::benchmark)
target_include_directories(bench_kernels PRIVATE ${PROJECT_SOURCE_DIR}/tests/support)
breccia_set_warnings(bench_kernels)

if(BRECCIA_BUILD_TESTS)
  # Smoke run: every benchmark runs once, briefly (the figures come from full runs, see README).
  add_test(NAME "bench: kernels run" COMMAND bench_kernels --benchmark_min_time=0.01 --benchmark_filter=/2000$)
  set_tests_properties("bench: kernels run" PROPERTIES LABELS bench)
endif()
