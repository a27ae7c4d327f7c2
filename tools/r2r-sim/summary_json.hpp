// JSON pieces of the summaries (nlohmann-json). Non-finite numbers are written as null.
#pragma once

#include <nlohmann/json.hpp>

#include "r2r/config/config.hpp"
#include "r2r/experiment/metrics.hpp"
#include "r2r/model/rho.hpp"
#include "r2r/model/theta.hpp"

namespace r2r::sim {

// x when finite, else null (NaN: "not applicable", e.g. v_c without an impact).
nlohmann::json number_or_null(double x);
// {"m": ..., ..., "R": ..., "z_min": ..., "z_max": ...} in SI units.
nlohmann::json rho_json(const Rho& rho);
// [θ1, ..., θ9].
nlohmann::json theta_json(const Theta& theta);
// How the device was chosen: {"kind": "nominal"|"rho"|"seeded", "seed": S, "index": I}.
nlohmann::json device_spec_json(const DeviceSpec& device);
// Every field of OperationMetrics under its name (J, v_c, ..., R_hat).
nlohmann::json metrics_json(const OperationMetrics& m);
// Pretty-printed with a trailing newline.
std::string dump(const nlohmann::json& j);

}  // namespace r2r::sim
