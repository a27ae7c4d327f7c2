// The small YAML reader behind the config loader, public so the daemon and the experiment tools parse their own
// sections (Config::sections) the same way: typed getters with defaults, every problem collected as a
// ConfigError with file, line, column and dotted key, unknown keys rejected with a "did you mean" hint.
//
//   YamlContext ctx(section_source(config, "daemon"));        // errors name config.source and its lines
//   YAML::Node root;
//   if (parse_yaml(config.sections.at("daemon"), ctx, &root)) {
//     MapReader daemon(root, "daemon", {"socket", "state_dir"}, ctx);
//     daemon.read("socket", &options.socket);               // absent: keeps the default
//   }
//   if (!ctx.ok()) ... ctx.errors() ...
//
// Nothing here throws. Users link yaml-cpp themselves (YAML::Node is part of this interface).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "r2r/config/config.hpp"

namespace r2r {

// Where a YAML text came from: the file name for errors and how many lines of that file precede the text.
struct YamlSource {
  std::string name = "<string>";
  int line_offset = 0;
};

// The source of the text of extension section `section` of `config`: the text starts on the section key's line
// (the key blanked out), so line and column numbers in it map exactly onto the config file.
YamlSource section_source(const Config& config, const std::string& section);

// Collects errors and where keys were written, translating yaml-cpp's 0-based marks to 1-based file positions.
class YamlContext {
 public:
  explicit YamlContext(YamlSource source = {});

  const YamlSource& source() const { return source_; }
  // 1-based line (with the source's line offset) and column of a mark; {0, 0} for a null mark.
  ConfigPosition position(const YAML::Mark& mark) const;

  void error(const YAML::Mark& mark, std::string key, std::string message);
  void error(std::string key, std::string message);  // not at one place
  void record(const std::string& key, const YAML::Mark& mark);

  bool ok() const { return errors_.empty(); }
  const std::vector<ConfigError>& errors() const { return errors_; }
  const std::map<std::string, ConfigPosition>& positions() const { return positions_; }

 private:
  YamlSource source_;
  std::vector<ConfigError> errors_;
  std::map<std::string, ConfigPosition> positions_;
};

// Parses one YAML document into *out (an empty text gives a null node). A syntax error or a second document
// is recorded in ctx and returns false.
bool parse_yaml(const std::string& text, YamlContext& ctx, YAML::Node* out);

// Conversions of one value (a mapping's value or a sequence element) at dotted `key`. On success *out is set and
// true returned; otherwise the error is recorded at the value and *out is left alone. Numbers and booleans must
// be plain scalars (a quoted "2e-3" is a string); numbers must be finite (.nan, .inf are rejected).
bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, double* out);
bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, int* out);
bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, std::uint64_t* out);
bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, bool* out);  // true | false
bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, std::string* out);  // a scalar

// How a value reads in an error: 'fast', null, a mapping, a sequence.
std::string describe(const YAML::Node& value);
// The allowed key nearest to `key` by edit distance (case-insensitive, transpositions count 1), "" if none is
// close enough to be a likely typo.
std::string closest_key(std::string_view key, const std::vector<std::string>& allowed);
// Optimal-string-alignment distance (Levenshtein plus adjacent transpositions).
int edit_distance(std::string_view a, std::string_view b);

// Reads one mapping whose keys must be among `allowed`. Unknown keys, duplicate keys and a value that is not a
// mapping are reported on construction; a null node (an absent or empty section) reads as an empty mapping.
// Every allowed key present is recorded in the context's positions under its dotted path.
// Reading a key not in `allowed` is a programming error and aborts.
class MapReader {
 public:
  struct Entry {
    std::string key;
    YAML::Mark mark;    // of the key
    YAML::Node value;
  };

  MapReader(const YAML::Node& node, std::string path, std::vector<std::string> allowed, YamlContext& ctx);

  bool has(std::string_view key) const;
  YAML::Node value(std::string_view key) const;  // a null node when absent
  YAML::Mark mark(std::string_view key) const;   // the key's mark, or the mapping's when absent
  YAML::Mark mark() const { return mark_; }      // the mapping's
  std::string path_of(std::string_view key) const;  // "timeline" + "t_p" -> "timeline.t_p"
  const std::string& path() const { return path_; }
  const std::vector<std::string>& allowed() const { return allowed_; }
  const std::vector<Entry>& entries() const { return entries_; }  // allowed keys present, in document order
  YamlContext& context() const { return *ctx_; }

  // Absent: *out keeps its default, returns false. Present and valid: stored, returns true. Present and wrong:
  // error recorded, *out keeps its default, returns false.
  template <class T>
  bool read(std::string_view key, T* out) const {
    return has(key) && !null_value(key) && read_value(value(key), path_of(key), *ctx_, out);
  }
  // A scalar that must be one of `choices` ("expected one of paper, stops, got 'x'").
  bool read_choice(std::string_view key, const std::vector<std::string>& choices, std::string* out) const;
  template <class E>
  bool read_enum(std::string_view key, const std::vector<std::string>& names, bool (*parse)(const std::string&, E*),
                 E* out) const {
    std::string s;
    if (!read_choice(key, names, &s)) return false;
    if (parse(s, out)) return true;
    ctx_->error(mark(key), path_of(key), "'" + s + "' is not accepted by this build");
    return false;
  }
  // A sequence of numbers (element keys "key[i]", positions recorded); `size` > 0 demands that many elements.
  bool read_list(std::string_view key, std::vector<double>* out, std::size_t size = 0) const;
  bool read_list(std::string_view key, std::vector<int>* out, std::size_t size = 0) const;
  // The elements of a sequence value; an error and {} when present but not a sequence.
  std::vector<YAML::Node> sequence(std::string_view key) const;
  // The value re-emitted as YAML text ("" when absent or null); `must_be_map` rejects scalars and sequences.
  bool read_yaml_text(std::string_view key, std::string* out, bool must_be_map) const;
  // A reader for the mapping under `key` (empty when absent), its path extended by the key.
  MapReader child(std::string_view key, std::vector<std::string> allowed) const;

 private:
  void require_declared(std::string_view key) const;
  bool null_value(std::string_view key) const;  // reports an empty value at its key (yaml-cpp marks the next line)
  const Entry* find(std::string_view key) const;
  template <class T>
  bool read_list_impl(std::string_view key, std::vector<T>* out, std::size_t size) const;

  std::string path_;
  std::vector<std::string> allowed_;
  YamlContext* ctx_;
  YAML::Mark mark_;
  std::vector<Entry> entries_;
};

}  // namespace r2r
