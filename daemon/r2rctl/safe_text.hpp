// Text from outside (a daemon's reply, a driver's name, a plugin's message) made safe for a terminal or one log
// line: control characters (escape sequences, newlines, DEL), C1 controls and invalid UTF-8 become \xNN, and
// at most `max` bytes are kept ("..." marks a cut). Used by r2rctl for everything it prints and by r2rd's log.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace r2r::ctl {

std::string safe_text(std::string_view text, std::size_t max = 4096);

}  // namespace r2r::ctl
