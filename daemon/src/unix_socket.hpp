// Listening AF_UNIX stream sockets for the control socket and the driver socket: a stale socket file of a
// dead daemon is replaced, a live one (another r2rd answering) is not; mode and group are set so that only
// the service's group can connect.
#pragma once

#include <string>

namespace r2r::daemon {

// A bound, listening, non-blocking socket at `path` with `mode` and (if not empty) group `group`; -1 and *why
// on failure. *in_use is set when another process is listening there.
int listen_unix(const std::string& path, unsigned mode, const std::string& group, bool* in_use, std::string* why);

}  // namespace r2r::daemon
