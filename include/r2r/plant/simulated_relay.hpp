// The built-in simulated relay: the hybrid plant of §2 behind the Plant interface.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/plant/current_sensor.hpp"
#include "r2r/plant/driver.hpp"
#include "r2r/plant/effects.hpp"
#include "r2r/plant/flux_loop.hpp"
#include "r2r/plant/plant.hpp"
#include "r2r/plant/relay_state.hpp"
#include "r2r/plant/sensor_options.hpp"

namespace r2r {

enum class Integrator {
  cvode,  // SUNDIALS CVODE (BDF, dense Newton) with root finding: the reference
  fast,   // fixed-step RK4 on the sample grid with event location: the Monte Carlo workhorse
};
const char* to_string(Integrator i);
bool parse_integrator(const std::string& s, Integrator* out);

struct SimOptions {
  Integrator integrator = Integrator::fast;
  int substeps = defaults::kSubsteps;   // fast: RK4 steps per sample period
  double rtol = defaults::kCvodeRtol;   // cvode: relative tolerance
  ContactOptions contact;
  SensorOptions sensor;
  std::uint64_t noise_seed = 0;    // S of §8
  std::uint64_t device_index = 0;  // i of §8
  PlantEffects effects;            // §11: all off by default
  SupplyLimits supply;             // the driver's rails, clipping its output when effects.driver is active
                                   // and the flux loop's (the loader copies Config::supply here)
  FluxLoopOptions flux_loop;       // the driver's flux loop, used by execute(FluxReference)
  // Diagnostic (CVODE only): integrate the energy flows of the operation into SimTrace::energy.
  bool energy_ledger = false;
  std::string validate() const;
};

class HybridIntegrator;  // private: sdk/src/plant
class NoiseStream;

class SimulatedRelay final : public Plant {
 public:
  SimulatedRelay(const Rho& rho, const Timeline& timeline, const PullIn& pull_in, const SimOptions& options);
  ~SimulatedRelay() override;

  double power_up_resistance() override;
  PlantFault execute(std::span<const double> u, std::int64_t operation, Capture* out) override;
  // Flux actuation: the flux loop (plant/flux_loop.hpp) forms each u_k in front of the driver stage.
  PlantFault execute(const FluxReference& ref, std::int64_t operation, Capture* out) override;

  // The ground truth of the last execute().
  const SimTrace& trace() const { return trace_; }
  // The device as built (operation 0); rho_at(k) is the one operation k plays under drift (§11.3).
  const Rho& rho() const { return rho_; }
  Rho rho_at(std::int64_t operation) const { return options_.effects.drift.at(rho_, operation); }
  const SimOptions& options() const { return options_; }

 private:
  friend class RelayBatch;  // plays several relays' windows in lock-step (relay_batch.hpp)

  PlantFault run(std::span<const double> u, const FluxReference* flux, std::int64_t operation, Capture* out);
  // run() in pieces: the checks of the profile and the device of this operation (drift); the start of the play
  // (trace, capture and stages reset); after the play, R̂ and the impact readings.
  PlantFault prepare(std::span<const double> u, std::int64_t operation);
  void begin_play(std::size_t samples, const FluxReference* flux, Capture* out);
  void conclude(std::span<const double> u, const FluxReference* flux, NoiseStream& noise, Capture* out);
  void play(std::span<const double> u, const FluxReference* flux, NoiseStream& noise, Capture* out);
  template <bool kPlain>
  void play_with(std::span<const double> u, const FluxReference* flux, NoiseStream& noise, Capture* out);
  // After the window (trace_.closed_in_window set): the pull-in of §5, then the trace's end (u_end: the applied
  // voltage at t_f⁻, V).
  template <bool kPlain>
  void pull_in_and_finish(double u_end);

  Rho rho_;
  Rho playing_;  // the ρ the integrator holds (rho_at of the last operation)
  Timeline timeline_;
  PullIn pull_in_;
  SimOptions options_;
  SimTrace trace_;
  std::unique_ptr<HybridIntegrator> integrator_;
  Driver driver_;
  CurrentSensor sensor_;
  FluxLoop flux_loop_;
};

}  // namespace r2r
