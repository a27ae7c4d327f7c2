// Metrics of one r2rd in the Prometheus text exposition format (version 0.0.4), served over HTTP on
// daemon.metrics.listen (off unless configured; docs/daemon.md, "Operations"). The supervisor renders the text
// from its status and the histograms below at most every daemon.metrics.interval and hands it over; the HTTP
// server (libmicrohttpd's own thread) only copies the newest text out under a mutex, so a scrape, however
// many, never waits for and is never waited for by the plant thread or the adaptation worker.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

struct MHD_Daemon;

namespace r2r::daemon {

// A cumulative histogram with fixed upper bounds (le), as Prometheus reads it.
class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);
  void observe(double v);  // NaN and infinities are not observed
  // The _bucket, _sum and _count lines of `name`.
  void render(std::string* out, const std::string& name) const;
  std::uint64_t count() const { return count_; }

 private:
  std::vector<double> bounds_;
  std::vector<std::uint64_t> counts_;  // per bucket (not cumulative); the last is +Inf
  double sum_ = 0;
  std::uint64_t count_ = 0;
};

// What the metrics count from the records (this run): operations by kind, closed readings, J, latencies.
class Metrics {
 public:
  Metrics();
  void observe_record(const nlohmann::json& record);
  void persistence_failure() { ++persistence_failures_; }
  // The whole exposition: the status of r2rd (Supervisor::status(), as `r2rctl status --json` prints it) and
  // the counts of this object.
  std::string render(const nlohmann::json& status) const;

 private:
  std::vector<std::pair<std::string, std::uint64_t>> kinds_;  // operations by record kind, this run
  std::uint64_t closed_ = 0, not_closed_ = 0, closed_unknown_ = 0;
  std::uint64_t persistence_failures_ = 0;
  Histogram J_, capture_to_profile_, strategy_turn_;
};

// A label value escaped for the exposition format (backslash, double quote, newline).
std::string metric_label(const std::string& value);

// daemon.metrics.listen: "HOST:PORT" (an IPv4 address, [IPv6] or localhost) into a socket address; false with
// *why when it does not parse.
struct ListenAddress {
  std::string host;
  int port = 0;
  bool ipv6 = false;
};
bool parse_listen_address(const std::string& text, ListenAddress* out, std::string* why);

class MetricsServer {
 public:
  // Binds and listens on `listen` itself (so that a taken or forbidden address is a clear error: *in_use for
  // EADDRINUSE), then hands the socket to libmicrohttpd. nullptr with *why on failure.
  static std::unique_ptr<MetricsServer> start(const std::string& listen, std::string* why, bool* in_use);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  void publish(std::string text);
  std::shared_ptr<const std::string> text() const;
  std::uint64_t scrapes() const;
  const std::string& address() const { return address_; }

 private:
  MetricsServer() = default;
  MHD_Daemon* mhd_ = nullptr;
  mutable std::mutex mu_;
  std::shared_ptr<const std::string> text_;
  std::uint64_t scrapes_ = 0;
  std::string address_;
  friend struct MetricsServerAccess;
};

}  // namespace r2r::daemon
