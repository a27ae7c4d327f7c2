# The robustness sweep of case study §11 for `ceres` (R2R-IM identifying θ from the whole current residual):
# the plants of configs/robustness.yaml but the drift (keep the lists the same), on fewer devices and for fewer
# operations, because on a plant outside the model class ceres refits wherever its start does not explain the
# data as well as its last fit (tens to hundreds of ms each, one thread: docs/performance.md, "The ceres refit")
# where nelder_mead costs ~0.15 ms.
#   build/bin/r2r-sim robustness --config configs/robustness-ceres.yaml --out OUT
# Keys: docs/config.md ("robustness"); the design: docs/robustness.md.

mapping: stops             # θ8, θ9 adapted: with every θ̂ right, z follows z_ref (§4)

plant:                     # the plant of §2 (every effect off): the baseline; each cell adds its own
  integrator: fast
  sensor:
    impact_sensor: true    # exact v_c for R2R-DM unless a cell adds the §11.6 sensor

robustness:
  devices: 5               # N per cell: devices 0..4 of seed 1, the first of configs/robustness.yaml's 200
  operations: 30           # K: ceres identifies in a few operations where it can; beyond, it refits every one
  seed: 1
  chunk_devices: 1         # checkpoint every device (a device costs up to ~20 s here)
  baseline: true           # the plant of §2 for every strategy: magnitude 0 of every effect
  soft_landing: 0.05       # "lands softly": median v_c at most 5 % of the device's own 30 V v_c

  effects:
    - name: eddy           # §11.1
      title: eddy currents
      axis: "epsilon = R/R_e [1]"
      key: plant.effects.eddy.epsilon
      values: [0.01, 0.02, 0.05, 0.1]
    - name: gap            # §11.2
      title: gap reluctance curvature
      axis: "kappa [1]"
      key: plant.effects.gap.kappa
      values: [0.02, 0.05, 0.1]
    # (no drift cells: at K = 30 the temperature path has barely begun and the k_s step of operation 300 is
    # beyond K; configs/robustness.yaml has them for the strategies that run 600 operations)
    - name: sensor_gain    # §11.4
      title: current sensor gain
      axis: "sensor gain [1]"
      key: plant.effects.current_sensor.gain
      values: [0.98, 1.02]
      baseline_value: 1
    - name: sensor_offset
      title: current sensor offset
      axis: "offset [A]"
      key: plant.effects.current_sensor.offset
      values: [2.0e-3]
    - name: noise          # white current noise (the noise variant of §9), no ADC
      title: current noise
      axis: "sigma [A]"
      key: plant.sensor.current_sigma
      values: [1.0e-3]
    - name: adc            # quantisation alone, 12 bits over ±1 A (the ADC of the realistic bundle)
      title: current ADC
      axis: "ADC step [mA]"
      points:
        - {value: 0.488, label: 12bit, set: {plant: {sensor: {adc: true, adc_bits: 12}}}}
    - name: filter         # anti-alias filter: magnitude its time constant 1/(2 pi f_c)
      title: anti-alias filter
      axis: "1/(2 pi f_c) [us]"
      points:
        - {value: 3.18, label: 50kHz, set: {plant: {effects: {current_sensor: {cutoff: 50000}}}}}
        - {value: 7.96, label: 20kHz, set: {plant: {effects: {current_sensor: {cutoff: 20000}}}}}
    - name: delay
      title: current sensor delay
      axis: "delay [samples]"
      key: plant.effects.current_sensor.delay
      values: [1]
    - name: driver_gain    # §11.5: supply sag
      title: driver gain
      axis: "driver gain [1]"
      key: plant.effects.driver.gain
      values: [0.98]
      baseline_value: 1
    - name: drop
      title: driver voltage drop
      axis: "V_drop [V]"
      key: plant.effects.driver.drop
      values: [0.5]
    - name: lag
      title: driver lag
      axis: "tau_u [s]"
      key: plant.effects.driver.lag
      values: [5.0e-6]
    - name: restitution    # §11.7
      title: restitution
      axis: "e [1]"
      key: plant.contact.restitution
      values: [0.3]

  bundles:
    - name: realistic      # §11: eps 0.03, kappa 0.02, 1 mA + 12-bit ADC + 50 kHz filter, gain 1.01, 0.3 V drop,
      title: realistic bundle   # the impact sensor of §11.6, the temperature path of §11.3
      read: [400]
      set: {plant: {effects: {preset: realistic}}}

  strategies:
    - label: ceres         # R2R-IM: identification from the whole current (Ceres)
      strategy: {id: ceres}
