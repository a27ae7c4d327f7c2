#include "gnuplot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

extern char** environ;

namespace r2r::sim {

std::optional<std::filesystem::path> find_on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return std::nullopt;
  std::string_view rest(path);
  while (true) {
    const auto colon = rest.find(':');
    std::string dir(rest.substr(0, colon));
    if (dir.empty()) dir = ".";
    const std::filesystem::path candidate = std::filesystem::path(dir) / program;
    std::error_code ec;
    if (::access(candidate.c_str(), X_OK) == 0 && std::filesystem::is_regular_file(candidate, ec))
      return candidate;
    if (colon == std::string_view::npos) break;
    rest.remove_prefix(colon + 1);
  }
  return std::nullopt;
}

std::filesystem::path locate_plot_script(const std::string& name, std::vector<std::filesystem::path>* tried) {
  std::vector<std::filesystem::path> candidates;
  if (const char* env = std::getenv("R2R_PLOT_DIR"); env != nullptr && *env != '\0')
    candidates.push_back(std::filesystem::path(env) / name);
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) candidates.push_back(exe.parent_path().parent_path() / R2R_PLOT_INSTALL_RELDIR / name);
  candidates.push_back(std::filesystem::path(R2R_PLOT_SOURCE_DIR) / name);
  for (const auto& c : candidates)
    if (std::filesystem::is_regular_file(c, ec)) return c;
  if (tried != nullptr) *tried = candidates;
  return {};
}

Status run_gnuplot(const std::filesystem::path& gnuplot, const std::filesystem::path& script,
                   const std::vector<std::string>& args) {
  std::vector<std::string> argv_s{gnuplot.string(), "-c", script.string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, gnuplot.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return fail(ExitCode::io_error, "cannot run " + gnuplot.string() + ": " + std::strerror(rc));

  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return fail(ExitCode::io_error, "waiting for gnuplot: " + std::string(std::strerror(errno)));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return ok_status();
  const std::string how = WIFEXITED(status) ? "exited with status " + std::to_string(WEXITSTATUS(status))
                                            : "was killed by signal " + std::to_string(WTERMSIG(status));
  return fail(ExitCode::io_error, gnuplot.string() + " -c " + script.string() + " " + how);
}

}  // namespace r2r::sim
