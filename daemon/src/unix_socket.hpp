// Listening AF_UNIX stream sockets for the control socket and the driver socket: a stale socket file of a
// dead daemon is replaced, a live one (another r2rd answering) is not; mode and group are set so that only
// the service's group can connect (or, for the control socket with daemon.control.mode 0666, anyone, with
// mutation still reserved to the group). Also the kernel's record of who is at the other end.
#pragma once

#include <sys/types.h>

#include <string>
#include <vector>

namespace r2r::daemon {

// A bound, listening, non-blocking socket at `path` with `mode` and (if not empty) group `group`; -1 and *why
// on failure. *in_use is set when another process is listening there. Refused when the socket's directory is
// writable by everyone without the sticky bit (anyone could replace the socket with their own).
int listen_unix(const std::string& path, unsigned mode, const std::string& group, bool* in_use, std::string* why);

// The gid of `group` (a name or a number), or the process's effective gid when `group` is empty; false when
// there is no such group.
bool resolve_group(const std::string& group, gid_t* gid, std::string* why);
// The uid of `user` (a name or a number), or the process's effective uid when `user` is empty.
bool resolve_user(const std::string& user, uid_t* uid, std::string* why);

// Who connected, as the kernel recorded it at connect() (SO_PEERCRED, SO_PEERGROUPS): the peer cannot change
// these afterwards, and nothing is read from /proc, so a peer that exits and whose pid is reused cannot lend
// another process's groups. Under a user namespace (systemd PrivateUsers=) unmapped ids read as the overflow
// id (65534).
struct PeerCredentials {
  pid_t pid = 0;
  uid_t uid = static_cast<uid_t>(-1);
  gid_t gid = static_cast<gid_t>(-1);
  std::vector<gid_t> groups;  // supplementary groups (empty when the kernel could not say: fail closed)
  bool known = false;         // false: SO_PEERCRED failed, the peer is treated as nobody in particular
};
PeerCredentials peer_credentials(int fd);

// The same record without allocating (the plant thread checks the driver socket's peers): whether the peer is
// user `uid` or a member of group `gid` (primary or supplementary; at most kMaxPeerGroups are looked at).
// *pid, *peer_uid, *peer_gid say who it was (-1 when the kernel could not say: such a peer is refused).
inline constexpr int kMaxPeerGroups = 256;
bool peer_is_user_or_group(int fd, uid_t uid, gid_t gid, pid_t* pid, uid_t* peer_uid, gid_t* peer_gid);

}  // namespace r2r::daemon
