//! The optional penalty on very small faces that suppresses spikes (paper §3,
//! "Villi", and Fig. S4: basal spikes at villus tips):
//! Σ_i k (a − A0)² H(A0 − a), a each cell's basal area, or, in its mirror
//! image (crypts, β−α < 0, where the apical faces shrink to spikes), its
//! apical area.

use super::EnergyTerm;
use crate::geometry::{CellPoints, polygon_area, polygon_area_grad};
use crate::{Layer, V3};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AreaPenalty {
    /// The face it acts on.
    pub face: Layer,
    /// Modulus k (paper: k_b = 200).
    pub k: f64,
    /// Threshold area A0 below which the penalty acts.
    pub a0: f64,
}

impl AreaPenalty {
    /// The paper's choice on `face`: k = 200, A0 = 30 % of the flat equilibrium
    /// face area.
    pub fn paper(face: Layer, alpha_plus_beta: f64) -> Self {
        Self {
            face,
            k: 200.0,
            a0: 0.3 * crate::generate::flat_area(alpha_plus_beta),
        }
    }

    fn of_area(&self, a: f64) -> (f64, f64) {
        if a < self.a0 {
            let d = a - self.a0;
            (self.k * d * d, 2.0 * self.k * d)
        } else {
            (0.0, 0.0)
        }
    }

    fn ring<'a>(&self, cell: &'a CellPoints) -> &'a [V3] {
        match self.face {
            Layer::Apical => &cell.apical,
            Layer::Basal => &cell.basal,
        }
    }
}

impl EnergyTerm for AreaPenalty {
    fn name(&self) -> &'static str {
        match self.face {
            Layer::Apical => "apical_penalty",
            Layer::Basal => "basal_penalty",
        }
    }
    fn cell_energy(&self, cell: &CellPoints, _: &[u32]) -> f64 {
        self.of_area(polygon_area(self.ring(cell))).0
    }
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        _: &[u32],
        apical: &mut [V3],
        basal: &mut [V3],
    ) -> f64 {
        // The weight depends on the area: the gradient only where it acts.
        let (e, de) = self.of_area(polygon_area(self.ring(cell)));
        if de != 0.0 {
            let grad = match self.face {
                Layer::Apical => apical,
                Layer::Basal => basal,
            };
            polygon_area_grad(self.ring(cell), de, grad);
        }
        e
    }
}
