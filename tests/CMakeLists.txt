find_package(doctest REQUIRED)
include(doctest)

add_library(breccia_test_main OBJECT main.cpp)
target_link_libraries(breccia_test_main PUBLIC doctest::doctest)
breccia_set_warnings(breccia_test_main)

# breccia_add_test(<name> [SLOW] [SLOW_CASES <regex>]): one executable per file; each TEST_CASE becomes
# its own ctest test. SLOW tests carry the label "slow" (the sanitizer preset skips them); SLOW_CASES gives
# that label to the cases whose names match, the long runs of a file whose other cases are quick.
# A ctest test whose doctest filter selects no test case fails (FAIL_REGULAR_EXPRESSION): a TEST_CASE name
# with a ';' is split by CMake into two names that match nothing, and such a test passed without running.
# Optimised builds compile the tests at -O2: 40 % less compile time than -O3, the same numbers (the laws'
# results do not depend on the optimisation: no fused multiply-adds on any path).
option(BRECCIA_BUILD_SLOW_TESTS "Build the test files labelled slow (the sanitizer preset does not run them)" ON)
function(breccia_add_test name)
  cmake_parse_arguments(ARG "SLOW" "SLOW_CASES" "" ${ARGN})
  if(ARG_SLOW AND NOT BRECCIA_BUILD_SLOW_TESTS)
    return()
  endif()
  add_executable(${name} ${name}.cpp $<TARGET_OBJECTS:breccia_test_main>)
  target_link_libraries(${name} PRIVATE breccia::breccia doctest::doctest)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/support)
  target_compile_options(${name} PRIVATE $<$<CONFIG:Release>:-O2>)
  breccia_set_warnings(${name})
  set(labels unit)
  if(ARG_SLOW)
    set(labels slow)
  endif()
  doctest_discover_tests(${name} TEST_PREFIX "${name}: "
    PROPERTIES LABELS "${labels}" FAIL_REGULAR_EXPRESSION "test cases: +0 [|]"
    WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  if(ARG_SLOW_CASES)
    # Runs in ctest after the discovered tests' own file, which lists them in ${name}_TESTS.
    set(include_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_slow_cases.cmake")
    file(WRITE "${include_file}" "foreach(test IN LISTS ${name}_TESTS)
  if(test MATCHES [=[${ARG_SLOW_CASES}]=])
    set_tests_properties(\"\${test}\" PROPERTIES LABELS slow)
  endif()
endforeach()
")
    set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${include_file}")
  endif()
endfunction()

breccia_add_test(test_hertz_mindlin)
breccia_add_test(test_collisions)
breccia_add_test(test_rolling)
breccia_add_test(test_walls)
breccia_add_test(test_neighbor_list)
breccia_add_test(test_gas)
breccia_add_test(test_pile SLOW)
breccia_add_test(test_storage_order)
breccia_add_test(test_bad_input)
breccia_add_test(test_integrators)
breccia_add_test(test_policies)
breccia_add_test(test_output)
breccia_add_test(test_checkpoint)
# The example programs' input files (the headers of examples/common, nlohmann-json), also where the
# examples themselves are not built.
find_package(nlohmann_json 3 REQUIRED)  # Debian: nlohmann-json3-dev
breccia_add_test(test_input)
target_include_directories(test_input PRIVATE ${PROJECT_SOURCE_DIR}/examples)
target_link_libraries(test_input PRIVATE nlohmann_json::nlohmann_json)
target_compile_definitions(test_input PRIVATE BRECCIA_EXAMPLE_INPUTS="${PROJECT_SOURCE_DIR}/examples/inputs")
breccia_add_test(test_bond_kernel)
breccia_add_test(test_bond_motion)
breccia_add_test(test_bond_chain)
breccia_add_test(test_bond_failure)
breccia_add_test(test_bond_energy)
breccia_add_test(test_bond_conservation SLOW_CASES "for 1000 turns|on one thread and on two")
breccia_add_test(test_timestep)
breccia_add_test(test_fluid)
breccia_add_test(test_borehole)
breccia_add_test(test_rock_flow SLOW)
breccia_add_test(test_parallel)
breccia_add_test(test_packing)
breccia_add_test(test_calibration)
breccia_add_test(test_fractures)
breccia_add_test(test_lab SLOW)

# Checks of the build itself, label "build": every public header compiles on its own, and the installed
# package works. The sanitizer preset leaves them out (BRECCIA_CHECK_BUILD OFF): they test the compiler's
# view of the headers, not the code's behaviour.
option(BRECCIA_CHECK_BUILD "Check that each public header compiles alone and that the package installs" ON)
if(BRECCIA_CHECK_BUILD)
  # Every public header compiles on its own (and twice in one unit: include guards), without optimisation:
  # the check is the compiler's front end, and code generation at -O3 would double its time.
  file(GLOB_RECURSE breccia_public_headers RELATIVE "${PROJECT_SOURCE_DIR}/include" CONFIGURE_DEPENDS
    "${PROJECT_SOURCE_DIR}/include/breccia/*.hpp")
  set(header_check_sources "")
  foreach(header IN LISTS breccia_public_headers)
    string(MAKE_C_IDENTIFIER "${header}" header_id)
    set(source "${CMAKE_CURRENT_BINARY_DIR}/header_check/${header_id}.cpp")
    file(CONFIGURE OUTPUT "${source}" CONTENT "#include <${header}>\n#include <${header}>\n")
    list(APPEND header_check_sources "${source}")
  endforeach()
  add_library(breccia_header_check OBJECT ${header_check_sources})
  target_link_libraries(breccia_header_check PRIVATE breccia::breccia)
  breccia_set_warnings(breccia_header_check)
  target_compile_options(breccia_header_check PRIVATE -O0)
  list(LENGTH breccia_public_headers breccia_public_header_count)
  add_test(NAME "headers: each of ${breccia_public_header_count} public headers compiles alone"
    COMMAND ${CMAKE_COMMAND} --build ${PROJECT_BINARY_DIR} --target breccia_header_check)
  # Both this and the package test below use the build tree itself (one builds in it, one installs from
  # it), so ctest -j2 never runs them at once (seen once: the package test failed beside it).
  set_tests_properties("headers: each of ${breccia_public_header_count} public headers compiles alone"
    PROPERTIES LABELS build RESOURCE_LOCK breccia_build_tree)

  # The installed package works with find_package, and add_subdirectory works without switches.
  add_test(NAME "package: find_package after install, and add_subdirectory"
    COMMAND ${CMAKE_COMMAND}
      -DBRECCIA_SOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DBRECCIA_BINARY_DIR=${PROJECT_BINARY_DIR}
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/package_test
      -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/package/run_package_test.cmake)
  set_tests_properties("package: find_package after install, and add_subdirectory" PROPERTIES LABELS build
    RESOURCE_LOCK breccia_build_tree)
endif()
