//! Surface tensions: α a_a, β a_b and the lateral term (each quad once, weight 1).

use super::{EnergyTerm, Gradient, layer_area_term};
use crate::geometry::{lateral_quad, polygon_area, polygon_area_grad};
use crate::tissue::Layer;
use crate::{Tissue, V3};

/// α Σ_i a_a^(i): apical surface tension.
#[derive(Clone, Copy, Debug)]
pub struct ApicalTension {
    pub alpha: f64,
}

impl EnergyTerm for ApicalTension {
    fn name(&self) -> &'static str {
        "apical"
    }
    fn energy(&self, t: &Tissue) -> f64 {
        layer_area_term(t, Layer::Apical, None, |a| (self.alpha * a, self.alpha))
    }
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        layer_area_term(t, Layer::Apical, Some(&mut grad.apical), |a| {
            (self.alpha * a, self.alpha)
        })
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
    fn energy(&self, t: &Tissue) -> f64 {
        layer_area_term(t, Layer::Basal, None, |a| (self.beta * a, self.beta))
    }
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        layer_area_term(t, Layer::Basal, Some(&mut grad.basal), |a| {
            (self.beta * a, self.beta)
        })
    }
}

/// ½ Σ_i a_l^(i) = Σ_junctions a_quad: every lateral quad is shared by two cells.
#[derive(Clone, Copy, Debug)]
pub struct LateralTension;

impl EnergyTerm for LateralTension {
    fn name(&self) -> &'static str {
        "lateral"
    }
    fn energy(&self, t: &Tissue) -> f64 {
        t.live_junctions()
            .map(|(j, _)| polygon_area(&lateral_quad(t, j).1))
            .sum()
    }
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        let quad_grad = |j: usize| {
            let (_, quad) = lateral_quad(t, j);
            let mut g = [V3::zeros(); 4];
            let area = polygon_area_grad(&quad, 1.0, &mut g);
            (j, area, g)
        };
        let mut energy = 0.0;
        let add = |(j, area, g): (usize, f64, [V3; 4])| {
            energy += area;
            let [v0, v1] = t.junctions[j].vertices.map(|v| v as usize);
            grad.apical[v0] += g[0];
            grad.apical[v1] += g[1];
            grad.basal[v1] += g[2];
            grad.basal[v0] += g[3];
        };
        let live = |&j: &usize| !t.junctions[j].is_collapsed();
        if crate::par::enabled() {
            // Quad gradients in blocks of junctions, added in junction order.
            let blocks = crate::par::map_blocks(t.junctions.len(), |js| {
                js.filter(live).map(quad_grad).collect::<Vec<_>>()
            });
            blocks.into_iter().flatten().for_each(add);
        } else {
            (0..t.junctions.len())
                .filter(live)
                .map(quad_grad)
                .for_each(add);
        }
        energy
    }
}
