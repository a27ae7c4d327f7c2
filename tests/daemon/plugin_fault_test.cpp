// A strategy plugin that misbehaves (tests/plugins/fixtures/faulty.cpp): NaN or out-of-bounds θ̂, exceptions and
// error codes in ask and tell, a slow ask, a crash. Each time r2rd stays up (or, after the crash, is restarted
// as systemd would), does not play the bad proposal, reports a PluginError, and the operations continue.
//
// The fixture asks, at its n-th cycle (n = 1 + the tells it received), θ_nom with x1 = 1 + 0.001·((n − 1) mod 40),
// so every record says which cycle asked it; its best θ̂ is the asked θ̂ with the lowest J told.
#include <cmath>
#include <cstdlib>
#include <limits>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

double x1_of_cycle(std::int64_t n) { return 1.0 + 0.001 * static_cast<double>((n - 1) % 40); }

double x1(const json& record) { return record["x"][0].get<double>(); }

// The shipped config with the fixture as the strategy; `trigger` manual (operate) or continuous.
std::string faulty_config(TempDir& d, const std::string& options, const std::string& trigger) {
  // The daemon inherits the environment: this is where it finds the fixture (besides its own plugins).
  ::setenv("R2R_PLUGIN_PATH", R2R_FAULTY_PLUGIN_DIR, 1);
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                     {{"  id: nelder_mead", "  id: fixture_faulty\n  options: " + options + "\n  #"},
                      {"trigger: periodic", "trigger: " + trigger},
                      {"fsync: true ", "fsync: false"}});
}

// The x of the told, planned record with the lowest J among `h[0 .. end)`: the fixture's best θ̂.
json best_x(const std::vector<json>& h, std::size_t end) {
  double best = std::numeric_limits<double>::infinity();
  json x;
  for (std::size_t k = 0; k < end; ++k)
    if (h[k]["told"].get<bool>() && !h[k]["fallback"].get<bool>() && h[k]["J"].get<double>() < best) {
      best = h[k]["J"].get<double>();
      x = h[k]["x"];
    }
  return x;
}

::testing::AssertionResult same_x(const json& a, const json& b) {
  if (!a.is_array() || !b.is_array() || a.size() != b.size())
    return ::testing::AssertionFailure() << a.dump() << " vs " << b.dump();
  for (std::size_t j = 0; j < a.size(); ++j)
    if (std::abs(a[j].get<double>() - b[j].get<double>()) > 1e-12)
      return ::testing::AssertionFailure() << a.dump() << " vs " << b.dump();
  return ::testing::AssertionSuccess();
}

// What every record must be, whatever the plugin did: a finite J, a finite θ within the bounds [0.5, 2].
void expect_playable(const json& r) {
  EXPECT_TRUE(r["J"].is_number()) << r.dump();
  for (const auto& v : r["theta"]) EXPECT_TRUE(v.is_number()) << r.dump();
  for (const auto& x : r["x"]) {
    EXPECT_GE(x.get<double>(), 0.5) << r.dump();
    EXPECT_LE(x.get<double>(), 2.0) << r.dump();
  }
}

struct Fault {
  const char* name;
  const char* options;
  const char* call;    // the PluginError's call, "" when the bad proposal is not an error (out of bounds, §7)
  const char* reason;  // in the record of the bad cycle: fallback_reason (ask) or strategy_error (tell)
};

class PluginFault : public ::testing::TestWithParam<Fault> {};

}  // namespace

TEST_P(PluginFault, BadProposalIsNotPlayedErrorIsReportedOperationsContinue) {
  const Fault& f = GetParam();
  const bool in_tell = std::string(f.call) == "tell";
  const bool is_error = std::string(f.call) != "";
  TempDir d;
  Daemon daemon{d, faulty_config(d, f.options, "manual")};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  c.result("subscribe", {{"events", {"strategy_error"}}});

  // The client asking for operations gets all of them, the faulty one included.
  const json done = c.result("operate", {{"n", 12}}, 60);
  ASSERT_EQ(done["count"], 12) << done.dump();
  const std::vector<json> ops(done["operations"].begin(), done["operations"].end());
  ASSERT_EQ(ops.size(), 12u);
  EXPECT_TRUE(contiguous(ops));
  for (std::size_t k = 0; k < ops.size(); ++k) {
    const json& r = ops[k];
    const std::int64_t n = r["k"].get<std::int64_t>();  // every operation is one cycle of the fixture
    expect_playable(r);
    EXPECT_EQ(r["kind"], "planned") << r.dump();
    if (n != 5) {
      EXPECT_FALSE(r["fallback"].get<bool>()) << r.dump();
      EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
      EXPECT_DOUBLE_EQ(x1(r), x1_of_cycle(n)) << r.dump();
    } else if (in_tell) {
      // The proposal was fine and played; the tell failed: not told, the error in the record.
      EXPECT_FALSE(r["fallback"].get<bool>()) << r.dump();
      EXPECT_FALSE(r["told"].get<bool>()) << r.dump();
      EXPECT_NE(r["strategy_error"].get<std::string>().find(f.reason), std::string::npos) << r.dump();
      EXPECT_DOUBLE_EQ(x1(r), x1_of_cycle(n)) << r.dump();
    } else {
      // Rejected: the best θ̂ of operations 1..4 was played instead, and the strategy told its ask failed.
      EXPECT_TRUE(r["fallback"].get<bool>()) << r.dump();
      EXPECT_NE(r["fallback_reason"].get<std::string>().find(f.reason), std::string::npos) << r.dump();
      EXPECT_TRUE(same_x(r["x"], best_x(ops, k))) << r.dump();
      EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    }
  }

  const json st = c.result("status");
  ASSERT_TRUE(daemon.process.alive()) << daemon.process.err();
  EXPECT_EQ(st["operations"]["durable"], 12);
  const json& error = st["strategy"]["last_error"];
  int events = 0;
  for (const auto& e : c.events())
    if (e.value("event", "") == "strategy_error") {
      ++events;
      EXPECT_EQ(e["data"]["name"], "PluginError") << e.dump();
      EXPECT_EQ(e["data"]["call"], f.call) << e.dump();
      EXPECT_EQ(e["data"]["operation"], 5) << e.dump();
    }
  if (is_error) {
    EXPECT_EQ(st["counters"]["strategy_errors"], 1) << st["counters"].dump();
    ASSERT_TRUE(error.is_object()) << st["strategy"].dump();
    EXPECT_EQ(error["name"], "PluginError");
    EXPECT_EQ(error["strategy"], "fixture_faulty");
    EXPECT_EQ(error["call"], f.call);
    EXPECT_EQ(error["operation"], 5);
    EXPECT_NE(error["message"].get<std::string>().find(f.reason), std::string::npos) << error.dump();
    EXPECT_EQ(events, 1);
  } else {
    // Out of bounds is the strategy's business (§7: told +∞), not a plugin failure.
    EXPECT_EQ(st["counters"]["strategy_errors"], 0) << st["counters"].dump();
    EXPECT_TRUE(error.is_null()) << error.dump();
    EXPECT_EQ(events, 0);
    EXPECT_FALSE(ops[4]["asked_in_bounds"].get<bool>()) << ops[4].dump();
  }

  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 12u);
  EXPECT_TRUE(contiguous(h));
}

INSTANTIATE_TEST_SUITE_P(
    Modes, PluginFault,
    ::testing::Values(Fault{"nan", "{mode: nan, at: 5}", "ask", "non-finite"},
                      Fault{"out_of_bounds", "{mode: out_of_bounds, at: 5}", "", "out of bounds"},
                      Fault{"throw_ask", "{mode: throw_ask, at: 5}", "ask", "throw_ask at cycle 5"},
                      Fault{"error_ask", "{mode: error_ask, at: 5}", "ask", "error_ask at cycle 5"},
                      Fault{"throw_tell", "{mode: throw_tell, at: 5}", "tell", "throw_tell at cycle 5"},
                      Fault{"error_tell", "{mode: error_tell, at: 5}", "tell", "error_tell at cycle 5"}),
    [](const ::testing::TestParamInfo<Fault>& i) { return std::string(i.param.name); });

TEST(PluginFaultSlow, SlowAskDoesNotHoldUpThePlantAndItsAnswerIsUsed) {
  TempDir d;
  // Back to back: without a stand-in the plant would wait for the ask.
  Daemon daemon{d, faulty_config(d, "{mode: slow_ask, at: 5, seconds: 1.5}", "continuous")};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  // While the ask is still running: operations keep being recorded, the plant thread's heartbeat is fresh.
  json during;
  ASSERT_TRUE(wait_until(
      [&] {
        during = c.result("status");
        return during["strategy"]["last_error"].is_object() && during["operations"]["durable"].get<int>() >= 7;
      },
      20))
      << during.dump(1);
  EXPECT_LT(during["watchdog"]["heartbeat_age_s"].get<double>(), 5.0);  // daemon.watchdog.heartbeat_timeout
  EXPECT_EQ(during["strategy"]["last_error"]["call"], "ask");
  EXPECT_NE(during["strategy"]["last_error"]["message"].get<std::string>().find("no answer"), std::string::npos);
  ASSERT_TRUE(wait_until([&] { return c.result("status")["operations"]["durable"].get<int>() >= 30; }, 20));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();

  // The first 30 operations (the daemon ran on until the SIGTERM; far later ones may meet the alarm, since this
  // strategy does not learn).
  std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_GE(h.size(), 30u);
  EXPECT_TRUE(contiguous(h));
  h.resize(30);
  for (const auto& r : h) expect_playable(r);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_TRUE(h[k]["told"].get<bool>()) << h[k].dump();
  // Operations 5.. are stand-ins for the running ask: the best θ̂ so far, played, not told.
  std::size_t k = 4;
  for (; k < h.size() && h[k]["fallback_reason"].get<std::string>().find("strategy busy") != std::string::npos; ++k) {
    EXPECT_EQ(h[k]["kind"], "planned") << h[k].dump();
    EXPECT_TRUE(h[k]["fallback"].get<bool>()) << h[k].dump();
    EXPECT_FALSE(h[k]["told"].get<bool>()) << h[k].dump();
    EXPECT_TRUE(same_x(h[k]["x"], best_x(h, 4))) << h[k].dump();
  }
  EXPECT_GE(k - 4, 2u) << "stand-ins while the ask slept";
  // Then the answer of cycle 5 is played, and every cycle after it, told.
  ASSERT_LT(k, h.size());
  for (std::int64_t n = 5; k < h.size(); ++k, ++n) {
    EXPECT_FALSE(h[k]["fallback"].get<bool>()) << h[k].dump();
    EXPECT_TRUE(h[k]["told"].get<bool>()) << h[k].dump();
    EXPECT_DOUBLE_EQ(x1(h[k]), x1_of_cycle(n)) << h[k].dump();
  }
}

TEST(PluginFaultCrash, RestartedDaemonResumesFromThePersistedState) {
  TempDir d;
  // The crash happens once (a transient fault): the restarted process runs the same config on the same state.
  const fs::path once = d / "crashed";
  Daemon daemon{d, faulty_config(d, "{mode: crash, at: 6, once_file: '" + once.string() + "'}", "continuous")};
  daemon.start();
  ASSERT_EQ(daemon.process.wait(20), 128 + SIGABRT) << daemon.process.err();
  ASSERT_TRUE(fs::exists(once));
  const std::vector<json> before = history_on_disk(daemon.state());
  ASSERT_GE(before.size(), 4u);  // operation 5 was played, its record may not be durable: it is played again
  EXPECT_TRUE(contiguous(before));

  // systemd's Restart=on-failure. 16 operations, then it stops by itself.
  daemon.start({"--operations", "16"});
  ASSERT_EQ(daemon.process.wait(20), 0) << daemon.process.err();
  EXPECT_NE(daemon.process.err().find("restored fixture_faulty after operation " + std::to_string(before.size())),
            std::string::npos)
      << daemon.process.err();

  const std::vector<json> after = history_on_disk(daemon.state());
  EXPECT_EQ(after.size(), before.size() + 16);
  EXPECT_TRUE(contiguous(after));  // nothing lost, nothing twice
  for (std::size_t k = 0; k < before.size(); ++k) EXPECT_EQ(after[k], before[k]) << k;
  // The strategy continued from its saved state: its cycle count went on (a fresh one would ask x1 = 1 again).
  for (const auto& r : after) {
    expect_playable(r);
    EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    EXPECT_FALSE(r["fallback"].get<bool>()) << r.dump();
    EXPECT_DOUBLE_EQ(x1(r), x1_of_cycle(r["k"].get<std::int64_t>())) << r.dump();
  }
}

TEST(PluginFaultHang, AStopIsBoundedWhenTheAskNeverAnswers) {
  // An ask that sleeps for 10 minutes: SIGTERM still stops r2rd within daemon.safety.stop_timeout (1 s here)
  // of the operation in flight, with exit 0, the abandoned call reported, and the last good state saved.
  TempDir d;
  const std::string config = config_from(
      source("configs/r2rd.yaml"), d / "r2rd.yaml",
      {{"  id: nelder_mead", "  id: fixture_faulty\n  options: {mode: slow_ask, at: 4, seconds: 600}\n  #"},
       {"trigger: periodic", "trigger: continuous"},
       {"stop_timeout: 5.0 ", "stop_timeout: 1.0 "},
       {"fsync: true ", "fsync: false"}});
  ::setenv("R2R_PLUGIN_PATH", R2R_FAULTY_PLUGIN_DIR, 1);
  Daemon daemon{d, config};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return st["strategy"]["last_error"].is_object() && st["operations"]["durable"].get<int>() >= 6;
      },
      20))
      << st.dump(1);
  daemon.process.signal(SIGTERM);
  // 60 s: a safety net far beyond the bound; without the bound the stop waits the ask's 600 s.
  ASSERT_EQ(daemon.process.wait(60), 0) << daemon.process.err();
  const std::string log = daemon.process.err();
  EXPECT_NE(log.find("abandoned"), std::string::npos) << log;
  EXPECT_NE(log.find("daemon.safety.stop_timeout"), std::string::npos) << log;
  // The state saved is the last good one: it holds every durable operation and restores the strategy from
  // before the abandoned ask (a restart asks it again).
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_GE(h.size(), 6u);
  EXPECT_TRUE(contiguous(h));
  const std::string state = read_text(daemon.state() / "state");
  const auto payload = json::parse(state.substr(state.find('\n') + 1));
  EXPECT_EQ(payload["operations"].get<std::size_t>(), h.size());
}
