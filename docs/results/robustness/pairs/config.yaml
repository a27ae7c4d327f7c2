# Combinations of the realistic bundle's effects (case study §11), two at a time, for R2R-IM with the extended
# model (`ceres` + θ10) against R2R-DM with the §11.6 impact sensor: which interaction costs what. Each effect
# alone, then every pair of {eddy ε = 0.03, gap curvature κ = 0.02, 1 mA noise + 12-bit ADC, the §11.3 temperature
# path, the bundle's chain stages (sensor gain 1.01, 50 kHz filter, 0.3 V drop)}, at the bundle's magnitudes;
# the cells with the chain once more with the chain in the model (`model.chain`, the datasheet case: the profiles
# pre-compensate the driver, ceres reads its model plant through the sensor).
#   build/bin/r2r-sim robustness --config configs/robustness-pairs.yaml --out OUT
# Results: docs/results/robustness/pairs. Keys: docs/config.md ("robustness"); the design: docs/robustness.md.

mapping: stops             # θ8, θ9 adapted: with every θ̂ right, z follows z_ref (§4)
model:
  eddy: true               # the extended model: θ10 adapted (§11)
reading: identified        # the detector columns as r2rd reads (the held-open model, never the strategy's θ̂)

plant:
  integrator: fast
  sensor:
    impact_sensor: true

robustness:
  devices: 20              # N per cell: devices 0..19 of seed 1
  operations: 30           # K: ceres identifies in a few operations where the model can explain the data
  seed: 1
  chunk_devices: 5
  baseline: true
  soft_landing: 0.05

  effects: []

  bundles:
    - {name: eddy, title: "eddy 0.03", read: [30], set: {plant: {effects: {eddy: {epsilon: 0.03}}}}}
    - {name: gap, title: "curvature 0.02", read: [30], set: {plant: {effects: {gap: {kappa: 0.02}}}}}
    - {name: noise, title: "1 mA + 12-bit ADC", read: [30], set: {plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}}}}
    - {name: temp, title: "temperature path", read: [30], set: {plant: {effects: {drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}}}}}
    - {name: chain, title: "the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop)", read: [30], set: {plant: {effects: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: eddy_gap, title: "eddy 0.03 + curvature 0.02", read: [30], set: {plant: {effects: {eddy: {epsilon: 0.03}, gap: {kappa: 0.02}}}}}
    - {name: eddy_noise, title: "eddy 0.03 + 1 mA + 12-bit ADC", read: [30], set: {plant: {effects: {eddy: {epsilon: 0.03}}, sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}}}}
    - {name: eddy_temp, title: "eddy 0.03 + temperature path", read: [30], set: {plant: {effects: {eddy: {epsilon: 0.03}, drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}}}}}
    - {name: eddy_chain, title: "eddy 0.03 + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop)", read: [30], set: {plant: {effects: {eddy: {epsilon: 0.03}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: gap_noise, title: "curvature 0.02 + 1 mA + 12-bit ADC", read: [30], set: {plant: {effects: {gap: {kappa: 0.02}}, sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}}}}
    - {name: gap_temp, title: "curvature 0.02 + temperature path", read: [30], set: {plant: {effects: {gap: {kappa: 0.02}, drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}}}}}
    - {name: gap_chain, title: "curvature 0.02 + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop)", read: [30], set: {plant: {effects: {gap: {kappa: 0.02}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: noise_temp, title: "1 mA + 12-bit ADC + temperature path", read: [30], set: {plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}, effects: {drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}}}}}
    - {name: noise_chain, title: "1 mA + 12-bit ADC + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop)", read: [30], set: {plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}, effects: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: temp_chain, title: "temperature path + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop)", read: [30], set: {plant: {effects: {drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: chain_modelled, title: "the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop), the chain in the model", read: [30], set: {model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, plant: {effects: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: eddy_chain_modelled, title: "eddy 0.03 + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop), the chain in the model", read: [30], set: {model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, plant: {effects: {eddy: {epsilon: 0.03}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: gap_chain_modelled, title: "curvature 0.02 + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop), the chain in the model", read: [30], set: {model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, plant: {effects: {gap: {kappa: 0.02}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: noise_chain_modelled, title: "1 mA + 12-bit ADC + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop), the chain in the model", read: [30], set: {model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}, effects: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}
    - {name: temp_chain_modelled, title: "temperature path + the bundle's chain (gain 1.01, 50 kHz, 0.3 V drop), the chain in the model", read: [30], set: {model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, plant: {effects: {drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}, current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}}

  strategies:
    - label: ceres         # R2R-IM with θ10 (model.eddy above)
      strategy: {id: ceres}
    - label: nelder_mead   # R2R-IM, Nelder-Mead on J with θ10: hundreds of operations to converge (§7)
      strategy: {id: nelder_mead}
      operations: 600
      read: [30, 400]
    - label: r2r_dm_sensor # R2R-DM with the impact sensor of §11.6 (what hardware offers)
      strategy: {id: r2r_dm}
      operations: 600
      read: [30, 400]
      set: {plant: {effects: {impact_sensor: {sigma_r: 0.1, sigma_f: 0.01}}}}

  comparisons:
    - {im: ceres, dm: r2r_dm_sensor}
    - {im: nelder_mead, dm: r2r_dm_sensor}
