// r2rd's log: stderr, one line per message. When stderr is the journal (systemd's JOURNAL_STREAM names it),
// each line starts with the sd-daemon priority prefix ("<3>" error, "<4>" warning, "<6>" info, ...), so that
// `journalctl -p err` shows exactly the alarms, refused peers and persistence failures, and the journal adds
// its own time stamp; elsewhere each line has a time stamp and the level in words.
#pragma once

#include <string>
#include <string_view>

namespace r2r::daemon {

// True when fd 2 is the stream of JOURNAL_STREAM ("device:inode", set by systemd for StandardError=journal).
// An inherited JOURNAL_STREAM whose stream is not our stderr (a shell started from a unit) does not count.
bool stderr_is_journal();

// Installs the default spdlog logger "r2rd" on stderr with the threshold `level` (trace .. error).
void setup_logging(const std::string& level);

// Text from outside (a driver's name or message, a plugin's error) made safe for one log line or a terminal:
// control characters (escape sequences, newlines, DEL) and invalid UTF-8 become \xNN; at most `max` bytes.
std::string log_safe(std::string_view text, std::size_t max = 1024);

}  // namespace r2r::daemon
