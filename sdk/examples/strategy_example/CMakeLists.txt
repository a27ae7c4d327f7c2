# An out-of-tree strategy plugin, built against an installed r2r:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<r2r prefix> && cmake --build build
#   R2R_PLUGIN_PATH=$PWD/build/plugins r2rd ...   (strategy id: coordinate_search)
cmake_minimum_required(VERSION 3.25)
project(r2r_strategy_example LANGUAGES CXX)

find_package(r2r 0.1 REQUIRED)

set(R2R_PLUGIN_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
r2r_add_strategy_plugin(coordinate_search SOURCES coordinate_search.cpp)
