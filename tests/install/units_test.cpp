// systemd/r2rd@.service, one r2rd per relay: the same service as r2rd.service line for line except for what makes
// it an instance (its config /etc/r2r/%i.yaml, StateDirectory=r2rd/%i, RuntimeDirectory=r2rd/%i, the
// conflict with the single-relay unit that owns /run/r2rd, and r2rd.target: PartOf=, WantedBy=, and
// ConditionPathExists= of its config); `systemd-analyze verify` accepts an instance of it;
// `systemd-analyze security` rates it as it rates r2rd.service; and its ExecStart, run the way systemd runs an
// instance (STATE_DIRECTORY, RUNTIME_DIRECTORY), keeps two relays apart.
#include <cstdlib>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

bool have_systemd_analyze() { return std::system("command -v systemd-analyze >/dev/null 2>&1") == 0; }

// The directive lines of a unit file (no comments, no blank lines), in order.
std::vector<std::string> directives(const std::string& unit) {
  std::vector<std::string> out;
  std::istringstream in(unit);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') out.push_back(line);
  return out;
}

std::string replaced(std::string text, const std::vector<std::pair<std::string, std::string>>& pairs) {
  for (const auto& [from, to] : pairs) {
    std::size_t at = 0;
    while ((at = text.find(from, at)) != std::string::npos) {
      text.replace(at, from.size(), to);
      at += to.size();
    }
  }
  return text;
}

// Both units with build-tree paths in `d` (r2rd.service, r2rd@.service), as the install renders the prefix's.
void render_units(const TempDir& d) {
  const std::vector<std::pair<std::string, std::string>> paths{{"/usr/sbin/r2rd", exe("r2rd")},
                                                               {"/etc/r2r/", (d / "etc").string() + "/"}};
  for (const char* name : {"r2rd.service", "r2rd@.service", "r2rd.target"})
    write_text(d / name, replaced(read_text(source(std::string("systemd/") + name)), paths));
}

double exposure(const std::string& analyze_output, const std::string& unit) {
  const std::string marker = "Overall exposure level for " + unit + ": ";
  const auto at = analyze_output.find(marker);
  return at == std::string::npos ? -1.0 : std::strtod(analyze_output.c_str() + at + marker.size(), nullptr);
}

}  // namespace

TEST(TemplateUnit, IsTheSingleUnitWithPerInstancePaths) {
  const std::vector<std::string> single = directives(read_text(source("systemd/r2rd.service")));
  const std::vector<std::string> instance = directives(read_text(source("systemd/r2rd@.service")));
  // What the template must change, and the one line it adds; everything else (type, watchdog, restart, user,
  // hardening, real-time limits, install section) must be exactly r2rd.service's.
  std::vector<std::string> expected;
  for (const std::string& line : single) {
    if (line.rfind("Description=", 0) == 0) {
      expected.push_back(line + ", instance %i");
    } else if (line == "ExecStart=/usr/sbin/r2rd --config /etc/r2r/r2rd.yaml") {
      expected.push_back("ExecStart=/usr/sbin/r2rd --config /etc/r2r/%i.yaml");
    } else if (line == "StateDirectory=r2rd" || line == "RuntimeDirectory=r2rd") {
      expected.push_back(line + "/%i");
    } else if (line == "WantedBy=multi-user.target") {
      expected.push_back(line + " r2rd.target");  // systemctl start r2rd.target starts the enabled instances
    } else {
      expected.push_back(line);
    }
    if (line == "After=local-fs.target") {
      expected.push_back("Conflicts=r2rd.service");
      expected.push_back("PartOf=r2rd.target");  // stop/restart of the target reach every instance
      expected.push_back("ConditionPathExists=/etc/r2r/%i.yaml");
    }
  }
  ASSERT_EQ(instance.size(), expected.size()) << "r2rd@.service has lines r2rd.service lacks (or the reverse)";
  for (std::size_t k = 0; k < expected.size(); ++k) EXPECT_EQ(instance[k], expected[k]) << "directive " << k;
}

TEST(TemplateUnit, AnInstanceVerifies) {
  if (!have_systemd_analyze()) GTEST_SKIP() << "systemd-analyze is not installed: the units cannot be verified here";
  TempDir d;
  render_units(d);
  // An instance is verified through a file named as the instance (systemd-analyze does not take a template).
  fs::copy_file(d / "r2rd@.service", d / "r2rd@relay1.service");
  const std::string command =
      "cd '" + d.path().string() +  // --man=no: Documentation='s manual pages exist once installed (install-test.sh)
      "' && systemd-analyze verify --man=no ./r2rd@relay1.service ./r2rd.service ./r2rd.target 2>&1";
  const Finished r = run({"/bin/sh", "-c", command}, d.path());
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(r.out, "") << "systemd-analyze warns:\n" << r.out;
}

TEST(TemplateUnit, RatedAsTheSingleUnit) {
  if (!have_systemd_analyze()) GTEST_SKIP() << "systemd-analyze is not installed: the units cannot be rated here";
  TempDir d;
  render_units(d);
  fs::copy_file(d / "r2rd@.service", d / "r2rd@relay1.service");
  const std::string cd = "cd '" + d.path().string() + "' && ";
  const Finished single =
      run({"/bin/sh", "-c", cd + "systemd-analyze security --offline=yes ./r2rd.service 2>&1"}, d.path());
  if (single.out.find("Unknown option") != std::string::npos || single.out.find("unrecognized option") != std::string::npos)
    GTEST_SKIP() << "this systemd-analyze cannot rate a unit file offline (systemd < 250):\n" << single.out;
  const Finished instance =
      run({"/bin/sh", "-c", cd + "systemd-analyze security --offline=yes ./r2rd@relay1.service 2>&1"}, d.path());
  const double a = exposure(single.out, "r2rd.service"), b = exposure(instance.out, "r2rd@relay1.service");
  ASSERT_GE(a, 0.0) << single.out;
  ASSERT_GE(b, 0.0) << instance.out;
  EXPECT_LE(b, a + 1e-9) << "the template is looser than r2rd.service:\n" << instance.out;
}

// Two instances started as systemd starts them: each with its own state and sockets, found by r2rctl by name.
TEST(TemplateUnit, TwoInstancesKeepApart) {
  TempDir d;
  render_units(d);
  fs::create_directories(d / "etc");
  const std::string unit = read_text(d / "r2rd@.service");
  const auto at = unit.find("ExecStart=");
  ASSERT_NE(at, std::string::npos);
  const std::string exec = unit.substr(at + 10, unit.find('\n', at) - at - 10);
  std::vector<std::unique_ptr<Process>> daemons;
  for (const std::string name : {"relay1", "relay2"}) {
    // Each relay its own device, manual trigger: the test decides when operations happen.
    config_from(source("configs/r2rd.yaml"), d / ("etc/" + name + ".yaml"),
                {{"index: 3", name == "relay1" ? "index: 3" : "index: 4"},
                 {"trigger: periodic", "trigger: manual"},
                 {"fsync: true", "fsync: false"}});
    fs::create_directories(d / ("var/lib/r2rd/" + name));
    fs::create_directories(d / ("run/r2rd/" + name));
    const std::string command = replaced(exec, {{"%i", name}});
    std::vector<std::string> argv{"/usr/bin/env", "STATE_DIRECTORY=" + (d / ("var/lib/r2rd/" + name)).string(),
                                  "RUNTIME_DIRECTORY=" + (d / ("run/r2rd/" + name)).string()};
    std::istringstream words(command);
    for (std::string w; words >> w;) argv.push_back(w);
    daemons.push_back(std::make_unique<Process>());
    daemons.back()->start(argv, d / (name + ".out"), d / (name + ".err"));
  }
  Control c1, c2;
  ASSERT_TRUE(c1.connect(d / "run/r2rd/relay1/control.sock")) << daemons[0]->err();
  ASSERT_TRUE(c2.connect(d / "run/r2rd/relay2/control.sock")) << daemons[1]->err();
  const std::string run_dir = (d / "run/r2rd").string();
  ASSERT_EQ(run({exe("r2rctl"), "--runtime-dir", run_dir, "--instance", "relay1", "operate", "-n", "3"}, d.path()).code, 0);
  ASSERT_EQ(run({exe("r2rctl"), "--runtime-dir", run_dir, "-i", "relay2", "operate", "-n", "2"}, d.path()).code, 0);
  EXPECT_EQ(c1.result("status")["operations"]["durable"], 3);
  EXPECT_EQ(c2.result("status")["operations"]["durable"], 2);
  EXPECT_EQ(c1.result("status")["plant"]["device"]["index"], 3);
  EXPECT_EQ(c2.result("status")["plant"]["device"]["index"], 4);
  EXPECT_EQ(c1.result("status")["state_dir"], (d / "var/lib/r2rd/relay1").string());
  EXPECT_TRUE(fs::exists(d / "var/lib/r2rd/relay1/state"));
  EXPECT_TRUE(fs::exists(d / "var/lib/r2rd/relay2/state"));
  // `r2rctl list`: both, by name, with their counts.
  const Finished list = run({exe("r2rctl"), "--runtime-dir", run_dir, "list"}, d.path());
  ASSERT_EQ(list.code, 0) << list.err;
  const std::vector<std::string> lines = [&] {
    std::vector<std::string> v;
    std::istringstream in(list.out);
    for (std::string l; std::getline(in, l);) v.push_back(l);
    return v;
  }();
  ASSERT_EQ(lines.size(), 3u) << list.out;  // header + two instances
  EXPECT_EQ(lines[1].rfind("relay1 ", 0), 0u) << list.out;
  EXPECT_EQ(lines[2].rfind("relay2 ", 0), 0u) << list.out;
  EXPECT_NE(lines[1].find(" 3 "), std::string::npos) << list.out;
  EXPECT_NE(lines[2].find(" 2 "), std::string::npos) << list.out;
  const Finished json_list = run({exe("r2rctl"), "--runtime-dir", run_dir, "list", "--json"}, d.path());
  ASSERT_EQ(json_list.code, 0) << json_list.err;
  const json l = json::parse(json_list.out);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0]["instance"], "relay1");
  EXPECT_EQ(l[1]["socket"], (d / "run/r2rd/relay2/control.sock").string());
  for (auto& p : daemons) {
    p->signal(SIGTERM);
    EXPECT_EQ(p->wait(10), 0) << p->err();
  }
  // Once they are stopped, list says there is nothing running (a stale socket file is not an instance).
  const Finished none = run({exe("r2rctl"), "--runtime-dir", run_dir, "list"}, d.path());
  EXPECT_EQ(none.code, 0) << none.err;
  EXPECT_NE(none.out.find("no r2rd running"), std::string::npos) << none.out;
}
