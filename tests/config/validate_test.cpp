// The validate() methods of the option structs, called directly as code that builds them in C++ would.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "r2r/config/config.hpp"
#include "r2r/control/timeline.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/plant/relay_state.hpp"
#include "r2r/plant/simulated_relay.hpp"

namespace r2r {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// The keys named by a validate() result, in order.
std::vector<std::string> keys(const std::string& s) {
  std::vector<std::string> out;
  for (const auto& l : lines(s)) out.push_back(l.substr(0, l.find(": ")));
  return out;
}

TEST(Validate, DefaultsAreValid) {
  EXPECT_EQ(Rho::nominal().validate(), "");
  EXPECT_EQ(Timeline{}.validate(), "");
  EXPECT_EQ(SupplyLimits{}.validate(), "");
  EXPECT_EQ(PullIn{}.validate(), "");
  EXPECT_EQ(ContactOptions{}.validate(), "");
  EXPECT_EQ(SensorOptions{}.validate(), "");
  EXPECT_EQ(SimOptions{}.validate(), "");
  EXPECT_EQ(StrategySpec{}.validate(Mapping::paper), "");
  EXPECT_EQ(DeviceSpec{}.validate(), "");
  EXPECT_TRUE(Config{}.validate().empty());
}

TEST(Validate, TimelineMessagesNameKeyBoundAndValue) {
  Timeline t;
  t.t_p = -1;
  EXPECT_EQ(t.validate(), "t_p: must be > 0 s, got -1\n");

  t = Timeline{};
  t.t_f = 5e-3;
  EXPECT_EQ(t.validate(), "t_f: t_p + T = 6.5e-3 s must not exceed t_f = 5e-3 s\n");

  t = Timeline{};
  t.margin_ramp = 2e-3;  // 6.5 ms + 2 ms > 8 ms
  EXPECT_EQ(t.validate(), "margin_ramp: t_p + T + margin_ramp = 8.5e-3 s must not exceed t_f = 8e-3 s\n");

  t = Timeline{};
  t.margin = -0.1;
  EXPECT_EQ(t.validate(), "margin: must be >= 0, got -0.1\n");
  t.margin = 0;  // no margin is allowed (the armature just balances)
  EXPECT_EQ(t.validate(), "");
}

TEST(Validate, TimelineEveryFieldFiniteAndPositive) {
  for (double bad : {0.0, -1e-3, kNaN, kInf}) {
    for (double Timeline::*field : {&Timeline::t_p, &Timeline::T, &Timeline::t_f, &Timeline::f_s,
                                    &Timeline::margin_ramp}) {
      Timeline t;
      t.*field = bad;
      EXPECT_EQ(keys(t.validate()).size(), 1u) << t.validate();
    }
  }
  Timeline t;
  t.margin = kNaN;
  EXPECT_EQ(t.validate(), "margin: must be a finite number, got nan\n");
}

TEST(Validate, TimelineSampleCount) {
  Timeline t;  // 100 kHz * 8 ms is 799.9999999999999 in floating point: within the tolerance
  EXPECT_EQ(t.validate(), "");
  t.t_f = 8.005e-3;  // 800.5 samples
  EXPECT_EQ(keys(t.validate()), std::vector<std::string>{"t_f"});
  EXPECT_NE(t.validate().find("whole number of samples"), std::string::npos);

  t = Timeline{};
  t.f_s = 33333;  // 266.664 samples
  EXPECT_NE(t.validate().find("whole number of samples"), std::string::npos);

  t = Timeline{1e-6, 1e-6, 1e-5, 1e5, 0.2, 1e-6};  // f_s t_f = 1 sample
  EXPECT_NE(t.validate().find("need at least 2"), std::string::npos) << t.validate();
  t.t_f = 2e-5;  // exactly 2
  EXPECT_EQ(t.validate(), "");

  t = Timeline{};
  t.f_s = 1e12;  // 8e9 samples: a typo, not an operation
  EXPECT_NE(t.validate().find("more than the limit"), std::string::npos);
}

TEST(Validate, RhoComponents) {
  for (std::size_t j = 0; j < Rho::kDrawn; ++j) {
    auto v = Rho::nominal().vector();
    v[j] = -v[j];
    const Rho r = Rho::from_vector(v);
    const auto k = keys(r.validate());
    ASSERT_FALSE(k.empty()) << Rho::names()[j];
    EXPECT_EQ(k[0], Rho::names()[j]);
  }
  Rho r;
  r.m = -1;
  EXPECT_EQ(r.validate(), "m: must be > 0 kg, got -1\n");
  r = Rho{};
  r.c = 0;  // no damping is physical
  EXPECT_EQ(r.validate(), "");
  r.R = 0;
  EXPECT_EQ(r.validate(), "R: must be > 0 Ohm, got 0\n");
  r = Rho{};
  r.lambda_sat = kNaN;
  EXPECT_EQ(r.validate(), "lambda_sat: must be a finite number, got nan\n");
}

TEST(Validate, RhoStops) {
  Rho r;
  r.z_min = -1e-4;
  EXPECT_EQ(keys(r.validate()), std::vector<std::string>{"z_min"});
  r = Rho{};
  r.z_max = 0;  // == z_min
  EXPECT_EQ(r.validate(), "z_max: must be > z_min = 0 m, got 0\n");
  r = Rho{};
  r.z_max = 0.02;  // beyond the spring's rest position: nothing holds the armature open
  EXPECT_EQ(r.validate(), "z_s: must be > z_max = 0.02 m (the spring must hold the armature open), got 0.0181\n");
  r.z_max = kInf;
  EXPECT_EQ(keys(r.validate()), std::vector<std::string>{"z_max"});
}

TEST(Validate, SupplyAndPullIn) {
  SupplyLimits s{-10, -20};
  EXPECT_EQ(keys(s.validate()), (std::vector<std::string>{"u_max", "u_max"})) << s.validate();
  s = SupplyLimits{5, 48};
  EXPECT_EQ(keys(s.validate()), std::vector<std::string>{"u_min"});
  s = SupplyLimits{0, 24};  // a unipolar driver
  EXPECT_EQ(s.validate(), "");
  s = SupplyLimits{kNaN, 48};
  EXPECT_EQ(s.validate(), "u_min: must be a finite number, got nan\n");

  PullIn p{0, -1, kInf};
  EXPECT_EQ(keys(p.validate()), (std::vector<std::string>{"rated_voltage", "max_duration", "driver_pulse"}));
}

TEST(Validate, Contact) {
  ContactOptions c;
  c.restitution = 0.999;
  EXPECT_EQ(c.validate(), "");
  c.restitution = 1.0;  // would bounce forever
  EXPECT_EQ(c.validate(), "restitution: must be in [0, 1), got 1\n");
  c.restitution = -0.1;
  EXPECT_EQ(keys(c.validate()), std::vector<std::string>{"restitution"});
  c = ContactOptions{};
  c.sticking_speed = 0;
  c.resolution = -1e-6;
  c.near_gap = kNaN;
  EXPECT_EQ(keys(c.validate()), (std::vector<std::string>{"sticking_speed", "resolution", "near_gap"}));
}

TEST(Validate, SensorAndSim) {
  SensorOptions s;
  for (int bits : {1, 24}) {
    s.adc_bits = bits;
    EXPECT_EQ(s.validate(), "");
  }
  s.adc_bits = 25;
  EXPECT_EQ(s.validate(), "adc_bits: must be in 1..24, got 25\n");
  s = SensorOptions{};
  s.current_sigma = -1;
  s.adc_range = 0;
  s.resistance_sigma = kNaN;
  EXPECT_EQ(keys(s.validate()), (std::vector<std::string>{"current_sigma", "adc_range", "resistance_sigma"}));

  SimOptions o;
  o.substeps = 1000;
  o.rtol = 1e-3;
  EXPECT_EQ(o.validate(), "");
  o.substeps = 0;
  o.rtol = 1.1e-3;
  o.contact.restitution = 2;
  o.sensor.adc_bits = 0;
  EXPECT_EQ(keys(o.validate()),
            (std::vector<std::string>{"substeps", "rtol", "contact.restitution", "sensor.adc_bits"}))
      << o.validate();
  o = SimOptions{};
  o.rtol = 0;
  EXPECT_EQ(o.validate(), "rtol: must be in (0, 1e-3], got 0\n");
  o.rtol = 1e-10;
  o.substeps = 1001;
  EXPECT_EQ(o.validate(), "substeps: must be in 1..1000, got 1001\n");
}

TEST(Validate, Strategy) {
  StrategySpec s;
  s.adapted = {1, 2, 8, 9};
  EXPECT_EQ(s.validate(Mapping::stops), "");
  EXPECT_EQ(keys(s.validate(Mapping::paper)), (std::vector<std::string>{"adapted[2]", "adapted[3]"}));
  s.adapted = {0, 7, 3, 3, 10};
  EXPECT_EQ(keys(s.validate(Mapping::stops)), (std::vector<std::string>{"adapted[0]", "adapted[1]", "adapted[3]",
                                                                        "adapted[4]"}));
  EXPECT_NE(s.validate(Mapping::stops).find("theta7 = R is measured"), std::string::npos);

  s = StrategySpec{};
  for (auto [lo, hi] : std::vector<std::pair<double, double>>{{0, 2}, {1, 2}, {0.5, 1}, {0.9, 0.8}, {-1, 2}}) {
    s.bound_lower = lo;
    s.bound_upper = hi;
    EXPECT_EQ(keys(s.validate(Mapping::paper)), std::vector<std::string>{"bounds"}) << lo << " " << hi;
  }
  s = StrategySpec{};
  s.initial_step = 1.5;  // vertex 2.5 beyond the upper bound 2
  EXPECT_EQ(keys(s.validate(Mapping::paper)), std::vector<std::string>{"initial_step"});
  s.initial_step = 0;
  EXPECT_EQ(s.validate(Mapping::paper), "initial_step: must be > 0, got 0\n");

  s = StrategySpec{};
  s.id = "nelder mead";
  EXPECT_EQ(keys(s.validate(Mapping::paper)), std::vector<std::string>{"id"});
  s = StrategySpec{};
  s.options_yaml = "[1, 2]\n";
  EXPECT_EQ(keys(s.validate(Mapping::paper)), std::vector<std::string>{"options"});
  s.options_yaml = "{a: [\n";
  EXPECT_EQ(keys(s.validate(Mapping::paper)), std::vector<std::string>{"options"});
  s.options_yaml = "impact: first\n";
  EXPECT_EQ(s.validate(Mapping::paper), "");
}

TEST(Validate, DeviceKeysOfRhoAndStops) {
  DeviceSpec d;
  d.kind = DeviceSpec::Kind::rho;
  d.rho.m = -1;
  d.rho.z_min = -1e-3;
  EXPECT_EQ(keys(d.validate()), (std::vector<std::string>{"rho.m", "z_min"}));
  // Stops of a seeded device are checked against the drawn ρ.
  d = DeviceSpec{};
  d.kind = DeviceSpec::Kind::seeded;
  d.seed = 1;
  d.rho.z_max = 0.05;
  EXPECT_EQ(keys(d.validate()), std::vector<std::string>{"rho.z_s"});
}

TEST(Validate, ConfigBuiltInCodeGetsDottedKeysWithoutPositions) {
  Config c;
  c.timeline.t_p = -1;
  c.plant.sensor.adc_bits = 30;
  c.strategies.push_back(StrategySpec{});
  c.strategies.back().adapted = {7};
  c.pull_in.rated_voltage = 60;  // beyond the supply's 48 V
  const auto errors = c.validate();
  std::vector<std::string> k;
  for (const auto& e : errors) {
    k.push_back(e.key);
    EXPECT_EQ(e.line, 0);
    EXPECT_EQ(e.str(), e.key + ": " + e.message);
  }
  EXPECT_EQ(k, (std::vector<std::string>{"timeline.t_p", "plant.sensor.adc_bits", "strategies[0].adapted[0]",
                                         "pull_in.rated_voltage"}));
  // The cross-field check comes after every struct's own checks.
  EXPECT_NE(errors[3].message.find("60 V exceeds supply.u_max = 48 V"), std::string::npos) << errors[3].message;
}

}  // namespace
}  // namespace r2r
