#!/usr/bin/env python3
"""Fold coarsening after the compression (§3.1: "As may be anticipated, the
dynamics involves fold coarsening; here we collect and report tissue shape
right after compression time T").

    python3 tests/fold_coarsening.py OUT.csv [FOLDER]

From the runs of FOLDER (default results/fold_coarsening: σ = 0, 64 × 64,
compressed over T = 250, then held), their folds across x (`folds_x` of
each run's `morphology.csv`, the classifier's crest count) and the
dominant wavelength, per β−α and time: the runs' mean and standard
deviation.
"""
import csv
import pathlib
import statistics
import sys

from tables import write_atomic

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    out = pathlib.Path(sys.argv[1])
    folder = ROOT / (sys.argv[2] if len(sys.argv) > 2 else "results/fold_coarsening")
    series = {}
    with open(folder / "summary.csv") as f:
        for run in csv.DictReader(f):
            if run["status"] != "done":
                continue
            with open(folder / "runs" / run["run_id"] / "morphology.csv") as g:
                for row in csv.DictReader(g):
                    key = (float(run["beta_minus_alpha"]), float(row["t"]))
                    series.setdefault(key, []).append(row)
    lines = ["beta_minus_alpha,t,runs,folds_mean,folds_sd,wavelength_mean,wavelength_sd"]
    for db, t in sorted(series):
        rows = series[(db, t)]
        folds = [float(r["folds_x"]) for r in rows]
        waves = [float(r["dominant_wavelength"]) for r in rows]
        sd = lambda v: statistics.stdev(v) if len(v) > 1 else 0.0
        lines.append(
            f"{db:g},{t:g},{len(rows)},{statistics.fmean(folds):.4f},{sd(folds):.4f},"
            f"{statistics.fmean(waves):.4f},{sd(waves):.4f}"
        )
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
