# One doctest executable per source area (tests/kernels, engine, sim, experiments, tools, render);
# each test case is one ctest entry, labelled `quick` or `slow` (tests/cmake/TbeDoctest.cmake). Other labels:
# `bench` (bench/regression). `ctest -L quick` is the developer's fast answer.
include(cmake/TbeDoctest.cmake)
add_library(tbe_doctest_main OBJECT doctest_main.cpp support/subprocess.cpp support/panda_paths.cpp)
target_include_directories(tbe_doctest_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(tbe_doctest_main PUBLIC doctest::doctest tbe::engine)
target_compile_definitions(tbe_doctest_main PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
tbe_set_warnings(tbe_doctest_main)

set(areas kernels engine sim experiments tools)
if(TBE_HAVE_RENDER)
  list(APPEND areas render)  # tests/render needs the GL part (render/CMakeLists.txt)
endif()
foreach(area ${areas})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.cpp)
  if(NOT sources)
    continue()
  endif()
  set(exe tbe_tests_${area})
  add_executable(${exe} ${sources})
  target_include_directories(${exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${exe} PRIVATE tbe_doctest_main tbe::engine tbe::experiments tbe::replay
                                       nlohmann_json::nlohmann_json fmt::fmt)
  if(area STREQUAL "render")
    target_link_libraries(${exe} PRIVATE tbe::render)
  endif()
  target_compile_definitions(${exe} PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes"
                                            TBE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                            TBE_SIM_EXE="$<TARGET_FILE:tbe_sim>")
  tbe_set_warnings(${exe})
  add_dependencies(${exe} tbe_sim)
  tbe_discover_doctests(${exe} PREFIX "${area}/" WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
endforeach()

# The guard against entries that run nothing: a filter that selects no test case fails.
add_test(NAME "tests/a filter that selects no test case fails"
         COMMAND ${CMAKE_COMMAND} -D EXE=$<TARGET_FILE:tbe_tests_kernels>
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_empty_filter.cmake)
set_tests_properties("tests/a filter that selects no test case fails" PROPERTIES LABELS quick)
# The provenance's git commit (cmake/git_commit.cmake) on made-up checkouts and trees.
add_test(NAME cmake/git_commit
         COMMAND ${CMAKE_COMMAND} -D SCRIPT=${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
                 -D WORK=${PROJECT_BINARY_DIR}/git-commit-test
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/check_git_commit.cmake)
set_tests_properties(cmake/git_commit PROPERTIES LABELS quick)

# The fuzz targets' committed inputs, replayed (tests/fuzz/CMakeLists.txt).
add_subdirectory(fuzz)

# The installed package, found by a separate project (examples/embed). Not for sanitizer builds:
# the example links without the sanitizer runtime.
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  add_test(NAME package/embed
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/package/test_embed.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/embed-test)
  set_tests_properties(package/embed PROPERTIES TIMEOUT 300 LABELS slow)
endif()

# The engine's layers keep their order, and the check finds planted violations.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME layout/layers COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check_layers.py
                                    ${PROJECT_SOURCE_DIR})
add_test(NAME layout/layers-self-test
         COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tools/check_layers.py --self-test)
set_tests_properties(layout/layers layout/layers-self-test PROPERTIES LABELS quick)
# tools/candidate_gains.py on a made-up log with hand-computed figures and on a real --log.
add_test(NAME tools/candidate_gains
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_candidate_gains.sh ${Python3_EXECUTABLE}
                 ${PROJECT_SOURCE_DIR}/tools/candidate_gains.py $<TARGET_FILE:tbe_sim>
                 ${PROJECT_BINARY_DIR}/candidate-gains-test)
set_tests_properties(tools/candidate_gains PROPERTIES LABELS quick)
# tools/calibration.py on a made-up table and log with hand-computed bins and spreads.
add_test(NAME tools/calibration
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_calibration.sh ${Python3_EXECUTABLE}
                 ${PROJECT_SOURCE_DIR}/tools/calibration.py ${PROJECT_BINARY_DIR}/calibration-test)
set_tests_properties(tools/calibration PROPERTIES LABELS quick)

# tools/paired_sweeps.py on two made-up sweeps with hand-computed figures.
add_test(NAME tools/paired_sweeps
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_paired_sweeps.sh ${Python3_EXECUTABLE}
                 ${PROJECT_SOURCE_DIR}/tools/paired_sweeps.py ${PROJECT_BINARY_DIR}/paired-sweeps-test)
set_tests_properties(tools/paired_sweeps PROPERTIES LABELS quick)
# tools/make_wedge_mesh.py writes the shipped scenes/wedge.obj again, byte for byte.
add_test(NAME tools/wedge_mesh
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tools/test_wedge_mesh.sh ${Python3_EXECUTABLE}
                 ${PROJECT_SOURCE_DIR}/tools/make_wedge_mesh.py ${PROJECT_SOURCE_DIR}/scenes/wedge.obj
                 ${PROJECT_BINARY_DIR}/wedge-mesh-test)
set_tests_properties(tools/wedge_mesh PROPERTIES LABELS quick)
add_subdirectory(slurm)
