// The saved-state format of the first-party strategies (plugins/common/state_codec.hpp).
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "state_codec.hpp"

namespace r2r::plugins {
namespace {

std::string sample_state() {
  StateWriter w("demo", 3, 0x1234);
  w.integer("count", -42);
  w.number("x", 0.1);
  w.numbers("v", std::vector<double>{1.0 / 3.0, -0.0, std::numeric_limits<double>::infinity(),
                                     -std::numeric_limits<double>::infinity(), 5e-324, 1.7976931348623157e308});
  w.numbers("empty", std::vector<double>{});
  return w.finish();
}

TEST(StateCodec, RoundTripsDoublesBitwise) {
  StateReader r(sample_state(), "demo", 3, 0x1234);
  EXPECT_EQ(r.integer("count"), -42);
  const double x = r.number("x");
  const double tenth = 0.1;
  EXPECT_EQ(std::memcmp(&x, &tenth, sizeof x), 0);
  const std::vector<double> v = r.numbers("v", 6);
  EXPECT_EQ(v[0], 1.0 / 3.0);
  EXPECT_TRUE(std::signbit(v[1]));
  EXPECT_EQ(v[2], std::numeric_limits<double>::infinity());
  EXPECT_EQ(v[3], -std::numeric_limits<double>::infinity());
  EXPECT_EQ(v[4], 5e-324);
  EXPECT_EQ(v[5], 1.7976931348623157e308);
  EXPECT_TRUE(r.numbers("empty").empty());
  r.finish();
}

TEST(StateCodec, NanSurvives) {
  StateWriter w("demo", 1, 0);
  w.number("q", std::nan(""));
  StateReader r(w.finish(), "demo", 1, 0);
  EXPECT_TRUE(std::isnan(r.number("q")));
}

void expect_rejected(const std::string& bytes, const std::string& why_part, std::uint64_t fp = 0x1234,
                     const char* id = "demo", int version = 3) {
  try {
    StateReader r(bytes, id, version, fp);
    r.integer("count");
    r.number("x");
    r.numbers("v", 6);
    r.numbers("empty");
    r.finish();
    ADD_FAILURE() << "accepted: " << bytes;
  } catch (const sdk::Error& e) {
    EXPECT_EQ(e.code(), R2R_ERR_INVALID_STATE);
    EXPECT_NE(std::string(e.what()).find(why_part), std::string::npos) << e.what();
  }
}

TEST(StateCodec, RejectsForeignAndCorruptBytes) {
  const std::string s = sample_state();
  expect_rejected("", "not an r2r strategy state");
  expect_rejected(s, "expected 'other 3'", 0x1234, "other");
  expect_rejected(s, "expected 'demo 4'", 0x1234, "demo", 4);
  expect_rejected(s, "different problem", 0x9999);
  expect_rejected(s.substr(0, s.size() - 20), "checksum");
  std::string flipped = s;
  flipped[s.size() / 2] ^= 0x04;
  expect_rejected(flipped, "checksum mismatch");
}

TEST(StateCodec, RejectsWrongLayoutEvenWithAValidChecksum) {
  StateWriter w("demo", 3, 0x1234);
  w.integer("count", 1);
  w.number("y", 0.5);  // a field the reader does not expect here
  expect_rejected(w.finish(), "expected field 'x'");

  StateWriter longer("demo", 3, 0x1234);
  longer.integer("count", 1);
  longer.number("x", 0.5);
  longer.numbers("v", std::vector<double>(5, 1.0));  // 5 where 6 are expected
  expect_rejected(longer.finish(), "has 5 values, expected 6");
}

TEST(StateCodec, FingerprintSeesEveryByte) {
  EXPECT_NE(Fnv1a().number(1.0).value(), Fnv1a().number(std::nextafter(1.0, 2.0)).value());
  EXPECT_NE(Fnv1a().text("ab").text("c").value(), Fnv1a().text("a").text("bc").value());
}

}  // namespace
}  // namespace r2r::plugins
