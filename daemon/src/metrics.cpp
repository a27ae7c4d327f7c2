#include "metrics.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <microhttpd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace r2r::daemon {

using nlohmann::json;

namespace {

std::string fmt_value(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// The buckets: J in A^2 s from 1e-13 to 1e-3 (a decade each: converged R2R-IM sits near 1e-10, a nominal start
// near 1e-7); times in seconds from 10 us to 1 s (the budget's default is 1 ms).
std::vector<double> decades(double lo, double hi) {
  std::vector<double> b;
  for (double v = lo; v <= hi * 1.0001; v *= 10) b.push_back(v);
  return b;
}
std::vector<double> latency_bounds() {
  return {1e-5, 2.5e-5, 5e-5, 1e-4, 2.5e-4, 5e-4, 1e-3, 2.5e-3, 5e-3, 1e-2, 2.5e-2, 5e-2, 0.1, 0.25, 0.5, 1.0};
}

class Out {
 public:
  explicit Out(std::string* s) : s_(*s) {}
  void head(const std::string& name, const char* type, const char* help) {
    s_ += "# HELP " + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
  }
  void sample(const std::string& name, double v, const std::string& labels = "") {
    s_ += name + (labels.empty() ? "" : "{" + labels + "}") + " " + fmt_value(v) + "\n";
  }
  void gauge(const std::string& name, const char* help, double v) {
    head(name, "gauge", help);
    sample(name, v);
  }
  void counter(const std::string& name, const char* help, double v) {
    head(name, "counter", help);
    sample(name, v);
  }

 private:
  std::string& s_;
};

double num(const json& j, double fallback = NAN) { return j.is_number() ? j.get<double>() : fallback; }
double flag(const json& j) { return j.is_boolean() && j.get<bool>() ? 1.0 : 0.0; }
const json& at(const json& j, const char* key) {
  static const json none;
  return j.is_object() && j.contains(key) ? j[key] : none;
}
std::string str(const json& j) { return j.is_string() ? j.get<std::string>() : std::string(); }

}  // namespace

std::string metric_label(const std::string& value) {
  std::string o;
  for (char c : value) {
    if (c == '\\') o += "\\\\";
    else if (c == '"') o += "\\\"";
    else if (c == '\n') o += "\\n";
    else o += c;
  }
  return o;
}

Histogram::Histogram(std::vector<double> bounds) : bounds_(std::move(bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::observe(double v) {
  if (!std::isfinite(v)) return;
  std::size_t i = 0;
  while (i < bounds_.size() && v > bounds_[i]) ++i;
  ++counts_[i];
  sum_ += v;
  ++count_;
}

void Histogram::render(std::string* out, const std::string& name) const {
  std::uint64_t cum = 0;
  for (std::size_t i = 0; i <= bounds_.size(); ++i) {
    cum += counts_[i];
    *out += name + "_bucket{le=\"" + (i < bounds_.size() ? fmt_value(bounds_[i]) : std::string("+Inf")) + "\"} " +
            std::to_string(cum) + "\n";
  }
  *out += name + "_sum " + fmt_value(sum_) + "\n" + name + "_count " + std::to_string(count_) + "\n";
}

Metrics::Metrics() : J_(decades(1e-13, 1e-3)), capture_to_profile_(latency_bounds()), strategy_turn_(latency_bounds()) {}

void Metrics::observe_record(const json& r) {
  const std::string kind = str(at(r, "kind"));
  bool found = false;
  for (auto& [k, n] : kinds_)
    if (k == kind) ++n, found = true;
  if (!found) kinds_.emplace_back(kind, 1);
  // What r2rd read (the detector or the driver's report), not the simulator's truth.
  const json& c = at(r, "closed_read").is_boolean() ? at(r, "closed_read") : at(r, "closed");
  if (!c.is_boolean()) ++closed_unknown_;
  else if (c.get<bool>()) ++closed_;
  else ++not_closed_;
  J_.observe(num(at(r, "J")));
  if (kind == "planned") capture_to_profile_.observe(num(at(r, "compute_us")) * 1e-6);
  strategy_turn_.observe(num(at(r, "turn_us")) * 1e-6);
}

std::string Metrics::render(const json& st) const {
  std::string s;
  s.reserve(8192);
  Out o(&s);
  const json& strategy = at(st, "strategy");
  const json& plant = at(st, "plant");
  o.head("r2r_info", "gauge", "r2rd's version, plant, strategy and its version (always 1)");
  o.sample("r2r_info", 1,
           "version=\"" + metric_label(str(at(st, "version"))) + "\",plant=\"" + metric_label(str(at(plant, "kind"))) +
               "\",actuation=\"" + metric_label(str(at(plant, "actuation"))) + "\",strategy=\"" +
               metric_label(str(at(strategy, "id"))) + "\",strategy_version=\"" +
               metric_label(str(at(strategy, "version"))) + "\",mapping=\"" +
               metric_label(str(at(strategy, "mapping"))) + "\"");
  const std::string state = str(at(st, "state"));
  o.head("r2r_state", "gauge", "1 for the state r2rd is in (running, paused, alarm, not_saving, stopping)");
  for (const char* k : {"running", "paused", "alarm", "not_saving", "stopping"})
    o.sample("r2r_state", state == k ? 1 : 0, std::string("state=\"") + k + "\"");
  o.gauge("r2r_uptime_seconds", "seconds since r2rd started", num(at(st, "uptime_s"), 0));

  const json& ops = at(st, "operations");
  o.gauge("r2r_operations_durable", "id of the last operation whose record is durable (over the state directory)",
          num(at(ops, "durable"), 0));
  o.head("r2r_operations_total", "counter", "operations made durable by this run of r2rd, by record kind");
  for (const char* k : {"planned", "late", "paused", "safe", "replayed", "unknown"}) {
    std::uint64_t n = 0;
    for (const auto& [kind, c] : kinds_)
      if (kind == k) n = c;
    o.sample("r2r_operations_total", static_cast<double>(n), std::string("kind=\"") + k + "\"");
  }
  for (const auto& [kind, c] : kinds_) {
    bool listed = false;
    for (const char* k : {"planned", "late", "paused", "safe", "replayed", "unknown"}) listed |= kind == k;
    if (!listed) o.sample("r2r_operations_total", static_cast<double>(c), "kind=\"" + metric_label(kind) + "\"");
  }
  o.head("r2r_closed_readings_total", "counter",
         "operations of this run by what r2rd read of the closing (closed in the window, not closed, unknown)");
  o.sample("r2r_closed_readings_total", static_cast<double>(closed_), "result=\"closed\"");
  o.sample("r2r_closed_readings_total", static_cast<double>(not_closed_), "result=\"not_closed\"");
  o.sample("r2r_closed_readings_total", static_cast<double>(closed_unknown_), "result=\"unknown\"");

  const json& last = at(st, "last");
  o.gauge("r2r_j_last", "J of the last durable operation, A^2 s (NaN before the first)", num(at(last, "J")));
  o.head("r2r_j", "histogram", "J of this run's operations, A^2 s");
  J_.render(&s, "r2r_j");
  o.gauge("r2r_r_hat_ohms", "the coil resistance estimate R_hat, ohm", num(at(st, "R_hat")));

  const json& alarm = at(st, "alarm");
  o.gauge("r2r_alarm", "1 while the safety alarm is active (the safe constant-voltage profile is played)",
          flag(at(alarm, "active")));
  o.head("r2r_alarm_reason_info", "gauge", "the active alarm's reason (a series only while the alarm is active)");
  if (flag(at(alarm, "active")) > 0)
    o.sample("r2r_alarm_reason_info", 1, "reason=\"" + metric_label(str(at(alarm, "reason"))) + "\"");
  o.gauge("r2r_not_closed_consecutive", "operations in a row not closed in the window (the alarm comes at "
                                        "daemon.safety.max_consecutive_failures)",
          num(at(alarm, "consecutive_failures"), 0));
  const json& mi = at(st, "model_inadequate");
  o.gauge("r2r_model_inadequate", "1 while the model-adequacy monitor says the plant is outside the model class",
          flag(at(mi, "active")));
  o.gauge("r2r_model_adequacy_ratio", "J / J_noise of the adequacy monitor (inadequate above its factor; NaN "
                                      "during the warm-up)",
          num(at(mi, "ratio")));
  o.gauge("r2r_model_adequacy_factor", "the ratio above which the model is inadequate", num(at(mi, "factor")));
  // The consistency verdict (adequacy.consistency): a series only where it runs.
  if (const json& ti = at(st, "theta_inconsistent"); ti.is_object())
    o.gauge("r2r_theta_inconsistent", "1 while the converged theta-hat contradicts what the held-open segments "
                                      "identify (the consistency verdict)",
            flag(at(ti, "active")));

  const json& ad = at(st, "adaptation");
  o.counter("r2r_late_operations_total", "operations that played the best theta because the strategy's answer was "
                                         "late (over the state directory)",
            num(at(ad, "late"), 0));
  o.counter("r2r_late_answers_total", "strategy turns that ended after daemon.adaptation.budget (over the state "
                                      "directory)",
            num(at(ad, "late_answers"), 0));
  o.counter("r2r_deadline_missed_total", "captures after which no profile was ready within the budget (over the "
                                         "state directory; the goal is 0)",
            num(at(ad, "deadline_missed"), 0));
  o.head("r2r_capture_to_profile_seconds", "histogram",
         "capture to the next operation's profile ready, planned operations of this run");
  capture_to_profile_.render(&s, "r2r_capture_to_profile_seconds");
  o.head("r2r_strategy_turn_seconds", "histogram", "duration of the strategy's turns (tell, best, save, ask), this run");
  strategy_turn_.render(&s, "r2r_strategy_turn_seconds");

  o.counter("r2r_plant_errors_total", "plant errors of this run (timeouts, disconnects, rejected captures, refused "
                                      "driver peers, protocol errors)",
            num(at(plant, "errors"), 0));
  if (at(plant, "connected").is_boolean())
    o.gauge("r2r_driver_connected", "1 while a relay driver is attached", flag(at(plant, "connected")));
  const json& pe = at(st, "persistence");
  o.gauge("r2r_saving", "1 while records are saved, 0 while the state directory refuses them",
          at(pe, "ok").is_boolean() ? flag(at(pe, "ok")) : 1.0);
  o.gauge("r2r_persistence_pending", "operations waiting for the disk (not acknowledged)", num(at(pe, "pending"), 0));
  o.counter("r2r_persistence_failures_total", "times saving stopped working in this run",
            static_cast<double>(persistence_failures_));
  o.counter("r2r_strategy_errors_total", "errors of the strategy plugin (over the state directory)",
            num(at(at(st, "counters"), "strategy_errors"), 0));
  o.gauge("r2r_paused", "1 while paused (r2rctl pause)", flag(at(at(st, "paused"), "active")));
  return s;
}

bool parse_listen_address(const std::string& text, ListenAddress* out, std::string* why) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 == text.size())
    return *why = "expected HOST:PORT (e.g. 127.0.0.1:9464 or [::1]:9464), got '" + text + "'", false;
  std::string host = text.substr(0, colon);
  const std::string port = text.substr(colon + 1);
  char* end = nullptr;
  const long p = std::strtol(port.c_str(), &end, 10);
  if (*end != '\0' || p < 1 || p > 65535) return *why = "the port must be in 1 .. 65535, got '" + port + "'", false;
  bool v6 = false;
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2), v6 = true;
  if (host == "localhost") host = "127.0.0.1";
  unsigned char buf[sizeof(in6_addr)];
  if (inet_pton(v6 ? AF_INET6 : AF_INET, host.c_str(), buf) != 1)
    return *why = "'" + host + "' is not an IP" + (v6 ? "v6" : "v4") + " address (host names other than localhost are "
                  "not resolved; IPv6 in brackets)", false;
  *out = {host, static_cast<int>(p), v6};
  return true;
}

struct MetricsServerAccess {
  static MHD_Result handle(void* cls, MHD_Connection* connection, const char* url, const char* method,
                           const char*, const char*, size_t*, void**) {
    auto* self = static_cast<MetricsServer*>(cls);
    MHD_Response* response = nullptr;
    unsigned status = MHD_HTTP_OK;
    std::shared_ptr<const std::string> text;
    if (std::strcmp(method, "GET") != 0 && std::strcmp(method, "HEAD") != 0) {
      static const char kMethod[] = "only GET\n";
      response = MHD_create_response_from_buffer(sizeof kMethod - 1, const_cast<char*>(kMethod), MHD_RESPMEM_PERSISTENT);
      status = MHD_HTTP_METHOD_NOT_ALLOWED;
    } else if (std::strcmp(url, "/metrics") != 0) {
      static const char kNotFound[] = "r2rd serves /metrics only\n";
      response = MHD_create_response_from_buffer(sizeof kNotFound - 1, const_cast<char*>(kNotFound),
                                                 MHD_RESPMEM_PERSISTENT);
      status = MHD_HTTP_NOT_FOUND;
    } else {
      {
        std::lock_guard<std::mutex> lock(self->mu_);
        text = self->text_;
        ++self->scrapes_;
      }
      static const std::string kEmpty;
      const std::string& t = text ? *text : kEmpty;
      response = MHD_create_response_from_buffer(t.size(), const_cast<char*>(t.data()), MHD_RESPMEM_MUST_COPY);
      MHD_add_response_header(response, "Content-Type", "text/plain; version=0.0.4; charset=utf-8");
    }
    const MHD_Result r = MHD_queue_response(connection, status, response);
    MHD_destroy_response(response);
    return r;
  }
};

std::unique_ptr<MetricsServer> MetricsServer::start(const std::string& listen, std::string* why, bool* in_use) {
  *in_use = false;
  ListenAddress a;
  if (!parse_listen_address(listen, &a, why)) return nullptr;
  // The shipped units confine r2rd to AF_UNIX without a network (RestrictAddressFamilies=, PrivateNetwork=):
  // the endpoint needs a drop-in that allows loopback (docs/daemon.md, "Metrics").
  const char* kUnitHint = " (under r2rd.service or r2rd@.service: allow AF_INET and loopback with a drop-in, "
                          "docs/daemon.md \"Metrics\")";
  const int fd = ::socket(a.ipv6 ? AF_INET6 : AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    const int e = errno;
    *why = "cannot listen on " + listen + ": " + std::strerror(e) +
           (e == EAFNOSUPPORT || e == EPERM || e == EACCES ? kUnitHint : "");
    return nullptr;
  }
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_storage ss{};
  socklen_t len = 0;
  if (a.ipv6) {
    auto* s6 = reinterpret_cast<sockaddr_in6*>(&ss);
    s6->sin6_family = AF_INET6;
    s6->sin6_port = htons(static_cast<std::uint16_t>(a.port));
    inet_pton(AF_INET6, a.host.c_str(), &s6->sin6_addr);
    len = sizeof *s6;
  } else {
    auto* s4 = reinterpret_cast<sockaddr_in*>(&ss);
    s4->sin_family = AF_INET;
    s4->sin_port = htons(static_cast<std::uint16_t>(a.port));
    inet_pton(AF_INET, a.host.c_str(), &s4->sin_addr);
    len = sizeof *s4;
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&ss), len) != 0 || ::listen(fd, 16) != 0) {
    const int e = errno;
    ::close(fd);
    *in_use = e == EADDRINUSE;
    *why = "cannot listen on " + listen + ": " + std::strerror(e) +
           (e == EADDRINUSE      ? " (another process has this port)"
            : e == EACCES        ? " (a port below 1024 needs privileges)"
            : e == EADDRNOTAVAIL ? " (not an address of this host, or no network in this unit)"
            : e == EPERM         ? kUnitHint
                                 : "");
    return nullptr;
  }
  std::unique_ptr<MetricsServer> s(new MetricsServer());
  s->address_ = listen;
  // One internal thread polls every connection (a scrape is a copy of a few KB); at most 8 at once, 10 s idle.
  s->mhd_ = MHD_start_daemon(MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_POLL | MHD_USE_ITC, 0, nullptr, nullptr,
                             &MetricsServerAccess::handle, s.get(), MHD_OPTION_LISTEN_SOCKET, fd,
                             MHD_OPTION_CONNECTION_LIMIT, 8u, MHD_OPTION_CONNECTION_TIMEOUT, 10u, MHD_OPTION_END);
  if (s->mhd_ == nullptr) {
    ::close(fd);
    *why = "cannot start the HTTP server (libmicrohttpd) on " + listen;
    return nullptr;
  }
  return s;
}

MetricsServer::~MetricsServer() {
  if (mhd_ != nullptr) {
    const MHD_socket fd = MHD_quiesce_daemon(mhd_);
    MHD_stop_daemon(mhd_);
    if (fd != MHD_INVALID_SOCKET) ::close(fd);
  }
}

void MetricsServer::publish(std::string text) {
  auto p = std::make_shared<const std::string>(std::move(text));
  std::lock_guard<std::mutex> lock(mu_);
  text_ = std::move(p);
}

std::shared_ptr<const std::string> MetricsServer::text() const {
  std::lock_guard<std::mutex> lock(mu_);
  return text_;
}

std::uint64_t MetricsServer::scrapes() const {
  std::lock_guard<std::mutex> lock(mu_);
  return scrapes_;
}

}  // namespace r2r::daemon
