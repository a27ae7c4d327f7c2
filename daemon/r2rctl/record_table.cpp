#include "record_table.hpp"

#include <cstdint>
#include <cstdio>

#include "safe_text.hpp"

namespace r2r::ctl {

using nlohmann::json;

namespace {

// A number of a record in printf format; "-" for null (a metric the plant cannot tell), yes/no for a flag.
std::string cell(const json& j, const char* fmt) {
  if (j.is_null()) return "-";
  if (j.is_boolean()) return j.get<bool>() ? "yes" : "no";
  if (!j.is_number()) return safe_text(j.is_string() ? j.get<std::string>() : j.dump(), 64);
  char b[48];
  std::snprintf(b, sizeof b, fmt, j.get<double>());
  return b;
}

const char* kRowFormat = "%8s  %-8s %-12s %-11s %-11s %-8s %-7s %-6s %s";

// The row with its trailing blanks (no flags) cut, and a newline.
std::string line(const char* text) {
  std::string s(text);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s + "\n";
}

}  // namespace

std::string render_history_header() {
  char b[160];
  std::snprintf(b, sizeof b, kRowFormat, "k", "kind", "J (A^2 s)", "v_c (m/s)", "NRMSE_z", "R_hat", "closed", "truth",
                "flags");
  return line(b);
}

std::string render_record_row(const json& r) {
  std::string flags;
  auto flag = [&flags](const std::string& f) { flags += (flags.empty() ? "" : " ") + f; };
  const json none;
  // Any field may be absent or of another type (a record from an older r2rd, or not from r2rd): read leniently.
  auto at = [&](const char* key) -> const json& { return r.is_object() && r.contains(key) ? r[key] : none; };
  auto yes = [&](const char* key) { return at(key).is_boolean() && at(key).get<bool>(); };
  if (yes("fallback")) flag("fallback");
  if (yes("answer_late")) flag("answer-late");  // the next operation may play the best θ̂ (late)
  if (yes("alarm")) flag("ALARM");
  if (yes("replayed")) flag("replayed");
  if (at("attempts").is_number_integer() && at("attempts").get<std::int64_t>() > 1)
    flag("attempts=" + std::to_string(at("attempts").get<std::int64_t>()));
  if (at("strategy_error").is_string() && !at("strategy_error").get<std::string>().empty()) flag("strategy-error");
  // closed: what r2rd read (the detector, or the driver's report) and acted on; truth: the simulator's own
  // knowledge of the window, only where the plant is simulated (ground_truth), else "-".
  const json& closed = r.is_object() && r.contains("closed_read") ? at("closed_read") : at("closed");
  const json& truth = yes("ground_truth") ? at("closed") : none;
  char b[260];
  std::snprintf(b, sizeof b, kRowFormat, cell(at("k"), "%.0f").c_str(), cell(at("kind"), "%g").c_str(),
                cell(at("J"), "%.4e").c_str(), cell(at("v_c"), "%.4g").c_str(), cell(at("nrmse_z"), "%.3e").c_str(),
                cell(at("R_hat"), "%.3f").c_str(), cell(closed, "%g").c_str(), cell(truth, "%g").c_str(), flags.c_str());
  return line(b);
}

}  // namespace r2r::ctl
