#include "unix_socket.hpp"

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

// Linux >= 4.13; older C libraries do not name it.
#ifndef SO_PEERGROUPS
#define SO_PEERGROUPS 59
#endif

namespace r2r::daemon {

namespace {
// A decimal id ("65534"), as chown(1) accepts for a user or group that has no name.
bool numeric_id(const std::string& s, unsigned long* v) {
  if (s.empty() || s.size() > 10 || s.find_first_not_of("0123456789") != std::string::npos) return false;
  *v = std::stoul(s);
  return *v < 0xffffffffUL;
}
}  // namespace

bool resolve_group(const std::string& group, gid_t* gid, std::string* why) {
  if (group.empty()) {
    *gid = ::getegid();
    return true;
  }
  unsigned long id = 0;
  if (numeric_id(group, &id)) {
    *gid = static_cast<gid_t>(id);
    return true;
  }
  std::vector<char> buf(16384);
  struct group g {};
  struct group* found = nullptr;
  const int e = ::getgrnam_r(group.c_str(), &g, buf.data(), buf.size(), &found);
  if (found == nullptr) return *why = "group '" + group + "': " + (e != 0 ? std::strerror(e) : "no such group"), false;
  *gid = found->gr_gid;
  return true;
}

bool resolve_user(const std::string& user, uid_t* uid, std::string* why) {
  if (user.empty()) {
    *uid = ::geteuid();
    return true;
  }
  unsigned long id = 0;
  if (numeric_id(user, &id)) {
    *uid = static_cast<uid_t>(id);
    return true;
  }
  std::vector<char> buf(16384);
  struct passwd pw {};
  struct passwd* found = nullptr;
  const int e = ::getpwnam_r(user.c_str(), &pw, buf.data(), buf.size(), &found);
  if (found == nullptr) return *why = "user '" + user + "': " + (e != 0 ? std::strerror(e) : "no such user"), false;
  *uid = found->pw_uid;
  return true;
}

bool peer_is_user_or_group(int fd, uid_t uid, gid_t gid, pid_t* pid, uid_t* peer_uid, gid_t* peer_gid) {
  *pid = -1;
  *peer_uid = static_cast<uid_t>(-1);
  *peer_gid = static_cast<gid_t>(-1);
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0 || len != sizeof cred) return false;
  *pid = cred.pid;
  *peer_uid = cred.uid;
  *peer_gid = cred.gid;
  if (cred.uid == uid || cred.gid == gid) return true;
  gid_t groups[kMaxPeerGroups];
  socklen_t glen = sizeof groups;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups, &glen) != 0) return false;  // more groups: fail closed
  for (std::size_t k = 0; k < glen / sizeof(gid_t); ++k)
    if (groups[k] == gid) return true;
  return false;
}

PeerCredentials peer_credentials(int fd) {
  PeerCredentials p;
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0 || len != sizeof cred) return p;
  p.known = true;
  p.pid = cred.pid;
  p.uid = cred.uid;
  p.gid = cred.gid;
  // The kernel says how much room it needs when the first guess is too small (ERANGE with len updated).
  std::vector<gid_t> groups(64);
  for (int attempt = 0; attempt < 2; ++attempt) {
    socklen_t glen = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &glen) == 0) {
      groups.resize(glen / sizeof(gid_t));
      p.groups = std::move(groups);
      return p;
    }
    if (errno != ERANGE) break;
    groups.resize(glen / sizeof(gid_t) + 1);
  }
  return p;  // supplementary groups unknown: only the uid and the primary gid count
}

int listen_unix(const std::string& path, unsigned mode, const std::string& group, bool* in_use, std::string* why) {
  *in_use = false;
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path) return *why = "socket path too long: " + path, -1;
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);

  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  // In a directory everyone may write without the sticky bit, anyone can unlink our socket and bind their own
  // in its place (clients would then talk to an impostor), and the stale-socket replacement below could be
  // raced. /tmp-like directories (sticky) are safe: only the owner may remove its entries.
  const std::string dir = parent.empty() ? "." : parent.string();
  struct stat ds {};
  if (::stat(dir.c_str(), &ds) != 0) return *why = "socket directory " + dir + ": " + std::strerror(errno), -1;
  if ((ds.st_mode & S_IWOTH) != 0 && (ds.st_mode & S_ISVTX) == 0)
    return *why = "socket directory " + dir +
                  " is writable by everyone without the sticky bit (anyone could replace the socket): use a "
                  "directory only r2rd's user may write, such as /run/r2rd",
           -1;

  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) return *why = path + " exists and is not a socket: refusing to replace it", -1;
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool live = probe >= 0 && ::connect(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
    if (probe >= 0) ::close(probe);
    if (live) {
      *in_use = true;
      return *why = "another process is listening on " + path, -1;
    }
    ::unlink(path.c_str());  // a dead daemon's socket
  }

  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return *why = std::string("socket: ") + std::strerror(errno), -1;
  // Created with no permission for others from the start, then set exactly (no window with a wider mode).
  // umask is per process: this runs before the plant and worker threads start, and no other thread (a
  // plugin's own worker, say) creates files, so nothing else is created under the narrow mask meanwhile.
  const mode_t old = ::umask(0177);
  const int b = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  const int bind_errno = errno;
  ::umask(old);
  if (b != 0) {
    ::close(fd);
    return *why = "bind " + path + ": " + std::strerror(bind_errno), -1;
  }
  if (!group.empty()) {
    gid_t gid = 0;
    std::string e;
    if (!resolve_group(group, &gid, &e) || ::chown(path.c_str(), static_cast<uid_t>(-1), gid) != 0) {
      if (e.empty()) e = "group '" + group + "': " + std::strerror(errno);
      ::close(fd);
      ::unlink(path.c_str());
      return *why = e + " (for " + path + ")", -1;
    }
  }
  if (::chmod(path.c_str(), static_cast<mode_t>(mode)) != 0 || ::listen(fd, 16) != 0) {
    const std::string e = std::strerror(errno);
    ::close(fd);
    ::unlink(path.c_str());
    return *why = path + ": " + e, -1;
  }
  return fd;
}

}  // namespace r2r::daemon
