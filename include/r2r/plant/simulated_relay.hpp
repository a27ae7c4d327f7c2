// The built-in simulated relay: the hybrid plant of §2 behind the Plant interface.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/plant/plant.hpp"
#include "r2r/plant/relay_state.hpp"

namespace r2r {

enum class Integrator {
  cvode,  // SUNDIALS CVODE (BDF, dense Newton) with root finding: the reference
  fast,   // fixed-step RK4 on the sample grid with event location: the Monte Carlo workhorse
};
const char* to_string(Integrator i);
bool parse_integrator(const std::string& s, Integrator* out);

// Sensor and noise model (§5, §9). Noise streams are counter-based on (seed, device index, operation).
struct SensorOptions {
  double current_sigma = 0.0;      // white current noise, A (0: none)
  bool adc = false;                // quantise the current
  int adc_bits = defaults::kAdcBits;
  double adc_range = defaults::kAdcRange;  // ±A
  double resistance_sigma = 0.0;   // noise of the power-up R̂, Ω
  bool impact_sensor = true;       // report v_c in the capture (needed by R2R-DM)
  std::string validate() const;
};

struct SimOptions {
  Integrator integrator = Integrator::fast;
  int substeps = defaults::kSubsteps;   // fast: RK4 steps per sample period
  double rtol = defaults::kCvodeRtol;   // cvode: relative tolerance
  ContactOptions contact;
  SensorOptions sensor;
  std::uint64_t noise_seed = 0;    // S of §8
  std::uint64_t device_index = 0;  // i of §8
  std::string validate() const;
};

class HybridIntegrator;  // private: sdk/src/plant

class SimulatedRelay final : public Plant {
 public:
  SimulatedRelay(const Rho& rho, const Timeline& timeline, const PullIn& pull_in, const SimOptions& options);
  ~SimulatedRelay() override;

  double power_up_resistance() override;
  PlantFault execute(std::span<const double> u, std::int64_t operation, Capture* out) override;

  // The ground truth of the last execute().
  const SimTrace& trace() const { return trace_; }
  const Rho& rho() const { return rho_; }
  const SimOptions& options() const { return options_; }

 private:
  Rho rho_;
  Timeline timeline_;
  PullIn pull_in_;
  SimOptions options_;
  SimTrace trace_;
  std::unique_ptr<HybridIntegrator> integrator_;
};

}  // namespace r2r
