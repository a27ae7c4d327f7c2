#include "state_store.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "crc32.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {

constexpr const char* kMagic = "r2rd-state";

// Strategy state bytes are opaque: kept as text when they are printable (the first-party plugins' are, and a
// person debugging a restart can read them), as hex otherwise.
bool printable(const std::string& s) {
  for (unsigned char c : s)
    if (!(c == '\n' || c == '\t' || (c >= 0x20 && c < 0x7f))) return false;
  return true;
}

std::string to_hex(const std::string& s) {
  static const char* digits = "0123456789abcdef";
  std::string h;
  h.reserve(2 * s.size());
  for (unsigned char c : s) {
    h += digits[c >> 4];
    h += digits[c & 15];
  }
  return h;
}

bool from_hex(const std::string& h, std::string* out) {
  if (h.size() % 2) return false;
  auto nib = [](char c) -> int {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    return -1;
  };
  out->clear();
  for (std::size_t k = 0; k < h.size(); k += 2) {
    const int a = nib(h[k]), b = nib(h[k + 1]);
    if (a < 0 || b < 0) return false;
    *out += static_cast<char>(a << 4 | b);
  }
  return true;
}

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double number_of(const json& j) { return j.is_number() ? j.get<double>() : std::nan(""); }

std::string errno_text() { return std::strerror(errno); }

}  // namespace

json to_json(const Counters& c) {
  return {{"fallbacks", c.fallbacks},       {"late", c.late},
          {"paused", c.paused},             {"safe", c.safe},
          {"not_closed", c.not_closed},     {"failures", c.failures},
          {"strategy_errors", c.strategy_errors}, {"unknown_profile", c.unknown_profile},
          {"clipped_operations", c.clipped_operations}, {"R_hat_rejected", c.R_hat_rejected},
          {"R_hat_disputed", c.R_hat_disputed},
          {"late_answers", c.late_answers},           {"deadline_missed", c.deadline_missed}};
}

bool from_json(const json& j, Counters* c) {
  if (!j.is_object()) return false;
  try {
    c->fallbacks = j.at("fallbacks").get<std::int64_t>();
    c->late = j.at("late").get<std::int64_t>();
    c->paused = j.at("paused").get<std::int64_t>();
    c->safe = j.at("safe").get<std::int64_t>();
    c->not_closed = j.at("not_closed").get<std::int64_t>();
    c->failures = j.at("failures").get<std::int64_t>();
    c->strategy_errors = j.at("strategy_errors").get<std::int64_t>();
    c->unknown_profile = j.at("unknown_profile").get<std::int64_t>();
    c->clipped_operations = j.at("clipped_operations").get<std::int64_t>();
    c->R_hat_rejected = j.value("R_hat_rejected", std::int64_t{0});  // absent in states of r2rd 0.1.0
    c->R_hat_disputed = j.value("R_hat_disputed", std::int64_t{0});  // absent before the capture's R̂ check
    c->late_answers = j.value("late_answers", std::int64_t{0});      // absent before the adaptation budget
    c->deadline_missed = j.value("deadline_missed", std::int64_t{0});
  } catch (const json::exception&) {
    return false;
  }
  return true;
}

json strategy_spec_json(const StrategySpec& s) {
  return {{"id", s.id},
          {"options", s.options_yaml},
          {"adapted", s.adapted},
          {"bounds", {s.bound_lower, s.bound_upper}},
          {"initial_step", s.initial_step}};
}

bool strategy_spec_from_json(const json& j, StrategySpec* s) {
  try {
    s->id = j.at("id").get<std::string>();
    s->options_yaml = j.at("options").get<std::string>();
    s->adapted = j.at("adapted").get<std::vector<int>>();
    const auto b = j.at("bounds").get<std::vector<double>>();
    if (b.size() != 2) return false;
    s->bound_lower = b[0];
    s->bound_upper = b[1];
    s->initial_step = j.at("initial_step").get<double>();
  } catch (const json::exception&) {
    return false;
  }
  return true;
}

bool same_strategy(const StrategySpec& a, const StrategySpec& b) {
  return a.id == b.id && a.options_yaml == b.options_yaml && a.adapted == b.adapted &&
         a.bound_lower == b.bound_lower && a.bound_upper == b.bound_upper && a.initial_step == b.initial_step;
}

std::string encode_state(const PersistedState& s) {
  json j;
  j["operations"] = s.operations;
  j["R_hat"] = number_or_null(s.R_hat);
  j["planned_R_hat"] = number_or_null(s.planned_R_hat);
  j["power_up_R_hat"] = number_or_null(s.power_up_R_hat);
  j["paused"] = s.paused;
  j["paused_since"] = s.paused_since;
  j["strategy"] = strategy_spec_json(s.strategy);
  j["config_strategy"] = strategy_spec_json(s.config_strategy);
  j["problem_fingerprint"] = s.problem_fingerprint;
  j["strategy_version"] = s.strategy_version;
  const bool text = printable(s.strategy_state);
  j["strategy_state"] = {{"encoding", text ? "text" : "hex"},
                         {"bytes", text ? s.strategy_state : to_hex(s.strategy_state)}};
  j["strategy_untold"] = s.strategy_untold;
  j["counters"] = to_json(s.counters);
  j["consecutive_failures"] = s.consecutive_failures;
  j["alarm"] = s.alarm;
  j["alarm_reason"] = s.alarm_reason;
  if (s.last_used) {
    json t = json::array();
    for (double v : s.last_used->v) t.push_back(v);
    j["last_used"] = t;
  } else {
    j["last_used"] = nullptr;
  }
  j["daemon_version"] = s.daemon_version;
  j["saved_at"] = s.saved_at;
  const std::string payload = j.dump(1);
  char header[96];
  std::snprintf(header, sizeof header, "%s %d %zu %08x\n", kMagic, kStateFormat, payload.size(),
                crc32_of(payload.data(), payload.size()));
  return header + payload;
}

bool decode_state(const std::string& bytes, PersistedState* out, std::string* why) {
  const auto nl = bytes.find('\n');
  const std::string first = bytes.substr(0, std::min<std::size_t>(nl, 80));
  if (nl == std::string::npos || bytes.compare(0, std::strlen(kMagic) + 1, std::string(kMagic) + " ") != 0) {
    *why = "not an r2rd state file (it starts with '" + first + "', expected '" + kMagic + " " +
           std::to_string(kStateFormat) + " ...')";
    return false;
  }
  std::istringstream h(bytes.substr(0, nl));
  std::string magic;
  int format = 0;
  std::size_t length = 0;
  std::string crc_hex;
  if (!(h >> magic >> format >> length >> crc_hex) || crc_hex.size() != 8) {
    *why = "the header line '" + first + "' is malformed";
    return false;
  }
  if (format != kStateFormat) {
    *why = "state format " + std::to_string(format) + " (this r2rd reads format " + std::to_string(kStateFormat) +
           ")";
    return false;
  }
  const std::string payload = bytes.substr(nl + 1);
  if (payload.size() != length) {
    *why = "truncated or padded: the header announces " + std::to_string(length) + " bytes of payload, the file has " +
           std::to_string(payload.size());
    return false;
  }
  char computed[9];
  std::snprintf(computed, sizeof computed, "%08x", crc32_of(payload.data(), payload.size()));
  if (crc_hex != computed) {
    *why = "checksum mismatch (stored " + crc_hex + ", computed " + computed + "): the file is corrupt";
    return false;
  }
  try {
    const json j = json::parse(payload);
    PersistedState s;
    s.operations = j.at("operations").get<std::int64_t>();
    s.R_hat = number_of(j.at("R_hat"));
    s.planned_R_hat = number_of(j.at("planned_R_hat"));
    // Both absent in the states of r2rd 0.1.0: the reference R̂ is then the latest one, and it was not paused.
    s.power_up_R_hat = j.contains("power_up_R_hat") ? number_of(j.at("power_up_R_hat")) : s.R_hat;
    s.paused = j.contains("paused") && j.at("paused").get<bool>();
    s.paused_since = j.contains("paused_since") ? j.at("paused_since").get<double>() : 0.0;
    if (!strategy_spec_from_json(j.at("strategy"), &s.strategy) ||
        !strategy_spec_from_json(j.at("config_strategy"), &s.config_strategy))
      throw std::runtime_error("bad strategy section");
    s.problem_fingerprint = j.at("problem_fingerprint").get<std::string>();
    s.strategy_version = j.at("strategy_version").get<std::string>();
    const json& st = j.at("strategy_state");
    const std::string enc = st.at("encoding").get<std::string>();
    const std::string b = st.at("bytes").get<std::string>();
    if (enc == "text")
      s.strategy_state = b;
    else if (enc != "hex" || !from_hex(b, &s.strategy_state))
      throw std::runtime_error("bad strategy_state encoding");
    // Absent before the adaptation budget, when the state was always saved right after the last tell.
    s.strategy_untold = j.contains("strategy_untold") ? j.at("strategy_untold").get<std::int64_t>() : 0;
    if (!from_json(j.at("counters"), &s.counters)) throw std::runtime_error("bad counters");
    s.consecutive_failures = j.at("consecutive_failures").get<int>();
    s.alarm = j.at("alarm").get<bool>();
    s.alarm_reason = j.at("alarm_reason").get<std::string>();
    if (!j.at("last_used").is_null()) {
      const auto t = j.at("last_used").get<std::vector<double>>();
      // θ1..θ9 in a state written before the extended model (θ10 = 0 there), θ1..θ10 since.
      if (t.size() != Theta::kSize && t.size() != Theta::kSize - 1) throw std::runtime_error("bad last_used");
      Theta th;
      for (std::size_t k = 0; k < t.size(); ++k) th.v[k] = t[k];
      s.last_used = th;
    }
    s.daemon_version = j.at("daemon_version").get<std::string>();
    s.saved_at = j.at("saved_at").get<double>();
    if (s.operations < 0) throw std::runtime_error("negative operation count");
    *out = std::move(s);
  } catch (const std::exception& e) {
    *why = std::string("the checksum is right but the content is not an r2rd state (") + e.what() + ")";
    return false;
  }
  return true;
}

StateStore::StateStore(std::string dir, bool fsync) : dir_(std::move(dir)), fsync_(fsync) {}

std::string StateStore::path() const { return dir_ + "/state"; }

StateStore::Load StateStore::load(PersistedState* out, std::string* why) const {
  struct stat st {};
  if (::lstat(path().c_str(), &st) != 0 && errno == ENOENT) return Load::absent;
  std::ifstream in(path(), std::ios::binary);
  if (!in) {
    *why = "cannot read " + path() + ": " + errno_text();
    return Load::refused;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  std::string reason;
  if (!decode_state(ss.str(), out, &reason)) {
    *why = path() + ": " + reason;
    return Load::refused;
  }
  return Load::loaded;
}

bool sync_directory(const std::string& dir, std::string* why) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return *why = "cannot open " + dir + ": " + errno_text(), false;
  const bool ok = ::fsync(fd) == 0;
  if (!ok) *why = "fsync " + dir + ": " + errno_text();
  ::close(fd);
  return ok;
}

bool write_file_atomically(const std::string& dir, const std::string& name, const std::string& bytes, bool fsync,
                           std::string* why, int* error) {
  const std::string tmp = dir + "/." + name + ".tmp";
  const std::string dst = dir + "/" + name;
  const auto fail = [&](const std::string& what, int fd) {
    const int e = errno;
    *why = what + ": " + std::strerror(e);
    if (error != nullptr) *error = e;
    if (fd >= 0) ::close(fd);
    ::unlink(tmp.c_str());
    return false;
  };
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) return fail("cannot create " + tmp, -1);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n == 0) errno = ENOSPC;  // a regular file writes nothing only when there is no room
    if (n <= 0) return fail("write " + tmp, fd);
    done += static_cast<std::size_t>(n);
  }
  if (fsync && ::fsync(fd) != 0) return fail("fsync " + tmp, fd);
  ::close(fd);
  if (::rename(tmp.c_str(), dst.c_str()) != 0) return fail("rename " + tmp + " -> " + dst, -1);
  if (!fsync || sync_directory(dir, why)) return true;
  if (error != nullptr) *error = EIO;
  return false;
}

bool StateStore::save(const PersistedState& s, std::string* why, int* error) const {
  if (error != nullptr) *error = 0;
  if (lock_ != nullptr && !lock_->still_ours(why)) return false;
  return write_file_atomically(dir_, "state", encode_state(s), fsync_, why, error);
}

DirectoryLock::~DirectoryLock() {
  if (fd_ >= 0) ::close(fd_);
}

DirectoryLock::Acquire DirectoryLock::acquire(const std::string& dir, std::string* why) {
  // Read-only: flock needs no write access, and nothing open for writing stops an operator from remounting the
  // state directory read-only.
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return *why = "cannot open the state directory " + dir + ": " + errno_text(), Acquire::failed;
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    *why = "cannot stat the state directory " + dir + ": " + errno_text();
    ::close(fd);
    return Acquire::failed;
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const bool busy = errno == EWOULDBLOCK;
    *why = busy ? "another r2rd is using the state directory " + dir + " (it holds the directory's lock)"
                : "cannot lock the state directory " + dir + ": " + errno_text();
    ::close(fd);
    return busy ? Acquire::in_use : Acquire::failed;
  }
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
  dir_ = dir;
  dev_ = st.st_dev;
  ino_ = st.st_ino;
  return Acquire::held;
}

bool DirectoryLock::still_ours(std::string* why) const {
  struct stat st {};
  if (::stat(dir_.c_str(), &st) != 0) {
    const std::string e = errno_text();
    *why = "the state directory " + dir_ + " is gone (" + e +
           "): it was removed or renamed while r2rd ran; nothing is saved until r2rd is restarted on it";
    return false;
  }
  if (st.st_dev != dev_ || st.st_ino != ino_) {
    *why = "the state directory " + dir_ +
           " is no longer the directory this r2rd locked (it was removed or renamed and the path re-created; "
           "another r2rd may be using it): nothing is saved, to keep two daemons from writing one history";
    return false;
  }
  return true;
}

}  // namespace r2r::daemon
