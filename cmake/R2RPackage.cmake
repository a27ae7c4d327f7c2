# Debian packages, with CPack from any build tree: `cpack -G DEB` (scripts/deb-test.sh builds, installs and
# smoke-tests them) writes
#   libr2r0_<version>-1_<arch>.deb  the shared libraries libr2r.so.0 and libr2r-driver.so.0 in the multiarch
#                                   directory (/usr/lib/<triplet>), their shlibs and the ldconfig trigger;
#   r2r_<version>-1_<arch>.deb      r2rd, r2rctl, r2r-fake-driver, r2r-sim and its plot scripts, the first-party
#                                   strategy plugins (/usr/lib/<triplet>/r2r/plugins), /etc/r2r/*.yaml
#                                   (conffiles), r2rd.service, r2rd@.service and r2rd.target, the sysusers
#                                   entry (the r2r user is created on install), docs, examples, manual pages;
#   r2r-dev_<version>-1_<arch>.deb  the headers, the CMake packages (find_package(r2r), find_package(r2r-driver)),
#                                   r2r.pc and r2r-driver.pc, the .so links, r2r-driver-check, the driver's
#                                   Python binding.
# Components (cmake --install --component): runtime → libr2r0; daemon, tools, plugins → r2r; sdk → r2r-dev.
# Why a library package of its own (named after libr2r's soname, as Debian policy 8.1 asks) rather than a
# private directory: libr2r-driver is a C library for drivers written outside r2r, which link it and load it
# from the loader's path (its Python binding does), so it has to be public; libr2r goes with it, both having
# one version and one source (docs/daemon.md, "Debian packages").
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
set(CPACK_COMPONENT_RUNTIME_GROUP lib)
foreach(c daemon tools plugins)
  string(TOUPPER ${c} C)
  set(CPACK_COMPONENT_${C}_GROUP r2r)
endforeach()
set(CPACK_COMPONENT_SDK_GROUP dev)

set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_RELEASE 1)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# libr2r.so.0 and libr2r-driver.so.0 are not installed while the packages are built: dpkg-shlibdeps reads them
# from the build tree, and the packages that link them depend on libr2r0 by name (below).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS "${PROJECT_BINARY_DIR}/lib")
# libr2r0's shlibs control file (for a program that links either library; CPack writes it for the packages that
# hold a shared library with a soname, libr2r0 only) and its ldconfig trigger (Debian policy 8.1.1, 8.6.3).
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS ON)
set(CPACK_DEBIAN_PACKAGE_GENERATE_SHLIBS_POLICY ">=")
set(R2R_PACKAGE_FULL_VERSION "${PROJECT_VERSION}-1")
if(R2R_PACKAGE_HOMEPAGE)
  set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "${R2R_PACKAGE_HOMEPAGE}")
endif()

set(CPACK_DEBIAN_LIB_PACKAGE_NAME libr2r0)
set(CPACK_DEBIAN_LIB_PACKAGE_SECTION libs)
set(CPACK_DEBIAN_LIB_DESCRIPTION
    "The shared libraries of r2r: libr2r (the relay model, the controllers, the\nplant, the configuration and the strategy plugin host that r2rd and r2r-sim\nare built on) and libr2r-driver (the relay driver side of r2rd's driver\nprotocol, a C library for drivers written in C or in any language with a C\nforeign function interface).")
set(CPACK_DEBIAN_LIB_PACKAGE_CONTROL_EXTRA "${PROJECT_BINARY_DIR}/debian/triggers")
set(CPACK_DEBIAN_LIB_PACKAGE_CONTROL_STRICT_PERMISSION ON)

set(CPACK_DEBIAN_R2R_PACKAGE_NAME r2r)
set(CPACK_DEBIAN_R2R_PACKAGE_SECTION misc)
# Extended descriptions: lines of at most 80 characters (lintian).
set(CPACK_DEBIAN_R2R_DESCRIPTION
    "r2rd controls a relay, solenoid valve or contactor so that it lands softly\nand on time without a position sensor: after every switching operation it\ncompares the measured coil current with the model's prediction and adapts\nthe model for the next one. Includes r2rctl (its client), r2r-sim (the\nsimulator and Monte Carlo tool), the strategy plugins, and systemd units\nfor one or several relays.")
set(CPACK_DEBIAN_R2R_PACKAGE_RECOMMENDS "systemd, gnuplot-nox")
# postinst falls back to adduser where systemd-sysusers is missing.
set(CPACK_DEBIAN_R2R_PACKAGE_DEPENDS "adduser, libr2r0 (= ${R2R_PACKAGE_FULL_VERSION})")
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/conffiles.in" "${PROJECT_BINARY_DIR}/debian/conffiles" @ONLY)
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/triggers" "${PROJECT_BINARY_DIR}/debian/triggers" COPYONLY)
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
    "Headers of libr2r and of the strategy plugin SDK, the CMake package\n(find_package(r2r), r2r_add_strategy_plugin) and r2r.pc. A plugin built\nagainst it installs into the plugin directory that the installed r2rd\nsearches.")
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS  # python3: the driver binding
    "r2r (= ${R2R_PACKAGE_FULL_VERSION}), libr2r0 (= ${R2R_PACKAGE_FULL_VERSION}), libeigen3-dev, libyaml-cpp-dev, cmake, python3")

# /usr/share/doc/<package>/copyright and changelog.Debian.gz of both packages (Debian policy 12.5, 12.7).
string(TIMESTAMP R2R_PACKAGE_DATE "%a, %d %b %Y %H:%M:%S +0000" UTC)
configure_file("${PROJECT_SOURCE_DIR}/cmake/debian/changelog.in" "${PROJECT_BINARY_DIR}/debian/changelog.Debian" @ONLY)
find_program(R2R_GZIP gzip)
if(R2R_GZIP)
  execute_process(COMMAND "${R2R_GZIP}" -9nf "${PROJECT_BINARY_DIR}/debian/changelog.Debian")
  foreach(pair "libr2r0;runtime" "r2r;daemon" "r2r-dev;sdk")
    list(GET pair 0 _pkg)
    list(GET pair 1 _component)
    install(FILES "${PROJECT_SOURCE_DIR}/cmake/debian/copyright" "${PROJECT_BINARY_DIR}/debian/changelog.Debian.gz"
            DESTINATION "${CMAKE_INSTALL_DATAROOTDIR}/doc/${_pkg}" COMPONENT ${_component})
    # lintian's overrides, each with its reason in the file.
    if(EXISTS "${PROJECT_SOURCE_DIR}/cmake/debian/lintian-overrides-${_pkg}")
      install(FILES "${PROJECT_SOURCE_DIR}/cmake/debian/lintian-overrides-${_pkg}"
              DESTINATION "${CMAKE_INSTALL_DATAROOTDIR}/lintian/overrides" RENAME ${_pkg} COMPONENT ${_component})
    endif()
  endforeach()
endif()

# CPack gives a package with a library in /usr/lib/<triplet> a postinst and a postrm that call ldconfig; the
# trigger above does that job (lintian: maintscript-calls-ldconfig), so the post-build step takes them out.
set(CPACK_POST_BUILD_SCRIPTS "${PROJECT_SOURCE_DIR}/cmake/R2RPackageDropLdconfigScripts.cmake")
set(CPACK_R2R_LIB_PACKAGE_NAME libr2r0)

include(CPack)
