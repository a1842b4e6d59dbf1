"""The speed anchor, measured here: one explicit Euler step of tyssue on
a 3D monolayer of hexagonal-prism cells, at about the mesh sizes of `make bench`
(arguments 18 34 66 give 272, 1056 and 4160 cells against its 256, 1024, 4096).

A step is what one of our steps does at least: geometry update, the gradient
of surface tensions plus a cell-volume term (tyssue's volume is elastic, not a
hard constraint), and the move. Run with `make bench-tyssue` (it makes a
virtual environment with tyssue 1.1.0 under target/tyssue-venv); it prints,
per size, the cells, tyssue's vertices (apical and basal counted apart), and
the wall time per step. Not part of CI.

tyssue's pip package is pure Python and ships without its compiled CGAL
module; that module only serves collisions and spherical meshes, neither used
here, so an empty stand-in is registered when it is missing.
"""

import sys
import time
import types

try:
    import tyssue._mesh_generation  # noqa: F401
except ImportError:
    stand_in = types.ModuleType("tyssue._mesh_generation")
    stand_in.make_spherical = None
    sys.modules["tyssue._mesh_generation"] = stand_in

from tyssue import Monolayer, MonolayerGeometry, Sheet, config  # noqa: E402
from tyssue.dynamics import effectors, model_factory  # noqa: E402

DT = 0.001


def monolayer(n):
    sheet = Sheet.planar_sheet_3d("sheet", n, n, 1.0, 1.0)
    sheet.sanitize(trim_borders=True)
    mono = Monolayer.from_flat_sheet("mono", sheet, config.geometry.bulk_spec())
    MonolayerGeometry.update_all(mono)
    return mono


def seconds_per_step(mono, model, steps):
    coords = mono.coords
    for i in range(steps + 1):
        if i == 1:
            start = time.perf_counter()
        MonolayerGeometry.update_all(mono)
        grad = model.compute_gradient(mono)
        mono.vert_df[coords] -= DT * grad.loc[mono.vert_df.index].values
    return (time.perf_counter() - start) / steps


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [16, 32, 64]
    model = model_factory([effectors.SurfaceTension, effectors.CellVolumeElasticity])
    print("cells\tvertices\tsteps\tms_per_step\tus_per_vertex_step")
    for n in sizes:
        mono = monolayer(n)
        mono.update_specs(model.specs, reset=True)
        steps = min(50, max(3, int(2e5 / mono.Nv)))
        s = seconds_per_step(mono, model, steps)
        print(f"{mono.Nc}\t{mono.Nv}\t{steps}\t{s * 1e3:.1f}\t{s * 1e6 / mono.Nv:.2f}")


if __name__ == "__main__":
    main()
