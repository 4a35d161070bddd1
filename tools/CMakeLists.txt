# tbe_sim: the command line. Thin: parses flags, calls the engine, prints.
file(GLOB TBE_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/tbe_sim/*.cpp)
add_executable(tbe_sim ${TBE_SIM_SOURCES})
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of a sweep's scene and config
target_link_libraries(tbe_sim PRIVATE tbe::engine tbe::simulation tbe::experiments tbe::replay CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt OpenSSL::Crypto)
if(TBE_HAVE_RENDER)
  target_link_libraries(tbe_sim PRIVATE tbe::render)
  target_compile_definitions(tbe_sim PRIVATE TBE_HAVE_RENDER=1)
endif()
target_compile_definitions(tbe_sim PRIVATE TBE_TOOLS_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
set_target_properties(tbe_sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
tbe_set_warnings(tbe_sim)

# The source tree's git commit, for the provenance of a sweep (summary.json), refreshed at every
# build.
set(TBE_GIT_COMMIT_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/tbe_git_commit.hpp)
add_custom_target(tbe_git_commit
                  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${TBE_GIT_COMMIT_HEADER}
                          -P ${PROJECT_SOURCE_DIR}/cmake/git_commit.cmake
                  BYPRODUCTS ${TBE_GIT_COMMIT_HEADER}
                  COMMENT "tbe: git commit for provenance")
add_dependencies(tbe_sim tbe_git_commit)
target_include_directories(tbe_sim PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
