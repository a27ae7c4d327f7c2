// How a subcommand plugs into r2r-sim: one file per subcommand defines a registrar that adds its CLI11
// subcommand (flags, help) to the app and returns what to run when that subcommand was chosen.
//
// Adding a subcommand `foo`:
//   1. tools/r2r-sim/cmd_foo.cpp defines `Registration register_foo(CLI::App& app)` (see cmd_uncontrolled.cpp);
//   2. declare it below and append it to the list in commands.cpp;
//   3. add cmd_foo.cpp to tools/r2r-sim/CMakeLists.txt.
#pragma once

#include <functional>
#include <vector>

#include <CLI/CLI.hpp>

#include "status.hpp"

namespace r2r::sim {

struct Registration {
  CLI::App* command = nullptr;   // the subcommand added to the app
  std::function<Status()> run;   // called after a successful parse when `command` was chosen
};

using Registrar = Registration (*)(CLI::App& app);

Registration register_operate(CLI::App& app);
Registration register_uncontrolled(CLI::App& app);
Registration register_montecarlo(CLI::App& app);
Registration register_merge(CLI::App& app);
Registration register_sensitivity(CLI::App& app);
Registration register_robustness(CLI::App& app);
Registration register_run(CLI::App& app);
Registration register_export(CLI::App& app);

// Every subcommand, in the order of the help.
const std::vector<Registrar>& registrars();

// The footer shared by every --help: exit codes and conventions.
const char* common_footer();
// The conventions alone, for a subcommand that lists its own exit codes (montecarlo, merge).
const char* common_conventions();

}  // namespace r2r::sim
