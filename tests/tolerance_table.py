"""Run time against error of the volume tolerance (`make tolerance-study`).

For each twin pair of results folders (the same plan at the default volume
tolerance, 1e-10, and at 1e-8; twin runs share their seed), prints per
setting: wall time and steps (means over replicas), the buckling time (first
δz_a ≥ 0.3, log-linear between samples) and its largest relative difference,
the fold count (equal in every replica?), the largest final vertex distance
(`sweep compare`), D_eff and the T1 count with their mean relative
differences, and the largest |V − 1| of the final states.
"""

import csv
import math
import subprocess
import sys
from pathlib import Path

SWEEP = "./target/release/sweep"
BUCKLED = 0.3


def rows(folder):
    with open(folder / "summary.csv") as f:
        return {r["replica"]: r for r in csv.DictReader(f) if r["status"] == "done"}


def buckling_time(series_path):
    with open(series_path) as f:
        pts = [(float(r["t"]), float(r["delta_z_apical"])) for r in csv.DictReader(f)]
    for (t0, z0), (t1, z1) in zip(pts, pts[1:]):
        if z0 < BUCKLED <= z1:
            if z0 <= 0:
                return t1
            u = (math.log(BUCKLED) - math.log(z0)) / (math.log(z1) - math.log(z0))
            return t0 + u * (t1 - t0)
    return None


def num(r, key):
    try:
        return float(r[key])
    except (KeyError, ValueError):
        return None


def rel(a, b):
    return None if a is None or b in (None, 0) else abs(a - b) / abs(b)


def fmt(x, spec=".3g"):
    return "" if x is None else format(x, spec)


def compare(default, loose):
    ref, new = rows(default), rows(loose)
    out = {}
    for name, r in (("1e-10", ref), ("1e-8", new)):
        out[name] = {
            "wall": sum(num(x, "wall_s") for x in r.values()) / len(r),
            "steps": sum(num(x, "steps") for x in r.values()) / len(r),
            "volume": max(num(x, "max_volume_error") for x in r.values()),
        }
    buck, dist, d_eff, t1, folds = [], [], [], [], []
    for rep, a in ref.items():
        b = new[rep]
        ra = default / "runs" / a["run_id"]
        rb = loose / "runs" / b["run_id"]
        ta, tb = buckling_time(ra / "timeseries.csv"), buckling_time(rb / "timeseries.csv")
        buck.append(rel(tb, ta))
        folds.append((num(a, "folds_x"), num(a, "folds_y")) == (num(b, "folds_x"), num(b, "folds_y")))
        d_eff.append(rel(num(b, "d_eff"), num(a, "d_eff")))
        t1.append(rel(num(b, "t1_merged"), num(a, "t1_merged")))
        cmp = subprocess.run(
            [SWEEP, "compare", str(rb / "final.state.json"), str(ra / "final.state.json")],
            capture_output=True,
            text=True,
        )
        if cmp.returncode == 0:
            dist.append(float(cmp.stdout))
    known = lambda v: [x for x in v if x is not None]
    mean = lambda v: sum(known(v)) / len(known(v)) if known(v) else None
    return out, {
        "buckling": max(known(buck), default=None),
        "folds": all(folds),
        "distance": max(dist, default=None),
        "d_eff": mean(d_eff),
        "t1": mean(t1),
    }


def main():
    print("scene\ttolerance\twall_s\tsteps\tmax_volume_error\tbuckling_rel\tfolds_equal\tmax_distance\td_eff_rel\tt1_rel")
    for scene in sys.argv[1:] or ["tolerance_buckling", "tolerance_fluid"]:
        default, loose = Path("results") / scene, Path("results") / f"{scene}_loose"
        runs, diff = compare(default, loose)
        for tol, r in runs.items():
            cols = [fmt(r["wall"]), fmt(r["steps"], ".0f"), fmt(r["volume"], ".1e")]
            if tol == "1e-8":
                cols += [fmt(diff["buckling"]), str(diff["folds"]), fmt(diff["distance"]), fmt(diff["d_eff"]), fmt(diff["t1"])]
            print("\t".join([scene, tol] + cols))


if __name__ == "__main__":
    main()
