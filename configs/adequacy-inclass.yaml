# The model-adequacy alarm's false-alarm count on the in-class plant (case study §11 "Model adequacy"): `stops`,
# the plant of §2, no sensor noise (J_noise is the numerical floor), ceres (which reaches the floor) and
# nelder_mead side by side, N = 200 devices x K = 600 operations.
#   build/bin/r2r-sim montecarlo --config configs/adequacy-inclass.yaml --out OUT
# configs/adequacy-paper.yaml is the same alarm on a plant outside the model class (§4).

mapping: stops

adequacy:
  factor: 10
  window: 50
  warmup: 100

strategies:
  - {id: ceres}
  - {id: nelder_mead}

montecarlo:
  devices: 200
  operations: 600
  seed: 1
  chunk_devices: 25
  threads: 0
