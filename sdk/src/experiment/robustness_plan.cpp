#include "r2r/experiment/robustness_plan.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <set>

#include "r2r/config/yaml_reader.hpp"

namespace r2r {

namespace {

// Where the sweep file set a key of a cell's config: its position and its own dotted path in the file.
struct Origin {
  ConfigPosition at;
  std::string sweep_key;
};
using Origins = std::map<std::string, Origin>;  // cell-config dotted key ("plant.effects.eddy.epsilon") → origin

// An overlay: what a point or a variant merges into the base, and where each of its keys came from.
struct Overlay {
  YAML::Node node{YAML::NodeType::Map};
  Origins origins;
  Origin whole;  // the entry that made it (the fallback position of a problem that has no key of its own)
};

// Top-level sections a cell may not set: the sweep composes them itself.
const std::vector<std::string> kComposed{"robustness", "montecarlo", "strategies", "strategy"};

// Names of effects, bundles and variants name directories and gnuplot legends: a portable, quote-free alphabet.
bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
  });
}
// A point's label also takes what numbers are written with.
bool valid_point_label(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
           c == '.' || c == '+';
  });
}

std::string shortest(double x) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, x);
  return ec == std::errc() ? std::string(buf, ptr) : std::string("?");
}

std::string join_key(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }

// Every key and element of `node` (written at sweep path `sweep`), as the cell-config key it becomes under `path`.
void record_origins(const YAML::Node& node, const std::string& path, const std::string& sweep, const YamlContext& ctx,
                    Origins* out) {
  if (node.IsMap()) {
    for (const auto& kv : node) {
      const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "?";
      const std::string child = join_key(path, key), child_sweep = sweep + "." + key;
      const YAML::Mark mark = kv.second.IsScalar() && !kv.second.Mark().is_null() ? kv.second.Mark() : kv.first.Mark();
      (*out)[child] = {ctx.position(mark), child_sweep};
      record_origins(kv.second, child, child_sweep, ctx, out);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) {
      const std::string child = path + "[" + std::to_string(i) + "]", child_sweep = sweep + "[" + std::to_string(i) + "]";
      (*out)[child] = {ctx.position(node[i].Mark()), child_sweep};
      record_origins(node[i], child, child_sweep, ctx, out);
    }
  }
}

// Mappings merge key by key; anything else replaces (a list is a value, not something to append to).
void merge_into(YAML::Node target, const YAML::Node& over) {
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    YAML::Node existing = target[key];
    if (kv.second.IsMap() && existing.IsMap())
      merge_into(existing, kv.second);
    else
      target[key] = YAML::Clone(kv.second);
  }
}

void merge_overlay(Overlay* target, const Overlay& over) {
  merge_into(target->node, over.node);
  for (const auto& [k, o] : over.origins) target->origins[k] = o;
}

// `set:` of an entry: a mapping of config keys, none of them a section the sweep composes.
bool read_set(const MapReader& entry, const std::string& sweep_path, YamlContext& ctx, Overlay* out) {
  if (!entry.has("set")) return true;
  const YAML::Node set = entry.value("set");
  if (!set.IsMap()) {
    ctx.error(entry.mark("set"), sweep_path + ".set", "expected a mapping of config keys, got " + describe(set));
    return false;
  }
  bool ok = true;
  for (const auto& kv : set) {
    const std::string key = kv.first.IsScalar() ? kv.first.Scalar() : "?";
    if (std::find(kComposed.begin(), kComposed.end(), key) != kComposed.end()) {
      ctx.error(kv.first.Mark(), sweep_path + ".set." + key,
                key == "strategy" || key == "strategies"
                    ? "a cell's strategy is its variant's: set it in robustness.strategies[].strategy"
                    : "composed by the sweep for every cell; it cannot be set by an overlay");
      ok = false;
    }
  }
  if (!ok) return false;
  Overlay o;
  o.node = YAML::Clone(set);
  record_origins(set, "", sweep_path + ".set", ctx, &o.origins);
  merge_overlay(out, o);
  return true;
}

// {a: {b: {c: leaf}}} for the dotted key "a.b.c".
YAML::Node nest(const std::string& dotted, const YAML::Node& leaf) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  while (true) {
    const auto dot = dotted.find('.', start);
    parts.push_back(dotted.substr(start, dot == std::string::npos ? std::string::npos : dot - start));
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  YAML::Node node = YAML::Clone(leaf);
  for (auto it = parts.rbegin(); it != parts.rend(); ++it) {
    YAML::Node parent(YAML::NodeType::Map);
    parent[*it] = node;
    node = parent;
  }
  return node;
}

bool valid_dotted_key(const std::string& k) {
  if (k.empty() || k.front() == '.' || k.back() == '.' || k.find("..") != std::string::npos) return false;
  return std::all_of(k.begin(), k.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.';
  });
}

// A list of operation numbers ≥ 1, strictly increasing.
bool read_reads(const MapReader& entry, const std::string& sweep_path, YamlContext& ctx, std::vector<int>* out) {
  if (!entry.has("read")) return true;
  std::vector<int> reads;
  if (!entry.read_list("read", &reads)) return false;
  for (std::size_t i = 0; i < reads.size(); ++i)
    if (reads[i] < 1 || (i > 0 && reads[i] <= reads[i - 1])) {
      ctx.error(entry.mark("read"), sweep_path + ".read[" + std::to_string(i) + "]",
                "operations to read must be >= 1 and increasing, got " + std::to_string(reads[i]));
      return false;
    }
  *out = reads;
  return true;
}

struct PlanReader {
  const Config& config;
  YamlContext& ctx;
  RobustnessPlan* plan;
  std::vector<Overlay> point_overlays;    // parallel to plan->points
  std::vector<Overlay> variant_overlays;  // parallel to plan->variants
  std::vector<YAML::Node> variant_strategies;
  std::vector<Origins> variant_strategy_origins;

  void add_point(RobustnessPoint p, Overlay o) {
    plan->points.push_back(std::move(p));
    point_overlays.push_back(std::move(o));
  }

  void read_effect(const YAML::Node& node, std::size_t e) {
    const std::string path = "robustness.effects[" + std::to_string(e) + "]";
    ctx.record(path, node.Mark());
    const MapReader r(node, path, robustness_effect_keys(), ctx);
    if (!node.IsMap()) return;
    RobustnessEffect effect;
    if (!r.has("name")) {
      ctx.error(node.Mark(), path, "missing key 'name' (the effect's name: a-z, 0-9, '_', '-')");
      return;
    }
    if (!r.read("name", &effect.name)) return;
    if (!valid_name(effect.name)) {
      ctx.error(r.mark("name"), path + ".name",
                "'" + effect.name + "' must be 1 to 64 of the characters a-z, 0-9, '_', '-' (it names directories)");
      return;
    }
    effect.title = effect.name;
    r.read("title", &effect.title);
    std::string unit = "1";
    r.read("unit", &unit);
    effect.axis = effect.title + " [" + unit + "]";
    r.read("axis", &effect.axis);
    effect.baseline_magnitude = 0.0;
    r.read("baseline_value", &effect.baseline_magnitude);
    std::vector<int> reads;
    read_reads(r, path, ctx, &reads);
    Overlay common;
    common.whole = {ctx.position(node.Mark()), path};
    if (!read_set(r, path, ctx, &common)) return;

    const bool by_key = r.has("key") || r.has("values");
    if (by_key == r.has("points")) {
      ctx.error(node.Mark(), path, "give either key and values (one config key set to each magnitude) or points "
                                   "(each magnitude with its own set)");
      return;
    }
    std::vector<std::pair<RobustnessPoint, Overlay>> points;
    auto make_point = [&](double magnitude, std::string label, const YAML::Mark& mark, const std::string& sweep) {
      RobustnessPoint p;
      p.kind = RobustnessPoint::Kind::effect;
      p.group = effect.name;
      p.magnitude = magnitude;
      p.label = std::move(label);
      p.name = effect.name + "-" + p.label;
      p.reads = reads;
      Overlay o = common;
      o.node = YAML::Clone(common.node);  // a YAML::Node copy is a reference: each point merges into its own
      o.whole = {ctx.position(mark), sweep};
      return std::pair<RobustnessPoint, Overlay>{p, o};
    };
    if (by_key) {
      std::string key;
      if (!r.has("key") || !r.has("values")) {
        ctx.error(node.Mark(), path, std::string("missing key '") + (r.has("key") ? "values" : "key") + "'");
        return;
      }
      if (!r.read("key", &key)) return;
      if (!valid_dotted_key(key)) {
        ctx.error(r.mark("key"), path + ".key", "'" + key + "' is not a dotted config key (e.g. plant.effects.eddy.epsilon)");
        return;
      }
      if (const std::string top = key.substr(0, key.find('.'));
          std::find(kComposed.begin(), kComposed.end(), top) != kComposed.end()) {
        ctx.error(r.mark("key"), path + ".key", "'" + top + "' is composed by the sweep; an effect cannot set it");
        return;
      }
      const std::vector<YAML::Node> values = r.sequence("values");
      if (r.value("values").IsSequence() && values.empty())
        ctx.error(r.mark("values"), path + ".values", "must list at least one magnitude");
      for (std::size_t i = 0; i < values.size(); ++i) {
        const std::string sweep = path + ".values[" + std::to_string(i) + "]";
        double magnitude = 0.0;
        if (!read_value(values[i], sweep, ctx, &magnitude)) continue;
        auto point = make_point(magnitude, shortest(magnitude), values[i].Mark(), sweep);
        Overlay set;
        set.node = nest(key, values[i]);
        // The key's parents point at `key:`, the key itself at the value.
        for (std::size_t dot = key.find('.'); dot != std::string::npos; dot = key.find('.', dot + 1))
          set.origins[key.substr(0, dot)] = {ctx.position(r.mark("key")), path + ".key"};
        set.origins[key] = {ctx.position(values[i].Mark()), sweep};
        merge_overlay(&point.second, set);
        points.push_back(std::move(point));
      }
    } else {
      const std::vector<YAML::Node> items = r.sequence("points");
      if (r.value("points").IsSequence() && items.empty())
        ctx.error(r.mark("points"), path + ".points", "must list at least one point");
      for (std::size_t i = 0; i < items.size(); ++i) {
        const std::string sweep = path + ".points[" + std::to_string(i) + "]";
        ctx.record(sweep, items[i].Mark());
        const MapReader pr(items[i], sweep, robustness_point_keys(), ctx);
        if (!items[i].IsMap()) continue;
        double magnitude = 0.0;
        if (!pr.has("value")) {
          ctx.error(items[i].Mark(), sweep, "missing key 'value' (the magnitude on the effect's axis)");
          continue;
        }
        if (!pr.read("value", &magnitude)) continue;
        std::string label = shortest(magnitude);
        pr.read("label", &label);
        if (!valid_point_label(label)) {
          ctx.error(pr.mark("label"), sweep + ".label",
                    "'" + label + "' must be 1 to 64 of a-z, A-Z, 0-9, '_', '-', '.', '+' (it names a directory)");
          continue;
        }
        if (!pr.has("set")) {
          ctx.error(items[i].Mark(), sweep, "missing key 'set' (what this magnitude changes in the config)");
          continue;
        }
        auto point = make_point(magnitude, label, items[i].Mark(), sweep);
        if (!read_set(pr, sweep, ctx, &point.second)) continue;
        points.push_back(std::move(point));
      }
    }
    for (auto& [p, o] : points) {
      effect.points.push_back(plan->points.size());
      add_point(std::move(p), std::move(o));
    }
    plan->effects.push_back(std::move(effect));
  }

  void read_bundle(const YAML::Node& node, std::size_t b) {
    const std::string path = "robustness.bundles[" + std::to_string(b) + "]";
    ctx.record(path, node.Mark());
    const MapReader r(node, path, robustness_bundle_keys(), ctx);
    if (!node.IsMap()) return;
    RobustnessBundle bundle;
    if (!r.has("name") || !r.has("set")) {
      ctx.error(node.Mark(), path, std::string("missing key '") + (r.has("name") ? "set" : "name") + "'");
      return;
    }
    if (!r.read("name", &bundle.name)) return;
    if (!valid_name(bundle.name)) {
      ctx.error(r.mark("name"), path + ".name",
                "'" + bundle.name + "' must be 1 to 64 of the characters a-z, 0-9, '_', '-' (it names a directory)");
      return;
    }
    bundle.title = bundle.name;
    r.read("title", &bundle.title);
    RobustnessPoint p;
    p.kind = RobustnessPoint::Kind::bundle;
    p.group = bundle.name;
    p.label = bundle.name;
    p.name = bundle.name;
    read_reads(r, path, ctx, &p.reads);
    Overlay o;
    o.whole = {ctx.position(node.Mark()), path};
    if (!read_set(r, path, ctx, &o)) return;
    bundle.point = plan->points.size();
    add_point(std::move(p), std::move(o));
    plan->bundles.push_back(std::move(bundle));
  }

  // default_devices: the sweep's N; `capped` when it comes from the command line, which then caps a variant's own.
  void read_variant(const YAML::Node& node, std::size_t v, std::uint64_t default_devices, bool capped,
                    int default_operations) {
    const std::string path = "robustness.strategies[" + std::to_string(v) + "]";
    ctx.record(path, node.Mark());
    const MapReader r(node, path, robustness_strategy_keys(), ctx);
    if (!node.IsMap()) return;
    RobustnessVariant variant;
    if (!r.has("label") || !r.has("strategy")) {
      ctx.error(node.Mark(), path, std::string("missing key '") + (r.has("label") ? "strategy" : "label") + "'");
      return;
    }
    if (!r.read("label", &variant.label)) return;
    if (!valid_name(variant.label)) {
      ctx.error(r.mark("label"), path + ".label",
                "'" + variant.label + "' must be 1 to 64 of the characters a-z, 0-9, '_', '-' (it names a directory)");
      return;
    }
    const YAML::Node strategy = r.value("strategy");
    if (!strategy.IsMap() || !strategy["id"]) {
      ctx.error(r.mark("strategy"), path + ".strategy",
                "expected a mapping with the keys of 'strategy' and at least an id, got " + describe(strategy));
      return;
    }
    variant.id = strategy["id"].IsScalar() ? strategy["id"].Scalar() : "?";
    variant.devices = default_devices;
    if (r.read("devices", &variant.devices) && (variant.devices < 1 || (!capped && variant.devices > default_devices))) {
      ctx.error(r.mark("devices"), path + ".devices",
                "must be in [1, " + std::to_string(default_devices) + "] (the first devices of the sweep's N), got " +
                    std::to_string(variant.devices));
      return;
    }
    variant.devices = std::min(variant.devices, default_devices);
    variant.operations = default_operations;
    r.read("operations", &variant.operations);
    if (variant.operations < 1) {
      ctx.error(r.mark("operations"), path + ".operations", "must be at least 1, got " + std::to_string(variant.operations));
      return;
    }
    read_reads(r, path, ctx, &variant.reads);
    if (!variant.reads.empty() && variant.reads.back() > variant.operations) {
      ctx.error(r.mark("read"), path + ".read", "operation " + std::to_string(variant.reads.back()) +
                                                    " is beyond this strategy's K = " + std::to_string(variant.operations));
      return;
    }
    if (variant.reads.empty() || variant.reads.back() != variant.operations) variant.reads.push_back(variant.operations);
    Overlay o;
    o.whole = {ctx.position(node.Mark()), path};
    if (!read_set(r, path, ctx, &o)) return;
    Origins strategy_origins;
    record_origins(strategy, "", path + ".strategy", ctx, &strategy_origins);
    plan->variants.push_back(std::move(variant));
    variant_overlays.push_back(std::move(o));
    variant_strategies.push_back(YAML::Clone(strategy));
    variant_strategy_origins.push_back(std::move(strategy_origins));
  }
};

// A problem of a composed cell, moved to where the sweep file caused it: the origin of its key (or of the key's
// nearest parent) among the overlays' keys, else the point's or variant's entry.
ConfigError position_cell_error(const ConfigError& e, const Origins& origins, const Origin& fallback,
                                const std::string& file) {
  std::string key = e.key;
  const Origin* found = nullptr;
  while (!key.empty()) {
    if (const auto it = origins.find(key); it != origins.end()) {
      found = &it->second;
      break;
    }
    const auto cut = key.find_last_of(".[");
    key = cut == std::string::npos ? std::string() : key.substr(0, cut);
  }
  const Origin& o = found != nullptr ? *found : fallback;
  const std::string what = e.key.empty() ? e.message : e.key + ": " + e.message;
  return ConfigError{file, o.at.line, o.at.column, o.sweep_key, what};
}

std::string emit(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return out.good() ? std::string(out.c_str()) + "\n" : std::string();
}

}  // namespace

std::size_t RobustnessPlan::baseline_point() const {
  for (std::size_t p = 0; p < points.size(); ++p)
    if (points[p].kind == RobustnessPoint::Kind::baseline) return p;
  return points.size();
}

const std::vector<std::string>& robustness_keys() {
  static const std::vector<std::string> k{"devices",  "operations", "seed",       "chunk_devices", "threads",
                                          "baseline", "effects",    "bundles",    "strategies",    "comparisons",
                                          "soft_landing"};
  return k;
}
const std::vector<std::string>& robustness_effect_keys() {
  static const std::vector<std::string> k{"name",   "title",  "unit", "axis", "key", "values",
                                          "points", "set",    "baseline_value", "read"};
  return k;
}
const std::vector<std::string>& robustness_point_keys() {
  static const std::vector<std::string> k{"value", "label", "set"};
  return k;
}
const std::vector<std::string>& robustness_bundle_keys() {
  static const std::vector<std::string> k{"name", "title", "set", "read"};
  return k;
}
const std::vector<std::string>& robustness_comparison_keys() {
  static const std::vector<std::string> k{"im", "dm"};
  return k;
}
const std::vector<std::string>& robustness_strategy_keys() {
  static const std::vector<std::string> k{"label", "strategy", "set", "devices", "operations", "read"};
  return k;
}

double noise_floor_J(const Config& config) {
  const SensorOptions& s = config.plant.sensor;
  double variance = s.current_sigma * s.current_sigma;
  if (s.adc) {
    const double step = 2.0 * s.adc_range / std::ldexp(1.0, s.adc_bits);
    variance += step * step / 12.0;
  }
  return config.timeline.samples() * variance / config.timeline.f_s;
}

std::vector<ConfigError> read_robustness_plan(const Config& config, const std::string& config_text,
                                              const RobustnessOverrides& overrides, RobustnessPlan* out) {
  RobustnessPlan plan;
  YamlContext ctx(section_source(config, "robustness"));
  const auto section = config.sections.find("robustness");
  if (section == config.sections.end()) {
    ctx.error("robustness", "no robustness section: the sweep's plan (effects, bundles, strategies) is missing");
    return ctx.errors();
  }
  if (!config.strategies.empty()) {
    const ConfigPosition at = config.position("strategies");
    return {ConfigError{config.source, at.line, at.column, "strategies",
                        "a robustness sweep runs the variants of robustness.strategies; remove this list"}};
  }
  YAML::Node root;
  if (!parse_yaml(section->second, ctx, &root)) return ctx.errors();
  const MapReader r(root, "robustness", robustness_keys(), ctx);
  RobustnessSettings& s = plan.settings;
  r.read("devices", &s.devices);
  r.read("operations", &s.operations);
  r.read("seed", &s.seed);
  r.read("chunk_devices", &s.chunk_devices);
  r.read("threads", &s.threads);
  r.read("baseline", &s.baseline);
  if (r.read("soft_landing", &s.soft_landing) && !(s.soft_landing > 0.0 && s.soft_landing < 1.0))
    ctx.error(r.mark("soft_landing"), "robustness.soft_landing",
              "must be in (0, 1) (a share of the device's own 30 V v_c), got " + shortest(s.soft_landing));
  if (overrides.devices) s.devices = *overrides.devices;
  if (overrides.seed) s.seed = *overrides.seed;
  if (overrides.threads) s.threads = *overrides.threads;
  if (s.devices < 1) ctx.error(r.mark("devices"), "robustness.devices", "must be at least 1");
  if (s.operations < 1) ctx.error(r.mark("operations"), "robustness.operations", "must be at least 1");
  if (s.chunk_devices < 1) ctx.error(r.mark("chunk_devices"), "robustness.chunk_devices", "must be at least 1");
  if (s.threads < 0) ctx.error(r.mark("threads"), "robustness.threads", "must be 0 (every core) or a positive count");

  PlanReader reader{config, ctx, &plan, {}, {}, {}, {}};
  if (s.baseline) {
    RobustnessPoint p;
    p.kind = RobustnessPoint::Kind::baseline;
    p.name = p.label = "baseline";
    Overlay o;
    o.whole = {ctx.position(r.mark("baseline")), "robustness.baseline"};
    reader.add_point(std::move(p), std::move(o));
  }
  const std::vector<YAML::Node> effects = r.sequence("effects");
  for (std::size_t e = 0; e < effects.size(); ++e) reader.read_effect(effects[e], e);
  const std::vector<YAML::Node> bundles = r.sequence("bundles");
  for (std::size_t b = 0; b < bundles.size(); ++b) reader.read_bundle(bundles[b], b);
  const std::vector<YAML::Node> variants = r.sequence("strategies");
  for (std::size_t v = 0; v < variants.size(); ++v) reader.read_variant(variants[v], v, s.devices, overrides.devices.has_value(), s.operations);
  const std::vector<YAML::Node> comparisons = r.sequence("comparisons");
  for (std::size_t c = 0; c < comparisons.size(); ++c) {
    const std::string path = "robustness.comparisons[" + std::to_string(c) + "]";
    const MapReader cr(comparisons[c], path, robustness_comparison_keys(), ctx);
    RobustnessComparison comparison;
    bool ok = comparisons[c].IsMap();
    for (const auto& [key, index] : {std::pair<const char*, std::size_t*>{"im", &comparison.im},
                                     std::pair<const char*, std::size_t*>{"dm", &comparison.dm}}) {
      std::string label;
      if (!cr.has(key)) {
        if (comparisons[c].IsMap()) ctx.error(comparisons[c].Mark(), path, std::string("missing key '") + key + "'");
        ok = false;
        continue;
      }
      if (!cr.read(key, &label)) {
        ok = false;
        continue;
      }
      const auto it = std::find_if(plan.variants.begin(), plan.variants.end(),
                                   [&](const RobustnessVariant& v) { return v.label == label; });
      if (it == plan.variants.end()) {
        std::string labels;
        for (const RobustnessVariant& v : plan.variants) labels += (labels.empty() ? "" : ", ") + v.label;
        ctx.error(cr.mark(key), path + "." + key, "'" + label + "' is not a label of robustness.strategies (" + labels + ")");
        ok = false;
        continue;
      }
      *index = static_cast<std::size_t>(it - plan.variants.begin());
    }
    if (ok) plan.comparisons.push_back(comparison);
  }
  if (!ctx.ok()) return ctx.errors();

  // Names: every point and variant once; and at least one cell.
  std::vector<ConfigError> errors;
  std::set<std::string> seen;
  for (std::size_t p = 0; p < plan.points.size(); ++p)
    if (!seen.insert(plan.points[p].name).second) {
      const Origin& o = reader.point_overlays[p].whole;
      errors.push_back({config.source, o.at.line, o.at.column, o.sweep_key,
                        "the point '" + plan.points[p].name + "' is in the plan twice (give the points distinct labels)"});
    }
  seen.clear();
  for (std::size_t v = 0; v < plan.variants.size(); ++v)
    if (!seen.insert(plan.variants[v].label).second) {
      const Origin& o = reader.variant_overlays[v].whole;
      errors.push_back({config.source, o.at.line, o.at.column, o.sweep_key + ".label",
                        "the label '" + plan.variants[v].label + "' is given twice"});
    }
  if (plan.points.empty() || plan.variants.empty()) {
    errors.push_back({config.source, config.section_line("robustness"), 1, "robustness",
                      std::string("the plan has no cells: it needs ") +
                          (plan.points.empty() ? "a plant (baseline: true, an entry of effects or bundles)" : "") +
                          (plan.points.empty() && plan.variants.empty() ? " and " : "") +
                          (plan.variants.empty() ? "a strategy (an entry of robustness.strategies)" : "")});
  }
  if (!errors.empty()) return errors;

  if (overrides.operations)
    for (RobustnessVariant& v : plan.variants) {
      v.operations = *overrides.operations;
      std::vector<int> kept;
      for (int k : v.reads)
        if (k < v.operations) kept.push_back(k);
      kept.push_back(v.operations);
      v.reads = kept;
    }

  // The base of every cell: the file without the sections the sweep composes.
  YamlContext base_ctx(YamlSource{config.source, 0});
  YAML::Node base;
  if (!parse_yaml(config_text, base_ctx, &base) || !base.IsMap()) return base_ctx.errors();
  base = YAML::Clone(base);
  YAML::Node base_strategy = base["strategy"] ? YAML::Clone(base["strategy"]) : YAML::Node(YAML::NodeType::Map);
  for (const std::string& k : kComposed) base.remove(k);

  // A problem that several cells share (a magnitude bad for every strategy) is reported once, naming its cells.
  std::map<std::string, std::pair<std::size_t, std::vector<std::string>>> reported;  // str() → index, cells
  for (std::size_t p = 0; p < plan.points.size(); ++p)
    for (std::size_t v = 0; v < plan.variants.size(); ++v) {
      RobustnessCell cell;
      cell.point = p;
      cell.variant = v;
      const RobustnessVariant& variant = plan.variants[v];
      cell.name = plan.points[p].name + "/" + variant.label;
      Overlay composed;
      composed.node = YAML::Clone(base);
      merge_overlay(&composed, reader.point_overlays[p]);
      merge_overlay(&composed, reader.variant_overlays[v]);
      YAML::Node strategy = YAML::Clone(base_strategy);
      merge_into(strategy, reader.variant_strategies[v]);
      for (const auto& [k, o] : reader.variant_strategy_origins[v]) {
        composed.origins[join_key("strategy", k)] = o;
        composed.origins["strategies[0]." + k] = o;
      }
      composed.node["strategy"] = strategy;
      YAML::Node list(YAML::NodeType::Sequence);
      list.push_back(YAML::Clone(strategy));
      composed.node["strategies"] = list;
      YAML::Node mc(YAML::NodeType::Map);
      mc["devices"] = variant.devices;
      mc["operations"] = variant.operations;
      mc["seed"] = s.seed;
      mc["chunk_devices"] = s.chunk_devices;
      YAML::Node labels(YAML::NodeType::Sequence);
      labels.push_back(variant.label);
      mc["labels"] = labels;
      composed.node["montecarlo"] = mc;
      cell.config_text = emit(composed.node);
      const Origin& fallback = reader.point_overlays[p].origins.empty() ? reader.variant_overlays[v].whole
                                                                         : reader.point_overlays[p].whole;
      auto report = [&](const ConfigError& e) {
        // Strategy keys point at the variant; the rest at the point (or the variant's own overlay).
        const Origin& where = e.key.rfind("strateg", 0) == 0 ? reader.variant_overlays[v].whole : fallback;
        ConfigError moved = position_cell_error(e, composed.origins, where, config.source);
        auto [it, fresh] = reported.try_emplace(moved.str(), errors.size(), std::vector<std::string>{});
        it->second.second.push_back(cell.name);
        if (fresh) errors.push_back(std::move(moved));
      };
      if (cell.config_text.empty()) {
        report(ConfigError{config.source, 0, 0, "", "the composed config cannot be written as YAML"});
        continue;
      }
      ConfigLoad load = load_config_string(cell.config_text, config.source + " (cell " + cell.name + ")");
      for (const ConfigError& e : load.errors) report(e);
      if (!load.ok()) continue;
      cell.config = std::move(load.config);
      for (const ConfigError& e : read_montecarlo_settings(cell.config, &cell.settings)) report(e);
      cell.reads = variant.reads;
      for (int k : plan.points[p].reads)
        if (k <= variant.operations) cell.reads.push_back(k);
      std::sort(cell.reads.begin(), cell.reads.end());
      cell.reads.erase(std::unique(cell.reads.begin(), cell.reads.end()), cell.reads.end());
      plan.cells.push_back(std::move(cell));
    }
  for (const auto& [_, where] : reported) {
    const std::vector<std::string>& cells = where.second;
    std::string& message = errors[where.first].message;
    message += " (cell " + cells.front();
    if (cells.size() > 1)
      message += "; also in " + std::to_string(cells.size() - 1) + " more cell" + (cells.size() > 2 ? "s" : "");
    message += ")";
  }
  for (std::size_t p = 0; p < plan.points.size(); ++p) plan.points[p].overlay_yaml = emit(reader.point_overlays[p].node);
  for (std::size_t v = 0; v < plan.variants.size(); ++v) plan.variants[v].overlay_yaml = emit(reader.variant_overlays[v].node);
  std::stable_sort(errors.begin(), errors.end(), [](const ConfigError& a, const ConfigError& b) {
    return a.line != b.line ? a.line < b.line : a.column < b.column;
  });
  if (errors.empty()) *out = std::move(plan);
  return errors;
}

}  // namespace r2r
