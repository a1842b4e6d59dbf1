#!/usr/bin/env python3
"""Shapes the paper describes in words, measured on final states.

    python3 tests/cell_geometry.py OUT.csv FOLDER...

Per run of the folders (their `final.state.json`, kept where the runs were
made; the committed folders keep only the runs' records):
- crest and groove cells (the tenth of cells highest and lowest by apical
  centroid) and their basal-to-apical area ratio a_b/a_a: the basal
  constrictions of crest cells (Fig. 3a, present at β−α = 0.8, absent at 0).
  Every fold wedges its cells; the constriction the paper means is the
  asymmetry, the crests' a_b/a_a over the grooves' a_a/a_b (the product of
  the two ratios): 1 where crests and grooves are mirror images, as at
  β−α = 0, below 1 where the crests' basal sides are narrower;
- the protrusions: cells above the mean height by half the heights' r.m.s.
  (bumps; below it, pits), joined where they share a vertex; per feature its
  peaks (cells highest among those within two rings, on heights averaged
  over each cell and its neighbours), its height above the mean (largest
  cell) and its width (the diameter of a disc of its cells' projected
  apical area): the previlli's "doublets or triplets" (§3.2: the peaks per
  fused feature, and the share of fused features with two or three), the
  villi "taller and more tubular" (§4);
- self-overlap: faces (fans about their centroids) of cells that share no
  vertex and intersect, apical and basal apart ("only on the basal (inner)
  side", §2.4);
- basal spikes: cells whose basal area is under a tenth of the flat
  tissue's (§3.3: "the basal sides of many cells at the tips are very small
  or even vanish"), and under the penalty's threshold A0 (0.3 of it), and
  the share of the former among the tallest quarter of cells.
Then, per patch size and parameter point (σ, β−α, penalty), the runs' mean
and standard deviation of each.
"""
import csv
import json
import math
import pathlib
import statistics
import sys

from tables import write_atomic

ROOT = pathlib.Path(__file__).resolve().parent.parent
# A basal face "very small or even vanished" (§3.3): under a tenth of the
# flat tissue's; the penalty's own threshold A0 (0.3 of it) is the other
# candidate (REPRODUCTION.md: definitions chosen after the comparison).
SPIKE_AREA = 0.1
PENALTY_AREA = 0.3
# Crest and groove cells: this fraction of cells at either end of the heights.
CREST_FRACTION = 0.1
# A protrusion: cells beyond the mean height by this many r.m.s. heights.
FEATURE_LEVEL = 0.5


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def norm(a):
    return math.sqrt(dot(a, a))


def centroid(points):
    n = len(points)
    return tuple(sum(p[k] for p in points) / n for k in range(3))


def fan(points):
    """The triangles of a face about its centroid."""
    c = centroid(points)
    return [(c, points[i], points[(i + 1) % len(points)]) for i in range(len(points))]


def area(points):
    return sum(norm(cross(sub(b, a), sub(c, a))) / 2 for a, b, c in fan(points))


def projected_area(points):
    s = 0.0
    for i, p in enumerate(points):
        q = points[(i + 1) % len(points)]
        s += p[0] * q[1] - q[0] * p[1]
    return abs(s) / 2


def segment_hits(p, q, tri):
    """Whether segment pq crosses triangle tri (Möller–Trumbore)."""
    a, b, c = tri
    d = sub(q, p)
    e1, e2 = sub(b, a), sub(c, a)
    h = cross(d, e2)
    det = dot(e1, h)
    if abs(det) < 1e-14:
        return False
    s = sub(p, a)
    u = dot(s, h) / det
    if u < 0 or u > 1:
        return False
    qv = cross(s, e1)
    v = dot(d, qv) / det
    if v < 0 or u + v > 1:
        return False
    t = dot(e2, qv) / det
    return 0 <= t <= 1


def triangles_cross(t1, t2):
    edges = lambda t: [(t[i], t[(i + 1) % 3]) for i in range(3)]
    return any(segment_hits(p, q, t2) for p, q in edges(t1)) or any(
        segment_hits(p, q, t1) for p, q in edges(t2)
    )


class State:
    def __init__(self, path):
        d = json.loads(path.read_text())
        tissue = d["tissue"]
        self.lx, self.ly = tissue["bbox"]["lx"], tissue["bbox"]["ly"]
        ab = d["params"]["alpha"] + d["params"]["beta"]
        self.h0 = (math.sqrt(3) / 2) ** (-1 / 3) * ab ** (2 / 3)
        apical, basal = tissue["apical"], tissue["basal"]
        self.rings = tissue["cells"]
        self.apical, self.basal = [], []
        for ring in self.rings:
            first = apical[ring[0]]
            a_ring, b_ring = [], []
            for v in ring:
                p = apical[v]
                dx = p[0] - first[0] - self.lx * round((p[0] - first[0]) / self.lx)
                dy = p[1] - first[1] - self.ly * round((p[1] - first[1]) / self.ly)
                a = (first[0] + dx, first[1] + dy, p[2])
                lateral = sub(basal[v], p)
                a_ring.append(a)
                b_ring.append((a[0] + lateral[0], a[1] + lateral[1], a[2] + lateral[2]))
            self.apical.append(a_ring)
            self.basal.append(b_ring)
        by_vertex = {}
        for i, ring in enumerate(self.rings):
            for v in ring:
                by_vertex.setdefault(v, set()).add(i)
        self.neighbours = [set() for _ in self.rings]
        for cells in by_vertex.values():
            for i in cells:
                self.neighbours[i] |= cells - {i}
        self.z = [centroid(r)[2] for r in self.apical]

    def image(self, points, towards):
        """`points` shifted by whole boxes next to the point `towards`."""
        c = centroid(points)
        sx = self.lx * round((towards[0] - c[0]) / self.lx)
        sy = self.ly * round((towards[1] - c[1]) / self.ly)
        return [(p[0] + sx, p[1] + sy, p[2]) for p in points]

    def overlapping_cells(self, faces):
        """Cells whose face crosses the face of a cell sharing no vertex."""
        size = 2.0
        grid = {}
        centres = [centroid(f) for f in faces]
        for i, c in enumerate(centres):
            key = (math.floor(c[0] / size), math.floor(c[1] / size))
            grid.setdefault(key, []).append(i)
        nx, ny = math.ceil(self.lx / size), math.ceil(self.ly / size)
        reach = 1 + math.ceil(max(self.radius(f) for f in faces) * 2 / size)
        hit = set()
        for i, c in enumerate(centres):
            kx, ky = math.floor(c[0] / size), math.floor(c[1] / size)
            seen = set()
            for ox in range(-reach, reach + 1):
                for oy in range(-reach, reach + 1):
                    for j in grid.get(((kx + ox) % nx, (ky + oy) % ny), []):
                        if j <= i or j in seen or j in self.neighbours[i]:
                            continue
                        seen.add(j)
                        other = self.image(faces[j], c)
                        if norm(sub(centroid(other), c)[:2] + (0,)) > self.radius(faces[i]) + self.radius(other):
                            continue
                        if any(triangles_cross(t1, t2) for t1 in fan(faces[i]) for t2 in fan(other)):
                            hit |= {i, j}
        return len(hit)

    @staticmethod
    def radius(face):
        c = centroid(face)
        return max(norm(sub(p, c)) for p in face)

    def features(self, sign):
        """Bumps (sign +1) or pits (−1): (peaks, height, width) per feature."""
        z = [sign * v for v in self.z]
        mean = statistics.fmean(z)
        rms = math.sqrt(statistics.fmean([(v - mean) ** 2 for v in z]))
        smooth = [
            statistics.fmean([z[i]] + [z[j] for j in self.neighbours[i]]) for i in range(len(z))
        ]
        inside = {i for i, v in enumerate(z) if v > mean + FEATURE_LEVEL * rms}
        out, left = [], set(inside)
        while left:
            stack, component = [left.pop()], set()
            while stack:
                i = stack.pop()
                component.add(i)
                for j in self.neighbours[i] & left:
                    left.discard(j)
                    stack.append(j)
            peaks = 0
            for i in component:
                ring2 = set(self.neighbours[i])
                for j in self.neighbours[i]:
                    ring2 |= self.neighbours[j]
                ring2.discard(i)
                if all(smooth[i] > smooth[j] for j in ring2):
                    peaks += 1
            width = 2 * math.sqrt(sum(projected_area(self.apical[i]) for i in component) / math.pi)
            out.append((max(peaks, 1), max(z[i] for i in component) - mean, width))
        return out

    def measure(self):
        n = len(self.rings)
        a_a = [area(r) for r in self.apical]
        a_b = [area(r) for r in self.basal]
        order = sorted(range(n), key=lambda i: self.z[i])
        k = max(1, round(CREST_FRACTION * n))
        ratio = lambda cells: statistics.fmean(a_b[i] / a_a[i] for i in cells)
        bumps = self.features(+1)
        features = bumps + self.features(-1)
        fused = [f for f in features if f[0] >= 2]
        flat_area = 1 / self.h0
        spikes = [i for i in range(n) if a_b[i] < SPIKE_AREA * flat_area]
        below_a0 = [i for i in range(n) if a_b[i] < PENALTY_AREA * flat_area]
        tallest = set(order[-n // 4 :])
        return {
            "crest_basal_to_apical": ratio(order[-k:]),
            "groove_basal_to_apical": ratio(order[:k]),
            "constriction_asymmetry": ratio(order[-k:]) * ratio(order[:k]),
            "features": len(features),
            "fused_share": len(fused) / len(features) if features else math.nan,
            "peaks_per_fused": statistics.fmean(f[0] for f in fused) if fused else math.nan,
            "fused_of_two_or_three": (
                len([f for f in fused if f[0] <= 3]) / len(fused) if fused else math.nan
            ),
            "largest_fused": max((f[0] for f in fused), default=0),
            "bump_height": statistics.fmean(f[1] for f in bumps) if bumps else math.nan,
            "bump_height_to_width": statistics.fmean(f[1] / f[2] for f in bumps) if bumps else math.nan,
            "apical_overlap_cells": self.overlapping_cells(self.apical),
            "basal_overlap_cells": self.overlapping_cells(self.basal),
            "spike_share": len(spikes) / n,
            "below_a0_share": len(below_a0) / n,
            "spikes_among_tallest": (
                len([i for i in spikes if i in tallest]) / len(spikes) if spikes else math.nan
            ),
        }


def main():
    out = pathlib.Path(sys.argv[1])
    points = {}
    for folder in sys.argv[2:]:
        folder = ROOT / folder if not pathlib.Path(folder).is_absolute() else pathlib.Path(folder)
        plan = (folder / "plan.toml").read_text()
        penalty = "basal_penalty = true" in plan
        with open(folder / "summary.csv") as f:
            for row in csv.DictReader(f):
                if row["status"] != "done":
                    continue
                state = folder / "runs" / row["run_id"] / "final.state.json"
                m = State(state).measure()
                key = (
                    row["rows"],
                    row["sigma"],
                    row["beta_minus_alpha"],
                    "true" if penalty else "false",
                )
                points.setdefault(key, []).append((row["label"], m))
                print(folder.name, row["run_id"], key, row["label"], m, file=sys.stderr)
    names = list(next(iter(points.values()))[0][1].keys())
    header = ["rows", "sigma", "beta_minus_alpha", "basal_penalty", "runs", "labels"]
    for name in names:
        header += [name, f"{name}_sd"]
    lines = [",".join(header)]
    for key in sorted(points, key=lambda k: (int(k[0]), float(k[1]), float(k[2]), k[3])):
        runs = points[key]
        cells = list(key) + [str(len(runs)), " ".join(sorted({label for label, _ in runs}))]
        for name in names:
            values = [m[name] for _, m in runs if not math.isnan(m[name])]
            mean = statistics.fmean(values) if values else math.nan
            sd = statistics.stdev(values) if len(values) > 1 else math.nan
            cells += [f"{mean:.6g}", f"{sd:.6g}"]
        lines.append(",".join(cells))
    write_atomic(out, lines)


if __name__ == "__main__":
    main()
