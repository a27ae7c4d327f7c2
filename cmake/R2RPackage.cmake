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
# Maintainer: of both packages, e.g. -DR2R_PACKAGE_MAINTAINER="Jane Doe <jane@example.com>" (lintian refuses a
# host without a domain, such as localhost); Homepage: only when given (lintian refuses file:// URLs).
set(R2R_PACKAGE_MAINTAINER "r2r maintainers <r2r-maintainers@example.org>"
    CACHE STRING "Maintainer of the Debian packages (Name <address>)")
set(R2R_PACKAGE_HOMEPAGE "" CACHE STRING "Homepage of the Debian packages (http(s) URL; empty: none)")
set(CPACK_PACKAGE_CONTACT "${R2R_PACKAGE_MAINTAINER}")
set(CPACK_DEBIAN_PACKAGE_MAINTAINER "${R2R_PACKAGE_MAINTAINER}")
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
# libr2r.so.0's shlibs control file (for a tool that links it) and the ldconfig trigger (Debian policy 8.1.1).
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
if(R2R_PACKAGE_HOMEPAGE)
  set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "${R2R_PACKAGE_HOMEPAGE}")
endif()

set(CPACK_DEBIAN_R2R_PACKAGE_NAME r2r)
set(CPACK_DEBIAN_R2R_PACKAGE_SECTION misc)
# Extended descriptions: lines of at most 80 characters (lintian).
set(CPACK_DEBIAN_R2R_DESCRIPTION
    "r2rd controls a relay, solenoid valve or contactor so that it lands softly\nand on time without a position sensor: after every switching operation it\ncompares the measured coil current with the model's prediction and adapts\nthe model for the next one. Includes r2rctl (its client), r2r-sim (the\nsimulator and Monte Carlo tool), the strategy plugins, and systemd units\nfor one or several relays.")
set(CPACK_DEBIAN_R2R_PACKAGE_RECOMMENDS "systemd, gnuplot-nox")
# postinst falls back to adduser where systemd-sysusers is missing.
set(CPACK_DEBIAN_R2R_PACKAGE_DEPENDS "adduser")
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/conffiles.in" "${PROJECT_BINARY_DIR}/debian/conffiles" @ONLY)
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/triggers" "${PROJECT_BINARY_DIR}/debian/triggers" COPYONLY)
foreach(script postinst prerm postrm)
  configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/${script}" "${PROJECT_BINARY_DIR}/debian/${script}" COPYONLY
                 FILE_PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_R2R_PACKAGE_CONTROL_EXTRA
    "${PROJECT_BINARY_DIR}/debian/conffiles;${PROJECT_BINARY_DIR}/debian/postinst;${PROJECT_BINARY_DIR}/debian/prerm;${PROJECT_BINARY_DIR}/debian/postrm;${PROJECT_BINARY_DIR}/debian/triggers")
set(CPACK_DEBIAN_R2R_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_DEV_PACKAGE_NAME r2r-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_DESCRIPTION
    "Headers of libr2r and of the strategy plugin SDK, the CMake package\n(find_package(r2r), r2r_add_strategy_plugin) and r2r.pc. A plugin built\nagainst it installs into the plugin directory that the installed r2rd\nsearches.")
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "r2r (= ${PROJECT_VERSION}-1), libeigen3-dev, libyaml-cpp-dev, cmake, python3")  # python3: the driver binding

# /usr/share/doc/<package>/copyright and changelog.Debian.gz of both packages (Debian policy 12.5, 12.7).
string(TIMESTAMP R2R_PACKAGE_DATE "%a, %d %b %Y %H:%M:%S +0000" UTC)
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/changelog.in" "${PROJECT_BINARY_DIR}/debian/changelog.Debian" @ONLY)
find_program(R2R_GZIP gzip)
if(R2R_GZIP)
  execute_process(COMMAND "${R2R_GZIP}" -9nf "${PROJECT_BINARY_DIR}/debian/changelog.Debian")
  foreach(pair "r2r;daemon" "r2r-dev;sdk")
    list(GET pair 0 _pkg)
    list(GET pair 1 _component)
    install(FILES "${PROJECT_SOURCE_DIR}/cmake/debian/copyright" "${PROJECT_BINARY_DIR}/debian/changelog.Debian.gz"
            DESTINATION "${CMAKE_INSTALL_DATAROOTDIR}/doc/${_pkg}" COMPONENT ${_component})
    # lintian's overrides, each with its reason in the file.
    install(FILES "${PROJECT_SOURCE_DIR}/cmake/debian/lintian-overrides-${_pkg}"
            DESTINATION "${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides" RENAME ${_pkg} COMPONENT ${_component})
  endforeach()
endif()

include(CPack)
