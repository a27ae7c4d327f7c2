// The files every single-operation subcommand writes: operation.csv (the samples) and operation.png (gnuplot,
// tools/plot/operation.gp), staged into a StagedOutput.
#pragma once

#include <span>
#include <string>

#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "staged_output.hpp"
#include "status.hpp"

namespace r2r::sim {

// The samples k = 0..N−1 of one operation's window, SI units.
struct OperationSeries {
  const Timeline* timeline = nullptr;
  const Rho* rho = nullptr;          // stops for z_ref and the plot
  std::span<const double> u;         // voltage held over [t_k, t_k+1) (the clipped one played), V
  std::span<const double> i;         // sampled current (with sensor noise, if any), A
  std::span<const double> i_pred;    // predicted current ŷ2,k, A; empty: no prediction (empty CSV fields)
  std::span<const double> z;         // true gap, m
  std::span<const double> v;         // true velocity, m/s
};

// operation.csv: header t,u,i,i_pred,z,z_ref,v, one row per sample, shortest round-trip numbers.
std::string operation_csv(const OperationSeries& s);

struct PlotRequest {
  bool enabled = true;      // false: --no-plot
  std::string title;        // first line of the figure
};

// Stages operation.csv and, unless disabled, operation.png. When gnuplot is not on PATH a warning naming the
// Debian package gnuplot-nox is printed and the PNG skipped (*plotted = false); any other plotting problem is
// an I/O error naming operation.png.
Status stage_operation_files(StagedOutput& out, const OperationSeries& s, const PlotRequest& plot, bool* plotted);

}  // namespace r2r::sim
