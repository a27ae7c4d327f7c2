// The control socket (docs/daemon.md, "Control protocol"): newline-delimited JSON over AF_UNIX. The server
// greets each client with the version, reads requests line by line, answers each with its id, and streams
// events to subscribers through a bounded queue per client (a slow client loses old events, with a count,
// and never blocks the daemon). Oversized or malformed lines get an error reply; nothing a client sends
// can crash the daemon. Runs on the supervisor thread, non-blocking throughout.
#pragma once

#include <poll.h>

#include <cstdint>
#include <deque>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace r2r::daemon {

inline constexpr int kControlProtocol = 1;

// The stable error names of the protocol.
namespace errors {
inline constexpr const char* kInvalidRequest = "InvalidRequest";
inline constexpr const char* kMethodNotFound = "MethodNotFound";
inline constexpr const char* kInvalidParameter = "InvalidParameter";
inline constexpr const char* kBadState = "BadState";
inline constexpr const char* kPluginError = "PluginError";
inline constexpr const char* kPlantError = "PlantError";
}  // namespace errors

using ClientId = std::uint64_t;

// The methods r2rd answers (also listed in the greeting).
const std::vector<std::string>& control_method_names();

class RequestHandler {
 public:
  virtual ~RequestHandler() = default;
  // One well-formed request (an object with a string method and object params). Reply through the server,
  // now or later (deferred replies carry the same id).
  virtual void on_request(ClientId client, const nlohmann::json& id, const std::string& method,
                          const nlohmann::json& params) = 0;
  virtual void on_disconnect(ClientId client) = 0;
};

class ControlServer {
 public:
  struct Limits {
    std::size_t max_line = 65536;
    int max_clients = 16;
    std::size_t event_queue = 256;
  };

  // `listen_fd`: bound, listening, non-blocking AF_UNIX stream socket (owned from now on).
  ControlServer(int listen_fd, Limits limits, nlohmann::json greeting);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // poll() integration: append the fds to watch, then hand back the results from `first`.
  void poll_fds(std::vector<pollfd>* fds) const;
  void handle(const std::vector<pollfd>& fds, std::size_t first, RequestHandler& handler);

  void reply(ClientId client, const nlohmann::json& id, const nlohmann::json& result);
  void error(ClientId client, const nlohmann::json& id, const char* name, const std::string& message);
  // Subscriptions: `events` empty means all kinds.
  bool subscribe(ClientId client, std::set<std::string> events);
  bool subscribed(ClientId client) const;
  // An event line to every subscriber of its kind.
  void publish(const std::string& kind, const nlohmann::json& event);
  std::size_t clients() const { return clients_.size(); }
  std::int64_t events_dropped() const { return dropped_total_; }
  // Sends what is queued (best effort) and closes every client.
  void close_all();

 private:
  struct Client {
    int fd = -1;
    std::string in;
    bool discarding = false;       // inside an oversized line: skip to its newline
    std::string out;               // replies and events being written
    bool subscribed = false;
    std::set<std::string> events;
    std::deque<std::string> queue;  // events not yet moved to `out`
    std::int64_t dropped = 0;       // events lost since the last notice
  };

  void accept_clients(RequestHandler& handler);
  bool read_client(ClientId id, Client& c, RequestHandler& handler);  // false: close it
  void line(ClientId id, const std::string& text, RequestHandler& handler);
  bool flush(Client& c);  // false: write error
  void pump(Client& c);   // move queued events into out while it is small
  void drop(ClientId id, RequestHandler& handler);
  void send_line(Client& c, const nlohmann::json& j);

  int listen_fd_;
  Limits limits_;
  nlohmann::json greeting_;
  std::map<ClientId, Client> clients_;
  ClientId next_id_ = 1;
  std::int64_t dropped_total_ = 0;
};

}  // namespace r2r::daemon
