#include "instances.hpp"

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <system_error>

#include "control_client.hpp"
#include "reply_check.hpp"
#include "safe_text.hpp"

namespace r2r::ctl {

namespace fs = std::filesystem;

std::string instance_name_problem(const std::string& name) {
  if (name.empty()) return "the instance name is empty";
  if (name == "." || name == ".." || name.find('/') != std::string::npos)
    return "'" + name + "' is not an instance name (the NAME of r2rd@NAME.service: no '/', not . or ..)";
  return {};
}

std::string instance_socket(const std::string& runtime_dir, const std::string& name) {
  const fs::path dir(runtime_dir);
  return (name.empty() ? dir / kControlSocketName : dir / name / kControlSocketName).string();
}

namespace {

bool is_socket(const fs::path& p) {
  std::error_code ec;
  return fs::is_socket(fs::status(p, ec));
}

}  // namespace

std::vector<InstanceSocket> instance_sockets(const std::string& runtime_dir) {
  std::vector<InstanceSocket> out;
  if (is_socket(instance_socket(runtime_dir, ""))) out.push_back({"", instance_socket(runtime_dir, "")});
  std::vector<InstanceSocket> named;
  std::error_code ec;
  for (fs::directory_iterator it(runtime_dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (!it->is_directory(ec) || !instance_name_problem(name).empty()) continue;
    const std::string socket = instance_socket(runtime_dir, name);
    if (is_socket(socket)) named.push_back({name, socket});
  }
  std::sort(named.begin(), named.end(), [](const InstanceSocket& a, const InstanceSocket& b) { return a.name < b.name; });
  out.insert(out.end(), named.begin(), named.end());
  return out;
}

std::vector<RunningInstance> running_instances(const std::string& runtime_dir, double timeout_s) {
  std::vector<RunningInstance> out;
  for (const InstanceSocket& s : instance_sockets(runtime_dir)) {
    ControlClient client;
    std::string why;
    if (!client.connect(s.socket, timeout_s, &why)) {
      if (client.connect_errno() == ECONNREFUSED || client.connect_errno() == ENOENT) continue;  // stale
      out.push_back({s, nullptr, why, client.connect_errno() == EACCES});
      continue;
    }
    const nlohmann::json reply = client.call("status", nlohmann::json::object(), timeout_s, &why);
    if (reply.empty()) {
      out.push_back({s, nullptr, why, false});
      continue;
    }
    std::string p = check_reply(reply);
    if (p.empty() && reply.contains("error"))
      p = "status refused: " + safe_text(reply["error"].value("message", std::string()), 200);
    if (p.empty()) p = check_result("status", reply["result"]);
    if (!p.empty()) {
      out.push_back({s, nullptr, s.socket + ": " + p, false});
      continue;
    }
    out.push_back({s, reply["result"], "", false});
  }
  return out;
}

}  // namespace r2r::ctl
