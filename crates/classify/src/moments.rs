//! Moments of a height field: roughness δz, skewness and excess kurtosis.
//!
//! For heights z_i with mean z̄ and δz² = ⟨(z − z̄)²⟩:
//! skewness = ⟨(z − z̄)³⟩ / δz³ (villi: tall bumps on a flat table, strongly
//! positive), excess kurtosis = ⟨(z − z̄)⁴⟩ / δz⁴ − 3 (0 for a Gaussian field).

/// Roughness, skewness and excess kurtosis of a height sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightMoments {
    pub roughness: f64,
    pub skewness: f64,
    pub excess_kurtosis: f64,
}

impl HeightMoments {
    /// Moments of `z`; a flat field (δz = 0) has zero skewness and kurtosis.
    pub fn of(z: &[f64]) -> Self {
        let n = z.len() as f64;
        let mean = z.iter().sum::<f64>() / n;
        let central = |k: i32| z.iter().map(|x| (x - mean).powi(k)).sum::<f64>() / n;
        let var = central(2);
        let roughness = var.sqrt();
        if roughness <= 1e-300 {
            return Self {
                roughness: 0.0,
                skewness: 0.0,
                excess_kurtosis: 0.0,
            };
        }
        Self {
            roughness,
            skewness: central(3) / roughness.powi(3),
            excess_kurtosis: central(4) / (var * var) - 3.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinusoid_has_known_moments() {
        let n = 10_000;
        let z: Vec<f64> = (0..n)
            .map(|i| 2.0 * (std::f64::consts::TAU * i as f64 / n as f64).sin())
            .collect();
        let m = HeightMoments::of(&z);
        assert!((m.roughness - 2f64.sqrt()).abs() < 1e-9);
        assert!(m.skewness.abs() < 1e-9);
        // ⟨sin⁴⟩ / ⟨sin²⟩² = (3/8) / (1/4) = 1.5.
        assert!((m.excess_kurtosis + 1.5).abs() < 1e-9);
    }

    #[test]
    fn isolated_bumps_are_positively_skewed_and_pits_negatively() {
        let bumps: Vec<f64> = (0..1000)
            .map(|i| if i % 50 == 0 { 5.0 } else { 0.0 })
            .collect();
        let pits: Vec<f64> = bumps.iter().map(|z| -z).collect();
        assert!(HeightMoments::of(&bumps).skewness > 5.0);
        assert!(HeightMoments::of(&pits).skewness < -5.0);
        assert_eq!(HeightMoments::of(&[1.0; 10]).skewness, 0.0);
    }
}
