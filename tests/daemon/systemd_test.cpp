// systemd/r2rd.service passes `systemd-analyze verify` on a copy rendered with build-tree paths (as the
// install rule renders one with the install prefix's).
#include <cstdlib>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

TEST(Systemd, UnitVerifies) {
  if (std::system("command -v systemd-analyze >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "systemd-analyze is not installed: the unit file cannot be verified here";
  TempDir d;
  std::string unit = read_text(source("systemd/r2rd.service"));
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"/usr/sbin/r2rd", exe("r2rd")}, {"/etc/r2r/r2rd.yaml", source("configs/r2rd.yaml").string()}}) {
    const auto at = unit.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    unit.replace(at, from.size(), to);
  }
  write_text(d / "r2rd.service", unit);
  const Finished r = run({"/bin/sh", "-c", "systemd-analyze verify '" + (d / "r2rd.service").string() + "' 2>&1"}, d.path());
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(r.out, "") << "systemd-analyze warns:\n" << r.out;
  for (const char* line : {"Type=notify", "WatchdogSec=", "Restart=on-failure", "StateDirectory=r2rd",
                           "RuntimeDirectory=r2rd", "NoNewPrivileges=yes", "ProtectSystem=strict", "ProtectHome=yes",
                           "PrivateTmp=yes", "RestrictAddressFamilies=AF_UNIX", "LimitRTPRIO=", "LimitMEMLOCK=",
                           "RestrictRealtime="})
    EXPECT_NE(unit.find(line), std::string::npos) << line;
}
