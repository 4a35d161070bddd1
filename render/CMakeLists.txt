# Replaying and rendering a logged episode (tbe_sim render). Not part of the engine.
#
# tbe_replay reads a `tbe_sim --log` back (no GL; always built). tbe_render draws it offscreen
# with MuJoCo's own renderer in an OSMesa (software GL) context and writes PNG with lodepng; it is
# built only when both are found (Debian: libosmesa6-dev, liblodepng-dev) and TBE_WITH_RENDER is
# on, and sets TBE_HAVE_RENDER for the parent scope. Without it, `tbe_sim render` says so.
add_library(tbe_replay src/replay.cpp)
add_library(tbe::replay ALIAS tbe_replay)
target_include_directories(tbe_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tbe_replay PUBLIC tbe::engine PRIVATE nlohmann_json::nlohmann_json fmt::fmt)
tbe_set_warnings(tbe_replay)

set(TBE_HAVE_RENDER OFF PARENT_SCOPE)
if(NOT TBE_WITH_RENDER)
  message(STATUS "tbe: rendering off (TBE_WITH_RENDER=OFF)")
  return()
endif()
find_package(PkgConfig QUIET)
if(PkgConfig_FOUND)
  pkg_check_modules(OSMESA QUIET IMPORTED_TARGET osmesa)
endif()
find_path(LODEPNG_INCLUDE_DIR lodepng.h)
find_library(LODEPNG_LIBRARY lodepng)
if(NOT OSMESA_FOUND OR NOT LODEPNG_INCLUDE_DIR OR NOT LODEPNG_LIBRARY)
  message(STATUS "tbe: rendering off (needs OSMesa and lodepng: libosmesa6-dev liblodepng-dev)")
  return()
endif()
message(STATUS "tbe: rendering on (OSMesa ${OSMESA_VERSION}, ${LODEPNG_LIBRARY})")
add_library(tbe_render src/offscreen.cpp src/episode_render.cpp)
add_library(tbe::render ALIAS tbe_render)
target_include_directories(tbe_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(tbe_render SYSTEM PRIVATE ${LODEPNG_INCLUDE_DIR})
target_link_libraries(tbe_render PUBLIC tbe::replay tbe::engine
                                 PRIVATE PkgConfig::OSMESA ${LODEPNG_LIBRARY} fmt::fmt)
tbe_set_warnings(tbe_render)
set(TBE_HAVE_RENDER ON PARENT_SCOPE)
