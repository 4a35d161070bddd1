# Motions and paths on panda_box.xml shared with the tests (tests/support/panda_paths), and the
# in-episode planning corpus (support/corpus.hpp; the committed files are corpus/in_episode.txt
# and, for the standing cylinder, corpus/in_episode_cylinder.txt).
add_library(tbe_bench_support STATIC support/panda_motions.cpp support/corpus.cpp
                                     ${PROJECT_SOURCE_DIR}/tests/support/panda_paths.cpp)
target_include_directories(tbe_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                    ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(tbe_bench_support PUBLIC tbe::engine tbe::experiments)
target_compile_definitions(tbe_bench_support PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes"
                           TBE_CORPUS_FILE="${CMAKE_CURRENT_SOURCE_DIR}/corpus/in_episode.txt"
                           TBE_CYLINDER_CORPUS_FILE="${CMAKE_CURRENT_SOURCE_DIR}/corpus/in_episode_cylinder.txt")
tbe_set_warnings(tbe_bench_support)

# Regenerates the corpus from simulated episodes (corpus/make_corpus.cpp):
#   tbe_bench_corpus --out bench/corpus/in_episode.txt
#   tbe_bench_corpus --out bench/corpus/in_episode_cylinder.txt --scene scenes/panda_cylinder.xml
add_executable(tbe_bench_corpus corpus/make_corpus.cpp)
target_link_libraries(tbe_bench_corpus PRIVATE tbe::experiments tbe_bench_support)
target_compile_definitions(tbe_bench_corpus PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
set_target_properties(tbe_bench_corpus PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
tbe_set_warnings(tbe_bench_corpus)

# One Google Benchmark executable per area: bench/bench_<area>.cpp -> tbe_bench_<area>.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(src ${bench_sources})
  get_filename_component(stem ${src} NAME_WE)
  string(REPLACE "bench_" "tbe_bench_" exe ${stem})
  add_executable(${exe} ${src})
  target_link_libraries(${exe} PRIVATE tbe::engine tbe_bench_support benchmark::benchmark_main)
  target_compile_definitions(${exe} PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
  tbe_set_warnings(${exe})
endforeach()

# Instruction counts of the small kernels under callgrind (bench/regression.py).
add_executable(tbe_bench_icount icount.cpp)
target_link_libraries(tbe_bench_icount PRIVATE tbe::kernels)
set_target_properties(tbe_bench_icount PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bench)
tbe_set_warnings(tbe_bench_icount)

# The regression check runs with the tests (and so in CI): ratios of one run and callgrind
# instruction counts against their floors; run alone, since it times things.
if(TBE_BUILD_TESTS)
  find_package(Python3 COMPONENTS Interpreter REQUIRED)
  add_test(NAME bench/regression
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/regression.py
                   --build ${PROJECT_BINARY_DIR})
  set_tests_properties(bench/regression PROPERTIES RUN_SERIAL TRUE TIMEOUT 300 LABELS bench)
endif()
