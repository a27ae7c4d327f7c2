// Saving and restoring an OnlineNelderMead inside a strategy's state (state_codec.hpp format), for strategies
// that embed the simplex next to state of their own (ceres' safeguard, subspace's reduced search). Every field
// carries `prefix` so that a state holding several parts stays readable.
#pragma once

#include <cstdint>
#include <string>

#include "online_nelder_mead.hpp"
#include "state_codec.hpp"

namespace r2r::plugins {

inline void write_nelder_mead(StateWriter& w, const std::string& prefix, const OnlineNelderMead& nm) {
  const OnlineNelderMead::State& s = nm.state();
  w.integer(prefix + "step", static_cast<int>(s.step));
  w.integer(prefix + "index", static_cast<std::int64_t>(s.index));
  w.integer(prefix + "evaluations", static_cast<std::int64_t>(s.evaluations));
  w.numbers(prefix + "vertices", s.vertices);
  w.numbers(prefix + "costs", s.costs);
  w.numbers(prefix + "centroid", s.centroid);
  w.numbers(prefix + "reflected", s.reflected);
  w.number(prefix + "reflected_cost", s.reflected_cost);
  w.numbers(prefix + "pending", s.pending);
  w.numbers(prefix + "best", s.best);
  w.number(prefix + "best_cost", s.best_cost);
}

// Reads what write_nelder_mead wrote into `nm` (which must have the right dimension); a state that is
// inconsistent fails through r, leaving `nm` unchanged.
inline void read_nelder_mead(StateReader& r, const std::string& prefix, OnlineNelderMead* nm) {
  const std::size_t n = nm->dimension();
  OnlineNelderMead::State s;
  s.step = static_cast<OnlineNelderMead::Step>(r.integer(prefix + "step"));
  const std::int64_t index = r.integer(prefix + "index"), evaluations = r.integer(prefix + "evaluations");
  if (index < 0 || evaluations < 0) r.fail("negative simplex index or evaluation count");
  s.index = static_cast<std::size_t>(index);
  s.evaluations = static_cast<std::uint64_t>(evaluations);
  s.vertices = r.numbers(prefix + "vertices", (n + 1) * n);
  s.costs = r.numbers(prefix + "costs", n + 1);
  s.centroid = r.numbers(prefix + "centroid", n);
  s.reflected = r.numbers(prefix + "reflected", n);
  s.reflected_cost = r.number(prefix + "reflected_cost");
  s.pending = r.numbers(prefix + "pending", n);
  s.best = r.numbers(prefix + "best", n);
  s.best_cost = r.number(prefix + "best_cost");
  OnlineNelderMead restored = *nm;
  const std::string why = restored.restore(s);
  if (!why.empty()) r.fail("simplex: " + why);
  *nm = restored;
}

}  // namespace r2r::plugins
