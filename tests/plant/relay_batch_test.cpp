// RelayBatch plays several relays in lock-step: every capture and trace is bit for bit the one of each relay's
// own execute(), over operations that hit every hybrid mode of §2 (soft landings, bounces, take-offs, pull-ins,
// failures, leaving a stop, refined steps), clipped and fallback profiles, noise and drift, in both vector widths
// of the lock-step step (SSE2 and, where the CPU has it, AVX2); relays that cannot join the lanes (effects of
// §11, CVODE, a bad profile) run alone with the same result.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "r2r/control/flat_controller.hpp"
#include "r2r/model/device.hpp"
#include "r2r/model/noise.hpp"
#include "r2r/plant/current_sensor.hpp"
#include "r2r/plant/relay_batch.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

// Bit for bit (NaN compares by its bits, −0 differs from +0).
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same(const Capture& a, const SimTrace& ta, const Capture& b, const SimTrace& tb, const std::string& what) {
  EXPECT_EQ(a.operation, b.operation) << what;
  EXPECT_TRUE(same_bits(a.i, b.i)) << what << ": sampled current";
  EXPECT_TRUE(same_bits(a.R_hat, b.R_hat)) << what;
  EXPECT_TRUE(same_bits(a.v_c, b.v_c)) << what;
  EXPECT_TRUE(same_bits(a.v_c_first, b.v_c_first)) << what;
  EXPECT_EQ(a.closed, b.closed) << what;
  EXPECT_EQ(a.pull_in_applied, b.pull_in_applied) << what;
  EXPECT_EQ(a.failure, b.failure) << what;
  EXPECT_TRUE(same_bits(ta.z, tb.z)) << what << ": z";
  EXPECT_TRUE(same_bits(ta.v, tb.v)) << what << ": v";
  EXPECT_TRUE(same_bits(ta.lambda, tb.lambda)) << what << ": lambda";
  EXPECT_TRUE(same_bits(ta.i, tb.i)) << what << ": i";
  EXPECT_TRUE(same_bits(ta.u, tb.u)) << what << ": u";
  ASSERT_EQ(ta.impacts.size(), tb.impacts.size()) << what;
  for (std::size_t j = 0; j < ta.impacts.size(); ++j) {
    EXPECT_TRUE(same_bits(ta.impacts[j].t, tb.impacts[j].t)) << what << ": impact " << j;
    EXPECT_TRUE(same_bits(ta.impacts[j].speed, tb.impacts[j].speed)) << what << ": impact " << j;
  }
  EXPECT_TRUE(same_bits(ta.take_offs, tb.take_offs)) << what;
  EXPECT_TRUE(same_bits(ta.t_near, tb.t_near)) << what;
  EXPECT_TRUE(same_bits(ta.pull_in_duration, tb.pull_in_duration)) << what;
  EXPECT_TRUE(same_bits(ta.t_end, tb.t_end)) << what;
  EXPECT_EQ(ta.events, tb.events) << what;
  EXPECT_EQ(ta.final_mode, tb.final_mode) << what;
  EXPECT_EQ(ta.closed_in_window, tb.closed_in_window) << what;
}

// What the operations did, to show that the comparison covered every path.
struct Coverage {
  int soft = 0, bounced = 0, took_off = 0, pull_in = 0, failed = 0, clipped = 0, fallback = 0, never_moved = 0;
  int mid_window_release = 0;  // left the closed stop in the window (held → free)
};

TEST(RelayBatch, LanesGiveTheBitsOfEachRelaysOwnExecuteInEveryVectorWidth) {
  std::vector<RelayBatch::Simd> widths = {RelayBatch::Simd::sse2};
  if (RelayBatch::available(RelayBatch::Simd::avx2)) widths.push_back(RelayBatch::Simd::avx2);
  const std::size_t n_widths = widths.size();
  const Timeline tl;
  const SupplyLimits supply;
  const PullIn pull_in;
  FlatController fc(tl, supply);
  constexpr int kRelays = 11;  // a full batch of 8 and a partial one of 3
  constexpr int kOperations = 40;
  // alone: each relay's own execute(); lanes[w]: the same relays in the lanes of width widths[w].
  std::vector<std::unique_ptr<SimulatedRelay>> alone;
  std::vector<std::vector<std::unique_ptr<SimulatedRelay>>> lanes(n_widths);
  std::vector<Rho> rho;
  for (int r = 0; r < kRelays; ++r) {
    rho.push_back(device_rho(7, static_cast<std::uint64_t>(r)));
    SimOptions so;
    so.noise_seed = 7;
    so.device_index = static_cast<std::uint64_t>(r);
    if (r % 3 == 1) so.sensor.current_sigma = 1e-3;           // §9 noise and its R̂
    if (r == 3 || r == 4) so.sensor.adc = true;                // the §9 ADC (relay 4 with noise as well)
    if (r % 4 == 2) so.effects.drift.temperature = {{0, 0.0}, {20, 40.0}, {40, 0.0}};  // a warming coil: ρ per operation
    if (r == 5) so.effects.dynamics.eddy_epsilon = 0.02;      // not eligible: runs alone inside the batch
    if (r == 9) so.integrator = Integrator::cvode;            // not eligible either
    // A pull-in of 0.3 ms cannot close a relay the window left open: failures, and zeros that never move it.
    PullIn short_pull_in = pull_in;
    short_pull_in.max_duration = 0.3e-3;
    const PullIn& pi = r % 5 == 4 ? short_pull_in : pull_in;
    alone.push_back(std::make_unique<SimulatedRelay>(rho.back(), tl, pi, so));
    for (auto& set : lanes) set.push_back(std::make_unique<SimulatedRelay>(rho.back(), tl, pi, so));
  }
  EXPECT_FALSE(RelayBatch::eligible(*alone[5]));
  EXPECT_FALSE(RelayBatch::eligible(*alone[9]));
  EXPECT_TRUE(RelayBatch::eligible(*alone[2]));

  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> spread(-0.35, 0.35);
  Coverage seen;
  std::vector<RelayBatch::Stats> stats(n_widths);
  std::vector<Profile> profiles(kRelays);
  std::vector<Capture> a(kRelays);
  std::vector<std::vector<Capture>> b(n_widths, std::vector<Capture>(kRelays));
  for (int k = 1; k <= kOperations; ++k) {
    for (int r = 0; r < kRelays; ++r) {
      // θ̂ around the device's own θ: too strong slams and bounces, too weak needs the pull-in; every 7th
      // operation plays a constant voltage (the uncontrolled 30 V, a weak 6 V that never closes, or the rail)
      // and an infeasible θ̂ plays zeros, as a fallback without a feasible θ̂ does.
      Theta th = theta_of(rho[static_cast<std::size_t>(r)]);
      for (int j = 1; j <= 6; ++j) th(j) *= 1.0 + spread(rng);
      Profile& p = profiles[static_cast<std::size_t>(r)];
      p.resize(tl.samples());
      const int kind = (k + r) % 7;
      if (kind == 0) {
        const double level = r % 3 == 0 ? 30.0 : (r % 3 == 1 ? 6.0 : supply.u_max);
        std::fill(p.u.begin(), p.u.end(), level);
      } else if (!fc.compute(th, &p).ok() || kind == 3) {
        std::fill(p.u.begin(), p.u.end(), 0.0);
        ++seen.fallback;
      }
      if (p.clipped > 0) ++seen.clipped;
    }
    for (int r = 0; r < kRelays; ++r) {
      const auto s = static_cast<std::size_t>(r);
      const PlantFault f = alone[s]->execute(profiles[s].u, k, &a[s]);
      ASSERT_TRUE(f.ok) << f.reason;
    }
    for (std::size_t w = 0; w < n_widths; ++w) {
      std::vector<SimulatedRelay*> ptr;
      std::vector<std::span<const double>> u;
      std::vector<std::int64_t> ops;
      std::vector<Capture*> out;
      std::vector<PlantFault> faults(kRelays);
      for (int r = 0; r < kRelays; ++r) {
        const auto s = static_cast<std::size_t>(r);
        ptr.push_back(lanes[w][s].get());
        u.push_back(profiles[s].u);
        ops.push_back(k);
        out.push_back(&b[w][s]);
      }
      for (int first = 0; first < kRelays; first += RelayBatch::kLanes) {
        const auto from = static_cast<std::size_t>(first);
        const std::size_t count = std::min<std::size_t>(RelayBatch::kLanes, ptr.size() - from);
        RelayBatch::execute(std::span(ptr).subspan(from, count), std::span(u).subspan(from, count),
                            std::span(ops).subspan(from, count), std::span(out).subspan(from, count),
                            std::span(faults).subspan(from, count), &stats[w], widths[w]);
      }
      for (int r = 0; r < kRelays; ++r) {
        const auto s = static_cast<std::size_t>(r);
        ASSERT_TRUE(faults[s].ok) << faults[s].reason;
        expect_same(a[s], alone[s]->trace(), b[w][s], lanes[w][s]->trace(),
                    std::string(RelayBatch::name(widths[w])) + " lanes, relay " + std::to_string(r) +
                        ", operation " + std::to_string(k));
      }
    }
    for (int r = 0; r < kRelays; ++r) {
      const auto s = static_cast<std::size_t>(r);
      const SimTrace& t = alone[s]->trace();
      seen.soft += t.impacts.size() == 1 && t.closed_in_window;
      seen.bounced += t.impacts.size() > 1;
      seen.took_off += !t.take_offs.empty();
      seen.pull_in += a[s].pull_in_applied;
      seen.failed += a[s].failure;
      seen.never_moved += t.impacts.empty();
      // Closed at some sample, free or open later in the window: the armature left the closed stop.
      bool was_closed = false;
      for (std::size_t j = 0; j < t.z.size(); ++j) {
        if (t.z[j] == rho[s].z_min) was_closed = true;
        else if (was_closed) { ++seen.mid_window_release; break; }
      }
    }
    if (::testing::Test::HasFailure()) return;
  }
  EXPECT_GT(seen.soft, 0);
  EXPECT_GT(seen.bounced, 0);
  EXPECT_GT(seen.took_off, 0);
  EXPECT_GT(seen.pull_in, 0);
  EXPECT_GT(seen.failed, 0);
  EXPECT_GT(seen.clipped, 0);
  EXPECT_GT(seen.fallback, 0);
  EXPECT_GT(seen.never_moved, 0);
  EXPECT_GT(seen.mid_window_release, 0);
  for (std::size_t w = 0; w < n_widths; ++w) {
    // Both ways of taking an interval were used, and the lock-step one for most; each width took the same ones.
    EXPECT_GT(stats[w].lockstep_steps, 10 * stats[w].scalar_intervals);
    EXPECT_GT(stats[w].scalar_intervals, 0);
    EXPECT_EQ(stats[w].scalar_operations, 2 * kOperations);  // relays 5 and 9
    EXPECT_EQ(stats[w].lockstep_steps, stats[0].lockstep_steps);
    EXPECT_EQ(stats[w].scalar_intervals, stats[0].scalar_intervals);
    // The pull-in too: in lock-step for most of its intervals, by the lane's integrator at the impacts.
    EXPECT_GT(stats[w].pull_in_lockstep_steps, 5 * stats[w].pull_in_scalar_intervals);
    EXPECT_GT(stats[w].pull_in_scalar_intervals, 0);
    EXPECT_EQ(stats[w].pull_in_lockstep_steps, stats[0].pull_in_lockstep_steps);
  }
  if (n_widths == 1) GTEST_SKIP() << "this CPU has no AVX2: only the SSE2 lanes were compared";
}

TEST(RelayBatch, R2rSimdChoosesTheVectorWidth) {
  using Simd = RelayBatch::Simd;
  std::string warning;
  EXPECT_EQ(RelayBatch::simd_for(nullptr, true, &warning), Simd::avx2);
  EXPECT_EQ(warning, "");
  EXPECT_EQ(RelayBatch::simd_for("", false, &warning), Simd::sse2);
  EXPECT_EQ(RelayBatch::simd_for("auto", true, &warning), Simd::avx2);
  EXPECT_EQ(RelayBatch::simd_for("sse2", true, &warning), Simd::sse2);
  EXPECT_EQ(warning, "");
  EXPECT_EQ(RelayBatch::simd_for("avx2", true, &warning), Simd::avx2);
  EXPECT_EQ(warning, "");
  // Never a width the CPU cannot run, and a bad value is named with what was expected.
  EXPECT_EQ(RelayBatch::simd_for("avx2", false, &warning), Simd::sse2);
  EXPECT_EQ(warning, "R2R_SIMD=avx2: this CPU (or build) has no AVX2; using sse2");
  EXPECT_EQ(RelayBatch::simd_for("avx512", true, &warning), Simd::avx2);
  EXPECT_EQ(warning, "R2R_SIMD=avx512: expected auto, sse2 or avx2; using avx2");
  EXPECT_EQ(RelayBatch::simd_for("AVX2", false, &warning), Simd::sse2);
  EXPECT_EQ(warning, "R2R_SIMD=AVX2: expected auto, sse2 or avx2; using sse2");
  // What this process uses is available, and asking for an unavailable width is refused, not run.
  EXPECT_TRUE(RelayBatch::available(RelayBatch::simd()));
  EXPECT_TRUE(RelayBatch::available(Simd::sse2));
  if (!RelayBatch::available(Simd::avx2)) {
    SimulatedRelay x(Rho::nominal(), Timeline{}, PullIn{}, SimOptions{});
    std::vector<double> u(static_cast<std::size_t>(Timeline{}.samples()), 5.0);
    SimulatedRelay* relays[] = {&x};
    Capture c;
    Capture* out[] = {&c};
    const std::span<const double> us[] = {u};
    const std::int64_t ops[] = {1};
    PlantFault faults[1];
    EXPECT_THROW(RelayBatch::execute(relays, us, ops, out, faults, nullptr, Simd::avx2), std::invalid_argument);
  }
}

// The lanes store an exact sensor's reading without calling digitise(): exact() must mean that digitise() is the
// identity and draws no noise.
TEST(RelayBatch, AnExactSensorReadsTheCurrentAsItIs) {
  SensorOptions noisy, adc, ideal;
  noisy.current_sigma = 1e-3;
  adc.adc = true;
  const double dt = Timeline{}.dt();
  EXPECT_TRUE(CurrentSensor({}, ideal, dt).exact());
  EXPECT_FALSE(CurrentSensor({}, noisy, dt).exact());
  EXPECT_FALSE(CurrentSensor({}, adc, dt).exact());
  const CurrentSensor sensor({}, ideal, dt);
  NoiseStream a(3, 1, 2), b(3, 1, 2);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> current(-2.0, 2.0);
  for (int j = 0; j < 1000; ++j) {
    const double i = j < 4 ? std::array{0.0, -0.0, 1e-300, -3.5}[static_cast<std::size_t>(j)] : current(rng);
    EXPECT_TRUE(same_bits(sensor.digitise(i, a), i)) << i;
  }
  EXPECT_TRUE(same_bits(a.normal(), b.normal()));  // no draw was taken from a
  // Either non-exact sensor changes some reading.
  NoiseStream c(3, 1, 2);
  EXPECT_FALSE(same_bits(CurrentSensor({}, noisy, dt).digitise(0.3, c), 0.3));
  EXPECT_FALSE(same_bits(CurrentSensor({}, adc, dt).digitise(0.3001, c), 0.3001));
}

TEST(RelayBatch, ARefusedProfileIsRefusedAsByExecute) {
  const Timeline tl;
  SimulatedRelay x(Rho::nominal(), tl, PullIn{}, SimOptions{}), y(Rho::nominal(), tl, PullIn{}, SimOptions{});
  std::vector<double> bad(static_cast<std::size_t>(tl.samples()), 5.0), good = bad, short_profile(10, 5.0);
  bad[17] = std::nan("");
  SimulatedRelay* relays[] = {&x, &y};
  Capture cx, cy;
  Capture* out[] = {&cx, &cy};
  const std::span<const double> u[] = {bad, short_profile};
  const std::int64_t ops[] = {1, 1};
  PlantFault faults[2];
  RelayBatch::execute(relays, u, ops, out, faults);
  Capture c;
  EXPECT_FALSE(faults[0].ok);
  EXPECT_EQ(faults[0].reason, x.execute(bad, 1, &c).reason);
  EXPECT_FALSE(faults[1].ok);
  EXPECT_EQ(faults[1].reason, y.execute(short_profile, 1, &c).reason);
}

}  // namespace
}  // namespace r2r
