# The robustness sweep of configs/robustness.yaml for the model-adequacy alarm and the closed detector
# (docs/results/robustness/report.md, "The alarm and the closed detector per cell"): Nelder–Mead only, every
# effect, plus the paper-noise sensor of §9 as a cell; the alarm at its defaults (section `adequacy` absent).
#   build/bin/r2r-sim robustness --config docs/results/robustness/alarm/nelder-mead.yaml --out OUT --no-plot
#   scripts/alarm-table.py OUT/cells.csv
mapping: stops
plant:
  integrator: fast
  sensor:
    impact_sensor: true
robustness:
  devices: 200
  operations: 600
  seed: 1
  chunk_devices: 20
  baseline: true
  soft_landing: 0.05
  effects:
  - name: eddy
    title: eddy currents
    axis: epsilon = R/R_e [1]
    key: plant.effects.eddy.epsilon
    values:
    - 0.01
    - 0.02
    - 0.05
    - 0.1
  - name: gap
    title: gap reluctance curvature
    axis: kappa [1]
    key: plant.effects.gap.kappa
    values:
    - 0.02
    - 0.05
    - 0.1
  - name: temperature
    title: coil temperature drift
    axis: peak delta_T [K]
    read:
    - 400
    points:
    - value: 40
      set:
        plant:
          effects:
            drift:
              temperature:
              - - 1
                - 0
              - - 200
                - 40
              - - 400
                - 40
              - - 600
                - 0
  - name: spring_step
    title: step change of k_s at operation 300
    axis: relative change of k_s [1]
    read:
    - 310
    points:
    - value: -0.03
      label: down3pct
      set:
        plant:
          effects:
            drift:
              steps:
              - operation: 300
                parameter: k_s
                relative: -0.03
  - name: sensor_gain
    title: current sensor gain
    axis: sensor gain [1]
    key: plant.effects.current_sensor.gain
    values:
    - 0.98
    - 1.02
    baseline_value: 1
  - name: sensor_offset
    title: current sensor offset
    axis: offset [A]
    key: plant.effects.current_sensor.offset
    values:
    - 0.002
  - name: noise
    title: current noise
    axis: sigma [A]
    key: plant.sensor.current_sigma
    values:
    - 0.001
  - name: adc
    title: current ADC
    axis: ADC step [mA]
    points:
    - value: 0.488
      label: 12bit
      set:
        plant:
          sensor:
            adc: true
            adc_bits: 12
  - name: filter
    title: anti-alias filter
    axis: 1/(2 pi f_c) [us]
    points:
    - value: 3.18
      label: 50kHz
      set:
        plant:
          effects:
            current_sensor:
              cutoff: 50000
    - value: 7.96
      label: 20kHz
      set:
        plant:
          effects:
            current_sensor:
              cutoff: 20000
  - name: delay
    title: current sensor delay
    axis: delay [samples]
    key: plant.effects.current_sensor.delay
    values:
    - 1
  - name: driver_gain
    title: driver gain
    axis: driver gain [1]
    key: plant.effects.driver.gain
    values:
    - 0.98
    baseline_value: 1
  - name: drop
    title: driver voltage drop
    axis: V_drop [V]
    key: plant.effects.driver.drop
    values:
    - 0.5
  - name: lag
    title: driver lag
    axis: tau_u [s]
    key: plant.effects.driver.lag
    values:
    - 5.0e-06
  - name: restitution
    title: restitution
    axis: e [1]
    key: plant.contact.restitution
    values:
    - 0.3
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
  bundles:
  - name: realistic
    title: realistic bundle
    read:
    - 400
    set:
      plant:
        effects:
          preset: realistic
  strategies:
  - label: nelder_mead
    strategy:
      id: nelder_mead
