#include "run_output.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

#include "gnuplot.hpp"

namespace r2r::sim {

OperationsCsv::OperationsCsv(std::vector<int> adapted, const Theta& nominal, const Theta& truth)
    : adapted_(std::move(adapted)), nominal_(nominal), truth_(truth) {
  columns_ = {"k",       "J",       "v_c",     "v_c_first", "t_c_error", "t_near_error",
              "nrmse_z", "closed_in_window", "failure", "fallback", "R_hat"};
  for (int j : adapted_) columns_.push_back("theta_over_nom_" + std::to_string(j));
  for (int j : adapted_) columns_.push_back("theta_over_true_" + std::to_string(j));
  for (std::size_t c = 0; c < columns_.size(); ++c) text_ += (c ? "," : "") + columns_[c];
  text_ += '\n';
}

void OperationsCsv::number(double x) {
  if (!text_.empty() && text_.back() != '\n') text_ += ',';
  if (std::isnan(x)) return;  // missing: empty field
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  text_.append(buf, ptr);
}

void OperationsCsv::add(const OperationRecord& r) {
  const OperationMetrics& m = r.metrics;
  text_ += std::to_string(r.k);
  for (double x : {m.J, m.v_c, m.v_c_first, m.t_c_error, m.t_near_error, m.nrmse_z}) number(x);
  for (bool b : {m.closed_in_window, m.failure, r.fallback}) number(b ? 1.0 : 0.0);
  number(m.R_hat);
  // θ10 of the §3 model (and of a plant without eddy loop) is 0: no ratio exists, the field stays empty.
  const auto ratio = [](double a, double b) { return b != 0.0 ? a / b : std::nan(""); };
  for (int j : adapted_) number(ratio(r.theta_used(j), nominal_(j)));
  for (int j : adapted_) number(ratio(r.theta_used(j), truth_(j)));
  text_ += '\n';
  ++rows_;
}

Status stage_convergence_plot(StagedOutput& out, const std::vector<ConvergenceSeries>& series,
                              const std::vector<int>& adapted, const std::string& title, bool* plotted) {
  *plotted = false;
  const auto gnuplot = find_on_path("gnuplot");
  if (!gnuplot) {
    std::fprintf(stderr,
                 "r2r-sim: warning: gnuplot not found on PATH, convergence.png skipped (install the Debian package "
                 "gnuplot-nox); the other files are written\n");
    return ok_status();
  }
  std::vector<std::filesystem::path> tried;
  const std::filesystem::path script = locate_plot_script("convergence.gp", &tried);
  if (script.empty()) {
    std::string where;
    for (const auto& t : tried) where += "\n  " + t.string();
    return fail(ExitCode::io_error, "cannot write " + out.final_path("convergence.png").string() +
                                        ": plot script convergence.gp not found; looked at:" + where);
  }
  std::string components, csvs, labels;
  for (int j : adapted) components += (components.empty() ? "" : " ") + std::to_string(j);
  for (const ConvergenceSeries& s : series) {
    // gnuplot's word() keeps a double-quoted path together; a path with a quote in it cannot be passed.
    if (s.csv.string().find('"') != std::string::npos)
      return fail(ExitCode::io_error, "cannot plot " + s.csv.string() + ": a path with '\"' in it");
    csvs += (csvs.empty() ? "\"" : " \"") + s.csv.string() + "\"";
    labels += (labels.empty() ? "" : " ") + s.label;
  }
  const std::filesystem::path png = out.reserve("convergence.png");
  const std::vector<std::string> args{png.string(), components, title, csvs, labels};
  if (Status st = run_gnuplot(*gnuplot, script, args); !st.ok())
    return fail(ExitCode::io_error, "cannot write " + out.final_path("convergence.png").string() + ": " + st.message);
  if (Status st = out.seal("convergence.png"); !st.ok()) return st;
  *plotted = true;
  return ok_status();
}

}  // namespace r2r::sim
