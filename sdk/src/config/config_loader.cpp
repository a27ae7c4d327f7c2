// load_config_file / load_config_string: YAML text -> Config, every problem collected with its file position.
// Parsing (types, unknown keys, device kinds) happens here; ranges and consistency come from Config::validate(),
// which maps each problem back to the line recorded for its key.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <system_error>
#include <thread>

#include "r2r/config/config.hpp"
#include "r2r/config/yaml_reader.hpp"
#include "schema.hpp"

namespace r2r {

namespace {

using config_detail::schema;

// A config is text a person wrote: anything much larger, or not a regular file (a FIFO, /dev/zero, a
// directory), is a mistake, and reading it would block or exhaust memory; so would a read that never
// returns (a hung network file system), which a running daemon reloading on SIGHUP must survive.
constexpr std::size_t kMaxConfigBytes = 1 << 20;
constexpr std::chrono::seconds kReadTimeout{3};  // under the half of WatchdogSec=10s that a SIGHUP may take

const char* file_kind(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}

bool read_bounded(const std::string& path, std::string* text, std::string* error) {
  // O_NONBLOCK: opening a FIFO does not wait for a writer (regular files ignore it).
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return *error = std::strerror(errno), false;
  struct stat st {};
  bool ok = ::fstat(fd, &st) == 0;
  if (!ok) {
    *error = std::strerror(errno);
  } else if (!S_ISREG(st.st_mode)) {
    *error = std::string(S_ISDIR(st.st_mode) ? std::strerror(EISDIR) : "not a regular file") + " (" +
             file_kind(st.st_mode) + "; a config is a regular file)";
    ok = false;
  } else if (static_cast<std::uint64_t>(st.st_size) > kMaxConfigBytes) {
    *error = "the file is " + std::to_string(st.st_size) + " bytes; a config file is at most " +
             std::to_string(kMaxConfigBytes) + " bytes";
    ok = false;
  }
  char buf[65536];
  while (ok) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      *error = std::strerror(errno);
      ok = false;
    } else if (n == 0) {
      break;
    } else if (text->size() + static_cast<std::size_t>(n) > kMaxConfigBytes) {
      *error = "the file grew beyond " + std::to_string(kMaxConfigBytes) + " bytes while it was read";
      ok = false;
    } else {
      text->append(buf, static_cast<std::size_t>(n));
    }
  }
  ::close(fd);
  return ok;
}

// read_bounded on a thread of its own, waited for at most kReadTimeout: a read stuck in the kernel cannot be
// interrupted, so it is left behind (it owns what it touches) and the caller gets an error.
bool read_file(const std::string& path, std::string* text, std::string* error) {
  struct Read {
    std::mutex m;
    std::condition_variable cv;
    bool done = false, ok = false;
    std::string text, error;
  };
  auto r = std::make_shared<Read>();
  try {
    std::thread([r, path] {
      std::string t, e;
      const bool ok = read_bounded(path, &t, &e);
      const std::lock_guard<std::mutex> lock(r->m);
      r->ok = ok;
      r->text = std::move(t);
      r->error = std::move(e);
      r->done = true;
      r->cv.notify_all();
    }).detach();
  } catch (const std::system_error&) {
    return read_bounded(path, text, error);  // no thread to be had: read here
  }
  std::unique_lock<std::mutex> lock(r->m);
  if (!r->cv.wait_for(lock, kReadTimeout, [&r] { return r->done; })) {
    *error = "the read did not finish within " + std::to_string(kReadTimeout.count()) +
             " s (a hung file system?)";
    return false;
  }
  *text = std::move(r->text);
  *error = std::move(r->error);
  return r->ok;
}

// Device: exactly one kind; the stops apply to every kind.
void read_device(const MapReader& top, DeviceSpec* d) {
  const MapReader r = top.child("device", schema().device);
  YamlContext& ctx = r.context();
  Rho stops = Rho::nominal();
  r.read("z_min", &stops.z_min);
  r.read("z_max", &stops.z_max);

  bool nominal = false;
  const bool nominal_given = r.read("nominal", &nominal);
  std::vector<std::string> kinds;
  if (nominal_given && nominal) kinds.push_back("nominal");
  if (r.has("rho")) kinds.push_back("rho");
  if (r.has("seed")) kinds.push_back("seed");
  for (std::size_t i = 1; i < kinds.size(); ++i)
    ctx.error(r.mark(kinds[i]), r.path_of(kinds[i]),
              "conflicts with device." + kinds[0] + ": give exactly one of nominal: true, rho, seed (+ index)");
  if (nominal_given && !nominal && kinds.empty())
    ctx.error(r.mark("nominal"), r.path_of("nominal"),
              "false needs rho or seed instead (remove it for the nominal device)");
  if (r.has("index") && !r.has("seed")) ctx.error(r.mark("index"), r.path_of("index"), "needs device.seed");

  // Partial ρ: missing components take their nominal values.
  auto v = Rho::nominal().vector();
  const MapReader rho = r.child("rho", schema().rho);
  for (std::size_t j = 0; j < v.size(); ++j) rho.read(Rho::names()[j], &v[j]);
  d->rho = Rho::from_vector(v, stops.z_min, stops.z_max);
  r.read("seed", &d->seed);
  r.read("index", &d->index);

  const std::string kind = kinds.empty() ? "nominal" : kinds[0];
  d->kind = kind == "rho" ? DeviceSpec::Kind::rho : kind == "seed" ? DeviceSpec::Kind::seeded : DeviceSpec::Kind::nominal;
}

void read_timeline(const MapReader& top, Timeline* t) {
  const MapReader r = top.child("timeline", schema().timeline);
  r.read("t_p", &t->t_p);
  r.read("T", &t->T);
  r.read("t_f", &t->t_f);
  r.read("f_s", &t->f_s);
  r.read("margin", &t->margin);
  r.read("margin_ramp", &t->margin_ramp);
}

// model.chain: the same leaf names as the plant's plant.effects.current_sensor and plant.effects.driver.
void read_chain(const MapReader& model, MeasurementChainOptions* c) {
  const MapReader r = model.child("chain", schema().chain);
  const MapReader sensor = r.child("current_sensor", schema().chain_sensor);
  sensor.read("gain", &c->current_sensor.gain);
  sensor.read("offset", &c->current_sensor.offset);
  sensor.read("cutoff", &c->current_sensor.cutoff);
  sensor.read("order", &c->current_sensor.order);
  sensor.read("q", &c->current_sensor.q);
  sensor.read("delay", &c->current_sensor.delay);
  const MapReader driver = r.child("driver", schema().chain_driver);
  driver.read("gain", &c->driver.gain);
  driver.read("drop", &c->driver.drop);
  driver.read("lag", &c->driver.lag);
}

void read_model(const MapReader& top, ModelOptions* m, MeasurementChainOptions* chain) {
  const MapReader r = top.child("model", schema().model);
  read_chain(r, chain);
  r.read("eddy", &m->eddy);
  r.read("theta10_nominal", &m->theta10_nominal);
  r.read("theta10_scale", &m->theta10_scale);
  std::vector<double> bounds;
  if (r.read_list("theta10_bounds", &bounds, 2)) {
    m->theta10_lower = bounds[0];
    m->theta10_upper = bounds[1];
  }
  r.read("theta10_step", &m->theta10_step);
}

void read_adequacy(const MapReader& top, AdequacyOptions* a) {
  const MapReader r = top.child("adequacy", schema().adequacy);
  r.read("factor", &a->factor);
  r.read("window", &a->window);
  r.read("warmup", &a->warmup);
  r.read("sigma", &a->sigma);
  r.read("numerical_floor", &a->numerical_floor);
  r.read("converging_factor", &a->converging_factor);
  r.read("sigma_min", &a->sigma_min);
  r.read("sigma_max", &a->sigma_max);
  r.read("sigma_jump", &a->sigma_jump);
  r.read("consistency", &a->consistency);
  r.read("consistency_tolerance", &a->consistency_tolerance);
  r.read("consistency_theta10", &a->consistency_theta10);
}

void read_limits(const MapReader& top, SupplyLimits* s, PullIn* p) {
  const MapReader supply = top.child("supply", schema().supply);
  supply.read("u_min", &s->u_min);
  supply.read("u_max", &s->u_max);
  const MapReader pull_in = top.child("pull_in", schema().pull_in);
  pull_in.read("rated_voltage", &p->rated_voltage);
  pull_in.read("max_duration", &p->max_duration);
  pull_in.read("driver_pulse", &p->driver_pulse);
}

// plant.effects.drift.temperature: a sequence of [operation, delta_T] pairs.
void read_temperature(const MapReader& drift, DriftOptions* d) {
  if (!drift.has("temperature")) return;
  const std::vector<YAML::Node> items = drift.sequence("temperature");
  YamlContext& ctx = drift.context();
  std::vector<TemperaturePoint> path;
  bool ok = true;
  for (std::size_t j = 0; j < items.size(); ++j) {
    const std::string key = drift.path_of("temperature") + "[" + std::to_string(j) + "]";
    ctx.record(key, items[j].Mark());
    if (!items[j].IsSequence() || items[j].size() != 2) {
      ctx.error(items[j].Mark(), key, "expected [operation, delta_T] (an operation number and a rise in K), got " +
                                          describe(items[j]));
      ok = false;
      continue;
    }
    std::uint64_t op = 0;
    TemperaturePoint t;
    ok = read_value(items[j][0], key, ctx, &op) && ok;
    ok = read_value(items[j][1], key, ctx, &t.delta_T) && ok;
    t.operation = static_cast<std::int64_t>(std::min<std::uint64_t>(op, 1ULL << 62));
    path.push_back(t);
  }
  if (ok) d->temperature = std::move(path);
}

// plant.effects.drift.steps: a sequence of {operation, parameter, relative}.
void read_steps(const MapReader& drift, DriftOptions* d) {
  if (!drift.has("steps")) return;
  const std::vector<YAML::Node> items = drift.sequence("steps");
  YamlContext& ctx = drift.context();
  std::vector<ParameterStep> steps;
  bool ok = true;
  for (std::size_t j = 0; j < items.size(); ++j) {
    const std::string path = drift.path_of("steps") + "[" + std::to_string(j) + "]";
    ctx.record(path, items[j].Mark());
    const MapReader r(items[j], path, schema().drift_step, ctx);
    for (const char* k : {"operation", "parameter", "relative"})
      if (items[j].IsMap() && !r.has(k)) {
        ctx.error(items[j].Mark(), path, std::string("missing key '") + k + "'");
        ok = false;
      }
    ParameterStep s;
    std::uint64_t op = 0;
    if (r.read("operation", &op)) s.operation = static_cast<std::int64_t>(std::min<std::uint64_t>(op, 1ULL << 62));
    std::string name;
    if (r.read("parameter", &name)) {
      s.component = rho_component(name);
      if (s.component < 0) {
        ctx.error(r.mark("parameter"), r.path_of("parameter"),
                  "expected one of m, k_s, z_s, c, k_g, R_g0, R_c0, lambda_sat, R, got '" + name + "'");
        ok = false;
      }
    }
    r.read("relative", &s.relative);
    steps.push_back(s);
  }
  if (ok) d->steps = std::move(steps);
}

// plant.effects: the preset first (explicit keys, here and in plant.sensor, override it), then every key.
void read_effects(const MapReader& effects, SimOptions* o) {
  PlantEffects& e = o->effects;
  const MapReader eddy = effects.child("eddy", schema().eddy);
  eddy.read("epsilon", &e.dynamics.eddy_epsilon);
  const MapReader gap = effects.child("gap", schema().gap);
  gap.read("kappa", &e.dynamics.gap_kappa);
  const MapReader drift = effects.child("drift", schema().drift);
  drift.read("alpha_cu", &e.drift.alpha_cu);
  read_temperature(drift, &e.drift);
  read_steps(drift, &e.drift);
  const MapReader driver = effects.child("driver", schema().driver);
  driver.read("gain", &e.driver.gain);
  driver.read("drop", &e.driver.drop);
  driver.read("lag", &e.driver.lag);
  const MapReader sensor = effects.child("current_sensor", schema().current_sensor);
  sensor.read("gain", &e.current_sensor.gain);
  sensor.read("offset", &e.current_sensor.offset);
  sensor.read("cutoff", &e.current_sensor.cutoff);
  sensor.read("delay", &e.current_sensor.delay);
  const MapReader impact = effects.child("impact_sensor", schema().impact_sensor);
  impact.read("sigma_r", &e.impact_sensor.sigma_r);
  impact.read("sigma_f", &e.impact_sensor.sigma_f);
}

void read_plant(const MapReader& top, const DeviceSpec& device, SimOptions* o) {
  const MapReader r = top.child("plant", schema().plant);
  const MapReader effects = r.child("effects", schema().effects);
  EffectsPreset preset = EffectsPreset::none;
  if (effects.read_enum("preset", {"none", "realistic"}, parse_effects_preset, &preset)) apply_preset(preset, o);
  r.read_enum("integrator", {"fast", "cvode"}, parse_integrator, &o->integrator);
  r.read("substeps", &o->substeps);
  r.read("rtol", &o->rtol);
  const MapReader contact = r.child("contact", schema().contact);
  contact.read("restitution", &o->contact.restitution);
  contact.read("sticking_speed", &o->contact.sticking_speed);
  contact.read("resolution", &o->contact.resolution);
  contact.read("near_gap", &o->contact.near_gap);
  const MapReader sensor = r.child("sensor", schema().sensor);
  sensor.read("current_sigma", &o->sensor.current_sigma);
  sensor.read("adc", &o->sensor.adc);
  sensor.read("adc_bits", &o->sensor.adc_bits);
  sensor.read("adc_range", &o->sensor.adc_range);
  sensor.read("resistance_sigma", &o->sensor.resistance_sigma);
  sensor.read("impact_sensor", &o->sensor.impact_sensor);
  const MapReader flux_loop = r.child("flux_loop", schema().flux_loop);
  flux_loop.read("kp", &o->flux_loop.kp);
  flux_loop.read("ki", &o->flux_loop.ki);
  read_effects(effects, o);
  // A seeded device keys its noise streams by (S, i) of §8 unless told otherwise.
  if (device.kind == DeviceSpec::Kind::seeded) {
    o->noise_seed = device.seed;
    o->device_index = device.index;
  }
  r.read("noise_seed", &o->noise_seed);
}

void read_strategy(const MapReader& r, StrategySpec* s) {
  r.read("id", &s->id);
  if (r.read_list("adapted", &s->adapted) && s->adapted.empty())
    r.context().error(r.mark("adapted"), r.path_of("adapted"),
                      "must list at least one component (omit the key for the mapping's default)");
  std::vector<double> bounds;
  if (r.read_list("bounds", &bounds, 2)) {
    s->bound_lower = bounds[0];
    s->bound_upper = bounds[1];
  }
  r.read("initial_step", &s->initial_step);
  r.read_yaml_text("options", &s->options_yaml, /*must_be_map=*/true);
}

void read_strategies(const MapReader& top, std::vector<StrategySpec>* out) {
  const std::vector<YAML::Node> items = top.sequence("strategies");
  for (std::size_t i = 0; i < items.size(); ++i) {
    const std::string path = "strategies[" + std::to_string(i) + "]";
    top.context().record(path, items[i].Mark());
    const MapReader r(items[i], path, schema().strategy, top.context());
    if (items[i].IsMap() && !r.has("id"))
      top.context().error(items[i].Mark(), path, "missing key 'id' (the strategy plugin to load)");
    StrategySpec s;
    read_strategy(r, &s);
    out->push_back(std::move(s));
  }
}

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start <= text.size()) {
    const auto end = text.find('\n', start);
    if (end == std::string::npos) {
      if (start < text.size()) lines.push_back(text.substr(start));
      break;
    }
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  return lines;
}

// The text of an extension section: from its key's line up to the next top-level key, with the key blanked so
// that a tool re-parsing it with section_source() gets the file's own line and column numbers.
std::string section_text(const std::vector<std::string>& lines, const MapReader::Entry& e, int end_line) {
  std::string text;
  const int key_line = e.mark.line;
  const bool inline_value = e.value.IsDefined() && !e.value.IsNull() && !e.value.Mark().is_null() &&
                            e.value.Mark().line == key_line;
  for (int l = key_line; l < end_line && l < static_cast<int>(lines.size()); ++l) {
    const std::string& line = lines[static_cast<std::size_t>(l)];
    if (l == key_line) {
      if (inline_value) {
        const auto col = std::min(line.size(), static_cast<std::size_t>(e.value.Mark().column));
        text += std::string(col, ' ') + line.substr(col);
      }
    } else {
      text += line;
    }
    text += '\n';
  }
  return text;
}

void read_sections(const MapReader& top, const YAML::Node& root, const std::string& yaml, Config* c) {
  const std::vector<std::string> lines = split_lines(yaml);
  const auto& entries = top.entries();
  for (const auto& e : entries) {
    const auto& ext = extension_sections();
    if (std::find(ext.begin(), ext.end(), e.key) == ext.end()) continue;
    c->section_lines[e.key] = e.mark.line + 1;
    if (root.Style() == YAML::EmitterStyle::Flow) {
      // A one-line document has no lines to cut out: re-emit (positions inside it are then approximate).
      top.read_yaml_text(e.key, &c->sections[e.key], /*must_be_map=*/false);
      continue;
    }
    int end_line = static_cast<int>(lines.size());
    for (const auto& other : entries)
      if (other.mark.line > e.mark.line) end_line = std::min(end_line, other.mark.line);
    c->sections[e.key] = section_text(lines, e, end_line);
  }
}

void read_config(const YAML::Node& root, const std::string& yaml, YamlContext& ctx, Config* c) {
  const MapReader top(root, "", schema().top, ctx);
  read_device(top, &c->device);
  read_timeline(top, &c->timeline);
  top.read_enum("mapping", {"paper", "stops"}, parse_mapping, &c->mapping);
  read_model(top, &c->model, &c->chain);
  read_limits(top, &c->supply, &c->pull_in);
  top.read_enum("actuation", {"voltage", "flux"}, parse_actuation, &c->actuation);
  top.read_enum("reading", {"profile", "identified"}, parse_reading_source, &c->reading);
  read_plant(top, c->device, &c->plant);
  c->plant.supply = c->supply;  // the driver stage clips to the same rails
  read_strategy(top.child("strategy", schema().strategy), &c->strategy);
  read_strategies(top, &c->strategies);
  read_adequacy(top, &c->adequacy);
  read_sections(top, root, yaml, c);
}

// YAML files are UTF-8 here: anything else (a UTF-16 file saved by an editor, Latin-1 bytes) would reach the
// parser as mojibake and give errors that point at nothing the author wrote. "" when `text` is valid UTF-8,
// else what it is and where (*line, *column: 1-based, of the first offending byte).
std::string not_utf8(const std::string& text, int* line, int* column) {
  const auto* b = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  *line = 1, *column = 1;
  if (n >= 2 && ((b[0] == 0xff && b[1] == 0xfe) || (b[0] == 0xfe && b[1] == 0xff)))
    return "not UTF-8: the file starts with a UTF-16 byte order mark; save it as UTF-8";
  for (std::size_t k = 0; k < n;) {
    const unsigned char c = b[k];
    std::size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    bool ok = len > 0 && k + len <= n && !(len == 2 && c < 0xc2);
    for (std::size_t j = 1; ok && j < len; ++j) ok = (b[k + j] & 0xc0) == 0x80;
    if (ok && len == 3) {  // no overlong forms, no UTF-16 surrogates
      const unsigned v = ((c & 0x0fu) << 12) | ((b[k + 1] & 0x3fu) << 6);
      ok = v >= 0x800 && !(v >= 0xd800 && v <= 0xdfff);
    }
    if (ok && len == 4) {
      const unsigned v = ((c & 0x07u) << 18) | ((b[k + 1] & 0x3fu) << 12);
      ok = v >= 0x10000 && v <= 0x10ffff;
    }
    if (c == 0) ok = false;  // NUL: every other byte of UTF-16 text
    if (!ok) {
      char m[160];
      std::snprintf(m, sizeof m, "not UTF-8: byte 0x%02x at offset %zu%s; save the file as UTF-8", c, k,
                    c == 0 ? " (a NUL byte: UTF-16 text?)" : "");
      return m;
    }
    if (c == '\n')
      ++*line, *column = 1;
    else
      ++*column;
    k += len;
  }
  return "";
}

ConfigLoad load(const std::string& yaml, const std::string& source_name) {
  ConfigLoad out;
  out.config.source = source_name;
  int line = 0, column = 0;
  if (std::string why = not_utf8(yaml, &line, &column); !why.empty()) {
    out.errors.push_back(ConfigError{source_name, line, column, "", std::move(why)});
    return out;
  }
  YamlContext ctx(YamlSource{source_name, 0});
  YAML::Node root;
  if (parse_yaml(yaml, ctx, &root)) {
    read_config(root, yaml, ctx, &out.config);
    out.config.positions = ctx.positions();
    out.errors = ctx.errors();
    const auto problems = out.config.validate();
    out.errors.insert(out.errors.end(), problems.begin(), problems.end());
  } else {
    out.errors = ctx.errors();
  }
  std::stable_sort(out.errors.begin(), out.errors.end(), [](const ConfigError& a, const ConfigError& b) {
    return a.line != b.line ? a.line < b.line : a.column < b.column;
  });
  return out;
}

}  // namespace

ConfigLoad load_config_string(const std::string& yaml, const std::string& source_name) {
  // The reader never throws by design; this is the backstop that keeps "no exception escapes" a promise.
  try {
    return load(yaml, source_name);
  } catch (const std::exception& e) {
    ConfigLoad out;
    out.config.source = source_name;
    out.errors.push_back(ConfigError{source_name, 0, 0, "", std::string("internal error: ") + e.what()});
    return out;
  } catch (...) {
    ConfigLoad out;
    out.config.source = source_name;
    out.errors.push_back(ConfigError{source_name, 0, 0, "", "internal error: unknown exception"});
    return out;
  }
}

ConfigLoad load_config_file(const std::string& path) {
  std::string text, error;
  if (!read_file(path, &text, &error)) {
    ConfigLoad out;
    out.config.source = path;
    out.errors.push_back(ConfigError{path, 0, 0, "", "cannot read config file: " + error});
    return out;
  }
  return load_config_string(text, path);
}

}  // namespace r2r
