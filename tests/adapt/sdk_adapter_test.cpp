// The C++ adapter's trampolines, in process: what crosses the C table when a strategy throws, and how C
// structs become std types.
#include <cmath>
#include <cstring>
#include <new>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "r2r/sdk/strategy.hpp"

namespace r2r::sdk {
namespace {

// Behaves according to the first option byte, to exercise each failure path.
class Scripted final : public Strategy {
 public:
  explicit Scripted(const Problem& p) : p_(p) {
    if (p.options_yaml == "reject") throw Error(R2R_ERR_INVALID_OPTIONS, "unknown option 'x'");
    if (p.options_yaml == "std") throw std::runtime_error("plain exception");
    if (p.options_yaml == "oom") throw std::bad_alloc();
    if (p.options_yaml == "int") throw 42;
  }
  void ask(ThetaOut t) override {
    for (std::size_t j = 0; j < kThetaSize; ++j) t[j] = p_.theta_nominal[j] + static_cast<double>(tells_);
  }
  void tell(const Observation& o) override {
    if (o.failure) throw Error(R2R_ERR_UNSUPPORTED, std::string(600, 'x'));  // longer than the buffer
    last_ = o.i.empty() ? -1.0 : o.i[0];
    impact_ = o.impact_measured;
    ++tells_;
  }
  double best(ThetaOut t) override {
    ask(t);
    return last_;
  }
  std::string save_state() override { return std::string("state:") + std::to_string(tells_); }
  void load_state(std::string_view b) override {
    if (b.substr(0, 6) != "state:") throw Error(R2R_ERR_INVALID_STATE, "bad");
    tells_ = std::stoi(std::string(b.substr(6)));
  }

  Problem p_;
  int tells_ = 0;
  double last_ = 0;
  bool impact_ = false;
};

const r2r_strategy_api kApi = detail::make_api<Scripted>("scripted", "9.9");

r2r_problem problem(const char* options) {
  static const int32_t adapted[] = {1, 2};
  static const double lo[] = {0.5, 0.5}, hi[] = {2, 2};
  r2r_problem p{};
  p.struct_size = sizeof p;
  for (int j = 0; j < 9; ++j) p.theta_nominal[j] = j + 1.0;
  p.adapted = adapted;
  p.n_adapted = 2;
  p.lower = lo;
  p.upper = hi;
  p.options_yaml = options;
  p.options_yaml_len = std::strlen(options);
  p.t_f = 8e-3;
  return p;
}

TEST(SdkAdapter, TableHeader) {
  EXPECT_EQ(kApi.struct_size, sizeof(r2r_strategy_api));
  EXPECT_EQ(kApi.abi_major, R2R_STRATEGY_ABI_MAJOR);
  EXPECT_STREQ(kApi.id, "scripted");
}

TEST(SdkAdapter, ExceptionsFromCreateBecomeCodes) {
  struct Case {
    const char* options;
    int32_t code;
    const char* message;
  };
  for (const Case& c : {Case{"reject", R2R_ERR_INVALID_OPTIONS, "unknown option 'x'"},
                        Case{"std", R2R_ERR_INTERNAL, "plain exception"},
                        Case{"oom", R2R_ERR_OUT_OF_MEMORY, "out of memory"},
                        Case{"int", R2R_ERR_INTERNAL, "unknown exception in strategy plugin"}}) {
    r2r_error e{};
    const r2r_problem p = problem(c.options);
    EXPECT_EQ(kApi.create(&p, &e), nullptr) << c.options;
    EXPECT_EQ(e.code, c.code) << c.options;
    EXPECT_STREQ(e.message, c.message);
  }
}

TEST(SdkAdapter, CallsRoundTripThroughTheTable) {
  r2r_error e{};
  const r2r_problem p = problem("");
  r2r_strategy_handle* h = kApi.create(&p, &e);
  ASSERT_NE(h, nullptr);
  double theta[9];
  ASSERT_EQ(kApi.ask(h, theta, 9, &e), R2R_OK);
  EXPECT_EQ(theta[8], 9.0);

  double i[3] = {0.25, 0.5, 0.75}, y[3] = {0, 0, 0}, u[3] = {1, 1, 1};
  r2r_observation o{};
  o.struct_size = sizeof o;
  o.flags = R2R_OBS_IMPACT_MEASURED;
  o.n = 3;
  o.i = i;
  o.y2_hat = y;
  o.u = u;
  o.forced_cost = std::nan("");
  ASSERT_EQ(kApi.tell(h, &o, &e), R2R_OK);
  double cost = 0;
  ASSERT_EQ(kApi.best(h, theta, 9, &cost, &e), R2R_OK);
  EXPECT_EQ(cost, 0.25);
  EXPECT_EQ(theta[0], 2.0);
  EXPECT_TRUE(reinterpret_cast<Scripted*>(h)->impact_);

  // A message longer than the buffer is truncated and NUL-terminated.
  o.flags = R2R_OBS_FAILURE;
  EXPECT_EQ(kApi.tell(h, &o, &e), R2R_ERR_UNSUPPORTED);
  EXPECT_EQ(std::strlen(e.message), R2R_ERROR_MESSAGE_SIZE - 1);

  // An observation with n > 0 but null samples, or from an older host, is refused before the class sees it.
  o.flags = 0;
  o.i = nullptr;
  EXPECT_EQ(kApi.tell(h, &o, &e), R2R_ERR_INVALID_ARGUMENT);
  o.i = i;
  o.struct_size = 16;
  EXPECT_EQ(kApi.tell(h, &o, &e), R2R_ERR_INVALID_ARGUMENT);

  std::string saved;
  const auto sink = [](void* ctx, const char* b, std::size_t n) -> int32_t {
    static_cast<std::string*>(ctx)->append(b, n);
    return 0;
  };
  ASSERT_EQ(kApi.save_state(h, sink, &saved, &e), R2R_OK);
  EXPECT_EQ(saved, "state:1");
  EXPECT_EQ(kApi.load_state(h, "nope", 4, &e), R2R_ERR_INVALID_STATE);
  EXPECT_EQ(kApi.load_state(h, nullptr, 3, &e), R2R_ERR_INVALID_ARGUMENT);
  EXPECT_EQ(kApi.load_state(h, "state:5", 7, &e), R2R_OK);
  EXPECT_EQ(kApi.ask(h, theta, 9, &e), R2R_OK);
  EXPECT_EQ(theta[0], 6.0);
  EXPECT_EQ(kApi.ask(nullptr, theta, 9, &e), R2R_ERR_INVALID_ARGUMENT);
  kApi.destroy(h);
}

TEST(SdkAdapter, ProblemIsCopiedIntoStdTypes) {
  const r2r_problem p = problem("a: 1");
  const Problem q = Problem::from_c(p);
  EXPECT_EQ(q.adapted, (std::vector<int>{1, 2}));
  EXPECT_EQ(q.options_yaml, "a: 1");
  EXPECT_EQ(q.theta_nominal[6], 7.0);
  EXPECT_EQ(q.geometry.t_f, 8e-3);
  r2r_problem bad = p;
  bad.adapted = nullptr;
  EXPECT_THROW(Problem::from_c(bad), Error);
}

// ABI 1.2's sensor: copied when the host's struct has it; a 1.1 host's struct (it ends where the sensor begins)
// and a zero-filled block are no sensor; values that are no sensor are refused by name.
TEST(SdkAdapter, TheSensorOfABI12IsReadOnlyWhereTheHostsStructHasIt) {
  r2r_problem p = problem("");
  p.sensor_gain = 1.01, p.sensor_offset = 2e-3, p.sensor_cutoff = 5e4, p.sensor_q = 0.5, p.sensor_delay = 1.25;
  p.sensor_order = 2;
  const Problem q = Problem::from_c(p);
  EXPECT_EQ(q.sensor.gain, 1.01);
  EXPECT_EQ(q.sensor.offset, 2e-3);
  EXPECT_EQ(q.sensor.cutoff, 5e4);
  EXPECT_EQ(q.sensor.order, 2);
  EXPECT_EQ(q.sensor.q, 0.5);
  EXPECT_EQ(q.sensor.delay, 1.25);
  EXPECT_TRUE(q.sensor.active());

  r2r_problem older = p;  // the same bytes from a 1.1 host: its struct_size stops before them
  older.struct_size = static_cast<std::uint32_t>(kProblemSize_1_1);
  EXPECT_FALSE(Problem::from_c(older).sensor.active());
  EXPECT_EQ(Problem::from_c(problem("")).sensor.gain, 1.0);  // zero-filled

  for (int field = 0; field < 4; ++field) {
    r2r_problem bad = p;
    if (field == 0) bad.sensor_gain = 0.0;
    if (field == 1) bad.sensor_cutoff = -1.0;
    if (field == 2) bad.sensor_order = 3;
    if (field == 3) bad.sensor_delay = std::nan("");
    try {
      (void)Problem::from_c(bad);
      ADD_FAILURE() << "field " << field << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), R2R_ERR_INVALID_ARGUMENT);
      EXPECT_NE(std::string(e.what()).find("sensor_"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace r2r::sdk
