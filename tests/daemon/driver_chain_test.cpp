// The chain a driver reports in its hello (daemon/src/driver_chain.hpp, docs/driver-protocol.md "The driver's
// chain"): it round trips, a value that is not physics is refused naming the field and the value, and the config's
// model.chain keys win over it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "driver_chain.hpp"
#include "driver_protocol.hpp"
#include "frame_io.hpp"

namespace r2r::daemon {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

proto::HelloChain chain_of(std::initializer_list<std::pair<int, double>> set) {
  proto::HelloChain c;
  for (const auto& [j, x] : set) c.v[static_cast<std::size_t>(j)] = x;
  return c;
}

TEST(HelloChain, RoundTripsAndAHelloWithoutItKnowsNothing) {
  proto::FrameWriter w(800);
  proto::FrameReader r;
  proto::Hello sent{proto::kVersion, proto::kReportsChain | proto::kReadsLimits, 50.0, "drv"};
  sent.chain = chain_of({{0, 1.01}, {2, 50e3}, {3, 2.0}, {5, 1.5}, {7, 0.5}});
  ASSERT_TRUE(r.feed(w.hello(sent)));
  proto::Frame f;
  proto::FrameError e;
  ASSERT_TRUE(r.next(&f, &e));
  proto::Hello got;
  ASSERT_TRUE(proto::decode(f.payload, &got));
  for (std::size_t j = 0; j < proto::kChainFields; ++j) {
    if (std::isnan(sent.chain.v[j]))
      EXPECT_TRUE(std::isnan(got.chain.v[j])) << proto::HelloChain::names()[j];
    else
      EXPECT_EQ(got.chain.v[j], sent.chain.v[j]) << proto::HelloChain::names()[j];
  }
  EXPECT_EQ(check_hello_chain(got.chain, 800), "");
  // The first layout: no flag, nothing after the name; a flag without the values is malformed.
  ASSERT_TRUE(r.feed(w.hello({proto::kVersion, proto::kReadsLimits, 50.0, "old"})));
  ASSERT_TRUE(r.next(&f, &e));
  ASSERT_TRUE(proto::decode(f.payload, &got));
  for (double x : got.chain.v) EXPECT_TRUE(std::isnan(x));
  proto::Hello cut{proto::kVersion, 0, 50.0, "cut"};
  ASSERT_TRUE(r.feed(w.hello(cut)));
  ASSERT_TRUE(r.next(&f, &e));
  std::vector<std::uint8_t> payload(f.payload.begin(), f.payload.end());
  payload[4] |= static_cast<std::uint8_t>(proto::kReportsChain);  // the flags' low byte
  EXPECT_FALSE(proto::decode(payload, &got));
}

TEST(HelloChain, BadValuesAreRefusedNamingTheFieldAndTheValue) {
  const struct {
    int field;
    double value;
    const char* says;
  } cases[] = {
      {2, -5.0, "current_sensor.cutoff = -5 Hz: must be in [0, 1e7] Hz, got -5"},
      {3, 3.0, "current_sensor.order = 3: must be 1 or 2 (or NaN: not known)"},
      {3, 1.5, "current_sensor.order = 1.5: must be 1 or 2"},
      {1, 0.5, "current_sensor.offset = 0.5 A: must be in [-0.1, 0.1] A, got 0.5"},
      {5, 90.0, "current_sensor.delay = 90 samples: must be shorter than the window of 80 samples"},
      {5, -1.0, "current_sensor.delay = -1 samples: must be in [0, 100] samples, got -1"},
      {7, std::numeric_limits<double>::infinity(), "driver.drop = inf V: "},
      {8, 2.0, "driver.lag = 2 s: must be in [0, 1e-3] s, got 2"},
      {6, 0.0, "driver.gain = 0: must be in [0.5, 1.5], got 0"},
  };
  for (const auto& c : cases) {
    const std::string got = check_hello_chain(chain_of({{c.field, c.value}}), 80);
    EXPECT_EQ(got.rfind(c.says, 0), 0u) << got;
  }
  EXPECT_EQ(check_hello_chain(proto::HelloChain{}, 80), "") << "NaN: not known";
}

TEST(HelloChain, TheConfigsKeysWinOverTheHello) {
  const ConfigLoad l = load_config_string("model:\n  chain:\n    driver: {drop: 0.3}\n", "r2rd.yaml");
  ASSERT_TRUE(l.ok()) << l.message();
  std::string sources;
  const MeasurementChainOptions o = chain_in_use(l.config, chain_of({{2, 50e3}, {7, 0.5}, {6, kNaN}}), &sources);
  EXPECT_EQ(o.current_sensor.cutoff, 50e3);  // the driver's: the config is silent
  EXPECT_EQ(o.driver.drop, 0.3);             // the config's
  EXPECT_EQ(o.driver.gain, 1.0);             // neither knows: identity
  EXPECT_EQ(sources, "current_sensor.cutoff=driver driver.drop=config");
  EXPECT_EQ(o.text(), "current_sensor(cutoff=50000 Hz) driver(drop=0.3 V)");
  EXPECT_EQ(chain_in_use(Config{}, proto::HelloChain{}, &sources).text(), "none");
  EXPECT_EQ(sources, "");
}

}  // namespace
}  // namespace r2r::daemon
