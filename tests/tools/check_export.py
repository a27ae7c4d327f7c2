#!/usr/bin/python3
"""Reads an `r2r-sim export` back the way a user would, with Debian's h5py and pandas, and checks it against the
run's other outputs. Usage: check_export.py RUN_DIR H5_FILE CSV_DIR. Prints what it checked; exit 1 on a mismatch.

- HDF5: the attributes (seed, N, K, config text, plant), per strategy the shapes (devices x operations), units;
- CSV: the same numbers as the HDF5 file (float32 round trip), the same flags;
- both against percentiles.csv: the p10..p90 across devices at every 10th operation, recomputed with numpy
  (Hyndman-Fan type 7 = numpy's 'linear', NaN ranked +inf), agree with what r2r-sim wrote;
- z_last of the worst device by NRMSE_z equals the z column of worst.csv.
"""
import json
import math
import os
import sys

import h5py
import numpy as np
import pandas as pd

run_dir, h5_path, csv_dir = sys.argv[1:4]
failures = []


def check(ok, what):
    print(("ok: " if ok else "FAILED: ") + what)
    if not ok:
        failures.append(what)


summary = json.load(open(os.path.join(run_dir, "summary.json")))
f = h5py.File(h5_path, "r")
check(f.attrs["format"] == "r2r-montecarlo-export/1", "format attribute")
check(int(f.attrs["seed"]) == summary["seed"], "seed attribute = summary.json's")
for a in ("seed", "devices_in_run", "operations", "devices_exported"):
    check(np.ndim(f.attrs[a]) == 0, a + " attribute is a scalar (%s)" % (f.attrs[a],))
check(int(f.attrs["operations"]) == summary["operations"], "operations attribute = K")
check("timeline:" in f.attrs["config"], "config attribute holds the config text")
check(f.attrs["plant"].startswith("plant:"), "plant attribute holds the config's plant section")
meta = json.loads(f.attrs["metadata"])
K = summary["operations"]
devices = int(f.attrs["devices_exported"])
check(devices == summary["devices"], "devices_exported = summary.json's devices")
t = f["t"][:]
for strategy in summary["strategies"]:
    label = strategy["label"]
    g = f[label]
    check(g.attrs["id"] == strategy["id"], label + ": id attribute")
    check(g["v_c"].shape == (devices, K), label + ": v_c is devices x operations %s" % (g["v_c"].shape,))
    check(g["v_c"].dtype == np.float32 and g["closed_in_window"].dtype == np.uint8, label + ": dtypes")
    check(g["v_c"].attrs["unit"] == "m/s" and g["J"].attrs["unit"] == "A^2*s", label + ": units")
    check(g["theta_true"].shape == (devices, 9), label + ": theta_true is devices x 9")
    check(g["z_last"].shape == (devices, len(t)), label + ": z_last is devices x samples")
    # Dimension scales: rows are devices, columns operations 1..K (z_last's columns the times /t).
    check(g["v_c"].dims[0][0].name == g["device"].name, label + ": v_c's rows are scaled by device")
    check(g["J"].dims[1][0].name == g["operation"].name, label + ": J's columns are scaled by operation")
    check(np.array_equal(g["operation"][:], np.arange(1, K + 1)), label + ": operation is 1..K")
    check(g["z_last"].dims[1][0].name == "/t", label + ": z_last's columns are scaled by /t")
    units = [u.decode() if isinstance(u, bytes) else u for u in g["theta_true"].attrs["units"]]
    check(len(units) == 9 and units[6] == "Ohm" and units[5] == "Wb", label + ": theta_true's units %s" % units)

    # The CSV export holds the same numbers.
    ops = pd.read_csv(os.path.join(csv_dir, label + ".csv"), float_precision="round_trip")
    check(len(ops) == devices * K, label + ".csv: one row per device and operation")
    dev = g["device"][:]
    metrics = [c for c in ops.columns if c not in ("device", "k") and c in g and g[c].dtype == np.float32]
    check(len(metrics) >= 6, label + ": metrics in both files: " + ", ".join(metrics))
    ops = ops.sort_values(["device", "k"])
    check(np.array_equal(ops["device"].to_numpy().reshape(devices, K)[:, 0], dev), label + ": same devices")
    for c in metrics + ["closed_in_window", "failure", "fallback", "clipped"]:
        a = ops[c].to_numpy(dtype=np.float64).reshape(devices, K).astype(g[c].dtype if c in metrics else np.float64)
        b = g[c][:].astype(a.dtype)
        check(np.array_equal(a, b, equal_nan=True), "%s: %s equal in CSV and HDF5" % (label, c))
    per_device = pd.read_csv(os.path.join(csv_dir, label + "_devices.csv"), float_precision="round_trip")
    check(np.array_equal(per_device["v_c_uncontrolled"].to_numpy(), g["v_c_uncontrolled"][:], equal_nan=True),
          label + ": v_c_uncontrolled equal in CSV and HDF5")

    # The percentiles r2r-sim reported, recomputed from the exported records.
    pct = pd.read_csv(os.path.join(run_dir, label, "percentiles.csv"), float_precision="round_trip")
    worst = 0.0
    for q, values in (("v_c", g["v_c"][:]), ("nrmse_z", g["nrmse_z"][:]),
                      ("v_c_rel", g["v_c"][:].astype(np.float64) / g["v_c_uncontrolled"][:][:, None])):
        for k in range(0, K, 10):
            x = values[:, k].astype(np.float64)
            x = np.where(np.isnan(x), np.inf, x)
            ours = np.percentile(x, [10, 25, 50, 75, 90], method="linear")
            theirs = pct.loc[k, [q + "_p10", q + "_p25", q + "_p50", q + "_p75", q + "_p90"]].to_numpy(dtype=np.float64)
            for a, b in zip(ours, theirs):
                if math.isinf(a) or math.isinf(b):
                    worst = max(worst, 0.0 if a == b else math.inf)
                else:
                    worst = max(worst, abs(a - b) / max(abs(b), 1e-300))
    check(worst < 1e-7, "%s: percentiles.csv recomputed from the export (largest relative difference %.2g)"
          % (label, worst))

    # worst.csv's z of the worst device by NRMSE_z is that device's z_last.
    w = pd.read_csv(os.path.join(run_dir, label, "worst.csv"), float_precision="round_trip")
    w = w[w.criterion == "nrmse_z"]
    i = int(np.where(dev == w.device.iloc[0])[0][0])
    check(np.array_equal(w.z.to_numpy(dtype=np.float32), g["z_last"][i, :]) and np.allclose(w.t.to_numpy(), t),
          label + ": worst.csv's z is z_last of device %d" % w.device.iloc[0])

print("check_export: %d failed" % len(failures))
sys.exit(1 if failures else 0)
