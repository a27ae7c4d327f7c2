#include "unix_socket.hpp"

#include <fcntl.h>
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

namespace r2r::daemon {

int listen_unix(const std::string& path, unsigned mode, const std::string& group, bool* in_use, std::string* why) {
  *in_use = false;
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path) return *why = "socket path too long: " + path, -1;
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);

  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);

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
  const mode_t old = ::umask(0177);
  const int b = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  const int bind_errno = errno;
  ::umask(old);
  if (b != 0) {
    ::close(fd);
    return *why = "bind " + path + ": " + std::strerror(bind_errno), -1;
  }
  if (!group.empty()) {
    const struct group* g = ::getgrnam(group.c_str());
    if (g == nullptr || ::chown(path.c_str(), static_cast<uid_t>(-1), g->gr_gid) != 0) {
      const std::string e = g == nullptr ? "no such group" : std::strerror(errno);
      ::close(fd);
      ::unlink(path.c_str());
      return *why = "group '" + group + "' for " + path + ": " + e, -1;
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
