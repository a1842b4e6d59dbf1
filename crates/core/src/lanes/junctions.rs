//! The junction passes in lanes: the step control's T1 window, the active
//! tensions' line gradient and the T1 test's junction lengths, four
//! junctions at a time, each lane the scalar function's arithmetic.

use super::*;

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
pub(super) fn window_avx2(
    t: &Tissue,
    velocity: &crate::energy::Gradient,
    affine_rate: (f64, f64),
    l0: f64,
) -> f64 {
    window::<Avx>(t, velocity, affine_rate, l0)
}

#[inline(always)]
pub(super) fn window<L: Lane>(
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
pub(super) fn line_gradient_avx2(t: &Tissue, gamma: &[f64], grad: &mut crate::energy::Gradient) {
    line_gradient::<Avx>(t, gamma, grad)
}

#[inline(always)]
pub(super) fn line_gradient<L: Lane>(
    t: &Tissue,
    gamma: &[f64],
    grad: &mut crate::energy::Gradient,
) {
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
pub(super) fn lengths_avx2(t: &Tissue, out: &mut [f64]) {
    lengths::<Avx>(t, out)
}

#[inline(always)]
pub(super) fn lengths<L: Lane>(t: &Tissue, out: &mut [f64]) {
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
pub(super) fn edge_rate<L: Lane>(e: P<L>, len: L, dv: P<L>, affine_rate: (f64, f64)) -> L {
    let (ax, ay) = (L::splat(affine_rate.0), L::splat(affine_rate.1));
    let rate = (e.dot(dv) + ax * e.x * e.x + ay * e.y * e.y) / len;
    rate.blend(len.not_le(0.0), L::splat(0.0))
}

/// The step control's window for a junction of `length` changing at `rate`,
/// lane by lane: +∞ where the junction sets none.
#[inline(always)]
pub(super) fn window_candidate<L: Lane>(length: L, rate: L, l0: f64) -> L {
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
