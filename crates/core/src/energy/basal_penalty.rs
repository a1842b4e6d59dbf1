//! The optional penalty on very small basal faces that suppresses basal spikes at
//! villus tips (paper §3, "Villi"): Σ_i k_b (a_b − A0)² H(A0 − a_b).

use serde::{Deserialize, Serialize};

use super::{EnergyTerm, Gradient, layer_area_term};
use crate::Tissue;
use crate::tissue::Layer;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BasalAreaPenalty {
    /// Modulus k_b (paper: 200).
    pub k_b: f64,
    /// Threshold area A0 below which the penalty acts.
    pub a0: f64,
}

impl BasalAreaPenalty {
    /// The paper's choice: k_b = 200, A0 = 30 % of the flat equilibrium basal area.
    pub fn paper(alpha_plus_beta: f64) -> Self {
        Self {
            k_b: 200.0,
            a0: 0.3 * crate::generate::flat_area(alpha_plus_beta),
        }
    }

    fn of_area(&self, a: f64) -> (f64, f64) {
        if a < self.a0 {
            let d = a - self.a0;
            (self.k_b * d * d, 2.0 * self.k_b * d)
        } else {
            (0.0, 0.0)
        }
    }
}

impl EnergyTerm for BasalAreaPenalty {
    fn name(&self) -> &'static str {
        "basal_penalty"
    }
    fn energy(&self, t: &Tissue) -> f64 {
        layer_area_term(t, Layer::Basal, None, |a| self.of_area(a))
    }
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        layer_area_term(t, Layer::Basal, Some(&mut grad.basal), |a| self.of_area(a))
    }
}
