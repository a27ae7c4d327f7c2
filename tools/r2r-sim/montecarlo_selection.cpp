#include "montecarlo_selection.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <thread>

#include "cli_values.hpp"
#include "montecarlo_output.hpp"
#include "progress_meter.hpp"
#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/record_store.hpp"
#include "run_records.hpp"

namespace r2r::sim {

Status parse_device_index(const std::string& text, std::uint64_t devices, std::vector<std::uint64_t>* out) {
  std::vector<std::uint64_t> v;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, comma - start);
    std::uint64_t i = 0;
    if (!parse_uint64(item, &i))
      return fail(ExitCode::bad_input, "--device-index: '" + item + "' is not a device index (i[,j...], e.g. 3,17)");
    if (i >= devices)
      return fail(ExitCode::bad_input, "--device-index: device " + item + " is not among the N = " +
                                           std::to_string(devices) + " devices 0.." + std::to_string(devices - 1) +
                                           " of this run (raise --devices to reach it)");
    v.push_back(i);
    start = comma + 1;
  }
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  *out = std::move(v);
  return ok_status();
}

Status run_device_selection(const MonteCarloJob& job, const std::filesystem::path& dir, const SelectionOptions& o) {
  std::error_code ec;
  if (std::filesystem::exists(dir / kRecordsDir, ec) || std::filesystem::exists(dir / kManifestName, ec))
    return fail(ExitCode::bad_input, dir.string() + " holds an earlier run (records/, manifest.json): choose another "
                                     "--out for the selected devices");
  const std::size_t n_devices = job.device_index.size(), n_strategies = job.strategies.size();
  std::vector<DeviceJob> jobs(n_strategies);
  for (std::size_t s = 0; s < n_strategies; ++s)
    jobs[s] = {&job.config, &job.strategies[s].plugin, &job.strategies[s].strategy.spec, job.settings.seed,
               job.strategies[s].layout};
  // Compact records: records[s].devices[k] is device job.device_index[k], filled by index, not in completion order.
  std::vector<StrategyRecords> records(n_strategies);
  for (StrategyRecords& r : records) {
    r.devices.resize(n_devices);
    r.present.assign(n_devices, 1);
  }
  const std::size_t units = n_devices * n_strategies;
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<std::int64_t> operations{0};
  std::mutex mutex;
  std::string error;
  const auto t0 = std::chrono::steady_clock::now();
  auto worker = [&] {
    for (std::size_t u; (u = next.fetch_add(1)) < units;) {
      const std::size_t s = u / n_devices, k = u % n_devices;
      DeviceRecord record;
      if (std::string e = simulate_device(jobs[s], job.device_index[k], &record, &operations); !e.empty()) {
        std::lock_guard<std::mutex> lock(mutex);
        if (error.empty()) error = "strategy " + job.strategies[s].strategy.label + ", " + e;
        next.store(units);
        return;
      }
      records[s].devices[k] = std::move(record);
      done.fetch_add(1);
    }
  };
  ProgressMeter meter("montecarlo", o.progress_bar);
  const int threads = std::max(1, std::min(o.threads, static_cast<int>(units)));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
  RunProgress p;
  p.operations_total = static_cast<std::int64_t>(units) * job.settings.operations;
  p.units_total = units;
  auto report = [&] {
    p.operations_done = operations.load();
    p.units_done = done.load();
    p.elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    meter.update(p);
  };
  for (;;) {  // progress on this thread until every unit is done or one failed
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (!error.empty()) break;
    }
    if (done.load() >= units) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    report();
  }
  for (std::thread& t : pool) t.join();
  report();
  meter.finish();
  if (!error.empty()) return fail(ExitCode::internal, error);
  std::printf("montecarlo: %zu devices (%s) x %zu strategies, %lld operations in %s s\n", n_devices,
              [&] {
                std::string l;
                for (std::uint64_t i : job.device_index) l += (l.empty() ? "" : ",") + std::to_string(i);
                return l;
              }()
                  .c_str(),
              n_strategies, static_cast<long long>(operations.load()), format_short(p.elapsed_s).c_str());

  // The records (checksummed, tied to this run's fingerprints), then the manifest naming the selection.
  for (std::size_t s = 0; s < n_strategies; ++s) {
    const RunnerStrategy& st = job.strategies[s];
    std::vector<const DeviceRecord*> list;
    for (const DeviceRecord& r : records[s].devices) list.push_back(&r);
    const std::filesystem::path rdir = dir / kRecordsDir / st.strategy.label;
    std::filesystem::create_directories(rdir, ec);
    if (ec) return fail(ExitCode::io_error, "cannot create " + rdir.string() + ": " + ec.message());
    if (std::string e = write_file_atomically(rdir / kSelectionFileName,
                                              encode_chunk(st.fingerprint, st.strategy.label, 0, Shard{}, st.layout, list));
        !e.empty())
      return fail(ExitCode::io_error, e);
  }
  nlohmann::json manifest = manifest_json(job, Shard{}, true, p.elapsed_s, operations.load(), threads);
  manifest["device_index"] = job.device_index;
  if (Status s = write_manifest(dir, manifest); !s.ok()) return s;
  std::string headline;
  if (Status s = write_montecarlo_outputs(job, records, dir, {threads, o.plot}, &headline); !s.ok()) return s;
  std::printf("montecarlo: %s; wrote %s/report.md\n", headline.c_str(), dir.string().c_str());
  return ok_status();
}

}  // namespace r2r::sim
