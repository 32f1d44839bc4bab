# libFuzzer targets (Clang only): ./scripts/run-fuzzers builds them in build-fuzz and runs each.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BRECCIA_BUILD_FUZZERS needs Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()

function(breccia_add_fuzzer name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE breccia::breccia ${ARGN})
  # -fsanitize=fuzzer links libFuzzer's main; address and undefined make a memory error a finding.
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -g)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  # libstdc++'s <experimental/simd> is for GCC: the fuzzers use one double per lane.
  target_compile_definitions(${name} PRIVATE BRECCIA_NO_SIMD)
  breccia_set_warnings(${name})
endfunction()

breccia_add_fuzzer(fuzz_checkpoint)
find_package(nlohmann_json 3 REQUIRED)  # Debian: nlohmann-json3-dev
breccia_add_fuzzer(fuzz_input nlohmann_json::nlohmann_json)
target_include_directories(fuzz_input PRIVATE ${PROJECT_SOURCE_DIR}/examples)
