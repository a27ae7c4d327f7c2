// coordinate_search: an example strategy plugin, small on purpose. Compass search on x = θ̂/θ_nom: from the
// best point, try ±step along each adapted coordinate in turn, move on any improvement, halve the step after a
// sweep without one. Points outside the bounds are skipped, never asked. One evaluation per operation.
//
// Options (YAML): shrink (0 < shrink < 1, default 0.5).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/adapt/cost.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"

namespace {

using r2r::sdk::Error;

class CoordinateSearch final : public r2r::sdk::Strategy {
 public:
  explicit CoordinateSearch(const r2r::sdk::Problem& p) : p_(p), step_(p.initial_step) {
    // x_k = θ̂_j/scale(j): θ̂_j/θ_nom,j, and θ̂10 in units of theta10_scale for the extended model's θ10.
    for (int j : p.adapted) x_.push_back(p.start(j));
    r2r::sdk::OptionReader opts("coordinate_search", p.options_yaml);
    shrink_ = opts.number("shrink", 0.5);
    opts.check(shrink_ > 0.0 && shrink_ < 1.0, "shrink", "must be in (0, 1)");
    opts.finish();
    if (p.adapted.empty()) throw Error(R2R_ERR_INVALID_ARGUMENT, "coordinate_search: nothing to adapt");
    pending_ = x_;  // operation 1: the nominal point
  }

  void ask(r2r::sdk::ThetaOut theta) override {
    for (std::size_t j = 0; j < r2r::sdk::kThetaSize; ++j) theta[j] = p_.theta_nominal[j];
    for (std::size_t k = 0; k < pending_.size(); ++k) {
      const int j = p_.adapted[k];
      theta[static_cast<std::size_t>(j - 1)] = p_.scale(j) * pending_[k];
    }
  }

  void tell(const r2r::sdk::Observation& obs) override {
    double J = std::numeric_limits<double>::infinity();  // a failed ask ranks worst (case study §7)
    if (obs.cost_forced())
      J = obs.forced_cost;
    else if (!obs.fallback && !obs.i.empty())
      J = r2r::cost_im(obs.i.data(), obs.y2_hat.data(), obs.i.size(), obs.f_s);
    if (!std::isfinite(J)) J = std::numeric_limits<double>::infinity();
    if (J < f_) {
      f_ = J;
      x_ = pending_;
      misses_ = 0;
    } else if (started_) {
      ++misses_;
    }
    started_ = true;
    next_point();
  }

  double best(r2r::sdk::ThetaOut theta) override {
    const std::vector<double> keep = pending_;
    pending_ = x_;
    ask(theta);
    pending_ = keep;
    return f_;
  }

  // Plain text, hex floats for an exact round trip, a version line and the dimension to refuse foreign state.
  std::string save_state() override {
    std::ostringstream s;
    s << "coordinate_search 1 " << x_.size() << "\n" << hex(f_) << " " << hex(step_) << " " << probe_ << " "
      << misses_ << " " << (started_ ? 1 : 0) << "\n";
    for (std::size_t k = 0; k < x_.size(); ++k) s << hex(x_[k]) << " " << hex(pending_[k]) << "\n";
    s << "end\n";
    return s.str();
  }

  void load_state(std::string_view bytes) override {
    std::istringstream s{std::string(bytes)};
    std::string tag, end;
    int version = 0, started = 0;
    std::size_t n = 0, probe = 0, misses = 0;
    std::string f, step;
    s >> tag >> version >> n >> f >> step >> probe >> misses >> started;
    if (!s || tag != "coordinate_search" || version != 1 || n != x_.size())
      throw Error(R2R_ERR_INVALID_STATE, "coordinate_search: not a state of this strategy and problem");
    std::vector<double> x(n), pending(n);
    for (std::size_t k = 0; k < n; ++k) {
      std::string a, b;
      s >> a >> b;
      x[k] = unhex(a);
      pending[k] = unhex(b);
    }
    s >> end;
    if (!s || end != "end" || probe >= 2 * n)
      throw Error(R2R_ERR_INVALID_STATE, "coordinate_search: truncated or corrupt state");
    f_ = unhex(f);
    step_ = unhex(step);
    probe_ = probe;
    misses_ = misses;
    started_ = started != 0;
    x_ = x;
    pending_ = pending;
  }

 private:
  static std::string hex(double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%a", v);
    return buf;
  }
  static double unhex(const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    if (s.empty() || *end != '\0') throw Error(R2R_ERR_INVALID_STATE, "coordinate_search: bad number '" + s + "'");
    return v;
  }

  // The next probe x ± step·e_k inside the bounds; after a sweep of misses, a smaller step.
  void next_point() {
    const std::size_t n = x_.size();
    for (std::size_t tries = 0; tries < 4 * n + 2; ++tries) {
      if (misses_ >= 2 * n) {
        step_ *= shrink_;
        misses_ = 0;
      }
      const std::size_t k = probe_ / 2;
      const double sign = probe_ % 2 == 0 ? 1.0 : -1.0;
      probe_ = (probe_ + 1) % (2 * n);
      std::vector<double> y = x_;
      y[k] += sign * step_;
      if (y[k] >= p_.lower[k] && y[k] <= p_.upper[k]) {
        pending_ = y;
        return;
      }
      ++misses_;  // outside the bounds: counts as a miss, costs no operation
    }
    pending_ = x_;  // the step has underflowed the bounds on every side: re-ask the best point
  }

  r2r::sdk::Problem p_;
  std::vector<double> x_;
  std::vector<double> pending_;
  double f_ = std::numeric_limits<double>::infinity();
  double step_;
  double shrink_ = 0.5;
  std::size_t probe_ = 0;
  std::size_t misses_ = 0;
  bool started_ = false;
};

}  // namespace

R2R_EXPORT_STRATEGY(CoordinateSearch, "coordinate_search", "0.1.0")
