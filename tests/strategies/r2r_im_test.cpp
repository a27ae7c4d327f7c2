// R2R-IM (nelder_mead, case study §7) on Monte Carlo devices 0..4 of seed 1 under the paper's mapping: after 300
// operations J and the position tracking error are down from operation 1's (medians over the last 20).
#include <cstdio>

#include "device_loop.hpp"

namespace r2r {
namespace {

TEST(R2rIm, ThreeHundredOperationsCutJAndTrackingError) {
  int tracking_cut = 0;
  for (std::uint64_t d = 0; d < 5; ++d) {
    const std::vector<OperationRecord> r = test::run_device(test::device_config(d, Mapping::paper, "nelder_mead"), 300);
    const double J1 = test::ranked(r.front().metrics.J), N1 = test::ranked(r.front().metrics.nrmse_z);
    const double J = test::tail_median(r, 20, test::J_of), N = test::tail_median(r, 20, test::nrmse_of);
    std::printf("device %llu: J %.3e -> %.3e (x%.2e), NRMSE_z %.4f -> %.4f (x%.3f)\n",
                static_cast<unsigned long long>(d), J1, J, J / J1, N1, N, N / N1);
    EXPECT_LE(J, 0.1 * J1) << "device " << d;
    EXPECT_LT(N, N1) << "device " << d;
    if (N <= 0.3 * N1) ++tracking_cut;
  }
  EXPECT_GE(tracking_cut, 4) << "NRMSE_z cut to 30 % of operation 1's on fewer than four of five devices";
}

}  // namespace
}  // namespace r2r
