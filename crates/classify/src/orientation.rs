//! Local fold orientation from the structure tensor of the height gradient.
//!
//! At every grid node, J = G_w ∗ (∇z ∇zᵀ) with a Gaussian window of width w (a
//! quarter of the dominant wavelength, so one flank of a fold). Its leading
//! eigenvector is the local wave direction θ = ½ atan2(2J_xy, J_xx − J_yy) (0 for
//! folds running along y), and the local coherence is
//! c = √((J_xx − J_yy)² + 4J_xy²) / (J_xx + J_yy) ∈ [0, 1]. Averages are weighted
//! by the gradient energy tr J, so flat regions do not vote.
//!
//! From the angles:
//! - nematic order S = |Σ tr J e^{2iθ}| / Σ tr J: 1 for parallel folds, ≈ 0 for a
//!   labyrinth, ≈ cos 2φ for a zig-zag of arms at ±φ;
//! - the mean axis θ̄ = ½ arg Σ tr J e^{2iθ}, and the deviations δ = |θ − θ̄| ∈ [0, π/2];
//! - the zig-zag angle φ = ⟨δ⟩ (degrees) and zig-zag order
//!   1 − std(δ)/std_uniform, std_uniform = π/(4√3) the spread of δ for isotropic
//!   angles. The herringbone signature is locally coherent folds whose deviations
//!   concentrate away from zero: both arms of the zig-zag, few in between.

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::field::HeightGrid;

/// Number of bins of the orientation histogram over [−90°, 90°).
pub const HISTOGRAM_BINS: usize = 18;

/// Orientation statistics of a height field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Orientation {
    /// Weighted mean local coherence.
    pub coherence: f64,
    pub nematic_order: f64,
    /// Mean axis θ̄ of the wave vectors, degrees in (−90, 90].
    pub mean_axis: f64,
    /// φ = ⟨|θ − θ̄|⟩, degrees.
    pub zigzag_angle: f64,
    pub zigzag_order: f64,
    /// Weighted fraction of angles in each 10° bin of θ from −90°.
    pub histogram: Vec<f64>,
}

/// Orientation statistics of `grid`, with the structure-tensor window `window`.
pub fn orientation(grid: &HeightGrid, window: f64) -> Orientation {
    let grad = grid.gradient();
    let component = |f: fn((f64, f64)) -> f64| HeightGrid {
        values: grad.iter().map(|&g| f(g)).collect(),
        ..grid.clone()
    };
    let jxx = component(|g| g.0 * g.0).smoothed(window);
    let jxy = component(|g| g.0 * g.1).smoothed(window);
    let jyy = component(|g| g.1 * g.1).smoothed(window);
    let mut local = Vec::with_capacity(grid.values.len());
    let (mut total, mut c_sum, mut re, mut im) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..grid.values.len() {
        let (a, b, d) = (jxx.values[k], jxy.values[k], jyy.values[k]);
        let trace = a + d;
        if trace <= 0.0 {
            continue;
        }
        let theta = 0.5 * (2.0 * b).atan2(a - d);
        let coherence = ((a - d).powi(2) + 4.0 * b * b).sqrt() / trace;
        local.push((theta, trace));
        total += trace;
        c_sum += trace * coherence;
        re += trace * (2.0 * theta).cos();
        im += trace * (2.0 * theta).sin();
    }
    if total <= 0.0 {
        return Orientation {
            coherence: 0.0,
            nematic_order: 0.0,
            mean_axis: 0.0,
            zigzag_angle: 0.0,
            zigzag_order: 0.0,
            histogram: vec![0.0; HISTOGRAM_BINS],
        };
    }
    let axis = 0.5 * im.atan2(re);
    let deviation = |theta: f64| {
        let d = (theta - axis).rem_euclid(PI);
        d.min(PI - d)
    };
    let mean_dev = local.iter().map(|&(t, w)| w * deviation(t)).sum::<f64>() / total;
    let var_dev = local
        .iter()
        .map(|&(t, w)| w * (deviation(t) - mean_dev).powi(2))
        .sum::<f64>()
        / total;
    let mut histogram = vec![0.0; HISTOGRAM_BINS];
    for &(t, w) in &local {
        let u = (t + PI / 2.0).rem_euclid(PI) / PI;
        histogram[((u * HISTOGRAM_BINS as f64) as usize).min(HISTOGRAM_BINS - 1)] += w / total;
    }
    let uniform_std = PI / (4.0 * 3f64.sqrt());
    Orientation {
        coherence: c_sum / total,
        nematic_order: (re * re + im * im).sqrt() / total,
        mean_axis: axis.to_degrees(),
        zigzag_angle: mean_dev.to_degrees(),
        zigzag_order: 1.0 - var_dev.sqrt() / uniform_std,
        histogram,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::synthetic::{grid_of, triangle};
    use std::f64::consts::TAU;

    fn grid(lx: f64, ly: f64, f: impl Fn(f64, f64) -> f64) -> HeightGrid {
        grid_of(lx, ly, 60, f)
    }

    #[test]
    fn straight_folds_are_coherent_and_aligned() {
        let (lx, ly) = (48.0, 48.0);
        let g = grid(lx, ly, |x, _| (TAU * 4.0 * x / lx).sin());
        let o = orientation(&g, 1.5);
        assert!(o.coherence > 0.9, "{o:?}");
        assert!(o.nematic_order > 0.9, "{o:?}");
        assert!(o.mean_axis.abs() < 2.0, "{o:?}");
        assert!(o.zigzag_angle < 5.0, "{o:?}");
        // All weight near θ = 0: the two bins about zero.
        assert!(o.histogram[8] + o.histogram[9] > 0.9, "{o:?}");
    }

    #[test]
    fn a_zigzag_gives_the_herringbone_signature() {
        // Folds along y whose crest line zig-zags in x with arms at ±φ: the
        // crest at height y sits at x = A·tri(y), slope ±4A/λ_y.
        let (lx, ly) = (48.0, 48.0);
        let (amp, lam_y) = (3.0, 24.0);
        let tri = |y: f64| triangle(y, lam_y);
        let g = grid(lx, ly, |x, y| (TAU * 4.0 * (x - amp * tri(y)) / lx).sin());
        let o = orientation(&g, 1.5);
        let phi = (4.0 * amp / lam_y).atan().to_degrees();
        assert!(o.coherence > 0.8, "{o:?}");
        assert!((o.zigzag_angle - phi).abs() < 6.0, "φ = {phi}: {o:?}");
        assert!(o.zigzag_order > 0.6, "{o:?}");
        assert!(o.nematic_order < 0.95 && o.nematic_order > 0.5, "{o:?}");
        // Bimodal: the bins at ±φ each carry much more than the bin at the axis.
        let bin = |deg: f64| ((deg + 90.0) / 10.0) as usize;
        let axis = o.histogram[bin(0.0)].max(o.histogram[bin(-0.1)]);
        assert!(o.histogram[bin(phi)] > 2.0 * axis, "{o:?}");
        assert!(o.histogram[bin(-phi)] > 2.0 * axis, "{o:?}");
    }

    #[test]
    fn an_isotropic_field_has_no_order() {
        let (lx, ly) = (48.0, 48.0);
        // Sum of plane waves of one wavelength in 24 evenly spread directions,
        // random phases: a labyrinth-like field.
        let mut s = 7u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let waves: Vec<(f64, f64, f64)> = (0..24)
            .map(|k| {
                let a = PI * k as f64 / 24.0;
                (a.cos(), a.sin(), TAU * rnd())
            })
            .collect();
        let q = TAU / 8.0;
        let g = grid(lx, ly, |x, y| {
            waves
                .iter()
                .map(|&(c, s, ph)| (q * (c * x + s * y) + ph).cos())
                .sum()
        });
        let o = orientation(&g, 1.5);
        assert!(o.nematic_order < 0.3, "{o:?}");
        assert!(o.zigzag_order < 0.3, "{o:?}");
        assert!((o.zigzag_angle - 45.0).abs() < 12.0, "{o:?}");
    }
}
