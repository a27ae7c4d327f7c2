#include "run_timing.hpp"

#include <chrono>

namespace r2r::sim {

namespace {

using Clock = std::chrono::steady_clock;

const r2r_strategy_api* g_real = nullptr;  // the plugin's own table
double g_seconds = 0.0;                    // time spent in it since the last take

// Adds the duration of one forwarded call.
class Stopwatch {
 public:
  Stopwatch() : start_(Clock::now()) {}
  Stopwatch(const Stopwatch&) = delete;
  Stopwatch& operator=(const Stopwatch&) = delete;
  ~Stopwatch() { g_seconds += std::chrono::duration<double>(Clock::now() - start_).count(); }

 private:
  Clock::time_point start_;
};

r2r_strategy_handle* timed_create(const r2r_problem* problem, r2r_error* error) {
  return g_real->create(problem, error);
}
void timed_destroy(r2r_strategy_handle* handle) { g_real->destroy(handle); }
std::int32_t timed_ask(r2r_strategy_handle* handle, double* theta, std::size_t n, r2r_error* error) {
  const Stopwatch w;
  return g_real->ask(handle, theta, n, error);
}
std::int32_t timed_tell(r2r_strategy_handle* handle, const r2r_observation* observation, r2r_error* error) {
  const Stopwatch w;
  return g_real->tell(handle, observation, error);
}
std::int32_t timed_best(r2r_strategy_handle* handle, double* theta, std::size_t n, double* cost, r2r_error* error) {
  const Stopwatch w;
  return g_real->best(handle, theta, n, cost, error);
}
std::int32_t timed_save(r2r_strategy_handle* handle, r2r_state_writer write, void* context, r2r_error* error) {
  return g_real->save_state(handle, write, context, error);
}
std::int32_t timed_load(r2r_strategy_handle* handle, const char* bytes, std::size_t len, r2r_error* error) {
  return g_real->load_state(handle, bytes, len, error);
}

r2r_strategy_api g_table{};

}  // namespace

double take_strategy_seconds() {
  const double s = g_seconds;
  g_seconds = 0.0;
  return s;
}

StrategyPlugin timed(const StrategyPlugin& plugin) {
  g_real = plugin.api;
  g_table = *plugin.api;  // id, version, sizes as the plugin declares them
  g_table.create = &timed_create;
  g_table.destroy = &timed_destroy;
  g_table.ask = &timed_ask;
  g_table.tell = &timed_tell;
  g_table.best = &timed_best;
  g_table.save_state = &timed_save;
  g_table.load_state = &timed_load;
  StrategyPlugin t = plugin;
  t.api = &g_table;
  return t;
}

}  // namespace r2r::sim
