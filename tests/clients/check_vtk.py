"""ParaView's reading of a run's files: every .vtp of RUN_DIR/paraview (and
the run.pvd over them) read back with VTK, the library ParaView is built on.

Counts points, triangles and cells against the state the file was written
from (`sweep inspect` of it, given as JSON), and measures each cell's volume
with vtkMassProperties and each face's area with vtkCellSizeFilter, as
ParaView's filters do: they must equal the model's own (the file's
`volume [l^3]` and `face_area [l^2]` arrays) within 1e-9.

    usage: python check_vtk.py RUN_DIR INSPECT_JSON
"""

import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import vtk
from verdict import expect, fail
from vtk.util.numpy_support import vtk_to_numpy

TOLERANCE = 1e-9


def read(path):
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    expect(reader.GetErrorCode() == 0, f"{path}: VTK could not read it")
    return reader.GetOutput()


def cell_volumes(poly, cells):
    """Each cell's volume as vtkMassProperties measures its closed surface."""
    ids = vtk_to_numpy(poly.GetCellData().GetArray("cell"))
    volumes = []
    for c in range(cells):
        pick = vtk.vtkThreshold()
        pick.SetInputData(poly)
        pick.SetInputArrayToProcess(0, 0, 0, vtk.vtkDataObject.FIELD_ASSOCIATION_CELLS, "cell")
        pick.SetLowerThreshold(c - 0.5)
        pick.SetUpperThreshold(c + 0.5)
        surface = vtk.vtkGeometryFilter()
        surface.SetInputConnection(pick.GetOutputPort())
        mass = vtk.vtkMassProperties()
        mass.SetInputConnection(surface.GetOutputPort())
        mass.Update()
        volumes.append(mass.GetVolume())
        expect((ids == c).sum() > 0, f"cell {c} has no triangles")
    return volumes


def main(run_dir, inspect_path):
    state = json.loads(Path(inspect_path).read_text())
    folder = run_dir / "paraview"
    collection = ET.parse(folder / "run.pvd").getroot()
    frames = [d.attrib for d in collection.iter("DataSet")]
    expect(frames, "run.pvd lists no data set")
    times = [float(f["timestep"]) for f in frames]
    expect(times == sorted(times), "run.pvd's times are not in order")
    for f in frames:
        expect((folder / f["file"]).exists(), f"run.pvd names {f['file']}, which is not there")

    # The last frame is the final state, the one inspected.
    last = read(folder / frames[-1]["file"])
    n_cells = state["n_cells"]
    sides = [int(n) for n, count in state["sides"].items() for _ in range(count)]
    expect(len(sides) == n_cells, "the inspection's sides do not count its cells")
    # A cell of n sides: 2n ring points and n + 2 face centroids; 6n triangles.
    expect(last.GetNumberOfPoints() == sum(3 * n + 2 for n in sides), f"{last.GetNumberOfPoints()} points")
    expect(last.GetNumberOfPolys() == sum(6 * n for n in sides), f"{last.GetNumberOfPolys()} triangles")
    expect(last.GetNumberOfCells() == last.GetNumberOfPolys(), "cells other than triangles")
    data = last.GetCellData()
    model_volume = vtk_to_numpy(data.GetArray("volume [l^3]"))
    ids = vtk_to_numpy(data.GetArray("cell"))
    expect(len(set(ids.tolist())) == n_cells, "the file's cells are not the state's")

    volumes = cell_volumes(last, n_cells)
    worst = 0.0
    for c, v in enumerate(volumes):
        model = model_volume[ids == c][0]
        worst = max(worst, abs(v - model))
    expect(worst < TOLERANCE, f"a volume differs from the model's by {worst:.3e}")
    expect(abs(sum(volumes) - n_cells) < 1e-6 * n_cells, f"the volumes add to {sum(volumes)}, not {n_cells}")
    expect(
        abs(min(volumes) - state["min_volume"]) < TOLERANCE and abs(max(volumes) - state["max_volume"]) < TOLERANCE,
        f"volumes {min(volumes)}..{max(volumes)}, the state's {state['min_volume']}..{state['max_volume']}",
    )

    sizes = vtk.vtkCellSizeFilter()
    sizes.SetInputData(last)
    sizes.Update()
    areas = vtk_to_numpy(sizes.GetOutput().GetCellData().GetArray("Area"))
    faces = vtk_to_numpy(data.GetArray("face"))
    model_area = vtk_to_numpy(data.GetArray("face_area [l^2]"))
    sums = {}
    for c, f, a in zip(ids.tolist(), faces.tolist(), areas.tolist()):
        sums[(c, f)] = sums.get((c, f), 0.0) + a
    first = {}
    for c, f, a in zip(ids.tolist(), faces.tolist(), model_area.tolist()):
        first.setdefault((c, f), a)
    worst_area = max(abs(sums[k] - first[k]) for k in sums)
    expect(worst_area < TOLERANCE, f"a face area differs from the model's by {worst_area:.3e}")

    # Every other frame reads too, with the same cells.
    for f in frames[:-1]:
        poly = read(folder / f["file"])
        expect(poly.GetNumberOfPolys() > 0, f"{f['file']} is empty")
        cells = set(vtk_to_numpy(poly.GetCellData().GetArray("cell")).tolist())
        expect(len(cells) == n_cells, f"{f['file']}: {len(cells)} cells")

    print(
        f"check_vtk: {len(frames)} frames read by VTK {vtk.vtkVersion.GetVTKVersion()}; "
        f"{n_cells} cells, volumes within {worst:.1e} and face areas within {worst_area:.1e} of the model's"
    )


if __name__ == "__main__":
    if len(sys.argv) != 3:
        fail("usage: check_vtk.py RUN_DIR INSPECT_JSON")
    main(Path(sys.argv[1]), sys.argv[2])
