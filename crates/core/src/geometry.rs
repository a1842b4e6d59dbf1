//! Geometry recomputed from the stored positions: unwrapped cell rings, edge
//! lengths, face areas, centroids and cell volumes.
//!
//! Every face — apical and basal polygons and lateral quads, planar or not — is
//! triangulated about its vertex centroid. Areas are sums of the triangles' areas and
//! volumes come from the same closed triangulated surface by the divergence theorem,
//! so areas, volumes and their gradients describe one polyhedron per cell.

use crate::tissue::{Layer, MeshError, T1_LENGTH};
use crate::{Tissue, V3};

/// Positions of a cell's ring, unwrapped by minimum image relative to the first
/// apical vertex (`origin`, wrapped); the returned points are relative to `origin`.
pub struct CellPoints {
    pub origin: V3,
    pub apical: Vec<V3>,
    pub basal: Vec<V3>,
}

impl CellPoints {
    pub fn new() -> Self {
        Self {
            origin: V3::zeros(),
            apical: Vec::with_capacity(12),
            basal: Vec::with_capacity(12),
        }
    }

    /// Fills in the unwrapped ring of cell `c`.
    pub fn load(&mut self, t: &Tissue, c: usize) {
        let ring = &t.cells[c];
        let o = ring[0] as usize;
        self.origin = t.apical[o];
        self.apical.clear();
        self.basal.clear();
        for &v in ring {
            let d = t.seen_from(o, v as usize, Layer::Apical);
            self.apical.push(d);
            self.basal.push(d + t.lateral_edge(v as usize));
        }
    }
}

impl Default for CellPoints {
    fn default() -> Self {
        Self::new()
    }
}

/// Apical and basal edge vectors of junction `j` (minimum image, tail to head).
pub fn junction_edges(t: &Tissue, j: usize) -> (V3, V3) {
    let [v0, v1] = t.junctions[j].vertices.map(|v| v as usize);
    (t.edge(v0, v1, Layer::Apical), t.edge(v0, v1, Layer::Basal))
}

/// Apical and basal edge lengths of junction `j` (minimum image).
pub fn junction_lengths(t: &Tissue, j: usize) -> (f64, f64) {
    let (a, b) = junction_edges(t, j);
    (a.norm(), b.norm())
}

/// Index of the next vertex around a ring of `n`.
#[inline]
fn next(k: usize, n: usize) -> usize {
    if k + 1 == n { 0 } else { k + 1 }
}

/// Vertex centroid of a polygon.
#[inline]
pub fn centroid(p: &[V3]) -> V3 {
    p.iter().sum::<V3>() / p.len() as f64
}

/// Area of a (possibly non-planar) polygon triangulated about its vertex centroid.
pub fn polygon_area(p: &[V3]) -> f64 {
    let c = centroid(p);
    let n = p.len();
    (0..n)
        .map(|k| 0.5 * (p[k] - c).cross(&(p[next(k, n)] - c)).norm())
        .sum()
}

/// [`polygon_area`], adding `weight · ∂A/∂p_k` to `grad[k]` (centroid included).
pub fn polygon_area_grad(p: &[V3], weight: f64, grad: &mut [V3]) -> f64 {
    assert_eq!(p.len(), grad.len(), "one gradient entry a point");
    // The usual sizes (lateral quads, cells of five to seven sides) get the loop
    // compiled for their length: unrolled, without bounds checks; the same
    // arithmetic, so the same bits.
    match p.len() {
        4 => area_grad(&p[..4], weight, &mut grad[..4]),
        5 => area_grad(&p[..5], weight, &mut grad[..5]),
        6 => area_grad(&p[..6], weight, &mut grad[..6]),
        7 => area_grad(&p[..7], weight, &mut grad[..7]),
        _ => area_grad(p, weight, grad),
    }
}

#[inline(always)]
fn area_grad(p: &[V3], weight: f64, grad: &mut [V3]) -> f64 {
    let n = p.len();
    let c = centroid(p);
    let mut area = 0.0;
    let mut dc = V3::zeros();
    for k in 0..n {
        let k1 = next(k, n);
        let (u, w) = (p[k] - c, p[k1] - c);
        let nrm = u.cross(&w);
        let len = nrm.norm();
        area += 0.5 * len;
        if len <= f64::MIN_POSITIVE {
            continue;
        }
        let nh = nrm * (0.5 * weight / len);
        // ∂A/∂p = ½ n̂ × (edge opposite p, taken counter-clockwise); the three
        // gradients of a triangle sum to zero, which gives the centroid's.
        let gk = w.cross(&nh);
        let gk1 = nh.cross(&u);
        grad[k] += gk;
        grad[k1] += gk1;
        dc -= gk + gk1;
    }
    let dc = dc / n as f64;
    for g in grad.iter_mut() {
        *g += dc;
    }
    area
}

/// Vector area Σ ½ (p_k − c) × (p_{k+1} − c); its direction is the face normal.
pub fn vector_area(p: &[V3]) -> V3 {
    let c = centroid(p);
    let n = p.len();
    (0..n)
        .map(|k| 0.5 * (p[k] - c).cross(&(p[next(k, n)] - c)))
        .sum()
}

/// One face's share of a cell volume, (1/6) Σ det(c, p_k, p_{k+1}), for a face
/// ordered with its outward normal by the right-hand rule.
fn face_volume(p: &[V3]) -> f64 {
    let c = centroid(p);
    let n = p.len();
    (0..n)
        .map(|k| c.dot(&p[k].cross(&p[next(k, n)])))
        .sum::<f64>()
        / 6.0
}

/// [`face_volume`], adding `sign · ∂V/∂p_k` through `slot` (centroid included).
///
/// With S = Σ_k p_k × p_{k+1}, the face's share is (1/6) c·S and
/// ∂/∂p_j = (1/6) [S/n + c × (p_{j−1} − p_{j+1})]: two cross products a vertex.
fn face_volume_grad(p: &[V3], sign: f64, mut slot: impl FnMut(usize, V3)) -> f64 {
    let n = p.len();
    let c = centroid(p);
    let s = sign / 6.0;
    let mut sum = V3::zeros();
    for k in 0..n {
        sum += p[k].cross(&p[next(k, n)]);
    }
    let common = sum * (s / n as f64);
    for j in 0..n {
        let prev = p[if j == 0 { n - 1 } else { j - 1 }];
        slot(j, common + c.cross(&(prev - p[next(j, n)])) * s);
    }
    c.dot(&sum) / 6.0
}

/// Volume of a cell from its unwrapped apical and basal rings (apical ring
/// counter-clockwise seen from the apical side).
pub fn cell_volume(a: &[V3], b: &[V3]) -> f64 {
    let n = a.len();
    // The basal face seen from outside is the reversed ring: −(forward volume).
    let mut v = face_volume(a) - face_volume(b);
    for k in 0..n {
        let k1 = next(k, n);
        v += quad_volume([a[k], b[k], b[k1], a[k1]]);
    }
    v
}

/// [`face_volume`] of a quad, as [`quad_volume_grad`] computes it.
fn quad_volume(p: [V3; 4]) -> f64 {
    let c = (p[0] + p[1] + p[2] + p[3]) * 0.25;
    c.dot(&(p[2] - p[0]).cross(&(p[3] - p[1]))) / 6.0
}

/// [`cell_volume`], adding ∂V/∂a_k to `ga[k]` and ∂V/∂b_k to `gb[k]`.
pub fn cell_volume_grad(a: &[V3], b: &[V3], ga: &mut [V3], gb: &mut [V3]) -> f64 {
    let n = a.len();
    let mut v = face_volume_grad(a, 1.0, |k, g| ga[k] += g);
    // The basal face seen from outside is the reversed ring: −(forward volume).
    v -= face_volume_grad(b, -1.0, |k, g| gb[k] += g);
    for k in 0..n {
        let k1 = next(k, n);
        let (vq, g) = quad_volume_grad([a[k], b[k], b[k1], a[k1]]);
        v += vq;
        ga[k] += g[0];
        gb[k] += g[1];
        gb[k1] += g[2];
        ga[k1] += g[3];
    }
    v
}

/// [`face_volume`] of a quad and its gradient, in three cross products: for a
/// quad Σ p_i × p_{i+1} = d₁ × d₂ with the diagonals d₁ = p₂ − p₀, d₂ = p₃ − p₁,
/// so (1/6) c·(d₁ × d₂) has ∂/∂p₂ = −∂/∂p₀ = (1/6)(d₂ × c) and
/// ∂/∂p₃ = −∂/∂p₁ = (1/6)(c × d₁), plus the centroid's share S/24 each.
fn quad_volume_grad(p: [V3; 4]) -> (f64, [V3; 4]) {
    let c = (p[0] + p[1] + p[2] + p[3]) * 0.25;
    let (d1, d2) = (p[2] - p[0], p[3] - p[1]);
    let s = d1.cross(&d2);
    let common = s / 24.0;
    let g02 = d2.cross(&c) / 6.0;
    let g13 = c.cross(&d1) / 6.0;
    (
        c.dot(&s) / 6.0,
        [common - g02, common - g13, common + g02, common + g13],
    )
}

/// Derived per-cell geometry.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellGeometry {
    pub apical_area: f64,
    pub basal_area: f64,
    pub volume: f64,
    /// Apical face vertex centroid, wrapped into the box.
    pub apical_centroid: V3,
    /// Basal face vertex centroid, wrapped into the box.
    pub basal_centroid: V3,
    /// |apical centroid − basal centroid|.
    pub height: f64,
}

/// Geometry of every cell.
pub fn cell_geometry(t: &Tissue) -> Vec<CellGeometry> {
    let mut pts = CellPoints::new();
    (0..t.n_cells())
        .map(|c| {
            pts.load(t, c);
            let ca = centroid(&pts.apical);
            let cb = centroid(&pts.basal);
            CellGeometry {
                apical_area: polygon_area(&pts.apical),
                basal_area: polygon_area(&pts.basal),
                volume: cell_volume(&pts.apical, &pts.basal),
                apical_centroid: t.bbox.wrap(pts.origin + ca),
                basal_centroid: t.bbox.wrap(pts.origin + cb),
                height: (ca - cb).norm(),
            }
        })
        .collect()
}

/// The cosine between a cell's larger face's normal and its axis (basal to
/// apical centroid) at or below which the cell counts as inverted: that face
/// then faces into the cell, at 120° or more from the axis.
///
/// The larger face: a spike's face (the basal one at β−α > 0, the apical one
/// in the mirror image, crypts at β−α < 0) is a crumpled sliver whose normal
/// means nothing, while the other face's stays well defined; and the check is
/// then the same on a state and on its mirror image.
///
/// Not 0: a cell with a basal spike (paper §3, Fig. S4: a basal vertex drawn
/// far out, the basal face nearly gone) has its basal centroid pulled out
/// sideways, and its axis can lie in the apical plane while the cell is whole.
/// In a `fig5a` run (σ = 0.3, β−α = 1, 24 × 24) replayed from its checkpoint
/// such a cell read as inverted at 3 % of the steps, flickering with the T1s
/// it went through, at cosines between −0.10 and 0, and recovered for 45 time
/// units in between; with 0 as the bound, a health check that fell on one of
/// those steps failed the run.
pub const INVERTED_COSINE: f64 = -0.5;

/// Cells whose larger face's normal points into the cell (cosine with the
/// cell's axis at most [`INVERTED_COSINE`]), i.e. whose apical and basal
/// faces have passed through each other.
pub fn inverted_cells(t: &Tissue) -> Vec<usize> {
    let mut pts = CellPoints::new();
    (0..t.n_cells())
        .filter(|&c| {
            pts.load(t, c);
            // A cell without height (no axis) counts as inverted too.
            let (cos, _) = axis_cosine(&pts);
            cos.is_nan() || cos <= INVERTED_COSINE
        })
        .collect()
}

/// The cosine between a loaded cell's larger face's normal (its vector area,
/// up in an upright cell on either face; the apical face where they are
/// equal) and its axis (basal to apical centroid): 1 upright, −1 turned
/// inside out; with the face it was measured on.
pub fn axis_cosine(pts: &CellPoints) -> (f64, Layer) {
    let axis = centroid(&pts.apical) - centroid(&pts.basal);
    let (apical, basal) = (vector_area(&pts.apical), vector_area(&pts.basal));
    let (normal, face) = if basal.norm() > apical.norm() {
        (basal, Layer::Basal)
    } else {
        (apical, Layer::Apical)
    };
    (normal.dot(&axis) / (normal.norm() * axis.norm()), face)
}

/// The first cell whose apical ring spans half the box or more along x or y, with
/// that span as a fraction of the box: the minimum image cannot unwrap it. A small
/// patch in strong activity can grow such cells (its box is a few cells wide).
pub fn too_wide_cell(t: &Tissue) -> Option<(usize, f64)> {
    (0..t.n_cells()).find_map(|c| {
        let ring = &t.cells[c];
        let o = ring[0] as usize;
        let (mut lo, mut hi) = (V3::zeros(), V3::zeros());
        for &v in ring {
            let d = t.seen_from(o, v as usize, Layer::Apical);
            lo = lo.inf(&d);
            hi = hi.sup(&d);
        }
        let span = ((hi.x - lo.x) / t.bbox.lx).max((hi.y - lo.y) / t.bbox.ly);
        (span >= 0.5).then_some((c, span))
    })
}

/// Volume of every cell.
pub fn cell_volumes(t: &Tissue) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.n_cells());
    cell_volumes_into(t, &mut out);
    out
}

/// [`cell_volumes`] into a reused buffer.
pub fn cell_volumes_into(t: &Tissue, out: &mut Vec<f64>) {
    out.clear();
    out.resize(t.n_cells(), 0.0);
    let path = crate::lanes::Path::current();
    crate::par::for_each_block(out, |first, volumes| {
        let cells = first..first + volumes.len();
        crate::lanes::block_pass(
            path,
            t,
            cells,
            crate::lanes::BlockOut {
                volume: Some(volumes),
                ..Default::default()
            },
        );
    });
}

impl Tissue {
    /// Checks every invariant of the mesh: cells are simple polygons of ≥ 3 sides on
    /// both layers (one topology serves both), every edge of every ring is exactly
    /// one junction with the right orientation and cells, every live vertex is
    /// 3-fold except rosette vertices (4-fold), V − E + F = 0 on the torus, and
    /// Σ(6 − n) = 2 Σ_v (d_v − 3) (zero without rosettes).
    ///
    /// Geometry is judged at the resolution of the T1 rule, l0 = 0.01 (see
    /// [`is_simple_in_plane`]); [`Tissue::validate_at`] takes
    /// another.
    pub fn validate(&self) -> Result<(), MeshError> {
        self.validate_at(T1_LENGTH)
    }

    /// [`Tissue::validate`] with geometric defects below `resolution` tolerated.
    pub fn validate_at(&self, resolution: f64) -> Result<(), MeshError> {
        self.validate_topology()?;
        for c in 0..self.n_cells() {
            for layer in Layer::BOTH {
                if !is_simple_in_plane(self, c, layer, resolution) {
                    return Err(MeshError::NotSimple {
                        cell: c,
                        layer: layer.name(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Whether cell `c`'s ring on one layer (`pos` = apical or basal positions) is a
/// simple polygon at the given `resolution`: no two non-adjacent edges cross in
/// the plane normal to its vector area, where
/// - a crossing counts only if the two edges actually meet there, i.e. pass within
///   a quarter of the face's size of each other along the normal. Faces are skew
///   polygons, and strongly active tissues grow spikes (paper §3, "Villi"): a
///   vertex pulled out of the face, whose edges then fold over their neighbours in
///   the projection while passing far above or below them — a shape, not a fault;
/// - the crossing of the two edges beside an edge shorter than `resolution` does
///   not count: such an edge has passed through zero length, which the model does
///   not resolve (its T1 rule acts on junctions below l0, by their mean length,
///   so one layer's edge may hover about zero while the other's is long).
///
/// The faults this check is for — rings whose vertices are out of order, e.g.
/// after a broken T1 — cross within the face and at the scale of the cell.
pub fn is_simple_in_plane(t: &Tissue, c: usize, layer: Layer, resolution: f64) -> bool {
    let ring = &t.cells[c];
    let o = ring[0] as usize;
    let p: Vec<V3> = ring
        .iter()
        .map(|&v| t.seen_from(o, v as usize, layer))
        .collect();
    let normal = vector_area(&p);
    let len = normal.norm();
    if len.is_nan() || len <= 0.0 {
        return false;
    }
    let nz = normal / len;
    let helper = if nz.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let e1 = nz.cross(&helper).normalize();
    let e2 = nz.cross(&e1);
    let q: Vec<(f64, f64)> = p.iter().map(|x| (x.dot(&e1), x.dot(&e2))).collect();
    let reach = 0.25 * len.sqrt();
    let n = q.len();
    for i in 0..n {
        for j in i + 1..n {
            // Adjacent edges share a vertex and cannot cross properly.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (i1, j1) = (next(i, n), next(j, n));
            let short = |k: usize| (p[next(k, n)] - p[k]).norm() < resolution;
            if (j == i + 2 && short(i1)) || (next(j1, n) == i && short(j1)) {
                continue;
            }
            if let Some((s, u)) = crossing(q[i], q[i1], q[j], q[j1]) {
                let pi = p[i] + s * (p[i1] - p[i]);
                let pj = p[j] + u * (p[j1] - p[j]);
                if (pi - pj).dot(&nz).abs() < reach {
                    return false;
                }
            }
        }
    }
    true
}

/// Number of faces (apical and basal counted apart) that are not simple polygons
/// at `resolution` ([`is_simple_in_plane`]).
pub fn non_simple_faces(t: &Tissue, resolution: f64) -> usize {
    (0..t.n_cells())
        .map(|c| {
            Layer::BOTH
                .iter()
                .filter(|&&layer| !is_simple_in_plane(t, c, layer, resolution))
                .count()
        })
        .sum()
}

/// Where segments a–b and c–d cross properly: the parameters along each.
fn crossing(a: (f64, f64), b: (f64, f64), c: (f64, f64), d: (f64, f64)) -> Option<(f64, f64)> {
    let orient = |p: (f64, f64), q: (f64, f64), r: (f64, f64)| {
        (q.0 - p.0) * (r.1 - p.1) - (q.1 - p.1) * (r.0 - p.0)
    };
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        Some((d1 / (d1 - d2), d3 / (d3 - d4)))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_diagonal_quad_formula_is_the_generic_face_volume() {
        // Skew quads: the identity Σ p_i × p_{i+1} = (p₂ − p₀) × (p₃ − p₁) and
        // the gradient against finite differences of the generic face volume.
        let mut s = 9u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..50 {
            let q: [V3; 4] =
                std::array::from_fn(|_| V3::new(3.0 * rnd(), 3.0 * rnd(), 3.0 * rnd()));
            let generic = face_volume(&q);
            assert!((quad_volume(q) - generic).abs() < 1e-12 * (1.0 + generic.abs()));
            let (v, g) = quad_volume_grad(q);
            assert!((v - generic).abs() < 1e-12 * (1.0 + generic.abs()));
            let h = 1e-6;
            for i in 0..4 {
                for d in 0..3 {
                    let (mut up, mut down) = (q, q);
                    up[i][d] += h;
                    down[i][d] -= h;
                    let fd = (face_volume(&up) - face_volume(&down)) / (2.0 * h);
                    assert!(
                        (g[i][d] - fd).abs() < 1e-7,
                        "vertex {i}, axis {d}: {} vs {fd}",
                        g[i][d]
                    );
                }
            }
        }
    }

    fn ring(n: usize, r: f64, z: f64) -> Vec<V3> {
        (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                V3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect()
    }

    #[test]
    fn regular_prism_area_and_volume() {
        let (r, h) = (0.7, 1.3);
        let a = ring(6, r, h);
        let b = ring(6, r, 0.0);
        let hex = 1.5 * 3f64.sqrt() * r * r;
        assert!((polygon_area(&a) - hex).abs() < 1e-14);
        assert!((cell_volume(&a, &b) - hex * h).abs() < 1e-13);
        // A frustum: basal ring smaller, volume = h/3 (A1 + A2 + √(A1A2)).
        let bs = ring(6, 0.4, 0.0);
        let hb = 1.5 * 3f64.sqrt() * 0.16;
        let frustum = h / 3.0 * (hex + hb + (hex * hb).sqrt());
        assert!((cell_volume(&a, &bs) - frustum).abs() < 1e-13);
    }

    #[test]
    fn volume_is_translation_and_rotation_invariant() {
        let a: Vec<V3> = ring(5, 0.6, 1.0)
            .into_iter()
            .enumerate()
            .map(|(k, p)| p + V3::new(0.0, 0.0, 0.1 * (k as f64).sin()))
            .collect();
        let b = ring(5, 0.5, 0.0);
        let v0 = cell_volume(&a, &b);
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0);
        let shift = V3::new(3.0, -2.0, 7.0);
        let tr = |p: &Vec<V3>| -> Vec<V3> { p.iter().map(|x| rot * x + shift).collect() };
        assert!((cell_volume(&tr(&a), &tr(&b)) - v0).abs() < 1e-12);
        assert!((polygon_area(&tr(&a)) - polygon_area(&a)).abs() < 1e-13);
    }

    fn fd_check(f: impl Fn(&[V3]) -> f64, p: &[V3], g: &[V3]) {
        let h = 1e-6;
        for k in 0..p.len() {
            for d in 0..3 {
                let mut pp = p.to_vec();
                pp[k][d] += h;
                let fp = f(&pp);
                pp[k][d] -= 2.0 * h;
                let fm = f(&pp);
                let num = (fp - fm) / (2.0 * h);
                assert!(
                    (num - g[k][d]).abs() <= 1e-7 * (1.0 + num.abs()),
                    "k={k} d={d}: fd {num} vs analytic {}",
                    g[k][d]
                );
            }
        }
    }

    #[test]
    fn area_and_volume_gradients_match_finite_differences() {
        let a: Vec<V3> = ring(6, 0.6, 1.0)
            .into_iter()
            .enumerate()
            .map(|(k, p)| p + V3::new(0.05 * k as f64, -0.03, 0.2 * (k as f64 * 1.7).sin()))
            .collect();
        let b: Vec<V3> = ring(6, 0.5, 0.0)
            .into_iter()
            .enumerate()
            .map(|(k, p)| p + V3::new(0.0, 0.04 * k as f64, 0.1 * (k as f64).cos()))
            .collect();
        let mut g = vec![V3::zeros(); 6];
        polygon_area_grad(&a, 1.0, &mut g);
        fd_check(polygon_area, &a, &g);

        let mut ga = vec![V3::zeros(); 6];
        let mut gb = vec![V3::zeros(); 6];
        cell_volume_grad(&a, &b, &mut ga, &mut gb);
        fd_check(|x| cell_volume(x, &b), &a, &ga);
        fd_check(|x| cell_volume(&a, x), &b, &gb);
    }

    #[test]
    fn simplicity_of_cells() {
        let mut t = crate::honeycomb(4, 4, 2.0).unwrap();
        let c = 5;
        let l0 = 0.01;
        assert!(is_simple_in_plane(&t, c, Layer::Apical, l0));
        // Swap two neighbouring corners in the plane: a bow-tie.
        let ring = t.cells[c].clone();
        let (u, v) = (ring[1] as usize, ring[2] as usize);
        let pristine = t.clone();
        t.apical.swap(u, v);
        assert!(!is_simple_in_plane(&t, c, Layer::Apical, l0));
        // The same swap with one corner lifted far out of the face: the edges
        // cross in projection but pass far apart, a spike rather than a fault.
        let mut s = pristine.clone();
        s.apical.swap(u, v);
        s.apical[u].z += 3.0;
        assert!(is_simple_in_plane(&s, c, Layer::Apical, l0));
        // An edge flipped at a length below the resolution is tolerated; the same
        // flip at a length above it is not.
        for (len, simple) in [(0.004, true), (0.05, false)] {
            let mut f = pristine.clone();
            let d = f.bbox.min_image(f.apical[v] - f.apical[u]);
            let mid = f.apical[u] + 0.5 * d;
            f.apical[u] = f.bbox.wrap(mid + d.normalize() * (0.5 * len));
            f.apical[v] = f.bbox.wrap(mid - d.normalize() * (0.5 * len));
            assert_eq!(
                is_simple_in_plane(&f, c, Layer::Apical, l0),
                simple,
                "flipped edge of {len}"
            );
        }
    }

    #[test]
    fn a_cell_spanning_half_the_box_is_too_wide() {
        let mut t = crate::honeycomb(4, 4, 2.0).unwrap();
        assert_eq!(too_wide_cell(&t), None);
        let ring = t.cells[5].clone();
        let o = t.apical[ring[0] as usize];
        let lx = t.bbox.lx;
        t.apical[ring[1] as usize] = t.bbox.wrap(o + V3::new(0.3 * lx, 0.0, 0.0));
        t.apical[ring[3] as usize] = t.bbox.wrap(o - V3::new(0.25 * lx, 0.0, 0.0));
        let (c, span) = too_wide_cell(&t).unwrap();
        assert!(span >= 0.5 && t.cells[c].contains(&ring[1]), "{c} {span}");
    }

    #[test]
    fn segment_crossings() {
        let (s, u) = crossing((0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)).unwrap();
        assert!((s - 0.5).abs() < 1e-15 && (u - 0.5).abs() < 1e-15);
        assert!(crossing((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)).is_none());
        let (s, u) = crossing((0.0, 0.0), (4.0, 0.0), (1.0, -1.0), (1.0, 3.0)).unwrap();
        assert!((s - 0.25).abs() < 1e-15 && (u - 0.25).abs() < 1e-15);
    }
}
