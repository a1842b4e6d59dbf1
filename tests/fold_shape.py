#!/usr/bin/env python3
"""How much the solid folds' shape depends on β−α (§3.1: the σ = 0 fold
morphologies "do not seem to be very sensitive to the apico-basal
differential tension"; §3.4: the labyrinth's "detailed shape of the folds
depends only slightly on the apico-basal differential tension").

    python3 tests/fold_shape.py OUT.csv

From Fig. 5a's σ = 0 runs (24 × 24, 2 replicas a point), per strain and
β−α: the roughness (the apical heights' r.m.s., the folds' amplitude) and the
dominant wavelength, their means and standard deviations over the runs, and
the roughness against its mean at β−α = 0.
"""
import csv
import pathlib
import statistics
import sys

from tables import write_atomic

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCE = "results/fig5a/summary.csv"


def main():
    out = pathlib.Path(sys.argv[1])
    with open(ROOT / SOURCE) as f:
        rows = [r for r in csv.DictReader(f) if r["status"] == "done" and float(r["sigma"]) == 0]
    points = {}
    for r in rows:
        points.setdefault((r["strain_mode"], float(r["beta_minus_alpha"])), []).append(r)
    lines = [
        "strain_mode,beta_minus_alpha,runs,labels,roughness,roughness_sd,"
        "dominant_wavelength,dominant_wavelength_sd,roughness_to_flat_differential"
    ]
    for strain, db in sorted(points):
        runs = points[(strain, db)]
        base = statistics.fmean(float(r["roughness"]) for r in points[(strain, 0.0)])
        cells = [strain, f"{db:g}", str(len(runs)), " ".join(sorted({r["label"] for r in runs}))]
        for column in ["roughness", "dominant_wavelength"]:
            values = [float(r[column]) for r in runs]
            cells += [f"{statistics.fmean(values):.6g}", f"{statistics.stdev(values):.6g}"]
        roughness = statistics.fmean(float(r["roughness"]) for r in runs)
        cells.append(f"{roughness / base:.6g}")
        lines.append(",".join(cells))
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
