//! The one place means and spreads are computed: a sample's mean with its
//! population and sample standard deviations and its standard error, each
//! named for what it is (the diagram's `_std` columns are the population
//! deviation over a point's replicas; the figures' error bars the sample
//! deviation; σ*'s fit weights the standard error).

/// Mean and spread of a non-empty sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub n: usize,
    pub mean: f64,
    /// Σ (x − mean)².
    squares: f64,
}

impl Sample {
    /// `None` for an empty sample.
    pub fn of(xs: &[f64]) -> Option<Self> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let squares = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
        Some(Self { n, mean, squares })
    }

    /// √(Σ (x − mean)² / n).
    pub fn population_sd(&self) -> f64 {
        (self.squares / self.n as f64).sqrt()
    }

    /// √(Σ (x − mean)² / (n − 1)); 0 for one value.
    pub fn sample_sd(&self) -> f64 {
        match self.n {
            1 => 0.0,
            n => (self.squares / (n - 1) as f64).sqrt(),
        }
    }

    /// The sample deviation over √n, as √(s²/n); 0 for one value.
    pub fn standard_error(&self) -> f64 {
        match self.n {
            1 => 0.0,
            n => (self.squares / (n - 1) as f64 / n as f64).sqrt(),
        }
    }
}

/// The mean of a sample; `None` for an empty one.
pub fn mean(xs: &[f64]) -> Option<f64> {
    Sample::of(xs).map(|s| s.mean)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_spread_is_the_one_it_names() {
        let s = Sample::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((s.n, s.mean), (4, 2.5));
        assert!((s.population_sd() - 1.25f64.sqrt()).abs() < 1e-15);
        assert!((s.sample_sd() - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!((s.standard_error() - (5.0f64 / 12.0).sqrt()).abs() < 1e-15);
        let one = Sample::of(&[7.0]).unwrap();
        assert_eq!(
            (one.population_sd(), one.sample_sd(), one.standard_error()),
            (0.0, 0.0, 0.0)
        );
        assert_eq!(Sample::of(&[]), None);
        assert_eq!(mean(&[]), None);
    }
}
