// Where r2rctl finds r2rd. Each r2rd listens on one control socket in the runtime directory (/run/r2rd):
//   RUNDIR/control.sock        the single-relay unit r2rd.service
//   RUNDIR/NAME/control.sock   instance NAME of the template r2rd@.service (one per relay)
// `--instance NAME` picks the second form, `list` asks every socket found there which daemon answers.
#pragma once

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace r2r::ctl {

inline constexpr const char* kDefaultRuntimeDir = "/run/r2rd";
inline constexpr const char* kControlSocketName = "control.sock";

// "" when NAME can be an instance (a systemd instance name used as one directory: no '/', not "." or ".."),
// else why not.
std::string instance_name_problem(const std::string& name);

// RUNDIR/NAME/control.sock, or RUNDIR/control.sock for the empty name.
std::string instance_socket(const std::string& runtime_dir, const std::string& name);

struct InstanceSocket {
  std::string name;    // "" for RUNDIR/control.sock
  std::string socket;  // path
};
// The sockets present (files of type socket, whether or not a daemon still answers): RUNDIR/control.sock first,
// then RUNDIR/*/control.sock by name.
std::vector<InstanceSocket> instance_sockets(const std::string& runtime_dir);

// A daemon that answered `status` on its socket, or one that could not be asked (problem says why).
struct RunningInstance {
  InstanceSocket where;
  nlohmann::json status;  // the status result (its types checked); null with a problem
  std::string problem;    // "" when status holds the daemon's answer
  bool denied = false;    // the socket is there but this user may not connect (EACCES)
};
// Connects to each socket (timeout_s each): the daemons that answer status, and those that could not be asked
// (no permission, busy, a reply that is not r2rd's) with the reason; stale sockets (no one listening) are
// skipped.
std::vector<RunningInstance> running_instances(const std::string& runtime_dir, double timeout_s);

}  // namespace r2r::ctl
