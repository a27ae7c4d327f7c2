// Helpers for the daemon tests: real processes (r2rd, r2r-fake-driver, r2rctl) in a temporary directory,
// and a control-socket client. The tests drive the binaries exactly as an operator or a driver would.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace r2r::daemon_test {

namespace fs = std::filesystem;
using nlohmann::json;

inline std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

inline bool wait_until(const std::function<bool()>& pred, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return pred();
}

// A scratch directory on tmpfs when there is one (the tests persist thousands of records).
class TempDir {
 public:
  // on_disk: a real file system, where fsync costs what it costs (the crash test wants that).
  explicit TempDir(bool on_disk = false) {
    const fs::path base = !on_disk && fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    std::string t = (base / "r2rd-test-XXXXXX").string();
    if (::mkdtemp(t.data()) == nullptr) throw std::runtime_error("mkdtemp");
    path_ = t;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }
  fs::path operator/(const std::string& s) const { return path_ / s; }

 private:
  fs::path path_;
};

// A child process with stdout and stderr in files.
class Process {
 public:
  Process() = default;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      int st = 0;
      ::waitpid(pid_, &st, 0);
    }
  }

  void start(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err) {
    out_ = out;
    err_ = err;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    reaped_ = false;
    const int r = posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (r != 0) throw std::runtime_error("posix_spawn " + argv[0] + ": " + std::strerror(r));
  }
  pid_t pid() const { return pid_; }
  bool alive() {
    if (pid_ <= 0 || reaped_) return false;
    int st = 0;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      reaped_ = true;
      status_ = st;
      return false;
    }
    return true;
  }
  void signal(int sig) const {
    if (pid_ > 0 && !reaped_) ::kill(pid_, sig);
  }
  // Exit code, 128 + signal when killed, -1 on timeout (still running).
  int wait(double timeout_s) {
    if (!wait_until([this] { return !alive(); }, timeout_s)) return -1;
    if (WIFEXITED(status_)) return WEXITSTATUS(status_);
    if (WIFSIGNALED(status_)) return 128 + WTERMSIG(status_);
    return -1;
  }
  std::string out() const { return read_text(out_); }
  std::string err() const { return read_text(err_); }

 private:
  pid_t pid_ = -1;
  bool reaped_ = true;
  int status_ = 0;
  fs::path out_, err_;
};

// Runs a command to completion: {exit code, stdout, stderr}.
struct Finished {
  int code = -1;
  std::string out, err;
};
inline Finished run(const std::vector<std::string>& argv, const fs::path& dir, double timeout_s = 30) {
  static int n = 0;
  const fs::path out = dir / ("run-" + std::to_string(++n) + ".out"), err = dir / ("run-" + std::to_string(n) + ".err");
  Process p;
  p.start(argv, out, err);
  Finished r;
  r.code = p.wait(timeout_s);
  r.out = p.out();
  r.err = p.err();
  return r;
}

// A control-socket connection: the greeting, requests, events.
class Control {
 public:
  ~Control() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool connect(const fs::path& path, double timeout_s = 5) {
    return wait_until(
        [&] {
          sockaddr_un a{};
          a.sun_family = AF_UNIX;
          std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
          const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
          if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
            ::close(fd);
            return false;
          }
          fd_ = fd;
          std::string g;
          if (!line(&g, 5)) return false;
          greeting_ = json::parse(g, nullptr, false);
          return true;
        },
        timeout_s);
  }
  const json& greeting() const { return greeting_; }
  void send_raw(const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return;
      done += static_cast<std::size_t>(n);
    }
  }
  // End of stream towards the daemon; replies can still be read.
  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }
  bool line(std::string* out, double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (;;) {
      const auto nl = buf_.find('\n');
      if (nl != std::string::npos) {
        *out = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return true;
      }
      if (std::chrono::steady_clock::now() > end) return false;
      char b[65536];
      timeval tv{0, 50000};
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n == 0) return false;
      if (n > 0) buf_.append(b, static_cast<std::size_t>(n));
    }
  }
  // True once the daemon has closed this connection (whatever it sent before is read and dropped); false if it
  // is still open after timeout_s.
  bool closed_by_peer(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      char b[4096];
      timeval tv{0, 50000};
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR)) return true;
    }
    return false;
  }
  // The next line that is a reply (has "id"), skipping events.
  json reply(double timeout_s = 10) {
    std::string l;
    while (line(&l, timeout_s)) {
      json j = json::parse(l, nullptr, false);
      if (j.is_object() && j.contains("id")) return j;
      events_.push_back(j);
    }
    return json();
  }
  json call(const std::string& method, const json& params = json::object(), double timeout_s = 10) {
    send_raw(json{{"id", ++id_}, {"method", method}, {"params", params}}.dump() + "\n");
    return reply(timeout_s);
  }
  json result(const std::string& method, const json& params = json::object(), double timeout_s = 10) {
    const json r = call(method, params, timeout_s);
    EXPECT_TRUE(r.contains("result")) << method << " " << params.dump() << " -> " << r.dump();
    return r.contains("result") ? r["result"] : json();
  }
  std::vector<json>& events() { return events_; }

 private:
  int fd_ = -1;
  std::string buf_;
  json greeting_;
  int id_ = 0;
  std::vector<json> events_;
};

inline std::string exe(const char* name) { return std::string(R2R_BINARY_DIR) + "/bin/" + name; }
inline fs::path source(const std::string& rel) { return fs::path(R2R_SOURCE_DIR) / rel; }

// The history on disk, all segments, oldest first.
inline std::vector<json> history_on_disk(const fs::path& state_dir) {
  std::vector<fs::path> files;
  if (fs::exists(state_dir / "history"))
    for (const auto& e : fs::directory_iterator(state_dir / "history"))
      if (e.path().extension() == ".jsonl") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<json> out;
  for (const auto& f : files) {
    std::istringstream in(read_text(f));
    for (std::string l; std::getline(in, l);) out.push_back(json::parse(l));
  }
  return out;
}

// Asserts that the records are operations first..first+n-1, each once.
inline ::testing::AssertionResult contiguous(const std::vector<json>& h, std::int64_t first = 1) {
  for (std::size_t k = 0; k < h.size(); ++k)
    if (h[k]["k"].get<std::int64_t>() != first + static_cast<std::int64_t>(k))
      return ::testing::AssertionFailure() << "record " << k << " is operation " << h[k]["k"] << ", expected "
                                           << first + static_cast<std::int64_t>(k);
  return ::testing::AssertionSuccess();
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// A daemon in a scratch directory with its sockets there.
struct Daemon {
  Daemon(TempDir& d, std::string c) : dir(d), config(std::move(c)) {}
  TempDir& dir;
  std::string config;
  Process process;
  fs::path state() const { return dir / "state"; }
  fs::path control() const { return dir / "control.sock"; }
  fs::path driver() const { return dir / "driver.sock"; }

  std::vector<std::string> argv(const std::vector<std::string>& extra) const {
    std::vector<std::string> a{exe("r2rd"), "--config", config, "--state-dir", state().string(), "--socket",
                               control().string(), "--driver-socket", driver().string()};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  void start(const std::vector<std::string>& extra = {}) {
    process.start(argv(extra), dir / "r2rd.out", dir / "r2rd.err");
  }
  // Started and answering on its control socket.
  bool ready(double timeout_s = 10) {
    Control c;
    return c.connect(control(), timeout_s);
  }
};

// daemon.adaptation.budget long enough that every answer of a working strategy is in time on any machine, for
// tests whose verdict is "each operation played the strategy's ask" (a config_from replacement). The deadline
// itself is tested with a strategy held at a known point (plugin_fault_test.cpp), counting operations.
inline const std::pair<std::string, std::string> kPatient{"budget: 0.001 ", "budget: 60    "};

// A config file: the shipped one with `replace` applied (pairs of exact substrings).
inline std::string config_from(const fs::path& shipped, const fs::path& out,
                               const std::vector<std::pair<std::string, std::string>>& replace) {
  std::string text = read_text(shipped);
  for (const auto& [from, to] : replace) {
    const auto at = text.find(from);
    if (at == std::string::npos) throw std::runtime_error("config_from: '" + from + "' not in " + shipped.string());
    text.replace(at, from.size(), to);
  }
  write_text(out, text);
  return out.string();
}

}  // namespace r2r::daemon_test
