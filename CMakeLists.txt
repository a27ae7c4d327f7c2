cmake_minimum_required(VERSION 3.25)
project(r2r VERSION 0.1.0 DESCRIPTION "Run-to-run indirect tracking for soft-landing relays" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(R2R_WERROR "Treat compiler warnings as errors" OFF)
option(R2R_BUILD_TESTS "Build the test suite" ON)
option(R2R_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(R2R_BUILD_TOOLS "Build the command-line tools (r2r-sim)" ON)

# Libraries (libr2r, libr2r-driver), the CMake packages and the pkg-config files in the multiarch directory
# (lib/x86_64-linux-gnu) wherever the compiler names one (Debian and its derivatives), under any prefix, not
# only under /usr as GNUInstallDirs alone does: the Debian packages need it (docs/daemon.md, "Debian packages"),
# and /usr/local/lib/<triplet> is on the loader's path there as well. -DCMAKE_INSTALL_LIBDIR=... overrides it.
# A build tree configured before keeps GNUInstallDirs' own default "lib" in its cache: that one is replaced too.
if(CMAKE_LIBRARY_ARCHITECTURE)
  get_property(_r2r_libdir_doc CACHE CMAKE_INSTALL_LIBDIR PROPERTY HELPSTRING)
  if(NOT DEFINED CACHE{CMAKE_INSTALL_LIBDIR} OR
     (CMAKE_INSTALL_LIBDIR STREQUAL "lib" AND _r2r_libdir_doc STREQUAL "Object code libraries (lib)"))
    set(CMAKE_INSTALL_LIBDIR "lib/${CMAKE_LIBRARY_ARCHITECTURE}" CACHE PATH "Object code libraries (lib/<multiarch>)"
        FORCE)
  endif()
endif()
include(GNUInstallDirs)
# Executables in build/bin, libraries in build/lib, plugins in build/lib/r2r/plugins.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(R2R_PLUGIN_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib/r2r/plugins)
# Installed executables find libr2r relative to themselves, so that an install under any prefix (and a copy of
# it) runs without LD_LIBRARY_PATH: RUNPATH $ORIGIN/../lib (bin and sbin are siblings of the libdir's top).
# Plugins get theirs from r2r_add_strategy_plugin.
file(RELATIVE_PATH _r2r_bin_to_lib "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set(CMAKE_INSTALL_RPATH "$ORIGIN/${_r2r_bin_to_lib}")
# The plugins of the machine's administrator, outside the installed package's own plugin directory (which
# belongs to dpkg under /usr): the installed r2rd and tools search it before their own, so that one of its
# plugins shadows an installed one of the same id (docs/plugin-guide.md, "Where plugins are found"); a plugin
# project built against an r2r installed under /usr installs there by default. Absolute; empty: none.
set(R2R_LOCAL_PLUGIN_DIR "/usr/local/lib/r2r/plugins" CACHE PATH
    "Administrator's strategy plugins, searched by installed executables before their own (absolute; empty: none)")
if(R2R_LOCAL_PLUGIN_DIR AND NOT IS_ABSOLUTE "${R2R_LOCAL_PLUGIN_DIR}")
  message(FATAL_ERROR "R2R_LOCAL_PLUGIN_DIR must be an absolute directory, not '${R2R_LOCAL_PLUGIN_DIR}'")
endif()
# r2r_add_strategy_plugin(): how every strategy plugin is built, in the tree and out of it.
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(R2RStrategyPlugin)
# R2R_SANITIZE (ASan + UBSan, or TSan) for every target: before the first one is defined.
include(R2RSanitizers)
# R2R_FUZZ: the libFuzzer executables of fuzz/ (clang); also before the first target.
include(R2RFuzz)

add_library(r2r_warnings INTERFACE)
target_compile_options(r2r_warnings INTERFACE -Wall -Wextra -Wpedantic $<$<BOOL:${R2R_WERROR}>:-Werror>)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

add_subdirectory(sdk)
add_subdirectory(plugins)
if(R2R_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
# r2rd, r2rctl, r2r-fake-driver (and the systemd unit).
add_subdirectory(daemon)
# libr2r-driver (the driver side of the driver protocol, C API) and its example driver.
add_subdirectory(driver)

if(R2R_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  # Fuzz harnesses: replayed over their corpus as tests; fuzzers too with R2R_FUZZ=ON.
  add_subdirectory(fuzz)
endif()
if(R2R_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Install rules of headers, libr2r, the CMake package (find_package(r2r)); plugins install themselves.
include(R2RInstall)
include(R2RInstallManPages)

# Debian packages (cpack -G DEB): r2r and r2r-dev.
include(R2RPackage)
