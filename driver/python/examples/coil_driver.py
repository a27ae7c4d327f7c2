#!/usr/bin/python3
"""A complete relay driver in Python on a simulated coil (R in series with a constant L; no armature).

    coil_driver.py SOCKET [--operations N] [--spool DIR] [--flux]

Voltage actuation plays each profile; with --flux (r2rd's `actuation: flux`) it runs the flux loop of
docs/driver-protocol.md: u_k = clip(u_ff,k + K_p (x3_ref,k − λ̂_k)), λ̂ by the documented trapezoid. Exit 0 when
N operations are acknowledged, 3 when r2rd refuses the driver."""
import argparse
import math
import sys

import r2r_driver

F_S, SAMPLES, R, L, K_P = 100e3, 800, 50.0, 0.08, 5e4
H = 1.0 / F_S
A = math.exp(-R * H / L)


def step(i, u):  # the coil under u for one sample period (exact for a zero-order hold)
    return i * A + (u / R) * (1.0 - A)


def settled_R(u_hold, i):  # R̂ = u_hold / i_ss on the settled current (20 time constants, 64 samples)
    for _ in range(int(20 * L / R * F_S)):
        i = step(i, u_hold)
    total = 0.0
    for _ in range(64):
        i = step(i, u_hold)
        total += i
    return u_hold / (total / 64) if u_hold > 0 else math.nan


def play(p, rails):
    i, cur, applied, clipped = 0.0, [], [], 0
    lam_done, v_prev, hist = 0.0, 0.0, []  # Λ of the completed intervals, v_{k−1}, sampled currents
    for k in range(p.samples):
        cur.append(i)  # i(t_k+): sampled just after u_k is applied (no eddy currents: = i(t_k))
        u = p.u[k]
        if p.flux:
            if k >= 1:  # λ̂_k: the interval ending at t_k with its end current extrapolated
                i_end = hist[-1] if k == 1 else 2.0 * hist[-1] - hist[-2]
                lam = lam_done + H * v_prev - p.R_hat * H * 0.5 * (hist[-1] + i_end)
            else:
                lam = 0.0
            u = u + K_P * (p.x3_ref[k] - lam)
            if u < rails[0] or u > rails[1]:
                u, clipped = min(max(u, rails[0]), rails[1]), clipped + 1
            if k >= 1:  # Λ_k: the interval ending at t_k, now that i_k is known (trapezoid)
                lam_done += H * v_prev - p.R_hat * H * 0.5 * (hist[-1] + i)
            hist.append(i)
            v_prev = u
        applied.append(u)
        i = step(i, u)
    if p.pull_in:
        for _ in range(int(p.pull_in_duration * F_S)):
            i = step(i, p.pull_in_voltage)
    return cur, applied, clipped, settled_R(applied[-1], i)


def main():
    a = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    a.add_argument("socket")
    a.add_argument("--operations", type=int, default=10)
    a.add_argument("--spool")
    a.add_argument("--flux", action="store_true", help="claim a flux loop (tracks_flux)")
    o = a.parse_args()
    caps = r2r_driver.TRACKS_FLUX if o.flux else 0
    with r2r_driver.Driver(o.socket, "python-coil-driver", F_S, SAMPLES, power_up_R_hat=R, capabilities=caps,
                           spool_dir=o.spool) as d:
        try:
            while d.stats()["acknowledged"] < o.operations:
                s = d.stats()
                if s["acknowledged"] + s["unacked"] >= o.operations:
                    d.poll(0.1)  # the last acks
                    continue
                p = d.request(timeout=5.0)
                if p is None:
                    continue
                w = d.welcome() or {}
                rails = (w.get("u_min", -48.0), w.get("u_max", 48.0)) if w.get("has_limits") else (-48.0, 48.0)
                cur, applied, clipped, R_hat = play(p, rails)
                d.capture(p, cur, R_hat=R_hat, u=applied if p.flux else None, clipped=clipped)
        except r2r_driver.Refused as e:
            print("coil_driver.py: refused: %s" % e, file=sys.stderr)
            return 3
        print("coil_driver.py: %(acknowledged)d acknowledged, %(replayed)d replayed" % d.stats(), file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
