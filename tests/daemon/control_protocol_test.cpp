// The control protocol against a corpus of malformed, oversized and out-of-order requests: every line gets a
// reply with a stable error name, the daemon never crashes, and a slow subscriber never blocks it. The socket
// file is mode 0660.
#include <sys/stat.h>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

class ControlProtocol : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = config_from(source("configs/r2rd.yaml"), d_ / "r2rd.yaml",
                          {{"event_queue: 256 ", "event_queue: 8 "}, {"max_clients: 16", "max_clients: 6"},
                           {"max_subscribers: 8", "max_subscribers: 2"}, {"max_pending: 16", "max_pending: 2"},
                           {"fsync: true ", "fsync: false"},
                           kPatient});  // a strategy change takes effect at the next operation, not a later one
    daemon_ = std::make_unique<Daemon>(d_, config_);
    daemon_->start({"--trigger", "manual"});
    ASSERT_TRUE(c_.connect(daemon_->control())) << daemon_->process.err();
  }
  void TearDown() override {
    ASSERT_TRUE(daemon_->process.alive()) << "r2rd died:\n" << daemon_->process.err();
    daemon_->process.signal(SIGTERM);
    EXPECT_EQ(daemon_->process.wait(10), 0) << daemon_->process.err();
  }
  // The error name the daemon answers `line` with ("" when it succeeded).
  std::string error_of(const std::string& line) {
    c_.send_raw(line + "\n");
    const json r = c_.reply();
    EXPECT_FALSE(r.is_null()) << "no reply to " << line;
    if (r.contains("result")) return "";
    return r["error"]["name"].get<std::string>();
  }
  TempDir d_;
  std::string config_;
  std::unique_ptr<Daemon> daemon_;
  Control c_;
};

}  // namespace

TEST_F(ControlProtocol, GreetingAndSocketMode) {
  const json& g = c_.greeting();
  EXPECT_EQ(g["protocol"], 1);
  EXPECT_EQ(g["r2rd"], R2R_VERSION_TEST);
  EXPECT_EQ(g["plant"], "sim");
  for (const char* m : {"status", "params", "history", "strategy.select", "pause", "resume", "operate", "reset",
                        "save", "subscribe"})
    EXPECT_NE(std::find(g["methods"].begin(), g["methods"].end(), m), g["methods"].end()) << m;
  EXPECT_EQ(g["allowed"], g["methods"]) << "the daemon's own user may call every method";
  struct stat st {};
  ASSERT_EQ(::stat(daemon_->control().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
}

TEST_F(ControlProtocol, MalformedRequestsGetStableErrorNames) {
  const std::vector<std::pair<std::string, std::string>> corpus{
      {"not json at all", "InvalidRequest"},
      {"{\"method\": \"status\"", "InvalidRequest"},
      {"[1, 2, 3]", "InvalidRequest"},
      {"42", "InvalidRequest"},
      {"{}", "InvalidRequest"},
      {"{\"id\": 1}", "InvalidRequest"},
      {"{\"method\": 5}", "InvalidRequest"},
      {"{\"method\": null}", "InvalidRequest"},
      {"{\"method\": \"status\", \"params\": [1]}", "InvalidRequest"},
      {"{\"method\": \"status\", \"params\": \"x\"}", "InvalidRequest"},
      {"{\"method\": \"status\", \"extra\": 1}", "InvalidRequest"},
      {"{\"id\": {\"a\": 1}, \"method\": \"status\"}", "InvalidRequest"},
      {"{\"id\": [1], \"method\": \"status\"}", "InvalidRequest"},
      {"\xff\xfe\x00garbage\x01", "InvalidRequest"},
      {"{\"method\": \"\xff\xfe\"}", "InvalidRequest"},
      {"{\"method\": \"\"}", "MethodNotFound"},
      {"{\"method\": \"shutdown\"}", "MethodNotFound"},
      {"{\"method\": \"STATUS\"}", "MethodNotFound"},
      {"{\"method\": \"status\", \"params\": {\"verbose\": true}}", "InvalidParameter"},
      {"{\"method\": \"history\", \"params\": {\"n\": -1}}", "InvalidParameter"},
      {"{\"method\": \"history\", \"params\": {\"n\": 1e9}}", "InvalidParameter"},
      {"{\"method\": \"history\", \"params\": {\"n\": \"ten\"}}", "InvalidParameter"},
      {"{\"method\": \"history\", \"params\": {\"n\": 2.5}}", "InvalidParameter"},
      {"{\"method\": \"operate\", \"params\": {\"n\": 0}}", "InvalidParameter"},
      {"{\"method\": \"operate\", \"params\": {\"wait\": \"yes\"}}", "InvalidParameter"},
      {"{\"method\": \"reset\", \"params\": {\"strategy\": 1}}", "InvalidParameter"},
      {"{\"method\": \"strategy.select\"}", "InvalidParameter"},
      {"{\"method\": \"strategy.select\", \"params\": {\"id\": 3}}", "InvalidParameter"},
      {"{\"method\": \"strategy.select\", \"params\": {\"id\": \"nelder_mead\", \"options\": 3}}", "InvalidParameter"},
      {"{\"method\": \"strategy.select\", \"params\": {\"id\": \"no_such_plugin\"}}", "PluginError"},
      {"{\"method\": \"strategy.select\", \"params\": {\"id\": \"nelder_mead\", \"options\": {\"bogus\": 1}}}",
       "PluginError"},
      {"{\"method\": \"subscribe\", \"params\": {\"events\": [\"nope\"]}}", "InvalidParameter"},
      {"{\"method\": \"subscribe\", \"params\": {\"events\": \"operation\"}}", "InvalidParameter"},
      {"{\"method\": \"save\", \"params\": {\"now\": true}}", "InvalidParameter"},
      // Numbers beyond a double are refused by the parser with an exception of their own (out_of_range).
      {"{\"id\": 1e400, \"method\": \"status\"}", "InvalidRequest"},
      {"{\"method\": \"history\", \"params\": {\"n\": -1e400}}", "InvalidRequest"},
  };
  for (const auto& [line, name] : corpus) EXPECT_EQ(error_of(line), name) << line;
  // NUL bytes inside a line.
  c_.send_raw(std::string("{\"method\": \"sta\0tus\"}\n", 22));
  EXPECT_TRUE(c_.reply().contains("error"));
  // The id is echoed, whatever its type.
  c_.send_raw("{\"id\": \"abc\", \"method\": \"nope\"}\n");
  EXPECT_EQ(c_.reply()["id"], "abc");
  c_.send_raw("{\"id\": 7.5, \"method\": \"status\"}\n");
  EXPECT_EQ(c_.reply()["id"], 7.5);
  // Blank lines are ignored; several requests in one write are answered in order.
  c_.send_raw("\n\r\n{\"id\": 1, \"method\": \"params\"}\n{\"id\": 2, \"method\": \"status\"}\n");
  EXPECT_EQ(c_.reply()["id"], 1);
  EXPECT_EQ(c_.reply()["id"], 2);
}

TEST_F(ControlProtocol, AClientThatShutsDownItsSideStillGetsItsReplies) {
  // As `printf '{"method":"status"}\n' | socat - UNIX-CONNECT:...` does: requests, then end of stream.
  Control c;
  ASSERT_TRUE(c.connect(daemon_->control()));
  c.send_raw("{\"id\": 1, \"method\": \"params\"}\n{\"id\": 2, \"method\": \"status\"}\n");
  c.shutdown_write();
  const json first = c.reply();
  const json second = c.reply();
  EXPECT_EQ(first["id"], 1) << first.dump();
  EXPECT_TRUE(first.contains("result")) << first.dump();
  EXPECT_EQ(second["id"], 2) << second.dump();
  EXPECT_TRUE(second.contains("result")) << second.dump();
}

TEST_F(ControlProtocol, OutOfOrderRequestsAreBadState) {
  EXPECT_EQ(error_of("{\"method\": \"resume\"}"), "BadState");  // not paused
  EXPECT_EQ(error_of("{\"method\": \"pause\"}"), "");
  EXPECT_EQ(error_of("{\"method\": \"pause\"}"), "BadState");
  EXPECT_EQ(error_of("{\"method\": \"operate\"}"), "BadState");  // paused
  EXPECT_EQ(error_of("{\"method\": \"resume\"}"), "");
  EXPECT_EQ(error_of("{\"method\": \"operate\", \"params\": {\"n\": 3}}"), "");
  EXPECT_EQ(error_of("{\"method\": \"reset\"}"), "");  // no alarm: harmless
  EXPECT_EQ(error_of("{\"method\": \"save\"}"), "");
  EXPECT_EQ(error_of("{\"method\": \"strategy.select\", \"params\": {\"id\": \"r2r_dm\", \"options\": {\"impact\": \"first\"}}}"), "");
  const json st = c_.result("status");
  ASSERT_EQ(st["strategy"]["pending"].size(), 1u);  // takes effect at the next boundary
  EXPECT_EQ(error_of("{\"method\": \"operate\", \"params\": {\"n\": 2}}"), "");
  EXPECT_EQ(c_.result("status")["strategy"]["id"], "r2r_dm");
  EXPECT_EQ(error_of("{\"method\": \"subscribe\"}"), "");
  EXPECT_EQ(error_of("{\"method\": \"subscribe\"}"), "BadState");  // already
  EXPECT_EQ(c_.result("status")["operations"]["durable"], 5);
}

TEST_F(ControlProtocol, OversizedLinesGetAnErrorAndTheConnectionGoesOn) {
  c_.send_raw("{\"method\": \"status\", \"params\": {\"x\": \"" + std::string(70000, 'a') + "\"}}\n");
  json r = c_.reply();
  ASSERT_TRUE(r.contains("error")) << r.dump();
  EXPECT_EQ(r["error"]["name"], "InvalidRequest");
  EXPECT_NE(r["error"]["message"].get<std::string>().find("longer than 65536"), std::string::npos);
  EXPECT_EQ(error_of("{\"method\": \"status\"}"), "");
  // 8 MB without a newline, in pieces, then the newline: one error, nothing buffered without bound.
  const std::string chunk(1 << 20, 'x');
  for (int k = 0; k < 8; ++k) c_.send_raw(chunk);
  c_.send_raw("\n");
  r = c_.reply();
  EXPECT_EQ(r["error"]["name"], "InvalidRequest");
  EXPECT_EQ(error_of("{\"method\": \"status\"}"), "");
}

TEST_F(ControlProtocol, HalfLinesClosedConnectionsAndTooManyClients) {
  {
    Control half;
    ASSERT_TRUE(half.connect(daemon_->control()));
    half.send_raw("{\"method\": \"sta");
  }  // closed mid-line
  std::vector<std::unique_ptr<Control>> many;
  for (int k = 0; k < 5; ++k) {
    many.push_back(std::make_unique<Control>());
    ASSERT_TRUE(many.back()->connect(daemon_->control()));
  }
  // Beyond max_clients (6 with this one's): an error line, then closed.
  Control extra;
  ASSERT_TRUE(extra.connect(daemon_->control()));
  EXPECT_EQ(extra.greeting()["error"]["name"], "BadState");
  many.clear();
  EXPECT_EQ(error_of("{\"method\": \"status\"}"), "");
}

TEST_F(ControlProtocol, ASlowSubscriberNeverBlocksTheCycle) {
  Control slow;
  ASSERT_TRUE(slow.connect(daemon_->control()));
  slow.send_raw("{\"id\": 1, \"method\": \"subscribe\"}\n");  // and then never reads
  ASSERT_TRUE(wait_until([&] { return c_.result("status")["control"]["clients"] == 2; }, 5));
  const json r = c_.call("operate", {{"n", 400}}, 60);
  ASSERT_TRUE(r.contains("result")) << r.dump();
  EXPECT_EQ(r["result"]["count"], 400);
  EXPECT_EQ(r["result"]["last"], 400);
  EXPECT_EQ(r["result"]["operations"].size(), 100u);  // the newest 100 records
  const json st = c_.result("status");
  EXPECT_EQ(st["operations"]["durable"], 400);
  EXPECT_GT(st["control"]["events_dropped"].get<int>(), 0);
  // The slow client learns how many it missed.
  std::string line;
  bool dropped_notice = false;
  while (slow.line(&line, 1))
    if (line.find("\"dropped\"") != std::string::npos) dropped_notice = true;
  EXPECT_TRUE(dropped_notice);
}

TEST_F(ControlProtocol, OperateOnlyWhereItMeansSomething) {
  TempDir d2;
  Daemon other{d2, config_};
  other.start({"--plant", "socket"});
  Control c;
  ASSERT_TRUE(c.connect(other.control())) << other.process.err();
  const json r = c.call("operate");
  EXPECT_EQ(r["error"]["name"], "BadState") << r.dump();
  other.process.signal(SIGTERM);
  EXPECT_EQ(other.process.wait(10), 0);
}

TEST_F(ControlProtocol, SubscribersAreBounded) {
  // max_subscribers: 2 here.
  std::vector<std::unique_ptr<Control>> subs;
  for (int k = 0; k < 2; ++k) {
    subs.push_back(std::make_unique<Control>());
    ASSERT_TRUE(subs.back()->connect(daemon_->control()));
    EXPECT_TRUE(subs.back()->call("subscribe", {{"events", {"alarm"}}}).contains("result"));
  }
  const json r = c_.call("subscribe");
  ASSERT_TRUE(r.contains("error")) << r.dump();
  EXPECT_EQ(r["error"]["name"], "BadState");
  EXPECT_NE(r["error"]["message"].get<std::string>().find("daemon.control.max_subscribers = 2"), std::string::npos)
      << r.dump();
  // A subscriber that leaves frees its place.
  subs.pop_back();
  ASSERT_TRUE(wait_until([&] { return c_.result("status")["control"]["clients"] == 2; }, 5));
  EXPECT_TRUE(c_.call("subscribe").contains("result"));
}

TEST_F(ControlProtocol, RequestsInProgressAndQueuedOperationsAreBounded) {
  // max_pending: 2 here. Two operate calls that wait for many operations each are in progress; a third request
  // on the same connection is refused until they are answered, while other connections go on.
  c_.send_raw("{\"id\": 1, \"method\": \"operate\", \"params\": {\"n\": 50000}}\n"
              "{\"id\": 2, \"method\": \"operate\", \"params\": {\"n\": 1}}\n"
              "{\"id\": 3, \"method\": \"status\"}\n");
  const json third = c_.reply();
  EXPECT_EQ(third["id"], 3) << third.dump();
  EXPECT_EQ(third["error"]["name"], "BadState") << third.dump();
  EXPECT_NE(third["error"]["message"].get<std::string>().find("daemon.control.max_pending = 2"), std::string::npos)
      << third.dump();
  Control other;
  ASSERT_TRUE(other.connect(daemon_->control()));
  EXPECT_TRUE(other.call("status").contains("result"));
  // Operations queued are bounded too: 50000 wait, so 100000 more are refused.
  const json more = other.call("operate", {{"n", 100000}, {"wait", false}});
  EXPECT_EQ(more["error"]["name"], "BadState") << more.dump();
  EXPECT_NE(more["error"]["message"].get<std::string>().find("at most 100000 may wait at once"), std::string::npos)
      << more.dump();
}

namespace {

// Resident memory of a process, in MiB (VmRSS of /proc/<pid>/status).
double rss_mib(pid_t pid) {
  std::istringstream in(read_text("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(in, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return -1;
}

}  // namespace

TEST_F(ControlProtocol, AFloodOfRequestsThatIsNeverReadCostsABoundedBacklog) {
  // 1000 operations in memory, then one client writes 1000 `history n=1000` requests (a 1 MB reply each) in
  // one go and reads nothing. Its replies beyond a backlog wait as its unhandled requests in its own socket:
  // the daemon's memory stays put, and every other client and the operations go on meanwhile.
  ASSERT_TRUE(c_.call("operate", {{"n", 1000}}, 300).contains("result"));
  const double rss_before = rss_mib(daemon_->process.pid());
  Control flood;
  ASSERT_TRUE(flood.connect(daemon_->control()));
  std::string requests;
  for (int k = 1; k <= 1000; ++k)
    requests += "{\"id\": " + std::to_string(k) + ", \"method\": \"history\", \"params\": {\"n\": 1000}}\n";
  flood.send_raw(requests);
  // The others are answered, and operations continue, while the flood is outstanding.
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(c_.call("status").contains("result")) << "status " << k;
  const json more = c_.call("operate", {{"n", 20}}, 60);
  ASSERT_TRUE(more.contains("result")) << more.dump();
  EXPECT_EQ(more["result"]["last"], 1020);
  const double rss_after = rss_mib(daemon_->process.pid());
  std::printf("[ info ] r2rd RSS %.1f MiB before the flood, %.1f MiB with it outstanding\n", rss_before, rss_after);
  EXPECT_LT(rss_after - rss_before, 64.0) << "the replies of a client that does not read must not pile up";
  // The flood's client is served in order once it reads.
  for (int k = 1; k <= 3; ++k) {
    const json r = flood.reply(30);
    EXPECT_EQ(r["id"], k);
    EXPECT_EQ(r["result"]["operations"].size(), 1000u);
  }
}

namespace {

std::string idle_config(TempDir& d, const std::string& idle_timeout) {
  return config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml",
                     {{"max_clients: 16", "max_clients: 4"},
                      {"idle_timeout: 30 ", "idle_timeout: " + idle_timeout + " "},
                      {"fsync: true ", "fsync: false"}});
}

}  // namespace

TEST(ControlIdle, AFullDaemonSaysItIsBusy) {
  // 4 places, all taken: the next connection is told so, and r2rctl says the daemon is busy (exit 1), not
  // that there is none (exit 3).
  TempDir d;
  Daemon daemon{d, idle_config(d, "3600")};
  daemon.start({"--trigger", "manual"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  std::vector<std::unique_ptr<Control>> taken;
  for (int k = 0; k < 4; ++k) {
    taken.push_back(std::make_unique<Control>());
    ASSERT_TRUE(taken.back()->connect(daemon.control()));
  }
  Control extra;
  ASSERT_TRUE(extra.connect(daemon.control()));
  ASSERT_TRUE(extra.greeting().contains("error")) << extra.greeting().dump();
  EXPECT_NE(extra.greeting()["error"]["message"].get<std::string>().find("too many control clients"),
            std::string::npos);
  const Finished busy = run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path());
  EXPECT_EQ(busy.code, 1) << busy.err;
  EXPECT_NE(busy.err.find("daemon busy: too many control clients"), std::string::npos) << busy.err;
  taken.pop_back();  // a place frees up
  EXPECT_TRUE(wait_until(
      [&] { return run({exe("r2rctl"), "--socket", daemon.control().string(), "status"}, d.path()).code == 0; }, 20));
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}

TEST(ControlIdle, IdleClientsAreClosedSubscribersAreNot) {
  // An idle timeout of 0.5 s: connections that say nothing cannot hold the control socket's places forever;
  // a subscriber (silent by nature) keeps its place.
  TempDir d;
  Daemon daemon{d, idle_config(d, "0.5")};
  daemon.start({"--trigger", "manual"});
  ASSERT_TRUE(daemon.ready()) << daemon.process.err();
  Control subscriber;
  ASSERT_TRUE(subscriber.connect(daemon.control()));
  ASSERT_TRUE(subscriber.call("subscribe", {{"events", {"operation"}}}).contains("result"));
  std::vector<std::unique_ptr<Control>> idle;
  for (int k = 0; k < 3; ++k) {
    idle.push_back(std::make_unique<Control>());
    ASSERT_TRUE(idle.back()->connect(daemon.control()));
  }
  // Each idle one sees the end of its connection (20 s: a safety net, not the measure).
  for (auto& c : idle) EXPECT_TRUE(c->closed_by_peer(20)) << "an idle client is still connected";
  const Finished later = run({exe("r2rctl"), "--socket", daemon.control().string(), "operate", "-n", "2"}, d.path());
  EXPECT_EQ(later.code, 0) << later.err;
  int operations = 0;
  std::string line;
  while (operations < 2 && subscriber.line(&line, 10))
    if (line.find("\"event\":\"operation\"") != std::string::npos) ++operations;
  EXPECT_EQ(operations, 2) << "the subscriber was closed";
  EXPECT_NE(daemon.process.err().find("closed a client idle"), std::string::npos) << daemon.process.err();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0);
}
