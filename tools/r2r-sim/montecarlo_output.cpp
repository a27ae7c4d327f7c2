#include "montecarlo_output.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "cli_values.hpp"
#include "gnuplot.hpp"
#include "montecarlo_report.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/experiment/montecarlo_summary.hpp"
#include "staged_output.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

const char* kLevelNames[] = {"p10", "p25", "p50", "p75", "p90"};

// A percentile: NaN as an empty field, +inf as "inf", else 9 significant digits, which is all a value stored as
// float (and interpolated between two floats) carries.
std::string cell(double x) {
  if (std::isnan(x)) return {};
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

// A recorded float at its own shortest round-trip precision.
std::string float_cell(float x) {
  if (std::isnan(x)) return {};
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return ec == std::errc() ? std::string(buf, ptr) : std::string();
}

// worst.csv: z_ref and z of the worst devices at the last operation, one block of rows per criterion:
//   criterion,device,value,t,z_ref,z   (criterion nrmse_z: value NRMSE_z [1]; t_c_error: value |t_c - t_ref| [s])
std::string worst_csv(const MonteCarloJob& job, const StrategySummary& s) {
  const Timeline& tl = job.config.timeline;
  const Rho geometry = job.config.device.resolve();
  std::string text = "criterion,device,value,t,z_ref,z\n";
  for (const auto& [criterion, worst, z_last] :
       {std::tuple<const char*, WorstDevice, const std::vector<float>*>{"nrmse_z", s.worst_nrmse, &s.worst_nrmse_z_last},
        std::tuple<const char*, WorstDevice, const std::vector<float>*>{"t_c_error", s.worst_t_c, &s.worst_t_c_z_last}}) {
    const std::string head = std::string(criterion) + "," + std::to_string(worst.device) + "," +
                             (std::isnan(worst.value) ? std::string() : format_double(worst.value)) + ",";
    for (int k = 0; k < tl.samples(); ++k) {
      const auto u = static_cast<std::size_t>(k);
      text += head + format_double(tl.t(k)) + "," +
              format_double(z_reference(tl, geometry.z_min, geometry.z_max, tl.t(k))) + "," + float_cell((*z_last)[u]) +
              "\n";
    }
  }
  return text;
}

// The curves of figure (d), three words each (mc_worst.gp): label, criterion, "legend". A device that is the
// worst by both criteria is drawn once, its legend naming both.
std::string worst_curves(const std::vector<StrategySummary>& ss) {
  std::string curves;
  for (const StrategySummary& s : ss) {
    const std::string label = s.strategy->strategy.label;
    const std::string nrmse = "NRMSE_z " + format_short(s.worst_nrmse.value * 100.0) + " %";
    const std::string tc = "|t_c - t_ref| " + format_short(s.worst_t_c.value * 1e3) + " ms";
    auto add = [&](const char* criterion, const std::string& legend) {
      curves += (curves.empty() ? "" : " ") + label + " " + criterion + " \"" + legend + "\"";
    };
    if (s.worst_nrmse.device == s.worst_t_c.device) {
      add("nrmse_z", "device " + std::to_string(s.worst_nrmse.device) + ": worst by " + nrmse + " and by " + tc);
    } else {
      add("nrmse_z", "device " + std::to_string(s.worst_nrmse.device) + ": worst by " + nrmse);
      add("t_c_error", "device " + std::to_string(s.worst_t_c.device) + ": worst by " + tc);
    }
  }
  return curves;
}

// The y range of one column over every strategy, operation and level (finite values after scaling); positive
// values only on a log axis. Padded; a fallback when nothing is finite.
struct Range {
  double lo, hi;
};
Range data_range(const std::vector<StrategySummary>& ss, const std::string& column, double scale, bool log,
                 double extra = NAN) {
  double lo = INFINITY, hi = -INFINITY;
  auto take = [&](double x) {
    if (!std::isfinite(x) || (log && !(x > 0))) return;
    lo = std::min(lo, x), hi = std::max(hi, x);
  };
  for (const StrategySummary& s : ss) {
    const std::size_t q = s.table.index(column);
    if (q >= s.table.quantities.size()) continue;
    for (int k = 0; k < s.table.operations; ++k)
      for (double x : s.table.at(k, q)) take(x * scale);
  }
  take(extra);
  if (!(lo <= hi)) return log ? Range{1e-6, 1.0} : Range{-1.0, 1.0};
  if (log) return {lo / 1.5, hi * 1.5};
  const double pad = hi > lo ? 0.05 * (hi - lo) : std::max(1e-12, 0.05 * std::fabs(hi));
  return {lo - pad, hi + pad};
}

// A number for a gnuplot argument: gnuplot's string-to-number conversion rejects an exponent without a decimal
// point ("1e-05"), so one is inserted ("1.0e-05"). Same value, round-trip precision.
std::string gp_number(double x) {
  std::string s = format_double(x);
  const auto e = s.find_first_of("eE");
  if (e != std::string::npos && s.find('.') == std::string::npos) s.insert(e, ".0");
  return s;
}

std::string range_text(const Range& r) { return gp_number(r.lo) + " " + gp_number(r.hi); }

struct Plotter {
  std::filesystem::path gnuplot;
  StagedOutput* out;
  Status run(const std::string& script_name, const std::string& stem, const std::vector<std::string>& args_tail) {
    std::vector<std::filesystem::path> tried;
    const std::filesystem::path script = locate_plot_script(script_name, &tried);
    if (script.empty()) {
      std::string where;
      for (const auto& t : tried) where += "\n  " + t.string();
      return fail(ExitCode::io_error, "plot script " + script_name + " not found; looked at:" + where);
    }
    for (const char* ext : {"png", "svg"}) {
      const std::string name = stem + "." + ext;
      std::vector<std::string> args{out->reserve(name).string(), ext};
      args.insert(args.end(), args_tail.begin(), args_tail.end());
      if (Status s = run_gnuplot(gnuplot, script, args); !s.ok())
        return fail(ExitCode::io_error, "cannot write " + out->final_path(name).string() + ": " + s.message);
      if (Status s = out->seal(name); !s.ok()) return s;
    }
    return ok_status();
  }
};

Status write_figures(const MonteCarloJob& job, const std::vector<StrategySummary>& ss, const std::filesystem::path& dir,
                     bool* produced) {
  *produced = false;
  const auto gnuplot = find_on_path("gnuplot");
  if (!gnuplot) {
    std::fprintf(stderr, "r2r-sim: warning: gnuplot not found on PATH, figures skipped (install the Debian package "
                         "gnuplot-nox); the other files are written\n");
    return ok_status();
  }
  StagedOutput figures(dir / "figures");
  if (Status s = figures.open(); !s.ok()) return s;
  Plotter p{*gnuplot, &figures};
  std::string labels;
  for (const StrategySummary& s : ss) labels += (labels.empty() ? "" : " ") + s.strategy->strategy.label;
  const std::string data = dir.string();
  const std::string n = " (" + devices_text(job) + ", mapping " + to_string(job.config.mapping) + ")";
  const double mean_unc = ss.front().mean_uncontrolled_v_c;

  const Range a = data_range(ss, "v_c", 1.0, true, mean_unc);
  if (Status s = p.run("mc_bands.gp", "fig_a_v_c",
                       {data, labels, "v_c 1 1 " + range_text(a), std::isfinite(mean_unc) ? gp_number(mean_unc) : "none",
                        "v_c [m/s]", "(a) impact speed v_c" + n,
                        "uncontrolled " + format_short(job.config.pull_in.rated_voltage) + " V (mean)"});
      !s.ok())
    return s;
  const Range b = data_range(ss, "nrmse_z", 1.0, true);
  if (Status s = p.run("mc_bands.gp", "fig_b_nrmse_z",
                       {data, labels, "nrmse_z 1 1 " + range_text(b), "none", "NRMSE_z [1]",
                        "(b) position tracking NRMSE_z" + n, "none"});
      !s.ok())
    return s;
  const Range c = data_range(ss, "t_c_error", 1e3, false, 0.0);
  if (Status s = p.run("mc_bands.gp", "fig_c_t_c_error",
                       {data, labels, "t_c_error 1000 0 " + range_text(c), "0", "t_c - t_ref [ms]",
                        "(c) impact-time error t_c - t_ref" + n, "t_c = t_ref"});
      !s.ok())
    return s;
  const Rho geometry = job.config.device.resolve();
  if (Status s = p.run("mc_worst.gp", "fig_d_worst_z",
                       {data, labels, gp_number(geometry.z_min) + " " + gp_number(geometry.z_max),
                        "(d) z(t) and z_ref(t) at operation " + std::to_string(job.settings.operations) +
                            " of the worst devices" + n,
                        worst_curves(ss)});
      !s.ok())
    return s;
  // (e): one figure per strategy, fig_e_theta_<label>.
  for (const StrategySummary& x : ss) {
    const RunnerStrategy& st = *x.strategy;
    std::string js;
    for (int j : st.layout.adapted) js += (js.empty() ? "" : " ") + std::to_string(j);
    Range e{INFINITY, -INFINITY};
    for (int j : st.layout.adapted) {
      const Range r = data_range({x}, "theta" + std::to_string(j) + "_ratio", 1.0, false, 1.0);
      e.lo = std::min(e.lo, r.lo), e.hi = std::max(e.hi, r.hi);
    }
    if (Status s = p.run("mc_theta.gp", theta_figure_stem(st.strategy.label),
                         {(dir / st.strategy.label / "percentiles.csv").string(), js,
                          "(e) theta-hat_j / theta_j,true of " + st.strategy.label + n, range_text(e)});
        !s.ok())
      return s;
  }
  if (Status s = figures.commit(); !s.ok()) return s;
  *produced = true;
  return ok_status();
}

}  // namespace

std::string percentiles_csv(const PercentileTable& t) {
  std::string text = "k";
  for (const Quantity& q : t.quantities)
    for (const char* level : kLevelNames) text += "," + q.name + "_" + level;
  text += ",not_closed,failures,fallbacks,clipped\n";
  text.reserve(text.size() + static_cast<std::size_t>(t.operations) * t.quantities.size() * 5 * 14);
  for (int k = 0; k < t.operations; ++k) {
    const auto u = static_cast<std::size_t>(k);
    text += std::to_string(k + 1);
    for (std::size_t q = 0; q < t.quantities.size(); ++q)
      for (double x : t.at(k, q)) text += "," + cell(x);
    text += "," + std::to_string(t.not_closed[u]) + "," + std::to_string(t.failures[u]) + "," +
            std::to_string(t.fallbacks[u]) + "," + std::to_string(t.clipped[u]) + "\n";
  }
  return text;
}

Status write_montecarlo_outputs(const MonteCarloJob& job, const std::vector<StrategyRecords>& records,
                                const std::filesystem::path& dir, const OutputOptions& options, std::string* headline) {
  for (std::size_t s = 0; s < job.strategies.size(); ++s)
    if (records[s].count_present() != devices_in_results(job))
      return fail(ExitCode::internal, "strategy " + job.strategies[s].strategy.label + ": only " +
                                          std::to_string(records[s].count_present()) + " of " +
                                          std::to_string(devices_in_results(job)) + " devices recorded");
  ReportInput report;
  report.job = &job;
  report.strategies.resize(job.strategies.size());
  for (std::size_t s = 0; s < job.strategies.size(); ++s)
    if (std::string e = summarise(job.strategies[s], records[s], options.threads, options.memory_budget,
                                  &report.strategies[s]);
        !e.empty())
      return fail(ExitCode::bad_input, e);

  // 1. The per-strategy data, committed first: the figure scripts read them.
  for (std::size_t s = 0; s < job.strategies.size(); ++s) {
    StagedOutput out(dir / job.strategies[s].strategy.label);
    if (Status st = out.open(); !st.ok()) return st;
    if (Status st = out.write("percentiles.csv", percentiles_csv(report.strategies[s].table)); !st.ok()) return st;
    if (Status st = out.write("worst.csv", worst_csv(job, report.strategies[s])); !st.ok()) return st;
    if (Status st = out.commit(); !st.ok()) return st;
  }
  // 2. The sensitivity table (a function of the config alone).
  report.sensitivity = sensitivity_table(job.config);
  if (!report.sensitivity.error.empty())
    return fail(ExitCode::infeasible, "sensitivity table: " + report.sensitivity.error);
  // 3. Figures.
  if (options.plot)
    if (Status st = write_figures(job, report.strategies, dir, &report.figures); !st.ok()) return st;
  // 4. The words, report.md last.
  StagedOutput out(dir);
  if (Status st = out.open(); !st.ok()) return st;
  if (Status st = out.write("sensitivity.csv", sensitivity_csv(report.sensitivity)); !st.ok()) return st;
  if (Status st = out.write("sensitivity.md", sensitivity_markdown(report.sensitivity, job.config)); !st.ok()) return st;
  if (Status st = out.write("summary.json", dump(summary_json(report))); !st.ok()) return st;
  if (Status st = out.write("report.md", report_markdown(report)); !st.ok()) return st;
  if (Status st = out.commit(); !st.ok()) return st;

  if (headline != nullptr) {
    std::string h;
    for (const StrategySummary& s : report.strategies) {
      const std::size_t q = s.table.index("v_c_rel");
      const Percentiles& p = s.table.at(s.table.operations - 1, q);
      h += (h.empty() ? "" : "; ") + s.strategy->strategy.label + ": v_c/v_c,unc p50 " + format_short(100 * p[2]) +
           " %, p90 " + format_short(100 * p[4]) + " %";
    }
    *headline = h;
  }
  return ok_status();
}

}  // namespace r2r::sim
