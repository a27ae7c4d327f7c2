#include "logging.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include "safe_text.hpp"

namespace r2r::daemon {

namespace {

// %* : the sd-daemon prefix of the message's level (sd-daemon(3): <7> debug .. <2> critical).
class JournalPriority final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    const char* p = "<6>";
    switch (msg.level) {
      case spdlog::level::trace:
      case spdlog::level::debug: p = "<7>"; break;
      case spdlog::level::info: p = "<6>"; break;
      case spdlog::level::warn: p = "<4>"; break;
      case spdlog::level::err: p = "<3>"; break;
      case spdlog::level::critical: p = "<2>"; break;
      default: break;
    }
    dest.append(p, p + 3);
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<JournalPriority>(); }
};

// %& : the message on one line: the journal files each line of the stream as its own entry, so a message of
// several lines (a refused reload lists every error of the file) would lose its priority after the first.
class OneLinePayload final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&, spdlog::memory_buf_t& dest) override {
    const char* p = msg.payload.data();
    const std::size_t n = msg.payload.size();
    std::size_t end = n;
    while (end > 0 && (p[end - 1] == '\n' || p[end - 1] == '\r')) --end;
    for (std::size_t i = 0; i < end; ++i) {
      if (p[i] == '\r') continue;
      if (p[i] != '\n') {
        dest.push_back(p[i]);
        continue;
      }
      static constexpr char kSep[] = "; ";
      if (dest.size() > 0 && dest[dest.size() - 1] == ' ') continue;  // "...: \nfirst" reads "...: first"
      dest.append(kSep, kSep + 2);
    }
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return std::make_unique<OneLinePayload>(); }
};

}  // namespace

bool stderr_is_journal() {
  const char* js = std::getenv("JOURNAL_STREAM");
  if (js == nullptr || *js == '\0') return false;
  unsigned long long dev = 0, ino = 0;
  if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
  struct stat st {};
  if (::fstat(2, &st) != 0) return false;
  return static_cast<unsigned long long>(st.st_dev) == dev && static_cast<unsigned long long>(st.st_ino) == ino;
}

void setup_logging(const std::string& level) {
  auto logger = spdlog::stderr_logger_mt("r2rd");
  if (stderr_is_journal()) {
    // The journal stamps every line itself and reads the priority from the prefix (SyslogLevelPrefix=, on by
    // default).
    auto f = std::make_unique<spdlog::pattern_formatter>();
    f->add_flag<JournalPriority>('*').add_flag<OneLinePayload>('&').set_pattern("%*%l: %&");
    logger->set_formatter(std::move(f));
  } else if (std::getenv("INVOCATION_ID") != nullptr) {
    logger->set_pattern("%l: %v");  // a unit whose stderr is a file or a pipe: systemd stamps it elsewhere
  } else {
    logger->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] %v");
  }
  logger->set_level(spdlog::level::from_str(level));
  logger->flush_on(spdlog::level::trace);
  spdlog::set_default_logger(logger);
}

std::string log_safe(std::string_view text, std::size_t max) { return ctl::safe_text(text, max); }

}  // namespace r2r::daemon
