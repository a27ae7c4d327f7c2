// `r2r-sim export --format csv`: a directory of plain CSV files (pandas.read_csv, one header line, SI units,
// shortest round-trip numbers, NaN as an empty field):
//   <label>.csv          one row per device and operation: device, k, v_c, t_c_error, t_near_error, nrmse_z, J,
//                        theta<j>_ratio..., closed_in_window, failure, fallback, clipped (0/1)
//   <label>_devices.csv  one row per device: device, v_c_uncontrolled, theta1_true..theta9_true
//   metadata.json        the run's description (export_data.hpp), also what each column means
// z(t) of the last operation is in the HDF5 export only.
#pragma once

#include <string>

#include "run_records.hpp"
#include "staged_output.hpp"
#include "status.hpp"

namespace r2r::sim {

// The text of <label>.csv and <label>_devices.csv of strategy s.
std::string operations_csv(const RunRecords& run, std::size_t s);
std::string devices_csv(const RunRecords& run, std::size_t s);

// Stages every file into `out`.
Status write_csv_export(const RunRecords& run, StagedOutput& out);

}  // namespace r2r::sim
