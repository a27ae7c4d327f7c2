#include "robustness_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cli_values.hpp"
#include "r2r/plant/effects.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

constexpr std::size_t kP10 = 0, kP50 = 2, kP90 = 4;

// x · scale with 3 significant digits; "n/a" for NaN, "+inf" where more than the band's share has no value.
std::string num(double x, double scale = 1.0, const char* fmt = "%.3g") {
  if (std::isnan(x)) return "n/a";
  if (std::isinf(x)) return x > 0 ? "+inf" : "-inf";
  char buf[48];
  std::snprintf(buf, sizeof buf, fmt, x * scale);
  return buf;
}
std::string pct(double x) { return num(x, 100.0) + " %"; }

std::string row(const std::vector<std::string>& cells) {
  std::string r = "|";
  for (const std::string& c : cells) r += " " + c + " |";
  return r + "\n";
}
std::string rule(std::size_t n) {
  std::string r = "|";
  for (std::size_t i = 0; i < n; ++i) r += "---|";
  return r + "\n";
}

// NaN ranks as +inf in the percentiles (§9): a comparison with +inf on one side is still decided.
bool below(double a, double b) { return !std::isnan(a) && !std::isnan(b) && a < b; }
bool at_most(double a, double b) { return !std::isnan(a) && !std::isnan(b) && a <= b; }

std::string magnitude_text(const RobustnessPlan& plan, std::size_t p, const RobustnessEffect* e) {
  const RobustnessPoint& point = plan.points[p];
  if (point.kind == RobustnessPoint::Kind::baseline)
    return e != nullptr ? format_double(e->baseline_magnitude) + " (baseline)" : std::string("baseline");
  return point.label;
}

std::string theta_shift_text(const ThetaShift& t) {
  if (t.j == 0 || !std::isfinite(t.change)) return "–";
  return "θ" + std::to_string(t.j) + " " + (t.change >= 0 ? "+" : "") + num(t.change, 100.0, "%.2g") + " %";
}

// J's median at k, against J_noise where the plant has sensor noise, and against the same strategy's at k on the
// baseline (where J_noise is 0, the baseline's J is the floor the effect raised).
std::string J_text(const SweepJob& job, const std::vector<CellResult>& results, std::size_t cell, int k) {
  const RobustnessPlan& plan = job.plan;
  const CellResult& r = results[cell];
  const double J50 = reading(r, k, "J")[kP50];
  std::string s = num(J50);
  if (r.J_noise > 0) s += " (" + num(J50 / r.J_noise, 1.0, "%.3g") + " J_noise)";
  const std::size_t base = plan.baseline_point();
  if (base < plan.points.size() && plan.cells[cell].point != base) {
    const double J0 = reading(results[cell_index(plan, base, plan.cells[cell].variant)], k, "J")[kP50];
    if (J0 > 0 && std::isfinite(J0)) s += ", " + num(J50 / J0, 1.0, "%.3g") + "× §2's";
  }
  return s;
}

// The plant of each point (the strategies' own overlays apply on top), once per section.
std::string plants_text(const std::vector<CellResult>& results, const RobustnessPlan& plan,
                        const std::vector<std::size_t>& points, const RobustnessEffect* e) {
  std::string s = "Plants: ";
  for (std::size_t i = 0; i < points.size(); ++i) {
    const std::size_t p = points[i];
    s += (i == 0 ? "" : "; ") + magnitude_text(plan, p, e) + " `" + results[cell_index(plan, p, 0)].effects_text + "`";
  }
  return s + " (each strategy's own overlay on top: the table of strategies above).\n\n";
}

// One table row per point, variant and read.
std::string cell_rows(const SweepJob& job, const std::vector<CellResult>& results, const std::vector<std::size_t>& points,
                      const RobustnessEffect* e) {
  const RobustnessPlan& plan = job.plan;
  std::string s = row({"magnitude", "strategy", "k", "v_c/v_c,30V p50", "p90", "NRMSE_z p50", "p90",
                       "t_c − t_ref p50 [ms]", "p90", "t_near err. p50 [ms]", "p90", "not closed", "failures",
                       "J p50 [A²·s]", "J_noise [A²·s]", "alarm", "θ̂ moved most"});
  s += rule(17);
  for (std::size_t p : points)
    for (std::size_t v = 0; v < plan.variants.size(); ++v) {
      const std::size_t c = cell_index(plan, p, v);
      const CellResult& r = results[c];
      for (int k : plan.cells[c].reads) {
        const Percentiles& vc = reading(r, k, "v_c_rel");
        const Percentiles& nz = reading(r, k, "nrmse_z");
        const Percentiles& tc = reading(r, k, "t_c_error");
        const Percentiles& tn = reading(r, k, "t_near_error");
        const Counts n = counts_at(r, k);
        const std::string N = std::to_string(plan.cells[c].settings.devices);
        s += row({magnitude_text(plan, p, e), plan.variants[v].label, std::to_string(k),
                  pct(vc[kP50]), pct(vc[kP90]), num(nz[kP50]), num(nz[kP90]), num(tc[kP50], 1e3), num(tc[kP90], 1e3),
                  num(tn[kP50], 1e3), num(tn[kP90], 1e3), std::to_string(n.not_closed) + "/" + N,
                  std::to_string(n.failures) + "/" + N, J_text(job, results, c, k), num(r.J_noise),
                  std::to_string(n.model_inadequate) + "/" + N, theta_shift_text(largest_theta_shift(job, results, c, k))});
      }
    }
  return s;
}

// For each comparison: where R2R-IM keeps its advantage over the magnitudes of `points` (ordered by severity).
std::string verdict_table(const SweepJob& job, const std::vector<CellResult>& results,
                          const std::vector<std::size_t>& points, const RobustnessEffect* e) {
  const RobustnessPlan& plan = job.plan;
  std::string s;
  for (const RobustnessComparison& c : plan.comparisons) {
    const RobustnessVariant& im = plan.variants[c.im];
    const RobustnessVariant& dm = plan.variants[c.dm];
    s += "\n" + im.label + " (k = " + std::to_string(im.operations) + ") against " + dm.label + " (k = " +
         std::to_string(dm.operations) + "):\n\n";
    s += row({"magnitude", "NRMSE_z p50 IM / DM", "tracks better", "t_c − t_ref p10–p90 width IM / DM [ms]",
              "as narrow", "v_c/v_c,30V p50 IM / DM", "IM soft (≤ " + pct(plan.settings.soft_landing) + ")",
              "IM keeps its advantage"});
    s += rule(8);
    std::string lost;
    for (std::size_t p : points) {
      const Verdict d = compare(job, results, c, p);
      s += row({magnitude_text(plan, p, e), num(d.im_nrmse) + " / " + num(d.dm_nrmse), d.tracking ? "yes" : "no",
                num(d.im_t_c_width, 1e3) + " / " + num(d.dm_t_c_width, 1e3), d.timing ? "yes" : "no",
                pct(d.im_v_c) + " / " + pct(d.dm_v_c), d.soft ? "yes" : "no", d.held() ? "**yes**" : "**no**"});
      if (!d.held() && lost.empty()) lost = magnitude_text(plan, p, e);
    }
    s += "\n" + (lost.empty() ? std::string("R2R-IM keeps its advantage at every magnitude swept.")
                              : "R2R-IM first loses its advantage at " + lost + " (in the order of distance from "
                                "the baseline).") + "\n";
  }
  return s;
}

}  // namespace

const Percentiles& reading(const CellResult& r, int k, const std::string& quantity) {
  static const Percentiles kMissing{NAN, NAN, NAN, NAN, NAN};
  const std::size_t q = r.table.index(quantity);
  if (q >= r.table.quantities.size() || k < 1 || k > r.table.operations) return kMissing;
  return r.table.at(k - 1, q);
}

Counts counts_at(const CellResult& r, int k) {
  if (k < 1 || k > r.table.operations) return {};
  const auto u = static_cast<std::size_t>(k - 1);
  const PercentileTable& t = r.table;
  return {t.not_closed[u],       t.failures[u],     t.fallbacks[u],     t.clipped[u],
          t.model_inadequate[u], t.false_closed[u], t.missed_closed[u], t.closed_unread[u]};
}

ThetaShift largest_theta_shift(const SweepJob& job, const std::vector<CellResult>& results, std::size_t cell, int k) {
  const RobustnessPlan& plan = job.plan;
  const std::size_t base = plan.baseline_point();
  ThetaShift best{0, NAN};
  if (base >= plan.points.size() || plan.cells[cell].point == base) return best;
  const CellResult& here = results[cell];
  const CellResult& there = results[cell_index(plan, base, plan.cells[cell].variant)];
  for (const Quantity& q : here.table.quantities) {
    if (q.theta == 0) continue;
    const double change = reading(here, k, q.name)[kP50] - reading(there, k, q.name)[kP50];
    if (std::isfinite(change) && (best.j == 0 || std::fabs(change) > std::fabs(best.change))) best = {q.theta, change};
  }
  return best;
}

Verdict compare(const SweepJob& job, const std::vector<CellResult>& results, const RobustnessComparison& c,
                std::size_t point) {
  const RobustnessPlan& plan = job.plan;
  const CellResult& im = results[cell_index(plan, point, c.im)];
  const CellResult& dm = results[cell_index(plan, point, c.dm)];
  const int Ki = plan.variants[c.im].operations, Kd = plan.variants[c.dm].operations;
  Verdict d;
  d.point = point;
  d.im_nrmse = reading(im, Ki, "nrmse_z")[kP50];
  d.dm_nrmse = reading(dm, Kd, "nrmse_z")[kP50];
  d.im_v_c = reading(im, Ki, "v_c_rel")[kP50];
  d.dm_v_c = reading(dm, Kd, "v_c_rel")[kP50];
  const Percentiles& ti = reading(im, Ki, "t_c_error");
  const Percentiles& td = reading(dm, Kd, "t_c_error");
  d.im_t_c_width = ti[kP90] - ti[kP10];
  d.dm_t_c_width = td[kP90] - td[kP10];
  d.tracking = below(d.im_nrmse, d.dm_nrmse);
  d.timing = at_most(d.im_t_c_width, d.dm_t_c_width);
  d.soft = at_most(d.im_v_c, plan.settings.soft_landing);
  return d;
}

std::vector<std::size_t> effect_points_by_severity(const RobustnessPlan& plan, const RobustnessEffect& effect) {
  std::vector<std::size_t> points = effect.points;
  std::stable_sort(points.begin(), points.end(), [&](std::size_t a, std::size_t b) {
    return std::fabs(plan.points[a].magnitude - effect.baseline_magnitude) <
           std::fabs(plan.points[b].magnitude - effect.baseline_magnitude);
  });
  if (const std::size_t base = plan.baseline_point(); base < plan.points.size()) points.insert(points.begin(), base);
  return points;
}

std::string sweep_report_markdown(const SweepJob& job, const std::vector<CellResult>& results, bool figures) {
  const RobustnessPlan& plan = job.plan;
  const RobustnessSettings& st = plan.settings;
  const Config& first = job.cells.front().config;
  std::string s;
  s += "# Robustness sweep: " + job.config_source + "\n\n";
  s += "Written by `r2r-sim robustness` (or `merge`): " + std::to_string(plan.cells.size()) + " cells, " +
       std::to_string(plan.points.size()) + " plants × " + std::to_string(plan.variants.size()) +
       " strategies, each cell an ordinary Monte Carlo of its strategy's N devices (at most " +
       std::to_string(st.devices) + "; device i = device_rho(S, i), S = " + std::to_string(st.seed) +
       ", the same devices in every cell), "
       "mapping `" + to_string(first.mapping) + "`, integrator `" + to_string(first.plant.integrator) + "`.\n\n";
  s += "Strategies (N: devices 0..N−1; K: operations per device; read at k):\n\n";
  s += row({"label", "strategy", "N", "K", "read at k", "its own config overlay"});
  s += rule(6);
  for (const RobustnessVariant& v : plan.variants) {
    std::string reads;
    for (int k : v.reads) reads += (reads.empty() ? "" : ", ") + std::to_string(k);
    std::string overlay = v.overlay_yaml;
    std::replace(overlay.begin(), overlay.end(), '\n', ' ');
    s += row({v.label, v.id, std::to_string(v.devices), std::to_string(v.operations), reads,
              overlay == "{} " ? "–" : "`" + overlay + "`"});
  }
  s += "\nEvery number is a percentile across the N devices at operation k (Hyndman–Fan type 7; a missing value, "
       "no impact or not closed, ranks as +∞). v_c/v_c,30V: v_c over the device's own constant 30 V activation on "
       "the same plant. J_noise = N_s (σ² + Δ²/12) / f_s, the noise floor of J (§11; Δ only with the ADC); a "
       "noise-free plant has J_noise = 0 and J's floor is the integrator's. \"θ̂ moved most\": the θ̂_j/θ_j,true "
       "whose median at k moved most from the baseline's (the same strategy and k on the plant of §2); under gap "
       "curvature θ_true is not defined (§11.2) and the ratio is to the device's linear-law θ. \"alarm\": devices "
       "whose model-adequacy alarm (§11, config section `adequacy`) is raised after operation k. Per-operation "
       "percentiles of every cell: `cells/<plant>/<strategy>/percentiles.csv`; these tables as CSV: `cells.csv`.\n";
  if (!plan.comparisons.empty())
    s += "\nThe verdicts: R2R-IM keeps its advantage (§10) where its median NRMSE_z is below R2R-DM's (it tracks "
         "the position reference better) and its median v_c/v_c,30V is at most " + pct(st.soft_landing) +
         " (it lands softly); the t_c − t_ref width (p90 − p10) is shown beside, each strategy at its own K.\n";

  for (const RobustnessEffect& e : plan.effects) {
    const std::vector<std::size_t> points = effect_points_by_severity(plan, e);
    s += "\n## Effect: " + e.title + "\n\n";
    s += "Magnitudes (" + e.axis + "): ";
    for (std::size_t p : e.points) s += (p == e.points.front() ? "" : ", ") + plan.points[p].label;
    s += "; the baseline sits at " + format_double(e.baseline_magnitude) + ".\n\n";
    s += plants_text(results, plan, points, &e);
    if (figures)
      s += "![" + e.title + "](figures/effect_" + e.name + ".png)\n\n";
    s += cell_rows(job, results, points, &e);
    s += verdict_table(job, results, points, &e);
  }
  for (const RobustnessBundle& b : plan.bundles) {
    std::vector<std::size_t> points{b.point};
    if (const std::size_t base = plan.baseline_point(); base < plan.points.size()) points.insert(points.begin(), base);
    s += "\n## Bundle: " + b.title + "\n\n";
    s += plants_text(results, plan, points, nullptr);
    if (figures) s += "![" + b.title + "](figures/bundle_" + b.name + ".png)\n\n";
    s += cell_rows(job, results, points, nullptr);
    s += verdict_table(job, results, {b.point}, nullptr);
  }
  if (plan.effects.empty() && plan.bundles.empty() && plan.baseline_point() < plan.points.size()) {
    s += "\n## Baseline: the plant of §2\n\n";
    s += cell_rows(job, results, {plan.baseline_point()}, nullptr);
  }

  return s;
}

nlohmann::json sweep_summary_json(const SweepJob& job, const std::vector<CellResult>& results) {
  const RobustnessPlan& plan = job.plan;
  nlohmann::json j;
  j["config"] = job.config_source;
  j["devices"] = plan.settings.devices;
  j["seed"] = plan.settings.seed;
  j["soft_landing"] = plan.settings.soft_landing;
  nlohmann::json variants = nlohmann::json::array();
  for (const RobustnessVariant& v : plan.variants)
    variants.push_back({{"label", v.label},
                        {"strategy", v.id},
                        {"devices", v.devices},
                        {"operations", v.operations},
                        {"reads", v.reads},
                        {"overlay", v.overlay_yaml}});
  j["strategies"] = variants;
  nlohmann::json effects = nlohmann::json::array();
  for (const RobustnessEffect& e : plan.effects) {
    nlohmann::json points = nlohmann::json::array();
    for (std::size_t p : e.points) points.push_back(plan.points[p].name);
    effects.push_back({{"name", e.name}, {"title", e.title}, {"axis", e.axis},
                       {"baseline_magnitude", e.baseline_magnitude}, {"points", points}});
  }
  j["effects"] = effects;
  nlohmann::json bundles = nlohmann::json::array();
  for (const RobustnessBundle& b : plan.bundles)
    bundles.push_back({{"name", b.name}, {"title", b.title}, {"point", plan.points[b.point].name}});
  j["bundles"] = bundles;
  nlohmann::json cells = nlohmann::json::array();
  for (std::size_t c = 0; c < plan.cells.size(); ++c) {
    const RobustnessCell& cell = plan.cells[c];
    const RobustnessPoint& point = plan.points[cell.point];
    const CellResult& r = results[c];
    nlohmann::json readings = nlohmann::json::array();
    for (int k : cell.reads) {
      nlohmann::json at{{"k", k}};
      for (const Quantity& q : r.table.quantities) {
        const Percentiles& p = reading(r, k, q.name);
        at[q.name] = {{"p10", number_or_null(p[0])}, {"p25", number_or_null(p[1])}, {"p50", number_or_null(p[2])},
                      {"p75", number_or_null(p[3])}, {"p90", number_or_null(p[4])}};
      }
      const Counts n = counts_at(r, k);
      at["not_closed"] = n.not_closed;
      at["failures"] = n.failures;
      at["fallbacks"] = n.fallbacks;
      at["clipped"] = n.clipped;
      at["model_inadequate"] = n.model_inadequate;
      at["closed_detector"] = {{"false_closed", n.false_closed}, {"missed_closed", n.missed_closed},
                               {"unread", n.closed_unread}};
      const double J50 = reading(r, k, "J")[kP50];
      at["J_p50_over_J_noise"] = r.J_noise > 0 ? number_or_null(J50 / r.J_noise) : nlohmann::json();
      readings.push_back(std::move(at));
    }
    nlohmann::json effects_value;
    try {
      effects_value = nlohmann::json::parse(r.effects_json);
    } catch (const nlohmann::json::exception&) {
      effects_value = r.effects_json;
    }
    cells.push_back({{"name", cell.name},
                     {"point", point.name},
                     {"group", point.group},
                     {"magnitude", point.kind == RobustnessPoint::Kind::effect ? nlohmann::json(point.magnitude)
                                                                               : nlohmann::json()},
                     {"strategy", plan.variants[cell.variant].label},
                     {"plant", r.effects_text},
                     {"effects", effects_value},
                     {"mapping", to_string(cell.config.mapping)},
                     {"integrator", to_string(cell.config.plant.integrator)},
                     {"devices", cell.settings.devices},
                     {"operations", cell.settings.operations},
                     {"seed", cell.settings.seed},
                     {"J_noise", r.J_noise},
                     {"fingerprint", hex64(job.cells[c].strategies[0].fingerprint)},
                     {"readings", readings}});
  }
  j["cells"] = cells;
  nlohmann::json comparisons = nlohmann::json::array();
  for (const RobustnessComparison& c : plan.comparisons) {
    nlohmann::json per = nlohmann::json::array();
    for (std::size_t p = 0; p < plan.points.size(); ++p) {
      const Verdict d = compare(job, results, c, p);
      per.push_back({{"point", plan.points[p].name}, {"im_nrmse_z_p50", number_or_null(d.im_nrmse)},
                     {"dm_nrmse_z_p50", number_or_null(d.dm_nrmse)}, {"im_v_c_rel_p50", number_or_null(d.im_v_c)},
                     {"dm_v_c_rel_p50", number_or_null(d.dm_v_c)}, {"im_t_c_width", number_or_null(d.im_t_c_width)},
                     {"dm_t_c_width", number_or_null(d.dm_t_c_width)}, {"tracks_better", d.tracking},
                     {"as_narrow", d.timing}, {"soft", d.soft}, {"im_keeps_advantage", d.held()}});
    }
    comparisons.push_back({{"im", plan.variants[c.im].label}, {"dm", plan.variants[c.dm].label}, {"points", per}});
  }
  j["comparisons"] = comparisons;
  return j;
}

}  // namespace r2r::sim
