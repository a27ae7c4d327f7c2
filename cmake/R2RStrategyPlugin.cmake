# r2r_add_strategy_plugin(<id> SOURCES <file>... [LIBS <target>...] [OUTPUT_DIRECTORY <dir>] [NO_INSTALL])
#
# Builds the strategy plugin <id> the one way plugins are built, in the r2r tree and out of it
# (after find_package(r2r)):
#   - target r2r_strategy_<id>, a MODULE library named r2r_strategy_<id>.so (the loader's naming rule; the id
#     inside the table is what the host matches, the file name is what a scan looks at);
#   - linked to r2r::sdk (headers: the C ABI, the C++ adapter, the options reader; yaml-cpp; C++20) and LIBS;
#   - hidden visibility, and a version script exporting r2r_strategy_plugin_init only, so that two plugins
#     bundling different versions of a library never see each other;
#   - -Wl,-z,defs: an unresolved symbol is a link error, not a dlopen failure in the field (not under
#     R2R_SANITIZE, see below);
#   - written to OUTPUT_DIRECTORY, else ${R2R_PLUGIN_OUTPUT_DIRECTORY} (in the r2r tree: build/lib/r2r/plugins),
#     else ${CMAKE_CURRENT_BINARY_DIR};
#   - installed to ${R2R_PLUGIN_INSTALL_DIR} (component "plugins") unless NO_INSTALL. In the r2r tree that is
#     ${CMAKE_INSTALL_LIBDIR}/r2r/plugins; after find_package(r2r) it is where the installed r2rd and tools of
#     the r2r found search by default (its plugin directory r2r_PLUGIN_DIR, or r2r_LOCAL_PLUGIN_DIR for an r2r
#     under /usr, whose own directory is the package manager's), so that `cmake --install` of a plugin project
#     deploys it. Set R2R_PLUGIN_INSTALL_DIR to install elsewhere (then name it in R2R_PLUGIN_PATH);
#   - an install RUNPATH from the plugin directory to libr2r's, for plugins that link r2r::r2r.
include_guard(GLOBAL)
include(GNUInstallDirs)

set(_R2R_PLUGIN_VERSION_SCRIPT "${CMAKE_CURRENT_LIST_DIR}/r2r_strategy_plugin.map")
if(NOT DEFINED R2R_PLUGIN_INSTALL_DIR)
  set(R2R_PLUGIN_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/r2r/plugins")
endif()
if(NOT DEFINED R2R_LIBRARY_INSTALL_DIR)
  set(R2R_LIBRARY_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}")
endif()

# "$ORIGIN/<plugin dir to libdir>" when both are relative to one prefix or both absolute, else "".
function(_r2r_plugin_install_rpath out)
  set(dir "${R2R_PLUGIN_INSTALL_DIR}")
  set(lib "${R2R_LIBRARY_INSTALL_DIR}")
  set(rpath "")
  if(NOT IS_ABSOLUTE "${dir}" AND NOT IS_ABSOLUTE "${lib}")
    file(RELATIVE_PATH rel "/prefix/${dir}" "/prefix/${lib}")
    set(rpath "$ORIGIN/${rel}")
  elseif(IS_ABSOLUTE "${dir}" AND IS_ABSOLUTE "${lib}")
    file(RELATIVE_PATH rel "${dir}" "${lib}")
    set(rpath "$ORIGIN/${rel}")
  endif()
  set(${out} "${rpath}" PARENT_SCOPE)
endfunction()

function(r2r_add_strategy_plugin id)
  cmake_parse_arguments(ARG "NO_INSTALL" "OUTPUT_DIRECTORY" "SOURCES;LIBS" ${ARGN})
  # The loader's rule (r2r::is_valid_strategy_id), which the config's strategy.id follows too.
  string(LENGTH "${id}" id_length)
  if(NOT id MATCHES "^[a-z][a-z0-9_]*$" OR id_length GREATER 64)
    message(FATAL_ERROR "r2r_add_strategy_plugin: id '${id}' must match [a-z][a-z0-9_]* (at most 64 characters)")
  endif()
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "r2r_add_strategy_plugin(${id}): no SOURCES")
  endif()
  if(ARG_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "r2r_add_strategy_plugin(${id}): unexpected arguments ${ARG_UNPARSED_ARGUMENTS}")
  endif()
  if(NOT TARGET r2r::sdk)
    message(FATAL_ERROR "r2r_add_strategy_plugin(${id}): target r2r::sdk not found; call find_package(r2r) first")
  endif()

  set(target r2r_strategy_${id})
  if(ARG_OUTPUT_DIRECTORY)
    set(out "${ARG_OUTPUT_DIRECTORY}")
  elseif(DEFINED R2R_PLUGIN_OUTPUT_DIRECTORY)
    set(out "${R2R_PLUGIN_OUTPUT_DIRECTORY}")
  else()
    set(out "${CMAKE_CURRENT_BINARY_DIR}")
  endif()

  add_library(${target} MODULE ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE r2r::sdk ${ARG_LIBS})
  if(TARGET r2r_warnings)
    target_link_libraries(${target} PRIVATE r2r_warnings)
  endif()
  set_target_properties(${target} PROPERTIES
    PREFIX ""
    OUTPUT_NAME r2r_strategy_${id}
    SUFFIX ".so"
    LIBRARY_OUTPUT_DIRECTORY "${out}"
    C_VISIBILITY_PRESET hidden
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LINK_DEPENDS "${_R2R_PLUGIN_VERSION_SCRIPT}")
  target_link_options(${target} PRIVATE "LINKER:--version-script=${_R2R_PLUGIN_VERSION_SCRIPT}")
  # Under R2R_SANITIZE the plugin calls the sanitizer runtime, which clang links into the executable only, not
  # into shared libraries: those symbols are resolved by the host at dlopen(), so -z,defs would reject them.
  if(NOT R2R_SANITIZE)
    target_link_options(${target} PRIVATE "LINKER:-z,defs")
  endif()
  set_property(GLOBAL APPEND PROPERTY R2R_STRATEGY_PLUGIN_TARGETS ${target})
  _r2r_plugin_install_rpath(rpath)
  set_target_properties(${target} PROPERTIES INSTALL_RPATH "${rpath}")
  if(NOT ARG_NO_INSTALL)
    install(TARGETS ${target} LIBRARY DESTINATION "${R2R_PLUGIN_INSTALL_DIR}" COMPONENT plugins)
  endif()
endfunction()
