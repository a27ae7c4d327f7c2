#include "r2r/experiment/device_simulation.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "r2r/adapt/adequacy.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/device_run.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/model/device.hpp"
#include "r2r/plant/simulated_relay.hpp"
#include "r2r/plant/plant_theta.hpp"
#include "r2r/plant/relay_batch.hpp"

namespace r2r {

Rho montecarlo_device(const Config& config, std::uint64_t seed, std::uint64_t index) {
  const Rho geometry = config.device.resolve();
  Rho nominal = Rho::nominal();
  nominal.z_min = geometry.z_min;
  nominal.z_max = geometry.z_max;
  return device_rho(seed, index, nominal);
}

std::uint64_t montecarlo_strategy_seed(std::uint64_t seed, std::uint64_t index) {
  // A stream of its own ("strategy" salt), output number i + 1: never one of the device draws.
  return splitmix_output(mix64(seed ^ 0x7374726174656779ULL), index + 1);
}

double theta_ratio(const Config& config, const Theta& theta_hat, const Theta& theta_true, int j) {
  // θ10 of a plant without an eddy loop is 0: no ratio exists, so 1 + the excess in units of θ10,scale.
  if (j == Theta::kEddy && theta_true(j) == 0.0) return 1.0 + theta_hat(j) / config.model.theta10_scale;
  return theta_hat(j) / theta_true(j);
}

double uncontrolled_v_c(const Config& config, const Rho& rho) {
  const int n = config.timeline.samples();
  Profile profile;
  profile.resize(n);
  std::fill(profile.u.begin(), profile.u.end(), config.pull_in.rated_voltage);
  std::fill(profile.u_ff.begin(), profile.u_ff.end(), config.pull_in.rated_voltage);
  std::fill(profile.y2_hat.begin(), profile.y2_hat.end(), std::nan(""));
  SimulatedRelay plant(rho, config.timeline, config.pull_in, config.plant);
  Capture capture;
  if (!plant.execute(profile.u, 1, &capture).ok) return std::nan("");
  return compute_metrics(config.timeline, rho, config.plant.contact, profile, capture, plant.trace()).v_c;
}

RecordLayout record_layout(const Config& config, const StrategySpec& spec, int operations) {
  RecordLayout layout;
  layout.operations = operations;
  layout.samples = config.timeline.samples();
  layout.adapted = spec.adapted.empty() ? default_adapted(config.mapping, config.model.eddy) : spec.adapted;
  return layout;
}

namespace {

// One device of a Monte Carlo unit: its run (with its operation pipeline) and its record.
struct DeviceUnit {
  std::uint64_t index = 0;
  std::unique_ptr<DeviceRun> run;
  DeviceRecord* out = nullptr;
  std::string where;
};

std::string start_device(const DeviceJob& job, std::uint64_t index, DeviceRecord* out, DeviceUnit* unit) {
  const Config& config = *job.config;
  unit->index = index;
  unit->out = out;
  unit->where = "device " + std::to_string(index);
  const Rho rho = montecarlo_device(config, job.seed, index);
  StrategyCreate made = StrategyInstance::create(
      *job.plugin, strategy_problem(config, *job.spec, montecarlo_strategy_seed(job.seed, index)));
  if (!made.ok()) return unit->where + ": " + made.error.message;
  out->device = index;
  out->theta_true = plant_theta(rho, config.plant.effects);
  out->v_c_uncontrolled = uncontrolled_v_c(config, rho);
  out->resize(job.layout);
  // Noise streams keyed by (S, i, operation) as §8 asks, whatever plant.noise_seed says.
  unit->run = std::make_unique<DeviceRun>(config, rho, job.seed, index, std::move(*made.instance));
  return {};
}

// Row k (0-based) of the record from the performed operation `op`.
void record_operation(const DeviceJob& job, int k, const OperationRecord& op, DeviceUnit* unit) {
  const Config& config = *job.config;
  const RecordLayout& layout = job.layout;
  DeviceRecord* out = unit->out;
  const OperationMetrics& m = op.metrics;
  float* row = out->values.data() + static_cast<std::size_t>(k) * static_cast<std::size_t>(layout.fields());
  row[kFieldVc] = static_cast<float>(m.v_c);
  row[kFieldTcError] = static_cast<float>(m.t_c_error);
  row[kFieldTnearError] = static_cast<float>(m.t_near_error);
  row[kFieldNrmseZ] = static_cast<float>(m.nrmse_z);
  row[kFieldJ] = static_cast<float>(m.J);
  for (std::size_t a = 0; a < layout.adapted.size(); ++a) {
    const int j = layout.adapted[a];
    row[layout.theta_field(a)] = static_cast<float>(theta_ratio(config, op.theta_used, out->theta_true, j));
  }
  // The pipeline's verdicts: the outcome flags, the reading against the gap, the adequacy alarm.
  out->flags[static_cast<std::size_t>(k)] = unit->run->last_outcome().flags;
}

// z(t) of the last operation.
void finish_device(DeviceUnit* unit) {
  const std::vector<double>& z = unit->run->last_trace().z;
  std::vector<float>& z_last = unit->out->z_last;
  for (std::size_t s = 0; s < z_last.size() && s < z.size(); ++s) z_last[s] = static_cast<float>(z[s]);
}

}  // namespace

std::string simulate_device(const DeviceJob& job, std::uint64_t index, DeviceRecord* out,
                            std::atomic<std::int64_t>* operations_done) {
  DeviceUnit unit;
  if (std::string e = start_device(job, index, out, &unit); !e.empty()) return e;
  OperationRecord op;
  for (int k = 0; k < job.layout.operations; ++k) {
    const StrategyStatus status = unit.run->step(&op);
    if (!status.ok()) return unit.where + ", operation " + std::to_string(k + 1) + ": " + status.message;
    record_operation(job, k, op, &unit);
    if (operations_done != nullptr) operations_done->fetch_add(1, std::memory_order_relaxed);
  }
  finish_device(&unit);
  return {};
}

std::string simulate_devices(const DeviceJob& job, std::span<const std::uint64_t> indices,
                             std::span<DeviceRecord* const> out, std::atomic<std::int64_t>* operations_done) {
  const std::size_t n = indices.size();
  std::vector<DeviceUnit> units(n);
  for (std::size_t l = 0; l < n; ++l)
    if (std::string e = start_device(job, indices[l], out[l], &units[l]); !e.empty()) return e;
  std::vector<StrategyStatus> asks(n);
  std::vector<PlantFault> faults(n);
  std::vector<SimulatedRelay*> relays;
  std::vector<std::span<const double>> profiles;
  std::vector<std::int64_t> operations;
  std::vector<Capture*> captures;
  std::vector<std::size_t> lane_of;
  OperationRecord op;
  for (int k = 0; k < job.layout.operations; ++k) {
    relays.clear(), profiles.clear(), operations.clear(), captures.clear(), lane_of.clear();
    for (std::size_t l = 0; l < n; ++l) {
      DeviceRun& run = *units[l].run;
      asks[l] = run.begin_step();
      if (!run.voltage_actuation()) {
        faults[l] = run.play();
        continue;
      }
      relays.push_back(&run.plant());
      profiles.push_back(run.last_planned().profile.u);
      operations.push_back(run.operation());
      captures.push_back(run.capture());
      lane_of.push_back(l);
    }
    for (std::size_t first = 0; first < relays.size(); first += RelayBatch::kLanes) {
      const std::size_t count = std::min<std::size_t>(RelayBatch::kLanes, relays.size() - first);
      std::vector<PlantFault> f(count);
      RelayBatch::execute(std::span(relays).subspan(first, count), std::span(profiles).subspan(first, count),
                          std::span(operations).subspan(first, count), std::span(captures).subspan(first, count), f);
      for (std::size_t j = 0; j < count; ++j) faults[lane_of[first + j]] = std::move(f[j]);
    }
    for (std::size_t l = 0; l < n; ++l) {
      const StrategyStatus status = units[l].run->end_step(asks[l], faults[l], &op);
      if (!status.ok()) return units[l].where + ", operation " + std::to_string(k + 1) + ": " + status.message;
      record_operation(job, k, op, &units[l]);
      if (operations_done != nullptr) operations_done->fetch_add(1, std::memory_order_relaxed);
    }
  }
  for (DeviceUnit& unit : units) finish_device(&unit);
  return {};
}

}  // namespace r2r
