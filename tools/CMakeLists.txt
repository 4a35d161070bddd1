# tbe_sim: the command line. Thin: parses flags, calls the engine, prints.
file(GLOB TBE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tbe_sim/*.cpp)
add_executable(tbe_sim ${TBE_SIM_SOURCES})
target_link_libraries(tbe_sim PRIVATE tbe::engine tbe::experiments CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_compile_definitions(tbe_sim PRIVATE TBE_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(tbe_sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
tbe_set_warnings(tbe_sim)
