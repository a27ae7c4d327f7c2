// r2r-sim export: the per-device, per-operation records of a Monte Carlo run (records/*.rec, r2r's own checkpoint
// format) as a file other tools load: HDF5 (h5py, MATLAB, Julia) or CSV (pandas, R, a spreadsheet).
#include <cstdio>
#include <memory>

#include "command.hpp"
#include "export_csv.hpp"
#include "export_hdf5.hpp"
#include "run_records.hpp"
#include "staged_output.hpp"

namespace r2r::sim {

namespace {

struct ExportOptions {
  std::vector<std::string> dirs;
  std::string format = "hdf5";
  std::string out;
};

const char* kFooter =
    "Reads:\n"
    "  DIR/manifest.json and DIR/records/ of a 'r2r-sim montecarlo' run: one directory, every shard directory\n"
    "  of a --shard k/n run, or one --device-index run. No plugin is loaded; every record file is checked\n"
    "  (fingerprint, label, layout, checksum) and every device must be recorded exactly once.\n"
    "Writes:\n"
    "  --format hdf5 (default): one file, default DIR/montecarlo.h5 (the first DIR):\n"
    "    /<label>/<metric>  float32 devices x operations: v_c [m/s], t_c_error, t_near_error [s], nrmse_z [1],\n"
    "                       J [A^2*s], theta<j>_ratio [1]; NaN where the record has none\n"
    "    /<label>/<flag>    uint8 devices x operations: closed_in_window, failure, fallback, clipped\n"
    "    /<label>/device, v_c_uncontrolled, theta_true (devices x 9), z_last (devices x samples, at /t)\n"
    "    attributes: config (text), seed, devices_in_run, operations, plant, device_index, per strategy its id,\n"
    "    options, plugin version, fingerprint; 'metadata' holds all of it as JSON. Column k-1 is operation k.\n"
    "      import h5py; f = h5py.File('montecarlo.h5'); f['r2r_im/v_c'][:, -1]   # v_c of every device at K\n"
    "  --format csv: a directory, default DIR/csv: <label>.csv (one row per device and operation: device, k,\n"
    "    the metrics, the flags), <label>_devices.csv (device, v_c_uncontrolled, theta<j>_true), metadata.json.\n"
    "      import pandas; d = pandas.read_csv('csv/r2r_im.csv', float_precision='round_trip')\n"
    "      d[d.k == d.k.max()].v_c.median()\n"
    "  Written atomically: nothing appears under the output name unless everything was written.\n\n";

Status run_export(const ExportOptions& o) {
  RunRecords run;
  if (Status s = load_run_records(o.dirs, &run); !s.ok()) return s;
  const std::filesystem::path first(o.dirs.front());
  if (o.format == "csv") {
    StagedOutput out(o.out.empty() ? first / "csv" : std::filesystem::path(o.out));
    if (Status s = out.open(); !s.ok()) return s;
    if (Status s = write_csv_export(run, out); !s.ok()) return s;
    if (Status s = out.commit(); !s.ok()) return s;
    std::printf("export: %zu strategies x %zu devices x %d operations; wrote %s/\n", run.job.strategies.size(),
                run.devices.size(), run.job.settings.operations, out.dir().string().c_str());
    return ok_status();
  }
  const std::filesystem::path file = o.out.empty() ? first / "montecarlo.h5" : std::filesystem::path(o.out);
  const std::filesystem::path dir = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");
  StagedOutput out(dir);
  if (Status s = out.open(); !s.ok()) return s;
  const std::string name = file.filename().string();
  if (Status s = write_hdf5_export(run, out.reserve(name)); !s.ok()) return s;
  if (Status s = out.seal(name); !s.ok()) return s;
  if (Status s = out.commit(); !s.ok()) return s;
  std::printf("export: %zu strategies x %zu devices x %d operations; wrote %s\n", run.job.strategies.size(),
              run.devices.size(), run.job.settings.operations, file.string().c_str());
  return ok_status();
}

}  // namespace

Registration register_export(CLI::App& app) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* cmd = app.add_subcommand("export", "The per-device, per-operation Monte Carlo records as HDF5 or CSV, "
                                               "for h5py, pandas and the like.");
  cmd->add_option("dirs", o->dirs, "Result directory of 'r2r-sim montecarlo' (or every shard directory of one run).")
      ->required()
      ->type_name("DIR...");
  cmd->add_option("--format", o->format, "hdf5 (one file) or csv (a directory).")
      ->check(CLI::IsMember({"hdf5", "csv"}))
      ->type_name("hdf5|csv");
  cmd->add_option("--out", o->out, "Output file (hdf5; default DIR/montecarlo.h5) or directory (csv; default DIR/csv).")
      ->type_name("PATH");
  cmd->footer(std::string(kFooter) + common_footer());
  return {cmd, [o] { return run_export(*o); }};
}

}  // namespace r2r::sim
