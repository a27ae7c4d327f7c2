# The model-adequacy alarm on a plant outside the model class (case study §4, §11 "Model adequacy"): `paper`
# maps the stroke with the nominal stops, so no θ̂ makes J vanish; nelder_mead, no sensor noise,
# N = 200 devices x K = 600 operations.
#   build/bin/r2r-sim montecarlo --config configs/adequacy-paper.yaml --out OUT
# The in-class counterpart is configs/adequacy-inclass.yaml. Reference: docs/config.md ("adequacy").

mapping: paper

adequacy:
  factor: 10
  window: 50
  warmup: 100

strategies:
  - {id: nelder_mead}

montecarlo:
  devices: 200
  operations: 600
  seed: 1
  chunk_devices: 25
  threads: 0
