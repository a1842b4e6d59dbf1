#!/usr/bin/env python3
"""Does the bumps' in-plane order depend on the strain axis or on the
patch? The paper: previlli show "no preferred average in-plane orientation"
(§3.2), and "the spatial distribution of the villi appears to be random and
unrelated to the direction of strain" (§3.3).

    python3 tests/bump_orientation.py OUT.csv [previlli|villi]

For Fig. 2a's previlli (uniaxial 27.75 %, σ = 0.2, β−α = 0, T = 1000), or its
villi (β−α = 0.8), at every patch size we have, per run the nematic order of
the height field's local wave direction and its projection on the strain
axis, S_x = order · cos(2 · orientation) (+order: waves along x, i.e. crests
across the strain as in the folds; −order: along the strain; 0 on average:
no preferred orientation), and per size the mean and standard error of S_x
and the band the mean S_x of randomly oriented features keeps by chance:
two standard deviations, 2/√(2 N R), N = bumps + pits (the mean count of the
size's runs), R runs (each feature's cos 2θ has variance ½).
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


# The point of Fig. 2a whose bumps are measured: (σ, β−α).
POINTS = {"previlli": ("0.2", "0"), "villi": ("0.2", "0.8")}


def main():
    out = pathlib.Path(sys.argv[1])
    which = sys.argv[2] if len(sys.argv) > 2 else "previlli"
    sigma, difference = POINTS[which]
    sizes = {}
    for source in SOURCES:
        path = ROOT / source / "summary.csv"
        if not path.exists():
            continue
        for r in csv.DictReader(open(path)):
            if (r["status"], r["strain_mode"], r["sigma"], r["beta_minus_alpha"]) != ("done", "uniaxial-x", sigma, difference):
                continue
            if abs(float(r["eps_x"]) - 0.2775) > 1e-9 or float(r["duration"]) != 1000:
                continue
            order, angle = float(r["nematic_order"]), math.radians(float(r["orientation_deg"]))
            features = int(r["bumps"]) + int(r["pits"])
            sizes.setdefault(int(r["rows"]), []).append(
                (order, order * math.cos(2 * angle), r["label"], source, features)
            )
    lines = [f"rows,runs,{which},features_mean,chance_band,order_mean,s_x_mean,s_x_se,sources"]
    for n in sorted(sizes):
        runs = sizes[n]
        s = [r[1] for r in runs]
        se = statistics.stdev(s) / math.sqrt(len(s)) if len(s) > 1 else float("nan")
        features = statistics.fmean(r[4] for r in runs)
        lines.append(
            f"{n},{len(runs)},{sum(r[2] == which for r in runs)},"
            f"{features:.1f},{2 / math.sqrt(2 * features * len(runs)):.2f},"
            f"{statistics.fmean(r[0] for r in runs):.4f},{statistics.fmean(s):.4f},{se:.4f},"
            + " ".join(sorted({r[3] for r in runs}))
        )
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
