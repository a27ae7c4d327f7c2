// r2r_dm: R2R-DM, the baseline: the same online Nelder–Mead on J_DM = v_c (case study §6, §7), which needs an
// impact sensor. Option impact: max (largest impact speed, default) | first (first-impact speed).
#include <string>

#include "../common/nelder_mead_strategy.hpp"
#include "r2r/adapt/cost.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"

namespace {

using r2r::plugins::Fnv1a;
using r2r::plugins::NelderMeadStrategy;
using r2r::plugins::OnlineNelderMead;

struct DmOptions {
  OnlineNelderMead::Options nm;
  bool use_first = false;
};

DmOptions parse_options(const r2r::sdk::Problem& problem) {
  r2r::sdk::OptionReader opts("r2r_dm", problem.options_yaml);
  DmOptions o;
  o.nm = r2r::plugins::read_nelder_mead_options(opts);
  o.use_first = opts.choice("impact", "max", {"max", "first"}) == "first";
  opts.finish();
  return o;
}

class NelderMeadDm final : public NelderMeadStrategy {
 public:
  explicit NelderMeadDm(const r2r::sdk::Problem& problem) : NelderMeadDm(problem, parse_options(problem)) {}

 private:
  NelderMeadDm(const r2r::sdk::Problem& problem, const DmOptions& o)
      : NelderMeadStrategy(problem, "r2r_dm", o.nm, Fnv1a().integer(o.use_first ? 1 : 0)),
        use_first_(o.use_first) {}

  // NaN with a sensor means no impact happened (the armature never landed): +∞, not an error. NaN without a
  // sensor means the plant cannot measure it: this strategy cannot work there, and says so.
  double cost(const r2r::sdk::Observation& obs) const override {
    if (!obs.impact_measured)
      throw r2r::sdk::Error(R2R_ERR_UNSUPPORTED,
                            "r2r_dm needs an impact-velocity measurement; the plant provides none");
    return r2r::cost_dm(obs.v_c, obs.v_c_first, use_first_);
  }

  bool use_first_;
};

}  // namespace

R2R_EXPORT_STRATEGY(NelderMeadDm, "r2r_dm", "1.0.0")
