// r2rctl: the command-line client of r2rd's control socket (docs/daemon.md, "Control protocol").
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "control_client.hpp"
#include "instances.hpp"
#include "reply_check.hpp"
#include "safe_text.hpp"
#include "tables.hpp"

using nlohmann::json;

namespace {

enum Exit { kOk = 0, kDaemonError = 1, kUsage = 2, kNoDaemon = 3, kBadReply = 4 };
// `health`: 0 running (or paused), 3 not running (no daemon, or stopping), 4 not r2rd, and when it runs but is
// not well, the first that applies of: 5 alarm (safe profile), 6 not saving, 7 model inadequate.
enum HealthExit { kHealthAlarm = 5, kHealthNotSaving = 6, kHealthInadequate = 7 };

struct Health {
  int code;
  std::string word;  // running, paused, alarm, not_saving, model_inadequate, stopping
  std::string detail;
};

Health health_of(const json& st) {
  const std::string state = st["state"].get<std::string>();
  const std::string ops = "operation " + std::to_string(st["operations"]["durable"].get<std::int64_t>()) +
                          ", strategy " + r2r::ctl::safe_text(st["strategy"]["id"].get<std::string>(), 80);
  if (state == "stopping") return {kNoDaemon, "stopping", ops};
  if (st["alarm"]["active"].get<bool>())
    return {kHealthAlarm, "alarm", r2r::ctl::safe_text(st["alarm"]["reason"].get<std::string>(), 300) + "; " + ops};
  if (state == "not_saving" || (st.contains("persistence") && !st["persistence"]["ok"].get<bool>())) {
    const json& e = st["persistence"]["error"];
    return {kHealthNotSaving, "not_saving",
            (e.is_string() ? r2r::ctl::safe_text(e.get<std::string>(), 300) : std::string("not saving")) + "; " + ops};
  }
  if (st.contains("model_inadequate") && st["model_inadequate"]["active"].get<bool>()) {
    const json& mi = st["model_inadequate"];
    char b[64] = "";
    if (mi["ratio"].is_number()) std::snprintf(b, sizeof b, "J/J_noise %.3g; ", mi["ratio"].get<double>());
    return {kHealthInadequate, "model_inadequate", b + ops};
  }
  if (state == "paused") return {kOk, "paused", ops};
  return {kOk, state == "running" ? "running" : r2r::ctl::safe_text(state, 40), ops};
}

// The most records one `history` reply carries (r2rd refuses more).
constexpr int kMaxHistory = 5000;

// --socket, else --instance NAME (RUNDIR/NAME/control.sock), else $R2RD_SOCKET, else RUNDIR/control.sock.
std::string resolve_socket(const std::string& socket, const std::string& instance, const std::string& runtime_dir) {
  if (!socket.empty()) return socket;
  if (!instance.empty()) return r2r::ctl::instance_socket(runtime_dir, instance);
  if (const char* s = std::getenv("R2RD_SOCKET"); s != nullptr && *s != '\0') return s;
  return r2r::ctl::instance_socket(runtime_dir, "");
}

// "key=value" pairs into a JSON object; values parsed as JSON when they are JSON (numbers, true), else strings.
bool options_from_pairs(const std::vector<std::string>& pairs, json* out, std::string* why) {
  for (const auto& p : pairs) {
    const auto eq = p.find('=');
    if (eq == std::string::npos || eq == 0) return *why = "expected key=value, got '" + p + "'", false;
    json v = json::parse(p.substr(eq + 1), nullptr, false);
    (*out)[p.substr(0, eq)] = v.is_discarded() ? json(p.substr(eq + 1)) : v;
  }
  return true;
}

}  // namespace

namespace {
int run(int argc, char** argv) {
  CLI::App app{"r2rctl: control and watch r2rd, the run-to-run soft-landing relay controller, through its control "
               "socket. Prints readable tables, or r2rd's JSON replies with --json.",
               "r2rctl"};
  app.set_version_flag("--version", R2R_VERSION_STRING);
  app.require_subcommand(1, 1);
  // The options below are accepted before and after the subcommand (r2rctl status --json).
  app.fallthrough();
  std::string socket, instance, runtime_dir = r2r::ctl::kDefaultRuntimeDir;
  bool as_json = false;
  double timeout = 10.0;
  auto* socket_opt = app.add_option("-s,--socket", socket,
                                    "r2rd's control socket (default: --instance's, else $R2RD_SOCKET, else "
                                    "RUNDIR/control.sock)");
  auto* instance_opt = app.add_option("-i,--instance", instance,
                 "The r2rd of instance NAME (systemd unit r2rd@NAME.service): socket RUNDIR/NAME/control.sock")
      ->type_name("NAME")
      ->excludes(socket_opt);
  app.add_option("--runtime-dir", runtime_dir, "Where the instances' sockets are (RUNDIR; default /run/r2rd)")
      ->type_name("RUNDIR");
  app.add_flag("-j,--json", as_json, "Print the daemon's JSON (one object per line) instead of tables");
  app.add_option("-t,--timeout", timeout, "Seconds to wait for a reply")->check(CLI::PositiveNumber);

  std::string method;
  json params = json::object();
  auto* status = app.add_subcommand("status", "Daemon, plant, strategy, alarm, counters, last operation");
  auto* par = app.add_subcommand("params", "theta_hat of the last operation, theta_hat/theta_nom, and the best so far");
  auto* hist = app.add_subcommand("history", "The last N operations (or N from operation --from)");
  int n = 20;
  std::int64_t from = 0;
  hist->add_option("-n,--count", n, "How many (the daemon keeps the newest daemon.history.memory in memory; with "
                                    "--from they are read from its files)")
      ->check(CLI::Range(1, kMaxHistory));
  hist->add_option("--from", from, "First operation id (reads the history files)");
  auto* strategy = app.add_subcommand("strategy", "Strategy commands");
  strategy->require_subcommand(1, 1);
  auto* select = strategy->add_subcommand("select", "Run another strategy from the next operation boundary (fresh state)");
  std::string sid, options_text;
  std::vector<std::string> option_pairs;
  select->add_option("id", sid, "Strategy plugin id (nelder_mead, r2r_dm, ...)")->required();
  select->add_option("--options", options_text, "The plugin's options as YAML or JSON, e.g. '{impact: first}'");
  select->add_option("-o,--option", option_pairs, "One option as key=value (repeatable)");
  auto* pause = app.add_subcommand("pause", "Stop adapting: the best theta so far is served, nothing is told (sim: no operations)");
  auto* resume = app.add_subcommand("resume", "Adapt again");
  auto* operate = app.add_subcommand("operate", "Sim plant, manual trigger: perform N operations now and print them");
  int count = 1;
  bool no_wait = false;
  operate->add_option("-n,--count", count, "How many")->check(CLI::Range(1, 100000));
  operate->add_flag("--no-wait", no_wait, "Return at once instead of waiting for the records");
  auto* reset = app.add_subcommand("reset", "Clear the alarm (safe profile) and the failure count");
  bool reset_strategy = false;
  reset->add_flag("--strategy", reset_strategy, "Also restart the strategy from theta_nom (at the next boundary)");
  auto* save = app.add_subcommand("save", "Write the state file now");
  auto* watch = app.add_subcommand("watch", "Subscribe and print events as they come (Ctrl-C to stop)");
  std::vector<std::string> events;
  int watch_count = -1;
  watch->add_option("-e,--events", events, "Event kinds: operation, plant, alarm, strategy, strategy_error, config")
      ->delimiter(',');
  watch->add_option("-c,--count", watch_count, "Exit after this many operation events");
  auto* list = app.add_subcommand("list", "The r2rd instances in RUNDIR: name, pid, state, alarm, last J, late operations, "
                                          "plant errors, strategy, operations (and those this user may not ask)");
  auto* health = app.add_subcommand(
      "health", "Exit status says how r2rd is: 0 running (or paused), 3 not running, 4 not r2rd, 5 alarm, 6 not "
                "saving, 7 model inadequate (the first that applies); one line says it in words");
  auto* call = app.add_subcommand("call", "Send any method with JSON params (scripting, debugging)");
  std::string call_method, call_params = "{}";
  call->add_option("method", call_method, "Method name")->required();
  call->add_option("params", call_params, "JSON object");
  app.footer("Exit codes: 0 ok; 1 the daemon answered with an error (its name and message on stderr), or is busy; "
             "2 usage; 3 no daemon at the socket (or it stopped during watch); 4 what answered is not r2rd (no "
             "greeting, or a reply whose fields have other types: the field is named). health: see above.");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? kOk : kUsage;
  }

  if (socket_opt->count() > 0 && socket.empty()) {
    std::fprintf(stderr, "r2rctl: --socket: the path is empty\n");
    return kUsage;
  }
  if (const std::string why = instance_opt->count() == 0 ? "" : r2r::ctl::instance_name_problem(instance);
      !why.empty()) {
    std::fprintf(stderr, "r2rctl: --instance: %s\n", why.c_str());
    return kUsage;
  }
  if (list->parsed()) {
    // A runtime directory there but closed to this user is not "nothing running".
    if (::access(runtime_dir.c_str(), F_OK) == 0 && ::access(runtime_dir.c_str(), R_OK | X_OK) != 0) {
      std::fprintf(stderr, "r2rctl: cannot read %s: %s (members of group r2r may)\n", runtime_dir.c_str(),
                   std::strerror(errno));
      return kNoDaemon;
    }
    json rows = json::array();
    int unanswered = 0;
    for (const r2r::ctl::RunningInstance& i : r2r::ctl::running_instances(runtime_dir, std::min(timeout, 2.0))) {
      const std::string name = i.where.name.empty() ? "-" : i.where.name;
      if (!i.problem.empty()) {
        ++unanswered;
        std::fprintf(stderr, "r2rctl: %s: %s\n", r2r::ctl::safe_text(name, 100).c_str(), i.problem.c_str());
        rows.push_back({{"instance", name}, {"socket", i.where.socket},
                        {"state", i.denied ? "no_access" : "unknown"}, {"problem", i.problem}});
        continue;
      }
      const json& st = i.status;
      const json& last = st["last"];
      rows.push_back({{"instance", name},
                      {"socket", i.where.socket},
                      {"pid", st["pid"]},
                      {"state", st["state"]},
                      {"alarm", st["alarm"]["active"]},
                      {"J", last.is_object() && last.contains("J") ? last["J"] : json()},
                      {"late", st.contains("adaptation") ? st["adaptation"]["late"] : json()},
                      {"errors", st["plant"]["errors"]},
                      {"strategy", st["strategy"]["id"]},
                      {"operations", st["operations"]["durable"]},
                      {"config", st["config"]},
                      {"state_dir", st["state_dir"]}});
    }
    if (as_json)
      std::printf("%s\n", rows.dump().c_str());
    else
      std::fputs(r2r::ctl::render_instances(rows.get<std::vector<json>>(), runtime_dir).c_str(), stdout);
    // Instances there that could not be asked (no permission, not r2rd) are not "nothing running".
    return unanswered > 0 ? kDaemonError : kOk;
  }
  socket = resolve_socket(socket, instance, runtime_dir);

  if (status->parsed()) method = "status";
  if (par->parsed()) method = "params";
  if (hist->parsed()) {
    method = "history";
    params["n"] = n;
    if (from > 0) params["from"] = from;
  }
  if (select->parsed()) {
    method = "strategy.select";
    params["id"] = sid;
    std::string why;
    if (!option_pairs.empty()) {
      json o = json::object();
      if (!options_from_pairs(option_pairs, &o, &why)) {
        std::fprintf(stderr, "r2rctl: %s\n", why.c_str());
        return kUsage;
      }
      params["options"] = o;
    } else if (!options_text.empty()) {
      params["options"] = options_text;
    }
  }
  if (pause->parsed()) method = "pause";
  if (resume->parsed()) method = "resume";
  if (operate->parsed()) {
    method = "operate";
    params = {{"n", count}, {"wait", !no_wait}};
  }
  if (reset->parsed()) {
    method = "reset";
    params = {{"strategy", reset_strategy}};
  }
  if (save->parsed()) method = "save";
  if (health->parsed()) method = "status";
  if (watch->parsed()) {
    method = "subscribe";
    if (!events.empty()) params["events"] = events;
  }
  if (call->parsed()) {
    method = call_method;
    params = json::parse(call_params, nullptr, false);
    if (params.is_discarded()) {
      std::fprintf(stderr, "r2rctl: params must be JSON, got '%s'\n", call_params.c_str());
      return kUsage;
    }
  }

  r2r::ctl::ControlClient client;
  std::string why;
  if (!client.connect(socket, timeout, &why)) {
    if (health->parsed() && !client.busy() && !client.bad_peer()) {
      if (as_json)
        std::printf("%s\n", json{{"health", "not_running"}, {"code", kNoDaemon}, {"detail", why}}.dump().c_str());
      else
        std::printf("not running: %s\n", why.c_str());
      return kNoDaemon;
    }
    std::fprintf(stderr, "r2rctl: %s\n", why.c_str());
    return client.busy() ? kDaemonError : client.bad_peer() ? kBadReply : kNoDaemon;
  }
  const double wait = method == "operate" ? timeout + 30.0 + count : timeout;
  const json reply = client.call(method, params, wait, &why);
  if (reply.empty()) {
    std::fprintf(stderr, "r2rctl: %s\n", why.c_str());
    if (health->parsed()) std::printf("not running: %s\n", why.c_str());
    return kNoDaemon;
  }
  if (const std::string p = r2r::ctl::check_reply(reply); !p.empty()) {
    std::fprintf(stderr, "r2rctl: %s is not r2rd's reply: %s\n", socket.c_str(), p.c_str());
    return kBadReply;
  }
  if (reply.contains("error")) {
    // Errors go to stderr, with --json as the daemon's JSON (stdout stays empty).
    if (as_json)
      std::fprintf(stderr, "%s\n", reply.dump().c_str());
    else
      std::fprintf(stderr, "r2rctl: %s: %s\n",
                   r2r::ctl::safe_text(reply["error"].value("name", std::string("?")), 100).c_str(),
                   r2r::ctl::safe_text(reply["error"].value("message", std::string())).c_str());
    return kDaemonError;
  }
  const json& result = reply["result"];
  // The tables read these fields: their types are checked first (--json and call print the reply as it came).
  if (!call->parsed() && (!as_json || health->parsed())) {
    if (const std::string p = r2r::ctl::check_result(method, result); !p.empty()) {
      std::fprintf(stderr, "r2rctl: %s is not r2rd's reply: %s\n", socket.c_str(), p.c_str());
      return kBadReply;
    }
  }
  if (health->parsed()) {
    const Health h = health_of(result);
    if (as_json)
      std::printf("%s\n", json{{"health", h.word}, {"code", h.code}, {"detail", h.detail}}.dump().c_str());
    else
      std::printf("%s: %s\n", h.word.c_str(), h.detail.c_str());
    return h.code;
  }
  if (as_json) {
    std::printf("%s\n", result.dump().c_str());
  } else if (call->parsed()) {  // scripting: the reply as it came, indented
    if (method != "subscribe") std::printf("%s\n", result.dump(2).c_str());
  } else if (method == "status") {
    std::fputs(r2r::ctl::render_status(result).c_str(), stdout);
  } else if (method == "params") {
    std::fputs(r2r::ctl::render_params(result).c_str(), stdout);
  } else if (method == "history") {
    std::fputs(r2r::ctl::render_history(result).c_str(), stdout);
  } else if (method == "operate" && result.contains("operations")) {
    std::fputs(r2r::ctl::render_history(result).c_str(), stdout);
  } else if (method != "subscribe") {
    std::fputs(r2r::ctl::render_reply(method, result).c_str(), stdout);
  }
  std::fflush(stdout);
  if (method != "subscribe") return kOk;

  if (!as_json && !call->parsed()) std::fputs(r2r::ctl::render_history_header().c_str(), stdout);
  std::fflush(stdout);  // the header at once, not with the first operation
  int seen = 0;
  const bool done = client.stream(
      [&](const json& e) {
        const std::string p = r2r::ctl::check_event(e);
        if (as_json || call->parsed()) {
          std::printf("%s\n", e.dump().c_str());
        } else if (!p.empty()) {
          std::fprintf(stderr, "r2rctl: skipped an event that is not r2rd's: %s\n", p.c_str());
          return true;
        } else {
          std::fputs(r2r::ctl::render_event(e).c_str(), stdout);
        }
        std::fflush(stdout);
        if (p.empty() && e["event"] == "operation") ++seen;
        return watch_count < 0 || seen < watch_count;
      },
      -1, &why);
  if (done) return kOk;
  // The daemon went away (stopped, restarted, crashed): said, and not a success for a script waiting on it.
  std::fprintf(stderr, "r2rctl: %s after %d operations: the daemon at %s stopped or dropped this client\n",
               why.c_str(), seen, socket.c_str());
  return kNoDaemon;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    // Never an abort: whatever was not foreseen in a reply is reported, with exit 4.
    std::fprintf(stderr, "r2rctl: unexpected reply from r2rd: %s\n", r2r::ctl::safe_text(e.what(), 300).c_str());
    return kBadReply;
  }
}
