// Private: the keys the loader accepts, per section, in one place. The MapReaders of the loader take their
// allowed-key lists from here and config_keys() (tested against docs/config.md) is built from the same lists.
#pragma once

#include <string>
#include <vector>

namespace r2r::config_detail {

struct Schema {
  std::vector<std::string> top;       // core sections followed by extension_sections()
  std::vector<std::string> device;
  std::vector<std::string> rho;       // Rho::names(), in ρ order
  std::vector<std::string> timeline;
  std::vector<std::string> supply;
  std::vector<std::string> pull_in;
  std::vector<std::string> plant;
  std::vector<std::string> contact;   // plant.contact
  std::vector<std::string> sensor;    // plant.sensor
  std::vector<std::string> flux_loop; // plant.flux_loop
  std::vector<std::string> effects;   // plant.effects
  std::vector<std::string> eddy, gap, drift, driver, current_sensor, impact_sensor;  // plant.effects.*
  std::vector<std::string> drift_step;  // every element of plant.effects.drift.steps
  std::vector<std::string> strategy;  // also every element of `strategies`
  std::vector<std::string> model;     // the controller's model (§3, §11 extended model)
  std::vector<std::string> chain;     // model.chain
  std::vector<std::string> chain_sensor, chain_driver;  // model.chain.current_sensor, model.chain.driver
  std::vector<std::string> adequacy;  // the model-adequacy alarm (§11)
};

const Schema& schema();

}  // namespace r2r::config_detail
