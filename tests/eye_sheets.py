"""The blind sheets behind crates/classify/tests/data/eye_labels.csv.

Cuts every tile out of the committed height-map montages named below, drops
its title (which holds the rules' label), shuffles the tiles with a fixed seed
and draws them 16 to a sheet, numbered; the numbers are the `tile` column of
eye_labels.csv. The calibration and validation labels were given by eye from
the first set's sheets before the rules of version 5 were run on any state;
the held-out ones from the `heldout` set's sheets (negative β−α and
parameters no other plan uses), with crypts and precrypts offered, before
the rules of version 6 were run on them. The `folds` set (calibration of the
fold bands at 24 × 24 to 64 × 64) and the `sequential` and `sizes` sets
(held out: sequential compression at 64 × 64; 12 × 12 and 32 × 32 patches)
are the runs' own height maps, their titles cut off (the runs must be there:
run their plans first), labelled before the rules of version 7 were set on,
or judged on, them; so is the `tension` set (held out: α+β = 2.5), labelled
before the rules of version 7 were run on it.

A top view of the apical surface hides a crypt narrower than its depth (its
constricted apical faces line the tube), so the held-out states are drawn
again from their `scene.json` (`held-out-surfaces`; `fresh` and `small` for
the plans labelled so only): per state, both surfaces' height maps in one
colour scale (up is the apical side) and two sections through the cell of
the largest apical excursion, along x and along y, to scale in the plane;
the two surfaces are drawn a mean cell height apart, measured vertically, so
a steep fold looks thicker than it is. Such a label's `montage` names the
scene and its `tile` the state's number on its set's sheets.

    python3 tests/eye_sheets.py OUT_DIR [SET]
    SET: first (the default), heldout, folds, sequential, sizes, tension,
    held-out-surfaces, fresh or small
    (needs pandas, matplotlib and, for the surfaces, numpy and scipy)
"""

import json
import random
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

# (sweep, montage, strain mode, replica); tiles are 360 px, titles 30 px.
MONTAGES = [
    ("fig5a", "montage-isotropic.png", "isotropic", 0),
    ("fig5a", "montage-uniaxial-x.png", "uniaxial-x", 0),
    ("fig5a", "montage-isotropic-replica1.png", "isotropic", 1),
    ("fig5a", "montage-uniaxial-x-replica1.png", "uniaxial-x", 1),
    ("fig2a", "montage-uniaxial-x.png", "uniaxial-x", 0),
    ("fig4a", "montage-isotropic.png", "isotropic", 0),
    ("fig4bc", "montage-sequential.png", "sequential", 0),
    ("fig5b", "montage-none.png", "none", 0),
    ("fig5de", "montage-none.png", "none", 0),
    ("fig5de_small", "montage-none.png", "none", 0),
    ("calibration", "montage-isotropic.png", "isotropic", 0),
    ("calibration", "montage-uniaxial-x.png", "uniaxial-x", 0),
    ("herringbone_small", "montage-sequential.png", "sequential", 0),
]
# A montage of a sweep of several α+β is one per α+β (`-apbA`): those name it.
HELDOUT = [
    ("crypts", "montage-uniaxial-x.png", "uniaxial-x", 0),
    ("heldout", "montage-uniaxial-x-apb1.png", "uniaxial-x", 0, 1.0),
    ("heldout", "montage-uniaxial-x-apb2.png", "uniaxial-x", 0, 2.0),
    ("heldout", "montage-uniaxial-x-apb3.png", "uniaxial-x", 0, 3.0),
    ("heldout", "montage-uniaxial-y-apb2.png", "uniaxial-y", 0, 2.0),
    ("heldout", "montage-isotropic-apb2.png", "isotropic", 0, 2.0),
    ("heldout", "montage-isotropic-apb3.png", "isotropic", 0, 3.0),
]
# Sweeps whose every run's height map (height.png, title 28 px) is a tile.
RUN_MAPS = {
    "folds": ["folds_24", "folds_32", "folds_48", "folds_64"],
    "sequential": ["heldout_sequential"],
    "sizes": ["heldout_12", "heldout_32"],
    "tension": ["heldout_25"],
}
# Sweeps whose every run is drawn from its scene: both surfaces and sections.
SURFACES = {
    "held-out-surfaces": [
        "crypts",
        "heldout",
        "heldout_sequential",
        "heldout_12",
        "heldout_32",
        "heldout_25",
    ],
    "fresh": ["heldout_175", "heldout_40"],
    "small": ["heldout_16"],
}
TILE, TITLE, MAP_TITLE, PER_SHEET = 360, 30, 28, 16
STATES_PER_SURFACE_SHEET = 6
SEEDS = {
    "first": 22,
    "heldout": 23,
    "folds": 24,
    "sequential": 25,
    "sizes": 26,
    "tension": 27,
    "held-out-surfaces": 28,
    "fresh": 29,
    "small": 30,
}


def tiles(results, montages, seed):
    out = []
    for sweep, png, mode, replica, *apb in montages:
        d = pd.read_csv(results / sweep / "summary.csv")
        d = d[(d.replica == replica) & (d.strain_mode == mode)]
        if apb:
            d = d[d.alpha_plus_beta == apb[0]]
        sigmas = sorted(d.sigma.unique())
        differences = sorted(d.beta_minus_alpha.unique())
        img = mpimg.imread(results / sweep / png)
        for _, r in d[d.status == "done"].iterrows():
            i, j = differences.index(r.beta_minus_alpha), sigmas.index(r.sigma)
            out.append(
                dict(
                    sweep=sweep,
                    run_id=r.run_id,
                    montage=f"results/{sweep}/{png}",
                    montage_row=i,
                    montage_column=j,
                    img=img[i * TILE + TITLE : (i + 1) * TILE, j * TILE : (j + 1) * TILE],
                )
            )
    random.Random(seed).shuffle(out)
    return out


def done_runs(results, sweeps, seed, file, read):
    """Every done run of `sweeps`, shuffled: its file `file` and what `read`
    takes from it (and from the run's summary row)."""
    out = []
    for sweep in sweeps:
        d = pd.read_csv(results / sweep / "summary.csv")
        for _, r in d[d.status == "done"].sort_values("run_id").iterrows():
            path = f"results/{sweep}/runs/{r.run_id}/{file}"
            out.append(
                dict(
                    sweep=sweep,
                    run_id=r.run_id,
                    montage=path,
                    montage_row=0,
                    montage_column=0,
                    **read(results.parent / path, r),
                )
            )
    random.Random(seed).shuffle(out)
    return out


def run_maps(results, sweeps, seed):
    return done_runs(
        results, sweeps, seed, "height.png", lambda p, _: dict(img=mpimg.imread(p)[MAP_TITLE:])
    )


def scene_states(results, sweeps, seed):
    return done_runs(
        results,
        sweeps,
        seed,
        "scene.json",
        lambda p, r: dict(scene=json.loads(p.read_text()), height=r.mean_height),
    )


def height_map(x, y, z, lx, ly, pixels=160):
    """The heights on a grid over the periodic box (rows along y), linear
    between cells."""
    import numpy as np
    from scipy.interpolate import griddata

    shifts = [(i * lx, j * ly) for i in (-1, 0, 1) for j in (-1, 0, 1)]
    px = np.concatenate([x + a for a, _ in shifts])
    py = np.concatenate([y + b for _, b in shifts])
    pz = np.tile(z, len(shifts))
    n = max(2, round(pixels * lx / max(lx, ly)))
    m = max(2, round(pixels * ly / max(lx, ly)))
    gx, gy = np.meshgrid((np.arange(n) + 0.5) * lx / n, (np.arange(m) + 0.5) * ly / m)
    return griddata((px, py), pz, (gx, gy), method="linear")


def section(ax, apical, basal, lx, ly, height, at, axis):
    """The tissue cut through the grid point `at` along `axis` (0: x, 1: y):
    both surfaces' heights on the cut, to scale, the apical surface on top."""
    import numpy as np

    i, j = at
    za, zb = (apical[i, :], basal[i, :]) if axis == 0 else (apical[:, j], basal[:, j])
    span = (lx, ly)[axis]
    s = (np.arange(len(za)) + 0.5) * span / len(za)
    top, bottom = za + 0.5 * height, zb - 0.5 * height
    ax.fill_between(s, bottom, top, color="0.85")
    ax.plot(s, top, color="tab:red", lw=1.5)
    ax.plot(s, bottom, color="tab:blue", lw=1.5)
    ax.set_xlim(0, span)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.tick_params(labelsize=7)


def surface_sheets(states, out_dir):
    import numpy as np

    per = STATES_PER_SURFACE_SHEET
    for s in range(0, len(states), per):
        fig, axs = plt.subplots(per, 4, figsize=(16, 3.3 * per))
        for k in range(per):
            row = axs[k]
            for ax in row:
                ax.axis("off")
            if s + k >= len(states):
                continue
            st = states[s + k]
            sc = st["scene"]
            c = np.array(sc["cells"], dtype=float)
            lx, ly = sc["lx"], sc["ly"]
            apical = height_map(c[:, 0], c[:, 1], c[:, 2], lx, ly)
            basal = height_map(c[:, 3], c[:, 4], c[:, 5], lx, ly)
            v = max(np.nanmax(np.abs(apical)), np.nanmax(np.abs(basal)), 1e-9)
            for ax, field, name in ((row[0], apical, "apical"), (row[1], basal, "basal")):
                ax.imshow(
                    field, origin="lower", cmap="viridis", vmin=-v, vmax=v, extent=(0, lx, 0, ly)
                )
                ax.set_title(f"#{s + k} {name} (±{v:.1f})", fontsize=12)
            # The cut runs through the largest apical excursion.
            at = np.unravel_index(np.nanargmax(np.abs(apical)), apical.shape)
            for ax, axis, name in ((row[2], 0, "x"), (row[3], 1, "y")):
                ax.axis("on")
                section(ax, apical, basal, lx, ly, st["height"], at, axis)
                ax.set_title(f"#{s + k} section along {name}", fontsize=12)
        fig.tight_layout()
        fig.savefig(out_dir / f"sheet{s // per:02d}.png", dpi=60)
        plt.close(fig)
    return len(range(0, len(states), per))


def main():
    root = Path(__file__).resolve().parent.parent
    out_dir = Path(sys.argv[1])
    which = sys.argv[2] if len(sys.argv) > 2 else "first"
    out_dir.mkdir(parents=True, exist_ok=True)
    if which in SURFACES:
        states = scene_states(root / "results", SURFACES[which], SEEDS[which])
        sheets = surface_sheets(states, out_dir)
        key = pd.DataFrame(
            [{k: v for k, v in t.items() if k not in ("scene", "height")} for t in states]
        )
        key.index.name = "tile"
        key.to_csv(out_dir / "key.csv")
        print(f"{len(states)} states, {sheets} sheets in {out_dir}")
        return
    if which in RUN_MAPS:
        all_tiles = run_maps(root / "results", RUN_MAPS[which], SEEDS[which])
    else:
        montages = HELDOUT if which == "heldout" else MONTAGES
        all_tiles = tiles(root / "results", montages, SEEDS[which])
    for s in range(0, len(all_tiles), PER_SHEET):
        fig, axs = plt.subplots(4, 4, figsize=(16, 16))
        for k, ax in enumerate(axs.flat):
            ax.axis("off")
            if s + k < len(all_tiles):
                ax.imshow(all_tiles[s + k]["img"])
                ax.set_title(f"#{s + k}", fontsize=16)
        fig.tight_layout()
        fig.savefig(out_dir / f"sheet{s // PER_SHEET:02d}.png", dpi=60)
        plt.close(fig)
    key = pd.DataFrame([{k: v for k, v in t.items() if k != "img"} for t in all_tiles])
    key.index.name = "tile"
    key.to_csv(out_dir / "key.csv")
    print(f"{len(all_tiles)} tiles, {len(range(0, len(all_tiles), PER_SHEET))} sheets in {out_dir}")


if __name__ == "__main__":
    main()
