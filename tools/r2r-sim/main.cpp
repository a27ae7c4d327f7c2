// r2r-sim: simulate operations of the soft-landing relay controller (case study §5, §6) from a config file.
#include <cstdio>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "command.hpp"

int main(int argc, char** argv) {
  using namespace r2r::sim;
  CLI::App app{"r2r-sim: the simulator and experiment tool of the run-to-run soft-landing relay controller, on "
               "the built-in hybrid relay plant: one operation (operate, uncontrolled), a strategy adapting on one "
               "device (run), the case study's Monte Carlo (montecarlo, merge, sensitivity).",
               "r2r-sim"};
  app.set_version_flag("--version", R2R_VERSION_STRING);
  app.require_subcommand(1, 1);
  app.footer(std::string("Run 'r2r-sim SUBCOMMAND --help' for what each subcommand reads and writes.\n\n") +
             common_footer() + "\nmontecarlo and merge also exit 5 (incomplete) and montecarlo 130: see their --help.");

  std::vector<Registration> commands;
  for (Registrar registrar : registrars()) commands.push_back(registrar(app));

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "r2r-sim: error: %s\nRun with --help for more information.\n", e.what());
    return static_cast<int>(ExitCode::bad_input);
  }

  for (const Registration& c : commands) {
    if (!c.command->parsed()) continue;
    const Status s = c.run();
    if (!s.ok()) {
      std::string message = s.message;
      while (!message.empty() && message.back() == '\n') message.pop_back();
      std::fprintf(stderr, "r2r-sim %s: error: %s\n", c.command->get_name().c_str(), message.c_str());
    }
    return static_cast<int>(s.code);
  }
  return static_cast<int>(ExitCode::bad_input);  // unreachable: require_subcommand(1, 1)
}
