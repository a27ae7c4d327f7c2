# The realistic bundle of case study §11 (configs/realistic.yaml) under flux actuation: the driver closes a loop
# on the coil's flux linkage at f_s and r2r hands it the flat flux reference x3_ref with the feedforward
# (docs/model.md, "Flux actuation"). Runs in r2r-sim (`r2r-sim run --config configs/realistic-flux.yaml --out
# DIR`, `operate`, `montecarlo`, `sensitivity`) and in r2rd: its simulated relay runs the same loop, and with
# a driver it serves flux profiles to one whose hello says tracks_flux (docs/daemon.md, "Flux actuation").

device:
  seed: 1
  index: 3

mapping: stops

actuation: flux            # voltage (the default) | flux

plant:
  flux_loop:               # the simulated driver's loop (the defaults, written out)
    kp: 5.0e4              # 1/s: the flux error halves every sample (1 - kp/f_s = 0.5; tau = 14.4 us)
    ki: 0                  # 1/s^2: no integral (docs/model.md, "Flux actuation")
  effects:
    preset: realistic      # ε = 0.03, κ = 0.02, 1 mA noise + 12-bit ADC + 50 kHz filter, sensor gain 1.01,
                           # V_drop = 0.3 V, impact sensor σ_r = 0.1, σ_f = 0.01 m/s, the §11.3 temperature path

strategy:
  id: nelder_mead

