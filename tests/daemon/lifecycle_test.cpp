// The daemon's life: --help, config errors with file:line, SIGTERM (finish, save, exit 0), SIGHUP (reload at
// the boundary; a broken file keeps the running config), a refused state file and --reset-state, one daemon per
// state directory, the alarm with its safe profile and `reset`, real time on request.
#include <cmath>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

std::string test_config(TempDir& d, const std::vector<std::pair<std::string, std::string>>& more = {}) {
  std::vector<std::pair<std::string, std::string>> r{{"fsync: true ", "fsync: false"}};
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
  daemon.process.signal(SIGKILL);  // as a crash: systemd's Restart=on-failure brings it back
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
