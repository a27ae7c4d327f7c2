// Running the built r2r-sim as a separate process in a scratch directory, for the tests of `r2r-sim run`.
#pragma once

#include "support/tool_process.hpp"

#ifndef R2R_SIM_EXE
#error "R2R_SIM_EXE must name the r2r-sim executable"
#endif

namespace r2r::test {

namespace fs = std::filesystem;
using testing::gnuplot_on_path;
using testing::is_png;
using testing::read_text;
using testing::shell_quote;
using testing::split;
using testing::ToolRun;

class SimProcess : public testing::ToolTest {
 protected:
  // r2r-sim with `args`, optionally under `env` ("NAME=value ...").
  ToolRun run(const std::vector<std::string>& args, const std::string& env = "") { return run_exe(R2R_SIM_EXE, args, env); }
};

}  // namespace r2r::test
