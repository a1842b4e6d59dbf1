"""A polars and pandas user's reading of a quickstart's tables.

Reads summary.csv, diagram.csv, timeseries_all.csv and morphology_all.csv as
they are, checks their dtypes and row counts against the run folders, and
recomputes the diagram's majority labels with a group_by.

    usage: python check_tables.py RESULTS_DIR
"""

import json
import sys
from collections import Counter
from pathlib import Path

import pandas as pd
import polars as pl
from verdict import expect, fail

KEY = ["strain_mode", "alpha_plus_beta", "beta_minus_alpha", "sigma"]


def main(out):
    runs = sorted(p for p in (out / "runs").iterdir() if p.is_dir())
    # Seeds are unsigned 64-bit: polars must be told (seed_hex is for tools
    # without them).
    summary = pl.read_csv(out / "summary.csv", schema_overrides={"seed": pl.UInt64})
    diagram = pl.read_csv(out / "diagram.csv")
    series = pl.read_csv(out / "timeseries_all.csv", schema_overrides={"seed": pl.UInt64})
    shapes = pl.read_csv(out / "morphology_all.csv", schema_overrides={"seed": pl.UInt64})

    expect(summary.height == len(runs), f"summary has {summary.height} rows for {len(runs)} runs")
    for name, dtype in [
        ("run_id", pl.String),
        ("seed", pl.UInt64),
        ("replica", pl.Int64),
        ("rows", pl.Int64),
        ("sigma", pl.Float64),
        ("beta_minus_alpha", pl.Float64),
        ("wall_s", pl.Float64),
        ("steps", pl.Int64),
        ("delta_z_apical", pl.Float64),
        ("label", pl.String),
        ("phase", pl.String),
    ]:
        expect(summary.schema[name] == dtype, f"summary.{name} is {summary.schema[name]}, not {dtype}")
    # The hex seed says the same as the decimal one.
    decoded = series.select(pl.col("seed_hex").map_elements(lambda h: int(h, 16), return_dtype=pl.UInt64))
    expect((decoded["seed_hex"] == series["seed"]).all(), "seed_hex differs from seed")

    # One row per observation of each run, as its own timeseries.csv has.
    for run in runs:
        own = pl.read_csv(run / "timeseries.csv")
        mine = series.filter(pl.col("run_id") == run.name)
        expect(mine.height == own.height, f"{run.name}: {mine.height} rows, its own table {own.height}")
        expect(
            mine["delta_z_apical"].to_list() == own["delta_z_apical"].to_list(),
            f"{run.name}: δz_a differs from its own table",
        )
        params = json.loads((run / "params.json").read_text())
        expect(mine["sigma"].unique().to_list() == [params["params"]["sigma"]], f"{run.name}: σ differs")
    for name in ["t", "delta_z_apical", "energy", "energy_apical", "lx", "ly", "sigma"]:
        expect(series.schema[name] == pl.Float64, f"timeseries_all.{name} is {series.schema[name]}")
    for name in ["t1_merged", "rosettes", "replica"]:
        expect(series.schema[name] == pl.Int64, f"timeseries_all.{name} is {series.schema[name]}")

    # Fig. 2b's curve in one group_by: δz_a(t) per grid point, over replicas.
    curve = series.group_by(KEY + ["t"]).agg(pl.col("delta_z_apical").mean()).sort(KEY + ["t"])
    points = summary.select(KEY).unique().height
    steps = series.select("t").unique().height
    expect(curve.height == points * steps, f"δz_a(t): {curve.height} rows, {points} points × {steps} times")

    # The diagram's majority labels, recomputed.
    done = summary.filter(pl.col("status") == "done")
    majority = done.group_by(KEY).agg(pl.col("label"))
    recomputed = {}
    for row in majority.iter_rows(named=True):
        counts = Counter(row["label"]).most_common()
        if len(counts) == 1 or counts[0][1] > counts[1][1]:
            recomputed[tuple(row[k] for k in KEY)] = counts[0][0]
    expect(recomputed, "no grid point with a majority")
    for row in diagram.iter_rows(named=True):
        key = tuple(row[k] for k in KEY)
        if key in recomputed:
            expect(row["label"] == recomputed[key], f"{key}: diagram says {row['label']}, the runs {recomputed[key]}")
    expect(diagram.height == points, f"diagram has {diagram.height} rows for {points} grid points")

    # The morphology series ends where the run does, with the run's label.
    last = shapes.sort("t").group_by("run_id").agg(pl.col("label").last(), pl.col("t").last())
    joined = last.join(summary.select("run_id", "t_end", pl.col("label").alias("final")), on="run_id")
    expect(joined.height == len(runs), "a run without a morphology series")
    expect((joined["t"] == joined["t_end"]).all(), "a morphology series does not reach t_end")
    expect((joined["label"] == joined["final"]).all(), "the last morphology label differs from the run's")

    # pandas reads the same tables, the seed as unsigned 64-bit.
    frame = pd.read_csv(out / "timeseries_all.csv")
    expect(len(frame) == series.height, "pandas and polars disagree on timeseries_all.csv")
    expect(str(frame["seed"].dtype) in ("uint64", "int64"), f"pandas reads seed as {frame['seed'].dtype}")
    expect(
        [int(h, 16) for h in frame["seed_hex"]] == [int(s) for s in frame["seed"]],
        "pandas: seed_hex differs from seed",
    )
    by_point = frame.groupby(KEY)["run_id"].nunique()
    expect(int(by_point.sum()) == len(runs), "pandas: runs per grid point do not add up")

    print(
        f"check_tables: {len(runs)} runs, {series.height} time-series rows, {shapes.height} morphology rows, "
        f"{len(recomputed)} majority labels as in diagram.csv (polars {pl.__version__}, pandas {pd.__version__})"
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        fail("usage: check_tables.py RESULTS_DIR")
    main(Path(sys.argv[1]))
