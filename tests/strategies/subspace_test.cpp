// subspace (plugins/subspace) against nelder_mead on Monte Carlo devices 0..4 of seed 1: the operation from
// which J stays at nelder_mead's operation-300 level (the median of its operations 281..300), in the median
// of every 20 consecutive operations from there on.
#include <cstdio>

#include "device_loop.hpp"

namespace r2r {
namespace {

// The operation from which J stays at nelder_mead's level: the first k such that every window of
// kWindow consecutive operations from k to the end of the run has its median J at or below `level`; 0 if
// none. One low spike is not reaching a level: it has to hold (a window's median ignores a spike either way).
constexpr std::size_t kWindow = 20;

int first_staying(const std::vector<OperationRecord>& r, double level) {
  if (r.size() < kWindow) return 0;
  int k = 0;
  for (std::size_t j = r.size() - kWindow + 1; j-- > 0;) {
    std::vector<double> window;
    for (std::size_t i = j; i < j + kWindow; ++i) window.push_back(test::ranked(r[i].metrics.J));
    if (test::median(window) > level) break;
    k = static_cast<int>(r[j].k);
  }
  return k;
}

int devices_reaching_sooner(Mapping mapping) {
  int sooner = 0;
  for (std::uint64_t d = 0; d < 5; ++d) {
    const std::vector<OperationRecord> nm = test::run_device(test::device_config(d, mapping, "nelder_mead"), 300);
    const std::vector<OperationRecord> ss = test::run_device(test::device_config(d, mapping, "subspace"), 300);
    const double level = test::tail_median(nm, 20, test::J_of);
    const int k_nm = first_staying(nm, level), k_ss = first_staying(ss, level);
    std::printf("%s device %llu: nelder_mead's level %.3e held from operation %d by nelder_mead, %d by subspace\n",
                to_string(mapping), static_cast<unsigned long long>(d), level, k_nm, k_ss);
    if (k_ss > 0 && k_ss < k_nm) ++sooner;
  }
  return sooner;
}

TEST(Subspace, ReachesNelderMeadsLevelSoonerUnderPaper) { EXPECT_GE(devices_reaching_sooner(Mapping::paper), 4); }

TEST(Subspace, ReachesNelderMeadsLevelSoonerUnderStops) { EXPECT_GE(devices_reaching_sooner(Mapping::stops), 3); }

}  // namespace
}  // namespace r2r
