# CPack post-build step (CPACK_POST_BUILD_SCRIPTS of cmake/R2RPackage.cmake): CPackDeb writes a postinst and a
# postrm that run ldconfig into every package holding a library in /usr/lib or /usr/lib/<triplet>. libr2r0
# activates the ldconfig trigger instead (its `triggers` control file, Debian policy 8.1.1), which makes those
# scripts redundant and lintian warn (maintscript-calls-ldconfig): the package is rebuilt without them, its
# files untouched. Runs in cpack's script mode, where CPACK_PACKAGE_FILES lists the packages just written.
find_program(_r2r_dpkg_deb dpkg-deb REQUIRED)
foreach(_deb IN LISTS CPACK_PACKAGE_FILES)
  get_filename_component(_name "${_deb}" NAME)
  if(NOT _name MATCHES "^${CPACK_R2R_LIB_PACKAGE_NAME}_.*\\.deb$")
    continue()
  endif()
  set(_tree "${_deb}.tree")
  file(REMOVE_RECURSE "${_tree}")
  execute_process(COMMAND "${_r2r_dpkg_deb}" --raw-extract "${_deb}" "${_tree}" COMMAND_ERROR_IS_FATAL ANY)
  foreach(_script postinst postrm)
    if(EXISTS "${_tree}/DEBIAN/${_script}")
      file(READ "${_tree}/DEBIAN/${_script}" _text)
      # Only CPack's own ldconfig script is dropped: anything else in it would be a change to look at.
      string(REGEX REPLACE "[ \t\n]+" " " _flat "${_text}")
      if(NOT _flat MATCHES "^#!/bin/sh set -e if \\[ \"\\$1\" = \"(configure|remove)\" \\]; then ldconfig fi ?$")
        message(FATAL_ERROR "${_name}: unexpected DEBIAN/${_script}, not CPack's ldconfig call:\n${_text}")
      endif()
      file(REMOVE "${_tree}/DEBIAN/${_script}")
    endif()
  endforeach()
  execute_process(COMMAND "${_r2r_dpkg_deb}" --root-owner-group --build "${_tree}" "${_deb}"
                  OUTPUT_QUIET COMMAND_ERROR_IS_FATAL ANY)
  file(REMOVE_RECURSE "${_tree}")
endforeach()
