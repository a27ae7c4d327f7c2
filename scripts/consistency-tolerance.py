#!/usr/bin/env python3
"""What another adequacy.consistency_tolerance would have made of a run of scripts/consistency-cells.sh
(docs/results/robustness/consistency.md): from each device's state at K (the window's median deviations of θ̂5,
θ̂6, θ̂8 and the reading model's spread), whether max_j |dev_j| > spread_j + tolerance, counted over the in-class
cells (no effect: `baseline`, `noise_1mA_adc`), the 12-bit ADC cell, the hard landings (v_c > 5 %) with the J
alarm quiet, and the soft landings. The end state only: the verdict's hysteresis and its history are left out.
   scripts/consistency-tolerance.py OUT..."""
import glob
import os
import re
import sys

pat = re.compile(r"v_c ([\d.]+) %.*J/J_noise [^,( ]+( \(raised\))?.*dev5 ([-+\d.nan]+) % dev6 ([-+\d.nan]+) % "
                 r"dev8 ([-+\d.nan]+) % .*\(allowed ([\d.]+)/([\d.]+)/([\d.]+) %")
print("| run | tolerance | in class raised | 12-bit ADC raised | hard landing, J quiet: raised | soft landing: raised |")
print("|---|---|---|---|---|---|")
for out in sys.argv[1:]:
    for t in [0.05, 0.08, 0.1, 0.15, 0.2]:
        c = {"class": [0, 0], "adc": [0, 0], "hit": [0, 0], "soft": [0, 0]}
        for path in glob.glob(os.path.join(out, "*.txt")):
            cell = os.path.basename(path)[:-4].split("+")[0]
            for line in open(path):
                m = pat.search(line)
                if not m:
                    continue
                v_c, j = float(m.group(1)), m.group(2) is not None
                dev = [abs(float(m.group(i))) / 100 for i in (3, 4, 5)]
                spread = [float(m.group(i)) / 100 - 0.1 for i in (6, 7, 8)]  # the run's allowance less its 0.1
                r = any(d > s + t for d, s in zip(dev, spread))
                keys = []
                if cell in ("baseline", "noise_1mA_adc"):
                    keys.append("class")
                if cell == "adc_12bit":
                    keys.append("adc")
                if v_c > 5 and not j:
                    keys.append("hit")
                if v_c <= 5:
                    keys.append("soft")
                for k in keys:
                    c[k][0] += r
                    c[k][1] += 1
        print(f"| {os.path.basename(out)} | {t:g} | " + " | ".join(f"{c[k][0]}/{c[k][1]}" for k in
                                                               ("class", "adc", "hit", "soft")) + " |")
