# The paper's Monte Carlo (case study §8-§9): N = 10 000 devices x K = 600 operations, R2R-IM (nelder_mead)
# and R2R-DM (r2r_dm) side by side on the same devices, mapping `paper`.
#   build/bin/r2r-sim montecarlo --config configs/paper.yaml --out OUT          (docs/results/paper)
# The physics and controller sections are the case study's defaults (as configs/nominal.yaml). `device` only
# gives the stops here: the Monte Carlo draws device i = device_rho(seed, i) (§8). Reference: docs/config.md.

device:                    # exactly one of: nominal: true | rho: {...} | seed: S (+ index: I)
  nominal: true            # ρ_nom of §2
  z_min: 0.0               # closed stop, m
  z_max: 1.0e-3            # open stop, m

timeline:                  # one operation (§5)
  t_p: 2.0e-3              # pre-flux duration, s
  T: 4.5e-3                # motion duration, s (reference landing at t_p + T)
  t_f: 8.0e-3              # window length, s (f_s * t_f samples)
  f_s: 100000              # sample rate, Hz
  margin: 0.2              # hold flux margin over the closed balance flux, 1
  margin_ramp: 0.5e-3      # duration of the margin's rise after t_p + T, s

mapping: paper             # stroke -> x1: paper (nominal R_g0, k_g) | stops (θ8, θ9 adapted), §4

supply:                    # driver limits; samples beyond are clipped and counted
  u_min: -48               # V
  u_max: 48                # V

pull_in:                   # the relay must close even when the soft landing failed (§5.4)
  rated_voltage: 30        # V
  max_duration: 20.0e-3    # simulator: rated voltage until held closed, at most this long, s
  driver_pulse: 10.0e-3    # real driver: fixed pulse after the window, s

plant:                     # the built-in simulated relay (§2)
  integrator: fast         # fast (RK4 on the sample grid) | cvode (SUNDIALS reference)
  substeps: 1              # fast: RK4 steps per sample period
  rtol: 1.0e-10            # cvode: relative tolerance
  contact:
    restitution: 0         # e, 1
    sticking_speed: 1.0e-3 # rebounds slower than this stick, m/s
    resolution: 1.0e-6     # departures from z_min within this are no take-off, m
    near_gap: 10.0e-6      # gap that defines t_near, m
  sensor:
    current_sigma: 0       # white current noise, A
    adc: false             # quantise the current
    adc_bits: 12           # bits over ±adc_range
    adc_range: 1.0         # A
    resistance_sigma: 0    # noise of the power-up R̂, Ω
    impact_sensor: true    # report v_c (R2R-DM needs it)
  noise_seed: 0            # S of the noise streams (§8)

strategy:                  # the adaptation law (§7)
  id: nelder_mead
  # adapted: [1, 2, 3, 4, 5, 6]   # default: θ1..θ6 (+ θ8, θ9 under mapping: stops)
  bounds: [0.5, 2.0]       # x_j = θ̂_j / θ_nom,j stays within, 1
  initial_step: 0.05       # simplex vertices 1 + step e_j, 1
  options: {}              # passed to the plugin verbatim

strategies:                # run side by side; each gets the output directory of its label
  - {id: nelder_mead}      # R2R-IM: J_IM = sum (i - y2_hat)^2 / f_s           -> r2r_im
  - {id: r2r_dm}           # R2R-DM: J_DM = v_c (largest impact speed)         -> r2r_dm
  # - {id: r2r_dm, options: {impact: first}}   # the other reading of R2R-DM     -> r2r_dm_first

montecarlo:                # r2r-sim montecarlo (docs/config.md, "montecarlo")
  devices: 10000           # N
  operations: 600          # K per device
  seed: 1                  # S: device i = device_rho(S, i), noise streams keyed by (S, i, operation)
  chunk_devices: 100       # devices per checkpoint record file
  threads: 0               # 0: every core
