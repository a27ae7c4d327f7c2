# The part of configs/robustness.yaml run at N = 50 (--devices 50) for docs/results/robustness: its effects
# sensor_offset, noise, adc, filter, delay, driver_gain, drop, lag, restitution and the realistic bundle (the
# other entries cut, nothing else changed).
# The robustness sweep of case study §11: each effect of the plant beyond the model, one at a time at each
# magnitude of its bracket, plus the realistic bundle, for R2R-IM (nelder_mead, subspace; ceres in
# configs/robustness-ceres.yaml) and R2R-DM (r2r_dm with the exact impact speed and with the §11.6 impact
# sensor), on the same seed-1 devices under the `stops` mapping. Every cell is an ordinary Monte Carlo of this
# file's plant with the cell's overlay.
#   build/bin/r2r-sim robustness --config configs/robustness.yaml --out OUT      (docs/results/robustness)
#   build/bin/r2r-sim robustness --config configs/robustness.yaml --list         (the cells, nothing run)
# Keys: docs/config.md ("robustness"); the design: docs/robustness.md.

mapping: stops             # θ8, θ9 adapted: with every θ̂ right, z follows z_ref (§4)

plant:                     # the plant of §2 (every effect off): the baseline; each cell adds its own
  integrator: fast
  sensor:
    impact_sensor: true    # exact v_c for R2R-DM unless a cell adds the §11.6 sensor

robustness:
  devices: 200             # N per cell: devices 0..199 of seed 1, the same in every cell
  operations: 600          # K (§9)
  seed: 1
  chunk_devices: 20        # checkpoint every 20 devices of a cell
  baseline: true           # the plant of §2 for every strategy: magnitude 0 of every effect
  soft_landing: 0.05       # "lands softly": median v_c at most 5 % of the device's own 30 V v_c

  effects:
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
    - label: nelder_mead   # R2R-IM (§7)
      strategy: {id: nelder_mead}
    - label: subspace      # R2R-IM: Nelder-Mead in the directions the cost can see (devices 0..49: the cost)
      strategy: {id: subspace}
      devices: 50
      read: [30, 600]
    - label: r2r_dm        # R2R-DM with the exact impact speed (an oracle on hardware), also in the bundle
      strategy: {id: r2r_dm}
      set: {plant: {effects: {impact_sensor: {sigma_r: 0, sigma_f: 0}}}}
    - label: r2r_dm_sensor # R2R-DM with the impact sensor of §11.6 (what hardware offers)
      strategy: {id: r2r_dm}
      set: {plant: {effects: {impact_sensor: {sigma_r: 0.1, sigma_f: 0.01}}}}
    # ceres (identification from the whole current) costs 0.1-0.8 s per operation on a plant it cannot fit:
    # its cells are configs/robustness-ceres.yaml (the same plants, fewer devices, K = 30).

  comparisons:             # the report's question: where does R2R-IM lose its advantage over R2R-DM?
    - {im: nelder_mead, dm: r2r_dm}
    - {im: nelder_mead, dm: r2r_dm_sensor}
