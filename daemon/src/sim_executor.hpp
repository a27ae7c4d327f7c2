// The plant thread with the built-in simulated relay: operations are triggered periodically, by `operate`, or
// back to back once the previous one is durable; each is simulated in this thread and its ground truth travels
// with the capture so that the worker can compute v_c, NRMSE_z, ... (compute_metrics).
#pragma once

#include <memory>

#include "executor.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r::daemon {

class SimExecutor final : public Executor {
 public:
  SimExecutor(Shared& shared, const ExecutorSettings& settings, int samples, std::unique_ptr<SimulatedRelay> plant);
  ~SimExecutor() override;
  void run() override;

 private:
  bool due(std::int64_t now_ns) const;
  bool play(OpSlot* slot);
  void apply_reconfig();

  std::unique_ptr<SimulatedRelay> plant_;
  std::int64_t next_tick_ns_ = 0;
  std::int64_t last_handed_ = 0;
};

}  // namespace r2r::daemon
