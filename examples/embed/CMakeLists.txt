# A planner that embeds tbe: a separate project that finds an installed tbe
# (cmake -DCMAKE_PREFIX_PATH=<tbe's install prefix>) and links tbe::engine.
cmake_minimum_required(VERSION 3.25)
project(tbe_embed_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(tbe 0.1 REQUIRED)

add_executable(plan_once main.cpp)
target_link_libraries(plan_once PRIVATE tbe::engine)
