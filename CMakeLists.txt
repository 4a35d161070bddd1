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
option(TBE_WITH_RENDER "Build tbe_sim render when OSMesa and lodepng are found" ON)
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

# Every Python script the build runs (tests, bench, the bindings' pytest) runs on Debian's
# interpreter, the one python3-numpy and python3-pybind11 belong to, unless TBE_PYTHON (or
# Python3_EXECUTABLE) names another: a python3 earlier on PATH may lack numpy.
set(TBE_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python interpreter of the tests and bindings")
if(EXISTS ${TBE_PYTHON} AND NOT DEFINED Python3_EXECUTABLE)
  set(Python3_EXECUTABLE ${TBE_PYTHON})
endif()

add_subdirectory(kernels)
add_subdirectory(engine)
add_subdirectory(sim)
add_subdirectory(experiments)
add_subdirectory(render)  # sets TBE_HAVE_RENDER
add_subdirectory(tools)

# cmake --install: headers, libraries, tbe_sim, the scenes and a CMake package,
# find_package(tbe) -> tbe::engine, tbe::kernels (see examples/embed).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(TBE_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/tbe)
set(TBE_INSTALL_SCENEDIR ${CMAKE_INSTALL_DATADIR}/tbe/scenes)
install(TARGETS tbe_engine tbe_kernels EXPORT tbeTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS tbe_sim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY engine/include/ kernels/include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES scenes/panda.xml scenes/panda_box.xml scenes/planar_box.xml scenes/panda_cylinder.xml
              scenes/panda_wedge.xml scenes/wedge.obj scenes/panda_bottle.xml scenes/ur5e.xml
              scenes/ur5e_box.xml scenes/ur5e_cylinder.xml
        DESTINATION ${TBE_INSTALL_SCENEDIR})
install(EXPORT tbeTargets NAMESPACE tbe:: DESTINATION ${TBE_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/tbeConfig.cmake.in ${PROJECT_BINARY_DIR}/tbeConfig.cmake
                              INSTALL_DESTINATION ${TBE_INSTALL_CMAKEDIR}
                              PATH_VARS TBE_INSTALL_SCENEDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/tbeConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/tbeConfig.cmake ${PROJECT_BINARY_DIR}/tbeConfigVersion.cmake
        DESTINATION ${TBE_INSTALL_CMAKEDIR})

if(TBE_BUILD_TESTS)
  find_package(doctest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
elseif(TBE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()
if(NOT TBE_BUILD_FUZZERS)
  add_subdirectory(python)  # `import tbe`, when pybind11 is found
endif()
if(TBE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
