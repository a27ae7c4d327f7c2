#include "reply_check.hpp"

#include <string_view>
#include <vector>

namespace r2r::ctl {

using nlohmann::json;

namespace {

bool has_type(const json& v, unsigned types) {
  if (v.is_null()) return types & kNull;
  if (v.is_boolean()) return types & kBool;
  if (v.is_number_integer() || v.is_number_unsigned()) return types & (kInt | kNum);
  if (v.is_number()) return types & kNum;
  if (v.is_string()) return types & kStr;
  if (v.is_array()) return types & kArr;
  if (v.is_object()) return types & kObj;
  return false;
}

std::string types_words(unsigned t) {
  std::vector<std::string> w;
  if (t & kBool) w.push_back("true or false");
  if (t & kInt && !(t & kNum)) w.push_back("an integer");
  if (t & kNum) w.push_back("a number");
  if (t & kStr) w.push_back("a string");
  if (t & kArr) w.push_back("an array");
  if (t & kObj) w.push_back("an object");
  if (t & kNull) w.push_back("null");
  std::string s;
  for (std::size_t i = 0; i < w.size(); ++i) s += (i == 0 ? "" : i + 1 == w.size() ? " or " : ", ") + w[i];
  return s;
}

// Checks the rest of `path` (segments after `at`) below `v`, whose own path is `where`.
std::string check_path(const json& v, const std::vector<std::string>& segs, std::size_t at, const std::string& where,
                       const FieldRule& rule) {
  if (at == segs.size()) {
    if (!has_type(v, rule.types)) return where + " is " + type_words(v) + ", expected " + types_words(rule.types);
    return {};
  }
  std::string seg = segs[at];
  const bool each = seg.size() > 2 && seg.compare(seg.size() - 2, 2, "[]") == 0;
  if (each) seg.resize(seg.size() - 2);
  if (!v.is_object()) return {};  // the parent's own rule reports its type
  const std::string here = where.empty() ? seg : where + "." + seg;
  const auto it = v.find(seg);
  if (it == v.end()) return rule.required && at + 1 == segs.size() ? here + " is missing" : std::string();
  if (!each) {
    if (at + 1 < segs.size() && it->is_null()) return {};
    return check_path(*it, segs, at + 1, here, rule);
  }
  if (!it->is_array()) return {};
  for (std::size_t i = 0; i < it->size(); ++i) {
    const std::string p = check_path((*it)[i], segs, at + 1, here + "[" + std::to_string(i) + "]", rule);
    if (!p.empty()) return p;
  }
  return {};
}

std::string with(const std::string& what, const std::string& problem) {
  return problem.empty() ? problem : what + ": " + problem;
}

constexpr unsigned kNumOrNull = kNum | kNull;
constexpr unsigned kIntOrNull = kInt | kNull;

}  // namespace

std::string type_words(const json& v) {
  if (v.is_null()) return "null";
  if (v.is_boolean()) return "a boolean";
  if (v.is_number_integer() || v.is_number_unsigned()) return "an integer";
  if (v.is_number()) return "a number";
  if (v.is_string()) return "a string";
  if (v.is_array()) return "an array";
  return "an object";
}

std::string check_fields(const json& value, std::initializer_list<FieldRule> rules) {
  for (const FieldRule& r : rules) {
    std::vector<std::string> segs;
    std::string_view p(r.path);
    while (!p.empty()) {
      const auto dot = p.find('.');
      segs.emplace_back(p.substr(0, dot));
      p = dot == std::string_view::npos ? std::string_view() : p.substr(dot + 1);
    }
    if (const std::string e = check_path(value, segs, 0, "", r); !e.empty()) return e;
  }
  return {};
}

std::string check_record(const json& r) {
  if (!r.is_object()) return "the record is " + type_words(r) + ", expected an object";
  return check_fields(r, {{"k", kInt},
                          {"kind", kStr},
                          {"J", kNumOrNull, false},
                          {"v_c", kNumOrNull, false},
                          {"nrmse_z", kNumOrNull, false},
                          {"R_hat", kNumOrNull, false},
                          {"closed", kBool | kNull, false},
                          {"closed_read", kBool | kNull, false},
                          {"ground_truth", kBool, false},
                          {"fallback", kBool, false},
                          {"answer_late", kBool, false},
                          {"alarm", kBool, false},
                          {"replayed", kBool, false},
                          {"attempts", kInt, false},
                          {"strategy_error", kStr | kNull, false},
                          {"compute_us", kNumOrNull, false}});
}

std::string check_result(const std::string& method, const json& r) {
  const std::string what = method + " reply";
  if (method == "status") {
    if (!r.is_object()) return with(what, "the result is " + type_words(r) + ", expected an object");
    std::string p = check_fields(
        r, {{"version", kStr},
            {"pid", kInt},
            {"uptime_s", kNum},
            {"state", kStr},
            {"paused", kObj, false},
            {"paused.active", kBool},
            {"operations", kObj},
            {"operations.durable", kInt},
            {"operations.this_run", kInt},
            {"operations.limit", kIntOrNull},
            {"plant", kObj},
            {"plant.kind", kStr},
            {"plant.actuation", kStr, false},
            {"plant.trigger", kStr, false},
            {"plant.rate_hz", kNum, false},
            {"plant.device", kObj, false},
            {"plant.device.kind", kStr},
            {"plant.device.seed", kAny},
            {"plant.device.index", kAny},
            {"plant.connected", kBool, false},
            {"plant.in_flight", kInt},
            {"plant.errors", kInt},
            {"plant.last_error", kObj | kNull},
            {"plant.last_error.message", kStr},
            {"persistence", kObj, false},
            {"persistence.ok", kBool},
            {"persistence.error", kStr | kNull, false},
            {"strategy", kObj},
            {"strategy.id", kStr},
            {"strategy.version", kStr},
            {"strategy.mapping", kStr},
            {"strategy.options", kStr},
            {"strategy.pending", kArr},
            {"strategy.pending[]", kStr},
            {"R_hat", kNumOrNull},
            {"model_inadequate", kObj, false},
            {"model_inadequate.active", kBool},
            {"model_inadequate.ratio", kNumOrNull},
            {"model_inadequate.factor", kNum},
            {"model_inadequate.warmup", kInt, false},
            {"model_inadequate.converging", kBool, false},
            {"model_inadequate.since", kAny, false},
            {"model_inadequate.structure", kStr | kNull, false},
            {"model_inadequate.correlation", kNumOrNull, false},
            {"theta_inconsistent", kObj | kNull, false},
            {"reading", kObj, false},
            {"chain", kObj, false},
            {"chain.in_use", kStr},
            {"chain.sources", kStr},
            {"chain.identified", kObj, false},
            {"chain.contradiction", kStr | kNull, false},
            {"reading.known", kBool},
            {"reading.trusted", kBool},
            {"reading.residual", kNumOrNull, false},
            {"reading.noise", kNumOrNull, false},
            {"model_inadequate.sigma", kNumOrNull, false},
            {"model_inadequate.sigma_estimated", kBool, false},
            {"model_inadequate.sigma_estimate", kNumOrNull, false},
            {"model_inadequate.sigma_reference", kNumOrNull, false},
            {"model_inadequate.sigma_min", kNumOrNull, false},
            {"model_inadequate.sigma_max", kNumOrNull, false},
            {"model_inadequate.sigma_suspect", kBool, false},
            {"model_inadequate.sigma_reason", kStr | kNull, false},
            {"history", kObj, false},
            {"history.quarantined", kArr},
            {"history.quarantined[]", kObj},
            {"history.quarantined[].file", kStr},
            {"history.quarantined[].kept_as", kStr},
            {"history.quarantined[].what", kStr},
            {"history.quarantined[].intact_records", kInt},
            {"history.notes", kArr},
            {"history.notes[]", kStr},
            {"alarm", kObj},
            {"alarm.active", kBool},
            {"alarm.reason", kStr},
            {"alarm.consecutive_failures", kInt},
            {"alarm.max_consecutive_failures", kInt},
            {"counters", kObj},
            {"last", kObj | kNull},
            {"compute_us", kObj | kNull},
            {"compute_us.p50", kNum},
            {"compute_us.p99", kNum},
            {"compute_us.max", kNum},
            {"compute_us.n", kInt},
            {"adaptation", kObj, false},
            {"adaptation.budget_s", kNum},
            {"adaptation.busy_s", kNumOrNull},
            {"adaptation.answer_with_plant", kBool, false},
            {"adaptation.turns", kInt},
            {"adaptation.turns_untold", kInt, false},
            {"adaptation.turn_running_s", kNumOrNull, false},
            {"adaptation.max_turn_s", kNum},
            {"adaptation.late", kInt},
            {"adaptation.late_answers", kInt},
            {"adaptation.deadline_missed", kInt},
            {"realtime", kObj},
            {"realtime.requested", kBool},
            {"realtime.sched_fifo", kBool},
            {"realtime.memory_locked", kBool},
            {"realtime.message", kStr},
            {"watchdog", kObj},
            {"watchdog.enabled", kBool},
            {"watchdog.interval_s", kNum},
            {"state_dir", kStr},
            {"config", kStr}});
    if (p.empty() && r["counters"].is_object())
      for (const auto& [k, v] : r["counters"].items())
        if (!v.is_number()) {
          p = "counters." + k + " is " + type_words(v) + ", expected a number";
          break;
        }
    if (p.empty() && r["last"].is_object()) p = check_record(r["last"]);
    if (!p.empty() && p.rfind("the record", 0) == 0) p = "last: " + p;
    return with(what, p);
  }
  if (method == "params") {
    if (!r.is_object()) return with(what, "the result is " + type_words(r) + ", expected an object");
    std::string p = check_fields(r, {{"strategy", kStr},
                                     {"mapping", kStr},
                                     {"R_hat", kNumOrNull},
                                     {"names", kArr, false},
                                     {"adapted", kArr},
                                     {"adapted[]", kInt},
                                     {"theta_nominal", kArr},
                                     {"theta_nominal[]", kNumOrNull},
                                     {"theta", kArr | kNull},
                                     {"theta[]", kNumOrNull},
                                     {"best", kObj | kNull},
                                     {"best.theta", kArr},
                                     {"best.theta[]", kNumOrNull},
                                     {"best.cost", kNumOrNull},
                                     {"theta_true", kArr | kNull, false},
                                     {"theta_true[]", kNumOrNull}});
    // The table reads one entry per name (9, or 10 with the eddy loop) from each θ array.
    if (p.empty()) {
      const std::size_t n = r.contains("names") ? r["names"].size() : 9;
      auto need = [&](const char* key, const json& a) {
        if (p.empty() && a.is_array() && a.size() < n)
          p = std::string(key) + " has " + std::to_string(a.size()) + " entries, expected " + std::to_string(n);
      };
      need("theta_nominal", r["theta_nominal"]);
      need("theta", r["theta"]);
      if (r["best"].is_object()) need("best.theta", r["best"]["theta"]);
      if (r.contains("theta_true")) need("theta_true", r["theta_true"]);
      if (p.empty() && n > 10) p = "names has " + std::to_string(n) + " entries, expected 9 or 10";
    }
    return with(what, p);
  }
  if (method == "history" || method == "operate") {
    if (!r.is_object()) return with(what, "the result is " + type_words(r) + ", expected an object");
    if (method == "operate" && !r.contains("operations"))
      return with(what, check_fields(r, {{"queued", kInt}}));
    std::string p = check_fields(r, {{"operations", kArr}});
    for (std::size_t i = 0; p.empty() && i < r["operations"].size(); ++i)
      if (const std::string e = check_record(r["operations"][i]); !e.empty())
        p = "operations[" + std::to_string(i) + "]: " + e;
    return with(what, p);
  }
  // The fields' rules below check inside an object; a result of another type is refused here.
  if ((method == "strategy.select" || method == "reset") && !r.is_object())
    return with(what, "the result is " + type_words(r) + ", expected an object");
  if (method == "strategy.select")
    return with(what, check_fields(r, {{"selected", kStr}, {"version", kStr}, {"options", kStr | kNull, false},
                                       {"effective", kStr, false}}));
  if (method == "reset")
    return with(what, check_fields(r, {{"alarm_was_active", kBool, false}, {"strategy_reset", kBool, false}}));
  if (method == "pause" || method == "resume" || method == "save" || method == "subscribe") {
    if (!r.is_object() && !r.is_null()) return with(what, "the result is " + type_words(r) + ", expected an object");
    return {};
  }
  return {};  // `call`: printed as it came
}

std::string check_reply(const json& reply) {
  if (!reply.is_object()) return "the reply is " + type_words(reply) + ", expected an object";
  if (reply.contains("error")) {
    const std::string p = check_fields(reply, {{"error", kObj}, {"error.name", kStr, false},
                                               {"error.message", kStr, false}, {"error.code", kInt, false}});
    return p.empty() ? p : "error reply: " + p;
  }
  if (!reply.contains("result")) return "the reply has neither result nor error";
  return {};
}

std::string check_greeting(const json& g) {
  if (!g.is_object()) return "the greeting is " + type_words(g) + ", expected an object";
  const std::string p = check_fields(g, {{"r2rd", kStr}, {"protocol", kInt, false}, {"methods", kArr, false},
                                         {"methods[]", kStr}});
  return p.empty() ? p : "greeting: " + p;
}

std::string check_event(const json& e) {
  if (!e.is_object()) return "the event is " + type_words(e) + ", expected an object";
  std::string p = check_fields(e, {{"event", kStr}, {"data", kAny}});
  if (!p.empty()) return "event: " + p;
  const std::string kind = e["event"].get<std::string>();
  const json& d = e["data"];
  if (kind == "operation") p = check_record(d);
  else if (kind == "alarm") p = check_fields(d, {{"active", kBool, false}, {"reason", kAny, false}});
  else if (kind == "model_inadequate")
    p = check_fields(d, {{"active", kBool, false}, {"ratio", kNumOrNull, false}, {"correlation", kNumOrNull, false}});
  else if (kind == "theta_inconsistent")
    p = check_fields(d, {{"active", kBool, false}, {"excess", kNumOrNull, false}, {"worst", kInt, false}});
  else if (kind == "noise_estimate")
    p = check_fields(d, {{"suspect", kBool, false}, {"sigma_estimate", kNumOrNull, false},
                         {"sigma_reference", kNumOrNull, false}});
  if (!p.empty() || (kind != "operation" && !d.is_object() && !d.is_null()))
    return kind + " event: " + (p.empty() ? "data is " + type_words(d) + ", expected an object" : p);
  return {};
}

}  // namespace r2r::ctl
