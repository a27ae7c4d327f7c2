#include "driver_chain.hpp"

#include <cmath>
#include <cstdio>

namespace r2r::daemon {

namespace {

// The option each hello field sets, in HelloChain::names() order.
// The option each hello field sets, in HelloChain::names() order (the order, an integer, is field 3).
double* field(MeasurementChainOptions* o, std::size_t j) {
  switch (j) {
    case 0: return &o->current_sensor.gain;
    case 1: return &o->current_sensor.offset;
    case 2: return &o->current_sensor.cutoff;
    case 4: return &o->current_sensor.q;
    case 5: return &o->current_sensor.delay;
    case 6: return &o->driver.gain;
    case 7: return &o->driver.drop;
    default: return &o->driver.lag;
  }
}

void set(MeasurementChainOptions* o, std::size_t j, double x) {
  if (j == 3)
    o->current_sensor.order = static_cast<int>(x);
  else
    *field(o, j) = x;
}

double get(MeasurementChainOptions o, std::size_t j) { return j == 3 ? o.current_sensor.order : *field(&o, j); }

}  // namespace

std::string check_hello_chain(const proto::HelloChain& chain, int samples) {
  const auto& names = proto::HelloChain::names();
  const auto& units = proto::HelloChain::units();
  for (std::size_t j = 0; j < proto::kChainFields; ++j) {
    const double x = chain.v[j];
    if (std::isnan(x)) continue;
    char value[96];
    std::snprintf(value, sizeof value, "%s = %g%s%s", names[j], x, *units[j] != '\0' ? " " : "", units[j]);
    if (j == 3 && !(x == 1.0 || x == 2.0)) return std::string(value) + ": must be 1 or 2 (or NaN: not known)";
    MeasurementChainOptions one;
    set(&one, j, x);
    const std::string bad = one.validate();
    if (!bad.empty()) {
      // "current_sensor.cutoff: must be in ..." → the message after the key.
      const std::size_t colon = bad.find(": ");
      const std::size_t end = bad.find('\n');
      return std::string(value) + ": " + bad.substr(colon + 2, end == std::string::npos ? end : end - colon - 2);
    }
    if (j == 5 && x >= samples)
      return std::string(value) + ": must be shorter than the window of " + std::to_string(samples) + " samples";
  }
  return "";
}

MeasurementChainOptions chain_in_use(const Config& config, const proto::HelloChain& hello, std::string* sources) {
  MeasurementChainOptions o = config.chain;
  const MeasurementChainOptions identity;
  const auto& names = proto::HelloChain::names();
  std::string from;
  for (std::size_t j = 0; j < proto::kChainFields; ++j) {
    const bool written = config.positions.count(std::string("model.chain.") + names[j]) > 0;
    if (!written && !std::isnan(hello.v[j])) set(&o, j, hello.v[j]);
    if (get(o, j) == get(identity, j)) continue;
    from += (from.empty() ? "" : " ") + std::string(names[j]) + (written ? "=config" : "=driver");
  }
  if (sources != nullptr) *sources = from;
  return o;
}

}  // namespace r2r::daemon
