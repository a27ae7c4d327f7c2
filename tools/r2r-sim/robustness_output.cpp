#include "robustness_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "cli_values.hpp"
#include "gnuplot.hpp"
#include "r2r/experiment/robustness_plan.hpp"
#include "r2r/plant/effects.hpp"
#include "robustness_report.hpp"
#include "staged_output.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

// A percentile: NaN as an empty field, +inf as "inf", else 9 significant digits (what a float record carries).
std::string num(double x) {
  if (std::isnan(x)) return {};
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

// A CSV field that may hold commas or quotes.
std::string quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

const char* kind_name(RobustnessPoint::Kind k) {
  switch (k) {
    case RobustnessPoint::Kind::baseline: return "baseline";
    case RobustnessPoint::Kind::effect: return "effect";
    case RobustnessPoint::Kind::bundle: return "bundle";
  }
  return "?";
}

// Every θ index some variant adapts, ascending (the θ columns of cells.csv).
std::vector<int> theta_union(const SweepJob& job) {
  std::set<int> js;
  for (const MonteCarloJob& c : job.cells)
    for (int j : c.strategies[0].layout.adapted) js.insert(j);
  return {js.begin(), js.end()};
}

const char* const kQuantities[] = {"v_c_rel", "nrmse_z", "t_c_error", "t_near_error", "J"};

// cells.csv: one row per cell and operation read.
std::string cells_csv(const SweepJob& job, const std::vector<CellResult>& results) {
  const RobustnessPlan& plan = job.plan;
  const std::vector<int> thetas = theta_union(job);
  std::string s = "cell,point,kind,group,magnitude,variant,strategy,k,devices,plant,mapping,seed";
  for (const char* q : kQuantities)
    for (const char* level : {"p10", "p50", "p90"}) s += std::string(",") + q + "_" + level;
  s += ",J_noise,J_p50_over_J_noise,not_closed,failures,fallbacks,clipped";
  s += ",model_inadequate,false_closed,missed_closed,closed_unread";
  for (int j : thetas) s += ",theta" + std::to_string(j) + "_ratio_p50";
  s += "\n";
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const RobustnessCell& cell = plan.cells[c];
    const RobustnessPoint& point = plan.points[cell.point];
    const CellResult& r = results[c];
    for (int k : cell.reads) {
      s += cell.name + "," + point.name + "," + kind_name(point.kind) + "," + point.group + "," +
           (point.kind == RobustnessPoint::Kind::effect ? format_double(point.magnitude) : std::string()) + "," +
           plan.variants[cell.variant].label + "," + plan.variants[cell.variant].id + "," + std::to_string(k) + "," +
           std::to_string(cell.settings.devices) + "," + quoted(r.effects_text) + "," +
           to_string(cell.config.mapping) + "," + std::to_string(cell.settings.seed);
      for (const char* q : kQuantities) {
        const Percentiles& p = reading(r, k, q);
        s += "," + num(p[0]) + "," + num(p[2]) + "," + num(p[4]);
      }
      const double J50 = reading(r, k, "J")[2];
      s += "," + num(r.J_noise) + "," + (r.J_noise > 0 ? num(J50 / r.J_noise) : std::string());
      const Counts n = counts_at(r, k);
      s += "," + std::to_string(n.not_closed) + "," + std::to_string(n.failures) + "," + std::to_string(n.fallbacks) +
           "," + std::to_string(n.clipped);
      s += "," + std::to_string(n.model_inadequate) + "," + std::to_string(n.false_closed) + "," +
           std::to_string(n.missed_closed) + "," + std::to_string(n.closed_unread);
      for (int j : thetas) s += "," + num(reading(r, k, "theta" + std::to_string(j) + "_ratio")[2]);
      s += "\n";
    }
  }
  return s;
}

// The operations a variant is drawn at in an effect's figure: its reads and the effect's (each ≤ its K).
std::vector<int> series_reads(const RobustnessPlan& plan, const RobustnessEffect& e, std::size_t v) {
  std::vector<int> ks = plan.variants[v].reads;
  for (std::size_t p : e.points)
    for (int k : plan.points[p].reads)
      if (k <= plan.variants[v].operations) ks.push_back(k);
  std::sort(ks.begin(), ks.end());
  ks.erase(std::unique(ks.begin(), ks.end()), ks.end());
  return ks;
}

// The rows of one series of an effect's figure: the baseline (at the effect's baseline magnitude) and every
// point, by magnitude.
std::vector<std::pair<double, std::size_t>> effect_rows(const RobustnessPlan& plan, const RobustnessEffect& e,
                                                        std::size_t v) {
  std::vector<std::pair<double, std::size_t>> rows;
  if (const std::size_t b = plan.baseline_point(); b < plan.points.size())
    rows.emplace_back(e.baseline_magnitude, cell_index(plan, b, v));
  for (std::size_t p : e.points) rows.emplace_back(plan.points[p].magnitude, cell_index(plan, p, v));
  std::stable_sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return rows;
}

std::string effect_series_csv(const SweepJob& job, const std::vector<CellResult>& results, const RobustnessEffect& e,
                              std::size_t v, int k) {
  std::string s = "magnitude,v_c_rel_p10,v_c_rel_p50,v_c_rel_p90,nrmse_z_p10,nrmse_z_p50,nrmse_z_p90\n";
  for (const auto& [magnitude, c] : effect_rows(job.plan, e, v)) {
    s += format_double(magnitude);
    for (const char* q : {"v_c_rel", "nrmse_z"}) {
      const Percentiles& p = reading(results[c], k, q);
      s += "," + num(p[0]) + "," + num(p[2]) + "," + num(p[4]);
    }
    s += "\n";
  }
  return s;
}

std::string series_name(const RobustnessVariant& v, int k) { return v.label + " k=" + std::to_string(k); }

// The bundle figure's data: one row per variant and read, the bundle's percentiles and the baseline's beside.
std::string bundle_csv(const SweepJob& job, const std::vector<CellResult>& results, const RobustnessBundle& b) {
  const RobustnessPlan& plan = job.plan;
  const std::size_t base = plan.baseline_point();
  std::string s = "series,v_c_rel_p10,v_c_rel_p50,v_c_rel_p90,nrmse_z_p10,nrmse_z_p50,nrmse_z_p90,"
                  "base_v_c_rel_p10,base_v_c_rel_p50,base_v_c_rel_p90,base_nrmse_z_p10,base_nrmse_z_p50,"
                  "base_nrmse_z_p90\n";
  for (std::size_t v = 0; v < plan.variants.size(); ++v)
    for (int k : plan.variants[v].reads) {
      s += series_name(plan.variants[v], k);
      for (std::size_t p : {b.point, base})
        for (const char* q : {"v_c_rel", "nrmse_z"}) {
          if (p >= plan.points.size()) {
            s += ",,,";
            continue;
          }
          const Percentiles& x = reading(results[cell_index(plan, p, v)], k, q);
          s += "," + num(x[0]) + "," + num(x[2]) + "," + num(x[4]);
        }
      s += "\n";
    }
  return s;
}

struct Range {
  double lo = INFINITY, hi = -INFINITY;
  void take(double x) {
    if (std::isfinite(x) && x > 0) lo = std::min(lo, x), hi = std::max(hi, x);
  }
  // Padded for a log axis; a fallback when nothing is finite.
  std::string text() const {
    if (!(lo <= hi)) return "1.0e-6 1.0";
    return gp(lo / 1.5) + " " + gp(hi * 1.5);
  }
  // gnuplot rejects an exponent without a decimal point ("1e-05").
  static std::string gp(double x) {
    std::string s = format_double(x);
    const auto e = s.find_first_of("eE");
    if (e != std::string::npos && s.find('.') == std::string::npos) s.insert(e, ".0");
    return s;
  }
};

Status plot(const std::filesystem::path& gnuplot, StagedOutput* out, const std::string& script_name,
            const std::string& stem, const std::vector<std::string>& args_tail) {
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

// "N = 200 devices of seed 1, mapping stops".
std::string plan_caption(const SweepJob& job) {
  const RobustnessSettings& s = job.plan.settings;
  const Mapping m = job.cells.empty() ? job.config.mapping : job.cells.front().config.mapping;
  return "N = " + std::to_string(s.devices) + " devices of seed " + std::to_string(s.seed) + ", mapping " + to_string(m);
}

Status write_figures(const SweepJob& job, const std::vector<CellResult>& results, const std::filesystem::path& dir,
                     bool* produced) {
  *produced = false;
  const auto gnuplot = find_on_path("gnuplot");
  if (!gnuplot) {
    std::fprintf(stderr, "r2r-sim: warning: gnuplot not found on PATH, figures skipped (install the Debian package "
                         "gnuplot-nox); the other files are written\n");
    return ok_status();
  }
  const RobustnessPlan& plan = job.plan;
  StagedOutput figures(dir / "figures");
  if (Status s = figures.open(); !s.ok()) return s;
  std::string labels, main_k, extra_k;
  for (const RobustnessVariant& v : plan.variants) {
    labels += (labels.empty() ? "" : " ") + v.label;
    main_k += (main_k.empty() ? "" : " ") + std::to_string(v.operations);
  }
  for (const RobustnessEffect& e : plan.effects) {
    Range vc, nrmse;
    double x_lo = e.baseline_magnitude, x_hi = e.baseline_magnitude;
    std::string extras;
    for (std::size_t v = 0; v < plan.variants.size(); ++v) {
      const std::vector<int> ks = series_reads(plan, e, v);
      extras += (extras.empty() ? "" : " ") + (ks.size() > 1 ? std::to_string(ks.front()) : std::string("none"));
      for (const auto& [magnitude, c] : effect_rows(plan, e, v)) {
        x_lo = std::min(x_lo, magnitude), x_hi = std::max(x_hi, magnitude);
        for (int k : ks) {
          for (double x : reading(results[c], k, "v_c_rel")) vc.take(x);
          for (double x : reading(results[c], k, "nrmse_z")) nrmse.take(x);
        }
      }
    }
    const double pad = x_hi > x_lo ? 0.05 * (x_hi - x_lo) : std::max(1e-12, 0.05 * std::fabs(x_hi));
    const std::string title = e.title + " (" + plan_caption(job) + ")";
    if (Status s = plot(*gnuplot, &figures, "robustness_effect.gp", "effect_" + e.name,
                        {(dir / "effects" / e.name).string(), labels, main_k, extras, title, e.axis,
                         Range::gp(x_lo - pad) + " " + Range::gp(x_hi + pad) + " " + vc.text() + " " + nrmse.text()});
        !s.ok())
      return s;
  }
  for (const RobustnessBundle& b : plan.bundles) {
    Range vc, nrmse;
    std::size_t rows = 0;
    for (const RobustnessVariant& v : plan.variants) rows += v.reads.size();
    for (std::size_t v = 0; v < plan.variants.size(); ++v)
      for (int k : plan.variants[v].reads)
        for (std::size_t p : {b.point, plan.baseline_point()}) {
          if (p >= plan.points.size()) continue;
          for (double x : reading(results[cell_index(plan, p, v)], k, "v_c_rel")) vc.take(x);
          for (double x : reading(results[cell_index(plan, p, v)], k, "nrmse_z")) nrmse.take(x);
        }
    const std::string title = b.title + " against the plant of section 2 (" + plan_caption(job) + ")";
    if (Status s = plot(*gnuplot, &figures, "robustness_bundle.gp", "bundle_" + b.name,
                        {(dir / "bundles" / (b.name + ".csv")).string(), title, vc.text(), nrmse.text(), b.title,
                         plan.baseline_point() < plan.points.size() ? "1" : "0", std::to_string(rows)});
        !s.ok())
      return s;
  }
  if (Status s = figures.commit(); !s.ok()) return s;
  *produced = true;
  return ok_status();
}

}  // namespace

CellResult summarise_cell(const SweepJob& job, std::size_t cell, const StrategyRecords& records, int threads) {
  CellResult r;
  const MonteCarloJob& mc = job.cells[cell];
  r.table = percentile_table(mc.strategies[0].layout, records, threads);
  r.J_noise = noise_floor_J(mc.config);
  r.effects_text = effects_text(mc.config.plant);
  r.effects_json = effects_json(mc.config.plant);
  return r;
}

Status write_sweep_outputs(const SweepJob& job, const std::vector<CellResult>& results, const std::filesystem::path& dir,
                           const OutputOptions& options, std::string* headline) {
  const RobustnessPlan& plan = job.plan;
  if (results.size() != plan.cells.size())
    return fail(ExitCode::internal, "robustness: " + std::to_string(results.size()) + " cell results for " +
                                        std::to_string(plan.cells.size()) + " cells");
  // 1. Every cell's percentiles; the figures' data (committed before the figures: the scripts read them).
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    StagedOutput out(cell_dir(dir, plan.cells[c]));
    if (Status s = out.open(); !s.ok()) return s;
    if (Status s = out.write("percentiles.csv", percentiles_csv(results[c].table)); !s.ok()) return s;
    if (Status s = out.commit(); !s.ok()) return s;
  }
  for (const RobustnessEffect& e : plan.effects) {
    StagedOutput out(dir / "effects" / e.name);
    if (Status s = out.open(); !s.ok()) return s;
    for (std::size_t v = 0; v < plan.variants.size(); ++v)
      for (int k : series_reads(plan, e, v))
        if (Status s = out.write(plan.variants[v].label + "-k" + std::to_string(k) + ".csv",
                                 effect_series_csv(job, results, e, v, k));
            !s.ok())
          return s;
    if (Status s = out.commit(); !s.ok()) return s;
  }
  if (!plan.bundles.empty()) {
    StagedOutput out(dir / "bundles");
    if (Status s = out.open(); !s.ok()) return s;
    for (const RobustnessBundle& b : plan.bundles)
      if (Status s = out.write(b.name + ".csv", bundle_csv(job, results, b)); !s.ok()) return s;
    if (Status s = out.commit(); !s.ok()) return s;
  }
  // 2. Figures.
  bool figures = false;
  if (options.plot)
    if (Status s = write_figures(job, results, dir, &figures); !s.ok()) return s;
  // 3. The numbers and the words, report.md last.
  StagedOutput out(dir);
  if (Status s = out.open(); !s.ok()) return s;
  if (Status s = out.write("cells.csv", cells_csv(job, results)); !s.ok()) return s;
  if (Status s = out.write("summary.json", dump(sweep_summary_json(job, results))); !s.ok()) return s;
  if (Status s = out.write("report.md", sweep_report_markdown(job, results, figures)); !s.ok()) return s;
  if (Status s = out.commit(); !s.ok()) return s;

  if (headline != nullptr) {
    std::size_t held = 0, compared = 0;
    for (const RobustnessComparison& c : plan.comparisons)
      for (std::size_t p = 0; p < plan.points.size(); ++p, ++compared) held += compare(job, results, c, p).held();
    *headline = std::to_string(plan.cells.size()) + " cells (" + std::to_string(plan.points.size()) + " plants x " +
                std::to_string(plan.variants.size()) + " strategies)";
    if (compared > 0)
      *headline += "; R2R-IM keeps its advantage on " + std::to_string(held) + " of " + std::to_string(compared) +
                   " plant comparisons";
  }
  return ok_status();
}

}  // namespace r2r::sim
