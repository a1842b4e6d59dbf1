//! The energy w = Σ_i [α a_a + β a_b + ½ a_l] (+ the optional basal-area penalty),
//! one type per term, each with its analytic gradient beside its energy.

mod basal_penalty;
mod surface;

pub use basal_penalty::BasalAreaPenalty;
pub use surface::{ApicalTension, BasalTension, LateralTension};

use serde::{Deserialize, Serialize};

use crate::tissue::Layer;
use crate::{Tissue, V3};

/// ∂w/∂r for every apical and basal vertex position.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gradient {
    pub apical: Vec<V3>,
    pub basal: Vec<V3>,
}

impl Gradient {
    pub fn zeros(n_vertices: usize) -> Self {
        Self {
            apical: vec![V3::zeros(); n_vertices],
            basal: vec![V3::zeros(); n_vertices],
        }
    }

    /// Resizes to `n_vertices` and sets every entry to zero.
    pub fn reset(&mut self, n_vertices: usize) {
        self.apical.clear();
        self.apical.resize(n_vertices, V3::zeros());
        self.basal.clear();
        self.basal.resize(n_vertices, V3::zeros());
    }

    pub fn iter(&self) -> impl Iterator<Item = &V3> {
        self.apical.iter().chain(self.basal.iter())
    }

    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut V3> {
        self.apical.iter_mut().chain(self.basal.iter_mut())
    }

    /// Largest vertex-vector norm.
    pub fn max_norm(&self) -> f64 {
        self.iter().map(|g| g.norm()).fold(0.0, f64::max)
    }

    /// Sum of all entries: the net force on the tissue, negated.
    pub fn sum(&self) -> V3 {
        self.iter().sum()
    }

    /// Zeroes the z component of every basal entry (the pinned basal plane).
    pub fn pin_basal_z(&mut self) {
        for g in &mut self.basal {
            g.z = 0.0;
        }
    }
}

/// One energy term: its value and its gradient, side by side.
pub trait EnergyTerm: Send + Sync {
    /// Short name used in outputs (`apical`, `basal`, `lateral`, …).
    fn name(&self) -> &'static str;
    /// The term's energy.
    fn energy(&self, t: &Tissue) -> f64;
    /// Adds the term's gradient to `grad` and returns its energy.
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64;
}

/// The sum of the model's energy terms.
pub struct Energy {
    pub terms: Vec<Box<dyn EnergyTerm>>,
}

impl Energy {
    /// w = Σ [α a_a + β a_b + ½ a_l], plus the basal-area penalty if given.
    pub fn new(alpha: f64, beta: f64, penalty: Option<BasalAreaPenalty>) -> Self {
        let mut terms: Vec<Box<dyn EnergyTerm>> = vec![
            Box::new(ApicalTension { alpha }),
            Box::new(BasalTension { beta }),
            Box::new(LateralTension),
        ];
        if let Some(p) = penalty {
            terms.push(Box::new(p));
        }
        Self { terms }
    }

    pub fn total(&self, t: &Tissue) -> f64 {
        self.terms.iter().map(|e| e.energy(t)).sum()
    }

    /// Energy of each term by name.
    pub fn breakdown(&self, t: &Tissue) -> Vec<(&'static str, f64)> {
        self.terms.iter().map(|e| (e.name(), e.energy(t))).collect()
    }

    /// Overwrites `grad` with ∇w and returns w.
    pub fn gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        grad.reset(t.n_vertices());
        self.terms.iter().map(|e| e.add_gradient(t, grad)).sum()
    }
}

/// Σ over cells of `f(area)` for one layer, adding `f'(area) ∂area/∂r` to `grad`.
///
/// `f` returns the energy and its derivative for a cell's face area. The area
/// gradients are computed in blocks of cells (in parallel where
/// [`crate::par::enabled`]) and added to the vertices in cell order.
pub(crate) fn layer_area_term(
    t: &Tissue,
    layer: Layer,
    grad: Option<&mut [V3]>,
    f: impl Fn(f64) -> (f64, f64),
) -> f64 {
    let face = |c: usize, pts: &mut Vec<V3>| {
        let ring = &t.cells[c];
        let o = ring[0] as usize;
        pts.clear();
        pts.extend(ring.iter().map(|&v| t.seen_from(o, v as usize, layer)));
    };
    let Some(g) = grad else {
        let mut pts = Vec::with_capacity(12);
        return (0..t.n_cells())
            .map(|c| {
                face(c, &mut pts);
                f(crate::geometry::polygon_area(&pts)).0
            })
            .sum();
    };
    // The area is needed before its derivative: the gradients are evaluated
    // with weight 1 and scaled, since the area gradient is linear in the weight.
    let area_grad = |c: usize, pts: &mut Vec<V3>, local: &mut Vec<V3>| {
        face(c, pts);
        let start = local.len();
        local.resize(start + pts.len(), V3::zeros());
        crate::geometry::polygon_area_grad(pts, 1.0, &mut local[start..])
    };
    let add = |g: &mut [V3], c: usize, area: f64, local: &[V3]| {
        let (e, de) = f(area);
        if de != 0.0 {
            for (&v, l) in t.cells[c].iter().zip(local) {
                g[v as usize] += de * l;
            }
        }
        e
    };
    let mut pts = Vec::with_capacity(12);
    if !crate::par::enabled() {
        // One cell at a time, without the blocks' buffers (the same sums).
        let mut local = Vec::with_capacity(12);
        let mut energy = 0.0;
        for c in 0..t.n_cells() {
            local.clear();
            let area = area_grad(c, &mut pts, &mut local);
            energy += add(g, c, area, &local);
        }
        return energy;
    }
    let blocks = crate::par::map_blocks(t.n_cells(), |cells| {
        let mut pts = Vec::with_capacity(12);
        let mut local: Vec<V3> = Vec::with_capacity(7 * cells.len());
        let areas: Vec<f64> = cells
            .clone()
            .map(|c| area_grad(c, &mut pts, &mut local))
            .collect();
        (cells, areas, local)
    });
    let mut energy = 0.0;
    for (cells, areas, local) in &blocks {
        let mut local = local.as_slice();
        for (c, &area) in cells.clone().zip(areas) {
            energy += add(g, c, area, local);
            local = &local[t.cells[c].len()..];
        }
    }
    energy
}
