//! Active junctional tension fluctuations: each junction k carries a line tension
//! γ_k(t) following an Ornstein–Uhlenbeck process (τ_m, stationary std σ), and
//! the active force −Σ_k γ_k ∇(L_a^(k) + L_b^(k)) acts on its apical and basal edge.

use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;

use crate::energy::Gradient;
use crate::tissue::Layer;
use crate::{Tissue, V3};

/// The exact one-step update of the OU process: γ ← γ e^(−dt/τ) + σ √(1 − e^(−2dt/τ)) ξ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrnsteinUhlenbeck {
    decay: f64,
    kick: f64,
}

impl OrnsteinUhlenbeck {
    pub fn new(sigma: f64, tau: f64, dt: f64) -> Self {
        let decay = (-dt / tau).exp();
        Self {
            decay,
            kick: sigma * (1.0 - decay * decay).sqrt(),
        }
    }

    /// Advances every live junction's tension by one step, drawing one normal
    /// number per live junction in index order from `rng`.
    pub fn advance(&self, t: &Tissue, gamma: &mut [f64], rng: &mut Pcg64) {
        for (k, _) in t.live_junctions() {
            let xi: f64 = StandardNormal.sample(rng);
            gamma[k] = gamma[k] * self.decay + self.kick * xi;
        }
    }
}

/// Σ_k γ_k (L_a^(k) + L_b^(k)): the "energy" whose negative gradient at fixed γ is
/// the active force.
pub fn line_energy(t: &Tissue, gamma: &[f64]) -> f64 {
    t.live_junctions()
        .map(|(k, _)| {
            let (la, lb) = crate::geometry::junction_lengths(t, k);
            gamma[k] * (la + lb)
        })
        .sum()
}

/// Adds ∇ Σ_k γ_k (L_a^(k) + L_b^(k)) to `grad` (so −grad gains the active force),
/// on the path this process picked ([`crate::lanes::Path`]; the same bits on
/// every path).
pub fn add_line_gradient(t: &Tissue, gamma: &[f64], grad: &mut Gradient) {
    crate::lanes::add_line_gradient(crate::lanes::Path::current(), t, gamma, grad)
}

/// [`add_line_gradient`] one junction at a time: the reference.
pub(crate) fn add_line_gradient_scalar(t: &Tissue, gamma: &[f64], grad: &mut Gradient) {
    for (k, j) in t.live_junctions() {
        let g = gamma[k];
        if g == 0.0 {
            continue;
        }
        let [v0, v1] = j.vertices.map(|v| v as usize);
        for (layer, out) in [
            (Layer::Apical, &mut grad.apical),
            (Layer::Basal, &mut grad.basal),
        ] {
            let d = t.edge(v0, v1, layer);
            let len = d.norm();
            if len > 0.0 {
                let u: V3 = d * (g / len);
                out[v1] += u;
                out[v0] -= u;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::{Purpose, stream};

    /// Stationary variance and autocorrelation e^(−t/τ), with tolerances from the
    /// sample size: for N effectively independent samples the variance estimate has
    /// std ≈ σ² √(2/N_eff) and the lag-correlation estimate ≈ √(1/N_eff).
    #[test]
    fn ou_has_stationary_variance_and_exponential_autocorrelation() {
        let t = crate::honeycomb(8, 8, 2.0).unwrap(); // 192 junctions
        let (sigma, tau, dt) = (0.3, 1.0, 0.05);
        let ou = OrnsteinUhlenbeck::new(sigma, tau, dt);
        let mut rng = stream(42, Purpose::Tension);
        let nj = t.junctions.len();
        let mut gamma: Vec<f64> = (0..nj)
            .map(|_| {
                let x: f64 = StandardNormal.sample(&mut rng);
                sigma * x
            })
            .collect();
        let steps = 4000; // 200 τ per junction
        let lags = [10usize, 20, 40]; // 0.5 τ, 1 τ, 2 τ
        let mut history: Vec<Vec<f64>> = Vec::with_capacity(steps);
        for _ in 0..steps {
            ou.advance(&t, &mut gamma, &mut rng);
            history.push(gamma.clone());
        }
        let samples: Vec<f64> = history.iter().flatten().copied().collect();
        let n = samples.len() as f64;
        let var = samples.iter().map(|g| g * g).sum::<f64>() / n;
        // Correlation time τ/dt = 20 steps: N_eff ≈ N dt / (2τ).
        let n_eff = n * dt / (2.0 * tau);
        // Four standard errors of a variance estimate, σ² √(2/N_eff).
        let tol_var = 4.0 * sigma * sigma * (2.0 / n_eff).sqrt();
        assert!(
            (var - sigma * sigma).abs() < tol_var,
            "variance {var} vs {}",
            sigma * sigma
        );
        for &lag in &lags {
            let mut c = 0.0;
            let mut m = 0usize;
            for s in 0..steps - lag {
                for (a, b) in history[s].iter().zip(&history[s + lag]) {
                    c += a * b;
                    m += 1;
                }
            }
            let rho = c / m as f64 / (sigma * sigma);
            let expect = (-(lag as f64) * dt / tau).exp();
            // Four standard errors of a lag correlation, √((1 + ρ²)/N_eff).
            let tol = 4.0 * ((1.0 + expect * expect) / n_eff).sqrt();
            assert!(
                (rho - expect).abs() < tol,
                "lag {lag}: ρ = {rho}, expected {expect} ± {tol}"
            );
        }
    }

    #[test]
    fn zero_sigma_keeps_tensions_at_zero() {
        let t = crate::honeycomb(4, 4, 2.0).unwrap();
        let ou = OrnsteinUhlenbeck::new(0.0, 1.0, 0.01);
        let mut g = vec![0.0; t.junctions.len()];
        ou.advance(&t, &mut g, &mut stream(1, Purpose::Tension));
        assert!(g.iter().all(|&x| x == 0.0));
    }
}
