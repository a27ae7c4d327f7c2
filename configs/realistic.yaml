# The realistic bundle of case study §11 on Monte Carlo device 3 of seed 1 under the `stops` mapping: the plant
# beyond the model (eddy currents, curved gap, a warming coil, an imperfect current sensor and driver, an
# impact sensor that hears, not measures). Runs in r2rd (`r2rd -c configs/realistic.yaml`) and in r2r-sim
# (`r2r-sim run --config configs/realistic.yaml --out DIR`). Keys: docs/config.md, "plant.effects".

device:
  seed: 1
  index: 3

mapping: stops

plant:
  effects:
    preset: realistic      # ε = 0.03, κ = 0.02, 1 mA noise + 12-bit ADC + 50 kHz filter, sensor gain 1.01,
                           # V_drop = 0.3 V, impact sensor σ_r = 0.1, σ_f = 0.01 m/s, the §11.3 temperature path
    # Any key overrides the preset, e.g.:
    # eddy: {epsilon: 0.05}
    # drift:
    #   steps: [{operation: 300, parameter: k_s, relative: -0.03}]

model:
  chain:                   # the bundle's sensor and driver as a datasheet gives them (docs/model.md, "The chain
    current_sensor: {gain: 1.01, cutoff: 50000}   # in the model"): N = 200, K = 600, v_c p50 14.0 -> 6.6 %,
    driver: {drop: 0.3}    # p90 18.3 -> 10.9 % of the uncontrolled (docs/results/chain.md); remove to compare

strategy:
  id: nelder_mead          # R2R-IM; r2r_dm for R2R-DM (it sees the impact sensor's reading, not the exact v_c)
  # Measured on the same bundle and devices (docs/strategies.md, "The measurement chain"): id: ceres with
  # model: {eddy: true} and options: {window: 4} tracks the position better (NRMSE_z p90 2.1 against 2.7 % at
  # K = 600) and lands softer early on, but its worst devices land harder over a long run (v_c p90 16.6 against
  # 9.2 %).

daemon:
  plant: sim
  sim:
    trigger: periodic
    rate: 20
