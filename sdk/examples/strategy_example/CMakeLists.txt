# An out-of-tree strategy plugin, built against an installed r2r:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<r2r prefix> && cmake --build build && cmake --install build
# The install puts r2r_strategy_coordinate_search.so where that r2r's installed r2rd looks (R2R_PLUGIN_INSTALL_DIR:
# its plugin directory, or /usr/local/lib/r2r/plugins for an r2r under /usr), where its r2rd and tools find it by id (coordinate_search) without any R2R_PLUGIN_PATH. Before installing, or
# for a plugin kept elsewhere: R2R_PLUGIN_PATH=$PWD/build/plugins r2rd ...
cmake_minimum_required(VERSION 3.25)
project(r2r_strategy_example LANGUAGES CXX)

# Optimized unless told otherwise: CMake's empty default build type compiles without any -O.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_package(r2r 0.1 REQUIRED)

set(R2R_PLUGIN_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugins)
r2r_add_strategy_plugin(coordinate_search SOURCES coordinate_search.cpp)
