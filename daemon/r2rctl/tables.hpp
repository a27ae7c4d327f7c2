// Human-readable renderings of r2rd's replies (r2rctl without --json).
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "record_table.hpp"

namespace r2r::ctl {

// The replies are taken by value: a field that is absent reads as null ("-"), never out of bounds. Their types
// are those of reply_check.hpp (checked before; a renderer may throw nlohmann::json::exception otherwise).
std::string render_status(nlohmann::json s);
std::string render_params(nlohmann::json p);
std::string render_history(nlohmann::json h);
std::string render_event(nlohmann::json e);
// The reply of pause, resume, save, strategy.select, reset, operate (queued) in words; any other as key: value.
std::string render_reply(const std::string& method, nlohmann::json result);
// `list`: one row per instance ({instance, pid, state, alarm, J, late, errors, strategy, operations, socket};
// an instance that could not be asked has only instance, socket and state no_access or unknown).
std::string render_instances(const std::vector<nlohmann::json>& instances, const std::string& runtime_dir);

}  // namespace r2r::ctl
