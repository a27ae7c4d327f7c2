// Human-readable renderings of r2rd's replies (r2rctl without --json).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "record_table.hpp"

namespace r2r::ctl {

std::string render_status(const nlohmann::json& s);
std::string render_params(const nlohmann::json& p);
std::string render_history(const nlohmann::json& h);
std::string render_event(const nlohmann::json& e);
// The reply of pause, resume, save, strategy.select, reset, operate (queued) in words; any other as key: value.
std::string render_reply(const std::string& method, const nlohmann::json& result);
// `list`: one row per running instance ({instance, pid, state, strategy, operations, socket}).
std::string render_instances(const std::vector<nlohmann::json>& instances, const std::string& runtime_dir);

}  // namespace r2r::ctl
