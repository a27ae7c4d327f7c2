// The daemon's state file read the way r2rd reads it at start (decode_state: header, length, checksum,
// content), for tests that must show it is never partial or corrupt whatever happened to the daemon or disk.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "daemon_test_support.hpp"
#include "state_store.hpp"

namespace r2r::daemon_test {

// Success when state_dir/state decodes; *operations gets its operation count.
inline ::testing::AssertionResult state_decodes(const fs::path& state_dir, std::int64_t* operations = nullptr) {
  const fs::path p = state_dir / "state";
  if (!fs::exists(p)) return ::testing::AssertionFailure() << p << " does not exist";
  r2r::daemon::PersistedState s;
  std::string why;
  if (!r2r::daemon::decode_state(read_text(p), &s, &why)) return ::testing::AssertionFailure() << p << ": " << why;
  if (operations != nullptr) *operations = s.operations;
  return ::testing::AssertionSuccess();
}

}  // namespace r2r::daemon_test
