#include "run_records.hpp"

#include <algorithm>
#include <filesystem>

#include "r2r/experiment/record_store.hpp"

namespace r2r::sim {

namespace fs = std::filesystem;

std::vector<std::uint64_t> manifest_device_index(const nlohmann::json& manifest) {
  if (!manifest.contains("device_index")) return {};
  return manifest.at("device_index").get<std::vector<std::uint64_t>>();
}

namespace {

Status read_device_index(const fs::path& dir, std::vector<std::uint64_t>* out) {
  std::string text;
  if (std::string e = read_whole_file(dir / kManifestName, &text); !e.empty()) return fail(ExitCode::bad_input, e);
  try {
    *out = manifest_device_index(nlohmann::json::parse(text));
  } catch (const nlohmann::json::exception& e) {
    return fail(ExitCode::bad_input, (dir / kManifestName).string() + ": not a valid manifest: " + e.what());
  }
  return ok_status();
}

// records/<label>/selection.rec of a --device-index run: exactly the manifest's devices, of this run.
Status load_selection(const fs::path& dir, const std::vector<std::uint64_t>& devices, RunRecords* out) {
  for (std::size_t s = 0; s < out->job.strategies.size(); ++s) {
    const RunnerStrategy& st = out->job.strategies[s];
    const fs::path file = dir / kRecordsDir / st.strategy.label / kSelectionFileName;
    std::string bytes;
    if (std::string e = read_whole_file(file, &bytes); !e.empty()) return fail(ExitCode::bad_input, e);
    ChunkFile f;
    if (std::string e = decode_chunk(bytes, file.string(), &f); !e.empty()) return fail(ExitCode::bad_input, e);
    bool same = f.fingerprint == st.fingerprint && f.label == st.strategy.label && f.layout == st.layout &&
                f.records.size() == devices.size();
    for (std::size_t k = 0; same && k < devices.size(); ++k) same = f.records[k].device == devices[k];
    if (!same)
      return fail(ExitCode::bad_input, "record file " + file.string() + " does not hold the devices of its manifest "
                                       "for this run (fingerprint, label, layout or device list differ)");
    StrategyRecords& r = out->records[s];
    r.devices = std::move(f.records);
    r.present.assign(r.devices.size(), 1);
  }
  out->devices = devices;
  out->selection = true;
  return ok_status();
}

}  // namespace

Status load_run_records(const std::vector<std::string>& dirs, RunRecords* out) {
  if (dirs.empty()) return fail(ExitCode::bad_input, "no result directory given");
  std::vector<StrategyRecords> full;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    MonteCarloJob job;
    Shard shard;
    bool complete = false;
    if (Status s = read_manifest(dirs[d], &job, &shard, &complete); !s.ok()) return s;
    std::vector<std::uint64_t> selected;
    if (Status s = read_device_index(dirs[d], &selected); !s.ok()) return s;
    if (!selected.empty()) {
      if (dirs.size() != 1)
        return fail(ExitCode::bad_input, dirs[d] + " is a --device-index run: give it alone");
      out->job = std::move(job);
      out->records.assign(out->job.strategies.size(), {});
      return load_selection(dirs[d], selected, out);
    }
    if (d == 0) {
      out->job = std::move(job);
      full.assign(out->job.strategies.size(), {});
      for (StrategyRecords& r : full) {
        r.devices.resize(static_cast<std::size_t>(out->job.settings.devices));
        r.present.assign(static_cast<std::size_t>(out->job.settings.devices), 0);
      }
    } else {
      bool same = job.strategies.size() == out->job.strategies.size();
      for (std::size_t s = 0; same && s < job.strategies.size(); ++s)
        same = job.strategies[s].strategy.label == out->job.strategies[s].strategy.label &&
               job.strategies[s].fingerprint == out->job.strategies[s].fingerprint;
      if (!same)
        return fail(ExitCode::bad_input, dirs[d] + " belongs to another run than " + dirs[0] +
                                             " (strategies, fingerprints, N, K or S differ)");
    }
    for (std::size_t s = 0; s < out->job.strategies.size(); ++s) {
      const fs::path rdir = fs::path(dirs[d]) / kRecordsDir / out->job.strategies[s].strategy.label;
      std::vector<fs::path> files;
      std::error_code ec;
      for (const auto& entry : fs::directory_iterator(rdir, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("chunk-", 0) == 0 && name.size() > 4 && name.compare(name.size() - 4, 4, ".rec") == 0)
          files.push_back(entry.path());
      }
      if (ec) return fail(ExitCode::bad_input, "cannot list " + rdir.string() + ": " + ec.message());
      std::sort(files.begin(), files.end());
      for (const fs::path& f : files)
        if (std::string e = load_chunk_into(f, out->job.strategies[s], out->job.settings, &full[s]); !e.empty())
          return fail(ExitCode::bad_input, e);
    }
  }
  for (std::size_t s = 0; s < full.size(); ++s)
    if (const std::uint64_t have = full[s].count_present(); have != out->job.settings.devices)
      return fail(ExitCode::bad_input,
                  "strategy '" + out->job.strategies[s].strategy.label + "': " + std::to_string(have) + " of " +
                      std::to_string(out->job.settings.devices) +
                      " devices recorded (an interrupted run: continue it with --resume; shards: give every shard "
                      "directory)");
  out->records = std::move(full);
  out->devices.resize(static_cast<std::size_t>(out->job.settings.devices));
  for (std::size_t i = 0; i < out->devices.size(); ++i) out->devices[i] = i;
  out->selection = false;
  return ok_status();
}

}  // namespace r2r::sim
