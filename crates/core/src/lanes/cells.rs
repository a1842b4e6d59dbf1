//! The cell pass in lanes: four cells of one ring size at a time (a
//! [`Batch`]), their surface terms, volumes and volume Jacobian, on the
//! baseline target or in AVX2 kernels, and the scalar reference beside it.

use super::*;

/// Four cells of one ring size, unwrapped as [`crate::geometry::CellPoints`]
/// unwraps them, and which of their lateral quads each counts.
pub(super) struct Batch {
    n: usize,
    apical: [Soa; MAX_RING],
    basal: [Soa; MAX_RING],
    /// Lane i counts the quad from ring position k to k + 1 (a mask).
    counted: [[f64; W]; MAX_RING],
    /// Some lane counts the quad from position k.
    any_counted: [bool; MAX_RING],
}

/// A cell's results in ring order, four lanes wide.
pub(super) type Ring = [Soa; MAX_RING];

impl Batch {
    fn new() -> Self {
        Batch {
            n: 0,
            apical: [[[0.0; W]; 3]; MAX_RING],
            basal: [[[0.0; W]; 3]; MAX_RING],
            counted: [[0.0; W]; MAX_RING],
            any_counted: [false; MAX_RING],
        }
    }

    /// Loads `cells` (all of ring size `n`) into the lanes, and which
    /// lateral quads they count if `with_counted` (the surface terms need
    /// it); lanes past them repeat the last cell, and their results are not
    /// used. Each point is unwrapped as [`Tissue::seen_from`] does, four
    /// cells at a time; if some separation lies beyond one box length (never
    /// for wrapped positions) the batch is loaded again by the scalar one.
    #[inline(always)]
    fn load<L: Lane>(&mut self, t: &Tissue, cells: &[u32], n: usize, with_counted: bool) {
        // The lane operations written out, never inside a closure or an
        // `array::map`: those are functions of their own, compiled without
        // the caller's AVX2, and the operations in them become calls.
        let c = padded(cells);
        let rings: [&[u32]; W] = [
            &t.cells[c[0] as usize][..n],
            &t.cells[c[1] as usize][..n],
            &t.cells[c[2] as usize][..n],
            &t.cells[c[3] as usize][..n],
        ];
        let origin = ring_points::<L>(&t.apical, &rings, 0);
        let mut far = L::splat(0.0);
        for k in 0..n {
            let a = ring_points::<L>(&t.apical, &rings, k);
            let b = ring_points::<L>(&t.basal, &rings, k);
            let d = a.sub(origin);
            let (x, far_x) = image(d.x, t.bbox.lx);
            let (y, far_y) = image(d.y, t.bbox.ly);
            far = far.or(far_x).or(far_y);
            let d = P { x, y, z: d.z };
            d.store(&mut self.apical[k]);
            d.add(b.sub(a)).store(&mut self.basal[k]);
        }
        if far.any() {
            self.load_scalar(t, &rings);
        }
        self.n = n;
        if with_counted {
            for k in 0..n {
                let k1 = next(k, n);
                let c = [
                    rings[0][k] < rings[0][k1],
                    rings[1][k] < rings[1][k1],
                    rings[2][k] < rings[2][k1],
                    rings[3][k] < rings[3][k1],
                ];
                self.counted[k] = [mask(c[0]), mask(c[1]), mask(c[2]), mask(c[3])];
                self.any_counted[k] = c[0] | c[1] | c[2] | c[3];
            }
        }
    }

    /// The points of `rings` through [`Tissue::seen_from`], one at a time.
    #[cold]
    fn load_scalar(&mut self, t: &Tissue, rings: &[&[u32]; W]) {
        for (lane, ring) in rings.iter().enumerate() {
            let o = ring[0] as usize;
            for (k, &v) in ring.iter().enumerate() {
                let d = t.seen_from(o, v as usize, Layer::Apical);
                let b = t.seen_from(o, v as usize, Layer::Basal);
                for axis in 0..3 {
                    self.apical[k][axis][lane] = d[axis];
                    self.basal[k][axis][lane] = b[axis];
                }
            }
        }
    }

    #[inline(always)]
    fn points<L: Lane, const N: usize>(&self) -> ([P<L>; N], [P<L>; N]) {
        (
            std::array::from_fn(|k| P::load(&self.apical[k])),
            std::array::from_fn(|k| P::load(&self.basal[k])),
        )
    }

    /// Σ of the surface terms α a_a + β a_b + Σ_counted a_quad and their
    /// gradients, as [`crate::Energy::gradient`] computes them.
    #[inline(always)]
    fn surface_grad<L: Lane, const N: usize>(
        &self,
        alpha: f64,
        beta: f64,
        oa: &mut Ring,
        ob: &mut Ring,
    ) -> L {
        let n = N;
        let (a, b) = self.points::<L, N>();
        let mut ga = [P::zero(); N];
        let mut gb = [P::zero(); N];
        let apical = L::splat(alpha) * area_grad(&a, alpha, &mut ga);
        let basal = L::splat(beta) * area_grad(&b, beta, &mut gb);
        let mut lateral = L::splat(0.0);
        for k in 0..n {
            // A quad no lane counts adds −0 everywhere: skipped.
            if !self.any_counted[k] {
                continue;
            }
            let k1 = next(k, n);
            let quad = [a[k], a[k1], b[k1], b[k]];
            let mut g = [P::zero(); 4];
            let area = area_grad(&quad, 1.0, &mut g);
            let m = L::load(&self.counted[k]);
            lateral = lateral + area.select(m, -0.0);
            ga[k] = ga[k].add(g[0].select(m, -0.0));
            ga[k1] = ga[k1].add(g[1].select(m, -0.0));
            gb[k1] = gb[k1].add(g[2].select(m, -0.0));
            gb[k] = gb[k].add(g[3].select(m, -0.0));
        }
        for k in 0..n {
            ga[k].store(&mut oa[k]);
            gb[k].store(&mut ob[k]);
        }
        // The terms' energies summed as `Iterator::sum` does, from −0.
        L::splat(-0.0) + apical + basal + lateral
    }

    /// [`crate::geometry::cell_volume_grad`].
    #[inline(always)]
    fn volume_grad<L: Lane, const N: usize>(&self, oa: &mut Ring, ob: &mut Ring) -> L {
        let n = N;
        let (a, b) = self.points::<L, N>();
        let mut ga = [P::zero(); N];
        let mut gb = [P::zero(); N];
        let mut v = face_volume_grad(&a, 1.0, &mut ga);
        v = v - face_volume_grad(&b, -1.0, &mut gb);
        for k in 0..n {
            let k1 = next(k, n);
            let (vq, g) = quad_volume_grad([a[k], b[k], b[k1], a[k1]]);
            v = v + vq;
            ga[k] = ga[k].add(g[0]);
            gb[k] = gb[k].add(g[1]);
            gb[k1] = gb[k1].add(g[2]);
            ga[k1] = ga[k1].add(g[3]);
        }
        for k in 0..n {
            ga[k].store(&mut oa[k]);
            gb[k].store(&mut ob[k]);
        }
        v
    }

    /// [`crate::geometry::cell_volume`].
    #[inline(always)]
    fn volume<L: Lane, const N: usize>(&self) -> L {
        let n = N;
        let (a, b) = self.points::<L, N>();
        let mut v = face_volume(&a) - face_volume(&b);
        for k in 0..n {
            let k1 = next(k, n);
            let p = [a[k], b[k], b[k1], a[k1]];
            let c = p[0].add(p[1]).add(p[2]).add(p[3]).scale(L::splat(0.25));
            v = v + c.dot(p[2].sub(p[0]).cross(p[3].sub(p[1]))) / L::splat(6.0);
        }
        v
    }
}

/// A value per cell and a gradient per ring entry (apical, basal).
pub(crate) type PerCell<'a> = (&'a mut [f64], &'a mut [V3], &'a mut [V3]);

/// What a block pass computes for every cell of its block, in ring order
/// from the block's first entry (`first` in the tissue's ring-ordered arrays).
#[derive(Default)]
pub(crate) struct BlockOut<'a> {
    /// α, β and, per cell, the surface energy and its gradient.
    pub surface: Option<(f64, f64, PerCell<'a>)>,
    /// Per cell, the volume and its gradient.
    pub volume_grad: Option<PerCell<'a>>,
    /// Per cell, the volume alone.
    pub volume: Option<&'a mut [f64]>,
    /// The cells to leave as they are, indexed by cell (none if `None`).
    pub skip: Option<&'a [bool]>,
}

/// Runs the block pass of `cells` on `path`, writing `out`: the energies and
/// volumes at `c − cells.start`, the gradients at the cell's ring entries
/// counted from the block's first.
pub(crate) fn block_pass(path: Path, t: &Tissue, cells: Range<usize>, out: BlockOut) {
    match path {
        Path::Scalar => scalar_block(t, cells, out),
        #[cfg(target_arch = "x86_64")]
        Path::LanesAvx2 if has_avx2() => lanes_block::<Avx2>(t, cells, out),
        Path::Lanes | Path::LanesAvx2 => lanes_block::<Baseline>(t, cells, out),
    }
}

/// A batch's three kernels, compiled for one instruction set; each returns
/// its four cells' energies or volumes and writes their gradients.
pub(super) trait Kernels {
    fn load(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool);
    /// Lane i's gradient `ring[..n]` into `dst[starts[i]..][..n]`, for the
    /// first `lanes` lanes.
    fn scatter(ring: &Ring, n: usize, dst: &mut [V3], starts: [usize; W], lanes: usize);
    fn surface_grad(b: &Batch, alpha: f64, beta: f64, ga: &mut Ring, gb: &mut Ring) -> [f64; W];
    fn volume_grad(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W];
    fn volume(b: &Batch) -> [f64; W];
}

/// The kernels for the baseline target.
pub(super) struct Baseline;

impl Kernels for Baseline {
    #[inline(never)]
    fn scatter(ring: &Ring, n: usize, dst: &mut [V3], starts: [usize; W], lanes: usize) {
        scatter::<Arr>(ring, n, dst, starts, lanes)
    }
    #[inline(never)]
    fn load(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool) {
        b.load::<Arr>(t, cells, n, with_counted)
    }
    #[inline(never)]
    fn surface_grad(b: &Batch, alpha: f64, beta: f64, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
        let mut e = [0.0; W];
        by_size!(b.n, N => b.surface_grad::<Arr, N>(alpha, beta, ga, gb)).store(&mut e);
        e
    }
    #[inline(never)]
    fn volume_grad(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
        let mut v = [0.0; W];
        by_size!(b.n, N => b.volume_grad::<Arr, N>(ga, gb)).store(&mut v);
        v
    }
    #[inline(never)]
    fn volume(b: &Batch) -> [f64; W] {
        let mut v = [0.0; W];
        by_size!(b.n, N => b.volume::<Arr, N>()).store(&mut v);
        v
    }
}

/// The kernels in AVX2 registers: used only where the CPU has AVX2
/// ([`block_pass`] checks).
#[cfg(target_arch = "x86_64")]
pub(super) struct Avx2;

#[cfg(target_arch = "x86_64")]
impl Kernels for Avx2 {
    fn scatter(ring: &Ring, n: usize, dst: &mut [V3], starts: [usize; W], lanes: usize) {
        debug_assert!(has_avx2());
        // SAFETY: the CPU has AVX2 (see `Avx2`).
        unsafe { scatter_avx2(ring, n, dst, starts, lanes) }
    }
    fn load(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool) {
        debug_assert!(has_avx2());
        // SAFETY: the CPU has AVX2 (see `Avx2`).
        unsafe { load_avx2(b, t, cells, n, with_counted) }
    }
    fn surface_grad(b: &Batch, alpha: f64, beta: f64, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
        debug_assert!(has_avx2());
        // SAFETY: the CPU has AVX2 (see `Avx2`).
        unsafe { surface_grad_avx2(b, alpha, beta, ga, gb) }
    }
    fn volume_grad(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
        debug_assert!(has_avx2());
        // SAFETY: as above.
        unsafe { volume_grad_avx2(b, ga, gb) }
    }
    fn volume(b: &Batch) -> [f64; W] {
        debug_assert!(has_avx2());
        // SAFETY: as above.
        unsafe { volume_avx2(b) }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn scatter_avx2(
    ring: &Ring,
    n: usize,
    dst: &mut [V3],
    starts: [usize; W],
    lanes: usize,
) {
    scatter::<Avx>(ring, n, dst, starts, lanes)
}

#[inline(always)]
pub(super) fn scatter<L: Lane>(ring: &Ring, n: usize, dst: &mut [V3], s: [usize; W], lanes: usize) {
    for (k, r) in ring.iter().enumerate().take(n) {
        let p = P::<L>::load(r);
        L::store_rows(
            [p.x, p.y, p.z],
            dst,
            [s[0] + k, s[1] + k, s[2] + k, s[3] + k],
            lanes,
        );
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn load_avx2(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool) {
    b.load::<Avx>(t, cells, n, with_counted)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn surface_grad_avx2(
    b: &Batch,
    alpha: f64,
    beta: f64,
    ga: &mut Ring,
    gb: &mut Ring,
) -> [f64; W] {
    let mut e = [0.0; W];
    by_size!(b.n, N => b.surface_grad::<Avx, N>(alpha, beta, ga, gb)).store(&mut e);
    e
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn volume_grad_avx2(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
    let mut v = [0.0; W];
    by_size!(b.n, N => b.volume_grad::<Avx, N>(ga, gb)).store(&mut v);
    v
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
pub(super) fn volume_avx2(b: &Batch) -> [f64; W] {
    let mut v = [0.0; W];
    by_size!(b.n, N => b.volume::<Avx, N>()).store(&mut v);
    v
}

/// One cell at a time through the scalar functions.
pub(super) fn scalar_block(t: &Tissue, cells: Range<usize>, mut out: BlockOut) {
    let mut pts = crate::geometry::CellPoints::new();
    let mut start = 0;
    for c in cells.clone() {
        let i = c - cells.start;
        if out.skip.is_none_or(|skip| !skip[c]) {
            scalar_cell(t, c, &mut pts, i, start, &mut out);
        }
        start += t.cells[c].len();
    }
}

/// Cell `c` (the block's `i`-th, its entries from `start`) through the
/// scalar functions.
pub(super) fn scalar_cell(
    t: &Tissue,
    c: usize,
    pts: &mut crate::geometry::CellPoints,
    i: usize,
    start: usize,
    out: &mut BlockOut,
) {
    use crate::energy::{ApicalTension, BasalTension, EnergyTerm, LateralTension};
    pts.load(t, c);
    let ring = &t.cells[c];
    let range = start..start + ring.len();
    if let Some((alpha, beta, (e, ga, gb))) = &mut out.surface {
        let (ga, gb) = (&mut ga[range.clone()], &mut gb[range.clone()]);
        ga.fill(V3::zeros());
        gb.fill(V3::zeros());
        let terms: [&dyn EnergyTerm; 3] = [
            &ApicalTension { alpha: *alpha },
            &BasalTension { beta: *beta },
            &LateralTension,
        ];
        e[i] = terms
            .iter()
            .map(|term| term.add_cell_gradient(pts, ring, ga, gb))
            .sum();
    }
    if let Some((v, ga, gb)) = &mut out.volume_grad {
        let (ga, gb) = (&mut ga[range.clone()], &mut gb[range]);
        ga.fill(V3::zeros());
        gb.fill(V3::zeros());
        v[i] = crate::geometry::cell_volume_grad(&pts.apical, &pts.basal, ga, gb);
    }
    if let Some(v) = &mut out.volume {
        v[i] = crate::geometry::cell_volume(&pts.apical, &pts.basal);
    }
}

/// The cells grouped by ring size and worked four at a time.
pub(super) fn lanes_block<K: Kernels>(t: &Tissue, cells: Range<usize>, mut out: BlockOut) {
    // Each cell's first entry, and the cells in order of ring size (counting
    // sort; rings too short or too long for the lanes go last, one by one).
    let mut starts = Vec::with_capacity(cells.len());
    let mut count = [0usize; MAX_RING + 2];
    let bucket = |n: usize| {
        if (3..=MAX_RING).contains(&n) {
            n
        } else {
            MAX_RING + 1
        }
    };
    let mut start = 0;
    let wanted = |c: usize| out.skip.is_none_or(|skip| !skip[c]);
    for c in cells.clone() {
        starts.push(start);
        let n = t.cells[c].len();
        start += n;
        if wanted(c) {
            count[bucket(n)] += 1;
        }
    }
    let mut first = [0usize; MAX_RING + 3];
    for n in 0..MAX_RING + 2 {
        first[n + 1] = first[n] + count[n];
    }
    let mut order = vec![0u32; first[MAX_RING + 2]];
    let mut fill = first;
    for c in cells.clone().filter(|&c| wanted(c)) {
        let b = bucket(t.cells[c].len());
        order[fill[b]] = c as u32;
        fill[b] += 1;
    }
    if out.surface.is_some() {
        // Cells that count the same lateral quads side by side, so that a
        // batch's lanes skip the same ones.
        let counted = |c: u32| {
            let ring = &t.cells[c as usize];
            let n = ring.len();
            (0..n).fold(0u32, |bits, k| {
                bits | (u32::from(ring[k] < ring[next(k, n)]) << k)
            })
        };
        // One integer a cell, the pattern above the cell (a sort of pairs
        // takes twice the comparisons).
        let mut keyed: Vec<u64> = Vec::with_capacity(cells.len());
        for n in 3..=MAX_RING {
            let bucket = &mut order[first[n]..first[n + 1]];
            keyed.clear();
            keyed.extend(
                bucket
                    .iter()
                    .map(|&c| (u64::from(counted(c)) << 32) | u64::from(c)),
            );
            keyed.sort_unstable();
            for (slot, &key) in bucket.iter_mut().zip(&keyed) {
                *slot = key as u32;
            }
        }
    }
    let mut pts = crate::geometry::CellPoints::new();
    for &c in &order[first[MAX_RING + 1]..] {
        let i = c as usize - cells.start;
        scalar_cell(t, c as usize, &mut pts, i, starts[i], &mut out);
    }
    let mut batch = Batch::new();
    let [mut la, mut lb]: [Ring; 2] = [[[[0.0; W]; 3]; MAX_RING]; 2];
    for n in 3..=MAX_RING {
        for group in order[first[n]..first[n + 1]].chunks(W) {
            K::load(&mut batch, t, group, n, out.surface.is_some());
            let lanes = group.iter().map(|&c| {
                let i = c as usize - cells.start;
                (i, starts[i])
            });
            // The lanes' first entries (past the group's cells, unused).
            let mut at = [0; W];
            for (a, (_, s)) in at.iter_mut().zip(lanes.clone()) {
                *a = s;
            }
            if let Some((alpha, beta, (e, ga, gb))) = &mut out.surface {
                let energy = K::surface_grad(&batch, *alpha, *beta, &mut la, &mut lb);
                for (lane, (i, _)) in lanes.clone().enumerate() {
                    e[i] = energy[lane];
                }
                K::scatter(&la, n, ga, at, group.len());
                K::scatter(&lb, n, gb, at, group.len());
            }
            if let Some((v, ga, gb)) = &mut out.volume_grad {
                let volume = K::volume_grad(&batch, &mut la, &mut lb);
                for (lane, (i, _)) in lanes.clone().enumerate() {
                    v[i] = volume[lane];
                }
                K::scatter(&la, n, ga, at, group.len());
                K::scatter(&lb, n, gb, at, group.len());
            }
            if let Some(v) = &mut out.volume {
                let volume = K::volume(&batch);
                for (lane, (i, _)) in lanes.enumerate() {
                    v[i] = volume[lane];
                }
            }
        }
    }
}
