// Flatness inversion of the identifiable model (§3) along the reference of §5, at one instant.
#pragma once

#include <array>
#include <string>

#include "r2r/control/timeline.hpp"
#include "r2r/model/theta.hpp"

namespace r2r {

enum class Phase { pre_flux, motion, hold };
const char* to_string(Phase p);

// Everything the flat model says about one instant t for one θ̂. With the extended model (§11, θ10 = 1/R_e) the
// coil current is the magnetizing current plus the eddy loop's, î = ŷ2 + θ10 ẋ3, and u_ff = ẋ3 + θ7 î; with
// θ10 = 0 both are §3's expressions, evaluated by the same operations.
struct FlatPoint {
  Phase phase = Phase::pre_flux;
  double x1 = 0, x1_dot = 0;  // position-like output y1 and its rate, H⁻¹, H⁻¹/s
  double x3 = 0, x3_dot = 0;  // flux linkage and its rate, Wb, V
  double y2 = 0;              // predicted coil current, A: ŷ2 of §3, or î = ŷ2 + θ10 ẋ3 (extended model)
  double u = 0;               // feedforward voltage u_ff, V
  double q = 0;               // radicand ½ θ4 x3² of the force balance (must be > 0), H⁻¹/s²
};

// Why a θ̂ cannot be inverted; `ok()` when it can.
struct Feasibility {
  bool feasible = true;
  int sample = -1;       // sample index k where it fails (-1: θ̂ itself)
  double t = 0;          // instant, s
  std::string reason;    // human-readable, names the quantity and its value
  bool ok() const { return feasible; }
};

// Evaluates the reference x1(t) = θ8 + (θ9 − θ8) s((t − t_p)/T) and the inversion. Both mappings of §4 use
// this form; under `paper` the caller keeps θ8, θ9 at their nominal values.
class FlatInversion {
 public:
  explicit FlatInversion(const Timeline& timeline) : tl_(timeline) {}
  // Fills `out` for instant t. Returns false (and leaves a reason in *why when given) when the radicand is not
  // positive or x3 reaches θ6; never produces NaN in `out` on a true return.
  bool at(const Theta& th, double t, FlatPoint* out, std::string* why = nullptr) const { return at(th, shape(t), out, why); }
  // ∂y2(t)/∂θ_j, j = 1..10, in dy2[j − 1] (analytic; y2 = î of the extended model, ∂î/∂θ10 = ẋ3). Same
  // feasibility rule as at().
  bool gradient(const Theta& th, double t, std::array<double, Theta::kSize>* dy2, std::string* why = nullptr) const {
    return gradient(th, shape(t), dy2, why);
  }
  const Timeline& timeline() const { return tl_; }

  // What the timeline alone fixes at an instant (no θ): the phase, s((t − t_p)/T) and its time derivatives in
  // motion, the flux shape a(t) and ȧ(t) in the held phases. Cached per sample by FlatController.
  struct Shape {
    Phase phase = Phase::pre_flux;
    double s0 = 0, s1 = 0, s2 = 0, s3 = 0;  // s, ds/dt, d²s/dt², d³s/dt³ (motion)
    double a = 1, a_dot = 0;                // x3 = a · sqrt(2q/θ4)
  };
  Shape shape(double t) const;
  bool at(const Theta& th, const Shape& sh, FlatPoint* out, std::string* why = nullptr) const;
  bool gradient(const Theta& th, const Shape& sh, std::array<double, Theta::kSize>* dy2, std::string* why = nullptr) const;

  // The reference at instant t: x1 and its derivatives, their dependence on the stops θ8, θ9, and the flux
  // shape a(t) of the held phases (x3 = a · sqrt(2q/θ4)).
  struct Reference {
    Phase phase = Phase::pre_flux;
    double x1 = 0, x1d = 0, x1dd = 0, x1ddd = 0;
    double dx1_d8 = 0, dx1d_d8 = 0, dx1dd_d8 = 0, dx1ddd_d8 = 0;  // ∂/∂θ8
    double dx1_d9 = 0, dx1d_d9 = 0, dx1dd_d9 = 0, dx1ddd_d9 = 0;  // ∂/∂θ9
    double a = 1, a_dot = 0;
  };
  static Reference reference(const Theta& th, const Shape& sh);

 private:
  Timeline tl_;
};

// Checks θ̂ itself (finite, θ4 > 0, θ6 > 0, θ7 > 0, θ5 ≥ 0, θ10 ≥ 0) before any inversion.
Feasibility check_theta(const Theta& th);

}  // namespace r2r
