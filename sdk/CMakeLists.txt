# libr2r: model, control, plant, config and experiment code shared by every tool, the daemon and plugins.
add_library(r2r SHARED)
add_library(r2r::r2r ALIAS r2r)
set_target_properties(r2r PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR} OUTPUT_NAME r2r)
target_include_directories(r2r PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(r2r
  PUBLIC Eigen3::Eigen yaml-cpp  # yaml-cpp: r2r/config/yaml_reader.hpp exposes YAML::Node
  PRIVATE r2r_warnings SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunmatrixdense_shared SUNDIALS::sunlinsoldense_shared)

# One folder per concern; each lists its own sources.
add_subdirectory(src/model)
add_subdirectory(src/control)
add_subdirectory(src/plant)
add_subdirectory(src/config)
add_subdirectory(src/experiment)
add_subdirectory(src/adapt)
add_subdirectory(src/identify)

# r2r::sdk: the header-only strategy plugin SDK (r2r/sdk: C ABI, C++ adapter, options reader), what
# r2r_add_strategy_plugin links. Plugins do not link libr2r: only C types cross the plugin boundary.
add_library(r2r_sdk INTERFACE)
add_library(r2r::sdk ALIAS r2r_sdk)
target_include_directories(r2r_sdk INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(r2r_sdk INTERFACE cxx_std_20)
target_link_libraries(r2r_sdk INTERFACE yaml-cpp)
