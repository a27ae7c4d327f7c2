// The state file (daemon/src/state_store.hpp): round trip, and refusal of corrupt, truncated, foreign and
// other-format files with a message that says what is wrong.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "daemon_test_support.hpp"
#include "crc32.hpp"
#include "state_store.hpp"

using namespace r2r::daemon;
using r2r::daemon_test::TempDir;
using r2r::daemon_test::read_text;
using r2r::daemon_test::write_text;

namespace {

PersistedState sample() {
  PersistedState s;
  s.operations = 1234;
  s.R_hat = 50.125;
  s.planned_R_hat = 50.0625;
  s.strategy.id = "nelder_mead";
  s.strategy.options_yaml = "tol_x: 0\n";
  s.config_strategy.id = "r2r_dm";
  s.problem_fingerprint = "0123abcd";
  s.strategy_version = "1.0.0";
  s.strategy_state = "r2r-strategy-state nelder_mead 1\nvertices 2 0x1p+0 0x1.1p+0\n";
  s.counters.late = 3;
  s.counters.not_closed = 17;
  s.consecutive_failures = 2;
  s.alarm = true;
  s.alarm_reason = "5 consecutive";
  r2r::Theta t;
  for (int j = 1; j <= 9; ++j) t(j) = 1.5 * j;
  s.last_used = t;
  s.daemon_version = "0.1.0";
  s.saved_at = 1.7e9;
  return s;
}

}  // namespace

TEST(StateStore, RoundTrip) {
  TempDir d;
  StateStore store(d.path().string(), true);
  PersistedState s = sample();
  std::string why;
  ASSERT_TRUE(store.save(s, &why)) << why;
  PersistedState back;
  ASSERT_EQ(store.load(&back, &why), StateStore::Load::loaded) << why;
  EXPECT_EQ(back.operations, 1234);
  EXPECT_EQ(back.R_hat, 50.125);
  EXPECT_EQ(back.planned_R_hat, 50.0625);
  EXPECT_EQ(back.strategy.id, "nelder_mead");
  EXPECT_EQ(back.strategy.options_yaml, "tol_x: 0\n");
  EXPECT_EQ(back.strategy_state, s.strategy_state);
  EXPECT_EQ(back.counters.not_closed, 17);
  EXPECT_TRUE(back.alarm);
  ASSERT_TRUE(back.last_used.has_value());
  EXPECT_EQ((*back.last_used)(9), 13.5);
  // Binary strategy state survives too (hex).
  s.strategy_state = std::string("\x00\x01\xff\n", 4);
  ASSERT_TRUE(store.save(s, &why));
  ASSERT_EQ(store.load(&back, &why), StateStore::Load::loaded) << why;
  EXPECT_EQ(back.strategy_state, s.strategy_state);
  // No temporary left behind.
  for (const auto& e : std::filesystem::directory_iterator(d.path()))
    EXPECT_EQ(e.path().filename(), "state") << e.path();
}

TEST(StateStore, AbsentIsNotAnError) {
  TempDir d;
  StateStore store(d.path().string(), false);
  PersistedState s;
  std::string why;
  EXPECT_EQ(store.load(&s, &why), StateStore::Load::absent);
}

TEST(StateStore, CorruptTruncatedForeignAndOtherFormatAreRefused) {
  TempDir d;
  StateStore store(d.path().string(), false);
  std::string why;
  ASSERT_TRUE(store.save(sample(), &why));
  const std::string good = read_text(d / "state");
  PersistedState s;
  auto refused = [&](const std::string& bytes) {
    write_text(d / "state", bytes);
    why.clear();
    EXPECT_EQ(store.load(&s, &why), StateStore::Load::refused);
    return why;
  };
  std::string flipped = good;
  flipped[flipped.size() / 2] ^= 0x04;
  EXPECT_NE(refused(flipped).find("checksum mismatch"), std::string::npos) << why;
  EXPECT_NE(refused(good.substr(0, good.size() - 7)).find("truncated"), std::string::npos) << why;
  EXPECT_NE(refused("").find("not an r2rd state file"), std::string::npos) << why;
  EXPECT_NE(refused("{\"operations\": 3}\n").find("not an r2rd state file"), std::string::npos) << why;
  std::string other = good;
  other.replace(other.find(" 1 "), 3, " 9 ");
  EXPECT_NE(refused(other).find("state format 9"), std::string::npos) << why;
  // A right checksum over a payload that is not a state.
  const std::string payload = "{\"hello\": 1}";
  char header[80];
  std::snprintf(header, sizeof header, "r2rd-state 1 %zu %08x\n", payload.size(),
                r2r::daemon::crc32_of(payload.data(), payload.size()));
  EXPECT_NE(refused(header + payload).find("not an r2rd state"), std::string::npos) << why;
  // Every message names the file.
  EXPECT_NE(why.find((d / "state").string()), std::string::npos) << why;
}
