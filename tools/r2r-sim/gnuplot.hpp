// Running gnuplot on a script of tools/plot/ with positional arguments (gnuplot -c SCRIPT ARG1 ARG2 ...: no
// shell, no quoting of paths into gnuplot commands).
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "status.hpp"

namespace r2r::sim {

// The first executable `program` in the directories of $PATH.
std::optional<std::filesystem::path> find_on_path(const std::string& program);

// Where a plot script is: $R2R_PLOT_DIR/NAME if set, else <dir of r2r-sim>/../share/r2r/plot/NAME (installed),
// else the source tree's tools/plot/NAME (build tree). Empty when none exists; `tried` lists the candidates.
std::filesystem::path locate_plot_script(const std::string& name, std::vector<std::filesystem::path>* tried);

// Runs `gnuplot -c script args...` with stdin from /dev/null, stderr inherited; exit status 0 is success.
Status run_gnuplot(const std::filesystem::path& gnuplot, const std::filesystem::path& script,
                   const std::vector<std::string>& args);

}  // namespace r2r::sim
