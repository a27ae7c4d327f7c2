# The part of configs/robustness-ceres.yaml run for docs/results/robustness: its effects eddy, gap, sensor_gain
# (the other entries cut, nothing else changed).
# The robustness sweep of case study §11 for `ceres` (R2R-IM identifying θ from the whole current residual):
# the plants of configs/robustness.yaml but the drift (keep the lists the same), on fewer devices and for fewer
# operations, because on a plant outside the model class ceres refits at every operation (0.1-0.8 s each, one
# thread) where nelder_mead costs ~0.15 ms.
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
    - name: sensor_gain    # §11.4
      title: current sensor gain
      axis: "sensor gain [1]"
      key: plant.effects.current_sensor.gain
      values: [0.98, 1.02]
      baseline_value: 1
  strategies:
    - label: ceres         # R2R-IM: identification from the whole current (Ceres)
      strategy: {id: ceres}
