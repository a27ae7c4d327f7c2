#include "command.hpp"

#include <string>

namespace r2r::sim {

const std::vector<Registrar>& registrars() {
  static const std::vector<Registrar> list{register_operate,    register_uncontrolled, register_run,
                                              register_montecarlo, register_merge,        register_sensitivity,
                                              register_export,     register_robustness};
  return list;
}

namespace {

const char* const kExitCodes =
    "Exit codes:\n"
    "  0  success (also when gnuplot is missing: the PNG is skipped with a warning)\n"
    "  1  internal error (the simulator refused the voltage profile)\n"
    "  2  bad input: a flag, the config file (the loader's messages name file:line and key)\n"
    "  3  infeasible theta-hat: the flatness inversion fails at a sample (printed); nothing is written\n"
    "  4  I/O error: an output file could not be written (named); no output files are left behind\n";

const char* const kConventions =
    "Output is atomic: each file is written to DIR/.NAME.tmp, synced, then renamed into place only after\n"
    "every file was written; on any failure the temporaries are removed. DIR is created when missing.\n"
    "Units are SI throughout (s, V, A, m, m/s, Wb, Ohm) unless a name says otherwise.";

}  // namespace

const char* common_footer() {
  static const std::string footer = std::string(kExitCodes) + kConventions;
  return footer.c_str();
}

const char* common_conventions() { return kConventions; }

}  // namespace r2r::sim
