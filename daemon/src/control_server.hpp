// The control socket (docs/daemon.md, "Control protocol"): newline-delimited JSON over AF_UNIX. The server
// greets each client with the version, reads requests line by line, answers each with its id, and streams
// events to subscribers through a bounded queue per client (a slow client loses old events, with a count,
// and never blocks the daemon). Oversized or malformed lines get an error reply; nothing a client sends
// can crash the daemon. Runs on the supervisor thread, non-blocking throughout.
//
// Access: whoever can connect (the socket's mode, daemon.control.mode) may call the read-only methods; the
// methods that change the daemon are answered only to peers of the socket's group, as the kernel reports the
// peer at connect() (SO_PEERCRED / SO_PEERGROUPS). Others get PermissionDenied.
#pragma once

#include <poll.h>
#include <sys/types.h>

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
inline constexpr const char* kPermissionDenied = "PermissionDenied";
}  // namespace errors

using ClientId = std::uint64_t;
struct PeerCredentials;  // unix_socket.hpp

// The methods r2rd answers (also listed in the greeting).
const std::vector<std::string>& control_method_names();
// Those of them that only read (status, params, history, subscribe): answered to anyone who can connect.
const std::vector<std::string>& control_read_only_methods();
bool control_method_mutates(const std::string& method);  // a known method that is not read-only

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
    int max_pending = 16;  // requests of one client handed to the handler and not answered yet
    double idle_timeout_s = 30.0;  // a client neither sending nor reading for this long is closed
  };
  // Who may call the methods that change the daemon: the daemon's own uid, root, and members of `group`
  // (by primary or supplementary group).
  struct Access {
    uid_t owner = 0;
    gid_t group = 0;
    std::string group_name;  // for messages
    static Access of_process();                      // the process's effective uid and gid
    static Access of_group(const std::string& group);  // daemon.control.group ("" : the process's gid)
  };

  // `listen_fd`: bound, listening, non-blocking AF_UNIX stream socket (owned from now on).
  ControlServer(int listen_fd, Limits limits, nlohmann::json greeting, Access access = Access::of_process());
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  // poll() integration: append the fds to watch, then hand back the results from `first`.
  void poll_fds(std::vector<pollfd>* fds) const;
  void handle(const std::vector<pollfd>& fds, std::size_t first, RequestHandler& handler);
  // Requests already received wait to be handled (a client's backlog drained): poll without sleeping.
  bool has_work() const;

  void reply(ClientId client, const nlohmann::json& id, const nlohmann::json& result);
  void error(ClientId client, const nlohmann::json& id, const char* name, const std::string& message);
  // Subscriptions: `events` empty means all kinds.
  bool subscribe(ClientId client, std::set<std::string> events);
  bool subscribed(ClientId client) const;
  std::size_t subscribers() const;
  // An event line to every subscriber of its kind.
  void publish(const std::string& kind, const nlohmann::json& event);
  std::size_t clients() const { return clients_.size(); }
  std::int64_t events_dropped() const { return dropped_total_; }
  // Sends what is queued (best effort) and closes every client.
  void close_all();

 private:
  struct Client {
    int fd = -1;
    uid_t uid = static_cast<uid_t>(-1);  // the peer at connect() (-1: unknown)
    pid_t pid = 0;
    bool may_mutate = false;
    int pending = 0;               // requests handed to the handler, not answered yet
    std::string in;                // received, not yet handled (whole lines are handled one at a time)
    bool discarding = false;       // inside an oversized line: skip to its newline
    bool eof = false;              // the client shut down its side: answer what it sent, then close
    std::int64_t active_ns = 0;    // the last byte received from it or taken by its socket (idle timeout)
    std::string out;               // replies and events being written
    bool subscribed = false;
    std::set<std::string> events;
    std::deque<std::string> queue;  // events not yet moved to `out`
    std::int64_t dropped = 0;       // events lost since the last notice
  };

  void accept_clients(RequestHandler& handler);
  bool read_client(ClientId id, Client& c, RequestHandler& handler);  // false: close it
  // Handles the whole lines of c.in while its reply backlog allows; false when the client is gone.
  bool take_lines(ClientId id, Client& c, RequestHandler& handler);
  void line(ClientId id, const std::string& text, RequestHandler& handler);
  bool flush(Client& c);  // false: write error
  void pump(Client& c);   // move queued events into out while it is small
  void drop(ClientId id, RequestHandler& handler);
  void send_line(Client& c, const nlohmann::json& j);
  // An error that answers no request the handler saw (bad line, refused): does not count against `pending`.
  void refuse(Client& c, const nlohmann::json& id, const char* name, const std::string& message);
  bool may_mutate(const PeerCredentials& peer) const;
  void log_refusal(const Client& c, const std::string& method);

  int listen_fd_;
  Limits limits_;
  nlohmann::json greeting_;
  Access access_;
  std::int64_t refusal_logged_ns_ = 0;  // refusals are logged at most once per interval,
  std::int64_t refusals_unlogged_ = 0;  // with the count of those not logged in between
  std::map<ClientId, Client> clients_;
  ClientId next_id_ = 1;
  std::int64_t dropped_total_ = 0;
};

}  // namespace r2r::daemon
