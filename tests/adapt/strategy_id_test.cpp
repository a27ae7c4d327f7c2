// The ids a strategy plugin may declare are the ids a config may name: the config's strategy.id check and the
// loader share r2r::is_valid_strategy_id ([a-z][a-z0-9_]*, at most 64 characters), and docs/config.md says so.
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "r2r/adapt/strategy_id.hpp"
#include "r2r/config/config.hpp"

namespace r2r {
namespace {

bool config_accepts(const std::string& id) {
  StrategySpec spec;
  spec.id = id;
  return spec.validate(Mapping::stops).find("id:") == std::string::npos;
}

TEST(StrategyId, TheRule) {
  for (const char* ok : {"a", "nelder_mead", "r2r_dm", "nlopt", "x9", "coordinate_search", "a_"})
    EXPECT_TRUE(is_valid_strategy_id(ok)) << ok;
  for (const char* bad : {"", "My", "my-id", "1abc", "_x", "x y", "a.b", "a/b", "nelder_mead/..", "\xc3\xa9t\xc3\xa9"})
    EXPECT_FALSE(is_valid_strategy_id(bad)) << bad;
  EXPECT_TRUE(is_valid_strategy_id(std::string(64, 'a')));
  EXPECT_FALSE(is_valid_strategy_id(std::string(65, 'a')));
}

TEST(StrategyId, ConfigAcceptsExactlyTheIdsTheLoaderAccepts) {
  // Random strings over letters of both cases, digits and punctuation, 0 to 70 characters: the config's verdict
  // is the loader's for each (a separate rule in the config, as there once was, fails here).
  std::mt19937_64 rng(20240611);
  const std::string alphabet = "abcdefghijklmnopqrstuvwxyz0123456789_ABCZ-./ ";  // the first 37 are allowed
  int valid = 0;
  for (int n = 0; n < 4000; ++n) {
    const std::size_t len = rng() % 71;
    std::string id;
    for (std::size_t k = 0; k < len; ++k) id += alphabet[rng() % (n % 2 == 0 ? 37 : alphabet.size())];
    valid += is_valid_strategy_id(id) ? 1 : 0;
    EXPECT_EQ(config_accepts(id), is_valid_strategy_id(id)) << "'" << id << "'";
  }
  EXPECT_GT(valid, 100);  // both verdicts were exercised
  const std::string message = [] {
    StrategySpec spec;
    spec.id = "My-Plugin";
    return spec.validate(Mapping::stops);
  }();
  EXPECT_NE(message.find("[a-z][a-z0-9_]*"), std::string::npos) << message;
}

TEST(StrategyId, DocumentedAsTheLoaderRule) {
  std::ifstream in(std::string(R2R_SOURCE_DIR) + "/docs/config.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  const auto row = doc.find("| `strategy.id` |");
  ASSERT_NE(row, std::string::npos);
  const std::string line = doc.substr(row, doc.find('\n', row) - row);
  EXPECT_NE(line.find("`[a-z][a-z0-9_]*`, ≤ 64 characters"), std::string::npos) << line;
}

}  // namespace
}  // namespace r2r
