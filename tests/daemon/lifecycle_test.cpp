// The daemon's life: --help, config errors with file:line, SIGTERM (finish, save, exit 0), SIGHUP (reload at
// the boundary; a broken file keeps the running config), a refused state file and --reset-state, one daemon per
// state directory, the alarm with its safe profile and `reset`, real time on request.
#include <cmath>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

std::string test_config(TempDir& d, const std::vector<std::pair<std::string, std::string>>& more = {}) {
  std::vector<std::pair<std::string, std::string>> r{{"fsync: true ", "fsync: false"}, kPatient};
  r.insert(r.end(), more.begin(), more.end());
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", r);
}

}  // namespace

TEST(Lifecycle, HelpIsHonest) {
  TempDir d;
  const Finished r = run({exe("r2rd"), "--help"}, d.path());
  EXPECT_EQ(r.code, 0);
  for (const char* flag : {"--config", "--state-dir", "--socket", "--driver-socket", "--plant", "--operations",
                           "--reset-state", "--foreground", "--check", "SIGHUP", "Exit codes", "never forks"})
    EXPECT_NE(r.out.find(flag), std::string::npos) << flag;
  const Finished ctl = run({exe("r2rctl"), "--help"}, d.path());
  EXPECT_EQ(ctl.code, 0);
  for (const char* cmd : {"status", "params", "history", "strategy", "pause", "resume", "operate", "reset", "save",
                          "watch", "--json"})
    EXPECT_NE(ctl.out.find(cmd), std::string::npos) << cmd;
  const Finished drv = run({exe("r2r-fake-driver"), "--help"}, d.path());
  EXPECT_EQ(drv.code, 0);
  for (const char* flag : {"--timeout-at", "--disconnect-at", "--nan-at", "--short-at", "--protocol-version",
                           "--duplicate-at"})
    EXPECT_NE(drv.out.find(flag), std::string::npos) << flag;
}

TEST(Lifecycle, ConfigErrorsNameFileAndLine) {
  TempDir d;
  const std::string bad = config_from(source("configs/r2rd.yaml"), d / "bad.yaml", {{"    rate: 20", "    rte: 20"}});
  const Finished r = run({exe("r2rd"), "--config", bad, "--check"}, d.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("bad.yaml:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("daemon.sim.rte: unknown key; did you mean 'rate'?"), std::string::npos) << r.err;
  const Finished ok = run({exe("r2rd"), "--config", source("configs/r2rd.yaml").string(), "--check"}, d.path());
  EXPECT_EQ(ok.code, 0) << ok.err;
}

namespace {

// The `file:line:column: key: message` lines of r2rd's stderr that name `key`.
std::vector<std::string> error_lines(const std::string& err, const std::string& file) {
  std::vector<std::string> out;
  std::istringstream in(err);
  for (std::string l; std::getline(in, l);)
    if (l.find(file + ":") != std::string::npos) out.push_back(l);
  return out;
}

int line_of(const std::string& error_line, const std::string& file) {
  const auto at = error_line.find(file + ":");
  return std::atoi(error_line.c_str() + at + file.size() + 1);
}

}  // namespace

TEST(Lifecycle, CheckRefusesWhatTheStartRefuses) {
  // --check loads the strategy plugin, hands it its options and resolves the group, as the start does: each
  // of these passed --check and then failed to start (the start's message for the options had no file:line).
  TempDir d;
  struct Case {
    const char* name;
    std::vector<std::pair<std::string, std::string>> replace;
    const char* key;
  };
  const std::vector<Case> cases{
      {"unknown strategy", {{"  id: nelder_mead", "  id: no_such_strategy"}}, "strategy.id"},
      {"refused options", {{"  id: nelder_mead", "  id: nelder_mead\n  options: {no_such_option: 1}\n  #"}},
       "strategy.options"},
      {"unknown group", {{"    # group: r2r ", "    group: no_such_group_r2r "}}, "daemon.control.group"},
      // The safety alarm counts the readings: never through the strategy's θ̂.
      {"profile reading", {{"mapping: stops ", "reading: profile\nmapping: stops "}}, "reading"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const std::string file = "case.yaml";
    const std::string config = config_from(source("configs/r2rd.yaml"), d / file, c.replace);
    const Finished check = run({exe("r2rd"), "--config", config, "--check"}, d.path());
    EXPECT_EQ(check.code, 2) << check.out << check.err;
    const auto lines = error_lines(check.err, file);
    ASSERT_EQ(lines.size(), 1u) << check.err;
    EXPECT_NE(lines[0].find(std::string(c.key) + ": "), std::string::npos) << lines[0];
    EXPECT_GT(line_of(lines[0], file), 0) << lines[0];
    // The start refuses it with the same message, before it touches the state directory.
    const Finished start = run({exe("r2rd"), "--config", config, "--state-dir", (d / "state").string(), "--socket",
                                (d / "c.sock").string(), "--operations", "1"},
                               d.path());
    EXPECT_EQ(start.code, 2) << start.err;
    EXPECT_NE(start.err.find(lines[0].substr(lines[0].find(file))), std::string::npos) << start.err;
    EXPECT_FALSE(fs::exists(d / "state")) << "the state directory was touched";
  }
  const std::string identified = config_from(source("configs/r2rd.yaml"), d / "identified.yaml",
                                             {{"mapping: stops ", "reading: identified\nmapping: stops "}});
  const Finished ok = run({exe("r2rd"), "--config", identified, "--check"}, d.path());
  EXPECT_EQ(ok.code, 0) << ok.err;
}

TEST(Lifecycle, ConfigErrorsComeInOnePassSortedByLine) {
  // A core section's error used to hide the daemon section's: all of them, in the file's order, at once.
  TempDir d;
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "many.yaml",
                                         {{"  bounds: [0.5, 2.0]", "  bounds: [2.0, 0.5]"},
                                          {"    max_clients: 16", "    max_clients: 0"},
                                          {"    rate: 20 ", "    rate: -5 "},
                                          {"    level: info", "    level: loud"}});
  const Finished r = run({exe("r2rd"), "--config", config, "--check"}, d.path());
  EXPECT_EQ(r.code, 2);
  const auto lines = error_lines(r.err, "many.yaml");
  ASSERT_GE(lines.size(), 4u) << r.err;
  for (const char* key : {"strategy.bounds", "daemon.control.max_clients", "daemon.sim.rate", "daemon.log.level"})
    EXPECT_NE(r.err.find(key), std::string::npos) << key << " missing in\n" << r.err;
  for (std::size_t k = 1; k < lines.size(); ++k)
    EXPECT_LE(line_of(lines[k - 1], "many.yaml"), line_of(lines[k], "many.yaml")) << r.err;
}

TEST(Lifecycle, AConfigThatIsNotUtf8IsSaidToBe) {
  TempDir d;
  const std::string text = read_text(source("configs/r2rd.yaml"));
  // As an editor saves "Unicode" on some systems: UTF-16 little-endian with a byte order mark.
  std::string utf16 = "\xff\xfe";
  for (char ch : text) utf16 += std::string(1, ch) + std::string(1, '\0');  // ASCII of the file is enough here
  write_text(d / "utf16.yaml", utf16);
  Finished r = run({exe("r2rd"), "--config", (d / "utf16.yaml").string(), "--check"}, d.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("utf16.yaml:1:1: not UTF-8"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("UTF-16"), std::string::npos) << r.err;
  // A Latin-1 byte in a comment on line 3: its position.
  std::string latin1 = text;
  const auto third = latin1.find('\n', latin1.find('\n') + 1) + 1;
  latin1.insert(third, "# caf\xe9\n");
  write_text(d / "latin1.yaml", latin1);
  r = run({exe("r2rd"), "--config", (d / "latin1.yaml").string(), "--check"}, d.path());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("latin1.yaml:3:6: not UTF-8: byte 0xe9"), std::string::npos) << r.err;
}

TEST(Lifecycle, APauseSurvivesARestartUntilResumed) {
  // An operator who paused the relay expects it to stay paused after a crash or a reboot.
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--rate", "100"});
  ASSERT_TRUE(daemon.ready());
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() >= 5; }, 10));
  const json paused = c.result("pause");
  EXPECT_TRUE(paused["saved"].get<bool>()) << paused.dump();
  // Killed, not stopped: the pause must be on disk already.
  daemon.process.signal(SIGKILL);
  ASSERT_EQ(daemon.process.wait(10), 128 + SIGKILL);
  for (int life = 0; life < 2; ++life) {
    daemon.start({"--rate", "100"});
    Control c2;
    ASSERT_TRUE(c2.connect(daemon.control())) << daemon.process.err();
    const json st = c2.result("status");
    EXPECT_EQ(st["state"], "paused") << st.dump(1);
    EXPECT_TRUE(st["paused"]["active"].get<bool>());
    EXPECT_TRUE(st["paused"]["since"].is_number()) << st["paused"].dump();
    const Finished table = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path());
    EXPECT_NE(table.out.find("stays paused across restarts"), std::string::npos) << table.out;
    EXPECT_NE(daemon.process.err().find("paused (as saved in"), std::string::npos) << daemon.process.err();
    daemon.process.signal(SIGTERM);  // the second life: a clean stop keeps it too
    ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  }
  const std::size_t durable = history_on_disk(daemon.state()).size();
  daemon.start({"--rate", "100"});
  Control c3;
  ASSERT_TRUE(c3.connect(daemon.control())) << daemon.process.err();
  EXPECT_EQ(c3.result("status")["operations"]["durable"].get<std::size_t>(), durable) << "no operation while paused";
  EXPECT_FALSE(c3.result("resume")["paused"].get<bool>());
  ASSERT_TRUE(wait_until(
      [&] { return c3.result("status")["operations"]["durable"].get<std::size_t>() >= durable + 5; }, 10));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);
  daemon.start({"--trigger", "manual"});
  Control c4;
  ASSERT_TRUE(c4.connect(daemon.control())) << daemon.process.err();
  EXPECT_EQ(c4.result("status")["state"], "running") << "resumed is saved too";
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(Lifecycle, AHistoryLineDamagedInTheMiddleIsQuarantinedNotCut) {
  // Only a torn last line is what a crash leaves: one unreadable line in the middle used to take every
  // committed record after it along when the start cut the file there.
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  ASSERT_TRUE(c.call("operate", {{"n", 30}}, 60).contains("result"));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);
  const fs::path segment = daemon.state() / "history" / "000000000001.jsonl";
  std::string text = read_text(segment);
  std::size_t at = 0;
  for (int k = 0; k < 9; ++k) at = text.find('\n', at) + 1;  // the start of record 10
  text.replace(at, 20, std::string(20, '#'));
  write_text(segment, text);
  const std::string damaged = text;

  daemon.start({"--trigger", "manual"});
  Control c2;
  ASSERT_TRUE(c2.connect(daemon.control())) << daemon.process.err();
  EXPECT_EQ(c2.result("status")["operations"]["durable"], 30);
  const json h = c2.result("history", {{"n", 100}});
  std::vector<std::int64_t> ks;
  for (const auto& r : h["operations"]) ks.push_back(r["k"].get<std::int64_t>());
  ASSERT_EQ(ks.size(), 29u) << h.dump();
  EXPECT_EQ(ks[8], 9);
  EXPECT_EQ(ks[9], 11) << "the records after the damaged one are kept";
  EXPECT_EQ(ks.back(), 30);
  // The damaged file is kept as it was, and the log says where.
  const std::string log = daemon.process.err();
  const auto q = log.find("quarantine/000000000001.jsonl.");
  ASSERT_NE(q, std::string::npos) << log;
  std::vector<fs::path> aside;
  for (const auto& e : fs::directory_iterator(daemon.state() / "history" / "quarantine")) aside.push_back(e.path());
  ASSERT_EQ(aside.size(), 1u);
  EXPECT_EQ(read_text(aside[0]), damaged);
  // status says it too (it was only in the journal): which file, where it is kept, what was wrong, what stays.
  const json st = c2.result("status");
  ASSERT_TRUE(st["history"]["quarantined"].is_array()) << st.dump();
  ASSERT_EQ(st["history"]["quarantined"].size(), 1u) << st["history"].dump();
  const json& q0 = st["history"]["quarantined"][0];
  EXPECT_EQ(q0["file"], "000000000001.jsonl") << q0.dump();
  EXPECT_EQ(fs::path(q0["kept_as"].get<std::string>()), aside[0]) << q0.dump();
  EXPECT_NE(q0["what"].get<std::string>().find("1 unreadable line"), std::string::npos) << q0.dump();
  EXPECT_EQ(q0["intact_records"], 29) << q0.dump();
  ASSERT_FALSE(st["history"]["notes"].empty()) << st["history"].dump();
  EXPECT_NE(st["history"]["notes"][0].get<std::string>().find("kept as"), std::string::npos);
  const Finished shown = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path());
  ASSERT_EQ(shown.code, 0) << shown.err;
  EXPECT_NE(shown.out.find("QUARANTINED 000000000001.jsonl"), std::string::npos) << shown.out;
  EXPECT_NE(shown.out.find("kept as " + aside[0].string()), std::string::npos) << shown.out;
  // New operations continue after 30, and what is on disk is what `history` said (plus them).
  ASSERT_TRUE(c2.call("operate", {{"n", 2}}, 60).contains("result"));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);
  const auto disk = history_on_disk(daemon.state());
  ASSERT_EQ(disk.size(), 31u);
  EXPECT_EQ(disk.back()["k"], 32);
  EXPECT_TRUE(contiguous(std::vector<json>(disk.begin() + 9, disk.end()), 11));
}

TEST(Lifecycle, SigtermFinishesSavesAndExitsZero) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--rate", "100"});
  ASSERT_TRUE(daemon.ready());
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() >= 10; }, 10));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const auto h = history_on_disk(daemon.state());
  EXPECT_TRUE(contiguous(h));
  // Restarted, it continues from the saved count.
  daemon.start({"--trigger", "manual"});
  Control c2;
  ASSERT_TRUE(c2.connect(daemon.control())) << daemon.process.err();
  EXPECT_EQ(c2.result("status")["operations"]["durable"], static_cast<int>(h.size()));
  const json op = c2.result("operate", {{"n", 1}});
  EXPECT_EQ(op["operations"][0]["k"], static_cast<int>(h.size()) + 1);
  daemon.process.signal(SIGINT);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

// nlopt runs its search on a thread of its own, started when the strategy is created (before r2rd blocks its
// signals for the supervisor's signalfd): SIGTERM must still reach the supervisor and stop the daemon cleanly,
// not end the process through that thread's default action (exit 143, nothing saved).
TEST(Lifecycle, SigtermStopsCleanlyWhenTheStrategyRunsAThreadOfItsOwn) {
  // The ThreadSanitizer job builds only the plugins the daemon's own tests need (not nlopt, whose library is not
  // instrumented); the plain and AddressSanitizer suites run this test.
  if (!fs::exists(fs::path(R2R_BINARY_DIR) / "lib/r2r/plugins/r2r_strategy_nlopt.so"))
    GTEST_SKIP() << "the nlopt plugin is not built in this tree";
  TempDir d;
  Daemon daemon{d, test_config(d, {{"id: nelder_mead", "id: nlopt"}})};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  ASSERT_EQ(c.result("status")["strategy"]["id"], "nlopt");
  const json op = c.result("operate", {{"n", 2}});
  ASSERT_EQ(op["operations"].size(), 2u) << op.dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_EQ(history_on_disk(daemon.state()).size(), 2u);
}

TEST(Lifecycle, SighupReloadsAtTheBoundaryAndKeepsTheOldConfigWhenBroken) {
  TempDir d;
  const std::string config = test_config(d);
  Daemon daemon{d, config};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  ASSERT_TRUE(c.result("subscribe", {{"events", {"config", "strategy"}}}).is_object());
  Control ops;
  ASSERT_TRUE(ops.connect(daemon.control()));
  ops.result("operate", {{"n", 3}});

  const std::string good = read_text(config);
  write_text(config, good + "\nnot: [valid\n");
  daemon.process.signal(SIGHUP);
  ASSERT_TRUE(wait_until([&] { return daemon.process.err().find("reload refused") != std::string::npos; }, 5))
      << daemon.process.err();
  EXPECT_EQ(ops.result("status")["strategy"]["id"], "nelder_mead");

  std::string dm = good;
  dm.replace(dm.find("id: nelder_mead"), 15, "id: r2r_dm     ");
  write_text(config, dm);
  daemon.process.signal(SIGHUP);
  ASSERT_TRUE(wait_until([&] { return !ops.result("status")["strategy"]["pending"].empty(); }, 5));
  EXPECT_EQ(ops.result("status")["strategy"]["id"], "nelder_mead");  // not before the boundary
  ops.result("operate", {{"n", 2}});
  EXPECT_EQ(ops.result("status")["strategy"]["id"], "r2r_dm");
  const json h = ops.result("history", {{"n", 5}});
  EXPECT_EQ(h["operations"][3]["strategy"], "nelder_mead");  // the boundary: operation 4 was planned before
  EXPECT_EQ(h["operations"][4]["strategy"], "r2r_dm");
  // The subscriber saw both reloads: first the refusal with the parser's reason (file and line), then the
  // applied one.
  std::string line;
  std::vector<json> reloads;
  while (c.line(&line, 0.5)) {
    const json e = json::parse(line, nullptr, false);
    if (e.is_object() && e.value("event", "") == "config" && e["data"].contains("message"))
      reloads.push_back(e["data"]);  // the answers to the two signals (the worker's later "applied" has none)
  }
  ASSERT_EQ(reloads.size(), 2u) << [&] {
    std::string all;
    for (const auto& r : reloads) all += r.dump() + "\n";
    return all;
  }();
  EXPECT_FALSE(reloads[0]["reloaded"].get<bool>());
  EXPECT_NE(reloads[0]["message"].get<std::string>().find("r2rd.yaml:"), std::string::npos) << reloads[0].dump();
  EXPECT_TRUE(reloads[1]["reloaded"].get<bool>()) << reloads[1].dump();
  EXPECT_NE(daemon.process.err().find("the running config stays"), std::string::npos);
  // A restart continues with r2r_dm, the config's choice now.
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);
  daemon.start({"--trigger", "manual"});
  Control c3;
  ASSERT_TRUE(c3.connect(daemon.control()));
  EXPECT_EQ(c3.result("status")["strategy"]["id"], "r2r_dm");
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(Lifecycle, RuntimeSelectionSurvivesARestart) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  c.result("operate", {{"n", 2}});
  c.result("strategy.select", {{"id", "r2r_dm"}});
  c.result("operate", {{"n", 3}});
  ASSERT_EQ(c.result("status")["strategy"]["id"], "r2r_dm");
  daemon.process.signal(SIGKILL);  // as a crash: systemd's Restart= brings it back
  daemon.process.wait(10);
  daemon.start({"--trigger", "manual"});
  Control c2;
  ASSERT_TRUE(c2.connect(daemon.control())) << daemon.process.err();
  EXPECT_EQ(c2.result("status")["strategy"]["id"], "r2r_dm");
  EXPECT_EQ(c2.result("status")["operations"]["durable"], 5);
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(Lifecycle, ACorruptStateIsRefusedUntilResetState) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  c.result("operate", {{"n", 4}});
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);

  const fs::path state = daemon.state() / "state";
  std::string bytes = read_text(state);
  bytes[bytes.size() / 2] ^= 0x10;
  write_text(state, bytes);
  const Finished refused = run(daemon.argv({"--operations", "1"}), d.path());
  EXPECT_EQ(refused.code, 3) << refused.err;
  EXPECT_NE(refused.err.find("checksum mismatch"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--reset-state"), std::string::npos) << refused.err;
  EXPECT_EQ(read_text(state), bytes) << "a refused state file must not be touched";
  write_text(state, "some other program's file\n");
  const Finished foreign = run(daemon.argv({"--operations", "1"}), d.path());
  EXPECT_EQ(foreign.code, 3);
  EXPECT_NE(foreign.err.find("not an r2rd state file"), std::string::npos) << foreign.err;
  write_text(state, bytes.substr(0, bytes.size() / 3));
  const Finished truncated = run(daemon.argv({"--operations", "1"}), d.path());
  EXPECT_EQ(truncated.code, 3);
  EXPECT_NE(truncated.err.find("truncated"), std::string::npos) << truncated.err;

  const Finished reset = run(daemon.argv({"--reset-state", "--operations", "2", "--trigger", "continuous"}), d.path());
  ASSERT_EQ(reset.code, 0) << reset.err;
  EXPECT_NE(reset.err.find("moved to"), std::string::npos) << reset.err;
  const auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 2u);
  EXPECT_TRUE(contiguous(h));
  bool kept = false;
  for (const auto& e : fs::directory_iterator(daemon.state()))
    if (e.path().filename().string().rfind("discarded-", 0) == 0) kept = fs::exists(e.path() / "state");
  EXPECT_TRUE(kept) << "the discarded state is kept aside";
}

TEST(Lifecycle, OneDaemonPerStateDirectory) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  daemon.start({"--trigger", "manual"});
  ASSERT_TRUE(daemon.ready());
  std::vector<std::string> argv = daemon.argv({});
  *(std::find(argv.begin(), argv.end(), daemon.control().string())) = (d / "other.sock").string();
  const Finished second = run(argv, d.path());
  EXPECT_EQ(second.code, 5) << second.err;
  EXPECT_NE(second.err.find("another r2rd"), std::string::npos) << second.err;
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(Lifecycle, AlarmPlaysTheSafeProfileUntilReset) {
  TempDir d;
  Daemon daemon{d, test_config(d, {{"max_consecutive_failures: 50", "max_consecutive_failures: 3 "}})};
  daemon.start({"--plant", "socket"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  const std::string drv = daemon.driver().string();
  // Every operation reports "not closed in the window": the alarm after 3; 4..10 get the safe profile.
  const Finished a = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "10",
                          "--open-from", "1"},
                         d.path());
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_NE(a.err.find("7 safe profiles"), std::string::npos) << a.err;
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  json st = c.result("status");
  EXPECT_TRUE(st["alarm"]["active"].get<bool>());
  EXPECT_EQ(st["state"], "alarm");
  auto h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 10u);
  for (int k = 3; k < 10; ++k) {
    EXPECT_EQ(h[static_cast<std::size_t>(k)]["kind"], "safe");
    EXPECT_FALSE(h[static_cast<std::size_t>(k)]["told"].get<bool>());
  }
  // The alarm survives a restart (it is in the state file).
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);
  daemon.start({"--plant", "socket"});
  Control c2;
  ASSERT_TRUE(c2.connect(daemon.control()));
  EXPECT_TRUE(c2.result("status")["alarm"]["active"].get<bool>());
  const Finished reset = run({exe("r2rctl"), "--socket", daemon.control().string(), "reset"}, d.path());
  ASSERT_EQ(reset.code, 0) << reset.err;
  EXPECT_FALSE(c2.result("status")["alarm"]["active"].get<bool>());
  const Finished b = run({exe("r2r-fake-driver"), "--socket", drv, "--config", daemon.config, "--operations", "3"}, d.path());
  ASSERT_EQ(b.code, 0) << b.err;
  h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 13u);
  EXPECT_TRUE(contiguous(h));
  EXPECT_EQ(h[10]["kind"], "planned");  // the ask that waited through the alarm
  EXPECT_TRUE(h[10]["told"].get<bool>());
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(Lifecycle, RealTimeIsGrantedOrRefusedInWords) {
  TempDir d;
  const std::string wanted = test_config(d, {{"    enabled: false", "    enabled: true "}});
  Daemon daemon{d, wanted};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  const json rt = c.result("status")["realtime"];
  EXPECT_TRUE(rt["requested"].get<bool>());
  const bool granted = rt["sched_fifo"].get<bool>() && rt["memory_locked"].get<bool>();
  EXPECT_FALSE(rt["message"].get<std::string>().empty());
  if (!granted) {
    EXPECT_NE(rt["message"].get<std::string>().find("refused"), std::string::npos) << rt.dump();
  }
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0);

  // Required: it either runs with real time, or refuses to start (exit 4) saying why.
  TempDir d2;
  const std::string required = config_from(d / "r2rd.yaml", d2 / "r2rd.yaml", {{"required: false", "required: true "}});
  Daemon strict{d2, required};
  const Finished r = run(strict.argv({"--operations", "1", "--trigger", "continuous"}), d2.path());
  if (granted) {
    EXPECT_EQ(r.code, 0) << r.err;
  } else {
    EXPECT_EQ(r.code, 4) << r.err;
    EXPECT_NE(r.err.find("real time is required"), std::string::npos) << r.err;
  }
}
