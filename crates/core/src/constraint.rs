//! Fixed cell volumes as a hard constraint.
//!
//! Method, per step: (1) the force is made tangent to the constraint manifold
//! {V_i = 1}, F ← F − Jᵀλ with (J Jᵀ) λ = J F, where J = ∂V/∂r is the sparse volume
//! Jacobian and λ are the Lagrange multipliers (cell pressures) — this is the
//! constrained gradient flow ṙ = F − Jᵀλ; (2) after the explicit step, which leaves
//! a volume error of O(dt²), the positions are projected back onto the manifold
//! along the constraint normals, r ← r + Jᵀμ with (J Jᵀ) μ = 1 − V, reusing the J of
//! (1) (the chord method: one Jacobian a step, mostly computed by the check of
//! the last correction and reused by the next step's (1), which recomputes only
//! the cells that T1s changed in between). J Jᵀ is symmetric positive definite
//! and couples only cells that share a vertex (about 7 per row); it is assembled
//! once per Jacobian as a sparse cell-by-cell matrix on a sparsity pattern that is
//! rebuilt, row by row, only where T1s change the rings, and both systems are solved by
//! Jacobi-preconditioned conjugate gradients on it (a matrix-free product J(Jᵀx)
//! costs about ten times more per iteration).
//!
//! Projection alone (without (1)) is also first-order consistent, but it lets every
//! step shrink each cell by dt·λ|∇V|² (≈ 1 % at dt = 0.005) and then re-inflates
//! it: those O(dt) normal excursions are non-uniform on the scale of a fresh T1
//! junction (0.001 long) and were seen to invert it. With (1) the excursion is
//! O(dt²).

use crate::boxdef::PeriodicBox;
use crate::energy::Gradient;
use crate::geometry::{CellPoints, cell_volume_grad, cell_volumes_into};
use crate::tissue::NONE;
use crate::{Tissue, V3};

/// Settings of the volume projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeConstraint {
    /// Target volume of every cell (1 in reduced units).
    pub target: f64,
    /// Newton stops once max |V − target| is below this.
    pub tolerance: f64,
    pub max_newton: usize,
    pub max_cg: usize,
    /// Basal vertices keep their z (the pinned basal plane).
    pub pinned_basal: bool,
}

impl Default for VolumeConstraint {
    fn default() -> Self {
        Self {
            target: 1.0,
            tolerance: 1e-10,
            max_newton: 30,
            max_cg: 1000,
            pinned_basal: false,
        }
    }
}

/// The projection could not restore the volumes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    #[error(
        "volume projection did not converge: cell {cell} has |V − 1| = {error:e} after {iterations} Newton iterations"
    )]
    NotConverged {
        cell: usize,
        error: f64,
        iterations: usize,
    },
    #[error("cell {cell} has a non-finite volume")]
    NonFinite { cell: usize },
}

/// What one projection did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProjectionStats {
    pub newton_iterations: usize,
    pub cg_iterations: usize,
    /// max |V − target| after the projection.
    pub max_error: f64,
}

/// Volumes and per-cell volume gradients, stored in ring order
/// (`offsets[c]..offsets[c+1]` indexes cell c's vertices).
#[derive(Clone, Debug, Default)]
pub struct VolumeJacobian {
    entries: Entries,
    /// J Jᵀ, assembled on the first solve after a compute.
    normal: std::sync::OnceLock<CellMatrix>,
    /// The positions the entries were computed at, for an unweighted compute.
    at: Option<ComputedAt>,
    /// The entries before the last update, kept to reuse their memory.
    old: Entries,
    /// Scratch of [`VolumeJacobian::update`]: which cells' entries are current.
    current: Vec<bool>,
    /// Sparsity of J Jᵀ for the current rings; rebuilt only when they change (T1s).
    pattern: Pattern,
}

/// What an unweighted Jacobian was computed at: a cell whose ring and vertex
/// positions are as they were, in the same box and pinning, has the same
/// entries to the bit, so an update recomputes only the others (those a T1 and
/// its local projection moved).
#[derive(Clone, Debug)]
struct ComputedAt {
    apical: Vec<V3>,
    basal: Vec<V3>,
    bbox: PeriodicBox,
    pinned_basal: bool,
}

/// The ring-ordered entries of a Jacobian: offsets, vertices, volumes, gradients.
#[derive(Clone, Debug, Default)]
struct Entries {
    offsets: Vec<usize>,
    vertices: Vec<u32>,
    volumes: Vec<f64>,
    apical: Vec<V3>,
    basal: Vec<V3>,
}

/// Whether two positions have the same bits.
fn same_bits(a: &V3, b: &V3) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Where every product ∇_v V_c · ∇_v V_d lands in J Jᵀ, for one set of cell rings:
/// assembling is then one pass over `pairs`, in the order the rows were built,
/// so values are bit-identical to a row-by-row assembly.
///
/// A pair names its entries by their places in their rings and its slot by its
/// place in its row, so a row whose cell and neighbours keep their rings keeps
/// its pairs when a T1 changes other rings (and shifts every entry after them).
#[derive(Clone, Debug, Default)]
struct Pattern {
    /// The rings (`offsets` and `vertices` of the Jacobian) it was built for.
    offsets: Vec<usize>,
    vertices: Vec<u32>,
    start: Vec<usize>,
    cols: Vec<u32>,
    /// Index into `cols` of each row's diagonal entry.
    diagonal: Vec<usize>,
    /// The first ring entry of the cell in each column (`offsets[cols[i]]`).
    col_first: Vec<u32>,
    /// The pairs, row by row.
    pairs: Vec<Pair>,
    /// Where each row's pairs start in `pairs` (one more entry than rows).
    pair_start: Vec<usize>,
}

/// One product of row c's J Jᵀ: ring place `k` of cell c times ring place `k2`
/// of the cell in column `col` (counted from the row's start).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Pair {
    k: u16,
    col: u16,
    k2: u16,
}

/// A ring place or a row's column count as a [`Pair`] field.
fn small(i: usize) -> u16 {
    u16::try_from(i).expect("rings and rows of fewer than 65 536 entries")
}

impl Pattern {
    /// The pattern of the rings `offsets`, `vertices` (of `nv` vertices); the
    /// rows of `old` whose cell and neighbours have the same rings in it are
    /// copied, the others built.
    fn build(offsets: &[usize], vertices: &[u32], nv: usize, old: Option<&Pattern>) -> Self {
        let n_cells = offsets.len() - 1;
        // Ring entries of every vertex (CSR by vertex, in entry order), and the
        // cell of each entry.
        let mut inc_start = vec![0u32; nv + 1];
        for &v in vertices {
            inc_start[v as usize + 1] += 1;
        }
        for v in 0..nv {
            inc_start[v + 1] += inc_start[v];
        }
        let mut fill = inc_start.clone();
        let mut inc = vec![0u32; vertices.len()];
        let mut cell_of = vec![0u32; vertices.len()];
        for c in 0..n_cells {
            cell_of[offsets[c]..offsets[c + 1]].fill(c as u32);
        }
        for (k, &v) in vertices.iter().enumerate() {
            let v = v as usize;
            inc[fill[v] as usize] = k as u32;
            fill[v] += 1;
        }
        let incident =
            |v: u32| &inc[inc_start[v as usize] as usize..inc_start[v as usize + 1] as usize];
        let ring = |c: usize| &vertices[offsets[c]..offsets[c + 1]];
        // The rows to build: all, or those of the cells whose ring changed and
        // of their neighbours before and after.
        let old = old.filter(|o| o.offsets.len() == offsets.len());
        let mut rebuild = vec![old.is_none(); n_cells];
        if let Some(o) = old {
            for c in 0..n_cells {
                if o.vertices[o.offsets[c]..o.offsets[c + 1]] == *ring(c) {
                    continue;
                }
                rebuild[c] = true;
                for &d in &o.cols[o.start[c]..o.start[c + 1]] {
                    rebuild[d as usize] = true;
                }
                for &v in ring(c) {
                    for &k2 in incident(v) {
                        rebuild[cell_of[k2 as usize] as usize] = true;
                    }
                }
            }
        }
        let n_pairs: usize = vertices.iter().map(|&v| incident(v).len()).sum();
        let mut p = Pattern {
            offsets: offsets.to_vec(),
            vertices: vertices.to_vec(),
            start: Vec::with_capacity(n_cells + 1),
            cols: Vec::with_capacity(8 * n_cells),
            diagonal: Vec::with_capacity(n_cells),
            col_first: Vec::new(),
            pairs: Vec::with_capacity(n_pairs),
            pair_start: Vec::with_capacity(n_cells + 1),
        };
        p.start.push(0);
        p.pair_start.push(0);
        // Each column's place in the row being built (NONE for the others): the
        // columns in the order the row first meets them.
        let mut slot_of = vec![NONE; n_cells];
        for c in 0..n_cells {
            let row = p.cols.len();
            match old.filter(|_| !rebuild[c]) {
                Some(o) => {
                    p.cols
                        .extend_from_slice(&o.cols[o.start[c]..o.start[c + 1]]);
                    p.pairs
                        .extend_from_slice(&o.pairs[o.pair_start[c]..o.pair_start[c + 1]]);
                    p.diagonal.push(match o.diagonal[c] {
                        usize::MAX => usize::MAX,
                        i => i - o.start[c] + row,
                    });
                }
                None => {
                    for (k, &v) in ring(c).iter().enumerate() {
                        for &k2 in incident(v) {
                            let d = cell_of[k2 as usize] as usize;
                            if slot_of[d] == NONE {
                                slot_of[d] = (p.cols.len() - row) as u32;
                                p.cols.push(d as u32);
                            }
                            p.pairs.push(Pair {
                                k: small(k),
                                col: small(slot_of[d] as usize),
                                k2: small(k2 as usize - offsets[d]),
                            });
                        }
                    }
                    p.diagonal.push(match slot_of[c] {
                        NONE => usize::MAX,
                        i => row + i as usize,
                    });
                    for &d in &p.cols[row..] {
                        slot_of[d as usize] = NONE;
                    }
                }
            }
            p.start.push(p.cols.len());
            p.pair_start.push(p.pairs.len());
        }
        p.col_first = p
            .cols
            .iter()
            .map(|&d| u32::try_from(offsets[d as usize]).expect("fewer than 2³² ring entries"))
            .collect();
        p
    }

    fn is_for(&self, offsets: &[usize], vertices: &[u32]) -> bool {
        self.offsets == offsets && self.vertices == vertices
    }
}

/// Rows per slice of [`CellMatrix`]'s layout: a divisor of [`crate::par::BLOCK`],
/// so that the blocks of a parallel product start at slices.
const SLICE: usize = 8;
const _: () = assert!(crate::par::BLOCK.is_multiple_of(SLICE));

/// A sparse cell-by-cell matrix, stored in slices of [`SLICE`] rows
/// ("sliced ELL"): slice s holds its rows' entries column by column, entry j
/// of its row r at `offset[s] + j · SLICE + r`, rows shorter than the slice's
/// longest padded with zeros. A product then runs the slice's rows side by
/// side, with no branch at a row's end; each row is still summed in its own
/// order, and the padding adds zeros, so the sums are those of compressed rows.
#[derive(Clone, Debug, Default)]
struct CellMatrix {
    offset: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<f64>,
    diagonal: Vec<f64>,
}

impl CellMatrix {
    /// The matrix whose row c has the entries `vals[start[c]..start[c + 1]]` in
    /// the columns `cols[…]`.
    fn from_rows(start: &[usize], cols: &[u32], vals: &[f64], diagonal: Vec<f64>) -> Self {
        let n = start.len() - 1;
        let slices = n.div_ceil(SLICE);
        let rows = |s: usize| s * SLICE..((s + 1) * SLICE).min(n);
        let mut offset = Vec::with_capacity(slices + 1);
        offset.push(0);
        for s in 0..slices {
            let width = rows(s).map(|r| start[r + 1] - start[r]).max().unwrap_or(0);
            offset.push(offset[s] + width * SLICE);
        }
        let mut m = CellMatrix {
            cols: vec![0; offset[slices]],
            vals: vec![0.0; offset[slices]],
            offset,
            diagonal,
        };
        for s in 0..slices {
            for r in rows(s) {
                for (j, slot) in (start[r]..start[r + 1]).enumerate() {
                    let at = m.offset[s] + j * SLICE + (r - s * SLICE);
                    m.cols[at] = cols[slot];
                    m.vals[at] = vals[slot];
                }
            }
        }
        m
    }

    /// out = A x.
    fn apply(&self, x: &[f64], out: &mut [f64]) {
        crate::par::for_each_block(out, |first, out| {
            for (i, rows) in out.chunks_mut(SLICE).enumerate() {
                let s = first / SLICE + i;
                let range = self.offset[s]..self.offset[s + 1];
                // −0.0, the start of a sum of floats: the bits of `Iterator::sum`.
                let mut sum = [-0.0f64; SLICE];
                for (cols, vals) in self.cols[range.clone()]
                    .chunks_exact(SLICE)
                    .zip(self.vals[range].chunks_exact(SLICE))
                {
                    for r in 0..SLICE {
                        sum[r] += vals[r] * x[cols[r] as usize];
                    }
                }
                // Element by element: a copy of a length unknown to the compiler
                // would call `memmove` for every slice.
                for (out, sum) in rows.iter_mut().zip(sum) {
                    *out = sum;
                }
            }
        });
    }
}

impl VolumeJacobian {
    /// Recomputes volumes and gradients for the tissue's current positions.
    pub fn compute(&mut self, t: &Tissue, pinned_basal: bool) {
        self.compute_weighted(t, pinned_basal, &[]);
    }

    /// As [`VolumeJacobian::compute`], with every vertex's gradient entries scaled
    /// by √m_v for a per-vertex mobility m (empty: all 1), so that J Jᵀ becomes
    /// J M Jᵀ.
    pub fn compute_weighted(&mut self, t: &Tissue, pinned_basal: bool, mobility: &[f64]) {
        self.at = None;
        self.fill(t, pinned_basal, mobility, None);
        if mobility.is_empty() {
            self.remember_positions(t, pinned_basal);
        }
    }

    /// [`VolumeJacobian::compute`] for the cells whose ring or vertex positions
    /// changed since the last unweighted compute (every cell after a weighted
    /// one, or in another box or pinning); the others keep their entries, which
    /// are the bits a compute would give them. Returns how many cells it
    /// recomputed.
    pub fn update(&mut self, t: &Tissue, pinned_basal: bool) -> usize {
        let Some(at) = self.at.take().filter(|at| {
            at.bbox == t.bbox
                && at.pinned_basal == pinned_basal
                && at.apical.len() == t.n_vertices()
                && self.entries.offsets.len() == t.n_cells() + 1
        }) else {
            self.compute(t, pinned_basal);
            return t.n_cells();
        };
        let mut current = std::mem::take(&mut self.current);
        current.clear();
        current.extend((0..t.n_cells()).map(|c| self.is_current(&at, t, c)));
        let stale = current.iter().filter(|&&kept| !kept).count();
        self.at = Some(at);
        if stale > 0 {
            let mut old = std::mem::take(&mut self.old);
            std::mem::swap(&mut old, &mut self.entries);
            self.fill(t, pinned_basal, &[], Some((&old, &current)));
            self.old = old;
            self.remember_positions(t, pinned_basal);
        }
        self.current = current;
        stale
    }

    /// Whether cell `c`'s entries, computed at `at`, are those of its current
    /// ring and vertex positions.
    fn is_current(&self, at: &ComputedAt, t: &Tissue, c: usize) -> bool {
        let ring = &t.cells[c];
        ring[..] == self.entries.vertices[self.entries.offsets[c]..self.entries.offsets[c + 1]]
            && ring.iter().all(|&v| {
                let v = v as usize;
                same_bits(&t.apical[v], &at.apical[v]) && same_bits(&t.basal[v], &at.basal[v])
            })
    }

    fn remember_positions(&mut self, t: &Tissue, pinned_basal: bool) {
        let mut at = self.at.take().unwrap_or_else(|| ComputedAt {
            apical: Vec::new(),
            basal: Vec::new(),
            bbox: t.bbox,
            pinned_basal,
        });
        at.apical.clone_from(&t.apical);
        at.basal.clone_from(&t.basal);
        at.bbox = t.bbox;
        at.pinned_basal = pinned_basal;
        self.at = Some(at);
    }

    /// Lays out the entries for the current rings and computes every cell's,
    /// or, given the entries before and which cells are current in them,
    /// copies those cells' entries.
    fn fill(
        &mut self,
        t: &Tissue,
        pinned_basal: bool,
        mobility: &[f64],
        before: Option<(&Entries, &[bool])>,
    ) {
        self.normal = std::sync::OnceLock::new();
        self.entries.offsets.clear();
        self.entries.offsets.push(0);
        self.entries.vertices.clear();
        for ring in &t.cells {
            self.entries.vertices.extend_from_slice(ring);
            self.entries.offsets.push(self.entries.vertices.len());
        }
        let entries = self.entries.vertices.len();
        self.entries.volumes.clear();
        self.entries.volumes.resize(t.n_cells(), 0.0);
        self.entries.apical.clear();
        self.entries.apical.resize(entries, V3::zeros());
        self.entries.basal.clear();
        self.entries.basal.resize(entries, V3::zeros());
        let offsets = &self.entries.offsets;
        let apical = crate::par::split_by_blocks(&mut self.entries.apical, offsets);
        let basal = crate::par::split_by_blocks(&mut self.entries.basal, offsets);
        let volumes = self.entries.volumes.chunks_mut(crate::par::BLOCK);
        let parts: Vec<_> = apical.into_iter().zip(basal).zip(volumes).collect();
        crate::par::for_each_part(parts, |(((cells, ga), (_, gb)), volumes)| {
            let mut pts = CellPoints::new();
            let base = offsets[cells.start];
            for (c, volume) in cells.zip(volumes) {
                let range = offsets[c] - base..offsets[c + 1] - base;
                let (ga, gb) = (&mut ga[range.clone()], &mut gb[range]);
                if let Some((old, _)) = before.filter(|(_, current)| current[c]) {
                    let kept = old.offsets[c]..old.offsets[c + 1];
                    ga.copy_from_slice(&old.apical[kept.clone()]);
                    gb.copy_from_slice(&old.basal[kept]);
                    *volume = old.volumes[c];
                    continue;
                }
                pts.load(t, c);
                *volume = cell_volume_grad(&pts.apical, &pts.basal, ga, gb);
                if pinned_basal {
                    for g in gb.iter_mut() {
                        g.z = 0.0;
                    }
                }
                if !mobility.is_empty() {
                    for ((&v, a), b) in t.cells[c].iter().zip(ga).zip(gb) {
                        let s = mobility[v as usize].sqrt();
                        *a *= s;
                        *b *= s;
                    }
                }
            }
        });
        if !self
            .pattern
            .is_for(&self.entries.offsets, &self.entries.vertices)
        {
            self.pattern = Pattern::build(
                &self.entries.offsets,
                &self.entries.vertices,
                t.n_vertices(),
                Some(&self.pattern),
            );
        }
    }

    fn n_cells(&self) -> usize {
        self.entries.volumes.len()
    }

    /// out = Jᵀ μ = Σ_c μ_c ∇V_c (overwrites `out`).
    pub fn transpose_into(&self, mu: &[f64], out: &mut Gradient) {
        for g in out.iter_mut() {
            *g = V3::zeros();
        }
        for (c, &m) in mu.iter().enumerate() {
            for k in self.entries.offsets[c]..self.entries.offsets[c + 1] {
                let v = self.entries.vertices[k] as usize;
                out.apical[v] += m * self.entries.apical[k];
                out.basal[v] += m * self.entries.basal[k];
            }
        }
    }

    /// Adds to `out` each cell's volume rate from the box alone, when the box
    /// deforms at the logarithmic rate `a` and the vertices stand still: the
    /// cells that straddle the boundary see their far vertices move with the
    /// box's edge, by a ∘ (shift of the image they use).
    fn add_box_rate(&self, t: &Tissue, a: (f64, f64), out: &mut [f64]) {
        let rate =
            |x: V3, seen: V3| -> V3 { V3::new(a.0 * (seen.x - x.x), a.1 * (seen.y - x.y), 0.0) };
        for (c, o) in out.iter_mut().enumerate() {
            let ring = &t.cells[c];
            let origin = t.apical[ring[0] as usize];
            let mut s = 0.0;
            for (k, &v) in (self.entries.offsets[c]..self.entries.offsets[c + 1]).zip(ring) {
                let pa = t.apical[v as usize];
                // Both layers of a vertex use the same image (lateral edges are
                // stored whole).
                let shift = rate(pa, origin + t.bbox.min_image(pa - origin));
                s += (self.entries.apical[k] + self.entries.basal[k]).dot(&shift);
            }
            *o += s;
        }
    }

    /// out = J x.
    fn apply(&self, x: &Gradient, out: &mut [f64]) {
        crate::par::for_each_block(out, |first, out| {
            for (c, o) in (first..).zip(out) {
                let mut s = 0.0;
                for k in self.entries.offsets[c]..self.entries.offsets[c + 1] {
                    let v = self.entries.vertices[k] as usize;
                    s += self.entries.apical[k].dot(&x.apical[v])
                        + self.entries.basal[k].dot(&x.basal[v]);
                }
                *o = s;
            }
        });
    }

    /// J Jᵀ: entry (c, d) = Σ_v ∇_v V_c · ∇_v V_d over the vertices v that cells c
    /// and d share (both layers), on the sparsity of [`Pattern`].
    fn assemble(&self) -> CellMatrix {
        let p = &self.pattern;
        let mut vals = vec![0.0; p.cols.len()];
        // Row c's pairs land in row c's slots only: rows assemble independently.
        let parts = crate::par::split_by_blocks(&mut vals, &p.start);
        crate::par::for_each_part(parts, |(rows, vals)| {
            let base = p.start[rows.start];
            for c in rows {
                let (first, row) = (self.entries.offsets[c], p.start[c]);
                for pair in &p.pairs[p.pair_start[c]..p.pair_start[c + 1]] {
                    let slot = row + pair.col as usize;
                    let k = first + pair.k as usize;
                    let k2 = p.col_first[slot] as usize + pair.k2 as usize;
                    vals[slot - base] += self.entries.apical[k].dot(&self.entries.apical[k2])
                        + self.entries.basal[k].dot(&self.entries.basal[k2]);
                }
            }
        });
        let diagonal = p
            .diagonal
            .iter()
            .map(|&i| if i == usize::MAX { 0.0 } else { vals[i] })
            .collect();
        CellMatrix::from_rows(&p.start, &p.cols, &vals, diagonal)
    }

    /// Solves (J Jᵀ) μ = rhs by preconditioned conjugate gradients to a relative
    /// residual of `rel_tol`; returns the number of iterations.
    pub fn solve(&self, rhs: &[f64], mu: &mut [f64], rel_tol: f64, max_iter: usize) -> usize {
        let n = self.n_cells();
        let a = self.normal.get_or_init(|| self.assemble());
        let diag = &a.diagonal;
        let mut gp = vec![0.0; n];
        a.apply(mu, &mut gp);
        let mut r: Vec<f64> = rhs.iter().zip(&gp).map(|(b, a)| b - a).collect();
        let bnorm = rhs.iter().map(|x| x * x).sum::<f64>().sqrt();
        if bnorm == 0.0 {
            mu.iter_mut().for_each(|m| *m = 0.0);
            return 0;
        }
        let mut z: Vec<f64> = r.iter().zip(diag).map(|(r, d)| r / d).collect();
        let mut p = z.clone();
        let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        for it in 0..max_iter {
            let rnorm = r.iter().map(|x| x * x).sum::<f64>().sqrt();
            if rnorm <= rel_tol * bnorm {
                return it;
            }
            a.apply(&p, &mut gp);
            let pap: f64 = p.iter().zip(&gp).map(|(a, b)| a * b).sum();
            // J Jᵀ is positive definite; a non-positive curvature means round-off
            // has taken over (or NaN): stop with the best iterate.
            if pap.is_nan() || pap <= 0.0 {
                return it;
            }
            let a = rz / pap;
            for i in 0..n {
                mu[i] += a * p[i];
                r[i] -= a * gp[i];
            }
            for i in 0..n {
                z[i] = r[i] / diag[i];
            }
            let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
            let b = rz_new / rz;
            rz = rz_new;
            for i in 0..n {
                p[i] = z[i] + b * p[i];
            }
        }
        max_iter
    }
}

/// Scratch memory of the projection, kept between steps to avoid reallocation.
#[derive(Clone, Debug, Default)]
pub struct Projector {
    /// The last Jacobian computed: a projection whose check computed it at
    /// its final positions leaves it for the next force projection, which
    /// recomputes only the cells that T1s have changed since.
    jacobian: VolumeJacobian,
    /// The Jacobian is the unweighted one of this step's force projection, for
    /// the current rings: the projection after the move may reuse it.
    chord_ready: bool,
    volumes: Vec<f64>,
    mu: Vec<f64>,
    rhs: Vec<f64>,
    shift: Option<Gradient>,
    /// Scratch of [`Projector::project_near`]: each vertex's index among the
    /// vertices it moves (`NONE` elsewhere, and between calls).
    local_index: Vec<u32>,
}

/// Most cells [`Projector::project_near`] solves for with a dense system; a
/// larger neighbourhood (many T1s at once) goes to the global projection.
const MAX_LOCAL_CELLS: usize = 400;

/// One ring entry of a cell in a local projection: the moved vertex it names
/// (its local index), the cell's local index and ∂V/∂(apical, basal).
#[derive(Clone, Copy)]
struct LocalEntry {
    vertex: u32,
    cell: u32,
    apical: V3,
    basal: V3,
}

/// Corrections with one Jacobian before the projection computes a fresh one.
const MAX_CHORD: usize = 4;

impl Projector {
    /// Moves the vertices along the volume gradients until every cell volume is
    /// within `settings.tolerance` of the target.
    pub fn project(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
    ) -> Result<ProjectionStats, ConstraintError> {
        self.project_weighted(t, settings, &[])
    }

    /// [`Projector::project`] in the metric of a per-vertex mobility m (empty: all
    /// 1): r ← r + M Jᵀμ with (J M Jᵀ) μ = 1 − V. Vertices of low mobility take
    /// little part in restoring the volumes; the simulation uses this to keep the
    /// projection from scrambling the 0.001-long edges that T1s have just made.
    pub fn project_weighted(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        mobility: &[f64],
    ) -> Result<ProjectionStats, ConstraintError> {
        self.chord_ready = false;
        self.correct(t, settings, mobility, true, None)
    }

    /// [`Projector::project`] right after a step whose force
    /// [`Projector::constrain_force`] made tangent: the corrections start from that
    /// force projection's Jacobian and its assembled J Jᵀ, so a step computes one
    /// Jacobian instead of two. Without it the first correction computes one.
    /// `guess` holds the last step's first correction μ and starts this one's
    /// solve (the O(dt²) volume error of a move changes slowly); it belongs to
    /// the run's state, so a resumed run solves from the same guess.
    /// `first_rate` holds the rate (error after over error before) of the last
    /// step's first correction, which forecasts this one's (it belongs to the run
    /// state for the same reason).
    pub fn project_after_step(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        guess: &mut Vec<f64>,
        first_rate: &mut Option<f64>,
    ) -> Result<ProjectionStats, ConstraintError> {
        let fresh = !std::mem::take(&mut self.chord_ready);
        self.correct(t, settings, &[], fresh, Some((guess, first_rate)))
    }

    /// Moves the vertices along the (weighted) volume gradients until every volume
    /// is within tolerance: Newton's method with the Jacobian held fixed (the
    /// chord method) and refreshed only after [`MAX_CHORD`] corrections. A step
    /// leaves a volume error of O(dt²) and a Jacobian from its start is O(dt) off,
    /// so each correction shrinks the error by O(dt) (5e-6 → 4e-9 → 3e-12 at
    /// dt = 0.005). A check evaluates the volumes only, unless the rate of the
    /// last correction says this one reached the tolerance: then it computes
    /// the whole Jacobian, which the next step's force projection reuses (the
    /// same bits as computing it there). A wrong forecast costs a Jacobian and
    /// turns the next correction into a Newton one.
    fn correct(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        mobility: &[f64],
        mut need_jacobian: bool,
        memory: Option<(&mut Vec<f64>, &mut Option<f64>)>,
    ) -> Result<ProjectionStats, ConstraintError> {
        let (mut guess, mut first_rate) = memory.unzip();
        let mut stats = ProjectionStats::default();
        let nv = t.n_vertices();
        let mut since_jacobian = 0;
        // The last two volume errors, and the chord's rate of convergence they give.
        let mut errors: [Option<f64>; 2] = [None, None];
        let rate_of = |errors: [Option<f64>; 2]| match errors {
            [Some(before), Some(after)] => Some(after / before),
            _ => None,
        };
        loop {
            // Where the last rate (this projection's, or for its first correction
            // the last step's) says this correction reached the tolerance with a
            // factor 2 to spare, its check computes the Jacobian rather than the
            // volumes alone: the next force projection, at these very positions,
            // then reuses it.
            let rate = rate_of(errors).or(first_rate.as_deref().copied().flatten());
            if let (Some(rate), Some(after)) = (rate, errors[1])
                && mobility.is_empty()
                && 2.0 * after * rate <= settings.tolerance
            {
                need_jacobian = true;
            }
            if need_jacobian {
                self.jacobian
                    .compute_weighted(t, settings.pinned_basal, mobility);
                self.volumes.clone_from(&self.jacobian.entries.volumes);
                since_jacobian = 0;
                need_jacobian = false;
            } else {
                cell_volumes_into(t, &mut self.volumes);
            }
            let (worst, err) = max_error(&self.volumes, settings.target)?;
            stats.max_error = err;
            errors = [errors[1], Some(err)];
            if let (1, Some(r)) = (stats.newton_iterations, first_rate.as_deref_mut()) {
                *r = rate_of(errors);
            }
            if err <= settings.tolerance {
                return Ok(stats);
            }
            if stats.newton_iterations == settings.max_newton {
                return Err(ConstraintError::NotConverged {
                    cell: worst,
                    error: err,
                    iterations: stats.newton_iterations,
                });
            }
            if since_jacobian == MAX_CHORD {
                need_jacobian = true;
                continue;
            }
            self.rhs.clear();
            self.rhs
                .extend(self.volumes.iter().map(|v| settings.target - v));
            let first = stats.newton_iterations == 0;
            let start = guess
                .as_deref()
                .filter(|g| first && g.len() == self.rhs.len());
            if let Some(g) = start {
                self.mu.clone_from(g);
            } else {
                self.mu.clear();
                self.mu.resize(self.rhs.len(), 0.0);
            }
            // The correction need only bring the error a decade below tolerance.
            let rel_tol = (0.1 * settings.tolerance / err).clamp(1e-6, 0.1);
            stats.cg_iterations +=
                self.jacobian
                    .solve(&self.rhs, &mut self.mu, rel_tol, settings.max_cg);
            if let Some(g) = guess.as_deref_mut().filter(|_| first) {
                g.clone_from(&self.mu);
            }
            let shift = self.shift.get_or_insert_with(|| Gradient::zeros(nv));
            shift.reset(nv);
            self.jacobian.transpose_into(&self.mu, shift);
            if !mobility.is_empty() {
                for (v, &m) in mobility.iter().enumerate() {
                    let s = m.sqrt();
                    shift.apical[v] *= s;
                    shift.basal[v] *= s;
                }
            }
            for (p, d) in t.apical.iter_mut().zip(&shift.apical) {
                *p += d;
            }
            for (p, d) in t.basal.iter_mut().zip(&shift.basal) {
                *p += d;
            }
            t.wrap_positions();
            stats.newton_iterations += 1;
            since_jacobian += 1;
        }
    }

    /// Restores the volumes that topology changes at the vertices `touched`
    /// disturbed, moving only the vertices of the cells that contain them (the
    /// touched ones with mobility `touched_mobility`, the others with 1): Newton's
    /// method on the cells that contain any of those vertices, whose volumes
    /// are the only ones that can change, with their small J M Jᵀ solved densely.
    /// Every other vertex keeps its position to the bit, so the cost is that of
    /// the neighbourhood, not of the tissue. It falls back to
    /// [`Projector::project_weighted`] (every vertex mobile) for a neighbourhood
    /// of more than 400 cells or a singular system.
    pub fn project_near(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        touched: &[u32],
        touched_mobility: f64,
    ) -> Result<ProjectionStats, ConstraintError> {
        let nv = t.n_vertices();
        self.local_index.resize(nv, NONE);
        let mut touched = touched.to_vec();
        touched.sort_unstable();
        touched.dedup();
        let is_touched = |v: &u32| touched.binary_search(v).is_ok();
        // The moved vertices: every vertex of a cell that has a touched one.
        let mut moved: Vec<u32> = Vec::new();
        for ring in t.cells.iter().filter(|r| r.iter().any(is_touched)) {
            for &v in ring {
                if self.local_index[v as usize] == NONE {
                    self.local_index[v as usize] = moved.len() as u32;
                    moved.push(v);
                }
            }
        }
        let cells: Vec<usize> = (0..t.n_cells())
            .filter(|&c| {
                t.cells[c]
                    .iter()
                    .any(|&v| self.local_index[v as usize] != NONE)
            })
            .collect();
        let result = if cells.len() > MAX_LOCAL_CELLS {
            None
        } else {
            let mobility: Vec<f64> = moved
                .iter()
                .map(|v| if is_touched(v) { touched_mobility } else { 1.0 })
                .collect();
            self.newton_near(t, settings, &cells, &moved, &mobility)
        };
        for &v in &moved {
            self.local_index[v as usize] = NONE;
        }
        match result {
            Some(r) => r,
            None => {
                let mut mobility = vec![1.0; nv];
                for &v in &touched {
                    mobility[v as usize] = touched_mobility;
                }
                self.project_weighted(t, settings, &mobility)
            }
        }
    }

    /// The Newton iterations of [`Projector::project_near`] on `cells`, moving
    /// `moved` (indexed by `self.local_index`) with `mobility`; `None` if
    /// J M Jᵀ is singular.
    fn newton_near(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        cells: &[usize],
        moved: &[u32],
        mobility: &[f64],
    ) -> Option<Result<ProjectionStats, ConstraintError>> {
        self.chord_ready = false;
        let nr = cells.len();
        let mut stats = ProjectionStats::default();
        let mut pts = CellPoints::new();
        let (mut ga, mut gb) = (Vec::new(), Vec::new());
        let mut entries: Vec<LocalEntry> = Vec::new();
        let mut residual = nalgebra::DVector::zeros(nr);
        loop {
            entries.clear();
            let mut worst = (0, 0.0);
            for (i, &c) in cells.iter().enumerate() {
                pts.load(t, c);
                let n = pts.apical.len();
                ga.clear();
                ga.resize(n, V3::zeros());
                gb.clear();
                gb.resize(n, V3::zeros());
                let v = cell_volume_grad(&pts.apical, &pts.basal, &mut ga, &mut gb);
                if !v.is_finite() {
                    return Some(Err(ConstraintError::NonFinite { cell: c }));
                }
                residual[i] = settings.target - v;
                if residual[i].abs() > worst.1 {
                    worst = (c, residual[i].abs());
                }
                for (k, &vertex) in t.cells[c].iter().enumerate() {
                    let local = self.local_index[vertex as usize];
                    if local != NONE {
                        let mut basal = gb[k];
                        if settings.pinned_basal {
                            basal.z = 0.0;
                        }
                        entries.push(LocalEntry {
                            vertex: local,
                            cell: i as u32,
                            apical: ga[k],
                            basal,
                        });
                    }
                }
            }
            stats.max_error = worst.1;
            if worst.1 <= settings.tolerance {
                return Some(Ok(stats));
            }
            if stats.newton_iterations == settings.max_newton {
                return Some(Err(ConstraintError::NotConverged {
                    cell: worst.0,
                    error: worst.1,
                    iterations: stats.newton_iterations,
                }));
            }
            // J M Jᵀ: products of the entries that name the same vertex.
            entries.sort_by_key(|e| (e.vertex, e.cell));
            let mut a = nalgebra::DMatrix::<f64>::zeros(nr, nr);
            for group in entries.chunk_by(|x, y| x.vertex == y.vertex) {
                let m = mobility[group[0].vertex as usize];
                for x in group {
                    for y in group {
                        a[(x.cell as usize, y.cell as usize)] +=
                            m * (x.apical.dot(&y.apical) + x.basal.dot(&y.basal));
                    }
                }
            }
            let mu = a.cholesky()?.solve(&residual);
            // r ← r + M Jᵀ μ on the moved vertices.
            for group in entries.chunk_by(|x, y| x.vertex == y.vertex) {
                let local = group[0].vertex as usize;
                let m = mobility[local];
                let (mut da, mut db) = (V3::zeros(), V3::zeros());
                for x in group {
                    da += mu[x.cell as usize] * x.apical;
                    db += mu[x.cell as usize] * x.basal;
                }
                let v = moved[local] as usize;
                t.apical[v] += m * da;
                t.basal[v] += m * db;
                t.wrap_vertex(v);
            }
            stats.newton_iterations += 1;
        }
    }

    /// Replaces `force` by its component tangent to the constraint manifold,
    /// F − Jᵀλ with (J Jᵀ) λ = J F, solved to a relative residual `rel_tol`
    /// starting from the given `lambda` (the Lagrange multipliers, one per cell;
    /// −λ_c ∇V_c is cell c's pressure force). Returns the CG iterations.
    ///
    /// With `affine_rate` = a = (L̇_x/L_x, L̇_y/L_y) of a deforming box, the
    /// velocity a ∘ r that carries the vertices with the box is added to the force
    /// first, and the volume rate the box itself gives the cells that straddle its
    /// boundary joins J F, so that the total volume rate is zero.
    pub fn constrain_force(
        &mut self,
        t: &Tissue,
        force: &mut Gradient,
        pinned_basal: bool,
        lambda: &mut Vec<f64>,
        rel_tol: f64,
        affine_rate: Option<(f64, f64)>,
    ) -> usize {
        let nv = t.n_vertices();
        if let Some((ax, ay)) = affine_rate {
            for (f, p) in force.iter_mut().zip(t.apical.iter().chain(&t.basal)) {
                f.x += ax * p.x;
                f.y += ay * p.y;
            }
        }
        if pinned_basal {
            force.pin_basal_z();
        }
        self.jacobian.update(t, pinned_basal);
        self.chord_ready = true;
        let n = t.n_cells();
        lambda.resize(n, 0.0);
        self.rhs.clear();
        self.rhs.resize(n, 0.0);
        self.jacobian.apply(force, &mut self.rhs);
        if let Some(a) = affine_rate {
            self.jacobian.add_box_rate(t, a, &mut self.rhs);
        }
        let iterations = self.jacobian.solve(&self.rhs, lambda, rel_tol, 10_000);
        let shift = self.shift.get_or_insert_with(|| Gradient::zeros(nv));
        shift.reset(nv);
        self.jacobian.transpose_into(lambda, shift);
        for (f, d) in force.iter_mut().zip(shift.iter()) {
            *f -= d;
        }
        iterations
    }
}

/// The worst cell and its |V − target|.
fn max_error(volumes: &[f64], target: f64) -> Result<(usize, f64), ConstraintError> {
    let mut worst = (0, 0.0);
    for (c, v) in volumes.iter().enumerate() {
        if !v.is_finite() {
            return Err(ConstraintError::NonFinite { cell: c });
        }
        let e = (v - target).abs();
        if e > worst.1 {
            worst = (c, e);
        }
    }
    Ok(worst)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::energy::Energy;
    use crate::geometry::cell_volumes;

    /// Uniform numbers in [−½, ½) from a fixed-seed LCG.
    fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// A 6 × 6 honeycomb with every position moved by up to ±0.025.
    fn noisy_honeycomb(rnd: &mut impl FnMut() -> f64) -> Tissue {
        let mut t = crate::honeycomb(6, 6, 2.0).unwrap();
        for p in t.apical.iter_mut().chain(t.basal.iter_mut()) {
            *p += V3::new(0.05 * rnd(), 0.05 * rnd(), 0.05 * rnd());
        }
        t
    }

    /// One explicit step of the constrained flow at `dt`, then the chord projection
    /// with the step's own Jacobian, against Newton's method (fresh Jacobians) from
    /// the same moved positions: both land on the manifold, within O(dt · error) of
    /// each other, and the chord needs no new Jacobian to get there.
    #[test]
    fn the_chord_projection_reaches_the_manifold_near_newtons_point() {
        let settings = VolumeConstraint::default();
        let mut t = noisy_honeycomb(&mut uniform(3));
        Projector::default().project(&mut t, &settings).unwrap();
        let energy = Energy::new(0.6, 1.4, None);
        let mut force = Gradient::zeros(t.n_vertices());
        energy.gradient(&t, &mut force);
        force.iter_mut().for_each(|f| *f = -*f);
        let mut chord = Projector::default();
        let mut lambda = Vec::new();
        chord.constrain_force(&t, &mut force, false, &mut lambda, 1e-10, None);
        let dt = 0.01;
        for (p, f) in t.apical.iter_mut().zip(&force.apical) {
            *p += dt * f;
        }
        for (p, f) in t.basal.iter_mut().zip(&force.basal) {
            *p += dt * f;
        }
        let moved_error = cell_volumes(&t)
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(moved_error > 1e3 * settings.tolerance, "{moved_error:e}");
        let mut newton_t = t.clone();
        let newton = Projector::default()
            .project(&mut newton_t, &settings)
            .unwrap();
        let mut guess = Vec::new();
        let stats = chord
            .project_after_step(&mut t, &settings, &mut guess, &mut None)
            .unwrap();
        assert!(stats.max_error <= settings.tolerance);
        assert!(stats.newton_iterations <= 3, "{stats:?}");
        assert!(newton.max_error <= settings.tolerance);
        assert_eq!(guess.len(), t.n_cells());
        for v in cell_volumes(&t) {
            assert!((v - 1.0).abs() <= settings.tolerance, "{v}");
        }
        let gap = t
            .apical
            .iter()
            .zip(&newton_t.apical)
            .chain(t.basal.iter().zip(&newton_t.basal))
            .map(|(a, b)| t.bbox.min_image(a - b).norm())
            .fold(0.0, f64::max);
        assert!(
            gap < 10.0 * dt * moved_error,
            "gap {gap:e}, error {moved_error:e}"
        );
        // The rate of the first correction foretold that the second would
        // converge, so its check computed the Jacobian there: the next force
        // projection reuses it and gets the bits of a fresh one.
        assert!(stats.newton_iterations >= 2, "{stats:?}");
        assert_eq!(
            chord.jacobian.clone().update(&t, false),
            0,
            "nothing to recompute"
        );
        let mut reused = Gradient::zeros(t.n_vertices());
        energy.gradient(&t, &mut reused);
        reused.iter_mut().for_each(|f| *f = -*f);
        let mut fresh = reused.clone();
        let (mut lambda_reused, mut lambda_fresh) = (lambda.clone(), lambda);
        chord.constrain_force(&t, &mut reused, false, &mut lambda_reused, 1e-10, None);
        Projector::default().constrain_force(&t, &mut fresh, false, &mut lambda_fresh, 1e-10, None);
        assert_eq!(reused, fresh);
        assert_eq!(lambda_reused, lambda_fresh);
    }

    /// At a tolerance one correction meets, the rate of the last step's first
    /// correction forecasts this step's: its check computes the Jacobian, which
    /// the next force projection reuses.
    #[test]
    fn the_last_steps_rate_forecasts_a_single_correction() {
        let settings = VolumeConstraint {
            tolerance: 1e-8,
            ..Default::default()
        };
        let mut t = noisy_honeycomb(&mut uniform(4));
        let mut projector = Projector::default();
        projector.project(&mut t, &settings).unwrap();
        let energy = Energy::new(0.6, 1.4, None);
        let (mut lambda, mut guess, mut rate) = (Vec::new(), Vec::new(), None);
        for step in 0..2 {
            let mut force = Gradient::zeros(t.n_vertices());
            energy.gradient(&t, &mut force);
            force.iter_mut().for_each(|f| *f = -*f);
            projector.constrain_force(&t, &mut force, false, &mut lambda, 1e-10, None);
            for (p, f) in t.apical.iter_mut().zip(&force.apical) {
                *p += 0.002 * f;
            }
            for (p, f) in t.basal.iter_mut().zip(&force.basal) {
                *p += 0.002 * f;
            }
            let stats = projector
                .project_after_step(&mut t, &settings, &mut guess, &mut rate)
                .unwrap();
            assert_eq!(stats.newton_iterations, 1, "step {step}: {stats:?}");
            let q = rate.expect("the first correction's rate is kept");
            assert!(q > 0.0 && q < 0.1, "rate {q}");
            // Without a forecast (the first step) the check evaluated volumes
            // only, and the next force projection computes every cell.
            let stale = projector.jacobian.clone().update(&t, false);
            assert_eq!(
                stale,
                if step == 1 { 0 } else { t.n_cells() },
                "step {step}"
            );
        }
    }

    /// Largest volume error over all cells.
    fn worst_volume_error(t: &Tissue) -> f64 {
        cell_volumes(t)
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max)
    }

    /// The default settings and a noisy honeycomb from `seed`, with a free basal
    /// plane and then with a pinned one (basal vertices at z = 0).
    fn free_and_pinned(seed: u64) -> impl Iterator<Item = (VolumeConstraint, Tissue)> {
        [false, true].into_iter().map(move |pinned| {
            let mut t = noisy_honeycomb(&mut uniform(seed));
            if pinned {
                t.basal.iter_mut().for_each(|p| p.z = 0.0);
            }
            let settings = VolumeConstraint {
                pinned_basal: pinned,
                ..VolumeConstraint::default()
            };
            (settings, t)
        })
    }

    /// Merges junction 7, calls `f` with the tissue and the vertices the merge
    /// moved, splits the rosette and calls `f` again with the split's vertices.
    fn merge_then_split(t: &mut Tissue, mut f: impl FnMut(&mut Tissue, &[u32])) {
        let r = crate::topology::merge_junction(t, 7, 1).unwrap();
        f(t, &[r.vertex]);
        crate::topology::split_rosette(t, 0, 0.0005);
        f(t, &[r.vertex, r.spare_vertex]);
    }

    /// After a merge and after a split, the local projection brings every cell
    /// back to volume 1 while every vertex outside the cells that hold the T1's
    /// vertices keeps its position to the bit, and the T1's own vertices (at low
    /// mobility) move far less than their neighbours; with the basal plane
    /// pinned, no basal vertex leaves z = 0.
    #[test]
    fn the_local_projection_after_a_t1_moves_only_the_cells_around_it() {
        for (settings, mut t) in free_and_pinned(17) {
            let pinned = settings.pinned_basal;
            Projector::default().project(&mut t, &settings).unwrap();
            merge_then_split(&mut t, |t, touched| {
                assert!(worst_volume_error(t) > 1e3 * settings.tolerance);
                let before = t.clone();
                let stats = Projector::default()
                    .project_near(t, &settings, touched, 1e-3)
                    .unwrap();
                assert!(stats.newton_iterations <= 4, "{stats:?}");
                assert!(worst_volume_error(t) <= settings.tolerance);
                let near: Vec<bool> = (0..t.n_vertices())
                    .map(|v| {
                        t.cells.iter().any(|ring| {
                            ring.contains(&(v as u32)) && ring.iter().any(|u| touched.contains(u))
                        })
                    })
                    .collect();
                let moved = |v: usize| {
                    t.bbox.min_image(t.apical[v] - before.apical[v]).norm()
                        + (t.lateral_edge(v) - before.lateral_edge(v)).norm()
                };
                let mut largest = 0.0f64;
                for (v, &near) in near.iter().enumerate() {
                    if near {
                        largest = largest.max(moved(v));
                    } else {
                        assert_eq!(t.apical[v], before.apical[v], "vertex {v}");
                        assert_eq!(t.basal[v], before.basal[v], "vertex {v}");
                    }
                    if pinned {
                        assert_eq!(t.basal[v].z, 0.0);
                    }
                }
                for &v in touched {
                    assert!(
                        moved(v as usize) < 1e-2 * largest,
                        "{} vs {largest}",
                        moved(v as usize)
                    );
                }
            });
        }
    }

    /// Changes at every vertex make a neighbourhood of the whole tissue: the
    /// local projection hands it to the global one, which restores it too.
    #[test]
    fn the_local_projection_leaves_a_large_neighbourhood_to_the_global_one() {
        let settings = VolumeConstraint::default();
        let mut t = crate::honeycomb(24, 24, 2.0).unwrap();
        let mut rnd = uniform(23);
        for p in t.apical.iter_mut().chain(t.basal.iter_mut()) {
            *p += V3::new(0.02 * rnd(), 0.02 * rnd(), 0.02 * rnd());
        }
        assert!(t.n_cells() > MAX_LOCAL_CELLS);
        let touched: Vec<u32> = (0..t.n_vertices() as u32).step_by(3).collect();
        let stats = Projector::default()
            .project_near(&mut t, &settings, &touched, 1e-3)
            .unwrap();
        assert!(stats.cg_iterations > 0, "the global solver ran: {stats:?}");
        assert!(worst_volume_error(&t) <= settings.tolerance);
    }

    /// After a merge, a split and their local projections, an update of the
    /// Jacobian recomputes only the cells that hold a moved vertex or a changed
    /// ring, and its entries, volumes and J Jᵀ are those of a fresh compute.
    #[test]
    fn an_update_after_t1s_recomputes_only_the_cells_they_moved() {
        for (settings, mut t) in free_and_pinned(23) {
            let pinned = settings.pinned_basal;
            let mut projector = Projector::default();
            projector.project(&mut t, &settings).unwrap();
            projector.jacobian.compute(&t, pinned);
            assert_eq!(projector.jacobian.update(&t, pinned), 0);
            let mut computed_at = t.clone();
            merge_then_split(&mut t, |t, touched| {
                projector.project_near(t, &settings, touched, 1e-3).unwrap();
                // The cells whose ring or any vertex differs from the last compute.
                let at = &computed_at;
                let changed = (0..t.n_cells())
                    .filter(|&c| {
                        t.cells[c] != at.cells[c]
                            || t.cells[c].iter().any(|&v| {
                                let v = v as usize;
                                t.apical[v] != at.apical[v] || t.basal[v] != at.basal[v]
                            })
                    })
                    .count();
                let stale = projector.jacobian.update(t, pinned);
                assert_eq!(stale, changed);
                assert!(
                    stale > 0 && stale < t.n_cells(),
                    "{stale} of {}",
                    t.n_cells()
                );
                computed_at = t.clone();
                let mut fresh = VolumeJacobian::default();
                fresh.compute(t, pinned);
                let kept = &projector.jacobian;
                assert_eq!(kept.entries.offsets, fresh.entries.offsets);
                assert_eq!(kept.entries.vertices, fresh.entries.vertices);
                let bits = |v: &[V3]| -> Vec<u64> {
                    v.iter()
                        .flat_map(|p| p.iter().map(|x| x.to_bits()))
                        .collect()
                };
                assert_eq!(bits(&kept.entries.apical), bits(&fresh.entries.apical));
                assert_eq!(bits(&kept.entries.basal), bits(&fresh.entries.basal));
                let volume_bits =
                    |v: &[f64]| -> Vec<u64> { v.iter().map(|x| x.to_bits()).collect() };
                assert_eq!(
                    volume_bits(&kept.entries.volumes),
                    volume_bits(&fresh.entries.volumes)
                );
                let (a, b) = (kept.assemble(), fresh.assemble());
                assert_eq!(a.cols, b.cols);
                assert_eq!(volume_bits(&a.vals), volume_bits(&b.vals));
            });
        }
    }

    /// A pattern built from the last one after T1s, copying the rows they left
    /// alone, is the pattern built afresh.
    #[test]
    fn a_pattern_built_from_the_last_is_the_fresh_one() {
        let mut t = noisy_honeycomb(&mut uniform(5));
        let rings = |t: &Tissue| {
            let mut offsets = vec![0];
            let mut vertices = Vec::new();
            for ring in &t.cells {
                vertices.extend_from_slice(ring);
                offsets.push(vertices.len());
            }
            (offsets, vertices)
        };
        let (o, v) = rings(&t);
        let mut last = Pattern::build(&o, &v, t.n_vertices(), None);
        let first = crate::topology::merge_junction(&mut t, 7, 1).unwrap();
        let second = crate::topology::merge_junction(&mut t, 40, 1).unwrap();
        assert_ne!(first.cells, second.cells);
        for split in [false, true] {
            if split {
                crate::topology::split_rosette(&mut t, 0, 0.0005);
            }
            let (o, v) = rings(&t);
            let fresh = Pattern::build(&o, &v, t.n_vertices(), None);
            let built = Pattern::build(&o, &v, t.n_vertices(), Some(&last));
            assert_eq!(built.start, fresh.start);
            assert_eq!(built.cols, fresh.cols);
            assert_eq!(built.diagonal, fresh.diagonal);
            assert_eq!(built.pairs, fresh.pairs);
            assert_eq!(built.pair_start, fresh.pair_start);
            assert_ne!(last.cols, fresh.cols, "the T1s change the sparsity");
            last = built;
        }
    }

    /// The sparsity pattern follows the rings: a Jacobian reused across a T1
    /// assembles the same J Jᵀ as a fresh one.
    #[test]
    fn the_normal_matrix_pattern_is_rebuilt_when_a_t1_changes_the_rings() {
        let mut t = noisy_honeycomb(&mut uniform(11));
        let mut reused = VolumeJacobian::default();
        reused.compute(&t, false);
        let before = reused.assemble();
        crate::topology::merge_junction(&mut t, 7, 1).unwrap();
        reused.compute(&t, false);
        let mut fresh = VolumeJacobian::default();
        fresh.compute(&t, false);
        let (a, b) = (reused.assemble(), fresh.assemble());
        assert_eq!(a.offset, b.offset);
        assert_eq!(a.cols, b.cols);
        assert_eq!(a.vals, b.vals);
        assert_eq!(a.diagonal, b.diagonal);
        assert_ne!(before.cols, a.cols, "the rosette couples two more cells");
    }

    /// The sliced layout's product has the bits of a product by compressed rows,
    /// for rows of several lengths (an empty one too) and a last slice cut short.
    #[test]
    fn the_sliced_product_sums_each_row_as_compressed_rows_do() {
        let mut rnd = uniform(29);
        let n = 3 * SLICE + 5;
        let mut start = vec![0];
        let (mut cols, mut vals) = (Vec::new(), Vec::new());
        for r in 0..n {
            for _ in 0..(r * 7) % 11 {
                cols.push(((rnd() + 0.5) * n as f64) as u32 % n as u32);
                vals.push(rnd());
            }
            start.push(cols.len());
        }
        let a = CellMatrix::from_rows(&start, &cols, &vals, vec![1.0; n]);
        let x: Vec<f64> = (0..n).map(|_| rnd()).collect();
        let mut out = vec![f64::NAN; n];
        a.apply(&x, &mut out);
        for r in 0..n {
            let expected: f64 = (start[r]..start[r + 1])
                .map(|k| vals[k] * x[cols[k] as usize])
                .sum();
            assert_eq!(out[r].to_bits(), expected.to_bits(), "row {r}");
        }
    }

    #[test]
    fn the_assembled_normal_matrix_is_j_times_j_transpose_also_at_a_rosette() {
        let mut rnd = uniform(5);
        let mut t = noisy_honeycomb(&mut rnd);
        // A 4-fold vertex: the two cells across it share a vertex but no junction.
        crate::topology::merge_junction(&mut t, 7, 1).unwrap();
        assert!(t.validate_topology().is_ok());
        let nv = t.n_vertices();
        for pinned in [false, true] {
            let mut j = VolumeJacobian::default();
            j.compute(&t, pinned);
            let a = j.assemble();
            let x: Vec<f64> = (0..t.n_cells()).map(|_| rnd()).collect();
            let mut assembled = vec![0.0; x.len()];
            a.apply(&x, &mut assembled);
            let mut work = Gradient::zeros(nv);
            j.transpose_into(&x, &mut work);
            let mut free = vec![0.0; x.len()];
            j.apply(&work, &mut free);
            for (c, (p, q)) in assembled.iter().zip(&free).enumerate() {
                assert!(
                    (p - q).abs() < 1e-12 * (1.0 + q.abs()),
                    "cell {c}: {p} vs {q}"
                );
            }
            for (c, d) in a.diagonal.iter().enumerate() {
                let e: Vec<f64> = (0..x.len()).map(|k| (k == c) as u8 as f64).collect();
                let mut col = vec![0.0; x.len()];
                a.apply(&e, &mut col);
                assert_eq!(*d, col[c]);
            }
        }
    }
}
