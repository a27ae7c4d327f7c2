// Fuzz target `control`: the control socket's request parser and the daemon's dispatcher, end to end.
//
// Built once: the real ControlServer listening on an AF_UNIX socket in a temporary directory, with the real
// Supervisor as its request handler over a fresh state directory (sim plant, manual trigger; no plant or
// adaptation thread runs, so commands meant for the worker are dropped after each input). Per input: a new
// client connects, writes the input and a last request, reads what the daemon answers until that request's
// reply, then hangs up.
// Properties: nothing a client sends crashes or hangs the daemon; after any input the daemon still answers a
// request on that connection; a client that hangs up is dropped (no connection is leaked). Whatever a client
// toggled (pause) is undone after each input so that inputs stay independent.
// R2R_FUZZ_ECHO=1 in the environment prints what the daemon answered.
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "control_server.hpp"
#include "daemon_options.hpp"
#include "fuzz_check.hpp"
#include "history_store.hpp"
#include "r2r/config/config.hpp"
#include "state_store.hpp"
#include "supervisor.hpp"
#include "unix_socket.hpp"
#include "worker_link.hpp"

namespace d = r2r::daemon;

namespace {

// The daemon's config (configs/r2rd.yaml with a manual trigger and a short request line limit, so that the
// fuzzer reaches the oversized-line path with short inputs).
constexpr const char* kConfig = R"(device:
  seed: 1
  index: 3
mapping: stops
strategy:
  id: nelder_mead
daemon:
  plant: sim
  control:
    max_line: 1024
    event_queue: 16
  sim:
    trigger: manual
  history:
    memory: 100
  persist:
    fsync: false
  log:
    operations: false
    level: error
)";

struct Rig {
  std::string dir;
  std::string socket_path;
  d::Shared shared;
  d::OutputQueue out{256, shared.wake_supervisor};
  d::CommandQueue commands{shared.wake_worker};
  d::StatusBoard board;
  d::ControlServer* server = nullptr;  // owned by the supervisor
  std::unique_ptr<d::Supervisor> supervisor;
  bool echo = std::getenv("R2R_FUZZ_ECHO") != nullptr;  // the daemon's answers to stderr (reading reproducers)
};

Rig* g_rig = nullptr;
constexpr const char* kSentinel = "r2r-fuzz-end-of-input";

void remove_dir() {
  std::error_code ec;
  if (g_rig != nullptr) std::filesystem::remove_all(g_rig->dir, ec);
}

void fail(const std::string& what) {
  std::fprintf(stderr, "control fuzz set-up: %s\n", what.c_str());
  std::abort();
}

Rig* make_rig() {
  spdlog::set_level(spdlog::level::off);
  auto rig = std::make_unique<Rig>();
  char tmpl[] = "/tmp/r2r-fuzz-control-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr) fail(std::string("mkdtemp: ") + std::strerror(errno));
  rig->dir = tmpl;
  rig->socket_path = rig->dir + "/control.sock";

  r2r::ConfigLoad load = r2r::load_config_string(kConfig, "<control fuzz>");
  if (!load.ok()) fail(load.message());
  d::DaemonOptionsLoad dload = d::load_daemon_options(load.config);
  if (!dload.ok()) fail(dload.errors.front().str());

  d::SupervisorSetup s;
  s.config = std::make_shared<const r2r::Config>(std::move(load.config));
  s.options = dload.options;
  s.state_dir = rig->dir;
  s.control_socket = rig->socket_path;
  s.state_store = std::make_unique<d::StateStore>(rig->dir, false);
  s.history = std::make_unique<d::HistoryStore>(rig->dir + "/history", 1000, 2, false);
  std::vector<std::string> notes;
  std::string why;
  if (!s.history->open(0, s.options.history_memory, &s.recent, &notes, &why)) fail(why);
  s.committed.R_hat = s.committed.planned_R_hat = std::nan("");
  s.committed.strategy = s.committed.config_strategy = s.config->strategy;
  bool in_use = false;
  const int fd = d::listen_unix(rig->socket_path, 0600, "", &in_use, &why);
  if (fd < 0) fail(why);
  nlohmann::json greeting = {{"r2rd", "fuzz"}, {"protocol", d::kControlProtocol}, {"plant", "sim"},
                             {"methods", d::control_method_names()}};
  s.control = std::make_unique<d::ControlServer>(
      fd,
      d::ControlServer::Limits{static_cast<std::size_t>(s.options.control_max_line), s.options.control_max_clients,
                               static_cast<std::size_t>(s.options.control_event_queue)},
      greeting);
  rig->server = s.control.get();
  rig->supervisor = std::make_unique<d::Supervisor>(rig->shared, rig->out, rig->commands, rig->board, std::move(s));
  return rig.release();
}

Rig& rig() {
  if (g_rig == nullptr) {
    g_rig = make_rig();  // reachable from a global for the life of the process: not a leak
    std::atexit(remove_dir);
  }
  return *g_rig;
}

int connect_client(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  R2R_FUZZ_CHECK(fd >= 0, "a client socket");
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  R2R_FUZZ_CHECK(::connect(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0, "connect to the daemon");
  return fd;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rig();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Rig& r = rig();
  // The input, then a last request whose reply tells the client that the daemon has read everything (the
  // newline ends whatever line the input left open): the daemon must still answer after any input.
  std::string bytes(reinterpret_cast<const char*>(data), size);
  bytes += "\n{\"id\": \"" + std::string(kSentinel) + "\", \"method\": \"fuzz.end\"}\n";  // MethodNotFound
  const int fd = connect_client(r.socket_path);
  std::size_t sent = 0;
  bool answered = false, hung_up = false, closed = false;
  std::string tail;  // the end of what the daemon sent, to find the sentinel across reads
  std::vector<pollfd> fds;
  std::vector<char> buf(1 << 16);
  // Generous: an input of n bytes needs about n / 16 KiB rounds; the daemon must finish long before.
  for (int round = 0; round < 100000 && !closed; ++round) {
    if (sent < bytes.size()) {
      const ssize_t n = ::send(fd, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n > 0) sent += static_cast<std::size_t>(n);
      else R2R_FUZZ_CHECK(errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR, "the daemon keeps reading");
    }
    fds.clear();
    r.server->poll_fds(&fds);
    // As the supervisor does: no sleep while requests already received wait to be handled.
    R2R_FUZZ_CHECK(::poll(fds.data(), fds.size(), r.server->has_work() ? 0 : 100) >= 0 || errno == EINTR, "poll");
    r.server->handle(fds, 0, *r.supervisor);
    for (;;) {
      const ssize_t n = ::recv(fd, buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0) {
        if (r.echo) std::fwrite(buf.data(), 1, static_cast<std::size_t>(n), stderr);
        tail.append(buf.data(), static_cast<std::size_t>(n));
        if (tail.find(kSentinel) != std::string::npos) answered = true;
        if (tail.size() > 4096) tail.erase(0, tail.size() - 64);
        continue;
      }
      if (n == 0) closed = true;
      break;
    }
    // Once answered, the client hangs up; the daemon must notice and drop the connection.
    if (answered && !hung_up) hung_up = ::shutdown(fd, SHUT_WR) == 0;
    if (answered && r.server->clients() == 0) closed = true;
    // No worker runs: what the daemon asked of it (strategy.select, reset) is dropped.
    r.commands.take_all();
  }
  ::close(fd);
  R2R_FUZZ_CHECK(answered, "the daemon answers a request after any input");
  R2R_FUZZ_CHECK(closed && r.server->clients() == 0, "the daemon drops a connection whose client hung up");
  r.shared.paused.store(false);
  r.shared.operate_requests.store(0);
  return 0;
}
