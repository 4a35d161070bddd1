# tbe::simulation: the simulated Panda (a RobotBackend over a ground-truth MuJoCo world with the
# truth's model mismatch, sensors and injected faults), its configuration keys and the episode
# driver. Not part of the engine a host embeds: tbe_sim, the experiments, Python and the tests
# link it.
add_library(tbe_simulation src/simulated_config.cpp src/simulated_episode.cpp
                           src/simulated_panda.cpp)
add_library(tbe::simulation ALIAS tbe_simulation)
target_include_directories(tbe_simulation PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tbe_simulation PUBLIC tbe::engine)
tbe_set_warnings(tbe_simulation)
