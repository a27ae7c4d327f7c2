// Reading a strategy's own options (r2r_problem.options_yaml, a YAML mapping) with yaml-cpp, header-only.
//
//   r2r::sdk::OptionReader opts("nlopt", problem.options_yaml);
//   const std::string algorithm = opts.choice("algorithm", "LN_SBPLX", {"LN_SBPLX", "LN_BOBYQA"});
//   const std::int64_t every = opts.integer("restart_every", 200);
//   opts.check(every >= 1, "restart_every", "must be at least 1");
//   opts.finish();   // rejects every key that was not read, naming it and listing the allowed ones
//
// Every failure throws r2r::sdk::Error(R2R_ERR_INVALID_OPTIONS, ...) whose message names the strategy, the
// option and, where known, the line in the options text.
#pragma once

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "r2r/sdk/strategy.hpp"

namespace r2r::sdk {

class OptionReader {
 public:
  OptionReader(std::string_view strategy_id, std::string_view yaml) : id_(strategy_id) {
    try {
      root_ = YAML::Load(std::string(yaml));
    } catch (const YAML::Exception& e) {
      fail("options are not valid YAML (line " + std::to_string(e.mark.line + 1) + "): " + e.msg);
    }
    if (!root_.IsNull() && !root_.IsMap()) fail("options must be a YAML mapping of option: value");
  }

  double number(const std::string& key, double fallback) {
    const std::optional<YAML::Node> found = take(key);
    if (!found) return fallback;
    const YAML::Node& n = *found;
    double v = 0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v)) bad_value(key, n, "a number");
    return v;
  }

  std::int64_t integer(const std::string& key, std::int64_t fallback) {
    const std::optional<YAML::Node> found = take(key);
    if (!found) return fallback;
    const YAML::Node& n = *found;
    long long v = 0;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v)) bad_value(key, n, "an integer");
    return static_cast<std::int64_t>(v);
  }

  bool boolean(const std::string& key, bool fallback) {
    const std::optional<YAML::Node> found = take(key);
    if (!found) return fallback;
    const YAML::Node& n = *found;
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) bad_value(key, n, "true or false");
    return v;
  }

  std::string choice(const std::string& key, const std::string& fallback,
                     std::initializer_list<std::string_view> allowed) {
    const std::optional<YAML::Node> found = take(key);
    if (!found) return fallback;
    const YAML::Node& n = *found;
    std::string list;
    for (std::string_view a : allowed) list += (list.empty() ? "" : "|") + std::string(a);
    if (!n.IsScalar()) bad_value(key, n, "one of " + list);
    const std::string v = n.Scalar();
    for (std::string_view a : allowed)
      if (v == a) return v;
    bad_value(key, n, "one of " + list);
  }

  // Throws naming the option when a read value breaks a constraint.
  void check(bool ok, const std::string& key, const std::string& requirement) const {
    if (!ok) fail("option '" + key + "' " + requirement);
  }

  // Rejects every option that no call above read. Call once, after reading all known options.
  void finish() const {
    if (!root_.IsMap()) return;
    for (const auto& kv : root_) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : std::string("<non-scalar key>");
      if (known_.count(key) == 0) {
        std::string allowed;
        for (const std::string& k : known_) allowed += (allowed.empty() ? "" : ", ") + k;
        fail("unknown option '" + key + "' (line " + std::to_string(kv.first.Mark().line + 1) +
             "); allowed: " + (allowed.empty() ? "none" : allowed));
      }
    }
  }

 private:
  // The value of `key`, or nothing when absent; records `key` as allowed.
  std::optional<YAML::Node> take(const std::string& key) {
    known_.insert(key);
    if (!root_.IsMap()) return std::nullopt;
    for (const auto& kv : root_)
      if (kv.first.IsScalar() && kv.first.Scalar() == key) return kv.second;
    return std::nullopt;
  }

  [[noreturn]] void bad_value(const std::string& key, const YAML::Node& n, const std::string& expected) const {
    const std::string got = n.IsScalar() ? "'" + n.Scalar() + "'" : std::string("a non-scalar value");
    fail("option '" + key + "' (line " + std::to_string(n.Mark().line + 1) + ") must be " + expected + ", got " +
         got);
  }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(R2R_ERR_INVALID_OPTIONS, "strategy '" + id_ + "': " + what);
  }

  std::string id_;
  YAML::Node root_;
  std::set<std::string> known_;  // every option a call asked for: the allowed ones
};

}  // namespace r2r::sdk
