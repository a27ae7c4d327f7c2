#include "control_server.hpp"

#include <grp.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "logging.hpp"
#include "frame_io.hpp"
#include "unix_socket.hpp"

namespace r2r::daemon {

using nlohmann::json;

namespace {
constexpr std::size_t kOutHighWater = 64 * 1024;    // events wait in the queue beyond this much unsent output
// A client's requests are handled one at a time, each only while its unsent replies are below this: a client
// that sends many requests and reads none of the replies costs at most one reply beyond it, and its further
// requests wait in its own socket buffer (backpressure), never in the daemon.
constexpr std::size_t kReplyBacklog = 1 << 20;
constexpr int kRequestsPerTurn = 32;                // per client and supervisor loop: one client cannot hog it
constexpr std::int64_t kRefusalLogInterval = 10'000'000'000;  // ns: a peer hammering mutations cannot flood the log

}  // namespace

bool control_method_mutates(const std::string& method) {
  const auto& all = control_method_names();
  const auto& ro = control_read_only_methods();
  return std::find(all.begin(), all.end(), method) != all.end() && std::find(ro.begin(), ro.end(), method) == ro.end();
}

ControlServer::Access ControlServer::Access::of_process() {
  Access a{::geteuid(), ::getegid(), std::to_string(::getegid())};
  std::vector<char> buf(16384);
  struct group g {};
  struct group* found = nullptr;
  if (::getgrgid_r(a.group, &g, buf.data(), buf.size(), &found) == 0 && found != nullptr) a.group_name = found->gr_name;
  return a;
}

ControlServer::Access ControlServer::Access::of_group(const std::string& group) {
  Access a = of_process();
  std::string why;
  if (!group.empty() && resolve_group(group, &a.group, &why)) a.group_name = group;
  return a;
}

ControlServer::ControlServer(int listen_fd, Limits limits, json greeting, Access access)
    : listen_fd_(listen_fd), limits_(limits), greeting_(std::move(greeting)), access_(std::move(access)) {}

bool ControlServer::may_mutate(const PeerCredentials& peer) const {
  if (!peer.known) return false;
  if (peer.uid == 0 || peer.uid == access_.owner || peer.gid == access_.group) return true;
  return std::find(peer.groups.begin(), peer.groups.end(), access_.group) != peer.groups.end();
}

void ControlServer::log_refusal(const Client& c, const std::string& method) {
  const std::int64_t now = proto::monotonic_ns();
  if (refusal_logged_ns_ != 0 && now - refusal_logged_ns_ < kRefusalLogInterval) {
    ++refusals_unlogged_;
    return;
  }
  spdlog::error("control: refused {} to uid {} (pid {}): not in group {}{}", log_safe(method), c.uid, c.pid,
               access_.group_name,
               refusals_unlogged_ > 0 ? " (and " + std::to_string(refusals_unlogged_) + " refusals not logged)" : "");
  refusal_logged_ns_ = now;
  refusals_unlogged_ = 0;
}

ControlServer::~ControlServer() {
  for (auto& [id, c] : clients_) ::close(c.fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
}

void ControlServer::poll_fds(std::vector<pollfd>* fds) const {
  fds->push_back({listen_fd_, POLLIN, 0});
  for (const auto& [id, c] : clients_) {
    // No POLLIN while its replies pile up (or after its end of stream): nothing more is read from it until
    // it reads; POLLHUP and POLLERR are reported anyway.
    const short in = c.out.size() < kReplyBacklog && !c.eof ? POLLIN : 0;
    fds->push_back({c.fd, static_cast<short>(in | (c.out.empty() && c.queue.empty() ? 0 : POLLOUT)), 0});
  }
}

bool ControlServer::has_work() const {
  for (const auto& [id, c] : clients_)
    if (c.out.size() < kReplyBacklog && c.in.find('\n') != std::string::npos) return true;
  return false;
}

void ControlServer::send_line(Client& c, const json& j) {
  // Invalid UTF-8 from a client (echoed in a message) must not make dump() throw: replace it.
  c.out += j.dump(-1, ' ', false, json::error_handler_t::replace);
  c.out += '\n';
}

void ControlServer::accept_clients(RequestHandler& handler) {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    if (static_cast<int>(clients_.size()) >= limits_.max_clients) {
      const std::string busy = json{{"error", {{"name", errors::kBadState},
                                               {"message", "too many control clients (daemon.control.max_clients)"}}},
                                    {"id", nullptr}}
                                   .dump() +
                               "\n";
      [[maybe_unused]] const ssize_t n = ::send(fd, busy.data(), busy.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      ::close(fd);
      continue;
    }
    const ClientId id = next_id_++;
    Client& c = clients_[id];
    c.fd = fd;
    const PeerCredentials peer = peer_credentials(fd);
    c.uid = peer.uid;
    c.pid = peer.pid;
    c.may_mutate = may_mutate(peer);
    c.active_ns = proto::monotonic_ns();
    // The greeting tells this peer what it may call, so a client can say so before trying.
    json greeting = greeting_;
    greeting["allowed"] = c.may_mutate ? control_method_names() : control_read_only_methods();
    send_line(c, greeting);
    (void)handler;
  }
}

void ControlServer::reply(ClientId client, const json& id, const json& result) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return;
  if (it->second.pending > 0) --it->second.pending;
  send_line(it->second, {{"id", id}, {"result", result}});
}

void ControlServer::error(ClientId client, const json& id, const char* name, const std::string& message) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return;
  if (it->second.pending > 0) --it->second.pending;
  send_line(it->second, {{"id", id}, {"error", {{"name", name}, {"message", message}}}});
}

void ControlServer::refuse(Client& c, const json& id, const char* name, const std::string& message) {
  send_line(c, {{"id", id}, {"error", {{"name", name}, {"message", message}}}});
}

bool ControlServer::subscribe(ClientId client, std::set<std::string> events) {
  const auto it = clients_.find(client);
  if (it == clients_.end() || it->second.subscribed) return false;
  it->second.subscribed = true;
  it->second.events = std::move(events);
  return true;
}

bool ControlServer::subscribed(ClientId client) const {
  const auto it = clients_.find(client);
  return it != clients_.end() && it->second.subscribed;
}

std::size_t ControlServer::subscribers() const {
  return static_cast<std::size_t>(
      std::count_if(clients_.begin(), clients_.end(), [](const auto& kv) { return kv.second.subscribed; }));
}

void ControlServer::pump(Client& c) {
  if (c.dropped > 0 && c.out.size() < kOutHighWater) {
    send_line(c, {{"event", "dropped"}, {"data", {{"count", c.dropped}}}});
    c.dropped = 0;
  }
  while (!c.queue.empty() && c.out.size() < kOutHighWater) {
    c.out += c.queue.front();
    c.queue.pop_front();
  }
}

void ControlServer::publish(const std::string& kind, const json& event) {
  std::string line;
  for (auto& [id, c] : clients_) {
    if (!c.subscribed || (!c.events.empty() && c.events.count(kind) == 0)) continue;
    if (line.empty()) line = event.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
    if (c.queue.size() >= limits_.event_queue) {
      c.queue.pop_front();  // the oldest goes: a subscriber wants the present, and learns how much it missed
      ++c.dropped;
      ++dropped_total_;
    }
    c.queue.push_back(line);
    pump(c);
  }
}

bool ControlServer::flush(Client& c) {
  for (;;) {
    pump(c);
    if (c.out.empty()) return true;
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      c.out.erase(0, static_cast<std::size_t>(n));
      c.active_ns = proto::monotonic_ns();
      continue;
    }
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
    if (n < 0 && errno == EINTR) continue;
    return false;
  }
}

void ControlServer::line(ClientId id, const std::string& text, RequestHandler& handler) {
  if (text.find_first_not_of(" \t\r") == std::string::npos) return;  // blank lines are ignored
  Client& c = clients_.at(id);
  json req;
  try {
    req = json::parse(text);
  } catch (const json::exception& e) {
    // Not only parse_error: a number out of range (1e400) is an out_of_range thrown by the parser.
    refuse(c, nullptr, errors::kInvalidRequest, std::string("not JSON: ") + e.what());
    return;
  }
  if (!req.is_object()) {
    refuse(c, nullptr, errors::kInvalidRequest,
          "a request is a JSON object {\"id\": ..., \"method\": \"...\", \"params\": {...}}");
    return;
  }
  const json rid = req.contains("id") ? req["id"] : json(nullptr);
  if (!rid.is_null() && !rid.is_number() && !rid.is_string()) {
    refuse(c, nullptr, errors::kInvalidRequest, "id must be a number, a string or null");
    return;
  }
  for (const auto& [k, v] : req.items())
    if (k != "id" && k != "method" && k != "params") {
      refuse(c, rid, errors::kInvalidRequest, "unknown member '" + k + "' (a request has id, method, params)");
      return;
    }
  if (!req.contains("method") || !req["method"].is_string()) {
    refuse(c, rid, errors::kInvalidRequest, "missing method (a string)");
    return;
  }
  const json params = req.contains("params") ? req["params"] : json::object();
  if (!params.is_object()) {
    refuse(c, rid, errors::kInvalidRequest, "params must be an object");
    return;
  }
  const std::string method = req["method"].get<std::string>();
  if (!c.may_mutate && control_method_mutates(method)) {
    log_refusal(c, method);
    refuse(c, rid, errors::kPermissionDenied,
           method + " changes the daemon: only its user, root and group " + access_.group_name + " (gid " +
               std::to_string(access_.group) + ") may call it; this peer is uid " +
               (c.uid == static_cast<uid_t>(-1) ? std::string("unknown") : std::to_string(c.uid)) +
               ". Allowed: " + fmt::format("{}", fmt::join(control_read_only_methods(), ", ")));
    return;
  }
  // Deferred replies (operate, reset) hold state until answered: a client cannot pile them up unboundedly.
  if (c.pending >= limits_.max_pending) {
    refuse(c, rid, errors::kBadState,
           std::to_string(c.pending) + " requests of this connection are still in progress "
           "(daemon.control.max_pending = " + std::to_string(limits_.max_pending) + "): wait for their replies");
    return;
  }
  ++c.pending;
  handler.on_request(id, rid, method, params);
}

bool ControlServer::take_lines(ClientId id, Client& c, RequestHandler& handler) {
  std::size_t start = 0;
  for (int handled = 0; handled < kRequestsPerTurn && c.out.size() < kReplyBacklog; ++handled) {
    const std::size_t nl = c.in.find('\n', start);
    if (nl == std::string::npos) break;
    if (nl - start > limits_.max_line)
      refuse(c, nullptr, errors::kInvalidRequest,
             "request line longer than " + std::to_string(limits_.max_line) +
                 " bytes (daemon.control.max_line): discarded");
    else
      line(id, c.in.substr(start, nl - start), handler);
    if (clients_.find(id) == clients_.end()) return false;
    start = nl + 1;
  }
  c.in.erase(0, start);
  if (c.in.size() > limits_.max_line && c.in.find('\n') == std::string::npos) {
    refuse(c, nullptr, errors::kInvalidRequest,
           "request line longer than " + std::to_string(limits_.max_line) +
               " bytes (daemon.control.max_line): discarded up to its newline");
    c.in.clear();
    c.discarding = true;
  }
  return true;
}

bool ControlServer::read_client(ClientId id, Client& c, RequestHandler& handler) {
  char buf[16384];
  for (int round = 0; round < 16 && !c.eof; ++round) {
    // Nothing is read while replies pile up or unhandled requests wait: what the client sends stays in its
    // socket (backpressure), so one client's requests never take the daemon's memory.
    if (c.out.size() >= kReplyBacklog || c.in.find('\n') != std::string::npos) break;
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0) {
      c.eof = true;  // its requests already sent are still answered (take_lines, then closed in handle())
      break;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
      return false;
    }
    c.active_ns = proto::monotonic_ns();
    std::size_t from = 0;
    if (c.discarding) {  // inside an oversized line: skip to its newline
      const void* nl = std::memchr(buf, '\n', static_cast<std::size_t>(n));
      if (nl == nullptr) continue;
      from = static_cast<std::size_t>(static_cast<const char*>(nl) - buf) + 1;
      c.discarding = false;
    }
    c.in.append(buf + from, static_cast<std::size_t>(n) - from);
    if (!take_lines(id, c, handler)) return false;
  }
  return true;
}

void ControlServer::drop(ClientId id, RequestHandler& handler) {
  const auto it = clients_.find(id);
  if (it == clients_.end()) return;
  ::close(it->second.fd);
  clients_.erase(it);
  handler.on_disconnect(id);
}

void ControlServer::handle(const std::vector<pollfd>& fds, std::size_t first, RequestHandler& handler) {
  if (first >= fds.size()) return;
  if (fds[first].revents & POLLIN) accept_clients(handler);
  // The poll set was built from the clients in map order; clients accepted just now were not in it.
  std::vector<std::pair<ClientId, short>> ready;
  std::size_t k = first + 1;
  for (auto& [id, c] : clients_) {
    if (k >= fds.size()) break;
    if (fds[k].fd == c.fd) ready.emplace_back(id, fds[k].revents);
    ++k;
  }
  for (const auto& [id, revents] : ready) {
    auto it = clients_.find(id);
    if (it == clients_.end()) continue;
    bool keep = true;
    if (revents & (POLLIN | POLLHUP | POLLERR)) keep = read_client(id, it->second, handler);
    it = clients_.find(id);
    if (it == clients_.end()) continue;
    if (keep) keep = flush(it->second);
    // Hung up entirely (not only its sending side): nothing more can reach it.
    if (revents & (POLLHUP | POLLERR)) keep = false;
    if (!keep) {
      flush(it->second);
      drop(id, handler);
    }
  }
  // Requests that waited for a client's backlog to drain, replies produced outside this client's turn
  // (deferred replies, events), clients at their end of stream, and idle ones.
  const std::int64_t now = proto::monotonic_ns();
  const auto idle_ns = static_cast<std::int64_t>(limits_.idle_timeout_s * 1e9);
  std::vector<ClientId> gone;
  for (auto& [id, c] : clients_) {
    if (!flush(c)) {
      gone.push_back(id);
      continue;
    }
    if (c.out.size() < kReplyBacklog && c.in.find('\n') != std::string::npos) {
      take_lines(id, c, handler);
      if (!flush(c)) {
        gone.push_back(id);
        continue;
      }
    }
    // A client that said all it had to say gets the replies to what it sent, then is closed (a half-closed
    // client, as `printf ... | socat`, is served in full first). Deferred replies (operate) are not waited for.
    if (c.eof && c.in.find('\n') == std::string::npos && c.out.empty()) {
      gone.push_back(id);
      continue;
    }
    // Idle: nothing received and nothing of its replies taken for idle_timeout, no reply owed, no
    // subscription. It holds one of max_clients places for nothing (or reads none of what it asked for).
    if (!c.subscribed && c.pending == 0 && now - c.active_ns > idle_ns) {
      spdlog::info("control: closed a client idle for {:.0f} s (uid {}, pid {}; daemon.control.idle_timeout){}",
                   limits_.idle_timeout_s, c.uid, c.pid,
                   c.out.empty() ? "" : fmt::format(", {} bytes of replies unread", c.out.size()));
      gone.push_back(id);
    }
  }
  for (ClientId id : gone) drop(id, handler);
}

void ControlServer::close_all() {
  for (auto& [id, c] : clients_) {
    flush(c);
    ::close(c.fd);
  }
  clients_.clear();
}

}  // namespace r2r::daemon
