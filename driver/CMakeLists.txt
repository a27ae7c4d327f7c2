# libr2r-driver: the relay driver side of the driver protocol (docs/driver-protocol.md) as a C library with a C
# header (include/r2r/driver.h), for drivers written in C, or in any language with a C FFI (python/: ctypes).
# It compiles r2rd's own codec (daemon/src: framing, CRC, messages) into itself, so both sides of the socket
# read and write frames with the same code. Shipped in the dev package (component sdk) with a pkg-config file
# (r2r-driver.pc) and a CMake package (find_package(r2r-driver): r2r::r2r-driver).
find_package(ZLIB REQUIRED)
include(GNUInstallDirs)

add_library(r2r-driver SHARED src/r2r_driver.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/crc32.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/driver_protocol.cpp
  ${PROJECT_SOURCE_DIR}/daemon/src/frame_io.cpp)
add_library(r2r::r2r-driver ALIAS r2r-driver)
target_include_directories(r2r-driver
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/daemon/src)
target_link_libraries(r2r-driver PRIVATE r2r_warnings ZLIB::ZLIB)
target_compile_definitions(r2r-driver PRIVATE R2R_DRIVER_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(r2r-driver PROPERTIES
  VERSION ${PROJECT_VERSION}
  SOVERSION 0
  CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)

# The example driver of the C API on a simulated coil (docs/driver-protocol.md, "libr2r-driver").
add_executable(r2r-example-coil-driver examples/coil_driver.c)
target_link_libraries(r2r-example-coil-driver PRIVATE r2r-driver r2r_warnings m)

# What the library costs per operation against a running r2rd (docs/performance.md); not installed.
add_executable(r2r-driver-overhead bench/driver_overhead.c)
target_link_libraries(r2r-driver-overhead PRIVATE r2r-driver r2r_warnings m)
# The library is C++ inside: a C program is linked by the C++ driver, which brings the runtimes the library's
# code needs (libstdc++, and a sanitizer's C++ part under R2R_SANITIZE).
set_target_properties(r2r-example-coil-driver r2r-driver-overhead PROPERTIES LINKER_LANGUAGE CXX)

# Installed: the library's shared object with libr2r in the runtime component (the package libr2r0: a driver that
# links it needs only that; its ldconfig trigger and shlibs cover both), its link, header (installed with include/r2r by
# R2RInstall.cmake), pkg-config file and CMake package in the dev package.
install(TARGETS r2r-driver EXPORT r2r-driver-targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT sdk
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT r2r-driver-targets NAMESPACE r2r:: FILE r2r-driver-targets.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/r2r-driver COMPONENT sdk)
install(FILES cmake/r2r-driver-config.cmake DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/r2r-driver COMPONENT sdk)
# r2r-driver.pc names the prefix it is installed under, known at install time only (--prefix, cpack's /usr).
set(R2R_INSTALL_PREFIX "@R2R_INSTALL_PREFIX@")  # kept for the install-time substitution
configure_file(r2r-driver.pc.in ${CMAKE_CURRENT_BINARY_DIR}/r2r-driver.pc.in @ONLY)
set(_r2r_driver_pc_code [==[
  include("@PROJECT_SOURCE_DIR@/cmake/R2RInstallTime.cmake")
  r2r_install_full_dir(_r2r_driver_pc_dir "@CMAKE_INSTALL_LIBDIR@/pkgconfig")
  r2r_install_rendered("@CMAKE_CURRENT_BINARY_DIR@/r2r-driver.pc.in" "${_r2r_driver_pc_dir}" r2r-driver.pc
                       "@CMAKE_CURRENT_BINARY_DIR@/install-time" "@R2R_INSTALL_PREFIX@=>${CMAKE_INSTALL_PREFIX}")
]==])
string(CONFIGURE "${_r2r_driver_pc_code}" _r2r_driver_pc_code @ONLY)
install(CODE "${_r2r_driver_pc_code}" COMPONENT sdk)
install(FILES examples/coil_driver.c DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples COMPONENT sdk)
# The Python binding (ctypes over the library) as a module of Debian's python3, and its example driver.
install(FILES python/r2r_driver.py DESTINATION lib/python3/dist-packages COMPONENT sdk)
install(PROGRAMS python/examples/coil_driver.py DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples/python COMPONENT sdk)
