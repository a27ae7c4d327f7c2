#!/usr/bin/env python3
"""The model-adequacy alarm and the closed detector per cell of a robustness sweep, as a Markdown table.

usage: scripts/alarm-table.py OUT/cells.csv [J_FLOOR]

One row per cell and read k: the devices whose alarm is raised after operation k, J p50 over the J_noise the
alarm compares with (the plant's sensor noise, else the numerical floor J_FLOOR, default 1e-12 A^2 s:
`adequacy.numerical_floor`), and the closed detector's errors against the simulator's gap at operation k
(false closed, missed closed, no verdict). The sweep writes these columns into cells.csv
(docs/robustness.md).
"""
import csv
import sys


def main(path, floor):
    rows = list(csv.DictReader(open(path)))
    print("| cell | k | N | J p50 / J_noise | alarm raised | closed detector: false closed, missed, no verdict |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        n = int(r["devices"])
        j_noise = max(float(r["J_noise"] or 0.0), floor)
        ratio = float(r["J_p50"]) / j_noise
        print(f"| {r['cell']} | {r['k']} | {n} | {ratio:.3g} | {r['model_inadequate']} / {n} | "
              f"{r['false_closed']}, {r['missed_closed']}, {r['closed_unread']} |")


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    main(sys.argv[1], float(sys.argv[2]) if len(sys.argv) == 3 else 1e-12)
