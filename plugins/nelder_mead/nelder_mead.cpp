// nelder_mead: R2R-IM, online Nelder–Mead on J_IM = Σ (i_k − ŷ2,k)² / f_s (case study §6, §7).
#include <string>

#include "../common/nelder_mead_strategy.hpp"
#include "r2r/sdk/options.hpp"
#include "r2r/sdk/strategy.hpp"

namespace {

using r2r::plugins::NelderMeadStrategy;
using r2r::plugins::OnlineNelderMead;

struct ImOptions {
  OnlineNelderMead::Options nm;
  r2r::plugins::RecoveryOptions recovery;
};

ImOptions parse_options(const r2r::sdk::Problem& problem) {
  r2r::sdk::OptionReader opts("nelder_mead", problem.options_yaml);
  ImOptions o;
  o.nm = r2r::plugins::read_nelder_mead_options(opts);
  o.recovery = r2r::plugins::read_recovery_options(opts);
  opts.finish();
  return o;
}

class NelderMeadIm final : public NelderMeadStrategy {
 public:
  explicit NelderMeadIm(const r2r::sdk::Problem& problem) : NelderMeadIm(problem, parse_options(problem)) {}

 private:
  NelderMeadIm(const r2r::sdk::Problem& problem, const ImOptions& o)
      : NelderMeadStrategy(problem, "nelder_mead", o.nm, r2r::plugins::Fnv1a(), o.recovery) {}

  double cost(const r2r::sdk::Observation& obs) const override { return r2r::plugins::im_cost_of(obs, id()); }
};

}  // namespace

R2R_EXPORT_STRATEGY(NelderMeadIm, "nelder_mead", "1.0.0")
