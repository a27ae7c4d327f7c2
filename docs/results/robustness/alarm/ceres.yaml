# The alarm's cells for ceres (docs/results/robustness/report.md, "The alarm and the closed detector per
# cell"): ceres with the model of §3 and with the extended model (θ10), 5 seed-1 devices, 45 operations, the alarm
# looking from operation 30 (ceres identifies within ~10) over a window of 10.
#   build/bin/r2r-sim robustness --config docs/results/robustness/alarm/ceres.yaml --out OUT --no-plot
#   scripts/alarm-table.py OUT/cells.csv
mapping: stops
plant:
  integrator: fast
  sensor:
    impact_sensor: true
adequacy:
  factor: 10
  window: 10
  warmup: 30
robustness:
  devices: 5
  operations: 45
  seed: 1
  chunk_devices: 1
  baseline: true
  soft_landing: 0.05
  effects:
  - name: eddy
    title: eddy currents
    axis: epsilon = R/R_e [1]
    key: plant.effects.eddy.epsilon
    values:
    - 0.02
    - 0.05
  - name: gap
    title: gap reluctance curvature
    axis: kappa [1]
    key: plant.effects.gap.kappa
    values:
    - 0.05
  - name: noise
    title: current noise
    axis: sigma [A]
    key: plant.sensor.current_sigma
    values:
    - 0.001
  - name: paper_noise
    title: paper-noise sensor
    axis: sigma [mA]
    points:
    - value: 0.5
      label: paper
      set:
        plant:
          sensor:
            current_sigma: 0.0005
            adc: true
            adc_bits: 12
  strategies:
  - label: ceres
    strategy:
      id: ceres
  - label: ceres_eddy
    strategy:
      id: ceres
    set:
      model:
        eddy: true
