// Where plugins are looked for by default: R2R_PLUGIN_PATH, the administrator's directory (installed
// executables only), the installed plugin directory, the build tree's.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "r2r/adapt/plugin_loader.hpp"

#ifndef R2R_PLUGIN_INSTALL_RELDIR
#define R2R_PLUGIN_INSTALL_RELDIR "../lib/r2r/plugins"
#endif
#ifndef R2R_LOCAL_PLUGIN_DIR
#define R2R_LOCAL_PLUGIN_DIR "/usr/local/lib/r2r/plugins"
#endif

namespace fs = std::filesystem;

namespace r2r {

std::vector<fs::path> plugin_path_from_env(const char* value) {
  std::vector<fs::path> dirs;
  if (value == nullptr) return dirs;
  const std::string s(value);
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t colon = s.find(':', start);
    const std::size_t end = colon == std::string::npos ? s.size() : colon;
    if (end > start) dirs.emplace_back(s.substr(start, end - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  return dirs;
}

namespace {

// build/bin/r2r-sim, build/tests/x_test: the build directory above holds CMake's cache.
bool in_build_tree(const fs::path& exe) {
  std::error_code ec;
  return !exe.empty() && fs::exists(exe.parent_path().parent_path() / "CMakeCache.txt", ec);
}

}  // namespace

std::vector<fs::path> plugin_search_dirs(const char* plugin_path, const fs::path& exe, const fs::path& local_dir) {
  std::vector<fs::path> candidates = plugin_path_from_env(plugin_path);
  if (!local_dir.empty() && !in_build_tree(exe)) candidates.push_back(local_dir);
  if (!exe.empty()) {
    const fs::path bin = exe.parent_path();
    candidates.push_back((bin / R2R_PLUGIN_INSTALL_RELDIR).lexically_normal());     // installed tree
    candidates.push_back((bin / "../lib/r2r/plugins").lexically_normal());          // build tree
  }
  std::vector<fs::path> dirs;
  std::vector<fs::path> seen;
  for (const fs::path& d : candidates) {
    std::error_code ec;
    const fs::path key = fs::weakly_canonical(d, ec);
    const fs::path& k = ec ? d : key;
    bool repeated = false;
    for (const fs::path& s : seen) repeated = repeated || s == k;
    if (repeated) continue;
    seen.push_back(k);
    dirs.push_back(d);
  }
  return dirs;
}

fs::path local_plugin_dir() { return fs::path(R2R_LOCAL_PLUGIN_DIR); }

std::vector<fs::path> default_plugin_dirs() {
  std::error_code ec;
  // /proc/self/exe, not argv[0]: it is right whatever the working directory and however we were started.
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) exe.clear();
  return plugin_search_dirs(std::getenv("R2R_PLUGIN_PATH"), exe, local_plugin_dir());
}

}  // namespace r2r
