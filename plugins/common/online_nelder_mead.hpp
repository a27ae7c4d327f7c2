// Online Nelder–Mead (case study §7): one cost evaluation per operation, driven from outside.
//
//   OnlineNelderMead nm(x0, step);          // vertices x0 and x0 + step·e_j
//   loop: x = nm.ask(); f = operate(x); nm.tell(f);
//
// The rules are those of Lagarias, Reeds, Wright & Wright (1998) as MATLAB's fminsearch implements them:
// reflection ρ = 1, expansion χ = 2 (accepted if f_e < f_r), outside contraction ψ = ½ (accepted if f_c ≤ f_r),
// inside contraction ψ = ½ (accepted if f_cc < f_worst), shrink σ = ½ toward the best vertex. The simplex is
// kept sorted by a stable sort after each iteration with the new vertex last, so ties keep the older vertex.
// NaN and ±∞ costs are ranked as +∞ (worst). Every point asked costs one evaluation, including each new
// vertex of a shrink. The method never stops: once the simplex has collapsed (every vertex within tol_x of the
// best in every coordinate) it keeps asking its best vertex and ignores the costs told for it, so a run of K
// operations always has K asks. Unlike fminsearch there is no TolFun test: the costs of r2r are absolute
// (A²·s, m/s) and an absolute function tolerance would have no meaning across devices.
//
// The core knows nothing of θ: it works on an n-dimensional vector with whatever cost the caller tells, so the
// same code serves nelder_mead (x = θ̂/θ_nom, J_IM), r2r_dm (J_DM) and strategies on a reduced space.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace r2r::plugins {

// Outside the class: a nested struct with member initialisers cannot be a default argument of its own class.
struct NelderMeadOptions {
  double reflection = 1.0;   // ρ
  double expansion = 2.0;    // χ
  double contraction = 0.5;  // ψ
  double shrink = 0.5;       // σ
  double tol_x = 1e-10;      // collapse when every vertex is within tol_x of the best, per coordinate (0: only
                             // when they coincide)
};

class OnlineNelderMead {
 public:
  // What the pending ask is for. Values are part of the saved state: append only.
  enum class Step : int {
    initial = 0,           // evaluating vertex index() of the initial simplex
    reflect = 1,
    expand = 2,
    contract_outside = 3,
    contract_inside = 4,
    shrink = 5,            // evaluating new vertex index() of a shrink
    collapsed = 6,         // the simplex has collapsed: re-asking the best vertex
  };

  using Options = NelderMeadOptions;

  // Everything that determines the future asks: what save/load round-trips.
  struct State {
    std::vector<double> vertices;  // (n+1)·n, vertex k at [k·n, (k+1)·n)
    std::vector<double> costs;     // n+1 (NaN where not yet evaluated)
    Step step = Step::initial;
    std::size_t index = 0;         // vertex being evaluated (initial, shrink)
    std::vector<double> centroid;  // n: of the n best vertices, this iteration
    std::vector<double> reflected; // n: x_r of this iteration
    double reflected_cost = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> pending;   // n: the point asked
    std::vector<double> best;      // n: best point told
    double best_cost = std::numeric_limits<double>::infinity();
    std::uint64_t evaluations = 0;
  };

  // Initial vertices x0 and x0 + steps[j]·e_j.
  OnlineNelderMead(const std::vector<double>& x0, const std::vector<double>& steps, Options options = {})
      : n_(x0.size()), opt_(options) {
    if (n_ == 0) throw std::invalid_argument("OnlineNelderMead: dimension 0");
    if (steps.size() != n_) throw std::invalid_argument("OnlineNelderMead: one step per coordinate");
    s_.vertices.assign((n_ + 1) * n_, 0.0);
    for (std::size_t k = 0; k <= n_; ++k)
      for (std::size_t j = 0; j < n_; ++j) s_.vertices[k * n_ + j] = x0[j] + (k == j + 1 ? steps[j] : 0.0);
    s_.costs.assign(n_ + 1, std::numeric_limits<double>::quiet_NaN());
    s_.centroid.assign(n_, 0.0);
    s_.reflected.assign(n_, 0.0);
    s_.pending = x0;
    s_.best = x0;
  }
  OnlineNelderMead(const std::vector<double>& x0, double step, Options options = {})
      : OnlineNelderMead(x0, std::vector<double>(x0.size(), step), options) {}

  std::size_t dimension() const { return n_; }
  const Options& options() const { return opt_; }

  // The point whose cost the next tell reports. Unchanged until that tell.
  const std::vector<double>& ask() const { return s_.pending; }
  Step step() const { return s_.step; }
  std::size_t index() const { return s_.index; }

  // The cost of ask(). NaN and ±∞ rank worst.
  void tell(double cost) {
    const double f = std::isfinite(cost) ? cost : std::numeric_limits<double>::infinity();
    ++s_.evaluations;
    if (s_.step != Step::collapsed && f < s_.best_cost) {  // strict: a tie keeps the older best
      s_.best = s_.pending;
      s_.best_cost = f;
    }
    switch (s_.step) {
      case Step::initial:
        s_.costs[s_.index] = f;
        if (++s_.index <= n_)
          s_.pending = vertex_copy(s_.index);
        else
          finish_iteration();
        break;
      case Step::reflect: on_reflected(f); break;
      case Step::expand:
        if (f < s_.reflected_cost)
          replace_worst(s_.pending, f);
        else
          replace_worst(s_.reflected, s_.reflected_cost);
        finish_iteration();
        break;
      case Step::contract_outside:
        if (f <= s_.reflected_cost) {
          replace_worst(s_.pending, f);
          finish_iteration();
        } else {
          begin_shrink();
        }
        break;
      case Step::contract_inside:
        if (f < s_.costs[n_]) {
          replace_worst(s_.pending, f);
          finish_iteration();
        } else {
          begin_shrink();
        }
        break;
      case Step::shrink:
        s_.costs[s_.index] = f;
        if (++s_.index <= n_)
          s_.pending = vertex_copy(s_.index);
        else
          finish_iteration();
        break;
      case Step::collapsed: break;  // keep asking the best vertex; its re-measured cost changes nothing
    }
  }

  // The best point told so far (x0 and +∞ before any finite cost).
  const std::vector<double>& best() const { return s_.best; }
  double best_cost() const { return s_.best_cost; }
  std::uint64_t evaluations() const { return s_.evaluations; }

  // Vertex k (sorted best first once the initial simplex is evaluated) and its cost.
  std::vector<double> vertex(std::size_t k) const { return vertex_copy(k); }
  double vertex_cost(std::size_t k) const { return s_.costs[k]; }
  // Whether vertex 0 is the best evaluated vertex (the initial simplex is evaluated, no shrink under way).
  bool has_best_vertex() const { return s_.step != Step::initial && s_.step != Step::shrink; }

  // The cost of vertex 0 measured again, outside the method's own sequence of asks (an extra operation, for
  // strategies that re-evaluate their best point under noise): it replaces the recorded cost, so that a lucky
  // low does not hold the simplex. The vertex keeps its place until the iteration's own sort. The pending ask
  // and the iteration's state are unchanged; the best point told (best()) is not affected.
  void remeasured_best(double cost) {
    if (!has_best_vertex()) return;
    s_.costs[0] = std::isfinite(cost) ? cost : std::numeric_limits<double>::infinity();
  }

  const State& state() const { return s_; }
  // Restores a state(). Returns "" on success, else what is inconsistent (and leaves *this unchanged).
  std::string restore(const State& s) {
    const std::size_t n = n_;
    if (s.vertices.size() != (n + 1) * n || s.costs.size() != n + 1 || s.centroid.size() != n ||
        s.reflected.size() != n || s.pending.size() != n || s.best.size() != n)
      return "sizes do not match dimension " + std::to_string(n);
    const int step = static_cast<int>(s.step);
    if (step < 0 || step > static_cast<int>(Step::collapsed)) return "unknown step " + std::to_string(step);
    if ((s.step == Step::initial && s.index > n) || (s.step == Step::shrink && (s.index < 1 || s.index > n)))
      return "vertex index " + std::to_string(s.index) + " out of range";
    for (double v : s.vertices)
      if (!std::isfinite(v)) return "non-finite vertex coordinate";
    for (double v : s.pending)
      if (!std::isfinite(v)) return "non-finite pending point";
    s_ = s;
    return "";
  }

 private:
  std::vector<double> vertex_copy(std::size_t k) const {
    return std::vector<double>(s_.vertices.begin() + static_cast<std::ptrdiff_t>(k * n_),
                               s_.vertices.begin() + static_cast<std::ptrdiff_t>((k + 1) * n_));
  }
  double& at(std::size_t k, std::size_t j) { return s_.vertices[k * n_ + j]; }

  // x = (1 + a) centroid − a·worst: reflection (a = ρ), expansion (ρχ), outside (ψρ) and inside (−ψ) contraction.
  std::vector<double> along(double a) const {
    std::vector<double> x(n_);
    for (std::size_t j = 0; j < n_; ++j) x[j] = (1.0 + a) * s_.centroid[j] - a * s_.vertices[n_ * n_ + j];
    return x;
  }

  void on_reflected(double f) {
    s_.reflected = s_.pending;
    s_.reflected_cost = f;
    const double f_best = s_.costs[0], f_second_worst = s_.costs[n_ - 1], f_worst = s_.costs[n_];
    if (f < f_best) {
      s_.pending = along(opt_.reflection * opt_.expansion);
      s_.step = Step::expand;
    } else if (f < f_second_worst) {
      replace_worst(s_.reflected, f);
      finish_iteration();
    } else if (f < f_worst) {
      s_.pending = along(opt_.contraction * opt_.reflection);
      s_.step = Step::contract_outside;
    } else {
      s_.pending = along(-opt_.contraction);
      s_.step = Step::contract_inside;
    }
  }

  void replace_worst(const std::vector<double>& x, double f) {
    for (std::size_t j = 0; j < n_; ++j) at(n_, j) = x[j];
    s_.costs[n_] = f;
  }

  // Shrink toward the best vertex; the n new vertices are asked one per operation.
  void begin_shrink() {
    for (std::size_t k = 1; k <= n_; ++k) {
      for (std::size_t j = 0; j < n_; ++j) at(k, j) = at(0, j) + opt_.shrink * (at(k, j) - at(0, j));
      s_.costs[k] = std::numeric_limits<double>::quiet_NaN();
    }
    s_.step = Step::shrink;
    s_.index = 1;
    s_.pending = vertex_copy(1);
  }

  // Stable sort (ties keep their order: the replaced worst vertex sits last, so older vertices win ties),
  // then either collapse or start the next iteration with its reflection.
  void finish_iteration() {
    std::vector<std::size_t> order(n_ + 1);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return s_.costs[a] < s_.costs[b]; });
    State sorted = s_;
    for (std::size_t k = 0; k <= n_; ++k) {
      sorted.costs[k] = s_.costs[order[k]];
      for (std::size_t j = 0; j < n_; ++j) sorted.vertices[k * n_ + j] = s_.vertices[order[k] * n_ + j];
    }
    s_.vertices.swap(sorted.vertices);
    s_.costs.swap(sorted.costs);

    double spread = 0.0;
    for (std::size_t k = 1; k <= n_; ++k)
      for (std::size_t j = 0; j < n_; ++j) spread = std::max(spread, std::abs(at(k, j) - at(0, j)));
    s_.index = 0;
    if (spread <= opt_.tol_x) {
      s_.step = Step::collapsed;
      s_.pending = vertex_copy(0);
      return;
    }
    for (std::size_t j = 0; j < n_; ++j) {
      double sum = 0.0;
      for (std::size_t k = 0; k < n_; ++k) sum += at(k, j);
      s_.centroid[j] = sum / static_cast<double>(n_);
    }
    s_.pending = along(opt_.reflection);
    s_.step = Step::reflect;
  }

  std::size_t n_;
  Options opt_;
  State s_;
};

}  // namespace r2r::plugins
