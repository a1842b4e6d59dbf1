//! The energy w = Σ_i [α a_a + β a_b + ½ a_l] (+ the optional area penalties),
//! one type per term, each with its analytic gradient beside its energy.

mod area_penalty;
mod surface;

pub use area_penalty::AreaPenalty;
pub use surface::{ApicalTension, BasalTension, LateralTension};

use serde::{Deserialize, Serialize};

use crate::geometry::CellPoints;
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

    /// Resizes to `n_vertices`, leaving the entries kept as they were.
    pub fn resize(&mut self, n_vertices: usize) {
        self.apical.resize(n_vertices, V3::zeros());
        self.basal.resize(n_vertices, V3::zeros());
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

/// One energy term: its value and its gradient, side by side, cell by cell.
///
/// Every term is a sum over cells of a function of the cell's unwrapped points
/// ([`CellPoints`]), so that the energy's gradient is one pass over the cells
/// that loads each ring once for all terms ([`Energy::gradient`]).
pub trait EnergyTerm: Send + Sync {
    /// Short name used in outputs (`apical`, `basal`, `lateral`, …).
    fn name(&self) -> &'static str;
    /// The term's energy in one cell, from its points and its ring of vertices.
    fn cell_energy(&self, cell: &CellPoints, ring: &[u32]) -> f64;
    /// [`EnergyTerm::cell_energy`], adding its gradient with respect to the
    /// cell's apical and basal points to `apical[k]` and `basal[k]` (ring order).
    fn add_cell_gradient(
        &self,
        cell: &CellPoints,
        ring: &[u32],
        apical: &mut [V3],
        basal: &mut [V3],
    ) -> f64;
    /// The term's energy.
    fn energy(&self, t: &Tissue) -> f64 {
        let mut pts = CellPoints::new();
        (0..t.n_cells())
            .map(|c| {
                pts.load(t, c);
                self.cell_energy(&pts, &t.cells[c])
            })
            .sum()
    }
    /// Which of the model's surface terms this is, if one: the energy's
    /// gradient works those in lanes ([`crate::lanes`]).
    fn surface(&self) -> Option<Surface> {
        None
    }
    /// Adds the term's gradient to `grad` and returns its energy.
    fn add_gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        cell_pass(t, grad, |pts, ring, a, b| {
            self.add_cell_gradient(pts, ring, a, b)
        })
    }
}

/// The model's surface terms, with their weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Surface {
    Apical(f64),
    Basal(f64),
    Lateral,
}

/// The sum of the model's energy terms.
pub struct Energy {
    pub terms: Vec<Box<dyn EnergyTerm>>,
}

impl Energy {
    /// w = Σ [α a_a + β a_b + ½ a_l], plus the area penalties given.
    pub fn new(alpha: f64, beta: f64, penalties: impl IntoIterator<Item = AreaPenalty>) -> Self {
        let mut terms: Vec<Box<dyn EnergyTerm>> = vec![
            Box::new(ApicalTension { alpha }),
            Box::new(BasalTension { beta }),
            Box::new(LateralTension),
        ];
        for p in penalties {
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

    /// α and β when the first three terms are the model's apical, basal and
    /// lateral tensions, in that order (as [`Energy::new`] makes them).
    fn surface_weights(&self) -> Option<(f64, f64)> {
        let kinds: Vec<Option<Surface>> = self.terms.iter().take(3).map(|e| e.surface()).collect();
        match kinds[..] {
            [
                Some(Surface::Apical(alpha)),
                Some(Surface::Basal(beta)),
                Some(Surface::Lateral),
            ] => Some((alpha, beta)),
            _ => None,
        }
    }

    /// Overwrites `grad` with ∇w and returns w: one pass over the cells for all
    /// terms. The surface terms run in lanes ([`crate::lanes`]) on the path
    /// this process picked, any further term after them cell by cell; the
    /// bits are those of the scalar pass on every path.
    pub fn gradient(&self, t: &Tissue, grad: &mut Gradient) -> f64 {
        self.gradient_with(t, grad, &mut GradientScratch::default())
    }

    /// [`Energy::gradient`] with the blocks' buffers of `scratch`, whose
    /// memory the next call reuses.
    pub fn gradient_with(
        &self,
        t: &Tissue,
        grad: &mut Gradient,
        scratch: &mut GradientScratch,
    ) -> f64 {
        grad.reset(t.n_vertices());
        let path = crate::lanes::Path::current();
        match self.surface_weights() {
            Some(weights) if path != crate::lanes::Path::Scalar => {
                self.gradient_in_lanes(t, grad, weights, path, scratch)
            }
            _ => cell_pass(t, grad, |pts, ring, a, b| {
                self.terms
                    .iter()
                    .map(|e| e.add_cell_gradient(pts, ring, a, b))
                    .sum()
            }),
        }
    }

    fn gradient_in_lanes(
        &self,
        t: &Tissue,
        grad: &mut Gradient,
        (alpha, beta): (f64, f64),
        path: crate::lanes::Path,
        scratch: &mut GradientScratch,
    ) -> f64 {
        let extra = &self.terms[3..];
        let mut energy = 0.0;
        crate::par::blocks_in_order_with(
            t.n_cells(),
            &mut scratch.blocks,
            |cells, block| {
                let entries: usize = cells.clone().map(|c| t.cells[c].len()).sum();
                let BlockGradient {
                    cells: of,
                    energies: e,
                    apical: la,
                    basal: lb,
                } = block;
                of.clone_from(&cells);
                // Zeroed: the kernels add to them.
                e.clear();
                e.resize(cells.len(), 0.0);
                la.clear();
                la.resize(entries, V3::zeros());
                lb.clear();
                lb.resize(entries, V3::zeros());
                crate::lanes::block_pass(
                    path,
                    t,
                    cells.clone(),
                    crate::lanes::BlockOut {
                        surface: Some((alpha, beta, (&mut *e, &mut *la, &mut *lb))),
                        ..Default::default()
                    },
                );
                if !extra.is_empty() {
                    let mut pts = CellPoints::new();
                    let mut start = 0;
                    for (c, e) in cells.clone().zip(e.iter_mut()) {
                        pts.load(t, c);
                        let ring = &t.cells[c];
                        let range = start..start + ring.len();
                        start = range.end;
                        for term in extra {
                            *e += term.add_cell_gradient(
                                &pts,
                                ring,
                                &mut la[range.clone()],
                                &mut lb[range.clone()],
                            );
                        }
                    }
                }
            },
            |_, block| block.add_to(t, grad, &mut energy),
        );
        energy
    }
}

/// The buffers of [`Energy::gradient_with`]: each block's energies and
/// gradients, kept between calls so that a step allocates none for them.
#[derive(Clone, Debug, Default)]
pub struct GradientScratch {
    blocks: Vec<BlockGradient>,
}

/// Σ over cells of `f(points, ring, apical gradient, basal gradient)`, where `f`
/// adds the cell's gradient in ring order to the two (zeroed) slices and returns
/// the cell's energy; the cells' gradients are added to `grad`, and their
/// energies summed, in cell order.
///
/// The cells are worked in blocks (in parallel where [`crate::par::enabled`]),
/// whose gradients are added afterwards, so the sums are the same on any number
/// of threads.
pub(crate) fn cell_pass(
    t: &Tissue,
    grad: &mut Gradient,
    f: impl Fn(&CellPoints, &[u32], &mut [V3], &mut [V3]) -> f64 + Sync,
) -> f64 {
    if !crate::par::enabled() {
        // One cell at a time, without the blocks' buffers (the same sums).
        let mut pts = CellPoints::new();
        let (mut la, mut lb) = (Vec::with_capacity(12), Vec::with_capacity(12));
        let mut energy = 0.0;
        for (c, ring) in t.cells.iter().enumerate() {
            pts.load(t, c);
            la.clear();
            la.resize(ring.len(), V3::zeros());
            lb.clear();
            lb.resize(ring.len(), V3::zeros());
            energy += f(&pts, ring, &mut la, &mut lb);
            add_ring(grad, ring, &la, &lb);
        }
        return energy;
    }
    let mut energy = 0.0;
    crate::par::blocks_in_order(
        t.n_cells(),
        |cells| {
            let mut pts = CellPoints::new();
            let entries: usize = cells.clone().map(|c| t.cells[c].len()).sum();
            let (mut la, mut lb) = (vec![V3::zeros(); entries], vec![V3::zeros(); entries]);
            let mut start = 0;
            let energies: Vec<f64> = cells
                .clone()
                .map(|c| {
                    pts.load(t, c);
                    let range = start..start + t.cells[c].len();
                    start = range.end;
                    f(&pts, &t.cells[c], &mut la[range.clone()], &mut lb[range])
                })
                .collect();
            BlockGradient {
                cells,
                energies,
                apical: la,
                basal: lb,
            }
        },
        |block| block.add_to(t, grad, &mut energy),
    );
    energy
}

/// A block's cells' energies and gradients, in ring order from its first
/// cell's entries.
#[derive(Clone, Debug, Default)]
struct BlockGradient {
    cells: std::ops::Range<usize>,
    energies: Vec<f64>,
    apical: Vec<V3>,
    basal: Vec<V3>,
}

impl BlockGradient {
    /// Adds the cells' gradients to `grad` and their energies to `energy`,
    /// cell by cell in order (one running sum over all blocks, as one pass
    /// over the cells makes it).
    fn add_to(&self, t: &Tissue, grad: &mut Gradient, energy: &mut f64) {
        let mut start = 0;
        for (c, e) in self.cells.clone().zip(&self.energies) {
            let ring = &t.cells[c];
            let range = start..start + ring.len();
            start = range.end;
            *energy += e;
            add_ring(grad, ring, &self.apical[range.clone()], &self.basal[range]);
        }
    }
}

/// Adds a cell's gradient, in ring order, to its vertices' entries.
fn add_ring(grad: &mut Gradient, ring: &[u32], apical: &[V3], basal: &[V3]) {
    for ((&v, a), b) in ring.iter().zip(apical).zip(basal) {
        grad.apical[v as usize] += a;
        grad.basal[v as usize] += b;
    }
}
