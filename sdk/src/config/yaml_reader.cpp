#include "r2r/config/yaml_reader.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>

#include <yaml-cpp/eventhandler.h>

namespace r2r {

namespace {

// Finds where the second document of a stream starts, without building nodes. YAML::LoadAll is not used
// because yaml-cpp 0.7 loops forever on some malformed input there (the parser keeps reporting an empty
// document without consuming a token, LoadAll keeps collecting them: jbeder/yaml-cpp#1319); one call of
// HandleNextDocument per document, and only two of them, cannot loop.
class SecondDocument : public YAML::EventHandler {
 public:
  std::optional<YAML::Mark> mark;  // of the second document's first node
  void OnDocumentStart(const YAML::Mark&) override {}
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark& m, YAML::anchor_t) override { note(m); }
  void OnAlias(const YAML::Mark& m, YAML::anchor_t) override { note(m); }
  void OnScalar(const YAML::Mark& m, const std::string&, YAML::anchor_t, const std::string&) override { note(m); }
  void OnSequenceStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    note(m);
  }
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark& m, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {
    note(m);
  }
  void OnMapEnd() override {}

 private:
  void note(const YAML::Mark& m) {
    if (!mark) mark = m;
  }
};

// yaml-cpp tags a quoted scalar "!" and a plain one "?": a quoted "2e-3" is a string in YAML, not a number.
bool is_plain_scalar(const YAML::Node& n) { return n.IsScalar() && n.Tag() != "!"; }

bool is_yaml_special_float(const std::string& s) {
  static const char* const kSpecial[] = {".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF", "-.inf",
                                         "-.Inf", "-.INF", ".nan", ".NaN", ".NAN"};
  return std::any_of(std::begin(kSpecial), std::end(kSpecial), [&](const char* k) { return s == k; });
}

// The mark of a value, or of its key when yaml-cpp gives the value none (an empty value is marked on the next
// line, which would point at the wrong key).
YAML::Mark value_mark(const YAML::Node& value, const YAML::Mark& key_mark) {
  if (!value.IsDefined() || value.IsNull() || value.Mark().is_null()) return key_mark;
  return value.Mark();
}

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

bool type_error(const YAML::Node& value, const std::string& key, YamlContext& ctx, const std::string& expected) {
  std::string got = describe(value);
  if (value.IsScalar() && !is_plain_scalar(value)) got = "the quoted string " + got;
  ctx.error(value.Mark(), key, "expected " + expected + ", got " + got);
  return false;
}

// Integers by hand rather than yaml-cpp's as<>: strict (no "2.0", no trailing text) and no exceptions.
// Accepts an optional sign and, for seeds, 0x-prefixed hexadecimal.
bool parse_integer(const std::string& s, long double* magnitude_out, bool* negative, std::uint64_t* out) {
  std::string_view v(s);
  *negative = false;
  if (!v.empty() && (v[0] == '+' || v[0] == '-')) {
    *negative = v[0] == '-';
    v.remove_prefix(1);
  }
  int base = 10;
  if (v.size() > 2 && v[0] == '0' && (v[1] == 'x' || v[1] == 'X')) {
    base = 16;
    v.remove_prefix(2);
  }
  if (v.empty()) return false;
  const auto r = std::from_chars(v.data(), v.data() + v.size(), *out, base);
  if (r.ptr != v.data() + v.size()) return false;
  *magnitude_out = r.ec == std::errc::result_out_of_range ? std::numeric_limits<long double>::infinity()
                                                           : static_cast<long double>(*out);
  return r.ec == std::errc() || r.ec == std::errc::result_out_of_range;
}

}  // namespace

// --- YamlSource, YamlContext ---------------------------------------------------------------------------------

YamlSource section_source(const Config& config, const std::string& section) {
  const int line = config.section_line(section);
  return YamlSource{config.source.empty() ? "<string>" : config.source, line > 0 ? line - 1 : 0};
}

YamlContext::YamlContext(YamlSource source) : source_(std::move(source)) {}

ConfigPosition YamlContext::position(const YAML::Mark& mark) const {
  if (mark.is_null() || mark.line < 0) return {};
  return {mark.line + 1 + source_.line_offset, mark.column + 1};
}

void YamlContext::error(const YAML::Mark& mark, std::string key, std::string message) {
  const ConfigPosition p = position(mark);
  errors_.push_back(ConfigError{source_.name, p.line, p.column, std::move(key), std::move(message)});
}

void YamlContext::error(std::string key, std::string message) {
  errors_.push_back(ConfigError{source_.name, 0, 0, std::move(key), std::move(message)});
}

void YamlContext::record(const std::string& key, const YAML::Mark& mark) { positions_[key] = position(mark); }

bool parse_yaml(const std::string& text, YamlContext& ctx, YAML::Node* out) {
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    SecondDocument first, second;
    if (parser.HandleNextDocument(first) && parser.HandleNextDocument(second)) {
      ctx.error(second.mark.value_or(YAML::Mark::null_mark()), "", "expected one YAML document, found more");
      return false;
    }
    *out = YAML::Load(text);  // the first (only) document; null when there is none
    return true;
  } catch (const YAML::Exception& e) {
    ctx.error(e.mark, "", "YAML syntax error: " + e.msg);
  } catch (const std::exception& e) {
    ctx.error("", std::string("YAML error: ") + e.what());
  }
  return false;
}

// --- value conversions ---------------------------------------------------------------------------------------

std::string describe(const YAML::Node& value) {
  if (!value.IsDefined() || value.IsNull()) return "null";
  if (value.IsMap()) return "a mapping";
  if (value.IsSequence()) return "a sequence";
  std::string s = value.Scalar();
  constexpr std::size_t kMax = 40;
  if (s.size() > kMax) s = s.substr(0, kMax) + "...";
  return "'" + s + "'";
}

bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, double* out) {
  if (!is_plain_scalar(value)) return type_error(value, key, ctx, "a number");
  const std::string& s = value.Scalar();
  if (is_yaml_special_float(s)) {
    ctx.error(value.Mark(), key, "must be a finite number, got '" + s + "'");
    return false;
  }
  // from_chars takes no leading '+', which YAML allows.
  const char* first = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
  const char* last = s.data() + s.size();
  double x = 0;
  const auto r = std::from_chars(first, last, x, std::chars_format::general);
  if (first == last || r.ptr != last || (r.ec != std::errc() && r.ec != std::errc::result_out_of_range))
    return type_error(value, key, ctx, "a number");
  if (r.ec == std::errc::result_out_of_range || !std::isfinite(x)) {  // 1e999, or from_chars' "inf"/"nan"
    ctx.error(value.Mark(), key, "must be a finite number, got '" + s + "'");
    return false;
  }
  *out = x;
  return true;
}

bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, int* out) {
  if (!is_plain_scalar(value)) return type_error(value, key, ctx, "an integer");
  long double magnitude = 0;
  bool negative = false;
  std::uint64_t u = 0;
  if (!parse_integer(value.Scalar(), &magnitude, &negative, &u)) return type_error(value, key, ctx, "an integer");
  const long double signed_value = negative ? -magnitude : magnitude;
  if (signed_value < std::numeric_limits<int>::min() || signed_value > std::numeric_limits<int>::max()) {
    ctx.error(value.Mark(), key, "integer out of range, got " + describe(value));
    return false;
  }
  *out = static_cast<int>(signed_value);
  return true;
}

bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, std::uint64_t* out) {
  if (!is_plain_scalar(value)) return type_error(value, key, ctx, "a non-negative integer");
  long double magnitude = 0;
  bool negative = false;
  std::uint64_t u = 0;
  if (!parse_integer(value.Scalar(), &magnitude, &negative, &u))
    return type_error(value, key, ctx, "a non-negative integer");
  if (negative && u != 0) return type_error(value, key, ctx, "a non-negative integer");
  if (std::isinf(magnitude)) {
    ctx.error(value.Mark(), key, "integer out of range (64 bits), got " + describe(value));
    return false;
  }
  *out = u;
  return true;
}

bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, bool* out) {
  if (is_plain_scalar(value)) {
    const std::string& s = value.Scalar();
    const bool is_true = s == "true" || s == "True" || s == "TRUE";
    const bool is_false = s == "false" || s == "False" || s == "FALSE";
    if (is_true || is_false) {
      *out = is_true;
      return true;
    }
  }
  return type_error(value, key, ctx, "true or false");
}

bool read_value(const YAML::Node& value, const std::string& key, YamlContext& ctx, std::string* out) {
  if (!value.IsScalar()) return type_error(value, key, ctx, "a string");
  *out = value.Scalar();
  return true;
}

// --- key hints -----------------------------------------------------------------------------------------------

int edit_distance(std::string_view a, std::string_view b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= n; ++i) {
    for (std::size_t j = 1; j <= m; ++j) {
      const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  }
  return d[n][m];
}

std::string closest_key(std::string_view key, const std::vector<std::string>& allowed) {
  const std::string k = lower(key);
  std::string best;
  int best_d = std::numeric_limits<int>::max();
  for (const auto& a : allowed) {
    const int d = edit_distance(k, lower(a));
    if (d < best_d) best_d = d, best = a;
  }
  // A typo changes a few characters; a hint that rewrites most of a short key is noise ("x" is not "T").
  const int limit = std::max(1, static_cast<int>(k.size()) / 3);
  if (best.empty() || best_d > limit || best_d >= static_cast<int>(best.size())) return "";
  return best;
}

// --- MapReader -----------------------------------------------------------------------------------------------

MapReader::MapReader(const YAML::Node& node, std::string path, std::vector<std::string> allowed, YamlContext& ctx)
    : path_(std::move(path)), allowed_(std::move(allowed)), ctx_(&ctx), mark_(node.Mark()) {
  if (!node.IsDefined() || node.IsNull()) return;
  if (!node.IsMap()) {
    ctx.error(node.Mark(), path_, "expected a mapping of " + join(allowed_) + ", got " + describe(node));
    return;
  }
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node k = it->first;  // a copy: `it->` yields a proxy that dies at the end of the statement
    const YAML::Node v = it->second;
    if (!k.IsScalar()) {
      ctx.error(k.Mark(), path_, "keys must be plain names, got " + describe(k));
      continue;
    }
    const std::string key = k.Scalar();
    if (const Entry* first = find(key)) {  // yaml-cpp keeps both; YAML forbids it
      ctx.error(k.Mark(), path_of(key),
                "duplicate key (first at line " + std::to_string(ctx.position(first->mark).line) + ")");
      continue;
    }
    if (std::find(allowed_.begin(), allowed_.end(), key) == allowed_.end()) {
      std::string message = "unknown key";
      if (const std::string hint = closest_key(key, allowed_); !hint.empty())
        message += "; did you mean '" + hint + "'?";
      message += " (allowed: " + join(allowed_) + ")";
      ctx.error(k.Mark(), path_of(key), message);
      continue;
    }
    entries_.push_back(Entry{key, k.Mark(), v});
    ctx.record(path_of(key), k.Mark());
  }
}

const MapReader::Entry* MapReader::find(std::string_view key) const {
  for (const auto& e : entries_)
    if (e.key == key) return &e;
  return nullptr;
}

void MapReader::require_declared(std::string_view key) const {
  if (std::find(allowed_.begin(), allowed_.end(), key) != allowed_.end()) return;
  std::fprintf(stderr, "r2r::MapReader: key '%.*s' read but not declared for '%s'\n", static_cast<int>(key.size()),
               key.data(), path_.c_str());
  std::abort();
}

bool MapReader::null_value(std::string_view key) const {
  if (!value(key).IsNull()) return false;
  ctx_->error(mark(key), path_of(key), "expected a value, got null");
  return true;
}

bool MapReader::has(std::string_view key) const {
  require_declared(key);
  return find(key) != nullptr;
}

YAML::Node MapReader::value(std::string_view key) const {
  require_declared(key);
  const Entry* e = find(key);
  return e ? e->value : YAML::Node(YAML::NodeType::Null);
}

YAML::Mark MapReader::mark(std::string_view key) const {
  require_declared(key);
  const Entry* e = find(key);
  return e ? e->mark : mark_;
}

std::string MapReader::path_of(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool MapReader::read_choice(std::string_view key, const std::vector<std::string>& choices, std::string* out) const {
  std::string s;
  if (!read(key, &s)) return false;
  if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
    ctx_->error(value_mark(value(key), mark(key)), path_of(key),
                "expected one of " + join(choices) + ", got '" + s + "'");
    return false;
  }
  *out = s;
  return true;
}

std::vector<YAML::Node> MapReader::sequence(std::string_view key) const {
  std::vector<YAML::Node> items;
  if (!has(key)) return items;
  const YAML::Node v = value(key);
  if (!v.IsSequence()) {
    ctx_->error(value_mark(v, mark(key)), path_of(key), "expected a sequence, got " + describe(v));
    return items;
  }
  for (auto it = v.begin(); it != v.end(); ++it) items.push_back(*it);
  return items;
}

template <class T>
bool MapReader::read_list_impl(std::string_view key, std::vector<T>* out, std::size_t size) const {
  if (!has(key)) return false;
  const YAML::Node v = value(key);
  if (!v.IsSequence()) {
    ctx_->error(value_mark(v, mark(key)), path_of(key), "expected a sequence, got " + describe(v));
    return false;
  }
  if (size > 0 && v.size() != size) {
    ctx_->error(v.Mark(), path_of(key),
                "expected " + std::to_string(size) + " elements, got " + std::to_string(v.size()));
    return false;
  }
  std::vector<T> items;
  bool ok = true;
  std::size_t i = 0;
  for (auto it = v.begin(); it != v.end(); ++it, ++i) {
    const std::string element = path_of(key) + "[" + std::to_string(i) + "]";
    ctx_->record(element, it->Mark());
    T x{};
    ok = read_value(*it, element, *ctx_, &x) && ok;
    items.push_back(x);
  }
  if (ok) *out = std::move(items);
  return ok;
}

bool MapReader::read_list(std::string_view key, std::vector<double>* out, std::size_t size) const {
  return read_list_impl(key, out, size);
}

bool MapReader::read_list(std::string_view key, std::vector<int>* out, std::size_t size) const {
  return read_list_impl(key, out, size);
}

bool MapReader::read_yaml_text(std::string_view key, std::string* out, bool must_be_map) const {
  if (!has(key)) return false;
  const YAML::Node v = value(key);
  if (v.IsNull() || (v.IsMap() && v.size() == 0)) {
    out->clear();
    return true;
  }
  if (must_be_map && !v.IsMap()) {
    ctx_->error(value_mark(v, mark(key)), path_of(key), "expected a mapping, got " + describe(v));
    return false;
  }
  YAML::Emitter emitter;
  emitter << v;
  if (!emitter.good()) {
    ctx_->error(value_mark(v, mark(key)), path_of(key), "cannot re-emit as YAML: " + emitter.GetLastError());
    return false;
  }
  *out = std::string(emitter.c_str()) + "\n";
  return true;
}

MapReader MapReader::child(std::string_view key, std::vector<std::string> allowed) const {
  MapReader r(value(key), path_of(key), std::move(allowed), *ctx_);
  r.mark_ = value_mark(value(key), mark(key));
  return r;
}

}  // namespace r2r
