# The sweep's measurement-chain cells (case study §11.4, §11.5) with R2R-IM (nelder_mead), each plant twice: the
# model of §3 (no chain), and the model with its chain configured at the plant's values (model.chain, the
# datasheet case: docs/model.md "The chain in the model"). The same seed-1 devices under `stops` in every cell.
#   build/bin/r2r-sim robustness --config configs/robustness-chain.yaml --out OUT --devices N --operations K
# (docs/results/chain.md). Keys: docs/config.md ("robustness", "model.chain").

mapping: stops

plant:
  integrator: fast

robustness:
  devices: 200
  operations: 600
  seed: 1
  chunk_devices: 20
  baseline: true
  soft_landing: 0.05

  effects:
    - name: sensor_offset
      title: current sensor offset 2 mA, model without chain
      axis: "offset [A]"
      points: [{value: 2.0e-3, set: {plant: {effects: {current_sensor: {offset: 2.0e-3}}}}}]
    - name: sensor_offset_chain
      title: current sensor offset 2 mA, chain configured
      axis: "offset [A]"
      points: [{value: 2.0e-3, set: {plant: {effects: {current_sensor: {offset: 2.0e-3}}}, model: {chain: {current_sensor: {offset: 2.0e-3}}}}}]
    - name: filter
      title: anti-alias filter, model without chain
      axis: "1/(2 pi f_c) [us]"
      points:
        - {value: 3.18, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}}}
        - {value: 7.96, label: 20kHz, set: {plant: {effects: {current_sensor: {cutoff: 20000}}}}}
    - name: filter_chain
      title: anti-alias filter, chain configured
      axis: "1/(2 pi f_c) [us]"
      points:
        - {value: 3.18, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}, model: {chain: {current_sensor: {cutoff: 50000}}}}}
        - {value: 7.96, label: 20kHz, set: {plant: {effects: {current_sensor: {cutoff: 20000}}}, model: {chain: {current_sensor: {cutoff: 20000}}}}}
    - name: delay
      title: current sensor delay, model without chain
      axis: "delay [samples]"
      points: [{value: 1, set: {plant: {effects: {current_sensor: {delay: 1}}}}}]
    - name: delay_chain
      title: current sensor delay, chain configured
      axis: "delay [samples]"
      points: [{value: 1, set: {plant: {effects: {current_sensor: {delay: 1}}}, model: {chain: {current_sensor: {delay: 1}}}}}]
    - name: drop
      title: driver voltage drop, model without chain
      axis: "V_drop [V]"
      points: [{value: 0.5, set: {plant: {effects: {driver: {drop: 0.5}}}}}]
    - name: drop_chain
      title: driver voltage drop, chain configured
      axis: "V_drop [V]"
      points: [{value: 0.5, set: {plant: {effects: {driver: {drop: 0.5}}}, model: {chain: {driver: {drop: 0.5}}}}}]
    - name: lag
      title: driver lag, model without chain
      axis: "tau_u [s]"
      points: [{value: 5.0e-6, set: {plant: {effects: {driver: {lag: 5.0e-6}}}}}]
    - name: lag_chain
      title: driver lag, chain configured
      axis: "tau_u [s]"
      points: [{value: 5.0e-6, set: {plant: {effects: {driver: {lag: 5.0e-6}}}, model: {chain: {driver: {lag: 5.0e-6}}}}}]
    - name: driver_gain
      title: driver gain, model without chain
      axis: "driver gain [1]"
      points: [{value: 0.98, set: {plant: {effects: {driver: {gain: 0.98}}}}}]
      baseline_value: 1
    - name: driver_gain_chain
      title: driver gain, chain configured
      axis: "driver gain [1]"
      points: [{value: 0.98, set: {plant: {effects: {driver: {gain: 0.98}}}, model: {chain: {driver: {gain: 0.98}}}}}]
      baseline_value: 1

  bundles:
    - name: realistic      # §11's bundle: eps 0.03, kappa 0.02, 1 mA + 12-bit ADC + 50 kHz filter, gain 1.01, 0.3 V
      title: realistic bundle, model without chain   # drop, the impact sensor, the temperature path
      read: [400]
      set: {plant: {effects: {preset: realistic}}}
    - name: realistic_chain  # the same, its sensor and driver in the model (what a datasheet says of them)
      title: realistic bundle, chain configured
      read: [400]
      set: {plant: {effects: {preset: realistic}}, model: {chain: {current_sensor: {gain: 1.01, cutoff: 50000}, driver: {drop: 0.3}}}}

  strategies:
    - label: nelder_mead
      strategy: {id: nelder_mead}
