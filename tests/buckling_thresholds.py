"""Buckling time against the δz_a threshold that defines it, for sweeps of
the Fig. 2b scene: for each sweep and β−α, the first time the runs' mean
δz_a(t) (`delta_z.csv`, written by `classify buckling`) reaches each
threshold, linear between samples as `classify buckling` does per run at 0.3.
The mean curve is used because older sweeps keep only it.

    python3 tests/buckling_thresholds.py fig2b fig2b_random_direction > OUT.csv
"""
import csv
import sys
from pathlib import Path

THRESHOLDS = [0.05, 0.1, 0.2, 0.3, 0.5]


def crossing(samples, level):
    for k, (t, z) in enumerate(samples):
        if z >= level:
            if k == 0:
                return t
            t0, z0 = samples[k - 1]
            return t0 + (level - z0) / (z - z0) * (t - t0)
    return None


def main(sweeps):
    out = csv.writer(sys.stdout, lineterminator="\n")
    out.writerow(["sweep", "beta_minus_alpha", "threshold", "t_mean_curve"])
    for sweep in sweeps:
        curves = {}
        for row in csv.DictReader(open(Path("results") / sweep / "delta_z.csv")):
            curves.setdefault(float(row["beta_minus_alpha"]), []).append(
                (float(row["t"]), float(row["mean"]))
            )
        for b in sorted(curves):
            # Past the initial relaxation (δz_a falls from the noise first).
            samples = [(t, z) for t, z in curves[b] if t >= 50]
            for level in THRESHOLDS:
                t = crossing(samples, level)
                out.writerow([sweep, b, level, "" if t is None else f"{t:.1f}"])


if __name__ == "__main__":
    main(sys.argv[1:])
