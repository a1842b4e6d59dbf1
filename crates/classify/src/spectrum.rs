//! The height structure factor on the box's wave vectors, and what it says about
//! folds: dominant wavelength, number of folds along each axis, anisotropy.
//!
//! For heights z_i (mean removed) at in-plane points r_i of a periodic box
//! L_x × L_y, S(q) = |Σ_i z_i e^{−i q·r_i}|² / N on q = 2π (m/L_x, n/L_y). Modes
//! q and −q carry the same power, so only the half plane m > 0, or m = 0 and n > 0,
//! is kept, with |m|, |n| ≤ `max_mode`.
//!
//! The spectral anisotropy is the difference of the eigenvalues of the
//! power-weighted orientation tensor T = Σ S(q) q̂q̂ᵀ / Σ S(q): 1 when all power
//! lies along one direction (parallel folds), 0 for an isotropic field
//! (labyrinths, bumps).

use std::f64::consts::TAU;

/// One mode of the structure factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    pub m: i32,
    pub n: i32,
    pub power: f64,
}

/// Fold features of a height field.
#[derive(Clone, Debug, PartialEq)]
pub struct Spectrum {
    pub modes: Vec<Mode>,
    /// The mode of largest power.
    pub dominant: Mode,
    /// 2π/|q| of the dominant mode.
    pub dominant_wavelength: f64,
    /// 2π/⟨|q|⟩, the mean over the power of the modes of wavelength at least
    /// the shortest fold's: the wavelength of folds whose power a bend or a
    /// zig-zag spreads over several modes. A small box's upper modes reach
    /// the cell-scale roughness, which would otherwise count as folds.
    pub mean_wavelength: f64,
    /// Wavelengths of the dominant mode along x and y: the number of folds a line
    /// along that axis crosses.
    pub folds_x: u32,
    pub folds_y: u32,
    pub anisotropy: f64,
    /// Direction of the dominant wave vector, in radians from the x axis, in
    /// (−π/2, π/2]: 0 for folds running along y (compression along x).
    pub orientation: f64,
}

/// The structure factor of heights `z` at points `(x, y)` in a box `lx × ly`;
/// the mean wavelength counts the modes of wavelength ≥ `shortest_fold`.
pub fn spectrum(
    points: &[(f64, f64)],
    z: &[f64],
    lx: f64,
    ly: f64,
    max_mode: i32,
    shortest_fold: f64,
) -> Spectrum {
    assert_eq!(points.len(), z.len());
    let n_pts = z.len() as f64;
    let mean = z.iter().sum::<f64>() / n_pts;
    let mut modes = Vec::new();
    for m in 0..=max_mode {
        for n in -max_mode..=max_mode {
            if m == 0 && n <= 0 {
                continue;
            }
            let (qx, qy) = (TAU * m as f64 / lx, TAU * n as f64 / ly);
            let (mut re, mut im) = (0.0, 0.0);
            for (&(x, y), &h) in points.iter().zip(z) {
                let phase = qx * x + qy * y;
                re += (h - mean) * phase.cos();
                im -= (h - mean) * phase.sin();
            }
            modes.push(Mode {
                m,
                n,
                power: (re * re + im * im) / n_pts,
            });
        }
    }
    let dominant = *modes
        .iter()
        .max_by(|a, b| a.power.total_cmp(&b.power))
        .expect("at least one mode");
    let q = |md: &Mode| (TAU * md.m as f64 / lx, TAU * md.n as f64 / ly);
    let (qx, qy) = q(&dominant);
    let (mut txx, mut txy, mut tyy, mut total) = (0.0, 0.0, 0.0, 0.0);
    let (mut fold_power, mut q_sum) = (0.0, 0.0);
    for md in &modes {
        let (a, b) = q(md);
        let norm2 = a * a + b * b;
        txx += md.power * a * a / norm2;
        txy += md.power * a * b / norm2;
        tyy += md.power * b * b / norm2;
        total += md.power;
        if TAU / norm2.sqrt() >= shortest_fold {
            fold_power += md.power;
            q_sum += md.power * norm2.sqrt();
        }
    }
    let anisotropy = if total > 0.0 {
        (((txx - tyy) / total).powi(2) + (2.0 * txy / total).powi(2)).sqrt()
    } else {
        0.0
    };
    Spectrum {
        dominant_wavelength: TAU / (qx * qx + qy * qy).sqrt(),
        mean_wavelength: if q_sum > 0.0 {
            TAU * fold_power / q_sum
        } else {
            f64::INFINITY
        },
        folds_x: dominant.m.unsigned_abs(),
        folds_y: dominant.n.unsigned_abs(),
        anisotropy,
        orientation: qy.atan2(qx),
        dominant,
        modes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::synthetic::points;

    #[test]
    fn a_sinusoid_of_n_folds_gives_n_folds_and_full_anisotropy() {
        let (lx, ly) = (12.0, 10.0);
        let p = points(lx, ly, 40);
        for folds in [1, 3, 5] {
            let z: Vec<f64> = p
                .iter()
                .map(|&(x, _)| (TAU * folds as f64 * x / lx).sin())
                .collect();
            let s = spectrum(&p, &z, lx, ly, 8, 0.0);
            assert_eq!((s.folds_x, s.folds_y), (folds, 0));
            assert!((s.dominant_wavelength - lx / folds as f64).abs() < 1e-9);
            // The jittered points leak a little power into other modes.
            let rel = s.mean_wavelength * folds as f64 / lx - 1.0;
            assert!(rel.abs() < 0.03, "mean wavelength {}", s.mean_wavelength);
            assert!(s.anisotropy > 0.95, "anisotropy {}", s.anisotropy);
            assert!(s.orientation.abs() < 1e-12);
        }
        // Folds along x (varying in y) are recognised too.
        let z: Vec<f64> = p.iter().map(|&(_, y)| (TAU * 2.0 * y / ly).cos()).collect();
        let s = spectrum(&p, &z, lx, ly, 8, 0.0);
        assert_eq!((s.folds_x, s.folds_y), (0, 2));
        assert!(s.anisotropy > 0.95);
    }

    /// One fold across a small box with roughness at the box's eighth mode
    /// (a cell-scale wave on a 12 × 12 patch): the mean wavelength is the
    /// fold's once the modes shorter than the shortest fold are left out, and
    /// far below it where they count.
    #[test]
    fn the_mean_wavelength_leaves_out_what_is_shorter_than_a_fold() {
        let (lx, ly) = (8.0, 8.0);
        let p = points(lx, ly, 24);
        let z: Vec<f64> = p
            .iter()
            .map(|&(x, y)| (TAU * x / lx).sin() + 0.6 * (TAU * 8.0 * y / ly).sin())
            .collect();
        let folds = spectrum(&p, &z, lx, ly, 8, 2.0);
        assert!(
            (folds.mean_wavelength / lx - 1.0).abs() < 0.03,
            "{}",
            folds.mean_wavelength
        );
        let all = spectrum(&p, &z, lx, ly, 8, 0.0);
        assert!(all.mean_wavelength < 0.5 * lx, "{}", all.mean_wavelength);
        assert_eq!(folds.dominant, all.dominant);
    }

    #[test]
    fn an_isotropic_random_phase_field_has_no_anisotropy() {
        let (lx, ly) = (10.0, 10.0);
        let p = points(lx, ly, 40);
        // Equal amplitudes on every mode of a ring |q| ≈ 2π·4/L, random phases.
        let mut phase = 0.7f64;
        let mut ring = Vec::new();
        for m in -6i32..=6 {
            for n in -6i32..=6 {
                let r = ((m * m + n * n) as f64).sqrt();
                if (3.5..4.5).contains(&r) && (m > 0 || (m == 0 && n > 0)) {
                    phase = (phase * 7.31 + 1.17).fract();
                    ring.push((m, n, TAU * phase));
                }
            }
        }
        let z: Vec<f64> = p
            .iter()
            .map(|&(x, y)| {
                ring.iter()
                    .map(|&(m, n, ph)| (TAU * (m as f64 * x / lx + n as f64 * y / ly) + ph).cos())
                    .sum()
            })
            .collect();
        let s = spectrum(&p, &z, lx, ly, 8, 0.0);
        assert!(s.anisotropy < 0.2, "anisotropy {}", s.anisotropy);
        let q = ((s.folds_x.pow(2) + s.folds_y.pow(2)) as f64).sqrt();
        assert!(
            (3.5..4.5).contains(&q),
            "dominant mode off the ring: {:?}",
            s.dominant
        );
    }
}
