#include "tables.hpp"

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "record_table.hpp"
#include "safe_text.hpp"

namespace r2r::ctl {

using nlohmann::json;

namespace {

std::string num(const json& j, const char* fmt = "%.6g") {
  if (j.is_null()) return "-";
  if (j.is_boolean()) return j.get<bool>() ? "yes" : "no";
  if (!j.is_number()) return safe_text(j.is_string() ? j.get<std::string>() : j.dump());
  char b[48];
  std::snprintf(b, sizeof b, fmt, j.get<double>());
  return b;
}

// A string of the reply on one line of the terminal: newlines as "; ", escapes and other controls as \xNN.
std::string one_line(const std::string& value) {
  std::string v;
  for (char c : value) {
    if (c == '\r') continue;
    if (c == '\n') {
      if (!v.empty() && v.back() != ' ') v += "; ";
      continue;
    }
    v += c;
  }
  return safe_text(v);
}

std::string text(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key) || j[key].is_null()) return "-";
  return j[key].is_string() ? one_line(j[key].get<std::string>()) : num(j[key]);
}

// One "  key   value" line. A multi-line value (YAML options, a driver's message) stays on its line, "; " between
// its lines, so that the table has neither blank nor unindented lines.
void row(std::ostringstream& o, const std::string& key_text, const std::string& value) {
  std::string v = one_line(value);
  const std::string key = safe_text(key_text, 64);
  while (!v.empty() && (v.back() == ' ' || v.back() == ';')) v.pop_back();
  char b[64];
  std::snprintf(b, sizeof b, "  %-24s ", key.c_str());
  o << b << (v.empty() ? "-" : v) << "\n";
}

// The noise σ behind J_noise: configured, or the estimate from the driver's pre-flux samples, its bounds and
// reference, and the noise warning.
void noise_rows(std::ostringstream& o, json& mi) {
  const auto mA = [](const json& j) { return j.is_number() ? num(json(j.get<double>() * 1e3), "%.4g") : num(j); };
  if (!mi.value("sigma_estimated", false)) {
    row(o, "noise sigma", mA(mi["sigma"]) + " mA (configured)");
    return;
  }
  row(o, "noise sigma", mA(mi["sigma"]) + " mA used, estimated " + mA(mi["sigma_estimate"]) + " mA (bounds " +
                            mA(mi["sigma_min"]) + "-" + (mi["sigma_max"].is_null() ? std::string("none")
                                                                                      : mA(mi["sigma_max"])) +
                            " mA, reference " + mA(mi["sigma_reference"]) + " mA)");
  if (mi.value("sigma_suspect", false))
    row(o, "noise estimate", "SUSPECT: " + text(mi, "sigma_reason") +
                                 " (the driver's pre-flux samples; J_noise uses the bounded value)");
}

// What this start of r2rd kept aside or found missing in its state directory (shown only when there is some).
void history_rows(std::ostringstream& o, json& h) {
  if (!h.is_object() || (h["quarantined"].empty() && h["notes"].empty())) return;
  o << "history (this start)\n";
  for (json& q : h["quarantined"])
    row(o, "QUARANTINED " + text(q, "file"), "kept as " + text(q, "kept_as") + ": " + text(q, "what") + "; " +
                                                 text(q, "intact_records") + " intact records stay in the history");
  for (json& n : h["notes"]) row(o, "note", num(n));
}

}  // namespace

std::string render_status(json s) {
  std::ostringstream o;
  o << "r2rd " << text(s, "version") << " (pid " << text(s, "pid") << ", up " << num(s["uptime_s"], "%.0f")
    << " s): " << text(s, "state") << "\n";
  if (s.contains("paused") && s["paused"].value("active", false))
    o << "  paused: stays paused across restarts of r2rd until `r2rctl resume`\n";
  json& ops = s["operations"];
  o << "operations\n";
  row(o, "durable", text(ops, "durable"));
  row(o, "this run", text(ops, "this_run") + (ops["limit"].is_null() ? "" : " of " + text(ops, "limit")));
  if (s.contains("history")) history_rows(o, s["history"]);
  json& pl = s["plant"];
  o << "plant\n";
  row(o, "kind", text(pl, "kind"));
  if (pl.contains("actuation")) row(o, "actuation", text(pl, "actuation"));
  if (pl.contains("trigger")) row(o, "trigger", text(pl, "trigger") + " at " + num(pl["rate_hz"]) + " Hz");
  if (pl.contains("device"))
    row(o, "device", text(pl["device"], "kind") + " (seed " + text(pl["device"], "seed") + ", index " +
                         text(pl["device"], "index") + ")");
  if (pl.contains("connected")) row(o, "driver", pl["connected"].get<bool>() ? "attached" : "not attached");
  row(o, "in flight", pl["in_flight"].get<std::int64_t>() == 0 ? "-" : text(pl, "in_flight"));
  row(o, "errors", text(pl, "errors"));
  if (!pl["last_error"].is_null()) row(o, "last error", text(pl["last_error"], "message"));
  json& st = s["strategy"];
  o << "strategy\n";
  row(o, "id", text(st, "id") + " " + text(st, "version") + " (mapping " + text(st, "mapping") + ")");
  if (!st["options"].get<std::string>().empty()) row(o, "options", text(st, "options"));
  if (!st["pending"].empty()) {
    std::string p;
    for (const auto& x : st["pending"]) p += (p.empty() ? "" : ", ") + x.get<std::string>();
    row(o, "pending", p + " (at the next operation boundary)");
  }
  row(o, "R_hat", num(s["R_hat"], "%.4f") + " ohm");
  if (s.contains("model_inadequate") && s["model_inadequate"].is_object()) {
    json& mi = s["model_inadequate"];
    const bool on = mi.value("active", false);
    o << "model adequacy\n";
    row(o, "J / J_noise", num(mi["ratio"], "%.3g") + " (inadequate above " + num(mi["factor"], "%.3g") + ")");
    // Above the factor yet not raised: the monitor is still warming up (it judges only after its first
    // operations, while the adaptation converges).
    const bool above = mi["ratio"].is_number() && mi["factor"].is_number() &&
                       mi["ratio"].get<double>() > mi["factor"].get<double>();
    row(o, "model_inadequate",
        on      ? "YES since operation " + text(mi, "since") + ", residual correlates with " + text(mi, "structure") +
                      " (" + num(mi["correlation"], "%.2f") + ")" +
                      (text(mi, "structure") == "theta" ? ": a change of θ̂ would lower J, not converged" : "")
        : above && mi.value("converging", false)
            ? std::string("no: not converged yet (the lowest J is still falling; judged once it stops)")
        : above ? "no: warming up (judged only after the first " +
                      (mi["warmup"].is_number() ? text(mi, "warmup") + " " : std::string()) +
                      "operations of a start or a strategy change, while the adaptation converges)"
                : std::string("no"));
    if (mi.contains("sigma")) noise_rows(o, mi);
  }
  if (s.contains("theta_inconsistent") && s["theta_inconsistent"].is_object()) {
    // The consistency verdict: a verdict of its own (docs/strategies.md "Model adequacy").
    const json& ti = s["theta_inconsistent"];
    row(o, "theta_inconsistent",
        ti.value("active", false)
            ? "YES since operation " + text(ti, "since") + ": theta" + text(ti, "worst") + " " +
                  num(ti["excess"], "%.2f") +
                  "x beyond the held-open model's allowance: a J at the floor does not mean a tracking armature"
        : !ti.value("converged", false) ? std::string("no: not converged yet (judged once J stops falling)")
        : !ti.value("compared", false)  ? std::string("no: the held-open model is not trusted, nothing compared")
                                        : "no (largest " + num(ti["excess"], "%.2f") + " of its allowance)");
  }
  if (s.contains("reading") && s["reading"].is_object()) {
    // The model the armature is read through: identified where it is held open, never the strategy's θ̂.
    const json& rd = s["reading"];
    const double mA = 1e3;
    auto milli = [&](const char* k) {
      return rd.contains(k) && rd[k].is_number() ? num(json(rd[k].get<double>() * mA), "%.3g") + " mA" : std::string("-");
    };
    row(o, "armature reading",
        !rd.value("known", false) ? std::string("not known yet (no operation identified its model)")
        : rd.value("trusted", false)
            ? "identified (held-open fit residual " + milli("residual") + ", noise " + milli("noise") + ")"
            : "not known: the held-open fit does not explain the current (residual " + milli("residual") +
                  ", noise " + milli("noise") + ")");
  }
  if (s.contains("chain") && s["chain"].is_object()) {
    // The sensor and driver stages in the model (model.chain, or the driver's hello where the config is silent).
    const json& ch = s["chain"];
    const std::string sources = ch.value("sources", std::string());
    row(o, "measurement chain", ch.value("in_use", std::string("none")) + (sources.empty() ? "" : " [" + sources + "]"));
    if (ch.contains("identified") && ch["identified"].is_object()) {
      const json& id = ch["identified"];
      const bool known = id.contains("sensor_offset") && id["sensor_offset"].is_number() &&
                         id.contains("sensor_offset_uncertainty") && id["sensor_offset_uncertainty"].is_number();
      row(o, "sensor offset (identified)",
          known ? num(json(id["sensor_offset"].get<double>() * 1e3), "%.3g") + " +- " +
                      num(json(id["sensor_offset_uncertainty"].get<double>() * 1e3), "%.2g") + " mA (" +
                      text(id, "samples") + " samples at zero current)"
                : std::string("not known yet"));
    }
    if (ch.contains("contradiction") && ch["contradiction"].is_string())
      row(o, "chain contradicted", ch["contradiction"].get<std::string>());
  }
  json& al = s["alarm"];
  o << "alarm\n";
  row(o, "active", al["active"].get<bool>() ? "YES: " + text(al, "reason") : "no");
  row(o, "not closed in a row", text(al, "consecutive_failures") + " (alarm at " + text(al, "max_consecutive_failures") + ")");
  o << "counters\n";
  for (const auto& [k, v] : s["counters"].items()) row(o, k, num(v));
  if (!s["last"].is_null()) {
    json& l = s["last"];
    o << "last operation\n";
    row(o, "k", text(l, "k") + " (" + text(l, "kind") + ")");
    row(o, "J", num(l["J"], "%.4e") + " A^2 s");
    row(o, "v_c", num(l["v_c"], "%.4g") + " m/s");
    row(o, "NRMSE_z", num(l["nrmse_z"], "%.4e"));
  }
  if (!s["compute_us"].is_null()) {
    json& c = s["compute_us"];
    o << "capture -> next profile\n";
    row(o, "p50 / p99 / max", num(c["p50"], "%.0f") + " / " + num(c["p99"], "%.0f") + " / " + num(c["max"], "%.0f") +
                                  " us over " + text(c, "n"));
  }
  if (s.contains("adaptation")) {
    json& a = s["adaptation"];
    o << "adaptation\n";
    row(o, "budget", num(a["budget_s"].get<double>() * 1e3, "%.3f") + " ms after each capture");
    // The running turn's age: over the budget it is a late (perhaps hung) strategy, and said so.
    const json& running = a.contains("turn_running_s") ? a["turn_running_s"] : a["busy_s"];
    const bool over = running.is_number() && running.get<double>() > a["budget_s"].get<double>();
    row(o, "strategy", running.is_null() ? std::string(a.value("answer_with_plant", false)
                                                           ? "answered; its θ̂ plays the next operation"
                                                           : "idle")
                       : over ? "TURN RUNNING FOR " + num(running, "%.3f") +
                                    " s, past the budget (the operations play the best θ̂ until it answers)"
                              : "busy for " + num(running, "%.3f") + " s");
    row(o, "late operations", text(a, "late") + " (played the best θ̂: the answer was not ready in time)");
    row(o, "late answers", text(a, "late_answers") + " (turns past the budget, played later)");
    row(o, "missed deadlines", text(a, "deadline_missed") + " (no profile within the budget)");
    row(o, "longest turn", num(a["max_turn_s"].get<double>() * 1e3, "%.3f") + " ms (the running one included) of " +
                               text(a, "turns") + " that told an operation this run" +
                               (a.contains("turns_untold") ? ", " + text(a, "turns_untold") + " that only asked" : ""));
  }
  json& rt = s["realtime"];
  o << "real time\n";
  row(o, "requested", rt["requested"].get<bool>() ? "yes" : "no");
  if (rt["requested"].get<bool>())
    row(o, "granted", rt["sched_fifo"].get<bool>() && rt["memory_locked"].get<bool>() ? "yes" : "NO: " + text(rt, "message"));
  json& wd = s["watchdog"];
  row(o, "watchdog", wd["enabled"].get<bool>() ? "every " + num(wd["interval_s"]) + " s" : "off");
  o << "state dir " << text(s, "state_dir") << ", config " << text(s, "config") << "\n";
  return o.str();
}

std::string render_params(json p) {
  std::ostringstream o;
  o << "strategy " << text(p, "strategy") << ", mapping " << text(p, "mapping") << ", R_hat " << num(p["R_hat"], "%.4f")
    << " ohm\n";
  // The simulator knows the device: then θ̂/θ (the convergence of §9's figure e) is shown too.
  const bool truth = p.contains("theta_true") && !p["theta_true"].is_null();
  char b[200];
  std::snprintf(b, sizeof b, "  %-8s %-8s %14s %14s %10s %14s %10s", "theta", "adapted", "theta_hat", "theta_nom",
                "hat/nom", "best", "best/nom");
  o << b << (truth ? "     theta_true   hat/true\n" : "\n");
  std::vector<int> adapted = p["adapted"].get<std::vector<int>>();
  const int count = p.contains("names") && p["names"].is_array() ? static_cast<int>(p["names"].size()) : 9;
  for (int j = 1; j <= count; ++j) {
    const auto k = static_cast<std::size_t>(j - 1);
    // θ10 (the extended model's eddy loop) only where it is part of the model.
    if (j == 10 && std::find(adapted.begin(), adapted.end(), j) == adapted.end() && p["theta_nominal"][k] == 0.0) continue;
    const double nom = p["theta_nominal"][k].is_number() ? p["theta_nominal"][k].get<double>() : 0.0;
    const json th = p["theta"].is_null() ? json(nullptr) : p["theta"][k];
    const json best = p["best"].is_null() ? json(nullptr) : p["best"]["theta"][k];
    auto ratio = [](const json& v, double d) {
      return v.is_number() && d != 0.0 ? num(v.get<double>() / d, "%.5f") : std::string("-");
    };
    const bool is_adapted = std::find(adapted.begin(), adapted.end(), j) != adapted.end();
    std::snprintf(b, sizeof b, "  %-8s %-8s %14s %14s %10s %14s %10s", ("theta" + std::to_string(j)).c_str(),
                  is_adapted ? "yes" : (j == 7 ? "R_hat" : "no"), num(th).c_str(), num(nom).c_str(),
                  ratio(th, nom).c_str(), num(best).c_str(), ratio(best, nom).c_str());
    o << b;
    if (truth) {
      const json t = p["theta_true"][k];
      std::snprintf(b, sizeof b, " %14s %10s", num(t).c_str(), ratio(th, t.is_number() ? t.get<double>() : 0.0).c_str());
      o << b;
    }
    o << "\n";
  }
  if (!p["best"].is_null()) o << "best cost " << num(p["best"]["cost"], "%.4e") << "\n";
  return o.str();
}

std::string render_history(json h) {
  std::string out = render_history_header();
  for (const auto& r : h["operations"]) out += render_record_row(r);
  return out;
}

std::string render_event(json e) {
  const std::string kind = e.value("event", std::string("?"));
  json& d = e["data"];
  if (kind == "operation") return render_record_row(d);
  if (kind == "plant") return "plant " + text(d, "kind") + ": " + text(d, "message") + "\n";
  if (kind == "alarm") return std::string("ALARM ") + (d.value("active", false) ? "raised: " : "cleared: ") + text(d, "reason") + "\n";
  if (kind == "model_inadequate")
    return d.value("active", false) ? "MODEL INADEQUATE at operation " + text(d, "operation") + ": J/J_noise = " +
                                          num(d["ratio"], "%.3g") + ", residual correlates with " + text(d, "structure") +
                                          " (" + num(d["correlation"], "%.2f") + ")\n"
                                    : "model adequate again at operation " + text(d, "operation") + "\n";
  if (kind == "theta_inconsistent")
    return d.value("active", false) ? "THETA INCONSISTENT at operation " + text(d, "operation") + ": theta" +
                                          text(d, "worst") + " " + num(d["excess"], "%.2f") +
                                          "x beyond what the held-open segments identify\n"
                                    : "theta consistent again at operation " + text(d, "operation") + "\n";
  if (kind == "noise_estimate")
    return d.value("suspect", false) ? "NOISE ESTIMATE SUSPECT at operation " + text(d, "operation") + ": " +
                                           text(d, "reason") + ", sigma " + num(d["sigma_estimate"], "%.3g") +
                                           " A (reference " + num(d["sigma_reference"], "%.3g") + " A)\n"
                                     : "noise estimate plausible again at operation " + text(d, "operation") + "\n";
  if (kind == "dropped") return "(" + text(d, "count") + " events dropped: this client was too slow)\n";
  return safe_text(kind, 64) + ": " + safe_text(d.dump()) + "\n";
}

std::string render_reply(const std::string& method, json r) {
  std::ostringstream o;
  if (method == "pause") {
    o << "paused: the best theta so far is served and nothing is told (the simulator stops operating)\n";
  } else if (method == "resume") {
    o << "resumed: adapting again\n";
  } else if (method == "save") {
    o << "saved " << text(r, "saved") << " (" << text(r, "operations") << " operations)\n";
  } else if (method == "strategy.select") {
    o << "strategy " << text(r, "selected") << " " << text(r, "version");
    if (r.contains("options") && r["options"].is_string() && !r["options"].get<std::string>().empty()) {
      // Options given as key=value pairs travel as a JSON object: shown as YAML's "key: value".
      const std::string text = r["options"].get<std::string>();
      const json parsed = json::parse(text, nullptr, false);
      std::string shown;
      if (parsed.is_object()) {
        for (const auto& [k, v] : parsed.items())
          shown += (shown.empty() ? "" : ", ") + k + ": " + (v.is_string() ? v.get<std::string>() : v.dump());
      } else {
        shown = text;
      }
      o << " (options " << one_line(shown) << ")";
    }
    o << " selected: it runs from the " << text(r, "effective") << ", with a fresh state\n";
  } else if (method == "reset") {
    o << "alarm cleared" << (r.value("alarm_was_active", false) ? " (it was active)" : " (it was not active)");
    if (r.value("strategy_reset", false)) o << "; the strategy restarts from theta_nom at the next operation boundary";
    o << "\n";
  } else if (method == "operate" && r.contains("queued")) {
    o << text(r, "queued") << " operations queued\n";
  } else if (r.is_object()) {
    // Any other reply: one key per line (the whole reply with --json).
    for (const auto& [k, v] : r.items()) row(o, k, v.is_string() ? v.get<std::string>() : v.dump());
  } else {
    o << safe_text(r.dump()) << "\n";
  }
  return o.str();
}

std::string render_instances(const std::vector<json>& instances, const std::string& runtime_dir) {
  if (instances.empty())
    return "no r2rd running (no control socket answering in " + safe_text(runtime_dir) + " or " +
           safe_text(runtime_dir) + "/*/)\n";
  std::ostringstream o;
  char b[600];
  const char* format = "%-16s %8s %-10s %-5s %-11s %6s %6s %-14s %10s  %s\n";
  std::snprintf(b, sizeof b, format, "instance", "pid", "state", "alarm", "J (A^2 s)", "late", "errors", "strategy",
                "operations", "socket");
  o << b;
  for (const json& i : instances) {
    const json J = i.contains("J") ? i["J"] : json();
    std::snprintf(b, sizeof b, format, safe_text(text(i, "instance"), 16).c_str(), text(i, "pid").c_str(),
                  safe_text(text(i, "state"), 10).c_str(),
                  !i.contains("alarm") || i["alarm"].is_null() ? "-" : i["alarm"].get<bool>() ? "YES" : "no",
                  num(J, "%.3e").c_str(), text(i, "late").c_str(), text(i, "errors").c_str(),
                  safe_text(text(i, "strategy"), 14).c_str(), text(i, "operations").c_str(), text(i, "socket").c_str());
    o << b;
  }
  return o.str();
}

}  // namespace r2r::ctl
