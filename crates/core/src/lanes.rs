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

mod cells;

pub(crate) use cells::BlockOut;
pub(crate) use cells::block_pass;

mod junctions;

pub(crate) use junctions::{add_line_gradient, mean_junction_lengths, t1_window_dt};

#[cfg(test)]
mod tests;
