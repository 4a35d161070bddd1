# tbe::engine: belief, scenes, rollouts, filter, planner, hardware shim, episode loop.
file(GLOB TBE_ENGINE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tbe_engine ${TBE_ENGINE_SOURCES})
add_library(tbe::engine ALIAS tbe_engine)
target_include_directories(tbe_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                             $<INSTALL_INTERFACE:include>)
# yaml-cpp is an implementation detail (a static tbe_engine still links it: tbeConfig finds it).
target_link_libraries(tbe_engine PUBLIC tbe::kernels mujoco::mujoco Eigen3::Eigen TBB::tbb
                                 PRIVATE yaml-cpp)
include(GNUInstallDirs)
target_compile_definitions(
  tbe_engine PUBLIC TBE_VERSION="${PROJECT_VERSION}"
  PRIVATE TBE_DEFAULT_SCENE_DIR="${PROJECT_SOURCE_DIR}/scenes"
          TBE_INSTALLED_SCENE_DIR="${CMAKE_INSTALL_FULL_DATADIR}/tbe/scenes")
set_target_properties(tbe_engine PROPERTIES EXPORT_NAME engine)
tbe_set_warnings(tbe_engine)
