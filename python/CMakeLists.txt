# `import tbe`: pybind11 bindings over the engine (docs/design.md, "From Python"). Built for
# Debian's /usr/bin/python3 (the interpreter python3-numpy and python3-pybind11 belong to) unless
# TBE_PYTHON names another; skipped, with a message, when pybind11 or the interpreter's headers
# are missing. Sanitizer builds skip it too: a plain interpreter cannot load their runtime.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  message(STATUS "tbe: Python bindings skipped in a sanitizer build")
  return()
endif()
# The interpreter is the top level's Python3_EXECUTABLE (TBE_PYTHON by default).
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(Python3_FOUND)
  find_package(pybind11 2.10 CONFIG QUIET)
endif()
if(NOT Python3_FOUND OR NOT pybind11_FOUND)
  message(STATUS "tbe: Python bindings skipped: pybind11 (pybind11-dev) or the headers of "
                 "${Python3_EXECUTABLE} (python3-dev) not found")
  return()
endif()
message(STATUS "tbe: Python bindings for ${Python3_EXECUTABLE} (Python ${Python3_VERSION}, pybind11 "
               "${pybind11_VERSION})")

# The package as it is imported: build/<preset>/python/tbe/{__init__.py, _tbe*.so}.
set(TBE_PYTHON_DIR ${PROJECT_BINARY_DIR}/python)
pybind11_add_module(tbe_python MODULE src/module.cpp src/bind_belief.cpp src/bind_object.cpp src/bind_planning.cpp
                    src/bind_kernels.cpp src/bind_episode.cpp)
set_target_properties(tbe_python PROPERTIES OUTPUT_NAME _tbe LIBRARY_OUTPUT_DIRECTORY
                                                             ${TBE_PYTHON_DIR}/tbe)
target_include_directories(tbe_python PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tbe_python PRIVATE tbe::engine tbe::experiments)
tbe_set_warnings(tbe_python)
file(GLOB tbe_python_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tbe/*.py)
foreach(src ${tbe_python_sources})
  get_filename_component(name ${src} NAME)
  configure_file(${src} ${TBE_PYTHON_DIR}/tbe/${name} COPYONLY)
endforeach()

# cmake --install: PREFIX/lib/python3.X/site-packages/tbe (TBE_PYTHON_INSTALL_DIR to change).
set(TBE_PYTHON_INSTALL_DIR
    lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages
    CACHE STRING "Where cmake --install puts the tbe package, relative to the prefix")
install(TARGETS tbe_python LIBRARY DESTINATION ${TBE_PYTHON_INSTALL_DIR}/tbe COMPONENT python)
install(FILES ${tbe_python_sources} DESTINATION ${TBE_PYTHON_INSTALL_DIR}/tbe COMPONENT python)

# The pytest suites, one ctest entry per file. pytest's exit status 5 (no test collected) is not
# 0, so an entry that runs nothing fails.
if(TBE_BUILD_TESTS)
  file(GLOB tbe_python_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tests/test_*.py)
  foreach(t ${tbe_python_tests})
    get_filename_component(name ${t} NAME_WE)
    add_test(NAME python/${name}
             COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
             WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
    set_tests_properties(
      python/${name}
      PROPERTIES LABELS quick ENVIRONMENT
                 "PYTHONPATH=${TBE_PYTHON_DIR};TBE_SIM=$<TARGET_FILE:tbe_sim>;TBE_BUILD_DIR=${PROJECT_BINARY_DIR};TBE_SOURCE_DIR=${PROJECT_SOURCE_DIR};TBE_VERSION=${PROJECT_VERSION}")
  endforeach()
endif()
