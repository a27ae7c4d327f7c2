// The driver SDK around libr2r-driver: r2r-driver-check passes r2r-fake-driver, the C example and the Python
// example, and fails r2r-fake-driver with each of its seeded protocol faults, naming the fault; the Python
// example driver (ctypes binding) plays its operations against r2rd in voltage and in flux actuation.
#include "daemon_test_support.hpp"

using namespace r2r::daemon_test;

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define R2R_SANITIZED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define R2R_SANITIZED 1
#endif

namespace {

// python3 is not instrumented: a sanitized libr2r-driver cannot be loaded into it (the runtime must come
// first). The library's own code is covered under the sanitizers by driver_library_test and the C example.
#ifdef R2R_SANITIZED
#define SKIP_PYTHON_UNDER_SANITIZERS() GTEST_SKIP() << "python3 cannot load a sanitized libr2r-driver"
#else
#define SKIP_PYTHON_UNDER_SANITIZERS() (void)0
#endif

std::vector<std::string> python(const std::vector<std::string>& args) {
  std::vector<std::string> a{"/usr/bin/env",
                             "R2R_DRIVER_LIBRARY=" + std::string(R2R_BINARY_DIR) + "/lib/libr2r-driver.so.0",
                             "PYTHONPATH=" + source("driver/python").string(), "python3",
                             source("driver/python/examples/coil_driver.py").string()};
  a.insert(a.end(), args.begin(), args.end());
  return a;
}

std::vector<std::string> fake_driver(const std::vector<std::string>& faults) {
  std::vector<std::string> a{exe("r2r-fake-driver"), "--socket", "{socket}", "--reconnect-delay", "0.05"};
  a.insert(a.end(), faults.begin(), faults.end());
  return a;
}

Finished check(TempDir& d, const std::vector<std::string>& driver, double timeout_s = 120) {
  std::vector<std::string> argv{exe("r2r-driver-check"), "--frame-timeout", "5", "--"};
  argv.insert(argv.end(), driver.begin(), driver.end());
  return run(argv, d.path(), timeout_s);
}

struct Seeded {
  const char* name;
  std::vector<std::string> flags;
  const char* reported;  // in the checker's FAIL line
};
[[maybe_unused]] void PrintTo(const Seeded& s, std::ostream* os) { *os << s.name; }

class DriverCheckFindsSeededFaults : public ::testing::TestWithParam<Seeded> {};

}  // namespace

TEST(DriverCheck, PassesTheFakeDriver) {
  TempDir d;
  const Finished r = check(d, fake_driver({}));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("passed all 9 cases"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pass  flux profile"), std::string::npos) << r.out;
}

TEST(DriverCheck, PassesTheCExample) {
  TempDir d;
  const Finished r = check(d, {exe("r2r-example-coil-driver"), "{socket}", "1000"});
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("r2r-driver-check: the driver passed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("pass  flux profile (skipped: the hello lacks tracks_flux)"), std::string::npos) << r.out;
}

TEST(DriverCheck, PassesThePythonExampleInVoltageAndFluxActuation) {
  SKIP_PYTHON_UNDER_SANITIZERS();
  TempDir d;
  for (const auto& driver : {python({"{socket}", "--operations", "1000"}),
                             python({"{socket}", "--operations", "1000", "--flux"})}) {
    SCOPED_TRACE(driver.back());
    const Finished r = check(d, driver);
    EXPECT_EQ(r.code, 0) << r.out << r.err;
    EXPECT_NE(r.out.find("r2r-driver-check: the driver passed"), std::string::npos) << r.out;
  }
}

TEST_P(DriverCheckFindsSeededFaults, AndSaysWhich) {
  TempDir d;
  const Finished r = check(d, fake_driver(GetParam().flags));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("FAIL"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(GetParam().reported), std::string::npos) << r.out;
}

// Fifteen faults of r2r-fake-driver, each a different rule of the protocol (operation 1 is the first served).
INSTANTIATE_TEST_SUITE_P(
    FakeDriverFaults, DriverCheckFindsSeededFaults,
    ::testing::Values(
        Seeded{"no_hello", {"--no-hello"}, "no hello from the driver"},
        Seeded{"version", {"--protocol-version", "2"}, "hello of protocol version 2"},
        Seeded{"nan", {"--nan-at", "1"}, "non-finite current nan at sample 400"},
        Seeded{"inf", {"--inf-at", "1"}, "non-finite current inf at sample 266"},
        Seeded{"short", {"--short-at", "1"}, "has 790 samples, the window 800"},
        Seeded{"long", {"--long-at", "1"}, "has 810 samples, the window 800"},
        Seeded{"wrong_id", {"--wrong-id-at", "1"}, "a capture of operation 2, but operation 1 was served"},
        Seeded{"fault_then_next", {"--fault-then-next-at", "1"}, "a capture of operation 2, but operation 1 was served"},
        Seeded{"corrupt", {"--corrupt-at", "1"}, "corrupt frame from the driver: CRC mismatch"},
        Seeded{"oversized", {"--oversized-at", "1"}, "corrupt frame from the driver: declared payload too long"},
        Seeded{"duplicate", {"--duplicate-at", "1"}, "a capture of operation 1 where a profile_request was due"},
        Seeded{"late", {"--timeout-at", "1", "--stall", "2.5"}, "came 2."},
        Seeded{"silent", {"--silent-at", "1"}, "no capture from the driver within 3.0 s"},
        Seeded{"disconnect", {"--disconnect-at", "1"}, "closed the connection in the middle of a frame"},
        Seeded{"r_hat", {"--r-hat-at", "1", "--r-hat", "1e12"}, "R_hat 1e+12 ohm is not within a factor 2"}),
    [](const ::testing::TestParamInfo<Seeded>& i) { return std::string(i.param.name); });

// A flux driver whose loop does not act (r2r-fake-driver with K_p = K_i = 0: the feedforward alone) is off the
// reference by ~27 % rms of its peak, a working one by 0.4 %: the checker's 5 % fails the first.
TEST(DriverCheck, FailsAFluxLoopThatDoesNotTrack) {
  TempDir d;
  const fs::path config = d / "no-loop.yaml";
  write_text(config, "plant:\n  flux_loop:\n    kp: 0.0\n    ki: 0.0\n");
  const Finished r = check(d, fake_driver({"--config", config.string()}));
  EXPECT_EQ(r.code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("FAIL"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("the flux loop does not track"), std::string::npos) << r.out;
}

TEST(PythonDriver, PlaysItsOperationsAgainstR2rdInVoltageAndFluxActuation) {
  SKIP_PYTHON_UNDER_SANITIZERS();
  for (const bool flux : {false, true}) {
    SCOPED_TRACE(flux ? "flux" : "voltage");
    TempDir d;
    std::vector<std::pair<std::string, std::string>> replace{{"fsync: true ", "fsync: false"}, kPatient};
    if (flux) replace.push_back({"mapping: stops ", "actuation: flux\nmapping: stops "});
    Daemon daemon{d, config_from(source("configs/r2rd.yaml"), d / "r2rd.yaml", replace)};
    daemon.start({"--plant", "socket"});
    ASSERT_TRUE(daemon.ready()) << daemon.process.err();
    std::vector<std::string> args{daemon.driver().string(), "--operations", "5", "--spool", (d / "spool").string()};
    if (flux) args.push_back("--flux");
    fs::create_directory(d / "spool");
    const Finished drv = run(python(args), d.path(), 120);
    ASSERT_EQ(drv.code, 0) << drv.err << daemon.process.err();
    EXPECT_NE(drv.err.find("5 acknowledged"), std::string::npos) << drv.err;
    const auto h = history_on_disk(daemon.state());
    ASSERT_EQ(h.size(), 5u);
    EXPECT_TRUE(contiguous(h));
    for (const auto& r : h) EXPECT_NEAR(r["R_hat"].get<double>(), 50.0, 1e-6) << r.dump();
    EXPECT_TRUE(fs::is_empty(d / "spool")) << "every capture acknowledged and forgotten";
    // Its loop acts: the flux linkage rebuilt from its applied voltage follows the reference (driver-protocol.md).
    EXPECT_EQ(daemon.process.err().find("does not follow the flux loop"), std::string::npos) << daemon.process.err();
  }
}
