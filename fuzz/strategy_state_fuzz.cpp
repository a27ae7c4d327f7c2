// Fuzz target `strategy_state_<id>`: the load_state of one strategy plugin, through the host API. Built once
// per first-party plugin (R2R_FUZZ_STRATEGY_ID names it).
//
// The plugin is found like the daemon finds it (R2R_PLUGIN_PATH, then next to the executable) and created
// once on the daemon's problem of configs/r2rd.yaml. Per input: load_state(bytes).
// R2R_FUZZ_ECHO=1 in the environment prints whether each input was accepted.
// Properties, when the plugin accepts the bytes: its state is a fixed point of save → load → save; ask()
// and best() give finite values or a clean error. When it refuses them: a message, and the strategy still
// takes back its own saved state (a refused load must not leave it unusable).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "strategy_factory.hpp"

#ifndef R2R_FUZZ_STRATEGY_ID
#error "R2R_FUZZ_STRATEGY_ID (the plugin's id, a string literal) must be defined"
#endif

namespace {

struct Rig {
  std::optional<r2r::StrategyInstance> strategy;
  std::string initial;  // its save_state right after create
  bool echo = std::getenv("R2R_FUZZ_ECHO") != nullptr;
};

Rig* make_rig() {
  auto* rig = new Rig;
  // The problem of configs/r2rd.yaml, which fuzz/make_seeds.sh runs r2rd on: the seeds are states saved for
  // it (a strategy refuses a state saved for another problem).
  r2r::ConfigLoad load = r2r::load_config_string(
      "device: {seed: 1, index: 3}\nmapping: stops\nstrategy:\n  id: " R2R_FUZZ_STRATEGY_ID
      "\n  bounds: [0.5, 2.0]\n  initial_step: 0.05\n",
      "<strategy fuzz>");
  if (!load.ok()) {
    std::fprintf(stderr, "strategy fuzz set-up: %s", load.message().c_str());
    std::abort();
  }
  r2r::daemon::MadeStrategy made = r2r::daemon::make_strategy(load.config, load.config.strategy);
  if (!made.ok()) {
    std::fprintf(stderr, "strategy fuzz set-up: %s\n", made.error.c_str());
    std::abort();
  }
  rig->strategy = std::move(made.instance);
  const r2r::StrategyStatus st = rig->strategy->save_state(&rig->initial);
  if (!st.ok()) {
    std::fprintf(stderr, "strategy fuzz set-up: save_state: %s\n", st.message.c_str());
    std::abort();
  }
  return rig;
}

Rig* g_rig = nullptr;

// The strategy is destroyed before the process exits: a plugin that runs its optimiser on a thread (nlopt)
// stops and joins it then, so that the exit-time leak check sees no thread in the middle of its work.
void destroy_rig() {
  delete g_rig;
  g_rig = nullptr;
}

Rig& rig() {
  if (g_rig == nullptr) {
    g_rig = make_rig();
    std::atexit(destroy_rig);
  }
  return *g_rig;
}

bool finite(const r2r::Theta& t) {
  for (int j = 1; j <= r2r::Theta::kSize; ++j)
    if (!std::isfinite(t(j))) return false;
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rig();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Rig& r = rig();
  r2r::StrategyInstance& s = *r.strategy;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const r2r::StrategyStatus loaded = s.load_state(bytes);
  if (r.echo) std::fprintf(stderr, "load_state: %s\n", loaded.ok() ? "accepted" : loaded.message.c_str());
  if (!loaded.ok()) {
    R2R_FUZZ_CHECK(!loaded.message.empty(), "a refused state comes with the reason");
    R2R_FUZZ_CHECK(s.load_state(r.initial).ok(), "after a refused load the strategy takes its own state back");
    return 0;
  }
  std::string once, twice;
  R2R_FUZZ_CHECK(s.save_state(&once).ok(), "a loaded state saves");
  R2R_FUZZ_CHECK(s.load_state(once).ok(), "a saved state loads");
  R2R_FUZZ_CHECK(s.save_state(&twice).ok(), "a reloaded state saves");
  R2R_FUZZ_CHECK(once == twice, "save -> load -> save is a fixed point");

  r2r::Theta theta;
  double cost = 0;
  const r2r::StrategyStatus best = s.best(&theta, &cost);
  if (best.ok()) R2R_FUZZ_CHECK(finite(theta) && !std::isnan(cost), "best() gives a finite theta and a cost");
  else R2R_FUZZ_CHECK(!best.message.empty(), "a failed best() says why");
  const r2r::StrategyStatus asked = s.ask(&theta);
  if (asked.ok()) R2R_FUZZ_CHECK(finite(theta), "ask() gives a finite theta");
  else R2R_FUZZ_CHECK(!asked.message.empty(), "a failed ask() says why");
  // The next input starts from the same place whatever this one did.
  R2R_FUZZ_CHECK(s.load_state(r.initial).ok(), "the strategy takes its own initial state back");
  return 0;
}
