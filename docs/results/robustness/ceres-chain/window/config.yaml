# ceres with a window of 4 operations per fit (the newest 4 captures) on the realistic bundle with its chain
# configured, and on the bundle's noise with the chain, over K = 600: does a window hold ceres where one noisy
# operation per fit lets it wander; against Nelder-Mead on the same devices, with θ10 and without it (what
# configs/realistic.yaml runs).
#   build/bin/r2r-sim robustness --config docs/results/robustness/ceres-chain/window/config.yaml --out OUT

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
    - name: realistic_chain
      title: realistic bundle, chain configured
      read: [30, 400]
      set: {plant: {effects: {preset: realistic}}, model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}
    - name: noise_chain
      title: noise + chain configured
      read: [30, 400]
      set: {plant: {sensor: {current_sigma: 1.0e-3, adc: true, adc_bits: 12, adc_range: 1.0}, effects: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}, model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}
  strategies:
    - label: ceres_w4
      strategy: {id: ceres, options: {window: 4}}
      operations: 600
      read: [30, 400]
    - label: nelder_mead_theta10
      strategy: {id: nelder_mead}
      operations: 600
      read: [30, 400]
    - label: nelder_mead
      strategy: {id: nelder_mead}
      operations: 600
      read: [30, 400]
      set: {model: {eddy: false}}
