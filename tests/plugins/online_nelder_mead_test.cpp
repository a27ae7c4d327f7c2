// OnlineNelderMead (plugins/common) step by step against sequences worked out by hand, and against the
// classic fminsearch result on Rosenbrock's function.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "online_nelder_mead.hpp"

namespace r2r::plugins {
namespace {

using Step = OnlineNelderMead::Step;
using V = std::vector<double>;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// f(x, y) = x² + y² − 3x − 4y = (x − 3/2)² + (y − 2)² − 25/4: a convex quadratic, minimum −6.25 at (1.5, 2).
// With x0 = (0, 0) and step 1 every point below is a dyadic rational and every cost is exact in double, so the
// test compares with ==.
double quadratic(const V& p) { return p[0] * p[0] + p[1] * p[1] - 3 * p[0] - 4 * p[1]; }

struct Expected {
  V x;
  Step step;
  double f;
};

void expect_sequence(OnlineNelderMead& nm, const std::vector<Expected>& seq, double (*f)(const V&)) {
  for (std::size_t k = 0; k < seq.size(); ++k) {
    SCOPED_TRACE("ask " + std::to_string(nm.evaluations() + 1));
    EXPECT_EQ(nm.ask(), seq[k].x);
    EXPECT_EQ(nm.step(), seq[k].step);
    EXPECT_EQ(f(nm.ask()), seq[k].f);
    nm.tell(f(nm.ask()));
  }
}

TEST(OnlineNelderMead, HandWorkedQuadratic) {
  OnlineNelderMead nm({0.0, 0.0}, 1.0);
  const std::vector<Expected> seq = {
      // Initial simplex x0, x0 + e1, x0 + e2.
      {{0, 0}, Step::initial, 0},    // 1
      {{1, 0}, Step::initial, -2},   // 2: 1 − 3
      {{0, 1}, Step::initial, -3},   // 3: 1 − 4
      // Sorted: (0,1) −3, (1,0) −2, (0,0) 0. Centroid of the best two c = (½, ½); worst w = (0,0).
      // 4: reflection x_r = 2c − w = (1,1): f = 2 − 7 = −5 < −3 (best) → try expansion.
      {{1, 1}, Step::reflect, -5},
      // 5: expansion x_e = 3c − 2w = (3/2, 3/2): f = 9/4 + 9/4 − 9/2 − 6 = −6 < f_r = −5 → accept x_e.
      //    Simplex: (3/2,3/2) −6, (0,1) −3, (1,0) −2.
      {{1.5, 1.5}, Step::expand, -6},
      // 6: c = ((3/2+0)/2, (3/2+1)/2) = (3/4, 5/4), w = (1,0): x_r = (1/2, 5/2): f = 1/4 + 25/4 − 3/2 − 10 = −5.
      //    −6 ≤ −5 < −3 (second worst) → accept the reflection. Simplex: (3/2,3/2) −6, (1/2,5/2) −5, (0,1) −3.
      {{0.5, 2.5}, Step::reflect, -5},
      // 7: c = (1, 2), w = (0,1): x_r = (2, 3): f = 4 + 9 − 6 − 12 = −5. Not < −5 (second worst; a tie is not
      //    better) but < −3 (worst) → outside contraction.
      {{2, 3}, Step::reflect, -5},
      // 8: x_c = 3/2 c − 1/2 w = (3/2, 5/2): f = 9/4 + 25/4 − 9/2 − 10 = −6 ≤ f_r = −5 → accept.
      //    Sorted (stable, new vertex last): (3/2,3/2) −6, (3/2,5/2) −6 (tie: the older vertex stays first),
      //    (1/2,5/2) −5.
      {{1.5, 2.5}, Step::contract_outside, -6},
      // 9: c = (3/2, 2), w = (1/2, 5/2): x_r = (5/2, 3/2): f = 25/4 + 9/4 − 15/2 − 6 = −5. Equal to the worst,
      //    not better → inside contraction.
      {{2.5, 1.5}, Step::reflect, -5},
      // 10: x_cc = c/2 + w/2 = (1, 9/4): f = 1 + 81/16 − 3 − 9 = −95/16 < −5 → accept.
      //     Simplex: (3/2,3/2) −6, (3/2,5/2) −6, (1,9/4) −95/16.
      {{1.0, 2.25}, Step::contract_inside, -95.0 / 16},
      // 11: c = (3/2, 2), w = (1, 9/4): x_r = (2, 7/4): f = 4 + 49/16 − 6 − 7 = −95/16: not < worst (tie) →
      //     inside contraction again.
      {{2.0, 1.75}, Step::reflect, -95.0 / 16},
      // 12: x_cc = (5/4, 17/8): f = 25/16 + 289/64 − 15/4 − 17/2 = −395/64 < −95/16 → accept.
      {{1.25, 2.125}, Step::contract_inside, -395.0 / 64},
  };
  expect_sequence(nm, std::vector<Expected>(seq.begin(), seq.begin() + 8), &quadratic);
  // The tie at ask 8 kept the older vertex first, and as the best point.
  EXPECT_EQ(nm.vertex(0), (V{1.5, 1.5}));
  EXPECT_EQ(nm.vertex(1), (V{1.5, 2.5}));
  EXPECT_EQ(nm.vertex(2), (V{0.5, 2.5}));
  EXPECT_EQ(nm.best(), (V{1.5, 1.5}));
  EXPECT_EQ(nm.best_cost(), -6.0);
  expect_sequence(nm, std::vector<Expected>(seq.begin() + 8, seq.end()), &quadratic);
  // Ask 12 (−395/64 < −6) is the new best.
  EXPECT_EQ(nm.best(), (V{1.25, 2.125}));
  EXPECT_EQ(nm.vertex(0), (V{1.25, 2.125}));
  EXPECT_EQ(nm.evaluations(), 12u);
}

TEST(OnlineNelderMead, HandWorkedShrinkWithNanCosts) {
  // The same quadratic, but the reflection and the contraction of the first iteration fail (NaN, e.g. an
  // infeasible θ̂): both rank worst, the inside contraction is rejected, and the simplex shrinks toward the best
  // vertex, one operation per new vertex. (On a strictly convex function Nelder–Mead never shrinks, Lagarias
  // et al. 1998 Lemma 3.5, hence the failed evaluations.)
  OnlineNelderMead nm({0.0, 0.0}, 1.0);
  nm.tell(quadratic(nm.ask()));  // (0,0) 0
  nm.tell(quadratic(nm.ask()));  // (1,0) −2
  nm.tell(quadratic(nm.ask()));  // (0,1) −3   sorted: (0,1) −3, (1,0) −2, (0,0) 0
  // 4: x_r = (1,1) told NaN → +∞ ≥ worst (0) → inside contraction x_cc = (½,½)/2 + (0,0)/2 = (¼, ¼).
  EXPECT_EQ(nm.ask(), (V{1, 1}));
  nm.tell(kNaN);
  EXPECT_EQ(nm.step(), Step::contract_inside);
  EXPECT_EQ(nm.ask(), (V{0.25, 0.25}));
  // 5: told +∞: not < worst (0) → shrink toward (0,1): (1,0) → (0,1) + ½((1,0) − (0,1)) = (½, ½),
  //    (0,0) → (0, ½), asked in the sorted order of the old vertices.
  nm.tell(std::numeric_limits<double>::infinity());
  EXPECT_EQ(nm.step(), Step::shrink);
  EXPECT_EQ(nm.ask(), (V{0.5, 0.5}));
  nm.tell(quadratic(nm.ask()));  // 6: ½ − 7/2 = −3
  EXPECT_EQ(nm.step(), Step::shrink);
  EXPECT_EQ(nm.ask(), (V{0.0, 0.5}));
  nm.tell(quadratic(nm.ask()));  // 7: ¼ − 2 = −7/4
  // Sorted: (0,1) −3, (½,½) −3 (tie: the older (0,1) stays best), (0,½) −7/4.
  EXPECT_EQ(nm.vertex(0), (V{0, 1}));
  EXPECT_EQ(nm.vertex(1), (V{0.5, 0.5}));
  EXPECT_EQ(nm.vertex(2), (V{0, 0.5}));
  EXPECT_EQ(nm.best(), (V{0, 1}));
  // 8: c = (¼, ¾), w = (0, ½): x_r = (½, 1).
  EXPECT_EQ(nm.step(), Step::reflect);
  EXPECT_EQ(nm.ask(), (V{0.5, 1.0}));
  EXPECT_EQ(nm.evaluations(), 7u);
}

TEST(OnlineNelderMead, OutsideContractionRejectedShrinks) {
  // Scripted costs: initial 0, 1, 2 → sorted e0(0), e1(1), e2(2) with e0 = (0,0), e1 = (1,0), e2 = (0,1).
  OnlineNelderMead nm({0.0, 0.0}, 1.0);
  nm.tell(0);
  nm.tell(1);
  nm.tell(2);
  // x_r = 2·(½, 0) − (0,1) = (1, −1) told 1.5: between second worst (1) and worst (2) → outside contraction.
  EXPECT_EQ(nm.ask(), (V{1, -1}));
  nm.tell(1.5);
  EXPECT_EQ(nm.step(), Step::contract_outside);
  EXPECT_EQ(nm.ask(), (V{0.75, -0.5}));  // 3/2 c − 1/2 w
  nm.tell(1.75);                         // > f_r = 1.5 → rejected → shrink toward (0,0)
  EXPECT_EQ(nm.step(), Step::shrink);
  EXPECT_EQ(nm.ask(), (V{0.5, 0}));
  nm.tell(0.5);
  EXPECT_EQ(nm.ask(), (V{0, 0.5}));
}

TEST(OnlineNelderMead, ExpansionRejectedKeepsTheReflection) {
  OnlineNelderMead nm({0.0, 0.0}, 1.0);
  nm.tell(0);
  nm.tell(1);
  nm.tell(2);
  nm.tell(-1);  // x_r = (1,−1) better than the best → expansion (3/2, −2)
  EXPECT_EQ(nm.step(), Step::expand);
  EXPECT_EQ(nm.ask(), (V{1.5, -2}));
  nm.tell(-1);  // f_e = f_r: not better → keep x_r
  EXPECT_EQ(nm.vertex(0), (V{1, -1}));
  EXPECT_EQ(nm.best(), (V{1, -1}));  // the tie keeps the older point as the best too
}

TEST(OnlineNelderMead, CollapsedSimplexKeepsAskingItsBestPoint) {
  // A constant cost: every reflection ties the worst, every inside contraction fails, and the simplex shrinks
  // (each cycle halves it) until it is within tol_x; from then on every ask is the best vertex, forever.
  OnlineNelderMead::Options o;
  o.tol_x = 1e-6;
  OnlineNelderMead nm({1.0, 1.0, 1.0}, 0.05, o);
  int k = 0;
  while (nm.step() != Step::collapsed && k < 10000) {
    nm.tell(3.0);
    ++k;
  }
  ASSERT_EQ(nm.step(), Step::collapsed);
  const V best = nm.ask();
  EXPECT_EQ(best, nm.vertex(0));
  EXPECT_EQ(best, (V{1.0, 1.0, 1.0}));  // ties keep the oldest vertex: x0
  for (int j = 0; j < 50; ++j) {
    nm.tell(j % 2 ? 100.0 : -100.0);  // re-measurements of the best change nothing
    EXPECT_EQ(nm.ask(), best);
  }
  EXPECT_EQ(nm.best_cost(), 3.0);
}

double rosenbrock(const V& p) {
  return 100.0 * (p[1] - p[0] * p[0]) * (p[1] - p[0] * p[0]) + (1.0 - p[0]) * (1.0 - p[0]);
}

TEST(OnlineNelderMead, RosenbrockFromTheClassicStart) {
  // fminsearch(@rosenbrock, [-1.2, 1]) → [1.0000, 1.0000] in about 160 iterations; its initial simplex is
  // x0 + 5 % of each coordinate.
  OnlineNelderMead nm({-1.2, 1.0}, {0.05 * -1.2, 0.05 * 1.0});
  for (int k = 0; k < 400; ++k) nm.tell(rosenbrock(nm.ask()));
  EXPECT_NEAR(nm.best()[0], 1.0, 1e-3);
  EXPECT_NEAR(nm.best()[1], 1.0, 1e-3);
  EXPECT_LT(nm.best_cost(), 1e-6);
}

TEST(OnlineNelderMead, RestoreRoundTripsAndRejectsInconsistentStates) {
  OnlineNelderMead a({0.0, 0.0}, 1.0);
  for (int k = 0; k < 9; ++k) a.tell(quadratic(a.ask()));
  OnlineNelderMead b({0.0, 0.0}, 1.0);
  ASSERT_EQ(b.restore(a.state()), "");
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(a.ask(), b.ask());
    a.tell(quadratic(a.ask()));
    b.tell(quadratic(b.ask()));
  }
  OnlineNelderMead::State bad = a.state();
  bad.vertices.pop_back();
  EXPECT_NE(b.restore(bad), "");
  bad = a.state();
  bad.step = static_cast<Step>(42);
  EXPECT_NE(b.restore(bad), "");
  bad = a.state();
  bad.pending[0] = kNaN;
  EXPECT_NE(b.restore(bad), "");
  EXPECT_EQ(b.ask(), a.ask());  // rejected restores changed nothing
}

}  // namespace
}  // namespace r2r::plugins
