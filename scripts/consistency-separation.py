#!/usr/bin/env python3
"""Per-device separation of the consistency verdict (docs/results/robustness/consistency.md): reads the
per-device lines of scripts/consistency-cells.sh's OUT/<cell>.txt and prints, per cell, how many devices land
hard (v_c above SOFT % of their own 30 V v_c at K) and how many of those the verdict and the J alarm raise, and
the same for the soft ones (false alarms), with the J alarm quiet ("at the floor") counted apart.
   scripts/consistency-separation.py OUT [SOFT]      (SOFT: 5)"""
import glob
import os
import re
import sys

out = sys.argv[1]
soft = float(sys.argv[2]) if len(sys.argv) > 2 else 5.0
line = re.compile(r"device (\d+): v_c ([\d.naN+-]+) %, NRMSE_z [\d.naN+-]+ %, J/J_noise [^,(]+( \(raised\))?"
                  r"( \(not converged\))?, theta_inconsistent (yes|no)")
print(f"| cell | hard (v_c > {soft:g} %) | verdict on hard | J alarm on hard | hard with J quiet | verdict on those "
      f"| soft | verdict on soft | J alarm on soft |")
print("|---|---|---|---|---|---|---|---|---|")
total = [0] * 8
for path in sorted(glob.glob(os.path.join(out, "*.txt"))):
    hard = v_hard = j_hard = quiet_hard = v_quiet_hard = n_soft = v_soft = j_soft = 0
    for text in open(path):
        m = line.search(text)
        if not m:
            continue
        v_c = float(m.group(2))
        j = m.group(3) is not None
        v = m.group(5) == "yes"
        if v_c > soft:
            hard += 1
            v_hard += v
            j_hard += j
            if not j:
                quiet_hard += 1
                v_quiet_hard += v
        else:
            n_soft += 1
            v_soft += v
            j_soft += j
    row = [hard, v_hard, j_hard, quiet_hard, v_quiet_hard, n_soft, v_soft, j_soft]
    total = [a + b for a, b in zip(total, row)]
    print("| " + os.path.basename(path)[:-4] + " | " + " | ".join(str(x) for x in row) + " |")
print("| all | " + " | ".join(str(x) for x in total) + " |")
