#include "operation_output.hpp"

#include <cmath>
#include <cstdio>
#include <limits>

#include "cli_values.hpp"
#include "csv_writer.hpp"
#include "gnuplot.hpp"
#include "r2r/experiment/metrics.hpp"

namespace r2r::sim {

std::string operation_csv(const OperationSeries& s) {
  const Timeline& tl = *s.timeline;
  const std::size_t n = s.u.size();
  CsvWriter csv{"t", "u", "i", "i_pred", "z", "z_ref", "v"};
  csv.reserve_rows(n);
  constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t k = 0; k < n; ++k) {
    const double t = tl.t(static_cast<int>(k));
    csv.row({t, s.u[k], s.i[k], s.i_pred.empty() ? kMissing : s.i_pred[k], s.z[k],
             z_reference(tl, s.rho->z_min, s.rho->z_max, t), s.v[k]});
  }
  return csv.text();
}

Status stage_operation_files(StagedOutput& out, const OperationSeries& s, const PlotRequest& plot, bool* plotted) {
  *plotted = false;
  if (Status st = out.write("operation.csv", operation_csv(s)); !st.ok()) return st;
  if (!plot.enabled) return ok_status();

  const auto gnuplot = find_on_path("gnuplot");
  if (!gnuplot) {
    std::fprintf(stderr,
                 "r2r-sim: warning: gnuplot not found on PATH, operation.png skipped (install the Debian package "
                 "gnuplot-nox); the other files are written\n");
    return ok_status();
  }
  std::vector<std::filesystem::path> tried;
  const std::filesystem::path script = locate_plot_script("operation.gp", &tried);
  if (script.empty()) {
    std::string where;
    for (const auto& t : tried) where += "\n  " + t.string();
    return fail(ExitCode::io_error, "cannot write " + out.final_path("operation.png").string() +
                                        ": plot script operation.gp not found; looked at:" + where);
  }
  const std::filesystem::path png = out.reserve("operation.png");
  const Timeline& tl = *s.timeline;
  const std::vector<std::string> args{out.temp_path("operation.csv").string(),
                                      png.string(),
                                      format_double(s.rho->z_min),
                                      format_double(s.rho->z_max),
                                      s.i_pred.empty() ? "0" : "1",
                                      format_double(tl.t_ref()),
                                      plot.title};
  if (Status st = run_gnuplot(*gnuplot, script, args); !st.ok())
    return fail(ExitCode::io_error, "cannot write " + out.final_path("operation.png").string() + ": " + st.message);
  if (Status st = out.seal("operation.png"); !st.ok()) return st;
  *plotted = true;
  return ok_status();
}

}  // namespace r2r::sim
