// One work unit of the Monte Carlo (case study §8, §9): device i of seed S adapting under one strategy for K
// operations, recorded into a DeviceRecord. Everything is a function of (config, strategy, S, i): any device can
// be simulated anywhere, on any thread, in any order, with the same bits.
#pragma once

#include <atomic>
#include <cstdint>
#include <span>
#include <string>

#include "r2r/adapt/strategy_host.hpp"
#include "r2r/config/config.hpp"
#include "r2r/experiment/device_record.hpp"

namespace r2r {

// ρ of Monte Carlo device i of seed S: device_rho(S, i) drawn around the nominal device, with the config's stops
// (the stops are geometry, not drawn).
Rho montecarlo_device(const Config& config, std::uint64_t seed, std::uint64_t index);

// The seed handed to the strategy of device i (strategy_problem's seed): its own SplitMix64 stream, so that a
// stochastic strategy differs between devices yet is reproducible. Nelder–Mead ignores it.
std::uint64_t montecarlo_strategy_seed(std::uint64_t seed, std::uint64_t index);

// v_c of the uncontrolled activation of `rho`: pull_in.rated_voltage from t = 0 over the window, then the
// pull-in guarantee (what `r2r-sim uncontrolled` does). m/s; NaN if it never lands.
double uncontrolled_v_c(const Config& config, const Rho& rho);

// The record's θ̂_j/θ_j,true. For θ10 on a plant without an eddy loop (θ10,true = 0) there is no ratio: it is
// 1 + θ̂10/θ10,scale, so that 1 still means "right" and the excess reads in the search's units.
double theta_ratio(const Config& config, const Theta& theta_hat, const Theta& theta_true, int j);

// The record layout of a strategy: K operations, the window's samples, θ̂_j/θ_j,true for its adapted set.
RecordLayout record_layout(const Config& config, const StrategySpec& spec, int operations);

struct DeviceJob {
  const Config* config = nullptr;         // timeline, mapping, supply, pull_in, plant
  const StrategyPlugin* plugin = nullptr;
  const StrategySpec* spec = nullptr;
  std::uint64_t seed = 0;                 // S: devices, noise streams (plant.noise_seed is not used here)
  RecordLayout layout;                    // record_layout(*config, *spec, K)
};

// Simulates device `index` for job.layout.operations operations into *out (resized). `operations_done`, when
// given, is incremented after every operation (a progress counter; relaxed). Returns "" or what went wrong
// (the strategy could not be created, a strategy call failed, the plant refused a profile), naming the device
// and the operation.
std::string simulate_device(const DeviceJob& job, std::uint64_t index, DeviceRecord* out,
                            std::atomic<std::int64_t>* operations_done = nullptr);

// simulate_device for several devices at once, operation by operation in lock-step, their plants in the lanes
// of RelayBatch: out[l] gets exactly the record simulate_device(job, indices[l], ...) writes. The first failure
// found (the earliest operation, then the first device) is returned.
std::string simulate_devices(const DeviceJob& job, std::span<const std::uint64_t> indices,
                             std::span<DeviceRecord* const> out, std::atomic<std::int64_t>* operations_done = nullptr);

}  // namespace r2r
