#include "r2r/experiment/montecarlo_runner.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "r2r/experiment/device_simulation.hpp"
#include "r2r/experiment/record_store.hpp"

namespace r2r {

std::uint64_t StrategyRecords::count_present() const {
  return static_cast<std::uint64_t>(std::count(present.begin(), present.end(), std::uint8_t{1}));
}

namespace {

std::string hex(std::uint64_t x) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

// Reads `file` and checks that it is a chunk of this strategy's run; `want_chunk`/`want_shard` pin which one.
std::string read_checked(const std::filesystem::path& file, const RunnerStrategy& s, const MonteCarloSettings& settings,
                         std::optional<std::uint64_t> want_chunk, std::optional<Shard> want_shard, ChunkFile* out) {
  std::string bytes;
  if (std::string e = read_whole_file(file, &bytes); !e.empty()) return e;
  if (std::string e = decode_chunk(bytes, file.string(), out); !e.empty()) return e;
  const std::string where = "record file " + file.string() + ": ";
  if (out->fingerprint != s.fingerprint)
    return where + "belongs to another run (fingerprint " + hex(out->fingerprint) + ", this run " +
           hex(s.fingerprint) + ": the config, the strategy, its plugin version, N, K, S or the chunk size differ); "
           "remove it or choose another --out";
  if (out->label != s.strategy.label) return where + "holds strategy '" + out->label + "', expected '" + s.strategy.label + "'";
  if (!(out->layout == s.layout)) return where + "has another record layout than this run";
  if (want_chunk && out->chunk != *want_chunk)
    return where + "holds chunk " + std::to_string(out->chunk) + ", its name says " + std::to_string(*want_chunk);
  if (want_shard && !(out->shard == *want_shard))
    return where + "belongs to shard " + out->shard.str() + ", this run is shard " + want_shard->str();
  const std::vector<std::uint64_t> expected = chunk_devices(settings, out->chunk, out->shard);
  bool same = expected.size() == out->records.size();
  for (std::size_t k = 0; same && k < expected.size(); ++k) same = out->records[k].device == expected[k];
  if (!same) return where + "does not hold exactly the devices of chunk " + std::to_string(out->chunk) + ", shard " + out->shard.str();
  return {};
}

// The checked chunk `f`, read from `file`, into *records: its records, or (streamed) only which devices it holds.
void store(ChunkFile& f, const std::filesystem::path& file, StrategyRecords* records) {
  for (DeviceRecord& r : f.records) {
    const auto i = static_cast<std::size_t>(r.device);
    records->present[i] = 1;
    if (!records->streamed) records->devices[i] = std::move(r);
  }
  if (records->streamed) records->files.push_back(file);
}

struct Unit {
  std::size_t strategy;
  std::uint64_t device;
  std::uint64_t chunk;
};

}  // namespace

std::string load_chunk_into(const std::filesystem::path& file, const RunnerStrategy& strategy,
                            const MonteCarloSettings& settings, StrategyRecords* records) {
  ChunkFile f;
  if (std::string e = read_checked(file, strategy, settings, std::nullopt, std::nullopt, &f); !e.empty()) return e;
  for (const DeviceRecord& r : f.records)
    if (r.device >= records->present.size() || records->present[static_cast<std::size_t>(r.device)] != 0)
      return "record file " + file.string() + ": device " + std::to_string(r.device) +
             " is already recorded by another file (overlapping shards?)";
  store(f, file, records);
  return {};
}

RunnerOutcome run_montecarlo(const Config& config, const std::vector<RunnerStrategy>& strategies,
                             const RunnerOptions& options, std::vector<StrategyRecords>* records) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  RunnerOutcome outcome;
  const MonteCarloSettings& settings = options.settings;
  const std::uint64_t n_chunks = chunk_count(settings);
  const std::size_t n_strategies = strategies.size();

  records->assign(n_strategies, {});
  for (StrategyRecords& r : *records) {
    r.devices.resize(static_cast<std::size_t>(settings.devices));
    r.present.assign(static_cast<std::size_t>(settings.devices), 0);
    r.streamed = !options.keep_records;
  }

  // What is already on disk, what is left to do: units ordered chunk by chunk so that chunks complete (and are
  // written) one after the other.
  std::vector<Unit> units;
  auto remaining = std::make_unique<std::atomic<std::int64_t>[]>(n_strategies * n_chunks);
  for (std::size_t s = 0; s < n_strategies; ++s) {
    std::error_code ec;
    const std::filesystem::path dir = options.records_dir / strategies[s].strategy.label;
    std::filesystem::create_directories(dir, ec);
    if (ec) {
      outcome.failure = RunnerOutcome::Failure::io;
      outcome.error = "cannot create " + dir.string() + ": " + ec.message();
      return outcome;
    }
  }
  for (std::uint64_t c = 0; c < n_chunks; ++c) {
    const std::vector<std::uint64_t> devices = chunk_devices(settings, c, options.shard);
    for (std::size_t s = 0; s < n_strategies; ++s) {
      remaining[s * n_chunks + c].store(static_cast<std::int64_t>(devices.size()));
      if (devices.empty()) continue;
      const std::filesystem::path file =
          options.records_dir / strategies[s].strategy.label / chunk_file_name(c, options.shard);
      std::error_code ec;
      if (std::filesystem::exists(file, ec)) {
        if (!options.resume) {
          outcome.failure = RunnerOutcome::Failure::records;
          outcome.error = "record file " + file.string() + " of an earlier run exists: pass --resume to continue "
                          "that run, or choose another --out";
          return outcome;
        }
        ChunkFile f;
        if (std::string e = read_checked(file, strategies[s], settings, c, options.shard, &f); !e.empty()) {
          outcome.failure = RunnerOutcome::Failure::records;
          outcome.error = e;
          return outcome;
        }
        store(f, file, &(*records)[s]);
        outcome.units_resumed += devices.size();
        remaining[s * n_chunks + c].store(0);
        continue;
      }
      for (std::uint64_t i : devices) units.push_back({s, i, c});
    }
  }

  std::vector<DeviceJob> jobs(n_strategies);
  for (std::size_t s = 0; s < n_strategies; ++s)
    jobs[s] = {&config, &strategies[s].plugin, &strategies[s].strategy.spec, settings.seed, strategies[s].layout};

  std::atomic<std::uint64_t> units_done{0}, chunks_written{0};
  std::uint64_t next = 0;  // the next unit to dispatch (under `dispatch`)
  std::mutex dispatch;
  std::atomic<std::int64_t> operations_done{0};
  std::atomic<bool> stop{false}, hook_stopped{false};
  std::mutex mutex;  // error, finished, cv, the streamed records' file lists
  std::condition_variable cv;
  std::string error;
  RunnerOutcome::Failure failure = RunnerOutcome::Failure::none;
  int finished = 0;

  auto write_chunk = [&](std::size_t s, std::uint64_t c) -> std::string {
    const StrategyRecords& r = (*records)[s];
    std::vector<const DeviceRecord*> chunk;
    for (std::uint64_t i : chunk_devices(settings, c, options.shard)) chunk.push_back(&r.devices[static_cast<std::size_t>(i)]);
    const RunnerStrategy& st = strategies[s];
    const std::string bytes = encode_chunk(st.fingerprint, st.strategy.label, c, options.shard, st.layout, chunk);
    const std::filesystem::path file = options.records_dir / st.strategy.label / chunk_file_name(c, options.shard);
    if (std::string e = write_file_atomically(file, bytes); !e.empty()) return e;
    if (r.streamed) {
      // Only this thread touches the chunk's records now (the other units of the chunk are done).
      StrategyRecords& w = (*records)[s];
      for (std::uint64_t i : chunk_devices(settings, c, options.shard)) w.devices[static_cast<std::size_t>(i)] = DeviceRecord{};
      std::lock_guard<std::mutex> lock(mutex);
      w.files.push_back(file);
    }
    return {};
  };
  auto fail = [&](RunnerOutcome::Failure kind, std::string e) {
    std::lock_guard<std::mutex> lock(mutex);
    if (error.empty()) error = std::move(e), failure = kind;
    stop.store(true);
  };
  const std::uint64_t lanes = static_cast<std::uint64_t>(std::max(1, options.lanes));
  auto worker = [&] {
    std::vector<DeviceRecord> record(lanes);
    std::vector<DeviceRecord*> record_ptr;
    for (DeviceRecord& r : record) record_ptr.push_back(&r);
    std::vector<std::uint64_t> devices;
    while (!stop.load(std::memory_order_relaxed) &&
           !(options.interrupt != nullptr && options.interrupt->load(std::memory_order_relaxed))) {
      // Up to `lanes` consecutive units of one strategy and chunk (never past the test hook's limit).
      std::uint64_t first = 0, count = 0;
      {
        std::lock_guard<std::mutex> lock(dispatch);
        std::uint64_t limit = units.size();
        if (options.stop_after_units >= 0) limit = std::min(limit, static_cast<std::uint64_t>(options.stop_after_units));
        first = next;
        if (first >= limit) {
          if (first < units.size()) hook_stopped.store(true);
          break;
        }
        count = 1;
        while (count < lanes && first + count < limit && units[first + count].strategy == units[first].strategy &&
               units[first + count].chunk == units[first].chunk)
          ++count;
        next = first + count;
      }
      const Unit& unit = units[first];
      std::string e;
      if (count == 1) {
        e = simulate_device(jobs[unit.strategy], unit.device, record_ptr[0], &operations_done);
      } else {
        devices.clear();
        for (std::uint64_t j = 0; j < count; ++j) devices.push_back(units[first + j].device);
        e = simulate_devices(jobs[unit.strategy], devices, std::span(record_ptr).first(count), &operations_done);
      }
      if (!e.empty()) {
        fail(RunnerOutcome::Failure::simulation, "strategy " + strategies[unit.strategy].strategy.label + ", " + e);
        break;
      }
      // By index, never in completion order: the results do not depend on the thread count.
      StrategyRecords& r = (*records)[unit.strategy];
      for (std::uint64_t j = 0; j < count; ++j) {
        const auto i = static_cast<std::size_t>(units[first + j].device);
        r.devices[i] = std::move(record[j]);
        r.present[i] = 1;
      }
      units_done.fetch_add(count);
      // acq_rel: the last unit of a chunk sees every record of that chunk written by the other threads.
      if (remaining[unit.strategy * n_chunks + unit.chunk].fetch_sub(static_cast<std::int64_t>(count),
                                                                      std::memory_order_acq_rel) ==
          static_cast<std::int64_t>(count)) {
        if (std::string we = write_chunk(unit.strategy, unit.chunk); !we.empty()) {
          fail(RunnerOutcome::Failure::io, we);
          break;
        }
        chunks_written.fetch_add(1);
      }
    }
    std::lock_guard<std::mutex> lock(mutex);
    ++finished;
    cv.notify_all();
  };

  const int threads = static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(
      static_cast<std::size_t>(std::max(1, options.threads)), units.size())));
  const std::int64_t operations_total = static_cast<std::int64_t>(units.size()) * settings.operations;
  auto report = [&] {
    if (!options.progress) return;
    RunProgress p;
    p.operations_done = operations_done.load();
    p.operations_total = operations_total;
    p.units_done = units_done.load();
    p.units_total = units.size();
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - t0).count();
    options.progress(p);
  };
  if (!units.empty()) {
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    {
      std::unique_lock<std::mutex> lock(mutex);
      const auto period = std::chrono::duration<double>(std::max(0.01, options.progress_period_s));
      while (finished < threads) {
        cv.wait_for(lock, period);
        lock.unlock();
        report();
        lock.lock();
      }
    }
    for (std::thread& t : pool) t.join();
  }
  report();

  outcome.error = error;
  outcome.failure = failure;
  outcome.units_run = units_done.load();
  outcome.chunks_written = chunks_written.load();
  outcome.operations_run = operations_done.load();
  outcome.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  outcome.complete = error.empty() && outcome.units_run == units.size();
  for (StrategyRecords& r : *records) std::sort(r.files.begin(), r.files.end());  // in chunk order, however run
  outcome.interrupted = error.empty() && !outcome.complete;
  return outcome;
}

}  // namespace r2r
