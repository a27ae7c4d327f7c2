// Who may do what on the control socket (docs/daemon.md, "Access"): peers are told apart by the kernel's
// credentials, so these tests connect from real second uids — forked children that drop to "nobody" (65534)
// with or without the socket's group — which needs root. The socket's directory must not be open to anyone's
// writes, and no method takes a file path.
#include <grp.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cerrno>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

constexpr uid_t kNobody = 65534;
constexpr gid_t kNogroup = 65534;

struct Identity {
  uid_t uid;
  gid_t gid;
  std::vector<gid_t> groups;  // supplementary
};

// Runs `body` in a child process that has become `who`, and returns the JSON the body returned. The child only
// observes (gtest assertions would not reach the parent); the test asserts on what it saw.
json as_peer(const Identity& who, const std::function<json()>& body) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC) != 0) return json{{"setup_error", "pipe"}};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(p[0]);
    json out;
    if (::setgroups(who.groups.size(), who.groups.data()) != 0 || ::setgid(who.gid) != 0 || ::setuid(who.uid) != 0) {
      out = {{"setup_error", std::strerror(errno)}};
    } else {
      try {
        out = body();
      } catch (const std::exception& e) {
        out = {{"setup_error", e.what()}};
      }
    }
    const std::string s = out.dump();
    std::size_t done = 0;
    while (done < s.size()) {
      const ssize_t n = ::write(p[1], s.data() + done, s.size() - done);
      if (n <= 0) break;
      done += static_cast<std::size_t>(n);
    }
    ::_exit(0);
  }
  ::close(p[1]);
  std::string text;
  char buf[65536];
  for (ssize_t n; (n = ::read(p[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(n));
  ::close(p[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  return json::parse(text, nullptr, false);
}

// 0 when a connection to `path` is accepted, else connect()'s errno.
int connect_errno(const fs::path& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const int r = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 ? 0 : errno;
  ::close(fd);
  return r;
}

// A group for the socket that neither root nor nobody has as its primary group.
std::string socket_group(gid_t* gid) {
  for (const char* name : {"users", "staff", "daemon", "adm"})
    if (const struct group* g = ::getgrnam(name); g != nullptr && g->gr_gid != 0 && g->gr_gid != kNogroup) {
      *gid = g->gr_gid;
      return name;
    }
  return "";
}

const std::vector<std::pair<std::string, json>> kReadOnly{
    {"status", json::object()}, {"params", json::object()}, {"history", {{"n", 5}}}, {"subscribe", {{"events", {"alarm"}}}}};
const std::vector<std::pair<std::string, json>> kMutating{
    {"pause", json::object()},     {"resume", json::object()},       {"strategy.select", {{"id", "r2r_dm"}}},
    {"operate", {{"n", 1}}},       {"reset", {{"strategy", true}}},  {"save", json::object()}};

// Connects as whoever runs it and calls `calls` in order: {"connect": errno, "greeting": ..., "<method>": reply}.
json session(const fs::path& socket, const std::vector<std::pair<std::string, json>>& calls) {
  json out = {{"connect", connect_errno(socket)}};
  if (out["connect"] != 0) return out;
  Control c;
  if (!c.connect(socket, 5)) return out;
  out["greeting"] = c.greeting();
  for (const auto& [method, params] : calls) out[method] = c.call(method, params);
  return out;
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root: the tests connect from a second uid (setuid to 65534)";
    group_ = socket_group(&gid_);
    if (group_.empty()) GTEST_SKIP() << "no group users/staff/daemon/adm to own the socket";
    // nobody must be able to reach the socket in the scratch directory (but not list or write it).
    fs::permissions(d_.path(), fs::perms::owner_all | fs::perms::group_exec | fs::perms::others_exec);
  }
  void start(const std::string& mode) {
    const std::string config =
        config_from(source("configs/r2rd.yaml"), d_ / "r2rd.yaml",
                    {{"mode: 0660", "mode: " + mode}, {"# group: r2r", "group: " + group_}, {"fsync: true ", "fsync: false"}});
    daemon_ = std::make_unique<Daemon>(d_, config);
    daemon_->start({"--trigger", "manual"});
    ASSERT_TRUE(root_.connect(daemon_->control())) << daemon_->process.err();
  }
  void TearDown() override {
    if (!daemon_) return;
    ASSERT_TRUE(daemon_->process.alive()) << "r2rd died:\n" << daemon_->process.err();
    daemon_->process.signal(SIGTERM);
    EXPECT_EQ(daemon_->process.wait(10), 0) << daemon_->process.err();
  }
  TempDir d_;
  std::string group_;
  gid_t gid_ = 0;
  std::unique_ptr<Daemon> daemon_;
  Control root_;
};

std::vector<std::string> names(const std::vector<std::pair<std::string, json>>& calls) {
  std::vector<std::string> n;
  for (const auto& c : calls) n.push_back(c.first);
  return n;
}

}  // namespace

TEST_F(Security, OutsidersMayReadButNotChangeAnything) {
  start("0666");
  const json before = root_.result("status");
  std::vector<std::pair<std::string, json>> calls = kReadOnly;
  calls.insert(calls.end(), kMutating.begin(), kMutating.end());
  const json seen = as_peer({kNobody, kNogroup, {}}, [&] { return session(daemon_->control(), calls); });
  ASSERT_FALSE(seen.contains("setup_error")) << seen.dump();
  ASSERT_EQ(seen["connect"], 0) << "mode 0666 lets everyone connect: " << seen.dump();
  EXPECT_EQ(seen["greeting"]["allowed"], json(names(kReadOnly)));
  for (const auto& [m, p] : kReadOnly) EXPECT_TRUE(seen[m].contains("result")) << m << " -> " << seen[m].dump();
  for (const auto& [m, p] : kMutating) {
    ASSERT_TRUE(seen[m].contains("error")) << m << " -> " << seen[m].dump();
    EXPECT_EQ(seen[m]["error"]["name"], "PermissionDenied") << m;
    const std::string msg = seen[m]["error"]["message"];
    EXPECT_NE(msg.find("uid 65534"), std::string::npos) << msg;
    EXPECT_NE(msg.find("group " + group_), std::string::npos) << msg;
  }
  // Nothing happened: not paused, no operation, the same strategy with nothing pending.
  const json after = root_.result("status");
  EXPECT_EQ(after["state"], "running");
  EXPECT_EQ(after["operations"]["durable"], before["operations"]["durable"]);
  EXPECT_EQ(after["operations"]["next"], before["operations"]["next"]);
  EXPECT_EQ(after["strategy"]["id"], before["strategy"]["id"]);
  EXPECT_TRUE(after["strategy"]["pending"].empty()) << after["strategy"].dump();
  // Logged, but not once per refusal (at most one line per 10 s).
  const std::string log = daemon_->process.err();
  std::size_t lines = 0;
  for (auto at = log.find("control: refused"); at != std::string::npos; at = log.find("control: refused", at + 1)) ++lines;
  EXPECT_GE(lines, 1u) << log;
  EXPECT_LT(lines, kMutating.size()) << log;
  EXPECT_NE(log.find("to uid 65534"), std::string::npos) << log;
}

TEST_F(Security, GroupMembersMayChangeItByPrimaryOrSupplementaryGroup) {
  start("0666");
  const json primary = as_peer({kNobody, gid_, {}}, [&] { return session(daemon_->control(), {{"pause", json::object()}}); });
  ASSERT_TRUE(primary.contains("pause")) << primary.dump();
  EXPECT_EQ(primary["greeting"]["allowed"].size(), primary["greeting"]["methods"].size());
  EXPECT_EQ(primary["pause"]["result"]["paused"], true) << primary.dump();
  EXPECT_EQ(root_.result("status")["state"], "paused");

  const json supplementary =
      as_peer({kNobody, kNogroup, {gid_}}, [&] { return session(daemon_->control(), {{"resume", json::object()}}); });
  ASSERT_TRUE(supplementary.contains("resume")) << supplementary.dump();
  EXPECT_EQ(supplementary["resume"]["result"]["paused"], false) << supplementary.dump();
  EXPECT_EQ(root_.result("status")["state"], "running");
}

TEST_F(Security, WithMode0660OutsidersCannotConnect) {
  start("0660");
  struct stat st {};
  ASSERT_EQ(::stat(daemon_->control().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(st.st_gid, gid_);
  const json outsider = as_peer({kNobody, kNogroup, {}}, [&] { return session(daemon_->control(), {}); });
  EXPECT_EQ(outsider["connect"], EACCES) << outsider.dump();
  const json member = as_peer({kNobody, kNogroup, {gid_}}, [&] { return session(daemon_->control(), {{"save", json::object()}}); });
  EXPECT_EQ(member["connect"], 0) << member.dump();
  EXPECT_TRUE(member["save"].contains("result")) << member.dump();
}

TEST_F(Security, ModeOfTheSocketFollowsTheOption) {
  start("0600");
  struct stat st {};
  ASSERT_EQ(::stat(daemon_->control().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  const json member = as_peer({kNobody, gid_, {}}, [&] { return session(daemon_->control(), {}); });
  EXPECT_EQ(member["connect"], EACCES) << "0600: only the daemon's user " << member.dump();
}

// Not root-only: the checks below need no second uid.

TEST(SocketPlacement, AWorldWritableDirectoryWithoutStickyBitIsRefused) {
  TempDir d;
  const fs::path open_dir = d / "open";
  fs::create_directory(open_dir);
  fs::permissions(open_dir, fs::perms::all);  // 0777, no sticky bit
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {{"fsync: true ", "fsync: false"}});
  const Finished r = run({exe("r2rd"), "--config", config, "--state-dir", (d / "state").string(), "--socket",
                          (open_dir / "control.sock").string(), "--operations", "1", "--foreground"},
                         d.path());
  EXPECT_EQ(r.code, 2) << "refused as a config error, as --check does\n" << r.err;
  EXPECT_NE(r.err.find("writable by everyone without the sticky bit"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(open_dir / "control.sock"));

  // The same directory with the sticky bit (as /tmp): nobody else may remove the socket, so it is accepted.
  fs::permissions(open_dir, fs::perms::all | fs::perms::sticky_bit);
  Process daemon;
  daemon.start({exe("r2rd"), "--config", config, "--state-dir", (d / "state").string(), "--socket",
                (open_dir / "control.sock").string(), "--trigger", "manual"},
               d / "sticky.out", d / "sticky.err");
  Control c;
  ASSERT_TRUE(c.connect(open_dir / "control.sock")) << daemon.err();
  daemon.signal(SIGTERM);
  EXPECT_EQ(daemon.wait(10), 0) << daemon.err();
}

TEST(PathConfinement, NoMethodTakesAFilePath) {
  TempDir d;
  const std::string config = config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", {{"fsync: true ", "fsync: false"}});
  Daemon daemon{d, config};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  const fs::path outside = d / "outside";
  // Path-like parameters are unknown parameters, refused before anything is opened or written.
  for (const auto& [method, params] : std::vector<std::pair<std::string, json>>{
           {"save", {{"path", outside.string()}}},
           {"save", {{"file", "../outside"}}},
           {"history", {{"file", "../../etc/passwd"}}},
           {"history", {{"n", 1}, {"dir", outside.string()}}},
           {"status", {{"state_dir", outside.string()}}}}) {
    const json r = c.call(method, params);
    ASSERT_TRUE(r.contains("error")) << method << " " << params.dump() << " -> " << r.dump();
    EXPECT_EQ(r["error"]["name"], "InvalidParameter") << r.dump();
    EXPECT_NE(r["error"]["message"].get<std::string>().find("unknown parameter"), std::string::npos) << r.dump();
  }
  // A plugin is chosen by the id it declares (letters, digits, '_', '-'), never by a file name.
  write_text(outside, "not a plugin");
  for (const std::string& id :
       std::vector<std::string>{outside.string(), "../outside", "../../lib/r2r/plugins/nelder_mead", "nelder_mead/.."}) {
    const json r = c.call("strategy.select", {{"id", id}});
    EXPECT_EQ(r["error"]["name"], "InvalidParameter") << r.dump();
    EXPECT_NE(r["error"]["message"].get<std::string>().find("must be a plugin id"), std::string::npos) << r.dump();
  }
  EXPECT_TRUE(c.result("status")["strategy"]["pending"].empty());
  // `save` writes the state file of the state directory and says so.
  const json saved = c.result("save");
  EXPECT_EQ(fs::path(saved["saved"].get<std::string>()).parent_path(), daemon.state());
  EXPECT_EQ(read_text(outside), "not a plugin");
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
}
