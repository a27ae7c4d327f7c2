// One operation record as a table row: what `r2rctl watch`, `r2rctl history` and `r2rd --foreground` print,
// so that the daemon's terminal and its client show the same columns (k, kind, J, v_c, NRMSE_z, R_hat, closed:
// what r2rd read, truth: the simulator's, flags).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace r2r::ctl {

std::string render_history_header();
std::string render_record_row(const nlohmann::json& record);

}  // namespace r2r::ctl
