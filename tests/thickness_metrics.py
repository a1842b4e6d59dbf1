#!/usr/bin/env python3
"""Candidate measures of Fig. 3b's thickness modulation on a results folder's
final states: which one gives the paper's "≈ 10 % at β−α = 0 to
≈ 25 % at β−α = 0.8"?

    python3 tests/thickness_metrics.py RESULTS_DIR OUT.csv

reads each done run's cells.csv (x, y, apical height z, thickness modulation
ρ = (h − h0)/h0) and, for the uniaxial folds (crests along y, the wave along
x), writes per β−α the mean and standard deviation over the runs of:
- crest_minus_groove: ρ of the top tenth of the cells by height less the
  bottom tenth's (epimorph's Fig. 3b number);
- profile_range: max − min of ρ(x), the profile across the folds (cells
  binned along x in bins of ≈ 0.5, averaged along y);
- mode_k, mode_2k: peak-to-peak (twice the amplitude) of ρ(x)'s Fourier
  component at the folds' own wavenumber (the strongest of z(x)) and at twice
  it; at β−α = 0 crests and grooves are alike, so a modulation there can
  only be at 2k;
- rho_mean: the mean ρ, the uniform thickening;
- profile_max: the largest ρ of the profile, the thickest tissue against h0;
- cell_range: the 5th to 95th percentile of the cells' ρ.
"""
import csv
import json
import math
import pathlib
import statistics
import sys

from tables import write_atomic


def fourier(values, m):
    n = len(values)
    re = sum(v * math.cos(2 * math.pi * m * j / n) for j, v in enumerate(values))
    im = sum(v * math.sin(2 * math.pi * m * j / n) for j, v in enumerate(values))
    return 2 * math.hypot(re, im) / n


def percentile(sorted_values, q):
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]


def run_metrics(run):
    params = json.loads((run / "params.json").read_text())
    strain = params["params"]["strain"]
    state = json.loads((run / "final.state.json").read_text())
    lx = state["box0"]["lx"] * (1 - strain["eps"])
    cells = list(csv.DictReader(open(run / "cells.csv")))
    x = [float(c["x"]) % lx for c in cells]
    z = [float(c["z"]) for c in cells]
    rho = [float(c["thickness_modulation"]) for c in cells]
    bins = max(8, round(lx / 0.5))
    sums = [[0.0, 0.0, 0] for _ in range(bins)]
    for xi, zi, ri in zip(x, z, rho):
        b = min(bins - 1, int(xi / lx * bins))
        sums[b][0] += zi
        sums[b][1] += ri
        sums[b][2] += 1
    zp = [s[0] / s[2] for s in sums if s[2]]
    rp = [s[1] / s[2] for s in sums if s[2]]
    mean_z = sum(zp) / len(zp)
    m = max(range(1, len(zp) // 2), key=lambda k: fourier([v - mean_z for v in zp], k))
    by_height = sorted(zip(z, rho))
    tenth = len(by_height) // 10
    top = statistics.fmean(r for _, r in by_height[-tenth:])
    bottom = statistics.fmean(r for _, r in by_height[:tenth])
    ordered = sorted(rho)
    mean_r = statistics.fmean(rp)
    return {
        "beta_minus_alpha": round(params["params"]["beta"] - params["params"]["alpha"], 6),
        "folds": m,
        "crest_minus_groove": top - bottom,
        "profile_range": max(rp) - min(rp),
        "mode_k": 2 * fourier([v - mean_r for v in rp], m),
        "mode_2k": 2 * fourier([v - mean_r for v in rp], 2 * m) if 2 * m < len(rp) / 2 else float("nan"),
        "rho_mean": statistics.fmean(rho),
        "profile_max": max(rp),
        "cell_range": percentile(ordered, 0.95) - percentile(ordered, 0.05),
    }


def main():
    folder, out = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    rows = []
    for run in sorted((folder / "runs").iterdir()):
        status = json.loads((run / "status.json").read_text())
        if status.get("status") == "done" and (run / "cells.csv").exists():
            rows.append(run_metrics(run))
    names = ["crest_minus_groove", "profile_range", "mode_k", "mode_2k", "rho_mean", "profile_max", "cell_range"]
    groups = {}
    for r in rows:
        groups.setdefault(r["beta_minus_alpha"], []).append(r)
    header = ["beta_minus_alpha", "runs", "folds_mean"]
    for n in names:
        header += [f"{n}_mean", f"{n}_sd"]
    lines = [",".join(header)]
    for b in sorted(groups):
        g = groups[b]
        cells = [f"{b:g}", str(len(g)), f"{statistics.fmean(r['folds'] for r in g):.4g}"]
        for n in names:
            v = [r[n] for r in g]
            cells += [f"{statistics.fmean(v):.6g}", f"{statistics.stdev(v) if len(v) > 1 else 0:.6g}"]
        lines.append(",".join(cells))
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
