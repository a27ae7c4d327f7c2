# fuzz/: libFuzzer harnesses of the parsers that take bytes from outside (docs/reliability.md, "Fuzzing").
#
# Every harness (<target>_fuzz.cpp, or strategy_state_fuzz.cpp once per plugin) defines LLVMFuzzerTestOneInput
# and is built twice:
#   - always, with any compiler: fuzz_replay_<target>, the harness with replay_main.cpp, registered as the
#     ctest test fuzz_replay.<target> (label "fuzz") over corpus/<target> and regressions/<target>, so that
#     the seeds and every crash ever found run in the normal suite (and under the sanitizer presets);
#   - with R2R_FUZZ=ON (clang): fuzz_<target>, linked with libFuzzer (-fsanitize=fuzzer), the code under test
#     compiled with coverage instrumentation (cmake/R2RFuzz.cmake). scripts/fuzz.sh runs them.
# Executables go to build/fuzz; plugins are found from there as from build/bin (../lib/r2r/plugins).

set(R2R_FUZZ_STRATEGIES nelder_mead r2r_dm nlopt ceres subspace)
set(_fuzz_out ${PROJECT_BINARY_DIR}/fuzz)

if(R2R_FUZZ)
  # Coverage feedback from the code under test (not from gtest, tools or the bench). Plugins then reference
  # the coverage callbacks, which the fuzzer executable provides at dlopen time: -z,undefs overrides the
  # plugins' -z,defs for these builds only.
  foreach(t r2r r2rd_protocol r2rd_core)
    target_compile_options(${t} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
  foreach(id IN LISTS R2R_FUZZ_STRATEGIES)
    target_compile_options(r2r_strategy_${id} PRIVATE -fsanitize=fuzzer-no-link)
    target_link_options(r2r_strategy_${id} PRIVATE "LINKER:-z,undefs")
  endforeach()
endif()

# r2r_add_fuzz_target(<target> SOURCES <file>... LIBS <lib>... [DEFINITIONS <def>...] [DEPENDS <target>...])
function(r2r_add_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;DEFINITIONS;DEPENDS" ${ARGN})
  # The harness compiled once, linked into both executables.
  add_library(fuzz_harness_${name} OBJECT ${ARG_SOURCES})
  target_include_directories(fuzz_harness_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_harness_${name} PRIVATE r2r_warnings ${ARG_LIBS})
  target_compile_definitions(fuzz_harness_${name} PRIVATE ${ARG_DEFINITIONS})
  if(R2R_FUZZ)
    target_compile_options(fuzz_harness_${name} PRIVATE -fsanitize=fuzzer-no-link)
  endif()

  add_executable(fuzz_replay_${name} replay_main.cpp)
  target_link_libraries(fuzz_replay_${name} PRIVATE fuzz_harness_${name} r2r_warnings ${ARG_LIBS})
  set_target_properties(fuzz_replay_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_fuzz_out})
  if(ARG_DEPENDS)
    add_dependencies(fuzz_replay_${name} ${ARG_DEPENDS})
  endif()
  set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  endif()
  add_test(NAME fuzz_replay.${name} COMMAND fuzz_replay_${name} ${inputs})
  set_tests_properties(fuzz_replay.${name} PROPERTIES LABELS fuzz)

  if(R2R_FUZZ)
    add_executable(fuzz_${name} $<TARGET_OBJECTS:fuzz_harness_${name}>)
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(fuzz_${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_fuzz_out})
    if(ARG_DEPENDS)
      add_dependencies(fuzz_${name} ${ARG_DEPENDS})
    endif()
  endif()
endfunction()

r2r_add_fuzz_target(config SOURCES config_fuzz.cpp LIBS r2rd_core)
r2r_add_fuzz_target(control SOURCES control_fuzz.cpp LIBS r2rd_core
  DEPENDS r2r_strategy_nelder_mead r2r_strategy_r2r_dm r2r_strategy_nlopt r2r_strategy_ceres r2r_strategy_subspace)
r2r_add_fuzz_target(driver_protocol SOURCES driver_protocol_fuzz.cpp LIBS r2rd_protocol)
r2r_add_fuzz_target(state_file SOURCES state_file_fuzz.cpp LIBS r2rd_core)
r2r_add_fuzz_target(r2rctl_reply SOURCES r2rctl_reply_fuzz.cpp LIBS r2rctl_core)
r2r_add_fuzz_target(history SOURCES history_fuzz.cpp LIBS r2rd_core)
foreach(id IN LISTS R2R_FUZZ_STRATEGIES)
  r2r_add_fuzz_target(strategy_state_${id} SOURCES strategy_state_fuzz.cpp LIBS r2rd_core
    DEFINITIONS R2R_FUZZ_STRATEGY_ID="${id}" DEPENDS r2r_strategy_${id})
endforeach()

# The generator of corpus/driver_protocol (see the file); not a test.
add_executable(fuzz_seed_driver_protocol driver_protocol_seeds.cpp)
target_link_libraries(fuzz_seed_driver_protocol PRIVATE r2rd_protocol r2r_warnings)
set_target_properties(fuzz_seed_driver_protocol PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${_fuzz_out})
