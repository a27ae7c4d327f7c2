#!/usr/bin/env python3
"""The tables of docs/results/robustness/report.md ("Adaptation beyond the model") from the outputs of
scripts/adaptation-beyond-model.sh OUT: p50/p90 of v_c (relative to the device's own 30 V activation) and NRMSE_z
at operation K per run and strategy, and the recovery after the k_s step.
    scripts/adaptation-beyond-model-table.py OUT"""
import csv
import json
import os
import sys


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def at(rs, k):
    return next(r for r in rs if int(r["k"]) == k)


def pct(x):
    return f"{100 * float(x):.3g} %"


def labels(run):
    return [l for l in sorted(os.listdir(run)) if os.path.isfile(os.path.join(run, l, "percentiles.csv"))]


def main(out):
    print("| plant | strategy (label) | K | v_c rel. p50 | p90 | NRMSE_z p50 | p90 | fallbacks at K |")
    print("|---|---|---|---|---|---|---|---|")
    for eps in ("0.02", "0.05", "0.1"):
        for kind in ("ceres", "nm"):
            run = os.path.join(out, f"{kind}-eddy-{eps}")
            if not os.path.isdir(run):
                continue
            summary = json.load(open(os.path.join(run, "summary.json")))
            for label in labels(run):
                rs = rows(os.path.join(run, label, "percentiles.csv"))
                last = rs[-1]
                strat = next((s for s in summary.get("strategies", []) if s.get("label") == label), {})
                fb = strat.get("fallbacks_at_K", "")
                print(f"| ε = {eps} | {label} | {last['k']} | {pct(last['v_c_rel_p50'])} | "
                      f"{pct(last['v_c_rel_p90'])} | {float(last['nrmse_z_p50']):.3g} | {float(last['nrmse_z_p90']):.3g} | {fb} |")
    run = os.path.join(out, "recovery")
    if os.path.isdir(run):
        print()
        print("| strategy (label) | p50 NRMSE_z at 299 | at 300 | worst after | operations until ≤ 1.5× | p50 at 600 |")
        print("|---|---|---|---|---|---|")
        for label in labels(run):
            rs = rows(os.path.join(run, label, "percentiles.csv"))
            pre = float(at(rs, 299)["nrmse_z_p50"])
            after = [(int(r["k"]), float(r["nrmse_z_p50"])) for r in rs if int(r["k"]) >= 300]
            back = next((k for k, v in after if v <= 1.5 * pre), None)
            worst = max(v for _, v in after)
            print(f"| {label} | {pre:.3g} | {after[0][1]:.3g} | {worst:.3g} | "
                  f"{'never' if back is None else back - 300} | {after[-1][1]:.3g} |")
    for case in ("paper-3", "stops-3", "paper-10"):
        f = os.path.join(out, f"spurious-restarts-{case}.txt")
        if os.path.isfile(f):
            counts = [int(l.split()[1]) for l in open(f) if l.strip()]
            print(f"\nspurious restarts, {case} (mapping-restart_factor): {sum(counts)} on "
                  f"{sum(1 for c in counts if c)} of {len(counts)} devices")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
