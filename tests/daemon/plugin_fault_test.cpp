// A strategy plugin that misbehaves (tests/plugins/fixtures/faulty.cpp): NaN or out-of-bounds θ̂, exceptions and
// error codes in ask and tell, a crash, a strategy that does not answer in time (held at a known call until the
// test lets it go, so that the verdict counts operations, not seconds), one that never answers. Each time r2rd
// stays up (or, after the crash, is restarted as systemd would), does not play the bad proposal, reports what
// happened, and the operations continue.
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

// The shipped config with the fixture as the strategy; `trigger` manual (operate) or continuous; `budget` the
// daemon.adaptation.budget replacement (by default one that no fast turn misses).
std::string faulty_config(TempDir& d, const std::string& options, const std::string& trigger,
                          const std::pair<std::string, std::string>& budget = kPatient) {
  // The daemon inherits the environment: this is where it finds the fixture (besides its own plugins).
  ::setenv("R2R_PLUGIN_PATH", R2R_FAULTY_PLUGIN_DIR, 1);
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                     {{"  id: nelder_mead", "  id: fixture_faulty\n  options: " + options + "\n  #"},
                      {"trigger: periodic", "trigger: " + trigger},
                      {"fsync: true ", "fsync: false"},
                      budget});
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

namespace {

// The budget of the tests that hold the strategy: the turns that are not held take microseconds, and must be in
// time whatever the machine's load or a sanitizer do to them (the flaky 0.25 s of an earlier design was not
// enough under load); the held turn and the late operations each wait it, so it is not longer than that.
const std::pair<std::string, std::string> kHeldBudget{"budget: 0.001 ", "budget: 2     "};

std::int64_t cycle_held(const fs::path& gate) {
  const std::string t = read_text(gate.string() + ".held");
  return t.empty() ? 0 : std::stoll(t);
}

// A kill -9 while a strategy call is held behind `gate`, then the gate opened, a restart, two operations and a
// stop: the history on disk (7 operations from the tests' 5 before the kill), checked contiguous, and the stop
// said that operation `held_operation`'s measurement was still being taken when it came.
std::vector<json> kill_resume_and_play_two(Daemon& daemon, const fs::path& gate, int held_operation) {
  daemon.process.signal(SIGKILL);
  daemon.process.wait(10);
  write_text(gate, "open\n");  // the restarted strategy's calls pass
  daemon.start();
  EXPECT_TRUE(daemon.ready()) << daemon.process.err();
  {
    Control c;
    EXPECT_TRUE(c.connect(daemon.control()));
    const json done = c.result("operate", {{"n", 2}}, 60);
    EXPECT_EQ(done["count"], 2) << done.dump();
  }
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::string said = "still taking operation " + std::to_string(held_operation) + "'s measurement";
  EXPECT_NE(daemon.process.err().find(said), std::string::npos) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 7u);
  EXPECT_TRUE(contiguous(h));
  return h;
}

class PluginFaultDeadline : public ::testing::TestWithParam<const char*> {};

}  // namespace

TEST_P(PluginFaultDeadline, ALateStrategyLeavesTheBestThetaToTheOperationsUntilItsAnswerPlaysALaterOne) {
  // The strategy is held in its ask of cycle 5 (or its tell of operation 5) until the gate opens: the
  // operations meanwhile are late (best θ̂ of 1..4, not told), the late turn is counted, the plant never waits
  // longer than the budget, and the held answer is played, and told, by the first operation after it came.
  const bool in_tell = std::string(GetParam()) == "hold_tell";
  TempDir d;
  const fs::path gate = d / "gate";
  Daemon daemon{d, faulty_config(d, std::string("{mode: ") + GetParam() + ", at: 5, gate: '" + gate.string() + "'}",
                                 "manual", kHeldBudget)};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));

  // hold_ask: operations 1..4 are told, the turn after operation 4 holds in the ask of cycle 5.
  // hold_tell: operations 1..5 play cycles 1..5, the turn after operation 5 holds in its tell.
  const int before = in_tell ? 5 : 4;
  json done = c.result("operate", {{"n", before}}, 60);
  ASSERT_EQ(done["count"], before) << done.dump();
  ASSERT_TRUE(wait_until([&] { return fs::exists(gate.string() + ".held"); }, 30));
  EXPECT_EQ(cycle_held(gate), 5);
  json st = c.result("status");
  EXPECT_TRUE(st["adaptation"]["busy_s"].is_number()) << st["adaptation"].dump();
  EXPECT_EQ(st["adaptation"]["late_answers"], 1) << st["adaptation"].dump();

  // Three operations while it is held: each waits the budget for an answer that cannot come, then plays the
  // best θ̂ so far.
  done = c.result("operate", {{"n", 3}}, 60);
  ASSERT_EQ(done["count"], 3) << done.dump();
  // The held turn has run for three budgets: status says how long (the longest turn is the running one, not the
  // longest that ended), and r2rctl says it is past the budget. Before, "busy_s" alone hinted at it.
  st = c.result("status");
  ASSERT_TRUE(st["adaptation"]["turn_running_s"].is_number()) << st["adaptation"].dump();
  EXPECT_GT(st["adaptation"]["turn_running_s"].get<double>(), st["adaptation"]["budget_s"].get<double>());
  EXPECT_GE(st["adaptation"]["max_turn_s"].get<double>(), st["adaptation"]["turn_running_s"].get<double>());
  const Finished held = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path());
  EXPECT_NE(held.out.find("TURN RUNNING FOR"), std::string::npos) << held.out;
  // Let it go; its answer becomes the next plan (status says so once it is with the plant).
  write_text(gate, "open\n");
  ASSERT_TRUE(wait_until([&] { return c.result("status")["adaptation"]["answer_with_plant"].get<bool>(); }, 30));
  done = c.result("operate", {{"n", 2}}, 60);
  ASSERT_EQ(done["count"], 2) << done.dump();

  st = c.result("status");
  EXPECT_EQ(st["counters"]["late"], 3) << st["counters"].dump();
  EXPECT_EQ(st["counters"]["late_answers"], 1) << st["counters"].dump();
  EXPECT_EQ(st["counters"]["deadline_missed"], 0) << st["counters"].dump();
  EXPECT_EQ(st["counters"]["strategy_errors"], 0) << st["counters"].dump();  // late is not an error
  EXPECT_TRUE(st["adaptation"]["busy_s"].is_null()) << st["adaptation"].dump();
  // r2rctl status shows it to the operator.
  const Finished shown = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path());
  ASSERT_EQ(shown.code, 0) << shown.err;
  EXPECT_NE(shown.out.find("late operations"), std::string::npos) << shown.out;
  EXPECT_NE(shown.out.find("late answers"), std::string::npos) << shown.out;

  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_NE(daemon.process.err().find("was late: the strategy's answer was not ready"), std::string::npos)
      << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), static_cast<std::size_t>(before + 5));
  EXPECT_TRUE(contiguous(h));
  for (const auto& r : h) expect_playable(r);
  for (int k = 0; k < before; ++k) {
    const json& r = h[static_cast<std::size_t>(k)];
    EXPECT_EQ(r["kind"], "planned") << r.dump();
    EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    EXPECT_DOUBLE_EQ(x1(r), x1_of_cycle(k + 1)) << r.dump();
    // The turn after the last of them is the late one: its record went at the end of the budget.
    EXPECT_EQ(r["answer_late"].get<bool>(), k == before - 1) << r.dump();
  }
  // The best θ̂ of the last turn that ended: hold_ask, the turn after operation 3 (best of 1..3: the held turn
  // told operation 4, but its best() is handed over with its ask); hold_tell, the turn after operation 4.
  const std::size_t known = in_tell ? 4 : 3;
  for (int k = before; k < before + 3; ++k) {
    const json& r = h[static_cast<std::size_t>(k)];
    EXPECT_EQ(r["kind"], "late") << r.dump();
    EXPECT_FALSE(r["told"].get<bool>()) << r.dump();
    EXPECT_TRUE(same_x(r["x"], best_x(h, known))) << r.dump();
    EXPECT_LE(r["compute_us"].get<double>(), 2e6) << r.dump();  // the best θ̂'s profile, within the budget
  }
  // The answer it was held in is played by the first operation after it came, and told; then it goes on.
  for (int k = before + 3; k < before + 5; ++k) {
    const json& r = h[static_cast<std::size_t>(k)];
    const std::int64_t cycle = (in_tell ? 6 : 5) + (k - before - 3);
    EXPECT_EQ(r["kind"], "planned") << r.dump();
    EXPECT_TRUE(r["told"].get<bool>()) << r.dump();
    EXPECT_DOUBLE_EQ(x1(r), x1_of_cycle(cycle)) << r.dump();
  }
}

INSTANTIATE_TEST_SUITE_P(Calls, PluginFaultDeadline, ::testing::Values("hold_ask", "hold_tell"),
                         [](const ::testing::TestParamInfo<const char*>& i) { return std::string(i.param); });

TEST(PluginFaultDeadlineCrash, AKillDuringASlowTellLosesOnlyThatTellAndTheStrategyAsksAgain) {
  // The tell of operation 5 is held; operation 5's record is persisted (at the end of the budget) with the
  // strategy's state from before it. A kill -9 then, and a restart: the strategy asks cycle 5 again and the next
  // operation plays and tells it. Nothing else is lost or counted twice.
  TempDir d;
  const fs::path gate = d / "gate";
  Daemon daemon{d, faulty_config(d, "{mode: hold_tell, at: 5, gate: '" + gate.string() + "'}", "manual", kHeldBudget)};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  {
    Control c;
    ASSERT_TRUE(c.connect(daemon.control()));
    const json done = c.result("operate", {{"n", 5}}, 60);
    ASSERT_EQ(done["count"], 5) << done.dump();
  }
  ASSERT_TRUE(wait_until([&] { return fs::exists(gate.string() + ".held"); }, 30));
  const std::string state = read_text(daemon.state() / "state");
  const json payload = json::parse(state.substr(state.find('\n') + 1));
  EXPECT_EQ(payload["operations"], 5);
  EXPECT_EQ(payload["strategy_untold"], 5) << payload.dump();
  // The restarted strategy's tell of operation 5 (its cycle 5 again) passes.
  const std::vector<json> h = kill_resume_and_play_two(daemon, gate, 5);
  ASSERT_EQ(h.size(), 7u);
  EXPECT_DOUBLE_EQ(x1(h[4]), x1_of_cycle(5));
  EXPECT_DOUBLE_EQ(x1(h[5]), x1_of_cycle(5)) << "asked again after the lost tell";
  EXPECT_DOUBLE_EQ(x1(h[6]), x1_of_cycle(6));
  EXPECT_TRUE(h[5]["told"].get<bool>());
  EXPECT_TRUE(h[6]["told"].get<bool>());
}

namespace {

json state_on_disk(const fs::path& state_dir) {
  const std::string state = read_text(state_dir / "state");
  return json::parse(state.substr(state.find('\n') + 1));
}

// hold_save at 4: operations 1..4 are told; the turn after operation 4 answers cycle 5 (its plan is published
// at once) and then holds in its save_state. Operation 5 plays cycle 5 while the save is still held: it cannot
// be told (only an idle runner takes a turn). Returns the daemon's state file then.
json play_past_a_held_save(Daemon& daemon, const fs::path& gate) {
  daemon.start();
  EXPECT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  EXPECT_TRUE(c.connect(daemon.control()));
  json done = c.result("operate", {{"n", 4}}, 60);
  EXPECT_EQ(done["count"], 4) << done.dump();
  EXPECT_TRUE(wait_until([&] { return fs::exists(gate.string() + ".held"); }, 30));
  EXPECT_EQ(cycle_held(gate), 4);
  done = c.result("operate", {{"n", 1}}, 60);
  EXPECT_EQ(done["count"], 1) << done.dump();
  return state_on_disk(daemon.state());
}

}  // namespace

TEST(PluginFaultSave, ASlowSaveDoesNotHoldTheAnswerAndTheOperationPlayedMeanwhileIsAskedAgain) {
  // The answer goes before the save (docs/daemon.md, "The pairing rule", "Persistence"): a held save_state does
  // not hold the plan it follows; the records saved meanwhile carry the state from before the tell, and once
  // the save ends the strategy asks again, the θ̂ it asked before (ask is pure), which the next operation plays
  // and tells. Counted in operations: the gate decides when the save ends.
  TempDir d;
  const fs::path gate = d / "gate";
  Daemon daemon{d, faulty_config(d, "{mode: hold_save, at: 4, gate: '" + gate.string() + "'}", "manual", kHeldBudget)};
  const json held = play_past_a_held_save(daemon, gate);
  EXPECT_EQ(held["operations"], 5) << held.dump();
  EXPECT_EQ(held["strategy_untold"], 4) << held.dump();  // the state saved after the tell of operation 3
  write_text(gate, "open\n");
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return c.result("status")["adaptation"]["answer_with_plant"].get<bool>(); }, 30));
  const json done = c.result("operate", {{"n", 2}}, 60);
  ASSERT_EQ(done["count"], 2) << done.dump();
  const json st = c.result("status");
  EXPECT_EQ(st["counters"]["late"], 0) << st["counters"].dump();
  EXPECT_EQ(st["counters"]["strategy_errors"], 0) << st["counters"].dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_EQ(state_on_disk(daemon.state())["strategy_untold"], 0);

  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 7u);
  EXPECT_TRUE(contiguous(h));
  for (int k = 0; k < 4; ++k) {
    EXPECT_DOUBLE_EQ(x1(h[static_cast<std::size_t>(k)]), x1_of_cycle(k + 1));
    EXPECT_TRUE(h[static_cast<std::size_t>(k)]["told"].get<bool>());
  }
  // Operation 4's answer was in time; its save was not there when its record went.
  EXPECT_FALSE(h[3]["answer_late"].get<bool>()) << h[3].dump();
  EXPECT_TRUE(h[3]["turn_us"]["save"].is_null()) << h[3].dump();
  // Operation 5 played that answer (cycle 5) and was not told; operation 6 plays cycle 5 again and tells it.
  EXPECT_EQ(h[4]["kind"], "planned");
  EXPECT_DOUBLE_EQ(x1(h[4]), x1_of_cycle(5));
  EXPECT_FALSE(h[4]["told"].get<bool>()) << h[4].dump();
  EXPECT_DOUBLE_EQ(x1(h[5]), x1_of_cycle(5)) << "asked again";
  EXPECT_TRUE(h[5]["told"].get<bool>());
  EXPECT_DOUBLE_EQ(x1(h[6]), x1_of_cycle(6));
  EXPECT_TRUE(h[6]["told"].get<bool>());
}

TEST(PluginFaultSave, AKillDuringAHeldSaveResumesFromTheLastStateSaved) {
  // The profile of the held turn's answer was used (operation 5) before its state was saved. Killed then, the
  // restart loads the state saved after the tell of operation 3: it asks cycle 4 again, the two measurements
  // whose state was not saved are lost to the strategy, and the ask/tell pairing goes on exactly.
  TempDir d;
  const fs::path gate = d / "gate";
  Daemon daemon{d, faulty_config(d, "{mode: hold_save, at: 4, gate: '" + gate.string() + "'}", "manual", kHeldBudget)};
  const json held = play_past_a_held_save(daemon, gate);
  EXPECT_EQ(held["strategy_untold"], 4) << held.dump();
  const std::vector<json> h = kill_resume_and_play_two(daemon, gate, 4);  // the restarted strategy's saves pass
  ASSERT_EQ(h.size(), 7u);
  EXPECT_DOUBLE_EQ(x1(h[4]), x1_of_cycle(5));
  EXPECT_DOUBLE_EQ(x1(h[5]), x1_of_cycle(4)) << "asked again after the lost save";
  EXPECT_DOUBLE_EQ(x1(h[6]), x1_of_cycle(5));
  EXPECT_TRUE(h[5]["told"].get<bool>());
  EXPECT_TRUE(h[6]["told"].get<bool>());
}

TEST(PluginFaultSave, TheSplitOfATurnShowsWhereItsTimeWent) {
  // An ask that sleeps 2 ms every cycle: the records' turn_us put those 2 ms in the ask, before the answer,
  // and the save after it (its piece is there: the record waited for it).
  TempDir d;
  Daemon daemon{d, faulty_config(d, "{mode: slow_ask, at: 1, count: 0, seconds: 0.002}", "continuous")};
  daemon.start({"--operations", "12"});
  ASSERT_EQ(daemon.process.wait(60), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 12u);
  for (const json& r : h) {
    ASSERT_TRUE(r["turn_us"].is_object()) << r.dump();
    EXPECT_GE(r["turn_us"]["ask"].get<double>(), 2000.0) << r.dump();  // µs: the sleep
    EXPECT_GE(r["strategy_us"].get<double>(), 2000.0) << r.dump();     // start → answer
    EXPECT_TRUE(r["turn_us"]["save"].is_number()) << r.dump();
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

  // systemd's Restart= (always). 16 operations, then it stops by itself.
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

TEST(PluginFaultTurns, TurnsCountWhatToldAnOperationAndTheAsksApart) {
  // Manual trigger, three operations, a budget no turn reaches: the first turn only asks (nothing to tell), each
  // operation's turn tells it and asks the next. Before, `turns` counted 4 (the ask that told nothing too).
  TempDir d;
  Daemon daemon{d, faulty_config(d, "{mode: ok}", "manual")};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_EQ(c.result("operate", {{"n", 3}}, 60)["count"], 3);
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return st["adaptation"]["answer_with_plant"].get<bool>() && st["adaptation"]["turn_running_s"].is_null();
      },
      30))
      << st.dump(1);
  EXPECT_EQ(st["adaptation"]["turns"], 3) << st["adaptation"].dump();
  EXPECT_EQ(st["adaptation"]["turns_untold"], 1) << st["adaptation"].dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  EXPECT_NE(daemon.process.err().find("strategy turns: 3 told an operation this run (1 only asked)"),
            std::string::npos)
      << daemon.process.err();
}

TEST(PluginFaultExit, APluginThatCallsExitZeroDoesNotEndR2rdWithZero) {
  // exit(0) in a plugin's ask would tell systemd "stopped as asked" (no restart under Restart=on-failure): r2rd
  // exits 1 instead and says why. _exit(0) runs nothing of r2rd's and ends it with 0: that cannot be caught in
  // the process, so the unit restarts on any exit it did not ask for (Restart=always; checked by
  // Systemd.UnitVerifies). The test records both.
  for (const char* mode : {"exit", "exit_now"}) {
    TempDir d;
    Daemon daemon{d, faulty_config(d, std::string("{mode: ") + mode + ", at: 3}", "continuous")};
    daemon.start();
    const int code = daemon.process.wait(30);
    if (std::string(mode) == "exit") {
      EXPECT_EQ(code, 1) << daemon.process.err();
      EXPECT_NE(daemon.process.err().find("exit() was called inside r2rd"), std::string::npos)
          << daemon.process.err();
    } else {
      EXPECT_EQ(code, 0) << daemon.process.err();  // the documented limit (docs/reliability.md)
    }
    const std::vector<json> h = history_on_disk(daemon.state());
    EXPECT_GE(h.size(), 1u);
    EXPECT_TRUE(contiguous(h));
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
        return st["adaptation"]["busy_s"].is_number() && st["operations"]["durable"].get<int>() >= 6;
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

TEST(PluginFaultFirstAnswer, OperationsBeforeTheFirstAnswerAreCountedAndSaidToBeSo) {
  // The strategy's first ask is held: every operation plays the best θ̂ so far (θ_nom), which the strategy never
  // shaped and which lands configs/r2rd.yaml's device late (not closed at t_f). The safety alarm still comes
  // after 3 of them (the relay's protection does not wait for the strategy), but its reason, the status and the
  // journal say that the strategy has not answered yet. Once it answers, the status says so and the journal
  // says after how many operations.
  TempDir d;
  const fs::path gate = d / "gate";
  ::setenv("R2R_PLUGIN_PATH", R2R_FAULTY_PLUGIN_DIR, 1);
  const std::string config = config_from(
      source("configs/r2rd.yaml"), d / "r2rd.yaml",
      {{"  id: nelder_mead", "  id: fixture_faulty\n  options: {mode: hold_ask, at: 1, gate: '" + gate.string() +
                                 "'}\n  #"},
       {"trigger: periodic", "trigger: manual"},
       {"fsync: true ", "fsync: false"},
       {"max_consecutive_failures: 50", "max_consecutive_failures: 3 "}});
  Daemon daemon{d, config};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  ASSERT_TRUE(wait_until([&] { return fs::exists(gate.string() + ".held"); }, 30));
  json st = c.result("status");
  EXPECT_FALSE(st["adaptation"]["answered"].get<bool>()) << st["adaptation"].dump();
  json done = c.result("operate", {{"n", 4}}, 60);
  ASSERT_EQ(done["count"], 4) << done.dump();
  st = c.result("status");
  EXPECT_FALSE(st["adaptation"]["answered"].get<bool>()) << st["adaptation"].dump();
  EXPECT_EQ(st["adaptation"]["before_first_answer"], 3) << st["adaptation"].dump();  // the 4th played safe
  ASSERT_TRUE(st["alarm"]["active"].get<bool>()) << st["alarm"].dump();
  EXPECT_NE(st["alarm"]["reason"].get<std::string>().find("has not answered yet"), std::string::npos)
      << st["alarm"].dump();
  write_text(gate, "open\n");
  ASSERT_TRUE(wait_until([&] { return c.result("status")["adaptation"]["answered"].get<bool>(); }, 30));
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::string log = daemon.process.err();
  EXPECT_NE(log.find("has not answered yet"), std::string::npos) << log;
  EXPECT_NE(log.find("the strategy answered after 3 operations"), std::string::npos) << log;
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 4u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(h[k]["kind"], "late") << h[k].dump();
    EXPECT_EQ(h[k]["closed_read"], false) << h[k].dump();
  }
  EXPECT_EQ(h[3]["kind"], "safe") << h[3].dump();
}

TEST(PluginFaultSlowSave, ATurnThatToldNothingDoesNotSaveSoASlowSaveCannotStarveTheTells) {
  // The save after the tell of operation 2 is held. Operation 3 plays that turn's answer while the save runs:
  // it is not told, and once the save ends the strategy is asked again (its ask is pure). That turn told
  // nothing and changed nothing, so it does not save: operation 4 plays its answer and is told at once. Were it
  // to save, a save slower than the operations would make every turn a re-ask (docs/daemon.md, "The pairing
  // rule"). Counted: one save at the start and one per told operation, never one more.
  TempDir d;
  const fs::path gate = d / "gate", saves = d / "saves";
  Daemon daemon{d, faulty_config(d,
                                 "{mode: hold_save, at: 2, count: 1, gate: '" + gate.string() + "', saves_file: '" +
                                     saves.string() + "'}",
                                 "manual", kHeldBudget)};
  daemon.start();
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control c;
  ASSERT_TRUE(c.connect(daemon.control()));
  json done = c.result("operate", {{"n", 2}}, 60);
  ASSERT_EQ(done["count"], 2) << done.dump();
  ASSERT_TRUE(wait_until([&] { return fs::exists(gate.string() + ".held"); }, 30));
  done = c.result("operate", {{"n", 1}}, 60);  // while the save is held
  ASSERT_EQ(done["count"], 1) << done.dump();
  write_text(gate, "open\n");
  ASSERT_TRUE(wait_until([&] { return c.result("status")["adaptation"]["answer_with_plant"].get<bool>(); }, 30));
  done = c.result("operate", {{"n", 3}}, 60);
  ASSERT_EQ(done["count"], 3) << done.dump();
  daemon.process.signal(SIGTERM);
  ASSERT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
  const std::vector<json> h = history_on_disk(daemon.state());
  ASSERT_EQ(h.size(), 6u);
  int told = 0;
  for (const json& r : h) told += r["told"].get<bool>() ? 1 : 0;
  EXPECT_FALSE(h[2]["told"].get<bool>()) << h[2].dump();  // played while the save was held
  for (std::size_t k : {3u, 4u, 5u}) EXPECT_TRUE(h[k]["told"].get<bool>()) << h[k].dump();
  EXPECT_EQ(told, 5);
  EXPECT_EQ(std::stoi(read_text(saves)), 1 + told) << "a save per told operation and the start's";
}
