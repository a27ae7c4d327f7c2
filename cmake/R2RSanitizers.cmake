# R2R_SANITIZE: build every target of the tree with a sanitizer (CI runs the suite under each).
#   ""                   no sanitizer (the default)
#   "address;undefined"  AddressSanitizer (with LeakSanitizer) + UndefinedBehaviorSanitizer
#   "thread"             ThreadSanitizer
# Included before any target is defined: the flags are directory-wide, so every library, plugin, tool and test
# gets them. Plugins are dlopen()ed by the host and must be instrumented like it (ASan checks every access of
# the process against one shadow memory; TSan needs every synchronisation of the process).
# -fno-sanitize-recover=all: an undefined behaviour ends the process with an error, so it fails its test
# instead of printing a line nobody reads.
# Use clang (CMakePresets.json: presets asan, tsan) or gcc; the flags are common to both.
include_guard(GLOBAL)

set(R2R_SANITIZE "" CACHE STRING "Sanitizers to build with: \"\", \"address;undefined\" or \"thread\"")
set_property(CACHE R2R_SANITIZE PROPERTY STRINGS "" "address;undefined" "thread")

if(R2R_SANITIZE STREQUAL "")
  return()
endif()
if(NOT R2R_SANITIZE STREQUAL "address;undefined" AND NOT R2R_SANITIZE STREQUAL "thread")
  message(FATAL_ERROR "R2R_SANITIZE='${R2R_SANITIZE}' is not supported: use \"\" (none), "
                      "\"address;undefined\" (ASan + UBSan) or \"thread\" (TSan)")
endif()

list(JOIN R2R_SANITIZE "," _r2r_sanitizers)
message(STATUS "r2r: building with -fsanitize=${_r2r_sanitizers}")
add_compile_options(-fsanitize=${_r2r_sanitizers} -fno-omit-frame-pointer -fno-sanitize-recover=all)
add_link_options(-fsanitize=${_r2r_sanitizers} -fno-sanitize-recover=all)

# r2r_thread_tests: the test executables the ThreadSanitizer job runs (ctest labels "daemon" and "threads"):
# every target of tests/daemon and montecarlo_cli_test (r2r-sim montecarlo's thread pool), with what they run.
# The tsan build preset builds this target only, not the whole tree. Defined at the end of the configure step,
# once tests/ has defined its targets.
function(_r2r_define_thread_tests)
  add_custom_target(r2r_thread_tests)
  if(EXISTS "${PROJECT_SOURCE_DIR}/tests/daemon/CMakeLists.txt" AND R2R_BUILD_TESTS)
    get_property(_targets DIRECTORY "${PROJECT_SOURCE_DIR}/tests/daemon" PROPERTY BUILDSYSTEM_TARGETS)
    if(_targets)
      add_dependencies(r2r_thread_tests ${_targets})
    endif()
  endif()
  if(TARGET montecarlo_cli_test)
    add_dependencies(r2r_thread_tests montecarlo_cli_test)
  endif()
endfunction()
if(R2R_SANITIZE STREQUAL "thread")
  cmake_language(DEFER DIRECTORY "${PROJECT_SOURCE_DIR}" CALL _r2r_define_thread_tests)
endif()
