"""Does the rosette timing move the answers?

Pairs the runs of two results folders of one plan that differ only in
`rosette_timing` (twin runs share their seed: the same initial noise and
tension streams), and prints per grid point (σ, β−α), over replicas: the
mean D_eff of each,
their difference against the replicas' own spread, the T1 counts (rosettes
formed, and those undoing a fresh T1), how many twins have the same label
and the same phase, and the ratio of their steps. Wall
times are left out: the twins may have run on other builds and loads.

    usage: python3 tests/rosette_timing_table.py EXACT_DIR NEAREST_DIR
"""

import csv
import statistics
import sys
from pathlib import Path


def runs(folder):
    with open(Path(folder) / "summary.csv") as f:
        return {r["seed"]: r for r in csv.DictReader(f) if r["status"] == "done"}


def mean(xs):
    return statistics.fmean(xs) if xs else float("nan")


def number(cell):
    """A cell's value; NaN where empty (no D_eff without `msd_from`)."""
    return float(cell) if cell else float("nan")


def main(exact_dir, nearest_dir):
    exact, nearest = runs(exact_dir), runs(nearest_dir)
    point = lambda s: (float(exact[s]["sigma"]), float(exact[s]["beta_minus_alpha"]))
    seeds = sorted(set(exact) & set(nearest), key=lambda s: (point(s), exact[s]["replica"]))
    if not seeds:
        sys.exit("no twin runs (same seed, both done)")
    by_sigma = {}
    for s in seeds:
        by_sigma.setdefault(point(s), []).append(s)
    print("sigma\tbeta_minus_alpha\truns\td_eff_exact\td_eff_nearest\tdiff\treplica_spread\tt1_exact\tt1_nearest\treversed_exact\treversed_nearest\tsame_label\tsame_phase\tlabels_exact\tlabels_nearest\tsteps_ratio")
    total = {"steps_e": 0, "steps_n": 0}
    same_label = same_phase = 0
    for (sigma, db), group in sorted(by_sigma.items()):
        d_e = [number(exact[s]["d_eff"]) for s in group]
        d_n = [number(nearest[s]["d_eff"]) for s in group]
        finite = [d for d in d_e + d_n if d == d]
        spread = statistics.stdev(finite) if len(finite) > 1 else float("nan")
        t1 = lambda rows, key: mean([float(rows[s][key]) for s in group])
        labels = lambda rows: "/".join(rows[s]["label"] for s in group)
        label_same = sum(exact[s]["label"] == nearest[s]["label"] for s in group)
        phase_same = sum(exact[s]["phase"] == nearest[s]["phase"] for s in group)
        same_label += label_same
        same_phase += phase_same
        steps_e = sum(int(exact[s]["steps"]) for s in group)
        steps_n = sum(int(nearest[s]["steps"]) for s in group)
        total["steps_e"] += steps_e
        total["steps_n"] += steps_n
        print(
            f"{sigma}\t{db}\t{len(group)}\t{mean(d_e):.3e}\t{mean(d_n):.3e}\t{mean(d_n) - mean(d_e):+.2e}\t{spread:.2e}"
            f"\t{t1(exact, 't1_merged'):.0f}\t{t1(nearest, 't1_merged'):.0f}"
            f"\t{t1(exact, 't1_reversed'):.0f}\t{t1(nearest, 't1_reversed'):.0f}"
            f"\t{label_same}/{len(group)}\t{phase_same}/{len(group)}\t{labels(exact)}\t{labels(nearest)}"
            f"\t{steps_n / steps_e:.3f}"
        )
    print(
        f"all\t\t{len(seeds)}\t\t\t\t\t\t\t\t\t{same_label}/{len(seeds)}\t{same_phase}/{len(seeds)}\t\t\t{total['steps_n'] / total['steps_e']:.3f}"
    )


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
