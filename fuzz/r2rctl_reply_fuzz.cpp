// Fuzz target `r2rctl_reply`: r2rctl's checks of r2rd's replies and the tables it renders from them.
// Per input: the bytes parsed as one JSON value (not JSON: nothing to do, as r2rctl skips such a line); then, as
// the result of every method r2rctl renders, as an event and as a greeting, checked; whatever the checks accept
// is rendered. Properties: no check throws or crashes, a value the checks accept renders without an exception
// (so r2rctl never aborts on a reply of unexpected types), and the rendered text has no terminal control
// character but newlines.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include <nlohmann/json.hpp>

#include "reply_check.hpp"
#include "tables.hpp"

using nlohmann::json;

namespace {

void no_controls(const std::string& text) {
  for (const char c : text) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && u != '\n') || u == 0x7f) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const json j = json::parse(data, data + size, nullptr, false);
  if (j.is_discarded()) return 0;
  try {
    if (r2r::ctl::check_result("status", j).empty()) no_controls(r2r::ctl::render_status(j));
    if (r2r::ctl::check_result("params", j).empty()) no_controls(r2r::ctl::render_params(j));
    if (r2r::ctl::check_result("history", j).empty()) no_controls(r2r::ctl::render_history(j));
    for (const char* m : {"pause", "resume", "save", "strategy.select", "reset", "operate"})
      if (r2r::ctl::check_result(m, j).empty()) {
        if (std::string(m) == "operate" && j.is_object() && j.contains("operations"))
          no_controls(r2r::ctl::render_history(j));
        else
          no_controls(r2r::ctl::render_reply(m, j));
      }
    if (r2r::ctl::check_event(j).empty()) no_controls(r2r::ctl::render_event(j));
    (void)r2r::ctl::check_greeting(j);
    (void)r2r::ctl::check_reply(j);
  } catch (const json::exception&) {
    std::abort();  // accepted by the checks, yet the tables could not read it
  }
  return 0;
}
