//! The optional penalty on very small basal faces that suppresses basal spikes at
//! villus tips (paper §3, "Villi"): Σ_i k_b (a_b − A0)² H(A0 − a_b).

use serde::{Deserialize, Serialize};

use super::EnergyTerm;
use crate::V3;
use crate::geometry::{CellPoints, polygon_area, polygon_area_grad};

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
    fn cell_energy(&self, cell: &CellPoints, _: &[u32]) -> f64 {
        self.of_area(polygon_area(&cell.basal)).0
    }
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        _: &[u32],
        _: &mut [V3],
        basal: &mut [V3],
    ) -> f64 {
        // The weight depends on the area: the gradient only where it acts.
        let (e, de) = self.of_area(polygon_area(&cell.basal));
        if de != 0.0 {
            polygon_area_grad(&cell.basal, de, basal);
        }
        e
    }
}
