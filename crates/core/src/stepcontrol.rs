//! Step control for the T1 rule.
//!
//! The paper's rule sees a junction only at the ends of steps: it merges one that
//! is shorter than l0 and shorter than a step before. A junction that shrinks
//! through the whole window [0, l0] within one step (or, as a vector, through
//! zero and out again) is never caught, and its T1 is lost; at fixed dt that
//! silently lowers the T1 rate (`make stress`). The same holds for the junction
//! a T1 has just created (0.001 long, with a fresh tension that contracts it
//! half the time): its shrinking back, which undoes the T1, is seen only if a
//! step ends before it passes through zero. A controlled step is as long as the
//! plan allows *and* short enough that, to first order, a junction entering the
//! window lands no deeper than l0/2 in it, one in the window and shrinking keeps
//! at least half its length, and one in the window and growing is seen again
//! before it is l0/2 past its edge.

use crate::energy::Gradient;
use crate::geometry::junction_edges;
use crate::{Tissue, V3};

/// Fraction of the distance to l0/2 a junction may shrink in one step. With ½ a
/// junction at l0 lands at ¾ l0 to first order, and a rate that doubles within
/// the step still lands at ≥ l0/2; a junction far above l0 approaches the window
/// geometrically and enters it after a few steps.
pub const T1_WINDOW_SAFETY: f64 = 0.5;

/// The rate of change of an edge `e` of length `len` of a vertex pair moving with
/// velocities `v0`, `v1`, in a box deforming at the affine rate `(a_x, a_y)`.
fn edge_rate(e: V3, len: f64, v0: V3, v1: V3, affine_rate: (f64, f64)) -> f64 {
    if len == 0.0 {
        return 0.0;
    }
    (e.dot(&(v1 - v0)) + affine_rate.0 * e.x * e.x + affine_rate.1 * e.y * e.y) / len
}

/// The longest step that resolves every junction's passage through the T1
/// window, for vertex velocities `velocity` (the projected force) in a box
/// deforming at `affine_rate`. With c = [`T1_WINDOW_SAFETY`], a junction of
/// mean length L changing at rate L̇ bounds the step by c (L − l0/2)/(−L̇) if
/// L ≥ l0 and L̇ < 0 (entering), c L/(−L̇) if L < l0 and L̇ < 0 (shrinking
/// inside), c (3 l0/2 − L)/L̇ if L < l0 and L̇ > 0 (leaving). Infinite when
/// nothing bounds it.
pub fn t1_window_dt(t: &Tissue, velocity: &Gradient, affine_rate: (f64, f64), l0: f64) -> f64 {
    crate::lanes::t1_window_dt(crate::lanes::Path::current(), t, velocity, affine_rate, l0)
}

/// [`t1_window_dt`] one junction at a time: the reference of the lanes.
pub(crate) fn t1_window_dt_scalar(
    t: &Tissue,
    velocity: &Gradient,
    affine_rate: (f64, f64),
    l0: f64,
) -> f64 {
    let mut dt = f64::INFINITY;
    for (k, j) in t.live_junctions() {
        let [v0, v1] = j.vertices.map(|v| v as usize);
        let (ea, eb) = junction_edges(t, k);
        let (la, lb) = (ea.norm(), eb.norm());
        let length = 0.5 * (la + lb);
        let (va, vb) = (&velocity.apical, &velocity.basal);
        let rate_a = edge_rate(ea, la, va[v0], va[v1], affine_rate);
        let rate_b = edge_rate(eb, lb, vb[v0], vb[v1], affine_rate);
        let rate = 0.5 * (rate_a + rate_b);
        if length >= l0 && rate < 0.0 {
            dt = dt.min(T1_WINDOW_SAFETY * (length - 0.5 * l0) / -rate);
        } else if length < l0 && rate > 0.0 {
            dt = dt.min(T1_WINDOW_SAFETY * (1.5 * l0 - length) / rate);
        } else if length < l0 && rate < 0.0 {
            dt = dt.min(T1_WINDOW_SAFETY * length / -rate);
        }
    }
    dt
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::honeycomb;
    use crate::tissue::Layer;

    /// Velocities that move junction `k`'s two vertices towards each other along
    /// the junction at `speed` each (apical and basal alike), nothing else.
    fn closing(t: &Tissue, k: usize, speed: f64) -> Gradient {
        let mut v = Gradient::zeros(t.n_vertices());
        let [v0, v1] = t.junctions[k].vertices.map(|v| v as usize);
        for (layer, out) in [(Layer::Apical, &mut v.apical), (Layer::Basal, &mut v.basal)] {
            let u = t.edge(v0, v1, layer).normalize() * speed;
            out[v0] += u;
            out[v1] -= u;
        }
        v
    }

    #[test]
    fn the_step_is_bounded_by_the_fastest_closing_junction() {
        let t = honeycomb(4, 4, 2.0).unwrap();
        let l0 = 0.01;
        let still = Gradient::zeros(t.n_vertices());
        assert_eq!(t1_window_dt(&t, &still, (0.0, 0.0), l0), f64::INFINITY);
        let k = 5;
        let length = 0.5
            * (crate::geometry::junction_lengths(&t, k).0
                + crate::geometry::junction_lengths(&t, k).1);
        // Two ends closing at 0.3 each: the junction shrinks at 0.6.
        let dt = t1_window_dt(&t, &closing(&t, k, 0.3), (0.0, 0.0), l0);
        let expected = T1_WINDOW_SAFETY * (length - 0.5 * l0) / 0.6;
        assert!(
            (dt - expected).abs() <= 1e-12 * expected,
            "{dt} vs {expected}"
        );
        // Opening it instead closes the four junctions at its ends, at 120°, at
        // 0.3 cos 60° each (the honeycomb's junctions are all equally long).
        let dt = t1_window_dt(&t, &closing(&t, k, -0.3), (0.0, 0.0), l0);
        let expected = T1_WINDOW_SAFETY * (length - 0.5 * l0) / 0.15;
        assert!(
            (dt - expected).abs() <= 1e-9 * expected,
            "{dt} vs {expected}"
        );
    }

    #[test]
    fn compression_of_the_box_counts_as_shrinking() {
        let t = honeycomb(4, 4, 2.0).unwrap();
        let still = Gradient::zeros(t.n_vertices());
        // Uniaxial compression at rate a shrinks an edge of direction angle θ at
        // a L cos²θ: the bound is that of the junction with the largest cos²θ.
        let a = -0.01;
        let dt = t1_window_dt(&t, &still, (a, 0.0), 0.01);
        let expected = t
            .live_junctions()
            .map(|(k, _)| {
                let (la, lb) = crate::geometry::junction_lengths(&t, k);
                let e = t.edge(
                    t.junctions[k].vertices[0] as usize,
                    t.junctions[k].vertices[1] as usize,
                    Layer::Apical,
                );
                let cos2 = e.x * e.x / e.norm_squared();
                let length = 0.5 * (la + lb);
                if cos2 > 1e-12 {
                    T1_WINDOW_SAFETY * (length - 0.005) / (-a * length * cos2)
                } else {
                    f64::INFINITY
                }
            })
            .fold(f64::INFINITY, f64::min);
        assert!(
            (dt - expected).abs() <= 1e-9 * expected,
            "{dt} vs {expected}"
        );
    }

    #[test]
    fn junctions_inside_the_window_are_resolved_both_ways() {
        let mut t = honeycomb(4, 4, 2.0).unwrap();
        let k = 5;
        let [v0, v1] = t.junctions[k].vertices.map(|v| v as usize);
        // Shorten junction k to 0.005 (< l0) by moving v1 towards v0.
        for layer in [Layer::Apical, Layer::Basal] {
            let e = t.edge(v0, v1, layer);
            let shift = e * (0.005 / e.norm() - 1.0);
            match layer {
                Layer::Apical => t.apical[v1] += shift,
                Layer::Basal => t.basal[v1] += shift,
            }
        }
        // Shrinking at 0.6: half its length in c · 0.005 / 0.6.
        let dt = t1_window_dt(&t, &closing(&t, k, 0.3), (0.0, 0.0), 0.01);
        let expected = T1_WINDOW_SAFETY * 0.005 / 0.6;
        assert!(
            (dt - expected).abs() <= 1e-9 * expected,
            "{dt} vs {expected}"
        );
        // Growing at 0.6: out to l0/2 past the window's edge in c · 0.01 / 0.6
        // (its neighbours shrink far slower than that bound allows).
        let dt = t1_window_dt(&t, &closing(&t, k, -0.3), (0.0, 0.0), 0.01);
        let expected = T1_WINDOW_SAFETY * (0.015 - 0.005) / 0.6;
        assert!(
            (dt - expected).abs() <= 1e-9 * expected,
            "{dt} vs {expected}"
        );
    }
}
