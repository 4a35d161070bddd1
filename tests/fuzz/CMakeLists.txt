# Fuzz targets (tests/fuzz/fuzz_*.cpp). Two builds of each:
#  - always: tbe_fuzz_replay_<t>, a plain executable that runs the committed inputs
#    (corpus/<t>/, the seeds below and regressions/<t>/) through the target; a ctest test.
#  - with TBE_BUILD_FUZZERS (clang, preset `fuzz`): tbe_fuzz_<t>, the libFuzzer binary that
#    tools/fuzz.sh runs for N seconds.
set(TBE_FUZZ_TARGETS config scene kernel_json sweep_dir)
# Seeds kept elsewhere in the tree (not copied into corpus/): the shipped config and scenes.
set(TBE_FUZZ_SEEDS_config ${PROJECT_SOURCE_DIR}/tools/example_config.yaml)
set(TBE_FUZZ_SEEDS_scene ${PROJECT_SOURCE_DIR}/scenes/panda_box.xml
                         ${PROJECT_SOURCE_DIR}/scenes/planar_box.xml)
set(kernel_sources ${PROJECT_SOURCE_DIR}/tools/tbe_sim/kernel_commands.cpp)
# sweep_dir: the readers of --resume and merge, with what they use of tbe_sim.
set(sweep_dir_sources ${PROJECT_SOURCE_DIR}/tools/tbe_sim/sweep_dir.cpp
                      ${PROJECT_SOURCE_DIR}/tools/tbe_sim/output_files.cpp
                      ${PROJECT_SOURCE_DIR}/tools/tbe_sim/interrupt.cpp
                      ${PROJECT_SOURCE_DIR}/tools/tbe_sim/provenance.cpp)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

function(tbe_fuzz_link target name)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                                               ${PROJECT_SOURCE_DIR}/tools/tbe_sim)
  target_link_libraries(${target} PRIVATE tbe::engine tbe::simulation CLI11::CLI11 nlohmann_json::nlohmann_json
                                          fmt::fmt)
  target_compile_definitions(${target} PRIVATE TBE_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes")
  tbe_set_warnings(${target})
  if(name STREQUAL "sweep_dir")
    # provenance.cpp's generated header (tools/CMakeLists.txt) and its SHA-256.
    target_include_directories(${target} PRIVATE ${PROJECT_BINARY_DIR}/tools/generated)
    add_dependencies(${target} tbe_git_commit)
    target_link_libraries(${target} PRIVATE tbe::experiments OpenSSL::Crypto)
    target_compile_definitions(${target} PRIVATE TBE_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools")
  endif()
endfunction()

# The episode log reader that `tbe_sim render` reads (render/src/replay.cpp): fuzz_episode_log.cpp,
# linked with tbe::replay below.
list(APPEND TBE_FUZZ_TARGETS episode_log)

foreach(t ${TBE_FUZZ_TARGETS})
  set(sources fuzz_${t}.cpp)
  if(t STREQUAL "kernel_json")
    list(APPEND sources ${kernel_sources})
  elseif(t STREQUAL "sweep_dir")
    list(APPEND sources ${sweep_dir_sources})
  endif()
  if(TBE_BUILD_FUZZERS)
    add_executable(tbe_fuzz_${t} ${sources})
    tbe_fuzz_link(tbe_fuzz_${t} ${t})
    target_link_options(tbe_fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(tbe_fuzz_replay_${t} ${sources} replay_main.cpp)
    tbe_fuzz_link(tbe_fuzz_replay_${t} ${t})
    set(dirs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${TBE_FUZZ_SEEDS_${t}})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
      list(APPEND dirs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t})
    endif()
    add_test(NAME fuzz/replay_${t} COMMAND tbe_fuzz_replay_${t} ${dirs})
    set_tests_properties(fuzz/replay_${t} PROPERTIES LABELS quick)
  endif()
endforeach()

# episode_log's reader.
foreach(exe tbe_fuzz_episode_log tbe_fuzz_replay_episode_log)
  if(TARGET ${exe})
    target_link_libraries(${exe} PRIVATE tbe::replay)
  endif()
endforeach()
