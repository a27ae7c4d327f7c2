// r2rd against a careless operator and a hostile file system: committed history is never deleted (a lost or
// older state file is refused until the operator adopts the history), two daemons never write one state
// directory, a file size limit is a full disk and not a death, config files that are not files (a FIFO,
// /dev/zero, 300 MB) neither hang nor abort the start, --check or a SIGHUP, and --check refuses what the start
// refuses.
#include <sys/resource.h>
#include <sys/stat.h>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

std::string test_config(TempDir& d, const std::vector<std::pair<std::string, std::string>>& more = {},
                        const std::string& name = "r2rd.yaml") {
  std::vector<std::pair<std::string, std::string>> r{{"fsync: true ", "fsync: false"}, kPatient};
  r.insert(r.end(), more.begin(), more.end());
  return config_from(source("configs/r2rd.yaml"), d / name, r);
}

std::vector<std::int64_t> ids(const std::vector<json>& h) {
  std::vector<std::int64_t> k;
  for (const auto& r : h) k.push_back(r["k"].get<std::int64_t>());
  return k;
}

// "FILE:LINE:COLUMN" of the first line of `file` that contains `what`, COLUMN that of its first non-blank.
std::string position_of(const std::string& file, const std::string& what) {
  std::istringstream in(read_text(file));
  int n = 0;
  for (std::string line; std::getline(in, line);)
    if (++n, line.find(what) != std::string::npos)
      return file + ":" + std::to_string(n) + ":" + std::to_string(line.find_first_not_of(' ') + 1);
  return file + ": '" + what + "' not found";
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

}  // namespace

TEST(Hardening, ALostStateFileIsRefusedNotTakenAsLeaveToDeleteTheHistory) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  ASSERT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "20"}), d.path(), 60).code, 0);
  ASSERT_EQ(history_on_disk(daemon.state()).size(), 20u);
  ASSERT_TRUE(fs::remove(daemon.state() / "state"));

  // The start used to begin at operation 0 and remove every segment.
  const Finished refused = run(daemon.argv({"--trigger", "continuous", "--operations", "5"}), d.path(), 60);
  EXPECT_EQ(refused.code, 3) << refused.err;
  EXPECT_NE(refused.err.find("holds operations up to 20"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("--adopt-history"), std::string::npos) << refused.err;
  auto h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 20u);
  EXPECT_TRUE(contiguous(h));

  // Adopted on the operator's word: operations continue after the history's last record.
  const Finished adopted =
      run(daemon.argv({"--trigger", "continuous", "--operations", "5", "--adopt-history"}), d.path(), 60);
  EXPECT_EQ(adopted.code, 0) << adopted.err;
  h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 25u);
  EXPECT_TRUE(contiguous(h)) << "each id once";
  // From then on the state and the history agree: no flag needed.
  EXPECT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "1"}), d.path(), 60).code, 0);
}

TEST(Hardening, AnOlderStateFilePutBackDoesNotCutTheRecordsAfterIt) {
  TempDir d;
  Daemon daemon{d, test_config(d)};
  ASSERT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "10"}), d.path(), 60).code, 0);
  fs::copy_file(daemon.state() / "state", d / "state.backup");
  ASSERT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "10"}), d.path(), 60).code, 0);
  fs::copy_file(d / "state.backup", daemon.state() / "state", fs::copy_options::overwrite_existing);

  const Finished refused = run(daemon.argv({"--trigger", "continuous", "--operations", "5"}), d.path(), 60);
  EXPECT_EQ(refused.code, 3) << refused.err;
  EXPECT_NE(refused.err.find("commits only operation 10"), std::string::npos) << refused.err;
  EXPECT_EQ(ids(history_on_disk(daemon.state())).size(), 20u) << "records 11..20 were cut";
  const Finished adopted =
      run(daemon.argv({"--trigger", "continuous", "--operations", "3", "--adopt-history"}), d.path(), 60);
  EXPECT_EQ(adopted.code, 0) << adopted.err;
  const auto h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 23u);
  EXPECT_TRUE(contiguous(h));
}

TEST(Hardening, ASecondDaemonOnARecreatedStateDirectoryIsNoticedByTheFirst) {
  TempDir d;
  const std::string config = test_config(d);
  Daemon first{d, config};
  first.start({"--trigger", "manual"});
  Control a;
  ASSERT_TRUE(a.connect(first.control())) << first.process.err();
  ASSERT_TRUE(a.call("operate", {{"n", 3}}, 60).contains("result"));

  // The running daemon's state directory moved away, the path made again, a second daemon started on it.
  fs::rename(first.state(), d / "state.old");
  fs::create_directories(first.state());
  Process second;
  second.start({exe("r2rd"), "--config", config, "--state-dir", first.state().string(), "--socket",
                (d / "second.sock").string(), "--driver-socket", (d / "second-driver.sock").string(), "--trigger",
                "manual"},
               d / "second.out", d / "second.err");
  Control b;
  ASSERT_TRUE(b.connect(d / "second.sock")) << second.err();
  ASSERT_TRUE(b.call("operate", {{"n", 2}}, 60).contains("result"));

  // The first one's next operation is not saved, and status says why.
  ASSERT_TRUE(a.call("operate", {{"n", 1}, {"wait", false}}).contains("result"));
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = a.result("status");
        return st["persistence"].is_object() && !st["persistence"]["ok"].get<bool>();
      },
      10))
      << st.dump() << first.process.err();
  EXPECT_NE(st["persistence"]["error"].get<std::string>().find("no longer the directory this r2rd locked"),
            std::string::npos)
      << st["persistence"].dump();
  EXPECT_EQ(st["state"], "not_saving");
  // Each history is its own daemon's.
  EXPECT_EQ(ids(history_on_disk(first.state())), (std::vector<std::int64_t>{1, 2}));
  EXPECT_EQ(ids(history_on_disk(d / "state.old")), (std::vector<std::int64_t>{1, 2, 3}));

  second.signal(SIGTERM);
  EXPECT_EQ(second.wait(10), 0) << second.err();
  first.process.signal(SIGTERM);
  EXPECT_EQ(first.process.wait(10), 1) << "an operation it could not save: exit 1\n" << first.process.err();
}

TEST(Hardening, AFileSizeLimitIsAFullDiskNotADeath) {
  // Under LimitFSIZE= / ulimit -f, r2rd died of SIGXFSZ at its first save beyond the limit, and at every
  // restart again.
  TempDir d;
  Daemon daemon{d, test_config(d)};
  ASSERT_EQ(run(daemon.argv({"--trigger", "continuous", "--operations", "5"}), d.path(), 60).code, 0);
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit small = old;
  small.rlim_cur = 1024;  // below the state file and the history segment
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  Process p;
  p.start(daemon.argv({"--rate", "50"}), d / "fsize.out", d / "fsize.err");
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &old), 0);
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << "exit " << p.wait(1) << "\n" << p.err();
  json st;
  ASSERT_TRUE(wait_until(
      [&] {
        st = c.result("status");
        return st["persistence"].is_object() && !st["persistence"]["ok"].get<bool>();
      },
      10))
      << st.dump();
  EXPECT_NE(st["persistence"]["error"].get<std::string>().find("File too large"), std::string::npos)
      << st["persistence"].dump();
  EXPECT_EQ(st["state"], "not_saving");
  EXPECT_EQ(st["operations"]["durable"], 5);
  EXPECT_TRUE(p.alive());
  p.signal(SIGTERM);
  EXPECT_EQ(p.wait(10), 1) << "operations it could not save: exit 1, not a signal";
  const auto h = history_on_disk(daemon.state());
  EXPECT_EQ(h.size(), 5u);
  EXPECT_TRUE(contiguous(h));
}

TEST(Hardening, ConfigsThatAreNotFilesAreRefusedAtOnce) {
  // A FIFO blocked --check (signals were blocked too: only kill -9 ended it); /dev/zero aborted it.
  TempDir d;
  ASSERT_EQ(::mkfifo((d / "fifo.yaml").c_str(), 0600), 0);
  std::string big(2 << 20, '#');
  for (std::size_t k = 80; k < big.size(); k += 81) big[k] = '\n';
  write_text(d / "big.yaml", big);
  const std::vector<std::pair<std::string, std::string>> cases{
      {(d / "fifo.yaml").string(), "a FIFO"},
      {"/dev/zero", "a character device"},
      {(d / "big.yaml").string(), "a config file is at most 1048576 bytes"},
      {d.path().string(), "a directory"}};
  for (const auto& [path, expected] : cases) {
    for (const bool check : {true, false}) {
      std::vector<std::string> argv{exe("r2rd"), "--config", path, "--state-dir", (d / "state").string(), "--socket",
                                    (d / "c.sock").string()};
      if (check) argv.push_back("--check");
      const Finished r = run(argv, d.path(), 20);
      EXPECT_EQ(r.code, 2) << path << (check ? " --check" : "") << "\n" << r.err;
      EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(d / "state")) << "a refused config touched the state directory";
}

TEST(Hardening, SighupWithAConfigThatIsNotAFileKeepsTheRunningDaemon) {
  // The config path turned into /dev/zero aborted the running daemon (bad_alloc); a FIFO blocked the
  // supervisor (control socket dead, SIGTERM ignored).
  TempDir d;
  const std::string real = test_config(d);
  const fs::path link = d / "link.yaml";
  fs::create_symlink(real, link);
  ASSERT_EQ(::mkfifo((d / "fifo").c_str(), 0600), 0);
  Daemon daemon{d, link.string()};
  daemon.start({"--trigger", "manual"});
  Control c;
  ASSERT_TRUE(c.connect(daemon.control())) << daemon.process.err();
  int refusals = 0;
  const std::string fifo = (d / "fifo").string();  // alive through the loop (a temporary's c_str() would dangle)
  for (const std::string& target : {std::string("/dev/zero"), fifo}) {
    fs::remove(link);
    fs::create_symlink(target, link);
    daemon.process.signal(SIGHUP);
    ++refusals;
    ASSERT_TRUE(wait_until([&] { return count(daemon.process.err(), "reload refused") >= static_cast<std::size_t>(refusals); }, 10))
        << target << "\n" << daemon.process.err();
    EXPECT_TRUE(c.call("operate", {{"n", 1}}, 30).contains("result")) << target;
  }
  EXPECT_NE(daemon.process.err().find("not a regular file"), std::string::npos) << daemon.process.err();
  daemon.process.signal(SIGTERM);
  EXPECT_EQ(daemon.process.wait(10), 0) << daemon.process.err();
}

TEST(Hardening, CheckRefusesWhatTheStartRefusesWithFileAndLine) {
  TempDir d;
  fs::create_directories(d / "open");
  fs::permissions(d / "open", fs::perms::all);  // 0777, no sticky bit
  write_text(d / "a-file", "not a directory\n");
  struct Case {
    std::string name;
    std::vector<std::pair<std::string, std::string>> replace;
    std::vector<std::string> args;
    std::string expected;  // in stderr
    std::string at;        // the text of the line the error is at ("": no file position)
  };
  const std::string longer(120, 'x');
  const std::vector<Case> cases{
      {"open.yaml", {{"# socket: /run/r2rd/control.sock", "socket: " + (d / "open" / "c.sock").string()}},
       {"--state-dir", (d / "state").string()},
       "daemon.control.socket: the socket's directory", "socket: " + (d / "open").string()},
      {"long.yaml", {}, {"--state-dir", (d / "state").string(), "--socket", (d / longer).string()},
       "command line: daemon.control.socket: the path is", ""},
      {"file.yaml", {{"# state_dir: /var/lib/r2rd", "state_dir: " + (d / "a-file").string()}},
       {"--socket", (d / "c.sock").string()},
       "daemon.state_dir: " + (d / "a-file").string() + " exists and is not a directory", "state_dir: "},
      {"empty-dir.yaml", {{"# state_dir: /var/lib/r2rd", "state_dir: \"\""}},
       {"--socket", (d / "c.sock").string()},
       "daemon.state_dir: must not be empty", "state_dir: "},
      {"same.yaml", {}, {"--state-dir", (d / "state").string(), "--plant", "socket", "--socket",
                         (d / "one.sock").string(), "--driver-socket", (d / "one.sock").string()},
       "daemon.driver.socket: the same path as the control socket", ""},
  };
  for (const Case& k : cases) {
    const std::string config = test_config(d, k.replace, k.name);
    for (const bool check : {true, false}) {
      std::vector<std::string> argv{exe("r2rd"), "--config", config};
      argv.insert(argv.end(), k.args.begin(), k.args.end());
      if (check) argv.push_back("--check");
      const Finished r = run(argv, d.path(), 30);
      EXPECT_EQ(r.code, 2) << k.name << (check ? " --check" : "") << "\n" << r.out << r.err;
      const std::string expected = k.at.empty() ? k.expected : position_of(config, k.at) + ": " + k.expected;
      EXPECT_NE(r.err.find(expected), std::string::npos) << expected << "\n" << r.err;
    }
  }
}

TEST(Hardening, AConfigWithNoSettingsIsRefused) {
  TempDir d;
  for (const char* text : {"", "~\n", "# only a comment\n", "---\n...\n"}) {
    write_text(d / "empty.yaml", text);
    const Finished r = run({exe("r2rd"), "--check", "--config", (d / "empty.yaml").string()}, d.path(), 20);
    EXPECT_EQ(r.code, 2) << "'" << text << "'\n" << r.out << r.err;
    EXPECT_NE(r.err.find("no settings"), std::string::npos) << r.err;
  }
}
