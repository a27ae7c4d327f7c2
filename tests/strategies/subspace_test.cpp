// subspace (plugins/subspace) against nelder_mead on Monte Carlo devices 0..4 of seed 1: the operation at which
// J first falls to nelder_mead's operation-300 level (the median of its operations 281..300).
#include <cstdio>

#include "device_loop.hpp"

namespace r2r {
namespace {

// The first operation whose J is at most `level`, 0 if none.
int first_reaching(const std::vector<OperationRecord>& r, double level) {
  for (const OperationRecord& rec : r)
    if (test::ranked(rec.metrics.J) <= level) return static_cast<int>(rec.k);
  return 0;
}

int devices_reaching_sooner(Mapping mapping) {
  int sooner = 0;
  for (std::uint64_t d = 0; d < 5; ++d) {
    const std::vector<OperationRecord> nm = test::run_device(test::device_config(d, mapping, "nelder_mead"), 300);
    const std::vector<OperationRecord> ss = test::run_device(test::device_config(d, mapping, "subspace"), 300);
    const double level = test::tail_median(nm, 20, test::J_of);
    const int k_nm = first_reaching(nm, level), k_ss = first_reaching(ss, level);
    std::printf("%s device %llu: nelder_mead's level %.3e reached by nelder_mead at %d, by subspace at %d\n",
                to_string(mapping), static_cast<unsigned long long>(d), level, k_nm, k_ss);
    if (k_ss > 0 && k_ss < k_nm) ++sooner;
  }
  return sooner;
}

TEST(Subspace, ReachesNelderMeadsLevelSoonerUnderPaper) { EXPECT_GE(devices_reaching_sooner(Mapping::paper), 4); }

TEST(Subspace, ReachesNelderMeadsLevelSoonerUnderStops) { EXPECT_GE(devices_reaching_sooner(Mapping::stops), 3); }

}  // namespace
}  // namespace r2r
