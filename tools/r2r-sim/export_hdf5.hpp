// `r2r-sim export --format hdf5`: one HDF5 file (HDF5 C API, Debian's libhdf5-dev), readable with h5py:
//   /                      attributes: format, r2r_version, config (YAML text), config_source, mapping, seed,
//                          devices_in_run (N), operations (K), devices_exported, device_index (--device-index
//                          runs), plant (the config's plant section), metadata (all of it as JSON)
//   /t                     float64 [samples]: the sample times of z_last, s
//   /<label>/              one group per strategy; attributes id, options, plugin_version, fingerprint, adapted,
//                          run_description
//   /<label>/device        uint64 [D]: the device index of each row (the dimension scale of every dataset's rows)
//   /<label>/operation     uint64 [K]: 1..K (the dimension scale of the [D × K] datasets' columns)
//   /<label>/<metric>      float32 [D × K]: v_c, t_c_error, t_near_error, nrmse_z, J, theta<j>_ratio (NaN where the
//                          record has none), each with attributes unit and description
//   /<label>/<flag>        uint8 [D × K]: closed_in_window, failure, fallback, clipped
//   /<label>/v_c_uncontrolled  float64 [D], m/s;  /<label>/theta_true  float64 [D × 9], attribute units: the
//                          unit of each theta_j;
//   /<label>/z_last        float32 [D × samples], m: z(t) of operation K (its columns' scale: /t)
// Numbers among the attributes (seed, devices_in_run, operations, devices_exported) are scalars.
// Column k − 1 is operation k. Datasets are chunked by rows and compressed (shuffle + deflate).
#pragma once

#include <filesystem>

#include "run_records.hpp"
#include "status.hpp"

namespace r2r::sim {

// Writes the file at `path` (created or replaced). Exit 4 naming the file and the HDF5 call that failed.
Status write_hdf5_export(const RunRecords& run, const std::filesystem::path& path);

}  // namespace r2r::sim
