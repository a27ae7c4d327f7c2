#include "export_hdf5.hpp"

#include <hdf5.h>
#include <hdf5_hl.h>

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "export_data.hpp"

namespace r2r::sim {

namespace {

// An HDF5 call failed: what was being done (the library's own error stack is silenced, see below).
struct Hdf5Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Owns one HDF5 identifier and closes it with its close function.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t), const std::string& what) : id_(id), close_(close) {
    if (id_ < 0) throw Hdf5Error(what);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  hid_t get() const { return id_; }
  // Closes now, reporting failure (a file's close is where buffered data are written).
  void close(const std::string& what) {
    const herr_t r = close_(id_);
    id_ = -1;
    if (r < 0) throw Hdf5Error(what);
  }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

void check(herr_t r, const std::string& what) {
  if (r < 0) throw Hdf5Error(what);
}

void attribute(hid_t object, const char* name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
  check(H5Tset_size(type.get(), H5T_VARIABLE), "H5Tset_size");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset");
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  Handle a(H5Acreate2(object, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("attribute ") + name);
  const char* text = value.c_str();
  check(H5Awrite(a.get(), type.get(), &text), std::string("attribute ") + name);
}

template <class T>
void attribute(hid_t object, const char* name, const std::vector<T>& values, hid_t type) {
  const hsize_t n = values.size();
  Handle space(n == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, &n, nullptr), H5Sclose, "H5Screate");
  Handle a(H5Acreate2(object, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("attribute ") + name);
  if (n > 0) check(H5Awrite(a.get(), type, values.data()), std::string("attribute ") + name);
}

// A number as a scalar attribute (h5py reads it as a number, not as a one-element array).
void attribute(hid_t object, const char* name, std::uint64_t value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "H5Screate");
  Handle a(H5Acreate2(object, name, H5T_STD_U64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("attribute ") + name);
  check(H5Awrite(a.get(), H5T_NATIVE_UINT64, &value), std::string("attribute ") + name);
}

// A list of strings (variable-length UTF-8) as an attribute.
void attribute(hid_t object, const char* name, const std::vector<std::string>& values) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "H5Tcopy");
  check(H5Tset_size(type.get(), H5T_VARIABLE), "H5Tset_size");
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "H5Tset_cset");
  const auto n = static_cast<hsize_t>(values.size());
  Handle space(H5Screate_simple(1, &n, nullptr), H5Sclose, "H5Screate");
  Handle a(H5Acreate2(object, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           std::string("attribute ") + name);
  std::vector<const char*> text;
  for (const auto& v : values) text.push_back(v.c_str());
  check(H5Awrite(a.get(), type.get(), text.data()), std::string("attribute ") + name);
}

// Makes dataset `scale` (in `where`) a dimension scale named `label` and attaches it to dimension `dim` of
// each of `datasets` (h5py: ds.dims[dim][0] is the scale).
void attach_scale(hid_t where, const char* scale, const char* label, const std::vector<std::string>& datasets,
                  unsigned dim) {
  Handle s(H5Dopen2(where, scale, H5P_DEFAULT), H5Dclose, std::string("open ") + scale);
  if (H5DSis_scale(s.get()) <= 0) check(H5DSset_scale(s.get(), label), std::string("H5DSset_scale ") + scale);
  for (const std::string& name : datasets) {
    Handle d(H5Dopen2(where, name.c_str(), H5P_DEFAULT), H5Dclose, "open " + name);
    check(H5DSattach_scale(d.get(), s.get(), dim), "H5DSattach_scale " + std::string(scale) + " to " + name);
  }
}

// The units of theta_1..theta_9 in the state coordinates of case-study §3 (x1 = R_g0 + k_g z in 1/H,
// x2 = k_g v in 1/(H s), x3 = lambda in Wb): theta1 = k_s/m, theta2 = c/m, theta3, theta4 = k_g^2/m, theta5 = R_c0,
// theta6 = lambda_sat, theta7 = R, theta8 and theta9 the stops in x1.
const std::vector<std::string>& theta_units() {
  static const std::vector<std::string> u{"1/s^2", "1/s", "1/(H*s^2)", "1/(H*s^2*Wb^2)", "1/H",
                                          "Wb",    "Ohm", "1/H",       "1/H"};
  return u;
}

// A dataset of `dims` (rows × columns, or rows) written from `data` (row-major, memory type `mem`), stored as
// `file_type`, chunked by rows and compressed.
void dataset(hid_t group, const std::string& path, const std::string& name, const std::vector<hsize_t>& dims,
             hid_t file_type, hid_t mem, const void* data, const std::string& unit, const std::string& description) {
  const std::string where = path + "/" + name;
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose, where);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, where);
  bool empty = false;
  for (hsize_t d : dims) empty = empty || d == 0;
  if (!empty) {
    std::vector<hsize_t> chunk = dims;
    chunk[0] = std::min<hsize_t>(dims[0], 64);  // a few rows: reading one device's row stays cheap
    check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()), where + ": chunk");
    check(H5Pset_shuffle(dcpl.get()), where + ": shuffle");
    check(H5Pset_deflate(dcpl.get(), 4), where + ": deflate");
  }
  Handle d(H5Dcreate2(group, name.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose,
           where);
  if (!empty) check(H5Dwrite(d.get(), mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), where + ": write");
  if (!unit.empty()) attribute(d.get(), "unit", unit);
  if (!description.empty()) attribute(d.get(), "description", description);
}

void write_strategy(hid_t file, const RunRecords& run, std::size_t s, const nlohmann::json& meta) {
  const RunnerStrategy& st = run.job.strategies[s];
  const RecordLayout& layout = st.layout;
  const StrategyRecords& r = run.records[s];
  const std::string path = "/" + st.strategy.label;
  Handle g(H5Gcreate2(file, st.strategy.label.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose, path);
  attribute(g.get(), "id", st.strategy.spec.id);
  attribute(g.get(), "options", st.strategy.spec.options_yaml);
  attribute(g.get(), "plugin_version", st.plugin.version);
  attribute(g.get(), "fingerprint", hex64(st.fingerprint));
  attribute(g.get(), "adapted", layout.adapted, H5T_NATIVE_INT);
  attribute(g.get(), "run_description", meta["run_description"].get<std::string>());

  const auto D = static_cast<hsize_t>(r.devices.size());
  const auto K = static_cast<hsize_t>(layout.operations);
  const auto n = static_cast<std::size_t>(D * K);
  std::vector<std::uint64_t> device(r.devices.size());
  for (std::size_t i = 0; i < r.devices.size(); ++i) device[i] = r.devices[i].device;
  dataset(g.get(), path, "device", {D}, H5T_STD_U64LE, H5T_NATIVE_UINT64, device.data(), "", "device index i of S");
  std::vector<std::uint64_t> operation(static_cast<std::size_t>(K));
  for (std::size_t k = 0; k < operation.size(); ++k) operation[k] = k + 1;
  dataset(g.get(), path, "operation", {K}, H5T_STD_U64LE, H5T_NATIVE_UINT64, operation.data(), "",
          "operation k of each column (1-based)");
  std::vector<std::string> rows{"v_c_uncontrolled", "theta_true", "z_last"}, grid;

  std::vector<float> values(n);
  for (const ExportMetric& m : export_metrics(layout)) {
    for (std::size_t i = 0; i < r.devices.size(); ++i)
      for (int k = 0; k < layout.operations; ++k)
        values[i * K + static_cast<std::size_t>(k)] = r.devices[i].value(layout, k, m.field);
    dataset(g.get(), path, m.name, {D, K}, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, values.data(), m.unit, m.description);
    grid.push_back(m.name);
  }
  std::vector<std::uint8_t> flags(n);
  for (const ExportFlag& f : export_flags()) {
    for (std::size_t i = 0; i < r.devices.size(); ++i)
      for (std::size_t k = 0; k < K; ++k) flags[i * K + k] = (r.devices[i].flags[k] & f.bit) != 0 ? 1 : 0;
    dataset(g.get(), path, f.name, {D, K}, H5T_STD_U8LE, H5T_NATIVE_UINT8, flags.data(), "0/1", f.description);
    grid.push_back(f.name);
  }
  std::vector<double> unc(r.devices.size()), truth(r.devices.size() * 9);
  for (std::size_t i = 0; i < r.devices.size(); ++i) {
    unc[i] = r.devices[i].v_c_uncontrolled;
    for (int j = 1; j <= 9; ++j) truth[i * 9 + static_cast<std::size_t>(j - 1)] = r.devices[i].theta_true(j);
  }
  dataset(g.get(), path, "v_c_uncontrolled", {D}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, unc.data(), "m/s",
          "v_c of the device's own constant rated-voltage activation");
  dataset(g.get(), path, "theta_true", {D, 9}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, truth.data(), "per column: units",
          "theta_1..theta_9 = phi(rho) of the device (column j-1 is theta_j, its unit units[j-1])");
  {
    Handle d(H5Dopen2(g.get(), "theta_true", H5P_DEFAULT), H5Dclose, path + "/theta_true");
    attribute(d.get(), "units", theta_units());
  }
  const auto S = static_cast<hsize_t>(layout.samples);
  std::vector<float> z(static_cast<std::size_t>(D * S));
  for (std::size_t i = 0; i < r.devices.size(); ++i)
    std::copy(r.devices[i].z_last.begin(), r.devices[i].z_last.end(), z.begin() + static_cast<std::ptrdiff_t>(i * S));
  dataset(g.get(), path, "z_last", {D, S}, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, z.data(), "m",
          "z(t) of operation K at the times /t");
  // Dimension scales: rows are devices, columns operations (z_last's columns are the times /t).
  std::vector<std::string> by_device = grid;
  by_device.insert(by_device.end(), rows.begin(), rows.end());
  attach_scale(g.get(), "device", "device", by_device, 0);
  attach_scale(g.get(), "operation", "operation", grid, 1);
  attach_scale(file, "t", "t", {path + "/z_last"}, 1);
}

}  // namespace

Status write_hdf5_export(const RunRecords& run, const std::filesystem::path& path) {
  // Errors are reported as this tool's messages, not as the library's stack dump on stderr.
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  try {
    const nlohmann::json meta = export_metadata(run);
    Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose, "create the file");
    const hid_t f = file.get();
    attribute(f, "format", std::string(kExportFormat));
    attribute(f, "r2r_version", meta["r2r_version"].get<std::string>());
    attribute(f, "config", meta["config"].get<std::string>());
    attribute(f, "config_source", meta["config_source"].get<std::string>());
    attribute(f, "mapping", meta["mapping"].get<std::string>());
    attribute(f, "seed", run.job.settings.seed);
    attribute(f, "devices_in_run", run.job.settings.devices);
    attribute(f, "operations", static_cast<std::uint64_t>(run.job.settings.operations));
    attribute(f, "devices_exported", static_cast<std::uint64_t>(run.devices.size()));
    if (run.selection) attribute(f, "device_index", run.devices, H5T_NATIVE_UINT64);
    attribute(f, "plant", meta["plant"].get<std::string>());
    attribute(f, "metadata", meta.dump(2));
    const Timeline& tl = run.job.config.timeline;
    const int samples = run.job.strategies.front().layout.samples;
    std::vector<double> t(static_cast<std::size_t>(samples));
    for (int k = 0; k < samples; ++k) t[static_cast<std::size_t>(k)] = tl.t(k);
    dataset(f, "", "t", {static_cast<hsize_t>(samples)}, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, t.data(), "s",
            "sample times t_k of z_last");
    for (std::size_t s = 0; s < run.job.strategies.size(); ++s) write_strategy(f, run, s, meta["strategies"][s]);
    file.close("close (flush) the file");
  } catch (const Hdf5Error& e) {
    return fail(ExitCode::io_error, "cannot write HDF5 file " + path.string() + ": " + e.what() + " failed");
  }
  return ok_status();
}

}  // namespace r2r::sim
