// Every default number of the case study, named once, with its unit.
// The YAML reference (docs/config.md) is tested against these constants.
#pragma once

namespace r2r::defaults {

// Operation timeline (case study §5).
inline constexpr double kPreFluxDuration = 2.0e-3;    // t_p, s
inline constexpr double kMotionDuration = 4.5e-3;     // T, s
inline constexpr double kWindow = 8.0e-3;             // t_f, s
inline constexpr double kSampleRate = 100.0e3;        // f_s, Hz
inline constexpr double kHoldMargin = 0.2;            // x3 rises to (1 + margin) x3_bal,closed, 1
inline constexpr double kHoldRampDuration = 0.5e-3;   // duration of that rise, s

// Supply and pull-in guarantee (§5).
inline constexpr double kSupplyMin = -48.0;           // V
inline constexpr double kSupplyMax = 48.0;            // V
inline constexpr double kRatedVoltage = 30.0;         // V, the uncontrolled activation's
inline constexpr double kPullInMaxDuration = 20.0e-3; // s
inline constexpr double kDriverPullInPulse = 10.0e-3; // s, fixed pulse a real driver applies on request

// Flux actuation: the driver's flux-tracking loop (docs/model.md "Flux actuation").
inline constexpr double kFluxLoopKp = 5.0e4;          // K_p, 1/s: the error halves every sample (1 − K_p/f_s = 0.5)
inline constexpr double kFluxLoopKi = 0.0;            // K_i, 1/s²: none (an integral lags the model's error, ε ẋ3)

// Contact model (§2).
inline constexpr double kRestitution = 0.0;           // e, 1
inline constexpr double kStickingSpeed = 1.0e-3;      // rebounds slower than this stick, m/s
inline constexpr double kContactResolution = 1.0e-6;  // m
inline constexpr double kNearGap = 10.0e-6;           // gap that defines t_near, m

// Integrators (docs/model.md).
inline constexpr int kSubsteps = 1;                   // RK4 steps per sample period (agrees with CVODE < 1e-6 A)
inline constexpr double kCvodeRtol = 1e-10;           // CVODE relative tolerance, 1

// Adaptation (§7).
inline constexpr double kSimplexStep = 0.05;          // initial Nelder–Mead step in x = θ̂/θ_nom, 1
inline constexpr double kBoundLower = 0.5;            // x_j lower bound, 1
inline constexpr double kBoundUpper = 2.0;            // x_j upper bound, 1

// Extended model (§11): θ10 = 1/R_e, searched in units of θ10,scale. One unit ≈ ε = R/R_e of 0.05 on the
// nominal 50 Ω coil: 1/(20 R_nom).
inline constexpr double kTheta10Scale = 1.0 / (20.0 * 50.0);  // S per unit
inline constexpr double kTheta10BoundLower = 0.0;             // units
inline constexpr double kTheta10BoundUpper = 4.0;             // units
inline constexpr double kTheta10Step = 1.0;                   // initial step, units

// Sensor model of the noise variant (§9).
inline constexpr int kAdcBits = 12;                   // bits over the range below
inline constexpr double kAdcRange = 1.0;              // ±A

}  // namespace r2r::defaults
