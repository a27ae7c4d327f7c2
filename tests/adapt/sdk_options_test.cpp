// r2r::sdk::OptionReader: values, defaults, and messages that name the option.
#include <string>

#include <gtest/gtest.h>

#include "r2r/sdk/options.hpp"

namespace r2r::sdk {
namespace {

std::string error_of(const std::string& yaml, void (*read)(OptionReader&)) {
  try {
    OptionReader r("demo", yaml);
    read(r);
    r.finish();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), R2R_ERR_INVALID_OPTIONS);
    return e.what();
  }
  return "";
}

void read_all(OptionReader& r) {
  r.number("tol", 1.0);
  r.integer("count", 3);
  r.boolean("flag", false);
  r.choice("mode", "a", {"a", "b"});
}

TEST(OptionReader, DefaultsWhenEmptyOrNull) {
  for (const char* yaml : {"", "~", "null", "{}"}) {
    OptionReader r("demo", yaml);
    EXPECT_EQ(r.number("tol", 1.5), 1.5) << yaml;
    EXPECT_EQ(r.integer("count", 3), 3);
    EXPECT_FALSE(r.boolean("flag", false));
    EXPECT_EQ(r.choice("mode", "a", {"a", "b"}), "a");
    r.finish();
  }
}

TEST(OptionReader, ReadsValues) {
  OptionReader r("demo", "tol: 1e-9\ncount: 12\nflag: true\nmode: b\n");
  EXPECT_EQ(r.number("tol", 1.0), 1e-9);
  EXPECT_EQ(r.integer("count", 3), 12);
  EXPECT_TRUE(r.boolean("flag", false));
  EXPECT_EQ(r.choice("mode", "a", {"a", "b"}), "b");
  r.finish();
}

TEST(OptionReader, UnknownOptionIsNamedWithLineAndTheAllowedOnes) {
  const std::string m = error_of("tol: 1\ncuont: 2\n", &read_all);
  EXPECT_NE(m.find("strategy 'demo'"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown option 'cuont' (line 2)"), std::string::npos) << m;
  EXPECT_NE(m.find("allowed: count, flag, mode, tol"), std::string::npos) << m;
}

TEST(OptionReader, BadValuesAreNamed) {
  EXPECT_NE(error_of("tol: abc\n", &read_all).find("option 'tol' (line 1) must be a number, got 'abc'"),
            std::string::npos);
  EXPECT_NE(error_of("count: 1.5\n", &read_all).find("option 'count' (line 1) must be an integer"), std::string::npos);
  EXPECT_NE(error_of("mode: c\n", &read_all).find("must be one of a|b, got 'c'"), std::string::npos);
  EXPECT_NE(error_of("tol: [1, 2]\n", &read_all).find("got a non-scalar value"), std::string::npos);
  EXPECT_NE(error_of("flag: maybe\n", &read_all).find("must be true or false"), std::string::npos);
}

TEST(OptionReader, NotAMappingOrNotYaml) {
  EXPECT_NE(error_of("- 1\n- 2\n", &read_all).find("must be a YAML mapping"), std::string::npos);
  EXPECT_NE(error_of("a: [1,\n", &read_all).find("not valid YAML"), std::string::npos);
}

TEST(OptionReader, CheckNamesTheOption) {
  OptionReader r("demo", "tol: -1\n");
  const double tol = r.number("tol", 1.0);
  try {
    r.check(tol >= 0, "tol", "must be >= 0");
    FAIL();
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "strategy 'demo': option 'tol' must be >= 0");
  }
}

}  // namespace
}  // namespace r2r::sdk
