// The held-segment check (`model_unexplained`, adapt/held_adequacy.hpp) on small simulated runs: quiet on the
// in-class plant, with a quiet sensor and under 1 mA of noise with a 12-bit ADC, over several devices; raised on
// test plants of forms the simulator does not offer (tests/support/out_of_class_plants.hpp) where the extended
// model brings J near J_noise while the position does not track.
#include <gtest/gtest.h>

#include <cstdio>

#include "device_loop.hpp"
#include "support/out_of_class_plants.hpp"

namespace r2r {
namespace {

struct RunResult {
  int unexplained_ops = 0;   // operations after which the held check said raised
  std::int64_t since = 0;    // the first raising
  double F_median = NAN;     // at the end
  double ratio = NAN;        // J/J_noise at the end
  bool inadequate = false;   // the J alarm at the end
  double v_c_share = NAN;    // v_c of the last operation over the device's own 30 V v_c
  double nrmse_z = NAN;      // of the last operation
  const char* evidence = "";
};

Config held_config(std::uint64_t device, const std::string& strategy, bool eddy) {
  Config c = test::device_config(device, Mapping::stops, strategy);
  c.model.eddy = eddy;
  c.adequacy.held = true;  // off by default
  c.adequacy.warmup = 50;             // small runs: judged from operation 51
  return c;
}

RunResult run(const Config& c, const testing::OutOfClass& fx, int operations) {
  testing::OutOfClassRun r(test::device_run(c, test::make_strategy(c)), fx, c.timeline.f_s);
  RunResult out;
  OperationRecord rec;
  for (int k = 0; k < operations; ++k) {
    const StrategyStatus st = r.step(&rec);
    EXPECT_TRUE(st.ok()) << st.message;
    const HeldAdequacyState& h = r.run().pipeline().held_adequacy().state();
    if (h.unexplained) {
      ++out.unexplained_ops;
      if (out.since == 0) out.since = h.since;
    }
  }
  const HeldAdequacyState& h = r.run().pipeline().held_adequacy().state();
  const AdequacyState& a = r.run().pipeline().adequacy().state();
  out.F_median = h.F_median;
  out.evidence = h.evidence;
  out.ratio = a.ratio;
  out.inadequate = a.inadequate;
  out.v_c_share = rec.metrics.v_c / uncontrolled_v_c(c, r.run().rho());
  out.nrmse_z = rec.metrics.nrmse_z;
  std::printf("  F_median %.3g, J/J_noise %.3g (inadequate %d), v_c %.2f %%, NRMSE_z %.3f %%, unexplained %d ops "
              "(since %lld, %s), dev %.3g %.3g %.3g; n %d/%d rms_p %.3g rms_g %.3g sigma %.3g judged %lld\n",
              out.F_median, out.ratio, out.inadequate, 100 * out.v_c_share, 100 * out.nrmse_z, out.unexplained_ops,
              static_cast<long long>(out.since), out.evidence, h.deviation[0], h.deviation[1], h.deviation[2], h.last.samples_open, h.last.samples_closed, h.last.rms_parametric, h.last.rms_generic, h.last.sigma, static_cast<long long>(h.judged));
  return out;
}

Config noisy(Config c) {
  c.plant.sensor.current_sigma = 1e-3;  // the realistic bundle's sensor: 1 mA, 12-bit ADC over ±1 A
  c.plant.sensor.adc = true;
  return c;
}

constexpr int kOperations = 150;

const testing::OutOfClass kResonant{0, 0, 20e3, 0.3, 0};  // a sensor ringing at 20 kHz, ζ = 0.3

TEST(HeldAdequacyRun, InClassUnderSensorNoiseItIsNotRaised) {
  // Nelder–Mead on the plant of §2 under 1 mA + ADC, with §3's model and the extended one: 150 operations. The J
  // alarm is quiet too (J/J_noise 1.0–1.4), the landing not soft yet (v_c 8–10 %): not converged, not unexplained.
  for (std::uint64_t d : {0u, 1u})
    for (bool eddy : {false, true}) {
      const RunResult r = run(noisy(held_config(d, "nelder_mead", eddy)), {}, kOperations);
      EXPECT_EQ(r.unexplained_ops, 0) << "device " << d << ", eddy " << eddy;
      EXPECT_LT(r.F_median, 2.0) << "device " << d << ", eddy " << eddy;
    }
}

TEST(HeldAdequacyRun, InClassOnAQuietSensorItIsNotRaised) {
  for (std::uint64_t d : {0u, 1u})
    for (bool eddy : {false, true}) {
      const RunResult r = run(held_config(d, "nelder_mead", eddy), {}, kOperations);
      EXPECT_EQ(r.unexplained_ops, 0) << "device " << d << ", eddy " << eddy;
      EXPECT_LT(r.F_median, 1.0) << "device " << d << ", eddy " << eddy;
    }
}

TEST(HeldAdequacyRun, ARingingSensorOnAQuietSensorIsRaisedWithEitherModel) {
  // Device 0: the hold after the strategy's landings leaves 1–40 µA the parametric form cannot fit (F median
  // 14–29; device 1: never), with §3's model and with θ10 alike: extra parameters do not silence it. (The J alarm is raised here
  // too: Nelder–Mead is far from the floor on a quiet sensor after 200 operations.)
  // Raised from operation 163 (§3) and 168 (θ10) on: it takes the strategy's later landings to excite it.
  for (bool eddy : {false, true}) {
    Config c = held_config(0, "nelder_mead", eddy);
    c.adequacy.warmup = AdequacyOptions{}.warmup;
    const RunResult r = run(c, kResonant, 200);
    EXPECT_GT(r.unexplained_ops, 20) << "eddy " << eddy;
    EXPECT_GT(r.F_median, 8.0) << "eddy " << eddy;
    EXPECT_STREQ(r.evidence, "dynamics") << "eddy " << eddy;
  }
}

TEST(HeldAdequacyRun, DISABLED_Explore) {
  const std::vector<std::pair<const char*, testing::OutOfClass>> plants{
      {"in class", {}},
      {"driver 2 poles 10+10 us", {10e-6, 10e-6, 0, 0.3, 0}},
      {"ringing 20 kHz", {0, 0, 20e3, 0.3, 0}},
      {"saturating 0.05/A", {0, 0, 0, 0.3, 0.05}},
  };
  for (std::uint64_t d : {0u, 1u})
    for (const auto& [name, fx] : plants)
      for (bool quiet : {true, false})
        for (bool eddy : {false, true}) {
          std::printf("device %d %s, %s, eddy %d\n", static_cast<int>(d), name, quiet ? "quiet" : "noisy", eddy);
          Config c = held_config(d, "nelder_mead", eddy);
          run(quiet ? c : noisy(c), fx, 200);
        }
}

}  // namespace
}  // namespace r2r
