#include "record_table.hpp"

#include <cstdio>

namespace r2r::ctl {

using nlohmann::json;

namespace {

// A number of a record in printf format; "-" for null (a metric the plant cannot tell), yes/no for a flag.
std::string cell(const json& j, const char* fmt) {
  if (j.is_null()) return "-";
  if (j.is_boolean()) return j.get<bool>() ? "yes" : "no";
  if (!j.is_number()) return j.is_string() ? j.get<std::string>() : j.dump();
  char b[48];
  std::snprintf(b, sizeof b, fmt, j.get<double>());
  return b;
}

const char* kRowFormat = "%8s  %-8s %-12s %-11s %-11s %-8s %-7s %s";

// The row with its trailing blanks (no flags) cut, and a newline.
std::string line(const char* text) {
  std::string s(text);
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s + "\n";
}

}  // namespace

std::string render_history_header() {
  char b[160];
  std::snprintf(b, sizeof b, kRowFormat, "k", "kind", "J (A^2 s)", "v_c (m/s)", "NRMSE_z", "R_hat", "closed", "flags");
  return line(b);
}

std::string render_record_row(const json& r) {
  std::string flags;
  auto flag = [&flags](const std::string& f) { flags += (flags.empty() ? "" : " ") + f; };
  if (r.value("fallback", false)) flag("fallback");
  if (r.value("answer_late", false)) flag("answer-late");  // the next operation may play the best θ̂ (late)
  if (r.value("alarm", false)) flag("ALARM");
  if (r.value("replayed", false)) flag("replayed");
  if (r.value("attempts", 1) > 1) flag("attempts=" + std::to_string(r.value("attempts", 1)));
  if (!r.value("strategy_error", std::string()).empty()) flag("strategy-error");
  const json none;
  auto at = [&](const char* key) -> const json& { return r.contains(key) ? r[key] : none; };
  char b[240];
  std::snprintf(b, sizeof b, kRowFormat, cell(at("k"), "%.0f").c_str(), cell(at("kind"), "%g").c_str(),
                cell(at("J"), "%.4e").c_str(), cell(at("v_c"), "%.4g").c_str(), cell(at("nrmse_z"), "%.3e").c_str(),
                cell(at("R_hat"), "%.3f").c_str(), cell(at("closed"), "%g").c_str(), flags.c_str());
  return line(b);
}

}  // namespace r2r::ctl
