// r2rctl against a real r2rd (simulated relay, manual trigger): the global flags work before and after the
// subcommand; every command prints words or a table unless --json (which prints the daemon's JSON); history's
// limit is the daemon's; --instance resolves RUNDIR/NAME/control.sock; `status` has no stray blank line; and
// `r2rd --foreground` prints exactly the rows `r2rctl history` prints for the same operations.
#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

class R2rctl : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = config_from(source("configs/r2rd.yaml"), d_ / "r2rd.yaml",
                          {{"trigger: periodic", "trigger: manual"}, {"fsync: true", "fsync: false"}});
  }
  void start() {
    daemon_ = std::make_unique<Daemon>(d_, config_);
    daemon_->start();
    ASSERT_TRUE(daemon_->ready()) << daemon_->process.err();
  }
  void TearDown() override {
    if (daemon_) {
      daemon_->process.signal(SIGTERM);
      EXPECT_EQ(daemon_->process.wait(10), 0) << daemon_->process.err();
    }
  }
  // r2rctl with `args`, the socket given last (after the subcommand) unless `socket_first`.
  Finished ctl(std::vector<std::string> args, bool socket_first = false) {
    std::vector<std::string> argv{exe("r2rctl")};
    if (socket_first) argv.insert(argv.end(), {"--socket", daemon_->control().string()});
    argv.insert(argv.end(), args.begin(), args.end());
    if (!socket_first) argv.insert(argv.end(), {"--socket", daemon_->control().string()});
    return run(argv, d_.path());
  }

  TempDir d_;
  std::string config_;
  std::unique_ptr<Daemon> daemon_;
};

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

bool is_json_object(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  return !j.is_discarded() && j.is_object();
}

}  // namespace

TEST_F(R2rctl, GlobalFlagsAfterTheSubcommand) {
  start();
  ASSERT_EQ(ctl({"operate", "-n", "2"}).code, 0);
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"status", "--json"}, {"status", "-j"}, {"params", "--json", "--timeout", "5"}, {"history", "-n", "2", "-j"}}) {
    const Finished r = ctl(args);
    ASSERT_EQ(r.code, 0) << args[0] << ": " << r.err;
    EXPECT_TRUE(is_json_object(r.out)) << args[0] << ": " << r.out;
  }
  // Before the subcommand as always.
  const Finished before = ctl({"--json", "status"}, true);
  ASSERT_EQ(before.code, 0) << before.err;
  EXPECT_EQ(json::parse(before.out)["operations"]["durable"], 2);
  // Nested subcommands too.
  const Finished select = ctl({"strategy", "select", "r2r_dm", "--json"});
  ASSERT_EQ(select.code, 0) << select.err;
  EXPECT_EQ(json::parse(select.out)["selected"], "r2r_dm");
}

TEST_F(R2rctl, CommandsPrintWordsNotJson) {
  start();
  struct Case {
    std::vector<std::string> args;
    std::string starts;
  };
  for (const Case& c : std::vector<Case>{
           {{"pause"}, "paused: "},
           {{"resume"}, "resumed"},
           {{"save"}, "saved " + (daemon_->state() / "state").string() + " (0 operations)"},
           {{"strategy", "select", "r2r_dm", "-o", "impact=first"}, "strategy r2r_dm "},
           {{"reset"}, "alarm cleared (it was not active)"},
           {{"operate", "-n", "2", "--no-wait"}, "2 operations queued"}}) {
    const Finished r = ctl(c.args);
    ASSERT_EQ(r.code, 0) << c.args[0] << ": " << r.err;
    EXPECT_EQ(r.out.rfind(c.starts, 0), 0u) << c.args[0] << " printed:\n" << r.out;
    EXPECT_EQ(r.out.find('{'), std::string::npos) << c.args[0] << " printed JSON:\n" << r.out;
  }
  // The same replies as JSON with --json.
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{{"pause"}, {"resume"}, {"save"}}) {
    const Finished r = ctl({args[0], "--json"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_TRUE(is_json_object(r.out)) << r.out;
  }
}

TEST_F(R2rctl, HistoryHasOneLimit) {
  start();
  ASSERT_EQ(ctl({"operate", "-n", "3"}).code, 0);
  const Finished most = ctl({"history", "-n", "5000", "--json"});
  ASSERT_EQ(most.code, 0) << most.err;
  EXPECT_EQ(json::parse(most.out)["operations"].size(), 3u);  // all there are
  const Finished beyond = ctl({"history", "-n", "5001"});
  EXPECT_EQ(beyond.code, 2);
  EXPECT_NE(beyond.err.find("5000"), std::string::npos) << beyond.err;
  // The daemon draws the line at the same place.
  const Finished at = ctl({"call", "history", R"({"n": 5000})"});
  EXPECT_EQ(at.code, 0) << at.err;
  const Finished over = ctl({"call", "history", R"({"n": 5001})"});
  EXPECT_EQ(over.code, 1);
  EXPECT_NE(over.err.find("InvalidParameter"), std::string::npos) << over.err;
  EXPECT_NE(over.err.find("5000"), std::string::npos) << over.err;
  // And the protocol reference says so.
  EXPECT_NE(read_text(source("docs/daemon.md")).find("| `history` | `n` (1 .. 5000"), std::string::npos);
}

TEST_F(R2rctl, StatusHasNoBlankLines) {
  // Options of two keys: a multi-line YAML value in the table.
  config_ = config_from(source("configs/r2rd.yaml"), d_ / "r2rd-dm.yaml",
                        {{"trigger: periodic", "trigger: manual"},
                         {"fsync: true", "fsync: false"},
                         {"id: nelder_mead", "id: r2r_dm\n  options:\n    impact: first\n    tol_x: 1.0e-10\n "}});
  start();
  for (int ops : {0, 2}) {
    if (ops > 0) {
      ASSERT_EQ(ctl({"operate", "-n", std::to_string(ops)}).code, 0);
    }
    const Finished r = ctl({"status"});
    ASSERT_EQ(r.code, 0) << r.err;
    EXPECT_EQ(r.out.find("\n\n"), std::string::npos) << r.out;
    EXPECT_NE(r.out.front(), '\n') << r.out;
    EXPECT_EQ(r.out.back(), '\n');
    EXPECT_NE(r.out.find("impact: first; tol_x: 1.0e-10"), std::string::npos) << r.out;
    for (const std::string& line : split_lines(r.out)) EXPECT_FALSE(line.empty()) << r.out;
  }
}

TEST_F(R2rctl, InstanceNamesASocketInTheRuntimeDirectory) {
  const std::string rundir = (d_ / "run").string();
  const Finished none = run({exe("r2rctl"), "--runtime-dir", rundir, "-i", "relay7", "status"}, d_.path());
  EXPECT_EQ(none.code, 3);
  EXPECT_NE(none.err.find(rundir + "/relay7/control.sock"), std::string::npos) << none.err;
  const Finished bad = run({exe("r2rctl"), "--instance", "../etc", "status"}, d_.path());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("not an instance name"), std::string::npos) << bad.err;
  const Finished both = run({exe("r2rctl"), "--instance", "a", "--socket", "/x.sock", "status"}, d_.path());
  EXPECT_EQ(both.code, 2) << both.err;
  // A daemon on RUNDIR/control.sock is the unnamed one; list shows it as "-".
  fs::create_directories(d_ / "run");
  Process daemon;
  daemon.start({exe("r2rd"), "--config", config_, "--state-dir", (d_ / "state").string(), "--socket",
                (d_ / "run/control.sock").string()},
               d_ / "r2rd.out", d_ / "r2rd.err");
  ASSERT_TRUE(wait_until([&] { return fs::exists(d_ / "run/control.sock"); }, 10)) << daemon.err();
  const Finished list = run({exe("r2rctl"), "--runtime-dir", rundir, "list", "--json"}, d_.path());
  ASSERT_EQ(list.code, 0) << list.err;
  const json l = json::parse(list.out);
  ASSERT_EQ(l.size(), 1u) << list.out;
  EXPECT_EQ(l[0]["instance"], "-");
  EXPECT_EQ(l[0]["pid"], daemon.pid());
  const Finished status = run({exe("r2rctl"), "--runtime-dir", rundir, "status"}, d_.path());
  EXPECT_EQ(status.code, 0) << status.err;
  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(10), 0) << daemon.err();
}

TEST_F(R2rctl, ForegroundPrintsTheRowsOfHistory) {
  // Three operations in the foreground, then the same state directory served with a manual trigger: history's
  // table of those operations is, line for line, what --foreground printed.
  Daemon fg(d_, config_);
  const Finished printed =
      run({exe("r2rd"), "--config", config_, "--state-dir", fg.state().string(), "--socket", fg.control().string(),
           "--driver-socket", fg.driver().string(), "--trigger", "continuous", "--operations", "3", "--foreground"},
          d_.path(), 60);
  ASSERT_EQ(printed.code, 0) << printed.err;
  start();
  const Finished table = ctl({"history", "-n", "3", "--from", "1"});
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_EQ(printed.out, table.out);
  EXPECT_NE(table.out.find("closed"), std::string::npos) << table.out;
  EXPECT_EQ(std::count(table.out.begin(), table.out.end(), '\n'), 4) << table.out;
}
