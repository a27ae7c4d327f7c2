// The out-of-tree example plugin (sdk/examples/strategy_example, built against the installed SDK by the ctest
// fixture example_plugin_build of tests/plugins) found through R2R_PLUGIN_PATH and run by `r2r-sim run`.
#include <string>
#include <vector>

#include "sim_process.hpp"

#ifndef R2R_EXAMPLE_PLUGIN_DIR
#error "R2R_EXAMPLE_PLUGIN_DIR must name the example's plugin directory"
#endif

namespace r2r {
namespace {

namespace fs = std::filesystem;

class RunExamplePlugin : public test::SimProcess {};

TEST_F(RunExamplePlugin, RunsThroughPluginPath) {
  ASSERT_TRUE(fs::exists(fs::path(R2R_EXAMPLE_PLUGIN_DIR) / "r2r_strategy_coordinate_search.so"))
      << "build it first: scripts/build-example-plugin.sh (ctest fixture example_plugin_build)";
  const fs::path out = tmp_ / "out";
  const test::ToolRun r = run({"run", "--config", std::string(R2R_SOURCE_DIR) + "/configs/nominal.yaml", "--strategy",
                               "coordinate_search", "--seed", "1", "--device-index", "0", "--operations", "40",
                               "--out", out.string(), "--no-plot", "--quiet"},
                              "R2R_PLUGIN_PATH=" + test::shell_quote(R2R_EXAMPLE_PLUGIN_DIR));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = test::split(test::read_text(out / "operations.csv"), '\n');
  EXPECT_EQ(lines.size(), 42u);
  EXPECT_NE(test::read_text(out / "summary.json").find("coordinate_search"), std::string::npos);
}

TEST_F(RunExamplePlugin, UnknownWithoutPluginPath) {
  const test::ToolRun r = run({"run", "--config", std::string(R2R_SOURCE_DIR) + "/configs/nominal.yaml", "--strategy",
                               "coordinate_search", "--operations", "2", "--out", (tmp_ / "out").string()},
                              "R2R_PLUGIN_PATH=");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("R2R_PLUGIN_PATH"), std::string::npos) << r.err;  // the loader's hint
}

}  // namespace
}  // namespace r2r
