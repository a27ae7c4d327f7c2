#include "model_jacobian.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <ceres/jet.h>

#include "r2r/model/rho.hpp"

namespace r2r::plugins {

namespace {

inline double value(double v) { return v; }
template <int N>
inline double value(const ceres::Jet<double, N>& v) {
  return v.a;
}

enum class Phase { held_open, free, held_closed };

// The model's physical parameters (rho_of of θ, docs/model.md) in the scalar type T, with the reciprocals the
// simulator's magnetic circuit precomputes.
template <class T>
struct ModelParameters {
  T inv_m, k_s, z_s, c, k_g, R_g0, R_c0, inv_lambda_sat, R, eps, inv_one_plus_eps;
  double lambda_sat = 0.0;  // the admissible set's bound (a value: it decides, never differentiates)
  double z_min = 0.0, z_max = 0.0;
  bool eddy = false;        // the eddy loop's terms are evaluated (θ10 free or nonzero)
};

// rho_of(θ(x), z_min, z_max) of sdk/src/model/theta.cpp in T, x seeded by the caller.
template <class T>
ModelParameters<T> parameters_of(const FitModel& model, const T* x, double R) {
  std::array<T, Theta::kSize + 1> th;  // 1-based
  for (int j = 1; j <= Theta::kSize; ++j) th[static_cast<std::size_t>(j)] = T(model.theta_nominal(j));
  bool eddy_free = false;
  for (std::size_t k = 0; k < model.free.size(); ++k) {
    th[static_cast<std::size_t>(model.free[k])] = model.scale(model.free[k]) * x[k];
    if (model.free[k] == Theta::kEddy) eddy_free = true;
  }
  th[7] = T(R);
  ModelParameters<T> p;
  p.z_min = model.z_min;
  p.z_max = model.z_max;
  p.k_g = (th[8] - th[9]) / (model.z_max - model.z_min);
  p.R_g0 = th[9] - p.k_g * model.z_min;
  const T m = p.k_g * p.k_g / th[4];
  p.inv_m = 1.0 / m;
  p.k_s = th[1] * m;
  p.c = th[2] * m;
  p.z_s = (-th[3] / th[1] - p.R_g0) / p.k_g;
  p.R_c0 = th[5];
  p.lambda_sat = value(th[6]);
  p.inv_lambda_sat = 1.0 / th[6];
  p.R = th[7];
  p.eps = th[static_cast<std::size_t>(Theta::kEddy)] * R;
  p.inv_one_plus_eps = 1.0 / (1.0 + p.eps);
  p.eddy = eddy_free || value(p.eps) != 0.0;
  return p;
}

template <class T>
struct State {
  T z, v, lambda;
};

template <class T>
struct Model {
  const ModelParameters<T>& p;

  T magnetizing_current(const T& z, const T& lambda) const {
    using std::abs;
    return lambda * (p.R_g0 + p.k_g * z + p.R_c0 / (1.0 - abs(lambda) * p.inv_lambda_sat));
  }
  T flux_rate(const T& z, const T& lambda, double u) const {
    const T rate = u - p.R * magnetizing_current(z, lambda);
    return p.eddy ? rate * p.inv_one_plus_eps : rate;
  }
  // i(t_k⁺): the magnetizing current plus the eddy loop's share of λ̇ under the voltage just applied.
  T coil_current(const T& z, const T& lambda, double u) const {
    const T i_m = magnetizing_current(z, lambda);
    if (!p.eddy) return i_m;
    return i_m + p.eps * ((u - p.R * i_m) * p.inv_one_plus_eps) / p.R;
  }
  T net_force(const T& z, const T& v, const T& lambda) const {
    return -p.k_s * (z - p.z_s) - p.c * v - 0.5 * p.k_g * lambda * lambda;
  }
  double stop(Phase phase) const { return phase == Phase::held_closed ? p.z_min : p.z_max; }

  void rhs(Phase phase, const State<T>& y, double u, State<T>* dy) const {
    if (phase == Phase::free) {
      dy->z = y.v;
      dy->v = net_force(y.z, y.v, y.lambda) * p.inv_m;
      dy->lambda = flux_rate(y.z, y.lambda, u);
    } else {
      dy->z = T(0.0);
      dy->v = T(0.0);
      dy->lambda = flux_rate(T(stop(phase)), y.lambda, u);
    }
  }
  bool admissible(const State<T>& y) const {
    return std::fabs(value(y.lambda)) < p.lambda_sat && std::fabs(value(y.z)) < 1e3 && std::fabs(value(y.v)) < 1e6;
  }
  // Classical RK4 of step h under the constant u; false when a stage leaves the admissible set.
  bool rk4(Phase phase, const State<T>& y, double u, double h, State<T>* out) const {
    State<T> k1, k2, k3, k4, s;
    auto stage = [&](const State<T>& k, double c) {
      s.z = y.z + c * k.z;
      s.v = y.v + c * k.v;
      s.lambda = y.lambda + c * k.lambda;
      return admissible(s);
    };
    rhs(phase, y, u, &k1);
    if (!stage(k1, 0.5 * h)) return false;
    rhs(phase, s, u, &k2);
    if (!stage(k2, 0.5 * h)) return false;
    rhs(phase, s, u, &k3);
    if (!stage(k3, h)) return false;
    rhs(phase, s, u, &k4);
    out->z = y.z + h / 6.0 * (k1.z + 2.0 * k2.z + 2.0 * k3.z + k4.z);
    out->v = y.v + h / 6.0 * (k1.v + 2.0 * k2.v + 2.0 * k3.v + k4.v);
    out->lambda = y.lambda + h / 6.0 * (k1.lambda + 2.0 * k2.lambda + 2.0 * k3.lambda + k4.lambda);
    return admissible(*out);
  }
  // The event function of a phase (a crossing is a fall through 0): the arrival at either stop in free flight
  // (the nearer one decides), the net force turning away from the stop while held.
  double event(Phase phase, const State<T>& y) const {
    switch (phase) {
      case Phase::free: return std::min(value(y.z) - p.z_min, p.z_max - value(y.z));
      case Phase::held_closed: return -value(net_force(T(p.z_min), T(0.0), y.lambda));
      case Phase::held_open: return value(net_force(T(p.z_max), T(0.0), y.lambda));
    }
    return 1.0;
  }
};

// The values alone: the event's location needs no derivatives.
template <class T>
State<double> values(const State<T>& y) {
  return {value(y.z), value(y.v), value(y.lambda)};
}

template <class T>
class Integration {
 public:
  Integration(const ModelParameters<T>& p, const ModelParameters<double>& pv) : model_{p}, values_{pv} {}

  // Integrates from *t to t_end under u; false when the model leaves its domain.
  bool interval(double t_end, double u, double h_nominal, double* t) {
    for (int events = 0; t_end - *t > 1e-15; ) {
      double h = std::min(h_nominal, t_end - *t);
      State<T> yb;
      int halvings = 0;
      while (!model_.rk4(phase_, y_, u, h, &yb)) {
        h *= 0.5;  // the flux came too close to saturation for this step: refine
        if (++halvings > 60) return false;
      }
      const double g_a = model_.event(phase_, y_), g_b = model_.event(phase_, yb);
      if (g_a > 0.0 && g_b <= 0.0) {
        if (++events > 1000) return false;  // chattering: not a model a fit can use
        const double tau = locate(u, h, g_a, g_b);
        if (tau < h && !model_.rk4(phase_, y_, u, tau, &yb)) return false;
        y_ = yb;
        *t += tau;
        transition();
        continue;
      }
      y_ = yb;
      *t += h;
    }
    // Beyond a stop without a located crossing (it left and returned within numerical noise): it arrives now.
    if (phase_ == Phase::free && (value(y_.z) < model_.p.z_min || value(y_.z) > model_.p.z_max)) transition();
    return true;
  }

  const State<T>& state() const { return y_; }
  Phase phase() const { return phase_; }
  const Model<T>& model() const { return model_; }

 private:
  // The step length in (0, h] at (or just past) the crossing, Illinois on the values (as the simulator).
  double locate(double u, double h, double g_lo, double g_hi) const {
    const State<double> y = values(y_);
    double lo = 0.0, hi = h;
    const double tol = 1e-9 * h + 1e-18;
    int side = 0;
    State<double> ym;
    for (int it = 0; it < 100 && hi - lo > tol; ++it) {
      double m = hi - g_hi * (hi - lo) / (g_hi - g_lo);
      if (!(m > lo && m < hi)) m = 0.5 * (lo + hi);
      if (!values_.rk4(phase_, y, u, m, &ym)) {
        hi = m;
        continue;
      }
      const double gm = values_.event(phase_, ym);
      if (gm > 0.0) {
        lo = m, g_lo = gm;
        if (side == -1) g_hi *= 0.5;
        side = -1;
      } else {
        hi = m, g_hi = gm;
        if (side == +1) g_lo *= 0.5;
        side = +1;
      }
    }
    return hi;
  }

  // The automaton's reset at the located event (restitution 0: every arrival sticks).
  void transition() {
    const ModelParameters<T>& p = model_.p;
    if (phase_ == Phase::free) {
      const bool closed = value(y_.z) - p.z_min < p.z_max - value(y_.z);
      y_.z = T(closed ? p.z_min : p.z_max);
      y_.v = T(0.0);
      const double force = value(model_.net_force(y_.z, y_.v, y_.lambda));
      if (closed && force <= 0.0) phase_ = Phase::held_closed;
      if (!closed && force >= 0.0) phase_ = Phase::held_open;
    } else {
      phase_ = Phase::free;  // leaves the stop at rest
      y_.v = T(0.0);
    }
  }

  Model<T> model_;
  Model<double> values_;
  Phase phase_ = Phase::held_open;
  State<T> y_{T(model_.p.z_max), T(0.0), T(0.0)};
};

template <int N>
bool jacobian_with(const FitModel& model, const std::vector<double>& x, const FitData& data, int samples,
                   int substeps, double* jacobian, std::vector<double>* current) {
  using J = ceres::Jet<double, N>;
  const std::size_t n = model.free.size();
  std::vector<J> xj(n);
  for (std::size_t k = 0; k < n; ++k) xj[k] = J(x[k], static_cast<int>(k));
  const ModelParameters<J> p = parameters_of<J>(model, xj.data(), data.R);
  const ModelParameters<double> pv = parameters_of<double>(model, x.data(), data.R);
  Integration<J> run(p, pv);
  const double h = model.timeline.dt() / substeps;
  double t = 0.0;
  if (current != nullptr) current->resize(static_cast<std::size_t>(samples));
  for (int k = 0; k < samples; ++k) {
    const auto s = static_cast<std::size_t>(k);
    const State<J>& y = run.state();
    const J z = run.phase() == Phase::free ? y.z : J(run.model().stop(run.phase()));
    const J i = run.model().coil_current(z, y.lambda, data.u[s]);
    if (!std::isfinite(i.a)) return false;
    for (std::size_t j = 0; j < n; ++j) {
      const double d = i.v[static_cast<Eigen::Index>(j)];
      if (!std::isfinite(d)) return false;
      jacobian[s * n + j] = d;
    }
    if (current != nullptr) (*current)[s] = i.a;
    if (!run.interval(model.timeline.t(k + 1), data.u[s], h, &t)) return false;
  }
  return true;
}

}  // namespace

bool model_jacobian(const FitModel& model, const std::vector<double>& x, const FitData& data, int samples,
                    int substeps, double* jacobian, std::vector<double>* current) {
  const std::size_t n = model.free.size();
  if (n == 0 || x.size() != n || samples < 0 || static_cast<std::size_t>(samples) > data.u.size() || substeps < 1)
    return false;
  for (double v : x)
    if (!std::isfinite(v)) return false;
  if (!rho_of(theta_of_fit(model, x, data.R), model.z_min, model.z_max).validate().empty()) return false;
  // One instantiation per width: the dual numbers carry exactly p derivatives for the usual fits (8: θ1..θ6 and
  // the stops; 9: with θ10), at most 10.
  bool ok = false;
  if (n <= 8) ok = jacobian_with<8>(model, x, data, samples, substeps, jacobian, current);
  else if (n == 9) ok = jacobian_with<9>(model, x, data, samples, substeps, jacobian, current);
  else if (n == 10) ok = jacobian_with<10>(model, x, data, samples, substeps, jacobian, current);
  if (!ok || !model.sensor) return ok;
  // The sensor is linear (affine with its offset): the sensed current's derivative is the sensor's linear part
  // applied to the coil current's, column by column. Causal, so the first `samples` samples need no later ones.
  // The eddy loop's jumps at the sample instants depend on θ10 alone (R is the operation's): the θ10 column's
  // own jumps are their derivative.
  const double theta10 = theta_of_fit(model, x, data.R)(Theta::kEddy);
  std::vector<double> column(static_cast<std::size_t>(samples));
  for (std::size_t j = 0; j < n; ++j) {
    const auto at = [&](int k) { return static_cast<std::size_t>(k) * n + j; };
    for (int k = 0; k < samples; ++k) column[static_cast<std::size_t>(k)] = jacobian[at(k)];
    std::vector<double> d_jumps;
    if (model.free[j] == Theta::kEddy) {
      d_jumps = current_jumps(data, theta10, samples, true);
      for (double& v : d_jumps) v *= model.scale(Theta::kEddy);
    }
    model.sensor->sense(column, false, d_jumps);
    for (int k = 0; k < samples; ++k) jacobian[at(k)] = column[static_cast<std::size_t>(k)];
  }
  if (current != nullptr) model.sensor->sense(*current, true, current_jumps(data, theta10, samples));
  return true;
}

}  // namespace r2r::plugins
