// systemd/r2rd.service passes `systemd-analyze verify` on a copy rendered with build-tree paths (as the
// install rule renders one with the install prefix's), and `systemd-analyze security` rates it no worse than
// the exposure recorded in the unit's header (the rating is a fixed function of the unit file for a given
// systemd version, so a loosened setting shows here).
#include <cstdlib>

#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

namespace {

// The exposure `systemd-analyze security` gave the shipped unit with systemd 252.
constexpr double kRecordedExposure = 0.2;

bool have_systemd_analyze() { return std::system("command -v systemd-analyze >/dev/null 2>&1") == 0; }

// The unit with build-tree paths, written as <dir>/r2rd.service; "" on failure (reported).
std::string rendered_unit(const TempDir& d, std::string* unit) {
  *unit = read_text(source("systemd/r2rd.service"));
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"/usr/sbin/r2rd", exe("r2rd")}, {"/etc/r2r/r2rd.yaml", source("configs/r2rd.yaml").string()}}) {
    const auto at = unit->find(from);
    if (at == std::string::npos) {
      ADD_FAILURE() << from << " not in the unit";
      return "";
    }
    unit->replace(at, from.size(), to);
  }
  write_text(d / "r2rd.service", *unit);
  return (d / "r2rd.service").string();
}

}  // namespace

TEST(Systemd, UnitVerifies) {
  if (!have_systemd_analyze()) GTEST_SKIP() << "systemd-analyze is not installed: the unit file cannot be verified here";
  TempDir d;
  std::string unit;
  const std::string path = rendered_unit(d, &unit);
  ASSERT_FALSE(path.empty());
  // --man=no: the manual pages of Documentation= exist once installed (scripts/install-test.sh, deb-test.sh).
  const Finished r = run({"/bin/sh", "-c", "systemd-analyze verify --man=no '" + path + "' 2>&1"}, d.path());
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(r.out, "") << "systemd-analyze warns:\n" << r.out;
  for (const char* line : {"Type=notify", "WatchdogSec=", "Restart=always", "RestartPreventExitStatus=2 3",
                           "StateDirectory=r2rd",
                           "RuntimeDirectory=r2rd", "NoNewPrivileges=yes", "ProtectSystem=strict", "ProtectHome=yes",
                           "PrivateTmp=yes", "RestrictAddressFamilies=AF_UNIX", "LimitRTPRIO=", "LimitMEMLOCK=",
                           "RestrictRealtime=", "PrivateUsers=yes", "SystemCallFilter=~@privileged @resources"})
    EXPECT_NE(unit.find(line), std::string::npos) << line;
}

TEST(Systemd, ExposureIsNoWorseThanRecorded) {
  if (!have_systemd_analyze()) GTEST_SKIP() << "systemd-analyze is not installed: the unit cannot be rated here";
  TempDir d;
  std::string unit;
  const std::string path = rendered_unit(d, &unit);
  ASSERT_FALSE(path.empty());
  const Finished r = run({"/bin/sh", "-c", "systemd-analyze security --offline=yes '" + path + "' 2>&1"}, d.path());
  if (r.out.find("Unknown option") != std::string::npos || r.out.find("unrecognized option") != std::string::npos)
    GTEST_SKIP() << "this systemd-analyze cannot rate a unit file offline (systemd < 250):\n" << r.out;
  const std::string marker = "Overall exposure level for r2rd.service: ";
  const auto at = r.out.find(marker);
  ASSERT_NE(at, std::string::npos) << r.out;
  const double exposure = std::strtod(r.out.c_str() + at + marker.size(), nullptr);
  EXPECT_LE(exposure, kRecordedExposure + 1e-9) << "the unit was loosened; what counts against it:\n" << r.out;
  // The recorded figure is the one the unit file's header states.
  EXPECT_NE(unit.find("rates this unit 0.2 "), std::string::npos) << "update the unit's header with the new score";
}
