#include "control_client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "reply_check.hpp"
#include "safe_text.hpp"

namespace r2r::ctl {

using nlohmann::json;

ControlClient::~ControlClient() {
  if (fd_ >= 0) ::close(fd_);
}

bool ControlClient::connect(const std::string& path, double timeout_s, std::string* why) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) return *why = "socket path too long", false;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0 || ::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    connect_errno_ = errno;
    *why = "cannot connect to r2rd at " + path + ": " + std::strerror(errno) +
           (errno == ENOENT ? " (is r2rd running? --socket or R2RD_SOCKET give the path)" : "") +
           (errno == EACCES ? " (the socket is mode 0660: run as a member of its group)" : "");
    return false;
  }
  std::string line;
  if (!read_line(&line, timeout_s, why)) return false;
  greeting_ = json::parse(line, nullptr, false);
  if (greeting_.is_object() && greeting_.contains("error") && greeting_["error"].is_object()) {
    // r2rd runs, but every one of its control places is taken: it says so instead of greeting, and closes.
    busy_ = true;
    const json& m = greeting_["error"].contains("message") ? greeting_["error"]["message"] : json();
    return *why = "daemon busy: " + (m.is_string() ? safe_text(m.get<std::string>(), 200) : "too many control clients") +
                  "; try again later",
           false;
  }
  bad_peer_ = true;
  if (greeting_.is_discarded())
    return *why = path + " does not greet like r2rd (not JSON: '" + safe_text(line, 80) + "')", false;
  if (const std::string p = check_greeting(greeting_); !p.empty())
    return *why = path + " does not greet like r2rd (" + p + ")", false;
  bad_peer_ = false;
  return true;
}

bool ControlClient::read_line(std::string* line, double timeout_s, std::string* why) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s < 0 ? 1e9 : timeout_s);
  for (;;) {
    const auto nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      *line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      return true;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return *why = "timed out waiting for r2rd", false;
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(std::min<long long>(left.count(), 1 << 30)));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) continue;
    char buf[65536];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n == 0) return *why = "r2rd closed the connection", false;
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return *why = std::string("read: ") + std::strerror(errno), false;
    }
    buffer_.append(buf, static_cast<std::size_t>(n));
  }
}

json ControlClient::call(const std::string& method, const json& params, double timeout_s, std::string* why) {
  const int id = next_id_++;
  const std::string req = json{{"id", id}, {"method", method}, {"params", params}}.dump() + "\n";
  std::size_t done = 0;
  while (done < req.size()) {
    const ssize_t n = ::send(fd_, req.data() + done, req.size() - done, MSG_NOSIGNAL);
    if (n <= 0) return *why = std::string("send: ") + std::strerror(errno), json::object();
    done += static_cast<std::size_t>(n);
  }
  for (;;) {
    std::string line;
    if (!read_line(&line, timeout_s, why)) return json::object();
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object()) continue;
    if (j.contains("id") && j["id"] == id) return j;
    // Events of a subscription (or replies to nothing of ours) are skipped here.
  }
}

bool ControlClient::stream(const std::function<bool(const json&)>& on_line, double timeout_s, std::string* why) {
  for (;;) {
    std::string line;
    if (!read_line(&line, timeout_s, why)) return false;
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded()) continue;
    if (!on_line(j)) return true;
  }
}

}  // namespace r2r::ctl
