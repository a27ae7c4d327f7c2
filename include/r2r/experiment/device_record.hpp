// What one device did under one strategy over its K operations (case study §9): per operation the metrics of
// the operation actually performed and θ̂_j/θ_j,true of every adapted j, flags, and z(t) of the last operation.
// Values are stored as float: 600 operations × 10 000 devices × 2 strategies fit in ~0.6 GB, and 24 bits of
// mantissa are far below every spread the percentiles describe.
#pragma once

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "r2r/model/theta.hpp"

namespace r2r {

// The per-operation values, in record order; θ̂_j/θ_j,true of the adapted components follow them.
enum RecordField : int {
  kFieldVc = 0,         // v_c, largest impact speed, m/s (NaN: no impact)
  kFieldTcError,        // t_c − t_ref, s (NaN: not closed at the end)
  kFieldTnearError,     // t_near − t_near,ref, s (NaN: never within near_gap)
  kFieldNrmseZ,         // NRMSE_z, 1
  kFieldJ,              // J_IM of the performed operation, A²·s
  kScalarFields
};
const char* record_field_name(int field);  // "v_c", "t_c_error", "t_near_error", "nrmse_z", "J"

// Per-operation flags.
namespace record_flag {
inline constexpr std::uint8_t kClosedInWindow = 1;  // held closed at t_f
inline constexpr std::uint8_t kFailure = 2;         // not closed at the end of the pull-in phase
inline constexpr std::uint8_t kFallback = 4;        // the ask was not used (out of bounds, infeasible, error)
inline constexpr std::uint8_t kClipped = 8;         // some sample of the profile was clipped to the supply
inline constexpr std::uint8_t kModelInadequate = 16; // the model-adequacy alarm (§11) is raised after this operation
// The closed detector (read_closed, what the strategy is told) against the simulator's gap at t_f (below the
// detector's closed_fraction of the stroke: closed); all 0 where it reads the truth, so a record only changes
// where the detector errs.
inline constexpr std::uint8_t kFalseClosed = 32;   // read closed, the gap is not below the threshold
inline constexpr std::uint8_t kMissedClosed = 64;  // read open, the gap is below the threshold
inline constexpr std::uint8_t kClosedUnread = 128; // the detector could not tell (no R̂, no current, NaN, λ̂ ≥ θ6)
}  // namespace record_flag

// The shape of every record of one strategy in one run.
struct RecordLayout {
  int operations = 0;        // K
  int samples = 0;           // window samples of z(t) of the last operation
  std::vector<int> adapted;  // 1-based θ indices with a θ̂_j/θ_j,true column, in order
  int fields() const { return kScalarFields + static_cast<int>(adapted.size()); }
  int theta_field(std::size_t a) const { return kScalarFields + static_cast<int>(a); }  // column of adapted[a]
  bool operator==(const RecordLayout&) const = default;
};

struct DeviceRecord {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t device = 0;            // index i of §8
  double v_c_uncontrolled = kNaN;      // v_c of the device's own constant rated-voltage activation, m/s
  Theta theta_true;                    // θ = φ(ρ) of the device (θ7 = R, θ8, θ9 its stop coordinates)
  std::vector<float> values;           // operations × fields, row k − 1 is operation k
  std::vector<std::uint8_t> flags;     // per operation, record_flag bits
  std::vector<float> z_last;           // z(t_k) of operation K, m

  void resize(const RecordLayout& layout);
  bool fits(const RecordLayout& layout) const;  // sizes match the layout
  float value(const RecordLayout& layout, int k, int field) const {  // k 0-based
    return values[static_cast<std::size_t>(k) * static_cast<std::size_t>(layout.fields()) +
                  static_cast<std::size_t>(field)];
  }
};

}  // namespace r2r
