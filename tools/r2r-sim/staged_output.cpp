#include "staged_output.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <system_error>

namespace r2r::sim {

namespace {

std::string errno_text(int e) { return std::strerror(e); }

// fsync of a file or directory by path; returns 0 or errno.
int sync_path(const std::filesystem::path& p, int flags) {
  const int fd = ::open(p.c_str(), flags | O_CLOEXEC);
  if (fd < 0) return errno;
  const int rc = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return rc;
}

}  // namespace

StagedOutput::~StagedOutput() {
  if (!committed_) abandon();
}

Status StagedOutput::open() {
  if (dir_.empty()) return fail(ExitCode::bad_input, "--out: the output directory must not be empty");
  std::error_code ec;
  const bool existed = std::filesystem::exists(dir_, ec);
  if (existed && !std::filesystem::is_directory(dir_, ec))
    return fail(ExitCode::io_error, "output directory " + dir_.string() + " exists and is not a directory");
  if (!existed) {
    if (!std::filesystem::create_directories(dir_, ec) || ec)
      return fail(ExitCode::io_error, "cannot create output directory " + dir_.string() + ": " + ec.message());
    created_dir_ = true;
  }
  return ok_status();
}

Status StagedOutput::write(const std::string& name, std::string_view content) {
  const std::filesystem::path tmp = reserve(name);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return fail(ExitCode::io_error, "cannot write " + final_path(name).string() + ": " + errno_text(errno));
  const char* p = content.data();
  std::size_t left = content.size();
  int err = 0;
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      err = errno;
      break;
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (err == 0 && ::fsync(fd) != 0) err = errno;
  if (::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) return fail(ExitCode::io_error, "cannot write " + final_path(name).string() + ": " + errno_text(err));
  return ok_status();
}

std::filesystem::path StagedOutput::reserve(const std::string& name) {
  bool known = false;
  for (const std::string& n : names_) known = known || n == name;
  if (!known) names_.push_back(name);
  return temp_path(name);
}

Status StagedOutput::seal(const std::string& name) {
  const std::filesystem::path tmp = temp_path(name);
  struct stat st {};
  if (::stat(tmp.c_str(), &st) != 0 || st.st_size == 0)
    return fail(ExitCode::io_error, "cannot write " + final_path(name).string() + ": the temporary " +
                                        tmp.string() + " was not produced");
  if (int e = sync_path(tmp, O_RDONLY); e != 0)
    return fail(ExitCode::io_error, "cannot write " + final_path(name).string() + ": " + errno_text(e));
  return ok_status();
}

Status StagedOutput::commit() {
  std::vector<std::string> done;
  for (const std::string& name : names_) {
    if (std::rename(temp_path(name).c_str(), final_path(name).c_str()) != 0) {
      const int e = errno;
      for (const std::string& d : done) ::unlink(final_path(d).c_str());
      abandon();
      return fail(ExitCode::io_error, "cannot write " + final_path(name).string() + ": rename from " +
                                          temp_path(name).string() + " failed: " + errno_text(e));
    }
    done.push_back(name);
  }
  committed_ = true;
  // The renames are durable once the directory is synced; a failure here leaves complete files in place.
  if (int e = sync_path(dir_, O_RDONLY | O_DIRECTORY); e != 0)
    return fail(ExitCode::io_error, "cannot sync output directory " + dir_.string() + ": " + errno_text(e));
  return ok_status();
}

void StagedOutput::abandon() {
  for (const std::string& name : names_) ::unlink(temp_path(name).c_str());
  names_.clear();
  if (created_dir_) {
    ::rmdir(dir_.c_str());  // only succeeds when empty, which it is unless someone else wrote there
    created_dir_ = false;
  }
}

}  // namespace r2r::sim
