# R2R-IM with ceres and the extended model (θ10) on plants with a measurement chain, the chain in the model:
# ceres' model plant reads its current through the problem's sensor (ABI 1.2), the profile pre-compensates the
# driver's stages. Each chain effect of configs/robustness-chain.yaml alone, and the realistic bundle of §11 with
# its chain configured and without; R2R-DM with the §11.6 impact sensor on the same devices.
#   build/bin/r2r-sim robustness --config configs/robustness-ceres-chain.yaml --out OUT
# Results: docs/results/robustness/ceres-chain. Keys: docs/config.md ("robustness"); the design: docs/robustness.md.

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

  effects:
    - name: sensor_offset_chain
      title: current sensor offset 2 mA, chain configured
      axis: "offset [A]"
      points: [{value: 2.0e-3, set: {plant: {effects: {current_sensor: {offset: 2.0e-3}}}, model: {chain: {current_sensor: {offset: 2.0e-3}}}}}]
    - name: filter_chain
      title: anti-alias filter, chain configured
      axis: "1/(2 pi f_c) [us]"
      points:
        - {value: 3.18, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}, model: {chain: {current_sensor: {cutoff: 50000}}}}}
        - {value: 7.96, label: 20kHz, set: {plant: {effects: {current_sensor: {cutoff: 20000}}}, model: {chain: {current_sensor: {cutoff: 20000}}}}}
    - name: delay_chain
      title: current sensor delay, chain configured
      axis: "delay [samples]"
      points: [{value: 1, set: {plant: {effects: {current_sensor: {delay: 1}}}, model: {chain: {current_sensor: {delay: 1}}}}}]
    - name: drop_chain
      title: driver voltage drop, chain configured
      axis: "V_drop [V]"
      points: [{value: 0.5, set: {plant: {effects: {driver: {drop: 0.5}}}, model: {chain: {driver: {drop: 0.5}}}}}]
    - name: lag_chain
      title: driver lag, chain configured
      axis: "tau_u [s]"
      points: [{value: 5.0e-6, set: {plant: {effects: {driver: {lag: 5.0e-6}}}, model: {chain: {driver: {lag: 5.0e-6}}}}}]
    - name: driver_gain_chain
      title: driver gain, chain configured
      axis: "driver gain [1]"
      points: [{value: 0.98, set: {plant: {effects: {driver: {gain: 0.98}}}, model: {chain: {driver: {gain: 0.98}}}}}]
      baseline_value: 1

  bundles:
    - name: realistic      # §11's bundle: eps 0.03, kappa 0.02, 1 mA + 12-bit ADC + 50 kHz filter, gain 1.01, 0.3 V
      title: realistic bundle, model without chain   # drop, the impact sensor, the temperature path
      read: [30]
      set: {plant: {effects: {preset: realistic}}}
    - name: realistic_chain  # the same, its sensor and driver in the model (what a datasheet says of them)
      title: realistic bundle, chain configured
      read: [30]
      set: {plant: {effects: {preset: realistic}}, model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}

  strategies:
    - label: ceres         # R2R-IM with θ10, K = 30
      strategy: {id: ceres}
    - label: ceres_600     # the same over K = 600: does it stay where it landed (the temperature path runs to 600)
      strategy: {id: ceres}
      operations: 600
      read: [30, 400]
    - label: r2r_dm_sensor # R2R-DM with the impact sensor of §11.6 (what hardware offers)
      strategy: {id: r2r_dm}
      operations: 600
      read: [30, 400]
      set: {plant: {effects: {impact_sensor: {sigma_r: 0.1, sigma_f: 0.01}}}}

  comparisons:
    - {im: ceres, dm: r2r_dm_sensor}
    - {im: ceres_600, dm: r2r_dm_sensor}
