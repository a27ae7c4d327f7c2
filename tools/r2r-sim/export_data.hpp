// What `r2r-sim export` writes, the same in every format: per strategy and per operation the recorded metrics
// and θ̂_j/θ_j,true (devices × operations), the outcome flags, per device its uncontrolled v_c and θ_true, and
// z(t) of the last operation; with the run's description (config, seed, N, K, plant, strategies, units).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_records.hpp"

namespace r2r::sim {

inline constexpr const char* kExportFormat = "r2r-montecarlo-export/1";

// A devices × operations column of values.
struct ExportMetric {
  std::string name;         // v_c, t_c_error, t_near_error, nrmse_z, J, theta<j>_ratio
  int field = 0;            // the record field (RecordField or layout.theta_field)
  std::string unit;         // "m/s", "s", "1", "A^2*s"
  std::string description;  // one line
};
std::vector<ExportMetric> export_metrics(const RecordLayout& layout);

// A devices × operations column of 0/1.
struct ExportFlag {
  std::string name;  // closed_in_window, failure, fallback, clipped
  std::uint8_t bit = 0;
  std::string description;
};
const std::vector<ExportFlag>& export_flags();

// The `plant:` block of the config text as written (comments and blank lines dropped): the simulated plant the
// records come from. "" when the config has none (the defaults).
std::string plant_section(const std::string& config_text);

// Everything about the run that is not a record: format, r2r version, config text and source, mapping, seed, N,
// K, the device selection, the plant section, per strategy label, id, options, plugin version, fingerprint,
// adapted components and the run description the fingerprint hashes, and the units.
nlohmann::json export_metadata(const RunRecords& run);

}  // namespace r2r::sim
