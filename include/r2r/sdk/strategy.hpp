// The C++ side of the strategy plugin ABI, header-only: what a plugin author writes against.
//
//   class MyStrategy final : public r2r::sdk::Strategy {
//    public:
//     explicit MyStrategy(const r2r::sdk::Problem& problem);   // throw r2r::sdk::Error to reject
//     void ask(r2r::sdk::ThetaOut theta) override;
//     void tell(const r2r::sdk::Observation& observation) override;
//     double best(r2r::sdk::ThetaOut theta) override;
//     std::string save_state() override;
//     void load_state(std::string_view bytes) override;
//   };
//   R2R_EXPORT_STRATEGY(MyStrategy, "my_id", "1.0.0")
//
// The macro generates the C entry point and trampolines that copy the C structs into std types, call the
// class, and turn every exception into an error code plus message: nothing C++ crosses the boundary.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <new>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "r2r/sdk/strategy_abi.h"

namespace r2r::sdk {

// θ1..θ10 at [0..9]: θ10 = 1/R_e of the extended model (§11), 0 (and never adapted) unless the host's model has it.
inline constexpr std::size_t kThetaSize = R2R_THETA_SIZE_1_1;
inline constexpr int kEddy = 10;  // the 1-based index of θ10
using ThetaOut = std::span<double, kThetaSize>;
using ThetaIn = std::span<const double, kThetaSize>;

// The structs as a 1.0 host fills them end where the 1.1 fields begin; a 1.1 host's problem where 1.2's do.
inline constexpr std::size_t kProblemSize_1_0 = offsetof(r2r_problem, theta10_nominal);
inline constexpr std::size_t kProblemSize_1_1 = offsetof(r2r_problem, sensor_gain);
inline constexpr std::size_t kObservationSize_1_0 = offsetof(r2r_observation, theta10_asked);

// What a strategy throws to fail a call; the trampoline returns code() and what() to the host.
class Error : public std::runtime_error {
 public:
  Error(std::int32_t code, const std::string& message) : std::runtime_error(message), code_(code) {}
  std::int32_t code() const noexcept { return code_; }

 private:
  std::int32_t code_;
};

// The operation geometry of case study §5, SI units.
struct Geometry {
  double t_p = 0, T = 0, t_f = 0, f_s = 0, margin = 0, margin_ramp = 0;
  double u_min = 0, u_max = 0, z_min = 0, z_max = 0;
};

// The current sensor between the coil current and the samples (ABI 1.2; r2r_problem's sensor_* fields): what
// the observation's i and y2_hat are, seen from the coil. At identity from a host of 1.1 or older.
struct Sensor {
  double gain = 1.0;      // reading / current, 1
  double offset = 0.0;    // A
  double cutoff = 0.0;    // Hz (0: no filter)
  int order = 1;          // 1 or 2
  double q = 0.7071067811865476;
  double delay = 0.0;     // samples
  bool active() const { return gain != 1.0 || offset != 0.0 || cutoff != 0.0 || delay != 0.0; }
};

// r2r_problem copied into owning std types (the C pointers are valid only during create).
//
// The search coordinate of adapted component j is x_j = θ̂_j / scale(j): θ̂_j/θ_nom,j for θ1..θ9 (§7), θ̂10 in
// units of theta10_scale for θ10 (it has no nonzero nominal to divide by, §11). Operation 1 asks x_j = start(j)
// (1 for θ1..θ9), a simplex starts with steps step(j).
struct Problem {
  std::int32_t mapping = R2R_MAPPING_PAPER;
  std::array<double, kThetaSize> theta_nominal{};  // θ_nom,1..10
  std::vector<int> adapted;      // 1-based θ indices
  std::vector<double> lower;     // bounds on x_j = θ̂_j/scale(j), one per adapted component
  std::vector<double> upper;
  double initial_step = 0.05;    // θ1..θ9
  double theta10_scale = 1e-3;   // S per unit
  double theta10_step = 1.0;     // units
  std::uint64_t seed = 0;
  std::string options_yaml;
  Geometry geometry;
  Sensor sensor;

  double scale(int j) const { return j == kEddy ? theta10_scale : theta_nominal[static_cast<std::size_t>(j - 1)]; }
  double start(int j) const { return theta_nominal[static_cast<std::size_t>(j - 1)] / scale(j); }
  double step(int j) const { return j == kEddy ? theta10_step : initial_step; }
  bool adapts(int j) const { return std::find(adapted.begin(), adapted.end(), j) != adapted.end(); }

  static Problem from_c(const r2r_problem& p) {
    if (p.struct_size < kProblemSize_1_0)
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem.struct_size " + std::to_string(p.struct_size) +
                                                " is smaller than ABI 1.0's " + std::to_string(kProblemSize_1_0));
    if (p.n_adapted > 0 && (p.adapted == nullptr || p.lower == nullptr || p.upper == nullptr))
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem: adapted, lower or upper is null");
    if (p.options_yaml_len > 0 && p.options_yaml == nullptr)
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem: options_yaml is null but its length is not 0");
    Problem q;
    q.mapping = p.mapping;
    std::copy(p.theta_nominal, p.theta_nominal + R2R_THETA_SIZE, q.theta_nominal.begin());
    // A 1.0 host knows no θ10: the model of §3 (θ10 = 0), with the default scale 1/(20 R_nom).
    const bool extended = p.struct_size >= kProblemSize_1_1;
    q.theta_nominal[kEddy - 1] = extended ? p.theta10_nominal : 0.0;
    q.theta10_scale = extended ? p.theta10_scale : 1.0 / (20.0 * p.theta_nominal[6]);
    q.theta10_step = extended ? p.theta10_step : 1.0;
    q.adapted.assign(p.adapted, p.adapted + p.n_adapted);
    q.lower.assign(p.lower, p.lower + p.n_adapted);
    q.upper.assign(p.upper, p.upper + p.n_adapted);
    q.initial_step = p.initial_step;
    q.seed = p.seed;
    if (p.options_yaml_len > 0) q.options_yaml.assign(p.options_yaml, p.options_yaml_len);
    q.geometry = {p.t_p, p.T, p.t_f, p.f_s, p.margin, p.margin_ramp, p.u_min, p.u_max, p.z_min, p.z_max};
    // A zero-filled block (a host that zero-initialises the struct and sets only what it knows) is no sensor.
    const bool zero_sensor = p.sensor_gain == 0.0 && p.sensor_offset == 0.0 && p.sensor_cutoff == 0.0 &&
                             p.sensor_q == 0.0 && p.sensor_delay == 0.0 && p.sensor_order == 0;
    if (p.struct_size >= sizeof(r2r_problem) && !zero_sensor) {
      q.sensor = {p.sensor_gain, p.sensor_offset, p.sensor_cutoff, p.sensor_order, p.sensor_q, p.sensor_delay};
      const Sensor& c = q.sensor;
      if (!(std::isfinite(c.gain) && c.gain > 0.0 && std::isfinite(c.offset) && std::isfinite(c.cutoff) &&
            c.cutoff >= 0.0 && (c.order == 1 || c.order == 2) && std::isfinite(c.q) && c.q > 0.0 &&
            std::isfinite(c.delay) && c.delay >= 0.0))
        throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem: the sensor_* fields are not a sensor (gain > 0, cutoff "
                                              ">= 0, order 1 or 2, q > 0, delay >= 0, all finite)");
    }
    if (q.adapts(kEddy) && !extended)
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem: θ10 is adapted but the host's problem has no θ10 fields");
    if (q.adapts(kEddy) && !(std::isfinite(q.theta10_scale) && q.theta10_scale > 0.0))
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_problem: theta10_scale must be positive to adapt θ10");
    return q;
  }
};

// A view of r2r_observation, valid only during tell (θ̂ is copied: the C arrays stop at θ9).
struct Observation {
 private:
  std::array<double, kThetaSize> asked_{}, used_{};

 public:
  std::int64_t operation = 0;
  ThetaIn theta_asked;
  ThetaIn theta_used;
  double forced_cost = std::numeric_limits<double>::quiet_NaN();
  bool fallback = false;
  bool asked_feasible = true;
  bool asked_in_bounds = true;
  bool closed_known = false;
  bool closed_in_window = false;
  bool failure = false;
  bool impact_measured = false;
  std::span<const double> i;       // sampled current, A
  std::span<const double> y2_hat;  // predicted current of theta_used, unclipped, A
  std::span<const double> u;       // applied voltage, V
  double f_s = 0;
  double v_c = std::numeric_limits<double>::quiet_NaN();
  double v_c_first = std::numeric_limits<double>::quiet_NaN();
  double R_hat = std::numeric_limits<double>::quiet_NaN();

  // The host decided the asked point's cost (+∞ for a failed ask, §7): use forced_cost, not the data.
  bool cost_forced() const { return !std::isnan(forced_cost); }

  Observation(const Observation&) = delete;  // the spans point into this object
  Observation& operator=(const Observation&) = delete;

  explicit Observation(const r2r_observation& o)
      : operation(o.operation), theta_asked(asked_.data(), kThetaSize), theta_used(used_.data(), kThetaSize) {
    if (o.struct_size < kObservationSize_1_0)
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_observation.struct_size " + std::to_string(o.struct_size) +
                                                " is smaller than ABI 1.0's " + std::to_string(kObservationSize_1_0));
    std::copy(o.theta_asked, o.theta_asked + R2R_THETA_SIZE, asked_.begin());
    std::copy(o.theta_used, o.theta_used + R2R_THETA_SIZE, used_.begin());
    const bool extended = o.struct_size >= sizeof(r2r_observation);  // a 1.0 host: θ10 = 0, the model of §3
    asked_[kEddy - 1] = extended ? o.theta10_asked : 0.0;
    used_[kEddy - 1] = extended ? o.theta10_used : 0.0;
    if (o.n > 0 && (o.i == nullptr || o.y2_hat == nullptr || o.u == nullptr))
      throw Error(R2R_ERR_INVALID_ARGUMENT, "r2r_observation: i, y2_hat or u is null but n > 0");
    forced_cost = o.forced_cost;
    fallback = (o.flags & R2R_OBS_FALLBACK) != 0;
    asked_feasible = (o.flags & R2R_OBS_ASKED_FEASIBLE) != 0;
    asked_in_bounds = (o.flags & R2R_OBS_ASKED_IN_BOUNDS) != 0;
    closed_known = (o.flags & R2R_OBS_CLOSED_KNOWN) != 0;
    closed_in_window = (o.flags & R2R_OBS_CLOSED_IN_WINDOW) != 0;
    failure = (o.flags & R2R_OBS_FAILURE) != 0;
    impact_measured = (o.flags & R2R_OBS_IMPACT_MEASURED) != 0;
    if (o.n > 0) {
      i = {o.i, o.n};
      y2_hat = {o.y2_hat, o.n};
      u = {o.u, o.n};
    }
    f_s = o.f_s;
    v_c = o.v_c;
    v_c_first = o.v_c_first;
    R_hat = o.R_hat;
  }
};

// A strategy: the adaptation law behind one plugin handle. Not copyable, not movable (the host holds it by
// pointer). Never called by two threads at once.
class Strategy {
 public:
  Strategy() = default;
  Strategy(const Strategy&) = delete;
  Strategy& operator=(const Strategy&) = delete;
  virtual ~Strategy() = default;

  // The next θ̂ (all nine components). Must not change the state: two asks without a tell are equal.
  virtual void ask(ThetaOut theta) = 0;
  // The operation performed for the last ask.
  virtual void tell(const Observation& observation) = 0;
  // The best θ̂ told so far and its cost; θ_nom and +∞ before any finite cost.
  virtual double best(ThetaOut theta) = 0;
  // Versioned bytes from which load_state restores the exact state (next ask bitwise equal).
  virtual std::string save_state() = 0;
  // Throw Error(R2R_ERR_INVALID_STATE, ...) for foreign or corrupt bytes and leave the state unchanged.
  virtual void load_state(std::string_view bytes) = 0;
};

namespace detail {

inline void set_error(r2r_error* error, std::int32_t code, const char* message) noexcept {
  if (error == nullptr) return;
  error->code = code;
  std::size_t n = std::strlen(message);
  if (n >= R2R_ERROR_MESSAGE_SIZE) n = R2R_ERROR_MESSAGE_SIZE - 1;
  std::memcpy(error->message, message, n);
  error->message[n] = '\0';
}

// Runs f, turning every exception into a status code and message. Returns R2R_OK on success.
template <class F>
std::int32_t guarded(r2r_error* error, F&& f) noexcept {
  try {
    f();
    if (error != nullptr) {
      error->code = R2R_OK;
      error->message[0] = '\0';
    }
    return R2R_OK;
  } catch (const Error& e) {
    set_error(error, e.code() == R2R_OK ? R2R_ERR_INTERNAL : e.code(), e.what());
    return e.code() == R2R_OK ? R2R_ERR_INTERNAL : e.code();
  } catch (const std::bad_alloc&) {
    set_error(error, R2R_ERR_OUT_OF_MEMORY, "out of memory");
    return R2R_ERR_OUT_OF_MEMORY;
  } catch (const std::exception& e) {
    set_error(error, R2R_ERR_INTERNAL, e.what());
    return R2R_ERR_INTERNAL;
  } catch (...) {
    set_error(error, R2R_ERR_INTERNAL, "unknown exception in strategy plugin");
    return R2R_ERR_INTERNAL;
  }
}

inline Strategy* strategy_of(r2r_strategy_handle* h) {
  if (h == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "null strategy handle");
  return reinterpret_cast<Strategy*>(h);
}

// n is R2R_THETA_SIZE_1_1 from a 1.1 host, R2R_THETA_SIZE from a 1.0 host (which knows no θ10).
inline void check_theta_out(const double* theta, std::size_t n) {
  if (theta == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "theta_out is null");
  if (n != R2R_THETA_SIZE_1_1 && n != R2R_THETA_SIZE)
    throw Error(R2R_ERR_INVALID_ARGUMENT, "theta_out has " + std::to_string(n) + " elements, expected " +
                                              std::to_string(R2R_THETA_SIZE_1_1) + " (or " +
                                              std::to_string(R2R_THETA_SIZE) + " from an ABI 1.0 host)");
}

// Calls f(ThetaOut) and copies the first n components to theta.
template <class F>
void fill_theta(double* theta, std::size_t n, F&& f) {
  std::array<double, kThetaSize> all{};
  f(ThetaOut(all.data(), kThetaSize));
  std::copy(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(n), theta);
}

template <class S>
struct Trampolines {
  static r2r_strategy_handle* create(const r2r_problem* problem, r2r_error* error) noexcept {
    Strategy* s = nullptr;
    guarded(error, [&] {
      if (problem == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "problem is null");
      s = new S(Problem::from_c(*problem));
    });
    return reinterpret_cast<r2r_strategy_handle*>(s);
  }
  static void destroy(r2r_strategy_handle* h) noexcept {
    // A destructor that throws would terminate; strategies must not, and there is nobody to tell here.
    delete reinterpret_cast<Strategy*>(h);
  }
  static std::int32_t ask(r2r_strategy_handle* h, double* theta, std::size_t n, r2r_error* error) noexcept {
    return guarded(error, [&] {
      Strategy* s = strategy_of(h);
      check_theta_out(theta, n);
      fill_theta(theta, n, [&](ThetaOut out) { s->ask(out); });
    });
  }
  static std::int32_t tell(r2r_strategy_handle* h, const r2r_observation* o, r2r_error* error) noexcept {
    return guarded(error, [&] {
      Strategy* s = strategy_of(h);
      if (o == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "observation is null");
      s->tell(Observation(*o));
    });
  }
  static std::int32_t best(r2r_strategy_handle* h, double* theta, std::size_t n, double* cost,
                           r2r_error* error) noexcept {
    return guarded(error, [&] {
      Strategy* s = strategy_of(h);
      check_theta_out(theta, n);
      if (cost == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "cost_out is null");
      fill_theta(theta, n, [&](ThetaOut out) { *cost = s->best(out); });
    });
  }
  static std::int32_t save_state(r2r_strategy_handle* h, r2r_state_writer write, void* context,
                                 r2r_error* error) noexcept {
    return guarded(error, [&] {
      Strategy* s = strategy_of(h);
      if (write == nullptr) throw Error(R2R_ERR_INVALID_ARGUMENT, "state writer is null");
      const std::string bytes = s->save_state();
      if (write(context, bytes.data(), bytes.size()) != 0)
        throw Error(R2R_ERR_IO, "the host's state writer refused " + std::to_string(bytes.size()) + " bytes");
    });
  }
  static std::int32_t load_state(r2r_strategy_handle* h, const char* bytes, std::size_t len,
                                 r2r_error* error) noexcept {
    return guarded(error, [&] {
      Strategy* s = strategy_of(h);
      if (bytes == nullptr && len > 0) throw Error(R2R_ERR_INVALID_ARGUMENT, "state bytes are null");
      s->load_state(std::string_view(bytes == nullptr ? "" : bytes, len));
    });
  }
};

template <class S>
constexpr r2r_strategy_api make_api(const char* id, const char* version) {
  static_assert(std::is_base_of_v<Strategy, S>, "R2R_EXPORT_STRATEGY: the class must derive r2r::sdk::Strategy");
  static_assert(std::is_constructible_v<S, const Problem&>,
                "R2R_EXPORT_STRATEGY: the class needs a constructor taking const r2r::sdk::Problem&");
  return r2r_strategy_api{sizeof(r2r_strategy_api),
                          R2R_STRATEGY_ABI_MAJOR,
                          R2R_STRATEGY_API_MINOR,
                          id,
                          version,
                          &Trampolines<S>::create,
                          &Trampolines<S>::destroy,
                          &Trampolines<S>::ask,
                          &Trampolines<S>::tell,
                          &Trampolines<S>::best,
                          &Trampolines<S>::save_state,
                          &Trampolines<S>::load_state};
}

}  // namespace detail
}  // namespace r2r::sdk

// Exports ClassName as the plugin's strategy with the given id ("[a-z][a-z0-9_]*") and version string.
// Use exactly once per plugin, at namespace scope.
#define R2R_EXPORT_STRATEGY(ClassName, id_literal, version_literal)                                  \
  extern "C" R2R_STRATEGY_EXPORT const r2r_strategy_api* r2r_strategy_plugin_init(                 \
      std::uint32_t /*host_abi_major: the host checks compatibility itself*/) {                     \
    static const r2r_strategy_api api = ::r2r::sdk::detail::make_api<ClassName>(id_literal, version_literal); \
    return &api;                                                                                     \
  }
