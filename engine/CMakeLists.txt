# tbe::engine, the library a host planner embeds, in layers (docs/design.md): sources under
# src/<layer>/, public headers under include/tbe/engine/<layer>/. A layer includes only the
# layers listed before it (tools/check_layers.py checks it; ctest runs that).

# core and the MuJoCo-free pieces of filter and planning. Compiled with a stand-in for MuJoCo's
# headers first on the include path (cmake/mujoco_free), so that an include of MuJoCo in this
# layer fails the build.
set(TBE_ENGINE_MUJOCO_FREE_SOURCES
    src/core/belief.cpp
    src/core/object_geometry.cpp
    src/core/joint_state.cpp
    src/core/joint_trajectory.cpp
    src/core/world_model.cpp
    src/filter/measurement.cpp
    src/filter/resampling.cpp
    src/planning/information_gain.cpp)
set(TBE_ENGINE_SOURCES
    src/mujoco/data.cpp
    src/mujoco/guard.cpp
    src/mujoco/impedance.cpp
    src/mujoco/robot_description.cpp
    src/mujoco/scene.cpp
    src/mujoco/scene_object.cpp
    src/mujoco/table_clearance.cpp
    src/kinematics/inverse_kinematics.cpp
    src/kinematics/spline.cpp
    src/rollouts/lazy_prediction.cpp
    src/rollouts/panda_rollouts.cpp
    src/rollouts/rollout_pool.cpp
    src/filter/moves.cpp
    src/filter/particle_filter.cpp
    src/planning/candidates.cpp
    src/planning/planner.cpp
    src/planning/planning_budget.cpp
    src/robot/control_loop.cpp
    src/robot/robot_interface.cpp
    src/task/config.cpp
    src/task/knobs.cpp
    src/task/robot_section.cpp
    src/task/episode.cpp
    src/task/grasp.cpp
    src/task/scenario.cpp
    src/task/yaml_document.cpp)

add_library(tbe_engine_mujoco_free OBJECT ${TBE_ENGINE_MUJOCO_FREE_SOURCES})
target_include_directories(tbe_engine_mujoco_free BEFORE
                           PRIVATE ${PROJECT_SOURCE_DIR}/cmake/mujoco_free)
target_include_directories(tbe_engine_mujoco_free PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include
                                                          ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(tbe_engine_mujoco_free PRIVATE tbe::kernels)
tbe_set_warnings(tbe_engine_mujoco_free)

add_library(tbe_engine ${TBE_ENGINE_SOURCES} $<TARGET_OBJECTS:tbe_engine_mujoco_free>)
add_library(tbe::engine ALIAS tbe_engine)
target_include_directories(tbe_engine PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                             $<INSTALL_INTERFACE:include>
                                      PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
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
