#include "montecarlo_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "cli_values.hpp"
#include "montecarlo_output.hpp"
#include "r2r/plant/effects.hpp"
#include "summary_json.hpp"

namespace r2r::sim {

namespace {

constexpr std::size_t kP10 = 0, kP25 = 1, kP50 = 2, kP75 = 3, kP90 = 4;

// What each θ_j is (case study §3), for the tables.
const char* theta_meaning(int j) {
  switch (j) {
    case 1: return "k_s/m";
    case 2: return "c/m";
    case 3: return "-k_s (k_g z_s + R_g0)/m";
    case 4: return "k_g^2/m";
    case 5: return "R_c0";
    case 6: return "lambda_sat";
    case 7: return "R";
    case 8: return "x1_open = R_g0 + k_g z_max";
    case 9: return "x1_closed = R_g0 + k_g z_min";
    case 10: return "1/R_e (eddy loop; on a plant without one: 1 + theta10/theta10_scale)";
    default: return "?";
  }
}

// x · scale with 3 significant digits, "∞" for +inf (more than the band's share of devices without a value).
std::string num(double x, double scale = 1.0, const char* fmt = "%.3g") {
  if (std::isnan(x)) return "n/a";
  if (std::isinf(x)) return x > 0 ? "+inf" : "-inf";
  char buf[48];
  std::snprintf(buf, sizeof buf, fmt, x * scale);
  return buf;
}

std::string count_of(std::int64_t n, std::uint64_t of) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%lld / %llu", static_cast<long long>(n), static_cast<unsigned long long>(of));
  return buf;
}

const Percentiles& at_K(const StrategySummary& s, const std::string& quantity) {
  static const Percentiles kMissing{NAN, NAN, NAN, NAN, NAN};
  const std::size_t q = s.table.index(quantity);
  return q < s.table.quantities.size() ? s.table.at(s.table.operations - 1, q) : kMissing;
}

std::string converged_list(const StrategySummary& s) {
  std::string list;
  for (const Quantity& q : s.table.quantities) {
    if (q.theta == 0) continue;
    if (converged(at_K(s, q.name))) list += (list.empty() ? "" : ", ") + std::string("θ") + std::to_string(q.theta);
  }
  return list.empty() ? "none" : list;
}

// One row "| what | a | b | ... |".
std::string row(const std::string& what, const std::vector<std::string>& cells) {
  std::string r = "| " + what + " |";
  for (const std::string& c : cells) r += " " + c + " |";
  return r + "\n";
}

}  // namespace

std::string summarise(const RunnerStrategy& strategy, const StrategyRecords& records, int threads,
                      std::size_t memory_budget, StrategySummary* out) {
  RecordSummary r;
  if (std::string e = summarise_records(strategy.layout, records, threads, memory_budget, &r); !e.empty())
    return "strategy " + strategy.strategy.label + ": " + e;
  StrategySummary s;
  s.strategy = &strategy;
  s.table = std::move(r.table);
  s.worst_nrmse = r.worst_nrmse;
  s.worst_t_c = r.worst_t_c;
  s.worst_nrmse_z_last = std::move(r.worst_nrmse_z_last);
  s.worst_t_c_z_last = std::move(r.worst_t_c_z_last);
  s.mean_uncontrolled_v_c = r.mean_uncontrolled_v_c;
  for (int k = 0; k < s.table.operations; ++k) {
    const auto u = static_cast<std::size_t>(k);
    s.total_failures += s.table.failures[u];
    s.total_fallbacks += s.table.fallbacks[u];
    s.total_not_closed += s.table.not_closed[u];
    s.total_clipped += s.table.clipped[u];
    s.total_false_closed += s.table.false_closed[u];
    s.total_missed_closed += s.table.missed_closed[u];
    s.total_closed_unread += s.table.closed_unread[u];
  }
  *out = std::move(s);
  return {};
}

std::string sensitivity_csv(const SensitivityTable& t) {
  std::string s = "j,theta,meaning,S_y2,S_y1,S_y1_step_1e-3,S_y1_step_1e-5,S_y1_step_change,S_y1_free,"
                  "S_y1_free_step_1e-3,S_y1_free_step_1e-5,S_y1_free_step_change,free_flight_end,raw_S_y2,raw_S_y1,"
                  "raw_S_y1_free\n";
  for (const SensitivityRow& r : t.rows) {
    s += std::to_string(r.j) + "," + format_double(r.theta) + "," + theta_meaning(r.j) + "," + format_double(r.y2) +
         "," + format_double(r.y1);
    for (double c : r.y1_check) s += "," + format_double(c);
    s += "," + format_double(r.y1_step_change) + "," + format_double(r.y1_free);
    for (double c : r.y1_free_check) s += "," + format_double(c);
    s += "," + format_double(r.y1_free_step_change) + "," + format_double(r.free_flight_end) + "," +
         format_double(r.raw_y2) + "," + format_double(r.raw_y1) + "," + format_double(r.raw_y1_free) + "\n";
  }
  return s;
}

std::string sensitivity_markdown(const SensitivityTable& t, const Config& config) {
  std::string s;
  s += "Sensitivity at θ̂ = θ = θ_nom (mapping `" + std::string(to_string(config.mapping)) +
       "`): S_j^Y = θ_j² Σ_k (∂Y_k/∂θ̂_j)² / f_s, normalised by the largest. Y = ŷ2: analytic "
       "(FlatController::sensitivity). Y = y1 = R_g0 + k_g z of the nominal device played with u_ff(θ̂): central "
       "differences with relative step " + num(t.step) + " (in brackets: steps 1e-3 and 1e-5), over the whole window "
       "and over the free flight (the samples before the earliest first contact of any of the runs).\n\n";
  s += "| j | θ_j | θ_nom,j | S^ŷ2 | S^y1 window [1e-3, 1e-5] | S^y1 free flight [1e-3, 1e-5] | free flight until [ms] |\n"
       "|---|---|---|---|---|---|---|\n";
  auto bracket = [](const std::vector<double>& v) {
    std::string b = " [";
    for (std::size_t k = 0; k < v.size(); ++k) b += (k ? ", " : "") + num(v[k]);
    return b + "]";
  };
  for (const SensitivityRow& r : t.rows) {
    s += "| " + std::to_string(r.j) + " | " + theta_meaning(r.j) + " | " + num(r.theta, 1.0, "%.5g") + " | " +
         num(r.y2) + " | " + num(r.y1) + bracket(r.y1_check) + " | " + num(r.y1_free) + bracket(r.y1_free_check) +
         " | " + num(r.free_flight_end, 1e3, "%.3f") + " |\n";
  }
  s += "\nStep check (rows with S ≥ 1e-3): over the whole window the normalised S^y1 change by up to " +
       num(100.0 * t.max_step_change, 1.0, "%.2g") + " % between the steps, over the free flight by up to " +
       num(100.0 * t.max_free_step_change, 1.0, "%.2g") +
       " %. At θ_nom the armature grazes the stop: z(θ̂) is not differentiable at the touch-down, so the "
       "whole-window value depends on the step; the free-flight value is the derivative.\n";
  return s;
}

std::string report_markdown(const ReportInput& in) {
  const MonteCarloJob& job = *in.job;
  const MonteCarloSettings& st = job.settings;
  const int K = st.operations;
  std::string s;
  s += "# Monte Carlo of the soft-landing relay: " + job.config_source + "\n\n";
  s += "Written by `r2r-sim montecarlo` (or `merge`): " +
       (job.device_index.empty() ? "N = " + std::to_string(st.devices) + " devices"
                                 : devices_text(job) + " (`--device-index`)") +
       " (device i = device_rho(S, i), S = " + std::to_string(st.seed) + "), K = " + std::to_string(K) +
       " operations each, mapping `" + to_string(job.config.mapping) + "`, integrator `" +
       to_string(job.config.plant.integrator) + "`";
  if (job.config.plant.sensor.current_sigma > 0 || job.config.plant.sensor.adc)
    s += ", current sensor: σ = " + num(job.config.plant.sensor.current_sigma * 1e3) + " mA" +
         (job.config.plant.sensor.adc ? ", " + std::to_string(job.config.plant.sensor.adc_bits) + "-bit ADC over ±" +
                                            num(job.config.plant.sensor.adc_range) + " A"
                                      : std::string());
  s += ". Plant effects (§11): `" + effects_text(job.config.plant) + "`";
  if (job.config.actuation == Actuation::flux)  // said only then: the reports of voltage actuation stay as they were
    s += ". Actuation: `flux` (the driver's flux loop: K_p = " + num(job.config.plant.flux_loop.kp) + " 1/s, K_i = " +
         num(job.config.plant.flux_loop.ki) + " 1/s²)";
  s += ". Every strategy sees the same devices and noise streams (paired comparison). Percentiles across devices "
       "are Hyndman–Fan type 7 with NaN (no impact, not closed) ranked as +∞; `+inf` in a cell means more than "
       "that share of the devices had no value.\n\n";

  std::vector<std::string> labels;
  for (const StrategySummary& x : in.strategies) labels.push_back("`" + x.strategy->strategy.label + "`");
  std::string sep = "|---|";
  for (std::size_t k = 0; k < labels.size(); ++k) sep += "---|";

  const double mean_unc = in.strategies.empty() ? NAN : in.strategies.front().mean_uncontrolled_v_c;
  s += "## Key numbers at operation K = " + std::to_string(K) + "\n\n";
  s += "Uncontrolled activation (" + num(job.config.pull_in.rated_voltage) +
       " V from t = 0, each device once): mean v_c = " + num(mean_unc) + " m/s.\n\n";
  s += row("", labels) + sep + "\n";
  auto cells = [&](auto f) {
    std::vector<std::string> c;
    for (const StrategySummary& x : in.strategies) c.push_back(f(x));
    return c;
  };
  s += row("strategy (plugin id, options)", cells([](const StrategySummary& x) {
             std::string o = x.strategy->strategy.spec.options_yaml;
             while (!o.empty() && (o.back() == '\n' || o.back() == ' ')) o.pop_back();
             for (char& ch : o)
               if (ch == '\n') ch = ' ';
             return "`" + x.strategy->strategy.spec.id + "`" + (o.empty() || o == "{}" ? "" : " (" + o + ")");
           }));
  s += row("v_c / v_c,uncontrolled: p50, p90", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "v_c_rel");
             return num(p[kP50], 100.0) + " %, " + num(p[kP90], 100.0) + " %";
           }));
  s += row("v_c: p50, p90 [mm/s]", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "v_c");
             return num(p[kP50], 1e3) + ", " + num(p[kP90], 1e3);
           }));
  s += row("t_c − t_ref: p10 … p90 [ms] (width)", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "t_c_error");
             return num(p[kP10], 1e3) + " … " + num(p[kP90], 1e3) + " (" + num(p[kP90] - p[kP10], 1e3) + ")";
           }));
  s += row("t_near − t_near,ref: p10 … p90 [µs] (width)", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "t_near_error");
             return num(p[kP10], 1e6) + " … " + num(p[kP90], 1e6) + " (" + num(p[kP90] - p[kP10], 1e6) + ")";
           }));
  s += row("NRMSE_z: p10, p25, p50, p75, p90 [%]", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "nrmse_z");
             return num(p[kP10], 100.0) + ", " + num(p[kP25], 100.0) + ", " + num(p[kP50], 100.0) + ", " +
                    num(p[kP75], 100.0) + ", " + num(p[kP90], 100.0);
           }));
  s += row("J_IM: p50, p90 [A²·s]", cells([](const StrategySummary& x) {
             const Percentiles& p = at_K(x, "J");
             return num(p[kP50]) + ", " + num(p[kP90]);
           }));
  s += row("θ̂_j converged (§9: median within 1 % of 1, p10–p90 width < 2 %)",
           cells([](const StrategySummary& x) { return converged_list(x); }));
  s += row("not closed in window at K (all operations)", cells([&](const StrategySummary& x) {
             return count_of(x.table.not_closed.back(), devices_in_results(job)) + " (" + std::to_string(x.total_not_closed) + ")";
           }));
  s += row("failures at K (all operations)", cells([&](const StrategySummary& x) {
             return count_of(x.table.failures.back(), devices_in_results(job)) + " (" + std::to_string(x.total_failures) + ")";
           }));
  s += row("fallbacks at K (all operations)", cells([&](const StrategySummary& x) {
             return count_of(x.table.fallbacks.back(), devices_in_results(job)) + " (" + std::to_string(x.total_fallbacks) + ")";
           }));
  s += row("clipped profiles at K (all operations)", cells([&](const StrategySummary& x) {
             return count_of(x.table.clipped.back(), devices_in_results(job)) + " (" + std::to_string(x.total_clipped) + ")";
           }));
  s += row("closed detector, all operations: false closed, missed closed, no verdict", cells([](const StrategySummary& x) {
             return std::to_string(x.total_false_closed) + ", " + std::to_string(x.total_missed_closed) + ", " +
                    std::to_string(x.total_closed_unread);
           }));
  s += row("worst NRMSE_z at K (device)", cells([](const StrategySummary& x) {
             return num(x.worst_nrmse.value, 100.0) + " % (" + std::to_string(x.worst_nrmse.device) + ")";
           }));
  s += row("worst |t_c − t_ref| at K (device)", cells([](const StrategySummary& x) {
             return num(x.worst_t_c.value, 1e3) + " ms (" + std::to_string(x.worst_t_c.device) + ")";
           }));

  s += "\n## θ̂_j / θ_j,true at operation K\n\np50 and p10–p90 width; **converged** by the rule of §9.\n\n";
  s += row("j", labels) + sep + "\n";
  const std::vector<int> adapted = in.strategies.empty() ? std::vector<int>{} : in.strategies.front().strategy->layout.adapted;
  for (int j : adapted) {
    const std::string name = "theta" + std::to_string(j) + "_ratio";
    s += row("θ" + std::to_string(j) + " = " + theta_meaning(j), cells([&](const StrategySummary& x) {
               const Percentiles& p = at_K(x, name);
               const std::string text = num(p[kP50], 1.0, "%.4f") + ", width " + num(p[kP90] - p[kP10], 100.0, "%.2g") + " %";
               return converged(p) ? "**" + text + "**" : text;
             }));
  }

  s += "\n## Sensitivity\n\n" + sensitivity_markdown(in.sensitivity, job.config) + "\n";

  s += "## Figures\n\nMedian line, p25–p75 band and p10–p90 band (lighter) across devices, per operation (an SVG "
       "of each figure is written next to its PNG). The operation recorded at k is the one performed at k: "
       "Nelder–Mead's ask of that operation, or the fallback, not the best point so far.\n\n";
  if (!in.figures) {
    s += "(Not produced: gnuplot was not found on PATH, or plotting was disabled. The data are in "
         "`<label>/percentiles.csv` and `<label>/worst.csv`.)\n\n";
  } else {
    s += "(a) v_c against the operation, with the mean uncontrolled v_c (dashed):\n\n![(a) v_c](figures/fig_a_v_c.png)\n\n";
    s += "(b) NRMSE_z:\n\n![(b) NRMSE_z](figures/fig_b_nrmse_z.png)\n\n";
    s += "(c) t_c − t_ref:\n\n![(c) t_c - t_ref](figures/fig_c_t_c_error.png)\n\n";
    s += "(d) z(t) against z_ref(t) at the last operation of each strategy's worst devices (by NRMSE_z and by "
         "|t_c − t_ref|):\n\n![(d) worst devices](figures/fig_d_worst_z.png)\n\n";
    for (const StrategySummary& x : in.strategies) {
      const std::string& label = x.strategy->strategy.label;
      s += "(e) θ̂_j/θ_j,true of `" + label + "` (dashed: 1):\n\n![(e) theta ratios, " + label + "](figures/" +
           theta_figure_stem(label) + ".png)\n\n";
    }
  }
  s += "## Files\n\n- `<label>/percentiles.csv`: per operation k, `<q>_p10` … `<q>_p90` of q = v_c [m/s], v_c_rel [1], "
       "t_c_error [s], t_near_error [s], nrmse_z [1], J [A²·s] (J_IM of the operation performed, for every strategy), "
       "theta<j>_ratio [1]; then not_closed, failures, fallbacks, clipped (device counts).\n"
       "- `<label>/worst.csv`: z(t) of the worst devices at the last operation, one block of rows per criterion: "
       "`criterion` (`nrmse_z`, `t_c_error`), `device`, `value` (NRMSE_z [1], |t_c − t_ref| [s]), `t` [s], "
       "`z_ref` [m], `z` [m].\n"
       "- `sensitivity.csv`, `sensitivity.md`; `summary.json` (these numbers); `records/` (per-device records, "
       "checkpoints; `r2r-sim merge` input).\n";
  return s;
}

nlohmann::json summary_json(const ReportInput& in) {
  const MonteCarloJob& job = *in.job;
  nlohmann::json strategies = nlohmann::json::array();
  auto band = [](const Percentiles& p) {
    nlohmann::json j = nlohmann::json::object();
    const char* names[] = {"p10", "p25", "p50", "p75", "p90"};
    for (std::size_t l = 0; l < p.size(); ++l) j[names[l]] = number_or_null(p[l]);
    return j;
  };
  for (const StrategySummary& x : in.strategies) {
    nlohmann::json at_k = nlohmann::json::object();
    for (const Quantity& q : x.table.quantities) at_k[q.name] = band(at_K(x, q.name));
    nlohmann::json conv = nlohmann::json::array();
    for (const Quantity& q : x.table.quantities)
      if (q.theta != 0 && converged(at_K(x, q.name))) conv.push_back(q.theta);
    strategies.push_back({{"label", x.strategy->strategy.label},
                          {"id", x.strategy->strategy.spec.id},
                          {"options", x.strategy->strategy.spec.options_yaml},
                          {"at_K", at_k},
                          {"converged", conv},
                          {"not_closed_at_K", x.table.not_closed.back()},
                          {"failures_at_K", x.table.failures.back()},
                          {"fallbacks_at_K", x.table.fallbacks.back()},
                          {"clipped_at_K", x.table.clipped.back()},
                          {"not_closed_total", x.total_not_closed},
                          {"failures_total", x.total_failures},
                          {"fallbacks_total", x.total_fallbacks},
                          {"clipped_total", x.total_clipped},
                          {"closed_detector", {{"false_closed_total", x.total_false_closed},
                                               {"missed_closed_total", x.total_missed_closed},
                                               {"unread_total", x.total_closed_unread}}},
                          {"worst_nrmse_z", {{"device", x.worst_nrmse.device}, {"value", number_or_null(x.worst_nrmse.value)}}},
                          {"worst_t_c_error", {{"device", x.worst_t_c.device}, {"value", number_or_null(x.worst_t_c.value)}}}});
    // The model-adequacy alarm (§11): reported when the config asks for it with an `adequacy` section, so that
    // the summaries of the runs in docs/results, which have none, keep their bytes.
    if (job.config.positions.count("adequacy") > 0) {
      std::int64_t ever = 0;
      for (std::int64_t v : x.table.model_inadequate) ever = std::max(ever, v);
      strategies.back()["model_inadequate_at_K"] = x.table.model_inadequate.back();
      strategies.back()["model_inadequate_max"] = ever;
    }
  }
  nlohmann::json sens = nlohmann::json::array();
  for (const SensitivityRow& r : in.sensitivity.rows)
    sens.push_back({{"j", r.j},
                    {"S_y2", r.y2},
                    {"S_y1", r.y1},
                    {"S_y1_step_change", r.y1_step_change},
                    {"S_y1_free", r.y1_free},
                    {"S_y1_free_step_change", r.y1_free_step_change}});
  return {{"config", job.config_source},
          {"mapping", to_string(job.config.mapping)},
          {"effects", nlohmann::json::parse(effects_json(job.config.plant))},
          {"chain", job.config.chain.text()},  // the measurement chain in the model: "none" or its stages
          {"actuation", to_string(job.config.actuation)},
          {"devices", devices_in_results(job)},
          {"device_index", job.device_index.empty() ? nlohmann::json(nullptr) : nlohmann::json(job.device_index)},
          {"operations", job.settings.operations},
          {"seed", job.settings.seed},
          {"mean_uncontrolled_v_c", in.strategies.empty() ? nlohmann::json(nullptr)
                                                          : number_or_null(in.strategies.front().mean_uncontrolled_v_c)},
          {"strategies", strategies},
          {"sensitivity", sens},
          {"sensitivity_max_step_change", in.sensitivity.max_step_change},
          {"sensitivity_max_free_step_change", in.sensitivity.max_free_step_change},
          {"units", {{"v_c", "m/s"}, {"v_c_rel", "1"}, {"t_c_error", "s"}, {"t_near_error", "s"}, {"nrmse_z", "1"},
                     {"J", "A^2*s"}, {"theta_ratio", "1"}}}};
}

}  // namespace r2r::sim
