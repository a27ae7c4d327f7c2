// Opening, validating and finding strategy plugins. Libraries are never dlclose'd: strategies created from
// them, and their private threads, may outlive any loader result, and unloading code that registered
// thread-locals or atexit handlers is a classic source of crashes at exit.
#include <dlfcn.h>

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "r2r/adapt/plugin_loader.hpp"
#include "r2r/adapt/strategy_id.hpp"

namespace fs = std::filesystem;

namespace r2r {
namespace {

constexpr const char* kFilePrefix = "r2r_strategy_";
constexpr const char* kFileSuffix = ".so";

PluginLoad failure(PluginErrorKind kind, const fs::path& file, std::string message) {
  PluginLoad r;
  r.error.kind = kind;
  r.error.file = file.string();
  r.error.message = std::move(message);
  return r;
}

std::string dl_message() {
  const char* e = dlerror();
  return e != nullptr ? std::string(e) : std::string("no reason given");
}

bool valid_id(const char* id) { return id != nullptr && is_valid_strategy_id(id); }

bool plugin_file(const fs::path& p) {
  const std::string name = p.filename().string();
  const std::size_t np = std::strlen(kFilePrefix), ns = std::strlen(kFileSuffix);
  return name.size() > np + ns && name.compare(0, np, kFilePrefix) == 0 &&
         name.compare(name.size() - ns, ns, kFileSuffix) == 0;
}

// Every valid plugin in dirs, duplicates included, plus the files that failed; dir_of[k]: the index in dirs of
// the directory plugins[k] was found in.
struct RawScan {
  std::vector<fs::path> dirs;
  std::vector<StrategyPlugin> plugins;
  std::vector<std::size_t> dir_of;
  std::vector<PluginError> errors;
};

RawScan raw_scan(const std::vector<fs::path>& dirs) {
  RawScan scan;
  scan.dirs = dirs;
  std::vector<fs::path> seen;
  for (std::size_t d = 0; d < dirs.size(); ++d) {
    const fs::path& dir = dirs[d];
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec))
      if (plugin_file(e.path())) files.push_back(e.path());
    std::sort(files.begin(), files.end());  // a deterministic order for listings and for "first occurrence"
    for (const fs::path& f : files) {
      const fs::path canon = fs::weakly_canonical(f, ec);
      if (std::find(seen.begin(), seen.end(), canon) != seen.end()) continue;
      seen.push_back(canon);
      PluginLoad l = load_strategy_plugin(f);
      if (l.ok()) {
        scan.plugins.push_back(*l.plugin);
        scan.dir_of.push_back(d);
      } else
        scan.errors.push_back(l.error);
    }
  }
  return scan;
}

std::string listing(const RawScan& scan) {
  std::string s = "Found: ";
  if (scan.plugins.empty()) s += "no plugins";
  for (std::size_t k = 0; k < scan.plugins.size(); ++k)
    s += (k ? ", " : "") + scan.plugins[k].id + " (" + scan.plugins[k].file.string() + ")";
  s += ". Searched: ";
  if (scan.dirs.empty()) s += "no directories";
  for (std::size_t k = 0; k < scan.dirs.size(); ++k) {
    std::error_code ec;
    s += (k ? ", " : "") + scan.dirs[k].string() + (fs::is_directory(scan.dirs[k], ec) ? "" : " (missing)");
  }
  s += ".";
  if (!scan.errors.empty()) {
    s += " Failed to load:";
    for (const PluginError& e : scan.errors) s += " [" + std::string(to_string(e.kind)) + "] " + e.message;
  }
  s += " Set R2R_PLUGIN_PATH (colon-separated directories) to search elsewhere.";
  return s;
}

}  // namespace

std::string plugin_file_name(std::string_view id) { return kFilePrefix + std::string(id) + kFileSuffix; }

PluginLoad load_strategy_plugin(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec))
    return failure(PluginErrorKind::file_not_found, file, "strategy plugin file not found: " + file.string());
  fs::path canon = fs::canonical(file, ec);
  if (ec) canon = fs::absolute(file);

  dlerror();
  // RTLD_NOW: an unresolved symbol fails here, with a message, not later in the middle of an operation.
  // RTLD_LOCAL: plugins cannot see each other's symbols (two plugins may bundle different library versions).
  void* lib = dlopen(canon.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (lib == nullptr)
    return failure(PluginErrorKind::dlopen_failed, canon,
                   "cannot load strategy plugin " + canon.string() + ": " + dl_message());

  dlerror();
  void* sym = dlsym(lib, R2R_STRATEGY_ENTRY_POINT);
  if (sym == nullptr)
    return failure(PluginErrorKind::missing_entry_point, canon,
                   canon.string() + " is not a strategy plugin: it does not export " R2R_STRATEGY_ENTRY_POINT
                                    " (" + dl_message() + ")");
  r2r_strategy_plugin_init_fn init = nullptr;
  static_assert(sizeof(init) == sizeof(sym));
  std::memcpy(&init, &sym, sizeof(init));  // object → function pointer, the POSIX-sanctioned way

  const r2r_strategy_api* api = init(R2R_STRATEGY_ABI_MAJOR);
  if (api == nullptr)
    return failure(PluginErrorKind::init_returned_null, canon,
                   canon.string() + ": " R2R_STRATEGY_ENTRY_POINT " returned no function table");

  // struct_size and abi_major are the two fields every ABI major keeps in place: read them, then trust the rest.
  constexpr std::size_t kHeader = offsetof(r2r_strategy_api, abi_major) + sizeof(api->abi_major);
  if (api->struct_size < kHeader)
    return failure(PluginErrorKind::table_too_small, canon,
                   canon.string() + ": function table of " + std::to_string(api->struct_size) +
                       " bytes, expected at least " + std::to_string(sizeof(r2r_strategy_api)));
  if (api->abi_major != R2R_STRATEGY_ABI_MAJOR)
    return failure(PluginErrorKind::abi_mismatch, canon,
                   canon.string() + ": strategy ABI major " + std::to_string(api->abi_major) +
                       ", expected " + std::to_string(R2R_STRATEGY_ABI_MAJOR) +
                       " (rebuild the plugin against this version of r2r)");
  if (api->struct_size < sizeof(r2r_strategy_api))
    return failure(PluginErrorKind::table_too_small, canon,
                   canon.string() + ": function table of " + std::to_string(api->struct_size) +
                       " bytes, expected at least " + std::to_string(sizeof(r2r_strategy_api)) + " (ABI " +
                       std::to_string(R2R_STRATEGY_ABI_MAJOR) + "." + std::to_string(R2R_STRATEGY_API_MINOR) +
                       ")");
  if (!valid_id(api->id))
    return failure(PluginErrorKind::invalid_table, canon,
                   canon.string() + ": strategy id " +
                       (api->id ? "'" + std::string(api->id) + "'" : std::string("(null)")) +
                       " is not of the form [a-z][a-z0-9_]* (at most 64 characters)");
  if (api->version == nullptr || api->create == nullptr || api->destroy == nullptr || api->ask == nullptr ||
      api->tell == nullptr || api->best == nullptr || api->save_state == nullptr || api->load_state == nullptr)
    return failure(PluginErrorKind::invalid_table, canon,
                   canon.string() + ": strategy '" + api->id + "' has a null version or function pointer");

  PluginLoad r;
  r.plugin = StrategyPlugin{api->id, api->version, canon, api->abi_major, api->api_minor, api};
  return r;
}

PluginScan scan_strategy_plugins(const std::vector<fs::path>& dirs) {
  RawScan raw = raw_scan(dirs);
  PluginScan scan;
  scan.dirs = raw.dirs;
  scan.errors = raw.errors;
  std::vector<std::size_t> kept_dir;  // kept_dir[k]: the directory of scan.plugins[k]
  for (std::size_t k = 0; k < raw.plugins.size(); ++k) {
    const StrategyPlugin& p = raw.plugins[k];
    const auto first = std::find_if(scan.plugins.begin(), scan.plugins.end(),
                                    [&](const StrategyPlugin& q) { return q.id == p.id; });
    if (first == scan.plugins.end()) {
      scan.plugins.push_back(p);
      kept_dir.push_back(raw.dir_of[k]);
      continue;
    }
    if (kept_dir[static_cast<std::size_t>(first - scan.plugins.begin())] != raw.dir_of[k]) {
      scan.shadowed.push_back(p);  // an earlier directory has it: that one is used
      continue;
    }
    PluginError e;
    e.kind = PluginErrorKind::duplicate_id;
    e.file = p.file.string();
    e.message = "duplicate strategy id '" + p.id + "': " + first->file.string() + " and " + p.file.string();
    scan.errors.push_back(std::move(e));
  }
  return scan;
}

PluginLoad find_strategy(std::string_view id, const std::vector<fs::path>& dirs) {
  const RawScan raw = raw_scan(dirs);
  // The matches of the first directory that has any (raw.plugins is in directory order): later directories'
  // files of the id are shadowed, two of that directory are ambiguous.
  std::vector<const StrategyPlugin*> matches;
  std::size_t first_dir = 0;
  for (std::size_t k = 0; k < raw.plugins.size(); ++k) {
    if (raw.plugins[k].id != id) continue;
    if (matches.empty()) first_dir = raw.dir_of[k];
    if (raw.dir_of[k] == first_dir) matches.push_back(&raw.plugins[k]);
  }
  if (matches.size() == 1) {
    PluginLoad r;
    r.plugin = *matches.front();
    return r;
  }
  if (matches.empty())
    return failure(PluginErrorKind::unknown_id, "",
                   "no strategy plugin with id '" + std::string(id) + "'. " + listing(raw));
  std::string files;
  for (std::size_t k = 0; k < matches.size(); ++k) files += (k ? " and " : "") + matches[k]->file.string();
  PluginLoad r = failure(PluginErrorKind::duplicate_id, matches[1]->file,
                         "duplicate strategy id '" + std::string(id) + "': " + files + ", in " +
                             matches[0]->file.parent_path().string() +
                             " (remove one of them)");
  return r;
}

PluginLoad find_strategy(std::string_view id) { return find_strategy(id, default_plugin_dirs()); }

}  // namespace r2r
