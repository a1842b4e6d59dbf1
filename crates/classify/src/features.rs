//! The scalar features of one tissue state that the sweep records per run.

use serde::{Deserialize, Serialize};

use crate::moments::HeightMoments;
use crate::spectrum::spectrum;

/// Highest Fourier mode index examined along each axis.
pub const MAX_MODE: i32 = 8;

/// Features of an apical height field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Features {
    pub roughness: f64,
    pub skewness: f64,
    pub excess_kurtosis: f64,
    pub dominant_wavelength: f64,
    pub folds_x: u32,
    pub folds_y: u32,
    pub anisotropy: f64,
    pub orientation: f64,
}

impl Features {
    /// Features of heights `z` at in-plane points `(x, y)` in an `lx × ly` box.
    pub fn of(points: &[(f64, f64)], z: &[f64], lx: f64, ly: f64) -> Self {
        let m = HeightMoments::of(z);
        let s = spectrum(points, z, lx, ly, MAX_MODE);
        Self {
            roughness: m.roughness,
            skewness: m.skewness,
            excess_kurtosis: m.excess_kurtosis,
            dominant_wavelength: s.dominant_wavelength,
            folds_x: s.folds_x,
            folds_y: s.folds_y,
            anisotropy: s.anisotropy,
            orientation: s.orientation,
        }
    }
}
