// Stands in for MuJoCo's mjmodel.h when the MuJoCo-free layer of the engine is compiled
// (engine/CMakeLists.txt, target tbe_engine_mujoco_free): an include of MuJoCo there fails.
#error "the MuJoCo-free layer of tbe includes MuJoCo"
