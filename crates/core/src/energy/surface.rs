//! Surface tensions: α a_a, β a_b and the lateral term (each quad once, weight 1).

use super::{EnergyTerm, Surface};
use crate::V3;
use crate::geometry::{CellPoints, polygon_area, polygon_area_grad};

/// α Σ_i a_a^(i): apical surface tension.
#[derive(Clone, Copy, Debug)]
pub struct ApicalTension {
    pub alpha: f64,
}

impl EnergyTerm for ApicalTension {
    fn name(&self) -> &'static str {
        "apical"
    }
    fn surface(&self) -> Option<Surface> {
        Some(Surface::Apical(self.alpha))
    }
    fn cell_energy(&self, cell: &CellPoints, _: &[u32]) -> f64 {
        self.alpha * polygon_area(&cell.apical)
    }
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        _: &[u32],
        apical: &mut [V3],
        _: &mut [V3],
    ) -> f64 {
        self.alpha * polygon_area_grad(&cell.apical, self.alpha, apical)
    }
}

/// β Σ_i a_b^(i): basal surface tension.
#[derive(Clone, Copy, Debug)]
pub struct BasalTension {
    pub beta: f64,
}

impl EnergyTerm for BasalTension {
    fn name(&self) -> &'static str {
        "basal"
    }
    fn surface(&self) -> Option<Surface> {
        Some(Surface::Basal(self.beta))
    }
    fn cell_energy(&self, cell: &CellPoints, _: &[u32]) -> f64 {
        self.beta * polygon_area(&cell.basal)
    }
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        _: &[u32],
        _: &mut [V3],
        basal: &mut [V3],
    ) -> f64 {
        self.beta * polygon_area_grad(&cell.basal, self.beta, basal)
    }
}

/// ½ Σ_i a_l^(i) = Σ_junctions a_quad: every lateral quad is shared by two cells,
/// which run along its junction in opposite directions; it is counted once, by
/// the cell whose ring runs from the junction's lower vertex index to its higher.
#[derive(Clone, Copy, Debug)]
pub struct LateralTension;

/// The ring positions (k, k + 1) of the junctions whose quads the cell counts.
fn counted_quads(ring: &[u32]) -> impl Iterator<Item = (usize, usize)> + '_ {
    let n = ring.len();
    (0..n)
        .map(move |k| (k, if k + 1 == n { 0 } else { k + 1 }))
        .filter(|&(k, k1)| ring[k] < ring[k1])
}

/// The lateral quad between ring positions k and k1, `[a_k, a_k1, b_k1, b_k]`.
fn quad(cell: &CellPoints, k: usize, k1: usize) -> [V3; 4] {
    [
        cell.apical[k],
        cell.apical[k1],
        cell.basal[k1],
        cell.basal[k],
    ]
}

impl EnergyTerm for LateralTension {
    fn name(&self) -> &'static str {
        "lateral"
    }
    fn surface(&self) -> Option<Surface> {
        Some(Surface::Lateral)
    }
    fn cell_energy(&self, cell: &CellPoints, ring: &[u32]) -> f64 {
        counted_quads(ring)
            .map(|(k, k1)| polygon_area(&quad(cell, k, k1)))
            .sum()
    }
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        ring: &[u32],
        apical: &mut [V3],
        basal: &mut [V3],
    ) -> f64 {
        let mut energy = 0.0;
        for (k, k1) in counted_quads(ring) {
            let mut g = [V3::zeros(); 4];
            energy += polygon_area_grad(&quad(cell, k, k1), 1.0, &mut g);
            apical[k] += g[0];
            apical[k1] += g[1];
            basal[k1] += g[2];
            basal[k] += g[3];
        }
        energy
    }
}
