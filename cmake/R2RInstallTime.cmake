# Helpers that run at install time (`cmake --install`, cpack), when the install prefix is finally known: the
# files whose place or contents depend on it. Included by the install(CODE) snippets of cmake/R2RInstall.cmake
# and daemon/CMakeLists.txt, so that one build tree installs correctly under any --prefix and packages with
# CPack's /usr.
include_guard(GLOBAL)

# The absolute directory of a GNUInstallDirs path `dir` (relative or absolute) under the current prefix, with
# GNUInstallDirs' special case: under /usr the configuration lives in /etc and the variable state in /var.
function(r2r_install_full_dir out dir)
  if(IS_ABSOLUTE "${dir}")
    set(full "${dir}")
  elseif(CMAKE_INSTALL_PREFIX STREQUAL "/usr" AND dir MATCHES "^(etc|var)(/.*)?$")
    set(full "/${dir}")
  else()
    set(full "${CMAKE_INSTALL_PREFIX}/${dir}")
  endif()
  set(${out} "${full}" PARENT_SCOPE)
endfunction()

# Installs `files` into the absolute `destination` (DESTDIR is prepended by file(INSTALL), as for install()).
function(r2r_install_files destination)
  file(INSTALL DESTINATION "${destination}" TYPE FILE FILES ${ARGN})
endfunction()

# Copies `source` with each "FROM=>TO" of `replacements` applied, and installs it as `destination`/`name`.
# `scratch` is a directory of the build tree for the rendered copy.
function(r2r_install_rendered source destination name scratch)
  file(READ "${source}" text)
  foreach(pair IN LISTS ARGN)
    string(FIND "${pair}" "=>" at)
    string(SUBSTRING "${pair}" 0 ${at} from)
    math(EXPR after "${at} + 2")
    string(SUBSTRING "${pair}" ${after} -1 to)
    string(REPLACE "${from}" "${to}" text "${text}")
  endforeach()
  file(MAKE_DIRECTORY "${scratch}")
  file(WRITE "${scratch}/${name}" "${text}")
  file(INSTALL DESTINATION "${destination}" TYPE FILE FILES "${scratch}/${name}")
endfunction()
