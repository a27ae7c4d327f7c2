# The extended model (case study §11, θ10 = 1/R_e, the eddy loop) on the `stops` mapping, with the model-adequacy
# alarm reported: R2R-IM adapting θ10 next to R2R-IM with θ10 fixed at 0 (the model of §3), on the same devices.
#   build/bin/r2r-sim montecarlo --config configs/extended-stops.yaml --out OUT
# On the plant of §2 (no eddy loop) both must reach the same figures; on a plant with eddy currents (the
# robustness sweep's `plant.effects`) only the first is inside the model class. Reference: docs/config.md.

mapping: stops

model:                     # the controller's model (§3, §11)
  eddy: true               # θ10 joins the model and the default adapted list
  theta10_nominal: 0       # S: no eddy loop assumed at operation 1
  theta10_scale: 1.0e-3    # S per unit of x10 = θ̂10/scale (1/(20 R_nom): one unit is about ε = 0.05)
  theta10_bounds: [0, 4]   # units
  theta10_step: 1          # units

adequacy:                  # the model-adequacy alarm (§11); present, so summary.json reports its counts
  factor: 10               # inadequate when the window's lowest J exceeds factor x J_noise
  window: 50               # operations
  warmup: 100              # operations

strategies:
  - {id: nelder_mead}                                 # θ1..θ6, θ8, θ9, θ10          -> r2r_im
  - {id: nelder_mead, adapted: [1, 2, 3, 4, 5, 6, 8, 9]}  # θ10 = 0 fixed (§3)         -> r2r_im_2

montecarlo:
  devices: 100
  operations: 600
  seed: 1
  chunk_devices: 25
  threads: 0
