// The plant thread with an external relay driver (docs/driver-protocol.md). The daemon listens on a Unix
// socket; one driver at a time attaches, says hello, and pulls: it asks for a profile when the relay is about
// to switch, plays it, and sends the capture tagged with the operation id. The daemon acks a capture once its
// record is durable; the driver keeps it until then and replays it after a reconnect, so an operation counts
// exactly once whatever dies when. Timeouts, disconnects, corrupt or implausible captures are plant errors:
// reported, the operation served again, the daemon waits for the driver to come back.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "driver_protocol.hpp"
#include "executor.hpp"
#include "frame_io.hpp"

namespace r2r {
struct Config;
}

namespace r2r::daemon {

struct DaemonOptions;

DriverLimits make_driver_limits(const Config& config, const DaemonOptions& options);
// Whether strategy `id` cannot work without a measured impact speed (it is its cost: R2R-DM).
bool strategy_needs_impact_sensor(const std::string& id);

class DriverExecutor final : public Executor {
 public:
  // `listen_fd`: a bound, listening, non-blocking AF_UNIX stream socket (owned from now on); `config_path`
  // names the config file in what a refused driver is told.
  DriverExecutor(Shared& shared, const ExecutorSettings& settings, int samples, int listen_fd,
                 std::string config_path, DriverLimits limits = {});
  ~DriverExecutor() override;
  void run() override;

 private:
  void accept_driver();
  void disconnect(const char* why);
  void read_driver();
  bool handle(const proto::Frame& f);  // false: the connection was closed
  bool on_hello(const proto::Frame& f);
  bool on_capture(const proto::Frame& f);
  bool send(std::span<const std::uint8_t> frame);
  void try_welcome();
  void try_serve();
  void try_replay();
  void send_acks();
  void check_timeouts(std::int64_t now_ms);
  // Fills slot->capture from a capture frame and checks it; "" when usable, else why not (in *why).
  // `applied`: the voltage bytes of a capture with kAppliedVoltage (else empty); `flux_served`: the operation was
  // served as a flux profile, whose capture must carry them.
  bool take_capture(const proto::CaptureHeader& h, std::span<const std::uint8_t> samples,
                    std::span<const std::uint8_t> applied, OpSlot* slot, bool flux_served, FixedText* why) const;
  // Whether operation `s` is served as a flux profile (flux actuation; the safe profile is always a voltage).
  bool served_flux(const OpSlot& s) const;
  // Reports a plant error when a flux capture's applied voltage is the feedforward in every sample, or when the
  // flux linkage rebuilt from it and the current leaves the reference (the loop it claims does not act).
  void check_loop_acted(const OpSlot& s);
  void reject(std::int64_t operation, const FixedText& why);
  void accepted(OpSlot* slot);
  bool stopping_done(std::int64_t now_ms) const;
  // Refuses the hello with `code` and message `m` (logged as a plant error) and closes: false.
  bool refuse_hello(proto::FaultCode code, const char* m);
  // A reload's settings and limits, between operations. What the attached driver was told in its welcome (rails,
  // pull-in, impact-speed bound) or a capability the strategy now needs: it is told to reconnect (fault
  // not_ready, closed), so its next welcome, or refusal, is the new config's.
  void apply_reconfig();

  int listen_fd_;
  const std::string config_path_;
  DriverLimits limits_;       // swapped with a reload's (apply_reconfig)
  bool limits_told_ = false;  // this connection's hello asked for the welcome's limits
  std::uint32_t hello_flags_ = 0;  // this connection's hello's capabilities
  int fd_ = -1;
  proto::FrameReader reader_;
  proto::FrameWriter writer_;
  bool hello_done_ = false;
  bool welcome_pending_ = false;
  bool request_pending_ = false;
  OpSlot* in_flight_ = nullptr;       // profile sent, capture awaited
  std::int64_t capture_deadline_ms_ = 0;
  OpSlot* replay_ = nullptr;          // a capture received after a restart, waiting for the next plan
  std::int64_t replay_deadline_ms_ = 0;
  std::int64_t last_frame_ms_ = 0;
  std::int64_t stop_deadline_ms_ = 0;
  std::array<std::int64_t, 64> unacked_{};  // handed to the worker, not yet durable (in id order)
  std::size_t unacked_count_ = 0;
  std::uint64_t heartbeat_seq_ = 0;
  std::int64_t refusal_reported_ms_ = 0;  // the last refused peer that was reported (0: none yet)
  std::int64_t refusals_unreported_ = 0;
};

}  // namespace r2r::daemon
