// The one rule for a strategy id: what a plugin's table may declare (the loader refuses any other), what
// strategy.id in a config and strategy.select may name, and what r2r_add_strategy_plugin accepts.
#pragma once

#include <cstddef>
#include <string_view>

namespace r2r {

inline constexpr std::size_t kMaxStrategyIdLength = 64;
inline constexpr const char* kStrategyIdRule = "[a-z][a-z0-9_]*, at most 64 characters";

// [a-z][a-z0-9_]*, 1 to kMaxStrategyIdLength characters.
constexpr bool is_valid_strategy_id(std::string_view id) {
  if (id.empty() || id.size() > kMaxStrategyIdLength || id[0] < 'a' || id[0] > 'z') return false;
  for (char c : id)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return false;
  return true;
}

}  // namespace r2r
