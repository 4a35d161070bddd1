cmake_minimum_required(VERSION 3.25)
project(tbe VERSION 0.1.0 DESCRIPTION "Tactile belief-space exploration engine" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TBE_BUILD_TESTS "Build the doctest suites" ON)
option(TBE_BUILD_BENCHMARKS "Build the Google Benchmark suites" ON)
option(TBE_BUILD_FUZZERS "Build the libFuzzer targets instead of the tests (clang; preset fuzz)" OFF)

# Every dependency is a Debian package found through its own CMake config.
find_package(mujoco 2.2 REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(xsimd 8.1 REQUIRED)
# Debian's xsimd 8.1 export names the xtl library as a link dependency although xsimd is header-only
# and needs xtl only for xtl::xcomplex support, which tbe does not use.
set_property(TARGET xsimd PROPERTY INTERFACE_LINK_LIBRARIES "")
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)

include(cmake/TbeWarnings.cmake)

add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(tools)

if(TBE_BUILD_TESTS)
  find_package(doctest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
elseif(TBE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(TBE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
