# The part of configs/robustness.yaml run at N = 200 for docs/results/robustness: its effects eddy, gap, temperature,
# spring_step, sensor_gain (the other entries cut, nothing else changed).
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
    - name: temperature    # §11.3: the coil warms by delta_T over operations 1-200, holds to 400, cools by 600
      title: coil temperature drift
      axis: "peak delta_T [K]"
      read: [400]          # hot: the drift's worst; K = 600 is cold again
      points:
        - {value: 40, set: {plant: {effects: {drift: {temperature: [[1, 0], [200, 40], [400, 40], [600, 0]]}}}}}
    - name: spring_step    # §11.3: spring fatigue, a re-mounted device: k_s changes at operation 300
      title: step change of k_s at operation 300
      axis: "relative change of k_s [1]"
      read: [310]          # just after the step; K = 600: what adaptation recovered
      points:
        - {value: -0.03, label: down3pct, set: {plant: {effects: {drift: {steps: [{operation: 300, parameter: k_s, relative: -0.03}]}}}}}
    - name: sensor_gain    # §11.4
      title: current sensor gain
      axis: "sensor gain [1]"
      key: plant.effects.current_sensor.gain
      values: [0.98, 1.02]
      baseline_value: 1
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
