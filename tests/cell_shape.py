#!/usr/bin/env python3
"""The cells' width-to-height ratio of the flat tissue against α+β (paper §2.1:
α+β = 2 gives "the cell width-to-height ratio of about 0.5"; smaller α+β
squamous cells, larger columnar).

    python3 tests/cell_shape.py OUT.csv

From the σ* protocol's flat, pinned 8 × 8 runs at each α+β (every σ; the
flat tissue's cells barely change with it): a cell of volume 1 and height h
is a hexagonal prism of area a = 1/h, whose width across its flats is
√(2a/√3); per α+β the runs' mean ratio and its standard deviation.
"""
import csv
import math
import pathlib
import statistics
import sys

from tables import write_atomic

ROOT = pathlib.Path(__file__).resolve().parent.parent
SOURCES = {
    1.0: "results/sigma_star_8_nearest_ab1",
    1.5: "results/sigma_star_8_nearest_ab1_5",
    2.0: "results/sigma_star_8_nearest_ab2",
    2.5: "results/sigma_star_8_nearest_ab2_5",
    3.0: "results/sigma_star_8_nearest_ab3",
}


def main():
    out = pathlib.Path(sys.argv[1])
    lines = ["alpha_plus_beta,runs,mean_height,width_to_height,width_to_height_sd,source"]
    for apb, source in SOURCES.items():
        ratios, heights = [], []
        for r in csv.DictReader(open(ROOT / source / "summary.csv")):
            if r["status"] != "done":
                continue
            h = float(r["mean_height"])
            heights.append(h)
            ratios.append(math.sqrt(2 / (math.sqrt(3) * h)) / h)
        lines.append(
            f"{apb},{len(ratios)},{statistics.fmean(heights):.4f},"
            f"{statistics.fmean(ratios):.4f},{statistics.stdev(ratios):.4f},{source}"
        )
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
