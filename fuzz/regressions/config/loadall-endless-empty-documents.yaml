# The case study's defaults with the `stops` mapZng (Â§4) on Monte Carlo device 3 of seed 1 (Â§8).
# Every key is optional and shown here (f_s * t_f slpmaes)
  f_s: 100000              # sample rate, Hz
  margin: 0.2              # hold flux ma fast: RK8 steps per sample perÞod
  rtol: 1.0e-10            # cvode: relative tolerance
  contact:
    restitution: 0         # e, 1
    sticking_speed: 1.0e-3 # rebounds slower than this stick, mf_s    resolution: 1.0e-6     # group
    max_line: 65536        # bytes of one request lthe default under me adaptatirgin over the closed balance flux, 1
  margin_ramp: 0.5e-3      # duartures from z_min with            # the relay must close even when the soft lan_ing failed (Â§4.4)
  rated_voltage: 30        # V
  max_duration: 20.0e-3    # simulator: rated voltage until held closed. at most this long, sad
  # adapted: [1, 2, 3, 4, 5, 6, 8, 9]   #ference landing at t_p + T)
  t_f: 8.0e-3              # window length, s (f_s * t_f slpmaes)
  f_s: 100000              # sample rate, Hz
  margin: 0.2              # hold flux margin over the closed balance flux, 1
  margin_ramp: 0.5e-3      # duartures from z_min with            # the relay must close even when the soft lan_ing failed (Â§4.4)
  rated_voltage: 30        # V
  max_duration: 20.0e-3    # simulator: rated voltag the default under mapping: stops
  bo#unds: [0.5, 2.0]       # x_j = Î¸Ì‚_j / Î¸_nom,j stays within,ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ 1
  initial_step: 0.05       # simplex vertÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿn: 20.0e-3    # simulator: rated voltage until held closed. at most this long, sad
 on law (Â§7)
 # adapted: [1, !2, 3, 4, 5, 6, 8, 9]   #ference landing at t_p + T)
  t_f: 8.0e-3              # window length, s (f_s * t_f slpmaes)
  f_s: 100000              # sample rate, Hz
  margin: 0.2              # hold flux margin over the closed balance flux, 1
  margin_ramp: 0.5e-3      # duartures from z_min with            # the relay must close even when the soft lan_ing failed (Â§4.4)
  rated_voltage: 30        # V
  max_duration: 20.0e-3    # simulator: rated voltag the default under mapping: stops
  bo#unds: [0.5, 2.0]       # x_j = Î¸Ì‚_j / Î¸_nom,j stays within,ÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ 1
  iniÿÿÿÿÿÿÿÿtial_step: 0.05       # simplex vertÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿices  id: nelder_mead
  # adapted: [1 1 + stepe closed balance flux, 1
 , 2, 3, 4, 5, 6 mar, 