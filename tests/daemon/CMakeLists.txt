# tests/daemon: r2rd, r2rctl and r2r-fake-driver. Unit tests of the daemon's pieces in-process, and process
# tests that run the real binaries in scratch directories (tmpfs when available) and talk to them over their
# sockets, as an operator, a driver and systemd would.
set(_r2rd_test_defs R2R_BINARY_DIR="${PROJECT_BINARY_DIR}" R2R_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  R2R_VERSION_TEST="${PROJECT_VERSION}")

r2r_add_test(r2rd_protocol_test SOURCES driver_protocol_test.cpp LIBS r2rd_protocol LABELS daemon)
r2r_add_test(r2rd_unit_test
  SOURCES state_store_test.cpp history_store_test.cpp history_integrity_test.cpp daemon_options_test.cpp
          driver_chain_test.cpp
  LIBS r2rd_core nlohmann_json::nlohmann_json LABELS daemon)
target_compile_definitions(r2rd_unit_test PRIVATE ${_r2rd_test_defs})

r2r_add_test(r2rd_process_test
  SOURCES end_to_end_test.cpp fault_injection_test.cpp crash_test.cpp control_protocol_test.cpp deadline_test.cpp
          lifecycle_test.cpp signal_test.cpp systemd_test.cpp security_test.cpp flux_actuation_test.cpp
          closed_reading_test.cpp front_ends_test.cpp hardening_test.cpp driver_checks_test.cpp
  LIBS r2rd_core nlohmann_json::nlohmann_json LABELS daemon)
target_compile_definitions(r2rd_process_test PRIVATE ${_r2rd_test_defs})
# flux_actuation_test and front_ends_test compare r2rd's records with r2r-sim run's.
add_dependencies(r2rd_process_test r2rd r2rctl r2r-fake-driver r2r-sim r2r_strategy_nelder_mead r2r_strategy_r2r_dm)

# A full or read-only state directory: its own executable, because it enters a private mount namespace first
# (its main()) to mount a small tmpfs per test; it needs root and skips otherwise.
r2r_add_test(r2rd_disk_fault_test SOURCES disk_fault_test.cpp LIBS r2rd_core nlohmann_json::nlohmann_json
  LABELS daemon)
target_compile_definitions(r2rd_disk_fault_test PRIVATE ${_r2rd_test_defs})
add_dependencies(r2rd_disk_fault_test r2rd r2r-fake-driver r2r_strategy_nelder_mead)

# Containment of a misbehaving strategy plugin (the fixture of tests/plugins/fixtures/faulty.cpp).
r2r_add_test(r2rd_plugin_fault_test SOURCES plugin_fault_test.cpp LIBS nlohmann_json::nlohmann_json LABELS daemon)
target_compile_definitions(r2rd_plugin_fault_test PRIVATE ${_r2rd_test_defs}
  R2R_FAULTY_PLUGIN_DIR="${PROJECT_BINARY_DIR}/tests/plugins/fixtures/faulty")
add_dependencies(r2rd_plugin_fault_test r2rd r2r_strategy_fixture_faulty)

# libr2r-driver and its C example driver against r2rd.
r2r_add_test(r2r_driver_library_test SOURCES driver_library_test.cpp LIBS r2r-driver nlohmann_json::nlohmann_json
  LABELS daemon)
target_compile_definitions(r2r_driver_library_test PRIVATE ${_r2rd_test_defs})
add_dependencies(r2r_driver_library_test r2rd r2r-example-coil-driver r2r_strategy_nelder_mead r2r_strategy_r2r_dm)

# r2r-driver-check on r2r-fake-driver (clean and with each seeded fault), the C and Python examples; the Python
# binding's example against r2rd.
r2r_add_test(r2r_driver_sdk_test SOURCES driver_sdk_test.cpp LIBS nlohmann_json::nlohmann_json LABELS daemon)
target_compile_definitions(r2r_driver_sdk_test PRIVATE ${_r2rd_test_defs})
add_dependencies(r2r_driver_sdk_test r2rd r2r-fake-driver r2r-driver r2r-example-coil-driver r2r-driver-check
  r2r_strategy_nelder_mead)
