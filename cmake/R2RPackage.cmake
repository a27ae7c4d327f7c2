# Debian packages, with CPack from any build tree: `cpack -G DEB` (scripts/deb-test.sh builds, installs and
# smoke-tests them) writes
#   r2r_<version>-1_<arch>.deb      r2rd, r2rctl, r2r-fake-driver, r2r-sim and its plot scripts, libr2r.so.0, the
#                                   first-party strategy plugins, /etc/r2r/*.yaml (conffiles), r2rd.service and
#                                   r2rd@.service, the sysusers entry (the r2r user is created on install), docs;
#   r2r-dev_<version>-1_<arch>.deb  the headers, the CMake package (find_package(r2r)), r2r.pc, the libr2r.so link.
# Components (cmake --install --component): runtime, daemon, tools, plugins → r2r; sdk → r2r-dev.
# The packages install under /usr (configuration in /etc, state in /var/lib/r2rd by the units' StateDirectory);
# cmake/R2RInstallTime.cmake renders the paths at install time, so no special configure is needed.
# The units are not enabled on install: `systemctl enable --now r2rd` (or r2rd@NAME) once the config is right.
include_guard(GLOBAL)

set(CPACK_PACKAGE_NAME r2r)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_CONTACT "r2r maintainers <r2r@localhost>")
set(CPACK_GENERATOR DEB)
set(CPACK_SOURCE_GENERATOR "")
# DESTDIR staging with the real prefix, so that install-time paths (/etc under /usr) come out as installed.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_PACKAGE_DIRECTORY "${PROJECT_BINARY_DIR}/packages")

set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_GROUPING ONE_PER_GROUP)
set(CPACK_COMPONENTS_ALL runtime daemon tools plugins sdk)
foreach(c runtime daemon tools plugins)
  string(TOUPPER ${c} C)
  set(CPACK_COMPONENT_${C}_GROUP r2r)
endforeach()
set(CPACK_COMPONENT_SDK_GROUP dev)

set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# libr2r.so.0 is shipped by r2r itself: dpkg-shlibdeps finds it here and needs no package for it.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS "${PROJECT_BINARY_DIR}/lib")
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "file:///usr/share/doc/r2r/daemon.md")

set(CPACK_DEBIAN_R2R_PACKAGE_NAME r2r)
set(CPACK_DEBIAN_R2R_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_R2R_DESCRIPTION
    "r2rd controls a relay, solenoid valve or contactor so that it lands softly and on time without\na position sensor: after every switching operation it compares the measured coil current with the\nmodel's prediction and adapts the model for the next one. Includes r2rctl (its client), r2r-sim (the\nsimulator and Monte Carlo tool), the strategy plugins, and systemd units for one or several relays.")
set(CPACK_DEBIAN_R2R_PACKAGE_RECOMMENDS "systemd, gnuplot-nox")
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/conffiles.in" "${PROJECT_BINARY_DIR}/debian/conffiles" @ONLY)
foreach(script postinst prerm postrm)
  configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/${script}" "${PROJECT_BINARY_DIR}/debian/${script}" COPYONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_R2R_PACKAGE_CONTROL_EXTRA
    "${PROJECT_BINARY_DIR}/debian/conffiles;${PROJECT_BINARY_DIR}/debian/postinst;${PROJECT_BINARY_DIR}/debian/prerm;${PROJECT_BINARY_DIR}/debian/postrm")
set(CPACK_DEBIAN_R2R_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_DEV_PACKAGE_NAME r2r-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "Headers of libr2r and of the strategy plugin SDK, the CMake package (find_package(r2r),\nr2r_add_strategy_plugin) and r2r.pc. A plugin built against it installs into the plugin directory\nthat the installed r2rd searches.")
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS "r2r (= ${PROJECT_VERSION}-1), libeigen3-dev, libyaml-cpp-dev, cmake")

include(CPack)
