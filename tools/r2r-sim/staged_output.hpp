// All-or-nothing output of one command into a directory: every file is first written to DIR/.NAME.tmp and
// fsync'ed; commit() renames them into place and fsyncs DIR. Until commit() succeeds nothing named NAME exists
// because of this run; a failed or abandoned stage removes its temporaries (and DIR itself if this run created it
// and it is empty). Not copyable: it owns the temporaries.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "status.hpp"

namespace r2r::sim {

class StagedOutput {
 public:
  explicit StagedOutput(std::filesystem::path dir) : dir_(std::move(dir)) {}
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;
  ~StagedOutput();

  // Creates DIR (and parents) when missing. Call before anything else.
  Status open();

  // Writes `content` to DIR/.name.tmp and syncs it.
  Status write(const std::string& name, std::string_view content);
  // Reserves DIR/.name.tmp for a file that another program writes (gnuplot); call seal() once it is written.
  std::filesystem::path reserve(const std::string& name);
  // Checks that the reserved temporary exists and is non-empty, and syncs it.
  Status seal(const std::string& name);

  // Renames every staged file into place in staging order (so the last one, e.g. summary.json, appears last)
  // and syncs DIR. On a failed rename the files already renamed by this commit are removed again.
  Status commit();
  // Removes every temporary (also done by the destructor when commit() did not succeed).
  void abandon();

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path final_path(const std::string& name) const { return dir_ / name; }
  std::filesystem::path temp_path(const std::string& name) const { return dir_ / ("." + name + ".tmp"); }

 private:
  std::filesystem::path dir_;
  bool created_dir_ = false;
  bool committed_ = false;
  std::vector<std::string> names_;  // staged, in order
};

}  // namespace r2r::sim
