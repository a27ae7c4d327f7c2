// Where plugins are looked for by default: R2R_PLUGIN_PATH, then next to the executable.
#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

#include "r2r/adapt/plugin_loader.hpp"

#ifndef R2R_PLUGIN_INSTALL_RELDIR
#define R2R_PLUGIN_INSTALL_RELDIR "../lib/r2r/plugins"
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

std::vector<fs::path> default_plugin_dirs() {
  std::vector<fs::path> candidates = plugin_path_from_env(std::getenv("R2R_PLUGIN_PATH"));
  std::error_code ec;
  // /proc/self/exe, not argv[0]: it is right whatever the working directory and however we were started.
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path bin = exe.parent_path();
    candidates.push_back((bin / "../lib/r2r/plugins").lexically_normal());          // build tree
    candidates.push_back((bin / R2R_PLUGIN_INSTALL_RELDIR).lexically_normal());     // installed tree
  }
  std::vector<fs::path> dirs;
  std::vector<fs::path> seen;
  for (const fs::path& d : candidates) {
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

}  // namespace r2r
