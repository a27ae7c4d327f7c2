// libr2r-driver (include/r2r/driver.h) against a real r2rd: the C example driver plays its operations, a
// capture spooled and never acknowledged survives the driver and is stored exactly once after the replay, the
// profile → capture path does not allocate (counted), and a driver r2rd refuses learns why.
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>

#include "daemon_test_support.hpp"
#include "r2r/driver.h"

using namespace r2r::daemon_test;

// ---- allocation counting (global operator new of this test binary: the library's allocations come here too).
// Under clang's ThreadSanitizer the runtime defines operator new/delete itself, linked whole into the executable
// (a second definition is a link error): there the count goes through the sanitizer's allocation hook, which sees
// malloc as well (as daemon/src/allocation_audit.cpp does).
#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define R2R_COUNT_WITH_SANITIZER_HOOK 1
#endif
#endif
#ifdef R2R_COUNT_WITH_SANITIZER_HOOK
#include <sanitizer/allocator_interface.h>
#endif
namespace {
std::atomic<long> g_allocations{0};
thread_local bool g_counting = false;
#ifdef R2R_COUNT_WITH_SANITIZER_HOOK
void count_allocation(const volatile void*, std::size_t) {
  if (g_counting) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
void ignore_free(const volatile void*) {}
[[maybe_unused]] const int g_hook = __sanitizer_install_malloc_and_free_hooks(count_allocation, ignore_free);
#else
void* counted(std::size_t n) {
  if (g_counting) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
#endif
}  // namespace
#ifndef R2R_COUNT_WITH_SANITIZER_HOOK
void* operator new(std::size_t n) { return counted(n); }
void* operator new[](std::size_t n) { return counted(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted(n);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
#endif

namespace {

constexpr std::uint32_t kSamples = 800;  // configs/r2rd.yaml: 8 ms at 100 kHz

struct SocketDaemon {
  explicit SocketDaemon(const std::string& shipped = "configs/r2rd.yaml")
      : daemon{d, config_from(source(shipped), d / "r2rd.yaml", {{"fsync: true ", "fsync: false"}, kPatient})} {
    daemon.start({"--plant", "socket"});
    ready = daemon.ready();
  }
  TempDir d;
  Daemon daemon;
  bool ready = false;
};

r2r_driver_config config_for(const fs::path& socket, const char* spool, double R0 = 50.0) {
  static std::string path;  // outlives the call: the config holds a pointer
  path = socket.string();
  r2r_driver_config c{};
  c.struct_size = sizeof c;
  c.socket_path = path.c_str();
  c.name = "library test";
  c.spool_dir = spool;
  c.capabilities = R2R_DRIVER_SENSES_CLOSED;
  c.power_up_R_hat = R0;
  c.f_s = 100e3;
  c.samples = kSamples;
  c.reconnect_delay = 0.05;
  return c;
}

// A capture r2rd accepts: a settled current, closed (sensed), R̂ measured.
r2r_driver_capture_data closed_capture(const std::vector<double>& i) {
  r2r_driver_capture_data c{};
  c.flags = R2R_CAPTURE_CLOSED_KNOWN | R2R_CAPTURE_CLOSED | R2R_CAPTURE_FAILURE_KNOWN;
  c.R_hat = 50.0;
  c.v_c = c.v_c_first = std::nan("");
  c.i = i.data();
  return c;
}

// Polls until no capture waits for its ack (or timeout_s).
bool drain(r2r_driver* d, double timeout_s) {
  return wait_until(
      [d] {
        r2r_driver_poll(d, 0.02);
        r2r_driver_stats s;
        r2r_driver_get_stats(d, &s);
        return s.unacked == 0;
      },
      timeout_s);
}

}  // namespace

TEST(DriverLibrary, TheExampleCoilDriverPlaysItsOperations) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const Finished drv = run({exe("r2r-example-coil-driver"), s.daemon.driver().string(), "6"}, s.d.path(), 60);
  ASSERT_EQ(drv.code, 0) << drv.err << s.daemon.process.err();
  EXPECT_NE(drv.err.find("6 acknowledged"), std::string::npos) << drv.err;
  const auto h = history_on_disk(s.daemon.state());
  ASSERT_EQ(h.size(), 6u);
  EXPECT_TRUE(contiguous(h));
  // Its R̂ is formed on the settled current: the coil's 50 Ω to rounding.
  for (const auto& r : h) EXPECT_NEAR(r["R_hat"].get<double>(), 50.0, 1e-6) << r.dump();
}

TEST(DriverLibrary, ASpooledCaptureOutlivesTheDriverAndIsStoredOnce) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const fs::path spool = s.d / "spool";
  fs::create_directory(spool);
  std::vector<double> i(kSamples, 0.3);
  const r2r_driver_config c = config_for(s.daemon.driver(), spool.c_str());
  char err[256];
  {
    r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
    ASSERT_NE(d, nullptr) << err;
    r2r_driver_profile p;
    ASSERT_EQ(r2r_driver_request(d, &p, 10), R2R_DRIVER_OK) << r2r_driver_last_error(d);
    EXPECT_EQ(p.operation, 1);
    EXPECT_TRUE(p.pull_in) << "daemon.driver.pull_in: always";
    EXPECT_EQ(p.pull_in_voltage, 30.0);
    const r2r_driver_capture_data cap = closed_capture(i);
    ASSERT_EQ(r2r_driver_capture(d, &p, &cap), R2R_DRIVER_OK) << r2r_driver_last_error(d);
    // Gone before the ack is read: the capture is on disk, the only copy the driver has.
    r2r_driver_close(d);
  }
  ASSERT_TRUE(fs::exists(spool / "1.r2rcap"));
  r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
  ASSERT_NE(d, nullptr) << err;
  r2r_driver_stats st;
  r2r_driver_get_stats(d, &st);
  EXPECT_EQ(st.unacked, 1) << "loaded from the spool";
  ASSERT_TRUE(drain(d, 20)) << r2r_driver_last_error(d);
  r2r_driver_get_stats(d, &st);
  EXPECT_EQ(st.replayed, 1);
  EXPECT_EQ(st.acknowledged, 1);
  EXPECT_FALSE(fs::exists(spool / "1.r2rcap")) << "forgotten once acknowledged";
  r2r_driver_profile p;
  ASSERT_EQ(r2r_driver_request(d, &p, 10), R2R_DRIVER_OK) << r2r_driver_last_error(d);
  EXPECT_EQ(p.operation, 2) << "operation 1 is not served again";
  const r2r_driver_capture_data cap = closed_capture(i);
  ASSERT_EQ(r2r_driver_capture(d, &p, &cap), R2R_DRIVER_OK);
  ASSERT_TRUE(drain(d, 20));
  r2r_driver_close(d);
  const auto h = history_on_disk(s.daemon.state());
  ASSERT_EQ(h.size(), 2u);
  EXPECT_TRUE(contiguous(h));
}

TEST(DriverLibrary, TheProfileToCapturePathDoesNotAllocate) {
  SocketDaemon s;
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const fs::path spool = s.d / "spool";
  fs::create_directory(spool);
  const r2r_driver_config c = config_for(s.daemon.driver(), spool.c_str());
  char err[256];
  r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
  ASSERT_NE(d, nullptr) << err;
  std::vector<double> i(kSamples, 0.3);
  const r2r_driver_capture_data cap = closed_capture(i);
  constexpr int kOperations = 8;
  long on_path = 0;
  for (int k = 0; k < kOperations; ++k) {
    ASSERT_TRUE(drain(d, 20)) << r2r_driver_last_error(d);  // connected (the first time) and acknowledged
    r2r_driver_profile p;
    const long before = g_allocations.load();
    g_counting = true;
    const int rq = r2r_driver_request(d, &p, 10);
    const int cp = rq == R2R_DRIVER_OK ? r2r_driver_capture(d, &p, &cap) : rq;
    g_counting = false;
    ASSERT_EQ(rq, R2R_DRIVER_OK) << r2r_driver_last_error(d);
    ASSERT_EQ(cp, R2R_DRIVER_OK) << r2r_driver_last_error(d);
    on_path += g_allocations.load() - before;
  }
  ASSERT_TRUE(drain(d, 20));
  EXPECT_EQ(on_path, 0) << "allocations on the request → capture path over " << kOperations << " operations";
  r2r_driver_stats st;
  r2r_driver_get_stats(d, &st);
  EXPECT_EQ(st.acknowledged, kOperations);
  r2r_driver_close(d);
  EXPECT_EQ(history_on_disk(s.daemon.state()).size(), static_cast<std::size_t>(kOperations));
}

TEST(DriverLibrary, ARefusedDriverIsToldWhy) {
  {
    SocketDaemon s;
    ASSERT_TRUE(s.ready) << s.daemon.process.err();
    const r2r_driver_config c = config_for(s.daemon.driver(), nullptr, 4.0);  // not this relay's coil
    char err[256];
    r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
    ASSERT_NE(d, nullptr) << err;
    r2r_driver_profile p;
    EXPECT_EQ(r2r_driver_request(d, &p, 10), R2R_DRIVER_REFUSED);
    EXPECT_NE(std::string(r2r_driver_last_error(d)).find("implausible"), std::string::npos)
        << r2r_driver_last_error(d);
    EXPECT_EQ(r2r_driver_poll(d, 0.1), R2R_DRIVER_REFUSED) << "for good";
    r2r_driver_close(d);
  }
  SocketDaemon s("configs/r2rd-dm.yaml");
  ASSERT_TRUE(s.ready) << s.daemon.process.err();
  const r2r_driver_config c = config_for(s.daemon.driver(), nullptr);  // no impact sensor
  char err[256];
  r2r_driver* d = r2r_driver_open(&c, err, sizeof err);
  ASSERT_NE(d, nullptr) << err;
  r2r_driver_profile p;
  EXPECT_EQ(r2r_driver_request(d, &p, 10), R2R_DRIVER_REFUSED);
  EXPECT_NE(std::string(r2r_driver_last_error(d)).find("needs a measured impact speed"), std::string::npos)
      << r2r_driver_last_error(d);
  r2r_driver_close(d);
}

TEST(DriverLibrary, OpenRefusesABadConfigAndADamagedSpool) {
  TempDir d;
  r2r_driver_config c = config_for(d / "none.sock", nullptr);
  char err[256];
  c.samples = 0;
  EXPECT_EQ(r2r_driver_open(&c, err, sizeof err), nullptr);
  EXPECT_NE(std::string(err).find("samples"), std::string::npos) << err;
  c.samples = kSamples;
  const fs::path spool = d / "spool";
  fs::create_directory(spool);
  write_text(spool / "7.r2rcap", "not a frame");
  c.spool_dir = spool.c_str();
  EXPECT_EQ(r2r_driver_open(&c, err, sizeof err), nullptr);
  EXPECT_NE(std::string(err).find("7.r2rcap is not a capture frame"), std::string::npos) << err;
}
