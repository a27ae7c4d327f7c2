# Manual pages of the installed programs, made from their own --help and --version by help2man (Debian's
# help2man), so that a page never says other than the program: r2rd(8), r2rctl(1), r2r-sim(1),
# r2r-fake-driver(1), r2r-driver-check(1). Each page adds a SEE ALSO with the installed documentation. Built with the programs (target
# r2r_man_pages, part of ALL) and installed into <prefix>/share/man; without help2man there are no pages (a
# configure message says so).
include_guard(GLOBAL)

find_program(R2R_HELP2MAN help2man)
if(NOT R2R_HELP2MAN)
  message(STATUS "help2man not found: no manual pages (scripts/setup.sh installs it)")
  return()
endif()

set(_man_dir "${PROJECT_BINARY_DIR}/man")
set(_pages)
foreach(entry "r2rd;8;daemon;the run-to-run soft-landing relay controller daemon"
              "r2rctl;1;daemon;control and watch r2rd through its control socket"
              "r2r-fake-driver;1;daemon;a relay driver process on the simulated relay"
              "r2r-sim;1;tools;the simulator and experiment tool of r2r"
              "r2r-driver-check;1;sdk;check a relay driver against the r2rd driver protocol")
  list(GET entry 0 _prog)
  list(GET entry 1 _section)
  list(GET entry 2 _component)
  list(GET entry 3 _name)
  set(_include "${_man_dir}/${_prog}.h2m")
  file(WRITE "${_include}"
       "[SEE ALSO]\nr2rd(8), r2rctl(1), r2r-sim(1), r2r-fake-driver(1); the documentation in\n"
       "/usr/share/doc/r2r (daemon.md: the daemon, its config section, operations; config.md: the config file;\n"
       "driver-protocol.md; plugin-guide.md) and its example configs in /usr/share/doc/r2r/examples.\n")
  set(_page "${_man_dir}/${_prog}.${_section}")
  add_custom_command(OUTPUT "${_page}.gz"
    COMMAND "${R2R_HELP2MAN}" --no-info --no-discard-stderr --section=${_section} --name=${_name}
            --include=${_include} --output=${_page} $<TARGET_FILE:${_prog}>
    COMMAND gzip -9nf "${_page}"
    DEPENDS ${_prog} "${_include}"
    COMMENT "help2man ${_prog}" VERBATIM)
  list(APPEND _pages "${_page}.gz")
  install(FILES "${_page}.gz" DESTINATION "${CMAKE_INSTALL_MANDIR}/man${_section}" COMPONENT ${_component})
endforeach()
add_custom_target(r2r_man_pages ALL DEPENDS ${_pages})
