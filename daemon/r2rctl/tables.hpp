// Human-readable renderings of r2rd's replies (r2rctl without --json).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace r2r::ctl {

std::string render_status(const nlohmann::json& s);
std::string render_params(const nlohmann::json& p);
std::string render_history(const nlohmann::json& h);
std::string render_history_header();
std::string render_record_row(const nlohmann::json& r);
std::string render_event(const nlohmann::json& e);

}  // namespace r2r::ctl
