#!/usr/bin/env python3
"""Does the previlli's in-plane order depend on the strain axis or on the
patch? The paper (§3c): previlli show "no preferred average
in-plane orientation".

    python3 tests/previlli_orientation.py OUT.csv

For Fig. 2a's previlli (uniaxial 27.75 %, σ = 0.2, β−α = 0, T = 1000) at every
patch size we have, per run the nematic order of the height field's local
wave direction and its projection on the strain axis,
S_x = order · cos(2 · orientation) (+order: waves along x, i.e. crests across
the strain as in the folds; −order: along the strain; 0 on average: no
preferred orientation), and per size the mean and standard error of S_x
and the order that randomly oriented features would show by chance,
1/√(bumps + pits) (the mean count of the size's runs).
"""
import csv
import math
import pathlib
import statistics
import sys

from tables import write_atomic

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCES = [
    "results/previlli_12",
    "results/calibration",
    "results/fig5a",
    "results/previlli_32",
    "results/previlli_48",
    "results/fig2a",
]


def main():
    out = pathlib.Path(sys.argv[1])
    sizes = {}
    for source in SOURCES:
        path = ROOT / source / "summary.csv"
        if not path.exists():
            continue
        for r in csv.DictReader(open(path)):
            if (r["status"], r["strain_mode"], r["sigma"], r["beta_minus_alpha"]) != ("done", "uniaxial-x", "0.2", "0"):
                continue
            if abs(float(r["eps_x"]) - 0.2775) > 1e-9 or float(r["duration"]) != 1000:
                continue
            order, angle = float(r["nematic_order"]), math.radians(float(r["orientation_deg"]))
            features = int(r["bumps"]) + int(r["pits"])
            sizes.setdefault(int(r["rows"]), []).append(
                (order, order * math.cos(2 * angle), r["label"], source, features)
            )
    lines = ["rows,runs,previlli,features_mean,chance_order,order_mean,s_x_mean,s_x_se,sources"]
    for n in sorted(sizes):
        runs = sizes[n]
        s = [r[1] for r in runs]
        se = statistics.stdev(s) / math.sqrt(len(s)) if len(s) > 1 else float("nan")
        features = statistics.fmean(r[4] for r in runs)
        lines.append(
            f"{n},{len(runs)},{sum(r[2] == 'previlli' for r in runs)},"
            f"{features:.1f},{1 / math.sqrt(features):.2f},"
            f"{statistics.fmean(r[0] for r in runs):.4f},{statistics.fmean(s):.4f},{se:.4f},"
            + " ".join(sorted({r[3] for r in runs}))
        )
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
