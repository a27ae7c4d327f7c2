// The files of `r2r-sim run`: operations.csv (one row per operation, header-driven) and convergence.png
// (gnuplot, tools/plot/convergence.gp), staged into a StagedOutput.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "r2r/experiment/device_run.hpp"
#include "r2r/model/theta.hpp"
#include "staged_output.hpp"
#include "status.hpp"

namespace r2r::sim {

// operations.csv, built row by row while the run goes (the rows are never all held as records):
//   k,J,v_c,v_c_first,t_c_error,t_near_error,nrmse_z,closed_in_window,failure,fallback,R_hat,
//   theta_over_nom_<j>... ,theta_over_true_<j>...   (j over the adapted components, θ̂ as used)
// SI units, booleans 0/1, numbers in the shortest round-trip form, NaN (no impact, not closed) as an empty field.
class OperationsCsv {
 public:
  OperationsCsv(std::vector<int> adapted, const Theta& nominal, const Theta& truth);
  void add(const OperationRecord& r);
  const std::vector<std::string>& columns() const { return columns_; }
  const std::string& text() const { return text_; }
  std::size_t rows() const { return rows_; }

 private:
  void number(double x);
  std::vector<int> adapted_;
  Theta nominal_, truth_;
  std::vector<std::string> columns_;
  std::string text_;
  std::size_t rows_ = 0;
};

// One strategy's operations.csv for the convergence figure.
struct ConvergenceSeries {
  std::string label;              // the legend (a strategy id)
  std::filesystem::path csv;      // its operations.csv (already written, e.g. a staged temporary)
};

// Stages convergence.png into `out` from the given operations.csv files (tools/plot/convergence.gp): J, NRMSE_z
// (log) and v_c of every series on shared axes, then θ̂_j/θ_j,true of the adapted components, one panel per
// series. When gnuplot is not on PATH a warning naming the Debian package gnuplot-nox is printed and the PNG is
// skipped (*plotted = false).
Status stage_convergence_plot(StagedOutput& out, const std::vector<ConvergenceSeries>& series,
                              const std::vector<int>& adapted, const std::string& title, bool* plotted);

}  // namespace r2r::sim
