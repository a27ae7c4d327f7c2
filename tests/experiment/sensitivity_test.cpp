// The sensitivity table of §9: its analytic ŷ2 part against finite differences of the profile, its shape, and the
// step check of the plant part.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/control/flat_controller.hpp"
#include "r2r/experiment/sensitivity.hpp"

namespace r2r {
namespace {

// S_j^ŷ2 from central differences of FlatController::compute (an independent route to the same number).
double fd_y2(const Config& c, const Theta& theta, int j, double h) {
  const FlatController fc(c.timeline, c.supply);
  Theta p = theta, m = theta;
  p(j) += h * theta(j);
  m(j) -= h * theta(j);
  Profile yp, ym;
  EXPECT_TRUE(fc.compute(p, &yp).ok());
  EXPECT_TRUE(fc.compute(m, &ym).ok());
  std::vector<double> d(yp.y2_hat.size());
  for (std::size_t k = 0; k < d.size(); ++k) d[k] = (yp.y2_hat[k] - ym.y2_hat[k]) / (p(j) - m(j));
  return sensitivity_measure(theta(j), d.data(), static_cast<int>(d.size()), c.timeline.f_s);
}

TEST(Sensitivity, AnalyticY2AgreesWithFiniteDifferences) {
  Config c;
  c.mapping = Mapping::stops;  // every row, θ8 and θ9 included
  const SensitivityTable t = sensitivity_table(c);
  ASSERT_EQ(t.error, "");
  const Theta theta = theta_of(Rho::nominal());
  double largest = 0.0;
  std::vector<double> fd;
  for (const SensitivityRow& r : t.rows) {
    fd.push_back(fd_y2(c, theta, r.j, 1e-6));
    largest = std::max(largest, fd.back());
  }
  for (std::size_t k = 0; k < t.rows.size(); ++k) {
    const SensitivityRow& r = t.rows[k];
    // Central differences of relative step 1e-6 carry rounding of ~1e-10 / |∂ŷ2/∂θ_j|: 1e-5 is far below any
    // error of the analytic derivative and above the rounding of the smallest column (θ2, ~2e-6).
    EXPECT_NEAR(r.raw_y2, fd[k], 1e-5 * fd[k]) << "theta" << r.j;
    EXPECT_NEAR(r.y2, fd[k] / largest, 1e-6) << "theta" << r.j;
  }
}

TEST(Sensitivity, RowsNormalisationAndStepCheck) {
  Config paper;
  const SensitivityTable t = sensitivity_table(paper);
  ASSERT_EQ(t.error, "");
  std::vector<int> js;
  double max_y2 = 0, max_y1 = 0, max_free = 0;
  for (const SensitivityRow& r : t.rows) {
    js.push_back(r.j);
    max_y2 = std::max(max_y2, r.y2), max_y1 = std::max(max_y1, r.y1), max_free = std::max(max_free, r.y1_free);
    EXPECT_GE(r.y2, 0.0);
    EXPECT_EQ(r.y1_check.size(), 2u);
    EXPECT_GT(r.free_flight_end, paper.timeline.t_p) << "the armature moves before it lands";
    EXPECT_LT(r.free_flight_end, paper.timeline.t_f);
  }
  EXPECT_EQ(js, (std::vector<int>{1, 2, 3, 4, 5, 6}));
  EXPECT_DOUBLE_EQ(max_y2, 1.0);
  EXPECT_DOUBLE_EQ(max_y1, 1.0);
  EXPECT_DOUBLE_EQ(max_free, 1.0);
  // θ2 = c/m barely enters anything (the damping is tiny): both columns say so.
  EXPECT_LT(t.rows[1].y2, 1e-6);
  EXPECT_LT(t.rows[1].y1_free, 1e-6);
  // Before the touch-down the plant's response is smooth: the central differences do not depend on the step.
  EXPECT_LT(t.max_free_step_change, 0.05);
}

TEST(Sensitivity, TheStepCheckReportsWhatTheColumnsSay) {
  // The table reports, per row, S^y1 with the step and with the two check steps, and its summary says how much
  // they differ: the summary must be those columns' spread (rows with S ≥ 1e-3), recomputed here. Over the
  // whole window the value is not a derivative (at θ_nom the armature grazes the stop) and moves with the
  // step; over the free flight it does not. docs/results/paper/sensitivity.md quotes both figures.
  Config paper;
  const SensitivityTable t = sensitivity_table(paper);
  ASSERT_EQ(t.error, "");
  double window = 0.0, free = 0.0;
  for (const SensitivityRow& r : t.rows) {
    double row_window = 0.0, row_free = 0.0;
    ASSERT_EQ(r.y1_check.size(), 2u);
    ASSERT_EQ(r.y1_free_check.size(), 2u);
    for (double v : r.y1_check) row_window = std::max(row_window, std::abs(v - r.y1) / r.y1);
    for (double v : r.y1_free_check) row_free = std::max(row_free, std::abs(v - r.y1_free) / r.y1_free);
    EXPECT_NEAR(r.y1_step_change, row_window, 1e-12) << "theta" << r.j;
    EXPECT_NEAR(r.y1_free_step_change, row_free, 1e-12) << "theta" << r.j;
    if (r.y1 >= 1e-3) window = std::max(window, row_window);
    if (r.y1_free >= 1e-3) free = std::max(free, row_free);
  }
  EXPECT_NEAR(t.max_step_change, window, 1e-12);
  EXPECT_NEAR(t.max_free_step_change, free, 1e-12);
  // The figures the results quote: "up to 57 %" over the whole window, "up to 1.8 %" over the free flight.
  EXPECT_EQ(std::lround(100.0 * t.max_step_change), 57) << t.max_step_change;
  EXPECT_EQ(std::lround(1000.0 * t.max_free_step_change), 18) << t.max_free_step_change;
}

}  // namespace
}  // namespace r2r
