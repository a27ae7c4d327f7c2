// Operating several relays: r2rctl's health, list and watch as scripts and probes use them, its checks of
// replies that are not r2rd's (a fake daemon on a socket greets like r2rd and then sends other types), the
// sanitising of what it prints; r2rd's Prometheus endpoint and its journal priorities.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <thread>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

// A socket that greets like r2rd and answers every request with `answer(request)` (a whole reply object), for
// as many connections as come, until destroyed.
class FakeR2rd {
 public:
  FakeR2rd(const fs::path& path, std::function<json(const json&)> answer, std::string greeting = "")
      : answer_(std::move(answer)),
        greeting_(greeting.empty() ? json{{"r2rd", "9.9"}, {"protocol", 1}, {"methods", json::array()}}.dump()
                                   : greeting) {
    fs::create_directories(path.parent_path());
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 8) != 0)
      throw std::runtime_error("FakeR2rd: bind " + path.string());
    thread_ = std::thread([this] { serve(); });
  }
  ~FakeR2rd() {
    stop_ = true;
    ::shutdown(fd_, SHUT_RDWR);
    thread_.join();
    ::close(fd_);
  }

 private:
  void serve() {
    while (!stop_) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const int c = ::accept(fd_, nullptr, nullptr);
      if (c < 0) continue;
      const std::string g = greeting_ + "\n";
      (void)::send(c, g.data(), g.size(), MSG_NOSIGNAL);
      std::string buf;
      char b[4096];
      for (;;) {
        timeval tv{2, 0};
        ::setsockopt(c, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
        const ssize_t n = ::recv(c, b, sizeof b, 0);
        if (n <= 0) break;
        buf.append(b, static_cast<std::size_t>(n));
        const auto nl = buf.find('\n');
        if (nl == std::string::npos) continue;
        const json req = json::parse(buf.substr(0, nl), nullptr, false);
        buf.erase(0, nl + 1);
        json reply = answer_(req);
        if (reply.is_object() && !reply.contains("id")) reply["id"] = req.is_object() ? req["id"] : json();
        const std::string out = reply.dump() + "\n";
        (void)::send(c, out.data(), out.size(), MSG_NOSIGNAL);
      }
      ::close(c);
    }
  }
  std::function<json(const json&)> answer_;
  std::string greeting_;
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class Fleet : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = config_from(source("configs/r2rd.yaml"), d_ / "r2rd.yaml",
                          {{"trigger: periodic", "trigger: manual"}, {"fsync: true", "fsync: false"}});
  }
  void TearDown() override {
    if (daemon_ && daemon_->process.alive()) {
      daemon_->process.signal(SIGTERM);
      EXPECT_EQ(daemon_->process.wait(10), 0) << daemon_->process.err();
    }
  }
  void start(const std::string& config = "") {
    daemon_ = std::make_unique<Daemon>(d_, config.empty() ? config_ : config);
    daemon_->start();
    ASSERT_TRUE(daemon_->ready()) << daemon_->process.err();
  }
  Finished ctl(std::vector<std::string> args) {
    std::vector<std::string> argv{exe("r2rctl")};
    argv.insert(argv.end(), args.begin(), args.end());
    return run(argv, d_.path());
  }
  Finished at(const fs::path& socket, std::vector<std::string> args) {
    args.insert(args.end(), {"--socket", socket.string()});
    return ctl(args);
  }
  // A real status of a running r2rd (after 2 operations), to alter.
  json real_status() {
    EXPECT_EQ(at(daemon_->control(), {"operate", "-n", "2"}).code, 0);
    const Finished s = at(daemon_->control(), {"status", "--json"});
    EXPECT_EQ(s.code, 0) << s.err;
    return json::parse(s.out);
  }

  TempDir d_;
  std::string config_;
  std::unique_ptr<Daemon> daemon_;
};

bool has_control_chars(const std::string& s) {
  for (char c : s)
    if ((static_cast<unsigned char>(c) < 0x20 && c != '\n') || c == 0x7f) return true;
  return false;
}

json result(const json& r) { return {{"result", r}}; }

std::size_t split_count(const std::string& text) { return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n')); }

// The operations the summary lines of a log count ("operations A..B (N in S s): ...").
int summarised(const std::string& log) {
  int n = 0;
  std::istringstream in(log);
  for (std::string l; std::getline(in, l);) {
    const auto at = l.find("info: operations ");
    const auto open = l.find(" (", at);
    if (at == std::string::npos || open == std::string::npos) continue;
    n += std::atoi(l.c_str() + open + 2);
  }
  return n;
}

int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

// GET path from 127.0.0.1:port: {status line, body}; {"", ""} when nothing answers.
std::pair<std::string, std::string> http_get(int port, const std::string& path) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return {};
  }
  const std::string req = "GET " + path + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  (void)::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
  std::string all;
  char b[8192];
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  for (ssize_t n; (n = ::recv(fd, b, sizeof b, 0)) > 0;) all.append(b, static_cast<std::size_t>(n));
  ::close(fd);
  const auto head_end = all.find("\r\n\r\n");
  if (head_end == std::string::npos) return {};
  return {all.substr(0, all.find("\r\n")), all.substr(head_end + 4)};
}

// The value of the sample line `name` (exactly, labels included) in an exposition, NaN when absent.
double sample(const std::string& text, const std::string& name) {
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);)
    if (l.rfind(name + " ", 0) == 0) return std::stod(l.substr(name.size() + 1));
  return std::nan("");
}

}  // namespace

TEST_F(Fleet, HealthSaysHowTheDaemonIs) {
  const Finished none = at(d_ / "nothing.sock", {"health"});
  EXPECT_EQ(none.code, 3) << none.out << none.err;
  EXPECT_EQ(none.out.rfind("not running: ", 0), 0u) << none.out;
  start();
  const Finished ok = at(daemon_->control(), {"health"});
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(ok.out.rfind("running: operation 0", 0), 0u) << ok.out;
  json st = real_status();
  struct Case {
    std::function<void(json&)> alter;
    int code;
    std::string word;
  };
  const std::vector<Case> cases{
      {[](json& s) { s["alarm"]["active"] = true, s["alarm"]["reason"] = "50 in a row"; }, 5, "alarm"},
      {[](json& s) { s["state"] = "not_saving", s["persistence"]["ok"] = false, s["persistence"]["error"] = "ENOSPC"; },
       6, "not_saving"},
      {[](json& s) { s["model_inadequate"]["active"] = true; }, 7, "model_inadequate"},
      {[](json& s) { s["state"] = "paused", s["paused"]["active"] = true; }, 0, "paused"},
      {[](json& s) { s["state"] = "stopping"; }, 3, "stopping"},
      // The alarm is said first when several apply.
      {[](json& s) { s["alarm"]["active"] = true, s["model_inadequate"]["active"] = true; }, 5, "alarm"},
  };
  for (const Case& c : cases) {
    json s = st;
    c.alter(s);
    FakeR2rd fake(d_ / "fake.sock", [&s](const json&) { return result(s); });
    const Finished h = at(d_ / "fake.sock", {"health"});
    EXPECT_EQ(h.code, c.code) << c.word << ": " << h.out << h.err;
    EXPECT_EQ(h.out.rfind(c.word + ": ", 0), 0u) << h.out;
    const Finished j = at(d_ / "fake.sock", {"health", "--json"});
    EXPECT_EQ(j.code, c.code);
    EXPECT_EQ(json::parse(j.out)["health"], c.word) << j.out;
    fs::remove(d_ / "fake.sock");
  }
}

TEST_F(Fleet, RepliesOfOtherTypesNameTheFieldAndNeverAbort) {
  start();
  const json st = real_status();
  struct Case {
    std::vector<std::string> args;
    json result;
    std::string field;
  };
  json wrong_pid = st;
  wrong_pid["pid"] = "41212";
  json wrong_flight = st;
  wrong_flight["plant"]["in_flight"] = json::array();
  json no_alarm = st;
  no_alarm.erase("alarm");
  json bad_record = st;
  bad_record["last"]["fallback"] = "yes";
  const std::vector<Case> cases{
      {{"status"}, wrong_pid, "pid is a string, expected an integer"},
      {{"status"}, wrong_flight, "plant.in_flight is an array"},
      {{"status"}, no_alarm, "alarm is missing"},
      {{"status"}, bad_record, "fallback is a string"},
      {{"status"}, json::array(), "expected an object"},
      {{"history"}, {{"operations", {{{"k", 1}, {"kind", 7}}}}}, "operations[0]: kind is an integer"},
      {{"params"}, {{"strategy", "x"}, {"mapping", "stops"}, {"R_hat", 1}, {"adapted", {1}}, {"theta_nominal", "x"}},
       "theta_nominal is a string"},
      {{"list"}, wrong_pid, "pid is a string"},
  };
  for (const Case& c : cases) {
    FakeR2rd fake(d_ / "run" / "fake" / "control.sock", [&c](const json&) { return result(c.result); });
    std::vector<std::string> args = c.args;
    if (args[0] == "list")
      args.insert(args.end(), {"--runtime-dir", (d_ / "run").string()});
    else
      args.insert(args.end(), {"--socket", (d_ / "run" / "fake" / "control.sock").string()});
    const Finished r = ctl(args);
    EXPECT_EQ(r.code, c.args[0] == "list" ? 1 : 4) << c.field << ": " << r.out << r.err;
    EXPECT_NE(r.err.find(c.field), std::string::npos) << r.err;
    fs::remove_all(d_ / "run");
  }
  // Not even a greeting of r2rd's.
  FakeR2rd other(d_ / "other.sock", [](const json&) { return json::object(); }, R"({"hello": "world"})");
  const Finished r = at(d_ / "other.sock", {"status"});
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_NE(r.err.find("does not greet like r2rd"), std::string::npos) << r.err;
  // An error reply whose message is a number.
  FakeR2rd odd(d_ / "odd.sock", [](const json&) { return json{{"error", {{"name", "X"}, {"message", 5}}}}; });
  const Finished e = at(d_ / "odd.sock", {"status"});
  EXPECT_EQ(e.code, 4) << e.err;
  EXPECT_NE(e.err.find("error.message is an integer"), std::string::npos) << e.err;
}

TEST_F(Fleet, ListShowsTheFleetAndSanitisesWhatItPrints) {
  // A real r2rd as instance "good" and, beside it, a fake one whose strings carry terminal escapes.
  const fs::path run_dir = d_ / "run";
  fs::create_directories(run_dir / "good");
  daemon_ = std::make_unique<Daemon>(d_, config_);
  daemon_->process.start({exe("r2rd"), "--config", config_, "--state-dir", (d_ / "state").string(), "--socket",
                          (run_dir / "good" / "control.sock").string()},
                         d_ / "r2rd.out", d_ / "r2rd.err");
  Control c;
  ASSERT_TRUE(c.connect(run_dir / "good" / "control.sock")) << daemon_->process.err();
  ASSERT_EQ(at(run_dir / "good" / "control.sock", {"operate", "-n", "3"}).code, 0);
  json st = json::parse(at(run_dir / "good" / "control.sock", {"status", "--json"}).out);
  st["strategy"]["id"] = "\x1b]0;owned\x07\x1b[2J";
  st["alarm"]["active"] = true;
  st["alarm"]["reason"] = "bad\x1b[31m";
  FakeR2rd fake(run_dir / "evil" / "control.sock", [&st](const json&) { return result(st); });

  const Finished l = ctl({"list", "--runtime-dir", run_dir.string()});
  EXPECT_EQ(l.code, 0) << l.err;
  EXPECT_FALSE(has_control_chars(l.out)) << l.out;
  EXPECT_NE(l.out.find("\\x1b"), std::string::npos) << l.out;
  const std::vector<std::string> header{"instance", "state", "alarm", "J (A^2 s)", "late", "errors", "operations"};
  for (const auto& h : header) EXPECT_NE(l.out.find(h), std::string::npos) << h << "\n" << l.out;
  std::istringstream rows(l.out);
  std::string head, evil, good;
  std::getline(rows, head);
  std::getline(rows, evil);
  std::getline(rows, good);
  EXPECT_EQ(evil.rfind("evil", 0), 0u) << l.out;
  EXPECT_NE(evil.find("YES"), std::string::npos) << evil;
  EXPECT_EQ(good.rfind("good", 0), 0u) << l.out;
  EXPECT_NE(good.find(" running "), std::string::npos) << good;
  EXPECT_NE(good.find(" no "), std::string::npos) << good;
  const json lj = json::parse(ctl({"list", "--runtime-dir", run_dir.string(), "--json"}).out);
  ASSERT_EQ(lj.size(), 2u);
  EXPECT_EQ(lj[1]["operations"], 3);
  EXPECT_EQ(lj[1]["alarm"], false);
  EXPECT_TRUE(lj[1]["J"].is_number());
  const Finished s = at(run_dir / "evil" / "control.sock", {"status"});
  EXPECT_EQ(s.code, 0) << s.err;
  EXPECT_FALSE(has_control_chars(s.out)) << s.out;
  daemon_->process.signal(SIGTERM);
  EXPECT_EQ(daemon_->process.wait(10), 0);
}

TEST_F(Fleet, ErrorsGoToStderrAndEmptyNamesAreUsageErrors) {
  start();
  const Finished r = at(daemon_->control(), {"resume", "--json"});  // not paused: BadState
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.out, "");
  const json e = json::parse(r.err);
  EXPECT_TRUE(e.contains("error")) << r.err;
  const Finished w = at(daemon_->control(), {"resume"});
  EXPECT_EQ(w.out, "");
  EXPECT_NE(w.err.find("not paused"), std::string::npos) << w.err;
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"-i", "", "status"}, {"--instance=", "status"}, {"--socket", "", "status"}}) {
    const Finished u = ctl(args);
    EXPECT_EQ(u.code, 2) << args[0] << ": " << u.out << u.err;
  }
}

TEST_F(Fleet, WatchSaysWhenTheDaemonStops) {
  start();
  Process watch;
  watch.start({exe("r2rctl"), "--socket", daemon_->control().string(), "watch"}, d_ / "watch.out", d_ / "watch.err");
  ASSERT_TRUE(wait_until([&] { return read_text(d_ / "watch.out").find("flags") != std::string::npos; }, 10));
  ASSERT_EQ(at(daemon_->control(), {"operate", "-n", "2"}).code, 0);
  ASSERT_TRUE(wait_until([&] { return split_count(read_text(d_ / "watch.out")) >= 3; }, 10));
  daemon_->process.signal(SIGTERM);
  EXPECT_EQ(daemon_->process.wait(10), 0);
  EXPECT_EQ(watch.wait(10), 3) << watch.err();
  EXPECT_NE(watch.err().find("after 2 operations: the daemon at"), std::string::npos) << watch.err();
}

TEST_F(Fleet, MetricsEndpointServesWhatStatusSays) {
  const int port = free_port();
  const std::string config =
      config_from(source("configs/r2rd.yaml"), d_ / "metrics.yaml",
                  {{"trigger: periodic", "trigger: manual"},
                   {"fsync: true", "fsync: false"},
                   {"    # listen: 127.0.0.1:9464", "    listen: 127.0.0.1:" + std::to_string(port)},
                   {"interval: 0.5 ", "interval: 0.05"}});
  start(config);
  ASSERT_EQ(at(daemon_->control(), {"operate", "-n", "4"}).code, 0);
  std::string text;
  ASSERT_TRUE(wait_until(
      [&] {
        text = http_get(port, "/metrics").second;
        return sample(text, "r2r_operations_durable") == 4.0;
      },
      10))
      << text;
  EXPECT_EQ(sample(text, "r2r_alarm"), 0.0);
  EXPECT_EQ(sample(text, "r2r_state{state=\"running\"}"), 1.0);
  EXPECT_EQ(sample(text, "r2r_operations_total{kind=\"planned\"}") + sample(text, "r2r_operations_total{kind=\"late\"}"),
            4.0) << text;
  EXPECT_EQ(sample(text, "r2r_j_count"), 4.0);
  EXPECT_EQ(sample(text, "r2r_j_bucket{le=\"+Inf\"}"), 4.0);
  EXPECT_NE(text.find("r2r_info{version=\""), std::string::npos);
  EXPECT_NE(text.find("strategy=\"nelder_mead\""), std::string::npos);
  EXPECT_NE(text.find("# TYPE r2r_capture_to_profile_seconds histogram"), std::string::npos);
  EXPECT_EQ(http_get(port, "/nothing").first.find("404") != std::string::npos, true);

  // The same port for a second r2rd: refused at the start with the key (exit 5, in use).
  TempDir other;
  const std::string c2 = config_from(source("configs/r2rd.yaml"), other / "r2rd.yaml",
                                     {{"    # listen: 127.0.0.1:9464", "    listen: 127.0.0.1:" + std::to_string(port)}});
  const Finished second = run({exe("r2rd"), "--config", c2, "--state-dir", (other / "state").string(), "--socket",
                               (other / "control.sock").string()},
                              other.path());
  EXPECT_EQ(second.code, 5) << second.err;
  EXPECT_NE(second.err.find("daemon.metrics.listen: cannot listen on 127.0.0.1:" + std::to_string(port)),
            std::string::npos)
      << second.err;
  // A malformed address is a config error with its line.
  const std::string c3 = config_from(source("configs/r2rd.yaml"), other / "bad.yaml",
                                     {{"    # listen: 127.0.0.1:9464", "    listen: 127.0.0.1"}});
  const Finished bad = run({exe("r2rd"), "--config", c3, "--check"}, other.path());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("daemon.metrics.listen"), std::string::npos) << bad.err;
}

TEST_F(Fleet, JournalLinesHavePrioritiesAndOperationsAreSummarised) {
  // stderr is the journal when JOURNAL_STREAM names it (device:inode): here a file standing in for it.
  const std::string config =
      config_from(source("configs/r2rd.yaml"), d_ / "journal.yaml",
                  {{"trigger: periodic", "trigger: manual"},
                   {"fsync: true", "fsync: false"},
                   {"summary_interval: 60", "summary_interval: 0.2"}});
  daemon_ = std::make_unique<Daemon>(d_, config);
  write_text(d_ / "r2rd.err", "");
  struct stat st {};
  ASSERT_EQ(::stat((d_ / "r2rd.err").c_str(), &st), 0);
  const std::string stream = std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
  ::setenv("JOURNAL_STREAM", stream.c_str(), 1);
  daemon_->start();
  ::unsetenv("JOURNAL_STREAM");
  ASSERT_TRUE(daemon_->ready()) << daemon_->process.err();
  ASSERT_EQ(at(daemon_->control(), {"operate", "-n", "5"}).code, 0);
  ASSERT_TRUE(wait_until([&] { return summarised(daemon_->process.err()) == 5; }, 10)) << daemon_->process.err();
  // An error: a reload of a broken config is refused, at priority 3.
  write_text(config, "timeline: [\n");
  daemon_->process.signal(SIGHUP);
  ASSERT_TRUE(wait_until([&] { return daemon_->process.err().find("<3>error: reload refused") != std::string::npos; }, 10))
      << daemon_->process.err();
  daemon_->process.signal(SIGTERM);
  EXPECT_EQ(daemon_->process.wait(10), 0);
  const std::string log = daemon_->process.err();
  std::istringstream in(log);
  int lines = 0;
  for (std::string l; std::getline(in, l); ++lines) {
    EXPECT_TRUE(l.size() > 3 && l[0] == '<' && l[2] == '>' && l[1] >= '2' && l[1] <= '7') << l;
    EXPECT_EQ(l.find("operation 3 planned"), std::string::npos) << "a line per operation under the journal: " << l;
    EXPECT_EQ(l.find('{'), std::string::npos) << "JSON in the journal: " << l;
  }
  EXPECT_GT(lines, 2);
  EXPECT_NE(log.find("<6>info: r2rd "), std::string::npos) << log;
}
