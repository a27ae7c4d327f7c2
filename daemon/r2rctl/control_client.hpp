// r2rctl's side of the control protocol: connect, read the greeting, send one request, wait for its reply
// (events of a subscription are handed to a callback).
#pragma once

#include <functional>
#include <string>

#include <nlohmann/json.hpp>

namespace r2r::ctl {

class ControlClient {
 public:
  ControlClient() = default;
  ~ControlClient();
  ControlClient(const ControlClient&) = delete;
  ControlClient& operator=(const ControlClient&) = delete;

  // False with *why when there is no daemon at `path` (or it does not greet).
  bool connect(const std::string& path, double timeout_s, std::string* why);
  const nlohmann::json& greeting() const { return greeting_; }
  // After a failed connect(): a daemon answered, but refused the connection (all its control places taken).
  bool busy() const { return busy_; }
  // After a failed connect(): something answered that is not r2rd (no greeting, or one of other types).
  bool bad_peer() const { return bad_peer_; }
  // After a failed connect(): the errno of connect(2) (EACCES: no permission; ECONNREFUSED: a stale socket;
  // 0 when the connection was made).
  int connect_errno() const { return connect_errno_; }

  // Sends {"id", "method", "params"} and waits for the reply with that id. Returns the whole reply object
  // ({"result": ...} or {"error": {...}}); an empty object when the connection failed (*why says why).
  nlohmann::json call(const std::string& method, const nlohmann::json& params, double timeout_s, std::string* why);

  // Reads lines until `on_line` returns false or the connection closes; `timeout_s` < 0 waits forever.
  bool stream(const std::function<bool(const nlohmann::json&)>& on_line, double timeout_s, std::string* why);

 private:
  bool read_line(std::string* line, double timeout_s, std::string* why);
  int fd_ = -1;
  std::string buffer_;
  nlohmann::json greeting_;
  int next_id_ = 1;
  bool busy_ = false;
  bool bad_peer_ = false;
  int connect_errno_ = 0;
};

}  // namespace r2r::ctl
