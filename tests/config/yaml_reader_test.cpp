// The public YAML reader that the daemon and the tools use for their own sections.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "r2r/config/yaml_reader.hpp"

namespace r2r {
namespace {

// Parses `text` as the top of a file named f.yaml whose first `offset` lines precede it.
struct Doc {
  explicit Doc(const std::string& text, int offset = 0) : ctx(YamlSource{"f.yaml", offset}) {
    parsed = parse_yaml(text, ctx, &root);
  }
  YamlContext ctx;
  YAML::Node root;
  bool parsed = false;
};

TEST(YamlReader, TypedReadsKeepDefaultsWhenAbsent) {
  Doc d("x: 1.5\nn: -3\nseed: 0x10\nflag: false\nname: 'a b'\n");
  ASSERT_TRUE(d.parsed);
  const MapReader r(d.root, "sec", {"x", "n", "seed", "flag", "name", "absent"}, d.ctx);
  double x = 0, absent = 42;
  int n = 0;
  std::uint64_t seed = 0;
  bool flag = true;
  std::string name;
  EXPECT_TRUE(r.read("x", &x));
  EXPECT_TRUE(r.read("n", &n));
  EXPECT_TRUE(r.read("seed", &seed));
  EXPECT_TRUE(r.read("flag", &flag));
  EXPECT_TRUE(r.read("name", &name));
  EXPECT_FALSE(r.read("absent", &absent));
  EXPECT_EQ(x, 1.5);
  EXPECT_EQ(n, -3);
  EXPECT_EQ(seed, 16u);
  EXPECT_FALSE(flag);
  EXPECT_EQ(name, "a b");
  EXPECT_EQ(absent, 42);
  EXPECT_TRUE(d.ctx.ok());
  EXPECT_EQ(d.ctx.positions().at("sec.seed").line, 3);
  EXPECT_EQ(d.ctx.positions().count("sec.absent"), 0u);
}

TEST(YamlReader, WrongValuesAreErrorsAtTheValueAndKeepTheDefault) {
  struct Case {
    std::string value;
    std::string kind;  // d: double, i: int, u: uint64, b: bool
    std::string message;
  };
  const std::vector<Case> cases = {
      {"fast", "d", "expected a number, got 'fast'"},
      {"'2e-3'", "d", "expected a number, got the quoted string '2e-3'"},
      {".nan", "d", "must be a finite number, got '.nan'"},
      {"-.inf", "d", "must be a finite number, got '-.inf'"},
      {"1e999", "d", "must be a finite number, got '1e999'"},
      {"0x1p3", "d", "expected a number"},
      {"[1, 2]", "d", "expected a number, got a sequence"},
      {"{a: 1}", "d", "expected a number, got a mapping"},
      {"2.5", "i", "expected an integer, got '2.5'"},
      {"1e3", "i", "expected an integer"},
      {"99999999999", "i", "integer out of range"},
      {"-1", "u", "expected a non-negative integer, got '-1'"},
      {"18446744073709551616", "u", "integer out of range (64 bits)"},
      {"yes", "b", "expected true or false, got 'yes'"},
      {"1", "b", "expected true or false"},
  };
  for (const auto& c : cases) {
    Doc d("a: 0\nkey: " + c.value + "\n", 10);
    ASSERT_TRUE(d.parsed) << c.value;
    const MapReader r(d.root, "s", {"a", "key"}, d.ctx);
    double x = 7;
    int i = 7;
    std::uint64_t u = 7;
    bool b = true;
    bool read = true;
    if (c.kind == "d") read = r.read("key", &x);
    if (c.kind == "i") read = r.read("key", &i);
    if (c.kind == "u") read = r.read("key", &u);
    if (c.kind == "b") read = r.read("key", &b);
    EXPECT_FALSE(read) << c.value;
    EXPECT_TRUE(x == 7 && i == 7 && u == 7 && b) << c.value;
    ASSERT_EQ(d.ctx.errors().size(), 1u) << c.value;
    const ConfigError& e = d.ctx.errors()[0];
    EXPECT_EQ(e.file, "f.yaml");
    EXPECT_EQ(e.line, 12) << c.value;  // line 2 of the text, 10 lines of offset
    EXPECT_EQ(e.column, 6) << c.value;
    EXPECT_EQ(e.key, "s.key");
    EXPECT_NE(e.message.find(c.message), std::string::npos) << e.message;
  }
}

TEST(YamlReader, NumbersInYamlSpellings) {
  Doc d("a: +1.5\nb: 1e-3\nc: .5\nd: -0\ne: 100000\n");
  const MapReader r(d.root, "", {"a", "b", "c", "d", "e"}, d.ctx);
  double a = 0, b = 0, c = 0, dd = 1, e = 0;
  EXPECT_TRUE(r.read("a", &a) && r.read("b", &b) && r.read("c", &c) && r.read("d", &dd) && r.read("e", &e));
  EXPECT_EQ(a, 1.5);
  EXPECT_EQ(b, 1e-3);
  EXPECT_EQ(c, 0.5);
  EXPECT_EQ(dd, 0.0);
  EXPECT_EQ(e, 1e5);
}

TEST(YamlReader, EmptyValueIsReportedAtItsKey) {
  Doc d("a:\nb: 1\n");
  const MapReader r(d.root, "", {"a", "b"}, d.ctx);
  double a = 3;
  EXPECT_FALSE(r.read("a", &a));
  ASSERT_EQ(d.ctx.errors().size(), 1u);
  EXPECT_EQ(d.ctx.errors()[0].line, 1);  // yaml-cpp marks the empty value on line 2
  EXPECT_EQ(d.ctx.errors()[0].message, "expected a value, got null");
}

TEST(YamlReader, UnknownKeyWithHintAndAllowedList) {
  Doc d("t_p: 1\nmargin_rmap: 2\nsampling_rate: 3\n", 4);
  const MapReader r(d.root, "timeline", {"t_p", "T", "margin_ramp"}, d.ctx);
  ASSERT_EQ(d.ctx.errors().size(), 2u);
  EXPECT_EQ(d.ctx.errors()[0].str(),
            "f.yaml:6:1: timeline.margin_rmap: unknown key; did you mean 'margin_ramp'? (allowed: t_p, T, margin_ramp)");
  EXPECT_EQ(d.ctx.errors()[1].str(), "f.yaml:7:1: timeline.sampling_rate: unknown key (allowed: t_p, T, margin_ramp)");
  EXPECT_TRUE(r.has("t_p"));
  EXPECT_EQ(r.entries().size(), 1u);
}

TEST(YamlReader, ClosestKey) {
  const std::vector<std::string> keys{"t_p", "T", "t_f", "f_s", "margin", "margin_ramp"};
  EXPECT_EQ(closest_key("t_pp", keys), "t_p");
  EXPECT_EQ(closest_key("tp", keys), "t_p");
  EXPECT_EQ(closest_key("t", keys), "T");  // case-insensitive
  EXPECT_EQ(closest_key("margn", keys), "margin");
  EXPECT_EQ(closest_key("x", keys), "");
  EXPECT_EQ(closest_key("sampling_rate", keys), "");
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(edit_distance("ab", "ba"), 1);  // a transposition is one edit
  EXPECT_EQ(edit_distance("", "abc"), 3);
}

TEST(YamlReader, DuplicateKeysAndNonMappings) {
  Doc d("a: 1\nb: 2\na: 3\n");
  const MapReader r(d.root, "s", {"a", "b"}, d.ctx);
  ASSERT_EQ(d.ctx.errors().size(), 1u);
  EXPECT_EQ(d.ctx.errors()[0].str(), "f.yaml:3:1: s.a: duplicate key (first at line 1)");
  double a = 0;
  EXPECT_TRUE(r.read("a", &a));
  EXPECT_EQ(a, 1);  // the first one counts, the duplicate is an error

  Doc seq("- 1\n- 2\n");
  const MapReader s(seq.root, "s", {"a"}, seq.ctx);
  ASSERT_EQ(seq.ctx.errors().size(), 1u);
  EXPECT_EQ(seq.ctx.errors()[0].message, "expected a mapping of a, got a sequence");

  Doc empty("");  // an absent section reads as an empty mapping
  ASSERT_TRUE(empty.parsed);
  const MapReader e(empty.root, "s", {"a"}, empty.ctx);
  EXPECT_TRUE(empty.ctx.ok());
  EXPECT_FALSE(e.has("a"));
}

TEST(YamlReader, ChildrenListsChoicesAndText) {
  Doc d("sub:\n  k: 2\nlist:\n  - 1\n  - x\nbounds: [0.5, 2]\nmode: linear\nopts: {a: [1, 2], b: 'c: d'}\n");
  const MapReader r(d.root, "top", {"sub", "list", "bounds", "mode", "opts"}, d.ctx);
  const MapReader sub = r.child("sub", {"k"});
  double k = 0;
  EXPECT_TRUE(sub.read("k", &k));
  EXPECT_EQ(k, 2);
  EXPECT_EQ(sub.path_of("k"), "top.sub.k");
  EXPECT_EQ(d.ctx.positions().at("top.sub.k").line, 2);

  std::vector<int> list{9};
  EXPECT_FALSE(r.read_list("list", &list));
  EXPECT_EQ(list, std::vector<int>{9});
  std::vector<double> bounds;
  EXPECT_TRUE(r.read_list("bounds", &bounds, 2));
  EXPECT_EQ(bounds, (std::vector<double>{0.5, 2}));
  EXPECT_FALSE(r.read_list("bounds", &bounds, 3));
  std::string mode;
  EXPECT_FALSE(r.read_choice("mode", {"paper", "stops"}, &mode));
  std::string opts;
  EXPECT_TRUE(r.read_yaml_text("opts", &opts, true));
  YAML::Node back = YAML::Load(opts);
  EXPECT_EQ(back["b"].Scalar(), "c: d");
  EXPECT_EQ(back["a"][1].Scalar(), "2");

  std::vector<std::string> messages;
  for (const auto& e : d.ctx.errors()) messages.push_back(e.str());
  EXPECT_EQ(messages, (std::vector<std::string>{
                          "f.yaml:5:5: top.list[1]: expected an integer, got 'x'",
                          "f.yaml:6:9: top.bounds: expected 3 elements, got 2",
                          "f.yaml:7:7: top.mode: expected one of paper, stops, got 'linear'",
                      }));
  EXPECT_EQ(d.ctx.positions().at("top.list[1]").line, 5);
}

TEST(YamlReader, SyntaxErrorsAndSeveralDocuments) {
  Doc bad("a: [1, 2\nb: 3\n", 100);
  EXPECT_FALSE(bad.parsed);
  ASSERT_EQ(bad.ctx.errors().size(), 1u);
  EXPECT_GT(bad.ctx.errors()[0].line, 100);
  EXPECT_NE(bad.ctx.errors()[0].message.find("YAML syntax error"), std::string::npos);

  Doc two("a: 1\n---\nb: 2\n");
  EXPECT_FALSE(two.parsed);
  ASSERT_EQ(two.ctx.errors().size(), 1u);
  EXPECT_EQ(two.ctx.errors()[0].line, 3);
}

TEST(YamlReaderDeathTest, ReadingAnUndeclaredKeyIsAProgrammingError) {
  Doc d("a: 1\n");
  const MapReader r(d.root, "s", {"a"}, d.ctx);
  EXPECT_DEATH((void)r.has("b"), "not declared");
}

}  // namespace
}  // namespace r2r
