// `actuation` and `plant.flux_loop`: voltage actuation by default (so every shipped config stays what it was),
// every key read, the loop's gains refused at load where the discrete loop at the timeline's f_s could not follow
// them, with file:line, key, value and the limit.
#include <gtest/gtest.h>

#include "r2r/config/config.hpp"

namespace r2r {
namespace {

const std::string kSource = R2R_SOURCE_DIR;

TEST(ActuationConfig, VoltageByDefault) {
  const ConfigLoad l = load_config_string("", "empty.yaml");
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ(l.config.actuation, Actuation::voltage);
  EXPECT_EQ(l.config.plant.flux_loop.kp, defaults::kFluxLoopKp);
  EXPECT_EQ(l.config.plant.flux_loop.ki, defaults::kFluxLoopKi);
  for (const char* f : {"paper.yaml", "stops.yaml", "nominal.yaml", "r2rd.yaml", "r2rd-dm.yaml", "realistic.yaml"}) {
    const ConfigLoad c = load_config_file(kSource + "/configs/" + f);
    ASSERT_TRUE(c.ok()) << f << ": " << c.message();
    EXPECT_EQ(c.config.actuation, Actuation::voltage) << f;
  }
  const ConfigLoad flux = load_config_file(kSource + "/configs/realistic-flux.yaml");
  ASSERT_TRUE(flux.ok()) << flux.message();
  EXPECT_EQ(flux.config.actuation, Actuation::flux);
}

TEST(ActuationConfig, EveryKeyIsRead) {
  const ConfigLoad l = load_config_string("actuation: flux\nplant:\n  flux_loop: {kp: 1.0e4, ki: 2.0e6}\n", "f.yaml");
  ASSERT_TRUE(l.ok()) << l.message();
  EXPECT_EQ(l.config.actuation, Actuation::flux);
  EXPECT_EQ(l.config.plant.flux_loop.kp, 1.0e4);
  EXPECT_EQ(l.config.plant.flux_loop.ki, 2.0e6);
}

TEST(ActuationConfig, BadValuesAreReportedWhereTheyWereWritten) {
  const ConfigLoad a = load_config_string("actuation: current\n", "a.yaml");
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.message().find("a.yaml:1:12: actuation: expected one of voltage, flux, got 'current'"),
            std::string::npos)
      << a.message();

  // K_p h = 2e5 / 1e5 = 2 (the error would change sign every sample); K_i negative.
  const ConfigLoad g = load_config_string("plant:\n  flux_loop:\n    kp: 2.0e5\n    ki: -1\n", "g.yaml");
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.message().find("g.yaml:3:5: plant.flux_loop.kp: K_p / f_s must be at most 1"), std::string::npos)
      << g.message();
  EXPECT_NE(g.message().find("g.yaml:4:5: plant.flux_loop.ki: must be >= 0"), std::string::npos) << g.message();

  // The same K_p is fine at a faster sample rate: the limit is the timeline's.
  EXPECT_TRUE(load_config_string("timeline: {f_s: 400000}\nplant:\n  flux_loop: {kp: 2.0e5}\n", "fs.yaml").ok());

  const ConfigLoad k = load_config_string("plant:\n  flux_loop: {kpp: 1}\n", "k.yaml");
  ASSERT_FALSE(k.ok());
  EXPECT_NE(k.message().find("plant.flux_loop.kpp: unknown key; did you mean 'kp'?"), std::string::npos)
      << k.message();
}

}  // namespace
}  // namespace r2r
