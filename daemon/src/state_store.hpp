// The daemon's durable state (one file, state_dir/state): the strategy's saved state, R̂, the counters and the
// alarm, replaced atomically after every operation (temp file, fsync, rename, fsync of the directory), so that
// a kill -9 or a power cut at any instant leaves either the old or the new file, never a mix.
//
// File format: one header line, then a JSON payload of exactly that many bytes:
//   r2rd-state <format> <payload bytes> <crc32 of the payload, 8 hex digits>\n{...}
// A file that is not of this form (foreign), of another format, truncated or whose checksum fails is refused
// with a message; the daemon never overwrites it unless told (--reset-state).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "r2r/config/config.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::daemon {

inline constexpr int kStateFormat = 1;

struct Counters {
  std::int64_t fallbacks = 0;        // the asked θ̂ could not be used (§7)
  std::int64_t late = 0;             // the strategy's answer was not ready when the plant needed the profile (at
                                     // the earliest the budget after the previous capture): best θ̂ played, not told
  std::int64_t late_answers = 0;     // strategy turns (tell, best, save_state, ask) that ended after the budget
  std::int64_t deadline_missed = 0;  // captures after which no profile for the next operation was ready within
                                     // the budget (the daemon's own lateness: the goal is 0)
  std::int64_t paused = 0;           // played while paused (best θ̂, not told)
  std::int64_t safe = 0;             // played with the safe constant-voltage profile
  std::int64_t not_closed = 0;       // not closed in the window
  std::int64_t failures = 0;         // not closed after the pull-in phase (when the plant knows)
  std::int64_t strategy_errors = 0;  // ask/tell/best/save_state errors of the plugin
  std::int64_t unknown_profile = 0;  // replayed captures whose profile could not be identified
  std::int64_t clipped_operations = 0;
  std::int64_t R_hat_rejected = 0;   // captures whose R̂ was implausible (daemon.safety.R_hat_factor): not used
  std::int64_t R_hat_disputed = 0;   // captures whose R̂ disagreed with what the capture shows of R (used)
};
nlohmann::json to_json(const Counters& c);
bool from_json(const nlohmann::json& j, Counters* c);

// What survives a restart.
struct PersistedState {
  std::int64_t operations = 0;          // the last operation whose record is durable (ids are 1-based)
  double R_hat = 0;                     // Ω, the latest measurement (NaN: none yet)
  double planned_R_hat = 0;             // Ω, what the strategy's outstanding ask was planned with
  double power_up_R_hat = 0;            // Ω, the first power-up measurement of this state directory (NaN: none
                                        // yet): the centre of the plausible range of a capture's R̂
  bool paused = false;                  // `pause`d by an operator: stays paused across restarts until `resume`
  double paused_since = 0;              // unix time of that pause, s
  StrategySpec strategy;                // the strategy running
  StrategySpec config_strategy;         // the config's strategy when the running one was chosen
  std::string problem_fingerprint;      // of the problem the running strategy was created with
  std::string strategy_version;         // the plugin's version (informational)
  std::string strategy_state;           // its save_state() bytes
  std::int64_t strategy_untold = 0;     // an operation handed to the strategy whose tell strategy_state does not
                                        // hold yet (a slow turn still running; 0: none): a crash loses that tell
  Counters counters;
  int consecutive_failures = 0;
  bool alarm = false;                   // safe profile until reset
  std::string alarm_reason;
  std::optional<Theta> last_used;       // the last θ̂ played
  std::string daemon_version;
  double saved_at = 0;                  // unix time, s
};

nlohmann::json strategy_spec_json(const StrategySpec& s);
bool strategy_spec_from_json(const nlohmann::json& j, StrategySpec* s);
bool same_strategy(const StrategySpec& a, const StrategySpec& b);

// Encodes/decodes the whole file (header + payload). decode fills *why with a sentence on failure.
std::string encode_state(const PersistedState& s);
bool decode_state(const std::string& bytes, PersistedState* out, std::string* why);

// One r2rd per state directory: an flock on the directory itself (the inode this process opened, not a file in
// it that a re-created directory would not have), and a check that the path still names that inode. A state
// directory removed or renamed while r2rd runs (and perhaps re-created, and locked by a second r2rd) fails
// the check: the stores then refuse every write, so two daemons never write one history.
class DirectoryLock {
 public:
  DirectoryLock() = default;
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  ~DirectoryLock();

  enum class Acquire { held, in_use, failed };
  // `dir` must exist. in_use: another process holds it; failed: *why.
  Acquire acquire(const std::string& dir, std::string* why);
  // The path still names the locked directory; false with *why (a sentence for status and the log).
  bool still_ours(std::string* why) const;
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int fd_ = -1;
  dev_t dev_ = 0;
  ino_t ino_ = 0;
};

class StateStore {
 public:
  // `dir` must exist. fsync false skips the syncs (tests on throw-away directories only).
  StateStore(std::string dir, bool fsync);

  // Writes only while the lock still holds this state directory (nullptr: not checked; unit tests).
  void guard(const DirectoryLock* lock) { lock_ = lock; }

  std::string path() const;  // dir/state

  enum class Load { absent, loaded, refused };
  // refused: *why says what is wrong with the file and what to do.
  Load load(PersistedState* out, std::string* why) const;

  // Atomic replacement; false with *why (and errno's text) on an I/O error, *error (when given) its errno
  // (0 when the directory is no longer ours).
  bool save(const PersistedState& s, std::string* why, int* error = nullptr) const;

 private:
  std::string dir_;
  bool fsync_;
  const DirectoryLock* lock_ = nullptr;
};

// Writes `bytes` to dir/name atomically (temp, fsync, rename, fsync dir). Shared with the history's index.
bool write_file_atomically(const std::string& dir, const std::string& name, const std::string& bytes, bool fsync,
                           std::string* why, int* error = nullptr);
// fsync of a directory (after a rename or a new file in it).
bool sync_directory(const std::string& dir, std::string* why);

}  // namespace r2r::daemon
