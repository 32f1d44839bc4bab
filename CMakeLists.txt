cmake_minimum_required(VERSION 3.21)

# The version lives in one place: include/breccia/version.hpp.
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/include/breccia/version.hpp" breccia_version_header)
foreach(part MAJOR MINOR PATCH)
  string(REGEX MATCH "#define BRECCIA_VERSION_${part} ([0-9]+)" _ "${breccia_version_header}")
  set(breccia_version_${part} "${CMAKE_MATCH_1}")
endforeach()

project(breccia
  VERSION ${breccia_version_MAJOR}.${breccia_version_MINOR}.${breccia_version_PATCH}
  DESCRIPTION "Header-only bonded-particle mechanics (EBPM, Hertz-Mindlin, CFD-DEM coupling)"
  LANGUAGES CXX)

option(BRECCIA_BUILD_TESTS "Build the breccia test suite" ${PROJECT_IS_TOP_LEVEL})
option(BRECCIA_BUILD_EXAMPLES "Build the breccia example programs" ${PROJECT_IS_TOP_LEVEL})
option(BRECCIA_BUILD_BENCHMARKS "Build the breccia microbenchmarks" ${PROJECT_IS_TOP_LEVEL})
option(BRECCIA_INSTALL "Generate the install target" ${PROJECT_IS_TOP_LEVEL})
option(BRECCIA_OPENMP "Run breccia's loops on OpenMP threads when OpenMP is found" ON)
option(BRECCIA_NATIVE "Compile breccia's own tests, examples and benchmarks for this machine's processor (-march=native)" OFF)
option(BRECCIA_BUILD_FUZZERS "Build the libFuzzer targets (needs Clang; scripts/run-fuzzers)" OFF)

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

add_library(breccia INTERFACE)
add_library(breccia::breccia ALIAS breccia)
target_compile_features(breccia INTERFACE cxx_std_20)
target_include_directories(breccia INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(breccia INTERFACE Eigen3::Eigen)
set(BRECCIA_WITH_OPENMP OFF)
if(BRECCIA_OPENMP)
  find_package(OpenMP COMPONENTS CXX)
  if(OpenMP_CXX_FOUND)
    target_link_libraries(breccia INTERFACE OpenMP::OpenMP_CXX)
    set(BRECCIA_WITH_OPENMP ON)
  endif()
endif()

if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(BRECCIA_BUILD_TESTS OR BRECCIA_BUILD_EXAMPLES OR BRECCIA_BUILD_BENCHMARKS OR BRECCIA_BUILD_FUZZERS)
  include(cmake/BrecciaWarnings.cmake)
endif()

if(BRECCIA_INSTALL)
  include(cmake/BrecciaInstall.cmake)
endif()

if(BRECCIA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BRECCIA_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
if(BRECCIA_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(BRECCIA_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
