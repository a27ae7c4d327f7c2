// Loading strategy plugins (.so) by file or by id (plugin ABI: r2r/sdk/strategy_abi.h).
//
// Files are opened with dlopen(RTLD_NOW | RTLD_LOCAL) and never closed: a StrategyPlugin, and every strategy
// created from it, stays valid for the life of the process, whatever happens to the loader's results.
// Plugin files follow the naming rule r2r_strategy_<id>.so (what r2r_add_strategy_plugin produces); a scan
// only looks at files of that form, the id inside the table is what counts.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "r2r/adapt/plugin_error.hpp"
#include "r2r/sdk/strategy_abi.h"

namespace r2r {

// A loaded, validated plugin. Copyable: it only points into a library that is never unloaded.
struct StrategyPlugin {
  std::string id;
  std::string version;
  std::filesystem::path file;  // canonical path of the .so
  std::uint32_t abi_major = 0;
  std::uint32_t api_minor = 0;
  const r2r_strategy_api* api = nullptr;
};

struct PluginLoad {
  std::optional<StrategyPlugin> plugin;  // set on success
  PluginError error;                     // meaningful when !ok()
  bool ok() const { return plugin.has_value(); }
};

struct PluginScan {
  std::vector<std::filesystem::path> dirs;  // the directories searched, in order (missing ones included)
  std::vector<StrategyPlugin> plugins;      // every valid plugin found, first occurrence of each id
  std::vector<StrategyPlugin> shadowed;     // the same id in a later directory than the one in plugins
  std::vector<PluginError> errors;          // files that failed to load, and duplicate ids in one directory
};

// "r2r_strategy_<id>.so".
std::string plugin_file_name(std::string_view id);

// Opens and validates one file (any name).
PluginLoad load_strategy_plugin(const std::filesystem::path& file);

// Opens every r2r_strategy_*.so in `dirs` (a file reached twice through different dirs counts once); an id in
// several directories is the first directory's (the others are listed as shadowed).
PluginScan scan_strategy_plugins(const std::vector<std::filesystem::path>& dirs);

// The plugin whose table declares `id`. The directories are in order of precedence: the first one that holds
// a plugin of that id wins, and the same id in later ones is shadowed (docs/plugin-guide.md, "Where plugins are
// found"). Fails with duplicate_id when two files of that first directory declare it, and with unknown_id
// listing what was found (and what failed to load) otherwise. Files that fail to load do not prevent finding
// another id.
PluginLoad find_strategy(std::string_view id, const std::vector<std::filesystem::path>& dirs);
PluginLoad find_strategy(std::string_view id);  // in default_plugin_dirs()

// The directories searched by default, in order of precedence, without repetitions:
//   1. each entry of the colon-separated R2R_PLUGIN_PATH;
//   2. the administrator's directory (R2R_LOCAL_PLUGIN_DIR at build time, /usr/local/lib/r2r/plugins), not for
//      an executable of a build tree (one whose directory's parent holds a CMakeCache.txt), so that a build
//      and its tests never see the machine's plugins;
//   3. <dir of the executable>/<relative install path> (the installed tree, e.g. ../lib/x86_64-linux-gnu/r2r/
//      plugins);
//   4. <dir of the executable>/../lib/r2r/plugins (the build tree: build/bin, build/tests → build/lib/r2r/plugins).
std::vector<std::filesystem::path> default_plugin_dirs();
// The same from explicit inputs: R2R_PLUGIN_PATH's value (or null), the executable (empty: unknown) and the
// administrator's directory (empty: none).
std::vector<std::filesystem::path> plugin_search_dirs(const char* plugin_path, const std::filesystem::path& exe,
                                                      const std::filesystem::path& local_dir);
// R2R_LOCAL_PLUGIN_DIR, the administrator's plugin directory this build searches (empty: none).
std::filesystem::path local_plugin_dir();

// R2R_PLUGIN_PATH split at ':' (empty entries dropped).
std::vector<std::filesystem::path> plugin_path_from_env(const char* value);

}  // namespace r2r
