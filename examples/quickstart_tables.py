# %% [markdown]
# # A sweep's tables in polars and matplotlib
#
# Fig. 2b's δz_a(t) curves and the state diagram (Fig. 5a) drawn from a
# results folder's tables as they are: `timeseries_all.csv` (every run's
# time series under its parameters), `summary.csv` and `diagram.csv`.
# Cells are marked `# %%`: run them one by one in Jupyter or VS Code, or the
# whole file:
#
#     python examples/quickstart_tables.py results/quickstart --out figures
#
# It needs polars and matplotlib (`pip install -r tests/clients/requirements.txt`).

# %%
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import polars as pl

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("results", type=Path, nargs="?", default=Path("results/quickstart"))
parser.add_argument("--out", type=Path, default=Path("."))
args, _ = parser.parse_known_args()
args.out.mkdir(parents=True, exist_ok=True)

# Seeds are unsigned 64-bit integers (seed_hex has them as text).
series = pl.read_csv(args.results / "timeseries_all.csv", schema_overrides={"seed": pl.UInt64})
summary = pl.read_csv(args.results / "summary.csv", schema_overrides={"seed": pl.UInt64})
diagram = pl.read_csv(args.results / "diagram.csv")
series.head()

# %% [markdown]
# ## Fig. 2b: δz_a(t), averaged over replicas, per σ and β−α
#
# The paper's Fig. 2b shows the solid (σ = 0) runs: the tissue buckles
# when the compression passes its critical strain, sooner at larger β−α.

# %%
curves = (
    series.filter(pl.col("status") == "done")
    .group_by(["sigma", "beta_minus_alpha", "t"])
    .agg(pl.col("delta_z_apical").mean().alias("mean"), pl.col("delta_z_apical").std().alias("std"))
    .sort(["sigma", "beta_minus_alpha", "t"])
)
fig, ax = plt.subplots(figsize=(6, 4))
for (sigma, db), curve in curves.group_by(["sigma", "beta_minus_alpha"], maintain_order=True):
    style = "-" if sigma == 0 else "--"
    ax.plot(curve["t"], curve["mean"], style, label=f"σ = {sigma}, β−α = {db}")
duration = summary["duration"].drop_nulls().max()
if duration is not None:
    ax.axvline(duration, color="grey", lw=0.8, ls=":", label="end of compression")
ax.set_xlabel("t (τ_m)")
ax.set_ylabel("δz_a (apical height spread)")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(args.out / "delta_z.png", dpi=120)

# %% [markdown]
# ## The state diagram: majority label per grid point, phase as the marker

# %%
colours = {
    "flat": "#aaaaaa",
    "longitudinal": "#1f77b4",
    "herringbone": "#56b4e9",
    "labyrinth": "#009e73",
    "previlli": "#e69f00",
    "villi": "#d55e00",
}
fig, ax = plt.subplots(figsize=(5, 4))
for (label, phase), points in diagram.group_by(["label", "phase"], maintain_order=True):
    ax.scatter(
        points["sigma"],
        points["beta_minus_alpha"],
        s=140,
        c=colours.get(label, "black"),
        marker="o" if phase == "fluid" else "s",
        label=f"{label} ({phase})",
        edgecolors="black",
    )
ax.set_xlabel("σ (tension fluctuations)")
ax.set_ylabel("β − α (differential tension)")
ax.legend(fontsize=8, loc="best")
fig.tight_layout()
fig.savefig(args.out / "diagram.png", dpi=120)

# %% [markdown]
# ## The same majority from the runs, in one group_by

# %%
majority = (
    summary.filter(pl.col("status") == "done")
    .group_by(["strain_mode", "alpha_plus_beta", "beta_minus_alpha", "sigma"])
    .agg(pl.col("label").mode().first().alias("label"), pl.len().alias("runs"))
    .sort(["beta_minus_alpha", "sigma"])
)
print(majority)
print(f"wrote {args.out / 'delta_z.png'} and {args.out / 'diagram.png'}")
