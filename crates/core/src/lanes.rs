//! Cells side by side: the cell pass's arithmetic four cells at a time.
//!
//! The energy's surface terms, the cell volumes and the volume gradients (the
//! rows of the volume Jacobian) are most of a step's arithmetic, and each
//! cell's is a short chain of cross products and square roots on a ring of
//! 3–12 points: too short to fill SIMD lanes from within one cell (tried: the
//! padding and gathering cost more than the lanes saved). Here the cells of a
//! block ([`crate::par::BLOCK`]) are grouped by ring size and worked four at a
//! time, structure of arrays per ring position, one cell a lane.
//!
//! Every lane does, operation for operation, what the scalar functions of
//! [`crate::geometry`] and [`crate::energy`] do for its cell — the same sums in
//! the same order, no fused multiply-adds, and a skipped contribution (a
//! degenerate triangle, a lateral quad the neighbour counts) selected to the
//! additive identity −0 — so each cell's results have the scalar path's bits
//! whichever instructions ran. The wide instructions (AVX2) are picked at run
//! time ([`Path`]); elsewhere the same code is compiled for the baseline target.
//!
//! The points are gathered into the lanes and unwrapped there, as
//! [`Tissue::seen_from`] unwraps them; a batch with a separation beyond one
//! box length (never for wrapped positions) is loaded through it instead.
//!
//! Junctions go four at a time the same way: the step control's T1 window
//! ([`crate::stepcontrol::t1_window_dt`]), the lengths the T1 test reads and
//! the active tensions' gradient ([`crate::active::add_line_gradient`]).

use std::ops::Range;
use std::sync::OnceLock;

use crate::tissue::Layer;
use crate::{Tissue, V3};

/// Cells (or junctions) a batch: the lanes of one AVX2 register of f64.
const W: usize = 4;

/// Longest ring worked in lanes, each ring size with code of its own;
/// longer rings (rare: a cell of many rosettes) take the scalar functions,
/// which give the same bits.
const MAX_RING: usize = 12;

/// `$body` with the const `$n` set to the ring size `$size` (3 to
/// [`MAX_RING`]).
macro_rules! by_size {
    ($size:expr, $n:ident => $body:expr) => {
        match $size {
            3 => {
                const $n: usize = 3;
                $body
            }
            4 => {
                const $n: usize = 4;
                $body
            }
            5 => {
                const $n: usize = 5;
                $body
            }
            6 => {
                const $n: usize = 6;
                $body
            }
            7 => {
                const $n: usize = 7;
                $body
            }
            8 => {
                const $n: usize = 8;
                $body
            }
            9 => {
                const $n: usize = 9;
                $body
            }
            10 => {
                const $n: usize = 10;
                $body
            }
            11 => {
                const $n: usize = 11;
                $body
            }
            12 => {
                const $n: usize = 12;
                $body
            }
            n => unreachable!("a ring of {n} in lanes"),
        }
    };
}

/// Which code runs the cell passes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// One cell at a time, through the scalar functions (the reference).
    Scalar,
    /// Cells in lanes, compiled for the baseline target.
    Lanes,
    /// Cells in lanes, compiled with AVX2 (picked where the CPU has it).
    LanesAvx2,
}

impl Path {
    /// The path this process uses: `EPIMORPH_CELL_PASS` = `scalar`, `lanes` or
    /// `avx2` if set (for benchmarks and tests; `avx2` falls back to `lanes`
    /// where the CPU lacks it), else the fastest the CPU has.
    pub fn current() -> Path {
        static PATH: OnceLock<Path> = OnceLock::new();
        *PATH.get_or_init(|| {
            let best = if has_avx2() {
                Path::LanesAvx2
            } else {
                Path::Lanes
            };
            match std::env::var("EPIMORPH_CELL_PASS").as_deref() {
                Ok("scalar") => Path::Scalar,
                Ok("lanes") => Path::Lanes,
                _ => best,
            }
        })
    }

    /// Every path this CPU can run, the reference first.
    pub fn available() -> Vec<Path> {
        let mut paths = vec![Path::Scalar, Path::Lanes];
        if has_avx2() {
            paths.push(Path::LanesAvx2);
        }
        paths
    }
}

fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Four f64, one a cell: the arithmetic the kernels need, IEEE operations
/// lane by lane. A mask is a lane value too: all bits set where true.
trait Lane:
    Copy
    + std::ops::Add<Output = Self>
    + std::ops::Sub<Output = Self>
    + std::ops::Mul<Output = Self>
    + std::ops::Div<Output = Self>
{
    fn splat(x: f64) -> Self;
    fn load(x: &[f64; W]) -> Self;
    fn store(self, out: &mut [f64; W]);
    fn sqrt(self) -> Self;
    /// The mask of the lanes that are not at or below `x` (a NaN is not).
    fn not_le(self, x: f64) -> Self;
    /// `self` where `mask`, else `other`.
    fn select(self, mask: Self, other: f64) -> Self;
    /// `self` where `mask`, else `other`'s lane.
    fn blend(self, mask: Self, other: Self) -> Self;
    /// The masks of `<`, `>` and `>=` (false where either is a NaN, as in Rust).
    fn lt(self, o: Self) -> Self;
    fn gt(self, o: Self) -> Self;
    fn ge(self, o: Self) -> Self;
    /// Both masks.
    fn and(self, o: Self) -> Self;
    /// The lane-wise minimum (of numbers that are not NaN).
    fn min(self, o: Self) -> Self;
    /// Either mask.
    fn or(self, o: Self) -> Self;
    /// Whether some lane's mask is set.
    fn any(self) -> bool;
    /// Lane i's point `rows[i]`, as x, y and z each four lanes wide.
    fn rows(rows: [&V3; W]) -> [Self; 3];
    /// The inverse of [`Lane::rows`]: lane i's point (x, y, z) into
    /// `dst[at[i]]`, for the first `lanes` lanes.
    fn store_rows(p: [Self; 3], dst: &mut [V3], at: [usize; W], lanes: usize);
}

/// The lanes as an array, for any target.
#[derive(Clone, Copy, Debug)]
struct Arr([f64; W]);

macro_rules! lanewise {
    ($t:ident, $trait:ident, $fn:ident, $op:tt, $intrinsic:ident) => {
        impl std::ops::$trait for Arr {
            type Output = Arr;
            #[inline(always)]
            fn $fn(self, o: Arr) -> Arr {
                Arr(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
        #[cfg(target_arch = "x86_64")]
        impl std::ops::$trait for Avx {
            type Output = Avx;
            #[inline(always)]
            fn $fn(self, o: Avx) -> Avx {
                // SAFETY: an `Avx` exists only in code compiled for AVX2 and run
                // where the CPU has it (see `Avx`).
                Avx(unsafe { std::arch::x86_64::$intrinsic(self.0, o.0) })
            }
        }
    };
}
lanewise!(Arr, Add, add, +, _mm256_add_pd);
lanewise!(Arr, Sub, sub, -, _mm256_sub_pd);
lanewise!(Arr, Mul, mul, *, _mm256_mul_pd);
lanewise!(Arr, Div, div, /, _mm256_div_pd);

impl Lane for Arr {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Arr([x; W])
    }
    #[inline(always)]
    fn load(x: &[f64; W]) -> Self {
        Arr(*x)
    }
    #[inline(always)]
    fn store(self, out: &mut [f64; W]) {
        *out = self.0;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Arr(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn not_le(self, x: f64) -> Self {
        Arr(self.0.map(|y| if y <= x { 0.0 } else { TRUE }))
    }
    #[inline(always)]
    fn select(self, mask: Self, other: f64) -> Self {
        self.blend(mask, Arr::splat(other))
    }
    #[inline(always)]
    fn blend(self, mask: Self, other: Self) -> Self {
        Arr(std::array::from_fn(|i| {
            if mask.0[i].to_bits() != 0 {
                self.0[i]
            } else {
                other.0[i]
            }
        }))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| mask(self.0[i] < o.0[i])))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| mask(self.0[i] > o.0[i])))
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| mask(self.0[i] >= o.0[i])))
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| {
            f64::from_bits(self.0[i].to_bits() & o.0[i].to_bits())
        }))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| self.0[i].min(o.0[i])))
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        Arr(std::array::from_fn(|i| {
            f64::from_bits(self.0[i].to_bits() | o.0[i].to_bits())
        }))
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().any(|m| m.to_bits() != 0)
    }
    #[inline(always)]
    fn rows(r: [&V3; W]) -> [Self; 3] {
        [
            Arr([r[0].x, r[1].x, r[2].x, r[3].x]),
            Arr([r[0].y, r[1].y, r[2].y, r[3].y]),
            Arr([r[0].z, r[1].z, r[2].z, r[3].z]),
        ]
    }
    #[inline(always)]
    fn store_rows([x, y, z]: [Self; 3], dst: &mut [V3], at: [usize; W], lanes: usize) {
        for i in 0..lanes {
            dst[at[i]] = V3::new(x.0[i], y.0[i], z.0[i]);
        }
    }
}

#[inline(always)]
fn mask(b: bool) -> f64 {
    if b { TRUE } else { 0.0 }
}

/// A mask's true: all bits set.
const TRUE: f64 = f64::from_bits(u64::MAX);

/// The lanes in an AVX register. Made only inside the [`Avx2`] kernels,
/// which run only where the CPU has AVX2; its operations are always inlined
/// there.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug)]
struct Avx(std::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
impl Lane for Avx {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY (here and below): see `Avx`.
        Avx(unsafe { std::arch::x86_64::_mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn load(x: &[f64; W]) -> Self {
        Avx(unsafe { std::arch::x86_64::_mm256_loadu_pd(x.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f64; W]) {
        unsafe { std::arch::x86_64::_mm256_storeu_pd(out.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Avx(unsafe { std::arch::x86_64::_mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn not_le(self, x: f64) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_cmp_pd::<_CMP_NLE_UQ>(self.0, _mm256_set1_pd(x)) })
    }
    #[inline(always)]
    fn select(self, mask: Self, other: f64) -> Self {
        self.blend(mask, Avx::splat(other))
    }
    #[inline(always)]
    fn blend(self, mask: Self, other: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_blendv_pd(other.0, self.0, mask.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn gt(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn ge(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) })
    }
    #[inline(always)]
    fn and(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_and_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_min_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn or(self, o: Self) -> Self {
        use std::arch::x86_64::*;
        Avx(unsafe { _mm256_or_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn any(self) -> bool {
        use std::arch::x86_64::*;
        unsafe { _mm256_movemask_pd(self.0) != 0 }
    }
    #[inline(always)]
    fn rows(r: [&V3; W]) -> [Self; 3] {
        use std::arch::x86_64::*;
        // x and y of points 0 and 2, and of 1 and 3, in 128-bit halves:
        // unpacking them gives x0 x1 x2 x3 and y0 y1 y2 y3.
        unsafe {
            let xy = |p: &V3| _mm_loadu_pd(p.as_ptr());
            let a = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(xy(r[0])), xy(r[2]));
            let b = _mm256_insertf128_pd::<1>(_mm256_castpd128_pd256(xy(r[1])), xy(r[3]));
            [
                Avx(_mm256_unpacklo_pd(a, b)),
                Avx(_mm256_unpackhi_pd(a, b)),
                Avx(_mm256_set_pd(r[3].z, r[2].z, r[1].z, r[0].z)),
            ]
        }
    }
    #[inline(always)]
    fn store_rows([x, y, z]: [Self; 3], dst: &mut [V3], at: [usize; W], lanes: usize) {
        use std::arch::x86_64::*;
        // x0 y0 x2 y2 and x1 y1 x3 y3: lane i's x and y in one 128-bit half.
        unsafe {
            let (a, b) = (_mm256_unpacklo_pd(x.0, y.0), _mm256_unpackhi_pd(x.0, y.0));
            let xy = [
                _mm256_castpd256_pd128(a),
                _mm256_castpd256_pd128(b),
                _mm256_extractf128_pd::<1>(a),
                _mm256_extractf128_pd::<1>(b),
            ];
            let (z01, z23) = (_mm256_castpd256_pd128(z.0), _mm256_extractf128_pd::<1>(z.0));
            let z = [
                _mm_cvtsd_f64(z01),
                _mm_cvtsd_f64(_mm_unpackhi_pd(z01, z01)),
                _mm_cvtsd_f64(z23),
                _mm_cvtsd_f64(_mm_unpackhi_pd(z23, z23)),
            ];
            for i in 0..lanes {
                let p = &mut dst[at[i]];
                _mm_storeu_pd(p.as_mut_ptr(), xy[i]);
                p.z = z[i];
            }
        }
    }
}

/// Four points, one a cell: nalgebra's arithmetic on [`V3`], lane by lane.
#[derive(Clone, Copy, Debug)]
struct P<L> {
    x: L,
    y: L,
    z: L,
}

impl<L: Lane> P<L> {
    #[inline(always)]
    fn zero() -> Self {
        P {
            x: L::splat(0.0),
            y: L::splat(0.0),
            z: L::splat(0.0),
        }
    }
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        P {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        P {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
    #[inline(always)]
    fn scale(self, s: L) -> Self {
        P {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    #[inline(always)]
    fn div(self, s: L) -> Self {
        P {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
    /// nalgebra's `cross`.
    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        P {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    /// nalgebra's `dot` of 3-vectors.
    #[inline(always)]
    fn dot(self, o: Self) -> L {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// nalgebra's `norm`: the square root of 0 + the dot product with itself.
    #[inline(always)]
    fn norm(self) -> L {
        (L::splat(0.0) + self.dot(self)).sqrt()
    }
    #[inline(always)]
    fn select(self, mask: L, other: f64) -> Self {
        P {
            x: self.x.select(mask, other),
            y: self.y.select(mask, other),
            z: self.z.select(mask, other),
        }
    }
    #[inline(always)]
    fn rows(rows: [&V3; W]) -> Self {
        let [x, y, z] = L::rows(rows);
        P { x, y, z }
    }
    #[inline(always)]
    fn load(s: &Soa) -> Self {
        P {
            x: L::load(&s[0]),
            y: L::load(&s[1]),
            z: L::load(&s[2]),
        }
    }
    #[inline(always)]
    fn store(self, s: &mut Soa) {
        self.x.store(&mut s[0]);
        self.y.store(&mut s[1]);
        self.z.store(&mut s[2]);
    }
}

/// A point of every lane, stored: x, y, z each four lanes wide.
type Soa = [[f64; W]; 3];

#[inline(always)]
fn next(k: usize, n: usize) -> usize {
    if k + 1 == n { 0 } else { k + 1 }
}

/// Lane i's point `layer[v[i]]`.
#[inline(always)]
fn points_at<L: Lane>(layer: &[V3], v: [usize; W]) -> P<L> {
    P::rows([&layer[v[0]], &layer[v[1]], &layer[v[2]], &layer[v[3]]])
}

/// A group of up to [`W`] items as the lanes, the last repeated past its end
/// (those lanes' results are not used).
#[inline(always)]
fn padded<T: Copy>(group: &[T]) -> [T; W] {
    let last = group.len() - 1;
    [
        group[0],
        group[1.min(last)],
        group[2.min(last)],
        group[3.min(last)],
    ]
}

/// The lanes' junctions as their first and their second vertices.
#[inline(always)]
fn ends(j: [[usize; 2]; W]) -> ([usize; W], [usize; W]) {
    (
        [j[0][0], j[1][0], j[2][0], j[3][0]],
        [j[0][1], j[1][1], j[2][1], j[3][1]],
    )
}

/// Position `k` of each lane's ring on `layer`.
#[inline(always)]
fn ring_points<L: Lane>(layer: &[V3], rings: &[&[u32]; W], k: usize) -> P<L> {
    let v = |lane: usize| rings[lane][k] as usize;
    points_at(layer, [v(0), v(1), v(2), v(3)])
}

/// Each lane's junction from `v0[i]` to `v1[i]`: its apical and basal edges
/// as [`Tissue::edge`] gives them, unwrapped four at a time (one at a time
/// through it where a separation lies beyond one box length).
#[inline(always)]
fn junction_edges<L: Lane>(t: &Tissue, v0: [usize; W], v1: [usize; W]) -> (P<L>, P<L>) {
    let (a0, a1) = (points_at::<L>(&t.apical, v0), points_at::<L>(&t.apical, v1));
    let d = a1.sub(a0);
    let (x, far_x) = image(d.x, t.bbox.lx);
    let (y, far_y) = image(d.y, t.bbox.ly);
    if far_x.or(far_y).any() {
        let (mut ea, mut eb): (Soa, Soa) = Default::default();
        for lane in 0..W {
            let a = t.edge(v0[lane], v1[lane], Layer::Apical);
            let b = t.edge(v0[lane], v1[lane], Layer::Basal);
            for axis in 0..3 {
                ea[axis][lane] = a[axis];
                eb[axis][lane] = b[axis];
            }
        }
        return (P::load(&ea), P::load(&eb));
    }
    let d = P { x, y, z: d.z };
    let (b0, b1) = (points_at::<L>(&t.basal, v0), points_at::<L>(&t.basal, v1));
    (d, d.add(b1.sub(a1)).sub(b0.sub(a0)))
}

/// The periodic box's minimum image of separations `d` along a side of
/// length `l`, lane by lane, and the mask of the lanes beyond one box length
/// from their image (where the box shifts by a rounded multiple instead).
#[inline(always)]
fn image<L: Lane>(d: L, l: f64) -> (L, L) {
    let h = 0.5 * l;
    let (above, below) = (d.gt(L::splat(h)), d.lt(L::splat(-h)));
    let (minus, plus) = (d - L::splat(l), d + L::splat(l));
    let far = above
        .and(minus.gt(L::splat(h)))
        .or(below.and(plus.lt(L::splat(-h))));
    (minus.blend(above, plus.blend(below, d)), far)
}

/// [`crate::geometry::centroid`]: the sum from zero, then divided by n.
#[inline(always)]
fn centroid<L: Lane>(p: &[P<L>]) -> P<L> {
    let mut s = P::zero();
    for q in p {
        s = s.add(*q);
    }
    s.div(L::splat(p.len() as f64))
}

/// The geometry's `area_grad`: a face's area about its vertex centroid,
/// adding `weight · ∂A/∂p_k` to `grad[k]`.
#[inline(always)]
fn area_grad<L: Lane>(p: &[P<L>], weight: f64, grad: &mut [P<L>]) -> L {
    let n = p.len();
    let c = centroid(p);
    let mut area = L::splat(0.0);
    let mut dc = P::zero();
    for k in 0..n {
        let k1 = next(k, n);
        let (u, w) = (p[k].sub(c), p[k1].sub(c));
        let nrm = u.cross(w);
        let len = nrm.norm();
        area = area + L::splat(0.5) * len;
        let kept = len.not_le(f64::MIN_POSITIVE);
        let nh = nrm.scale(L::splat(0.5 * weight) / len);
        let gk = w.cross(nh);
        let gk1 = nh.cross(u);
        grad[k] = grad[k].add(gk.select(kept, -0.0));
        grad[k1] = grad[k1].add(gk1.select(kept, -0.0));
        dc = dc.sub(gk.add(gk1).select(kept, 0.0));
    }
    let dc = dc.div(L::splat(n as f64));
    for g in grad.iter_mut() {
        *g = g.add(dc);
    }
    area
}

/// The geometry's `face_volume`.
#[inline(always)]
fn face_volume<L: Lane>(p: &[P<L>]) -> L {
    let n = p.len();
    let c = centroid(p);
    let mut s = L::splat(-0.0);
    for k in 0..n {
        s = s + c.dot(p[k].cross(p[next(k, n)]));
    }
    s / L::splat(6.0)
}

/// The geometry's `face_volume_grad`, adding to `grad`.
#[inline(always)]
fn face_volume_grad<L: Lane>(p: &[P<L>], sign: f64, grad: &mut [P<L>]) -> L {
    let n = p.len();
    let c = centroid(p);
    let s = L::splat(sign / 6.0);
    let mut sum = P::zero();
    for k in 0..n {
        sum = sum.add(p[k].cross(p[next(k, n)]));
    }
    let common = sum.scale(s / L::splat(n as f64));
    for j in 0..n {
        let prev = p[if j == 0 { n - 1 } else { j - 1 }];
        grad[j] = grad[j].add(common.add(c.cross(prev.sub(p[next(j, n)])).scale(s)));
    }
    c.dot(sum) / L::splat(6.0)
}

/// The geometry's `quad_volume_grad`.
#[inline(always)]
fn quad_volume_grad<L: Lane>(p: [P<L>; 4]) -> (L, [P<L>; 4]) {
    let c = p[0].add(p[1]).add(p[2]).add(p[3]).scale(L::splat(0.25));
    let (d1, d2) = (p[2].sub(p[0]), p[3].sub(p[1]));
    let s = d1.cross(d2);
    let common = s.div(L::splat(24.0));
    let six = L::splat(6.0);
    let g02 = d2.cross(c).div(six);
    let g13 = c.cross(d1).div(six);
    (
        c.dot(s) / six,
        [
            common.sub(g02),
            common.sub(g13),
            common.add(g02),
            common.add(g13),
        ],
    )
}

/// Four cells of one ring size, unwrapped as [`crate::geometry::CellPoints`]
/// unwraps them, and which of their lateral quads each counts.
struct Batch {
    n: usize,
    apical: [Soa; MAX_RING],
    basal: [Soa; MAX_RING],
    /// Lane i counts the quad from ring position k to k + 1 (a mask).
    counted: [[f64; W]; MAX_RING],
    /// Some lane counts the quad from position k.
    any_counted: [bool; MAX_RING],
}

/// A cell's results in ring order, four lanes wide.
type Ring = [Soa; MAX_RING];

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
trait Kernels {
    fn load(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool);
    /// Lane i's gradient `ring[..n]` into `dst[starts[i]..][..n]`, for the
    /// first `lanes` lanes.
    fn scatter(ring: &Ring, n: usize, dst: &mut [V3], starts: [usize; W], lanes: usize);
    fn surface_grad(b: &Batch, alpha: f64, beta: f64, ga: &mut Ring, gb: &mut Ring) -> [f64; W];
    fn volume_grad(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W];
    fn volume(b: &Batch) -> [f64; W];
}

/// The kernels for the baseline target.
struct Baseline;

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
struct Avx2;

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
fn scatter_avx2(ring: &Ring, n: usize, dst: &mut [V3], starts: [usize; W], lanes: usize) {
    scatter::<Avx>(ring, n, dst, starts, lanes)
}

#[inline(always)]
fn scatter<L: Lane>(ring: &Ring, n: usize, dst: &mut [V3], s: [usize; W], lanes: usize) {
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
fn load_avx2(b: &mut Batch, t: &Tissue, cells: &[u32], n: usize, with_counted: bool) {
    b.load::<Avx>(t, cells, n, with_counted)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn surface_grad_avx2(b: &Batch, alpha: f64, beta: f64, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
    let mut e = [0.0; W];
    by_size!(b.n, N => b.surface_grad::<Avx, N>(alpha, beta, ga, gb)).store(&mut e);
    e
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn volume_grad_avx2(b: &Batch, ga: &mut Ring, gb: &mut Ring) -> [f64; W] {
    let mut v = [0.0; W];
    by_size!(b.n, N => b.volume_grad::<Avx, N>(ga, gb)).store(&mut v);
    v
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn volume_avx2(b: &Batch) -> [f64; W] {
    let mut v = [0.0; W];
    by_size!(b.n, N => b.volume::<Avx, N>()).store(&mut v);
    v
}

/// One cell at a time through the scalar functions.
fn scalar_block(t: &Tissue, cells: Range<usize>, mut out: BlockOut) {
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
fn scalar_cell(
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
fn lanes_block<K: Kernels>(t: &Tissue, cells: Range<usize>, mut out: BlockOut) {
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

/// [`crate::stepcontrol::t1_window_dt`] on `path`: the junctions four at a
/// time, each lane the scalar function's arithmetic for its junction, and
/// the minimum over lanes and junctions (exact in any order).
pub(crate) fn t1_window_dt(
    path: Path,
    t: &Tissue,
    velocity: &crate::energy::Gradient,
    affine_rate: (f64, f64),
    l0: f64,
) -> f64 {
    match path {
        Path::Scalar => crate::stepcontrol::t1_window_dt_scalar(t, velocity, affine_rate, l0),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked in the guard).
        Path::LanesAvx2 if has_avx2() => unsafe { window_avx2(t, velocity, affine_rate, l0) },
        Path::Lanes | Path::LanesAvx2 => window::<Arr>(t, velocity, affine_rate, l0),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn window_avx2(
    t: &Tissue,
    velocity: &crate::energy::Gradient,
    affine_rate: (f64, f64),
    l0: f64,
) -> f64 {
    window::<Avx>(t, velocity, affine_rate, l0)
}

#[inline(always)]
fn window<L: Lane>(
    t: &Tissue,
    velocity: &crate::energy::Gradient,
    affine_rate: (f64, f64),
    l0: f64,
) -> f64 {
    let (va, vb) = (&velocity.apical, &velocity.basal);
    let live: Vec<[usize; 2]> = t
        .live_junctions()
        .map(|(_, j)| j.vertices.map(|v| v as usize))
        .collect();
    let mut dt = L::splat(f64::INFINITY);
    for group in live.chunks(W) {
        let (v0, v1) = ends(padded(group));
        let (ea, eb) = junction_edges::<L>(t, v0, v1);
        let da = points_at::<L>(va, v1).sub(points_at(va, v0));
        let db = points_at::<L>(vb, v1).sub(points_at(vb, v0));
        let (la, lb) = (ea.norm(), eb.norm());
        let length = L::splat(0.5) * (la + lb);
        let rate_a = edge_rate(ea, la, da, affine_rate);
        let rate_b = edge_rate(eb, lb, db, affine_rate);
        let rate = L::splat(0.5) * (rate_a + rate_b);
        dt = dt.min(window_candidate(length, rate, l0));
    }
    let mut lanes = [0.0; W];
    dt.store(&mut lanes);
    lanes.into_iter().fold(f64::INFINITY, f64::min)
}

/// [`crate::active::add_line_gradient`] on `path`: each junction's unit edges
/// times its tension four junctions at a time, added to its vertices in
/// junction order as the scalar function adds them.
pub(crate) fn add_line_gradient(
    path: Path,
    t: &Tissue,
    gamma: &[f64],
    grad: &mut crate::energy::Gradient,
) {
    match path {
        Path::Scalar => crate::active::add_line_gradient_scalar(t, gamma, grad),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked in the guard).
        Path::LanesAvx2 if has_avx2() => unsafe { line_gradient_avx2(t, gamma, grad) },
        Path::Lanes | Path::LanesAvx2 => line_gradient::<Arr>(t, gamma, grad),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn line_gradient_avx2(t: &Tissue, gamma: &[f64], grad: &mut crate::energy::Gradient) {
    line_gradient::<Avx>(t, gamma, grad)
}

#[inline(always)]
fn line_gradient<L: Lane>(t: &Tissue, gamma: &[f64], grad: &mut crate::energy::Gradient) {
    // The junctions that pull: live, of non-zero tension.
    let pulling: Vec<(f64, [usize; 2])> = t
        .live_junctions()
        .filter(|&(k, _)| gamma[k] != 0.0)
        .map(|(k, j)| (gamma[k], j.vertices.map(|v| v as usize)))
        .collect();
    for group in pulling.chunks(W) {
        let j = padded(group);
        let (v0, v1) = ends([j[0].1, j[1].1, j[2].1, j[3].1]);
        let g = L::load(&[j[0].0, j[1].0, j[2].0, j[3].0]);
        let (ea, eb) = junction_edges::<L>(t, v0, v1);
        for (e, out) in [(ea, &mut grad.apical), (eb, &mut grad.basal)] {
            let len = e.norm();
            let u = e.scale(g / len);
            let (mut lens, mut us): ([f64; W], Soa) = Default::default();
            len.store(&mut lens);
            u.store(&mut us);
            for (lane, &len) in lens.iter().enumerate().take(group.len()) {
                if len > 0.0 {
                    let u = V3::new(us[0][lane], us[1][lane], us[2][lane]);
                    out[v1[lane]] += u;
                    out[v0[lane]] -= u;
                }
            }
        }
    }
}

/// The mean of every junction's apical and basal lengths (the length the T1
/// rule tests, `simulation::junction_length`), into
/// `out` by junction index; a collapsed junction's entry is 0.
pub(crate) fn mean_junction_lengths(path: Path, t: &Tissue, out: &mut Vec<f64>) {
    out.clear();
    out.resize(t.junctions.len(), 0.0);
    match path {
        Path::Scalar => {
            for (k, o) in out.iter_mut().enumerate() {
                if !t.junctions[k].is_collapsed() {
                    *o = crate::simulation::junction_length(t, k);
                }
            }
        }
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked in the guard).
        Path::LanesAvx2 if has_avx2() => unsafe { lengths_avx2(t, out) },
        Path::Lanes | Path::LanesAvx2 => lengths::<Arr>(t, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn lengths_avx2(t: &Tissue, out: &mut [f64]) {
    lengths::<Avx>(t, out)
}

#[inline(always)]
fn lengths<L: Lane>(t: &Tissue, out: &mut [f64]) {
    for (group, out) in t.junctions.chunks(W).zip(out.chunks_mut(W)) {
        // A collapsed junction's lanes measure vertex 0 to itself.
        let vertices = padded(group).map(|j| {
            if j.is_collapsed() {
                [0, 0]
            } else {
                j.vertices.map(|v| v as usize)
            }
        });
        let (v0, v1) = ends(vertices);
        let (ea, eb) = junction_edges::<L>(t, v0, v1);
        let (la, lb) = (ea.norm(), eb.norm());
        let mut mean = [0.0; W];
        (L::splat(0.5) * (la + lb)).store(&mut mean);
        out.copy_from_slice(&mean[..out.len()]);
    }
}

/// The step control's `edge_rate`, lane by lane.
#[inline(always)]
fn edge_rate<L: Lane>(e: P<L>, len: L, dv: P<L>, affine_rate: (f64, f64)) -> L {
    let (ax, ay) = (L::splat(affine_rate.0), L::splat(affine_rate.1));
    let rate = (e.dot(dv) + ax * e.x * e.x + ay * e.y * e.y) / len;
    rate.blend(len.not_le(0.0), L::splat(0.0))
}

/// The step control's window for a junction of `length` changing at `rate`,
/// lane by lane: +∞ where the junction sets none.
#[inline(always)]
fn window_candidate<L: Lane>(length: L, rate: L, l0: f64) -> L {
    use crate::stepcontrol::T1_WINDOW_SAFETY;
    let (s, zero, l0v) = (L::splat(T1_WINDOW_SAFETY), L::splat(0.0), L::splat(l0));
    let (long, short) = (length.ge(l0v), length.lt(l0v));
    let (closing, opening) = (rate.lt(zero), rate.gt(zero));
    // −rate where rate < 0, exactly.
    let neg = zero - rate;
    let shrinking = s * (length - L::splat(0.5 * l0)) / neg;
    let reopening = s * (L::splat(1.5 * l0) - length) / rate;
    let closing_inside = s * length / neg;
    shrinking.blend(
        long.and(closing),
        reopening.blend(
            short.and(opening),
            closing_inside.blend(short.and(closing), L::splat(f64::INFINITY)),
        ),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::constraint::tests::uniform;

    /// A tissue of irregular, non-planar cells of 3 to 9 sides (a honeycomb
    /// after T1s and noise), and a few degenerate faces.
    fn rough_tissue() -> Tissue {
        let mut t = crate::honeycomb(8, 8, 2.0).unwrap();
        let mut rnd = uniform(17);
        for v in 0..t.n_vertices() {
            let d = V3::new(0.3 * rnd(), 0.3 * rnd(), 0.4 * rnd());
            t.apical[v] += d;
            t.basal[v] += V3::new(0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd());
        }
        t.wrap_positions();
        // Ring sizes from 3 up: rosettes on a spread of junctions, half of
        // them resolved.
        let mut merged = 0;
        for j in (0..t.junctions.len()).step_by(5) {
            if crate::topology::merge_junction(&mut t, j, 0).is_ok() {
                merged += 1;
            }
        }
        assert!(merged > 5, "{merged} rosettes");
        for r in (0..t.rosettes.len()).rev().step_by(2) {
            crate::topology::split_rosette(&mut t, r, 0.0005);
        }
        // A degenerate apical face: one cell's ring collapsed onto a point.
        let ring = t.cells[3].clone();
        for &v in &ring {
            t.apical[v as usize] = t.apical[ring[0] as usize];
        }
        t
    }

    /// Every output of a block pass over the whole tissue, as bits.
    fn run(path: Path, t: &Tissue) -> Vec<(&'static str, Vec<u64>)> {
        let n = t.n_cells();
        let entries: usize = t.cells.iter().map(Vec::len).sum();
        let mut e = vec![f64::NAN; n];
        let (mut ea, mut eb) = (vec![V3::zeros(); entries], vec![V3::zeros(); entries]);
        let mut v = vec![f64::NAN; n];
        let (mut va, mut vb) = (vec![V3::zeros(); entries], vec![V3::zeros(); entries]);
        let mut vol = vec![f64::NAN; n];
        block_pass(
            path,
            t,
            0..n,
            BlockOut {
                surface: Some((0.6, 1.4, (&mut e, &mut ea, &mut eb))),
                volume_grad: Some((&mut v, &mut va, &mut vb)),
                volume: Some(&mut vol),
                skip: None,
            },
        );
        assert!(e.iter().chain(&v).chain(&vol).all(|x| x.is_finite()));
        let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect();
        let flat = |g: &[V3]| {
            g.iter()
                .flat_map(|v| v.iter().map(|x| x.to_bits()))
                .collect()
        };
        vec![
            ("surface energies", bits(&e)),
            ("surface gradients, apical", flat(&ea)),
            ("surface gradients, basal", flat(&eb)),
            ("volumes", bits(&v)),
            ("volume gradients, apical", flat(&va)),
            ("volume gradients, basal", flat(&vb)),
            ("volumes alone", bits(&vol)),
        ]
    }

    fn assert_paths_agree(t: &Tissue) {
        let reference = run(Path::Scalar, t);
        for path in Path::available() {
            for ((what, got), (_, want)) in run(path, t).iter().zip(&reference) {
                assert!(got == want, "{path:?}: {what} differ from the scalar pass");
            }
        }
    }

    /// Cells of every ring size from 3 to beyond [`MAX_RING`], skew and
    /// non-planar, many straddling the box's edge, their vertices numbered at
    /// random (so each counts a random set of its lateral quads), some with
    /// a collapsed face; five of each size, so that groups fill lanes unevenly.
    fn ring_zoo() -> Tissue {
        let mut rnd = uniform(5);
        let bbox = crate::PeriodicBox::new(6.0, 5.0);
        let (mut apical, mut basal, mut cells) = (Vec::new(), Vec::new(), Vec::new());
        for n in 3..=MAX_RING + 2 {
            for copy in 0..5 {
                let centre = V3::new(6.0 * (rnd() + 0.5), 5.0 * (rnd() + 0.5), rnd());
                let first = apical.len() as u32;
                for k in 0..n {
                    let a = std::f64::consts::TAU * (k as f64 + 0.3 * rnd()) / n as f64;
                    let r = 0.6 * (1.0 + 0.4 * rnd());
                    let mut p = centre + V3::new(r * a.cos(), r * a.sin(), 0.3 * rnd());
                    if copy == 4 && n % 3 == 0 {
                        p = centre;
                    }
                    apical.push(bbox.wrap(p));
                    basal
                        .push(bbox.wrap(p) + V3::new(0.2 * rnd(), 0.2 * rnd(), -1.0 + 0.3 * rnd()));
                }
                let mut ring: Vec<u32> = (first..first + n as u32).collect();
                // Renumber the ring's vertices at random, keeping its order.
                let mut ids = ring.clone();
                for i in (1..n).rev() {
                    let j = ((rnd() + 0.5) * (i + 1) as f64) as usize % (i + 1);
                    ids.swap(i, j);
                }
                let (a0, b0): (Vec<V3>, Vec<V3>) = ring
                    .iter()
                    .map(|&v| (apical[v as usize], basal[v as usize]))
                    .unzip();
                for (k, &id) in ids.iter().enumerate() {
                    apical[id as usize] = a0[k];
                    basal[id as usize] = b0[k];
                }
                ring.copy_from_slice(&ids);
                cells.push(ring);
            }
        }
        Tissue {
            bbox,
            apical,
            basal,
            cells,
            junctions: Vec::new(),
            rosettes: Vec::new(),
        }
    }

    /// The lane paths against the scalar reference on cells of every ring size.
    #[test]
    fn every_ring_size_gives_the_scalar_bits() {
        assert_paths_agree(&ring_zoo());
    }

    /// `t` with every seventh vertex moved by whole box lengths out of the
    /// box (as no step leaves it, but a caller may): the same cells, whose
    /// separations the box now shifts by rounded multiples.
    fn unwrapped(t: &Tissue) -> Tissue {
        let mut u = t.clone();
        let (lx, ly) = (t.bbox.lx, t.bbox.ly);
        for v in (0..u.n_vertices()).step_by(7) {
            let shift = V3::new(2.0 * lx * (1 + v % 3) as f64, -3.0 * ly, 0.0);
            u.apical[v] += shift;
            u.basal[v] += shift;
        }
        let seen = |t: &Tissue| -> Vec<V3> {
            t.cells
                .iter()
                .flat_map(|r| {
                    r.iter()
                        .map(|&v| t.seen_from(r[0] as usize, v as usize, Layer::Apical))
                })
                .collect()
        };
        for (a, b) in seen(&u).iter().zip(seen(t)) {
            assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        }
        u
    }

    /// Positions outside the box take the box's rounded shift, in lanes as
    /// in the scalar pass.
    #[test]
    fn far_images_give_the_scalar_bits() {
        assert_paths_agree(&unwrapped(&ring_zoo()));
    }

    /// The step control's window on every path, against the scalar one:
    /// junctions inside, entering and leaving the T1 window, edges of zero
    /// length, collapsed junctions, a deforming box; and the minimum is that
    /// of the junction that sets it wherever it lies among the lanes.
    #[test]
    fn the_t1_window_has_the_scalar_bits() {
        let mut rnd = uniform(29);
        // A noisy honeycomb (every junction far above l0), and the same with
        // every seventh junction inside the window, opening fast.
        let mut long = crate::honeycomb(8, 8, 2.0).unwrap();
        for p in long.apical.iter_mut().chain(long.basal.iter_mut()) {
            *p += V3::new(0.1 * rnd(), 0.1 * rnd(), 0.1 * rnd());
        }
        long.wrap_positions();
        let mut v = crate::energy::Gradient::zeros(long.n_vertices());
        for g in v.iter_mut() {
            *g = V3::new(rnd(), rnd(), rnd()) * 0.01;
        }
        let mut short = long.clone();
        let mut opening = v.clone();
        for k in (0..short.junctions.len()).step_by(7) {
            let [v0, v1] = short.junctions[k].vertices.map(|v| v as usize);
            let e = short.edge(v0, v1, Layer::Apical).normalize();
            short.apical[v1] = short
                .bbox
                .wrap(short.apical[v0] + e * (0.009 * (rnd() + 0.5)));
            // The basal edge as short: v1's lateral edge that of v0.
            short.basal[v1] = short.apical[v1] + short.basal[v0] - short.apical[v0];
            for layer in [&mut opening.apical, &mut opening.basal] {
                layer[v1] += e;
                layer[v0] -= e;
            }
        }
        let minus = |g: &crate::energy::Gradient| {
            let mut m = g.clone();
            m.iter_mut().for_each(|x| *x = -*x);
            m
        };
        // Entering, leaving and shrinking inside the window each set the step
        // in one of these cases (and rosettes, their fresh junctions and a
        // zero-length edge in the last).
        let mut rough = rough_tissue();
        let mut vr = crate::energy::Gradient::zeros(rough.n_vertices());
        vr.iter_mut()
            .for_each(|g| *g = V3::new(rnd(), rnd(), rnd()));
        // A junction whose apical edge has no length and whose basal edge
        // closes fast: it sets the step through its basal rate alone.
        let (_, j) = rough.live_junctions().next().unwrap();
        let [v0, v1] = j.vertices.map(|v| v as usize);
        rough.apical[v1] = rough.apical[v0];
        rough.basal[v1] = rough.basal[v0] + V3::new(0.004, 0.0, 0.0);
        vr.basal[v1] = V3::new(-10.0, 0.0, 0.0);
        let far = unwrapped(&rough);
        let cases = [
            (&far, vr.clone()),
            (&long, v.clone()),
            (&long, minus(&v)),
            (&short, opening.clone()),
            (&short, minus(&opening)),
            (&rough, vr),
        ];
        let mut bounds = std::collections::BTreeSet::new();
        for (t, v) in &cases {
            for affine in [(0.0, 0.0), (-2.5e-4, 0.0), (-1e-3, 3e-4)] {
                let want = crate::stepcontrol::t1_window_dt_scalar(t, v, affine, 0.01);
                assert!(want.is_finite() && want > 0.0, "{want}");
                bounds.insert(want.to_bits());
                for path in Path::available() {
                    let got = t1_window_dt(path, t, v, affine, 0.01);
                    assert_eq!(got.to_bits(), want.to_bits(), "{path:?} {affine:?}");
                }
            }
        }
        assert!(bounds.len() >= 10, "the cases set different steps");
        let still = crate::energy::Gradient::zeros(short.n_vertices());
        for path in Path::available() {
            assert_eq!(
                t1_window_dt(path, &short, &still, (0.0, 0.0), 0.01),
                f64::INFINITY
            );
        }
    }

    /// The junctions' mean lengths on every path, against the scalar ones.
    #[test]
    fn junction_lengths_have_the_scalar_bits() {
        let rough = rough_tissue();
        assert!(rough.junctions.iter().any(|j| j.is_collapsed()));
        for t in [&rough, &unwrapped(&rough)] {
            let mut want = Vec::new();
            mean_junction_lengths(Path::Scalar, t, &mut want);
            for (k, w) in want.iter().enumerate() {
                if !t.junctions[k].is_collapsed() {
                    let (la, lb) = crate::geometry::junction_lengths(t, k);
                    assert_eq!(w.to_bits(), (0.5 * (la + lb)).to_bits());
                }
            }
            for path in Path::available() {
                let mut got = vec![1.0; 3];
                mean_junction_lengths(path, t, &mut got);
                assert_eq!(got.len(), t.junctions.len());
                for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                    if !t.junctions[k].is_collapsed() {
                        assert_eq!(g.to_bits(), w.to_bits(), "{path:?}: junction {k}");
                    }
                }
            }
        }
    }

    /// The active tensions' gradient on every path, against the scalar one:
    /// tensions of both signs and zeros, collapsed junctions, an edge of no
    /// length, positions outside the box.
    #[test]
    fn the_line_gradient_has_the_scalar_bits() {
        let mut rough = rough_tissue();
        let (_, j) = rough.live_junctions().next().unwrap();
        let [v0, v1] = j.vertices.map(|v| v as usize);
        rough.apical[v1] = rough.apical[v0];
        let mut rnd = uniform(41);
        let gamma: Vec<f64> = (0..rough.junctions.len())
            .map(|k| if k % 5 == 2 { 0.0 } else { rnd() })
            .collect();
        for t in [&rough, &unwrapped(&rough)] {
            let mut start = crate::energy::Gradient::zeros(t.n_vertices());
            start
                .iter_mut()
                .for_each(|g| *g = V3::new(rnd(), rnd(), rnd()));
            let mut want = start.clone();
            crate::active::add_line_gradient_scalar(t, &gamma, &mut want);
            assert!(want != start);
            for path in Path::available() {
                let mut got = start.clone();
                add_line_gradient(path, t, &gamma, &mut got);
                for (g, w) in got.iter().zip(want.iter()) {
                    let bits = |v: &V3| v.map(f64::to_bits);
                    assert_eq!(bits(g), bits(w), "{path:?}");
                }
            }
        }
    }

    /// Skipped cells keep their outputs; the others get the full pass's.
    #[test]
    fn skipped_cells_are_left_as_they_are() {
        let t = ring_zoo();
        let n = t.n_cells();
        let skip: Vec<bool> = (0..n).map(|c| c % 3 == 1).collect();
        let mut full = vec![0.0; n];
        block_pass(
            Path::Scalar,
            &t,
            0..n,
            BlockOut {
                volume: Some(&mut full),
                ..Default::default()
            },
        );
        for path in Path::available() {
            let mut v = vec![f64::NAN; n];
            block_pass(
                path,
                &t,
                0..n,
                BlockOut {
                    volume: Some(&mut v),
                    skip: Some(&skip),
                    ..Default::default()
                },
            );
            for c in 0..n {
                if skip[c] {
                    assert!(v[c].is_nan(), "{path:?}: cell {c} was skipped");
                } else {
                    assert_eq!(v[c].to_bits(), full[c].to_bits(), "{path:?}: cell {c}");
                }
            }
        }
    }

    /// Every lane path gives the scalar reference's bits on every term, for
    /// every ring size present, degenerate faces included.
    #[test]
    fn lanes_give_the_scalar_bits() {
        let t = rough_tissue();
        let sizes: std::collections::BTreeSet<usize> = t.cells.iter().map(Vec::len).collect();
        assert!(sizes.len() >= 4, "ring sizes {sizes:?}");
        assert_paths_agree(&t);
    }
}
