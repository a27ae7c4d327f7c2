// `r2r-sim merge` of the shard directories of `r2r-sim robustness --shard k/n`: the results a single run of the
// sweep writes, byte for byte (merge dispatches here when the first directory is a sweep's).
#pragma once

#include <string>
#include <vector>

#include "status.hpp"

namespace r2r::sim {

// Exit 2: a directory without a sweep manifest, directories of different sweeps, a corrupt, foreign or
// overlapping record file, devices missing (a shard not given). Exit 5: a given shard is not complete. Nothing
// is written on either.
Status run_robustness_merge(const std::vector<std::string>& dirs, const std::string& out_dir, int threads, bool plot);

}  // namespace r2r::sim
