#include "daemon_options.hpp"

#include <sys/stat.h>
#include <sys/un.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "r2r/config/yaml_reader.hpp"
#include "metrics.hpp"
#include "unix_socket.hpp"

namespace r2r::daemon {

const char* to_string(PlantKind k) { return k == PlantKind::sim ? "sim" : "socket"; }
const char* to_string(Trigger t) {
  switch (t) {
    case Trigger::periodic: return "periodic";
    case Trigger::manual: return "manual";
    case Trigger::continuous: return "continuous";
  }
  return "?";
}
const char* to_string(PullInRequest p) { return p == PullInRequest::always ? "always" : "never"; }
const char* to_string(LogOperations l) {
  return l == LogOperations::automatic ? "auto" : l == LogOperations::always ? "true" : "false";
}

namespace {

const std::vector<std::string> kTop{"plant",   "state_dir", "control",  "sim",      "driver", "adaptation",
                                    "safety",  "history",   "persist",  "realtime", "watchdog", "log",
                                    "metrics"};
const std::vector<std::string> kControl{"socket",          "group",       "mode",        "max_line",    "max_clients",
                                        "max_subscribers", "max_pending", "event_queue", "idle_timeout"};
const std::vector<std::string> kSim{"trigger", "rate"};
const std::vector<std::string> kDriver{"socket", "capture_timeout", "idle_timeout", "heartbeat_interval",
                                       "pull_in", "max_unacked", "user",         "group",
                                       "max_impact_speed"};
const std::vector<std::string> kAdaptation{"budget"};
const std::vector<std::string> kSafety{"max_consecutive_failures", "R_hat_factor", "R_hat_tolerance",
                                       "stop_timeout"};
const std::vector<std::string> kHistory{"segment_operations", "keep_segments", "memory"};
const std::vector<std::string> kPersist{"fsync"};
const std::vector<std::string> kRealtime{"enabled", "priority", "required"};
const std::vector<std::string> kWatchdog{"heartbeat_timeout"};
const std::vector<std::string> kMetrics{"listen", "interval"};
const std::vector<std::string> kLog{"operations", "level", "summary_interval"};

std::string env_or(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  // systemd passes colon-separated lists when several directories are configured: the first is ours.
  std::string s(v);
  return s.substr(0, s.find(':'));
}

// What listen_unix (unix_socket.cpp) would refuse about a socket path, "" when nothing.
std::string socket_path_problem(const std::string& path) {
  if (path.size() >= sizeof(sockaddr_un::sun_path))
    return "the path is " + std::to_string(path.size()) + " bytes long; a Unix socket path has at most " +
           std::to_string(sizeof(sockaddr_un::sun_path) - 1) + " (" + path + ")";
  const auto parent = std::filesystem::path(path).parent_path();
  const std::string dir = parent.empty() ? "." : parent.string();
  struct stat ds {};
  if (::stat(dir.c_str(), &ds) == 0) {
    if (!S_ISDIR(ds.st_mode)) return "the socket's directory " + dir + " is not a directory";
    if ((ds.st_mode & S_IWOTH) != 0 && (ds.st_mode & S_ISVTX) == 0)
      return "the socket's directory " + dir +
             " is writable by everyone without the sticky bit (anyone could replace the socket): use a directory "
             "only r2rd's user may write, such as /run/r2rd";
  }
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && !S_ISSOCK(st.st_mode))
    return path + " exists and is not a socket (r2rd does not replace it)";
  return "";
}

}  // namespace

std::string DaemonOptions::check_paths() const {
  std::string p;
  auto need = [&p](const std::string& problem, const char* key) {
    if (!problem.empty()) p += std::string(key) + ": " + problem + "\n";
  };
  const std::string control = resolved_control_socket();
  need(socket_path_problem(control), "control.socket");
  if (plant == PlantKind::socket) {
    const std::string driver = resolved_driver_socket();
    if (std::filesystem::path(driver).lexically_normal() == std::filesystem::path(control).lexically_normal())
      need("the same path as the control socket (" + control + "): give each socket its own path", "driver.socket");
    else
      need(socket_path_problem(driver), "driver.socket");
  }
  // The state directory, or the nearest part of its path that exists, must be a directory.
  std::filesystem::path dir = resolved_state_dir();
  while (!dir.empty()) {
    struct stat st {};
    if (::stat(dir.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode))
        need(dir.string() == resolved_state_dir() ? dir.string() + " exists and is not a directory"
                                                  : dir.string() + " (in the path of " + resolved_state_dir() +
                                                        ") is not a directory",
             "state_dir");
      break;
    }
    if (errno != ENOENT) {
      need("cannot examine " + dir.string() + ": " + std::strerror(errno), "state_dir");
      break;
    }
    if (dir == dir.parent_path()) break;
    dir = dir.parent_path();
  }
  return p;
}

const std::vector<std::string>& daemon_keys() {
  static const std::vector<std::string> keys = [] {
    std::vector<std::string> k{"daemon.plant", "daemon.state_dir"};
    auto add = [&k](const char* section, const std::vector<std::string>& names) {
      for (const auto& n : names) k.push_back(std::string("daemon.") + section + "." + n);
    };
    add("control", kControl);
    add("sim", kSim);
    add("driver", kDriver);
    add("adaptation", kAdaptation);
    add("safety", kSafety);
    add("history", kHistory);
    add("persist", kPersist);
    add("realtime", kRealtime);
    add("watchdog", kWatchdog);
    add("log", kLog);
    add("metrics", kMetrics);
    return k;
  }();
  return keys;
}

std::string DaemonOptions::validate() const {
  std::string p;
  auto need = [&p](bool ok, const char* key, const std::string& message) {
    if (!ok) p += std::string(key) + ": " + message + "\n";
  };
  need(control_max_line >= 1024 && control_max_line <= (16 << 20), "control.max_line",
       "must be in 1024 .. 16777216 bytes");
  need(control_max_clients >= 1 && control_max_clients <= 1024, "control.max_clients", "must be in 1 .. 1024");
  need(control_event_queue >= 1 && control_event_queue <= 100000, "control.event_queue", "must be in 1 .. 100000");
  need(control_mode == 0600 || control_mode == 0660 || control_mode == 0666, "control.mode",
       "must be 0600, 0660 or 0666");
  need(control_max_subscribers >= 1 && control_max_subscribers <= 1024, "control.max_subscribers",
       "must be in 1 .. 1024");
  need(control_max_pending >= 1 && control_max_pending <= 1024, "control.max_pending", "must be in 1 .. 1024");
  need(control_idle_timeout > 0.0 && control_idle_timeout <= 86400.0, "control.idle_timeout",
       "must be in (0, 86400] s");
  need(std::isfinite(rate) && rate > 0.0 && rate <= 10000.0, "sim.rate", "must be in (0, 10000] Hz");
  need(capture_timeout > 0.0 && capture_timeout <= 3600.0, "driver.capture_timeout", "must be in (0, 3600] s");
  need(driver_idle_timeout > 0.0 && driver_idle_timeout <= 86400.0, "driver.idle_timeout",
       "must be in (0, 86400] s");
  need(heartbeat_interval > 0.0 && heartbeat_interval < driver_idle_timeout, "driver.heartbeat_interval",
       "must be > 0 and below driver.idle_timeout");
  need(max_unacked >= 1 && max_unacked <= 64, "driver.max_unacked", "must be in 1 .. 64");
  need(std::isfinite(max_impact_speed) && max_impact_speed > 0.0 && max_impact_speed <= 1000.0,
       "driver.max_impact_speed", "must be in (0, 1000] m/s");
  need(std::isfinite(budget) && budget > 0.0 && budget <= 3600.0, "adaptation.budget", "must be in (0, 3600] s");
  need(max_consecutive_failures >= 1, "safety.max_consecutive_failures", "must be at least 1");
  need(R_hat_factor > 1.0 && R_hat_factor <= 1000.0, "safety.R_hat_factor", "must be in (1, 1000]");
  need(R_hat_tolerance >= 0.0 && R_hat_tolerance <= 0.5, "safety.R_hat_tolerance",
       "must be in [0, 0.5] (a share of the capture's own R estimate; 0: not checked)");
  need(stop_timeout > 0.0 && stop_timeout <= 3600.0, "safety.stop_timeout", "must be in (0, 3600] s");
  need(history_segment_operations >= 10, "history.segment_operations", "must be at least 10");
  need(history_keep_segments >= 1, "history.keep_segments", "must be at least 1");
  need(history_memory >= 1 && history_memory <= 1000000, "history.memory", "must be in 1 .. 1000000");
  need(realtime_priority >= 1 && realtime_priority <= 99, "realtime.priority", "must be in 1 .. 99 (SCHED_FIFO)");
  need(heartbeat_timeout > 0.0 && heartbeat_timeout <= 3600.0, "watchdog.heartbeat_timeout",
       "must be in (0, 3600] s");
  need(std::isfinite(log_summary_interval) && log_summary_interval >= 0.0 && log_summary_interval <= 86400.0,
       "log.summary_interval", "must be in [0, 86400] s (0: no summary lines)");
  need(std::isfinite(metrics_interval) && metrics_interval >= 0.05 && metrics_interval <= 60.0, "metrics.interval",
       "must be in [0.05, 60] s");
  if (!metrics_listen.empty()) {
    ListenAddress a;
    std::string why;
    need(parse_listen_address(metrics_listen, &a, &why), "metrics.listen", why);
  }
  need(log_level == "trace" || log_level == "debug" || log_level == "info" || log_level == "warn" ||
           log_level == "error",
       "log.level", "expected one of trace, debug, info, warn, error, got '" + log_level + "'");
  return p;
}

std::string DaemonOptions::resolved_state_dir() const {
  return state_dir.empty() ? env_or("STATE_DIRECTORY", "/var/lib/r2rd") : state_dir;
}
std::string DaemonOptions::resolved_control_socket() const {
  if (!control_socket.empty()) return control_socket;
  return (std::filesystem::path(env_or("RUNTIME_DIRECTORY", "/run/r2rd")) / "control.sock").string();
}
std::string DaemonOptions::resolved_driver_socket() const {
  if (!driver_socket.empty()) return driver_socket;
  return (std::filesystem::path(resolved_control_socket()).parent_path() / "driver.sock").string();
}

bool DaemonOptions::resolve_driver_peer(uid_t* uid, gid_t* gid, std::string* why) const {
  std::string e;
  if (!resolve_user(driver_user, uid, &e)) return *why = "daemon.driver.user: " + e, false;
  if (!resolve_group(driver_group.empty() ? control_group : driver_group, gid, &e))
    return *why = std::string(driver_group.empty() ? "daemon.control.group" : "daemon.driver.group") + ": " + e, false;
  return true;
}

DaemonOptionsLoad load_daemon_options(const Config& config) {
  DaemonOptionsLoad out;
  DaemonOptions& o = out.options;
  const auto it = config.sections.find("daemon");
  if (it == config.sections.end()) return out;

  YamlContext ctx(section_source(config, "daemon"));
  YAML::Node root;
  if (parse_yaml(it->second, ctx, &root)) {
    const MapReader d(root, "daemon", kTop, ctx);
    std::string s;
    if (d.read_choice("plant", {"sim", "socket"}, &s)) o.plant = s == "sim" ? PlantKind::sim : PlantKind::socket;
    d.read("state_dir", &o.state_dir);

    const MapReader c = d.child("control", kControl);
    c.read("socket", &o.control_socket);
    c.read("group", &o.control_group);
    // Written as in chmod (0660); YAML would read an unquoted 0660 as decimal 660, so it is taken as text.
    if (c.read_choice("mode", {"0600", "0660", "0666"}, &s)) o.control_mode = static_cast<unsigned>(std::stoul(s, nullptr, 8));
    c.read("max_line", &o.control_max_line);
    c.read("max_clients", &o.control_max_clients);
    c.read("max_subscribers", &o.control_max_subscribers);
    c.read("max_pending", &o.control_max_pending);
    c.read("event_queue", &o.control_event_queue);
    c.read("idle_timeout", &o.control_idle_timeout);

    const MapReader sim = d.child("sim", kSim);
    if (sim.read_choice("trigger", {"periodic", "manual", "continuous"}, &s))
      o.trigger = s == "periodic" ? Trigger::periodic : s == "manual" ? Trigger::manual : Trigger::continuous;
    sim.read("rate", &o.rate);

    const MapReader drv = d.child("driver", kDriver);
    drv.read("socket", &o.driver_socket);
    drv.read("capture_timeout", &o.capture_timeout);
    drv.read("idle_timeout", &o.driver_idle_timeout);
    drv.read("heartbeat_interval", &o.heartbeat_interval);
    if (drv.read_choice("pull_in", {"always", "never"}, &s))
      o.pull_in = s == "always" ? PullInRequest::always : PullInRequest::never;
    drv.read("max_unacked", &o.max_unacked);
    drv.read("max_impact_speed", &o.max_impact_speed);
    drv.read("user", &o.driver_user);
    drv.read("group", &o.driver_group);

    d.child("adaptation", kAdaptation).read("budget", &o.budget);

    const MapReader safety = d.child("safety", kSafety);
    safety.read("max_consecutive_failures", &o.max_consecutive_failures);
    safety.read("R_hat_factor", &o.R_hat_factor);
    safety.read("R_hat_tolerance", &o.R_hat_tolerance);
    safety.read("stop_timeout", &o.stop_timeout);

    const MapReader h = d.child("history", kHistory);
    h.read("segment_operations", &o.history_segment_operations);
    h.read("keep_segments", &o.history_keep_segments);
    h.read("memory", &o.history_memory);

    d.child("persist", kPersist).read("fsync", &o.fsync);

    const MapReader rt = d.child("realtime", kRealtime);
    rt.read("enabled", &o.realtime);
    rt.read("priority", &o.realtime_priority);
    rt.read("required", &o.realtime_required);

    d.child("watchdog", kWatchdog).read("heartbeat_timeout", &o.heartbeat_timeout);

    const MapReader lg = d.child("log", kLog);
    // true, false, or auto (one line per operation unless stderr is the journal).
    if (lg.has("operations")) {
      const YAML::Node v = lg.value("operations");
      if (v.IsScalar() && v.Scalar() == "auto") {
        o.log_operations = LogOperations::automatic;
      } else if (v.IsScalar() && (v.Scalar() == "true" || v.Scalar() == "false")) {
        o.log_operations = v.Scalar() == "true" ? LogOperations::always : LogOperations::never;
      } else {
        ctx.error(lg.mark("operations"), "daemon.log.operations",
                  "expected true, false or auto, got " + describe(v));
      }
    }
    lg.read("summary_interval", &o.log_summary_interval);

    const MapReader mt = d.child("metrics", kMetrics);
    mt.read("listen", &o.metrics_listen);
    mt.read("interval", &o.metrics_interval);
    lg.read("level", &o.log_level);

    // Problems are reported at their key's line (or the section's when the key was not written).
    auto error_at = [&](const std::string& key, const std::string& message) {
      const auto pos = ctx.positions().find(key);
      YAML::Mark mark;
      if (pos != ctx.positions().end()) {
        mark.line = pos->second.line - 1 - ctx.source().line_offset;
        mark.column = pos->second.column - 1;
      } else {
        mark = d.mark();
      }
      ctx.error(mark, key, message);
    };
    // A path written as "" would silently mean the default: say so instead.
    const std::pair<const char*, const std::string*> paths[] = {
        {"daemon.state_dir", &o.state_dir}, {"daemon.control.socket", &o.control_socket},
        {"daemon.driver.socket", &o.driver_socket}};
    for (const auto& [key, value] : paths)
      if (value->empty() && ctx.positions().count(key) > 0)
        error_at(key, "must not be empty (leave the key out for the default)");
    const std::string problems = o.validate();
    std::size_t start = 0;
    while (start < problems.size()) {
      const std::size_t end = problems.find('\n', start);
      const std::string line = problems.substr(start, end - start);
      start = end == std::string::npos ? problems.size() : end + 1;
      const auto colon = line.find(": ");
      error_at("daemon." + line.substr(0, colon), line.substr(colon + 2));
    }
    // Names of users and groups must exist on this machine: the start would refuse them otherwise.
    gid_t gid = 0;
    uid_t uid = 0;
    std::string why;
    if (!o.control_group.empty() && !resolve_group(o.control_group, &gid, &why))
      error_at("daemon.control.group", why);
    if (!o.driver_group.empty() && !resolve_group(o.driver_group, &gid, &why)) error_at("daemon.driver.group", why);
    if (!o.driver_user.empty() && !resolve_user(o.driver_user, &uid, &why)) error_at("daemon.driver.user", why);
  }
  out.errors = ctx.errors();
  out.positions = ctx.positions();
  return out;
}

}  // namespace r2r::daemon
