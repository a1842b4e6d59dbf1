//! `sweep inspect STATE`: a state summarised as one JSON object, so people and tests
//! can check a state from outside.

use std::collections::BTreeMap;

use epimorph_core::geometry::cell_geometry;
use epimorph_core::observe::delta_z_apical;
use epimorph_core::state::SimState;
use epimorph_core::{PeriodicBox, SimError};
use serde::Serialize;

#[derive(Debug, Serialize)]
pub struct Inspection {
    pub time: f64,
    pub step: u64,
    pub n_cells: usize,
    pub n_vertices: usize,
    pub n_junctions: usize,
    /// How many cells have each number of sides (the polygon distribution).
    pub sides: BTreeMap<usize, usize>,
    /// Energy of each term and the total.
    pub energy: BTreeMap<String, f64>,
    pub min_volume: f64,
    pub max_volume: f64,
    pub mean_height: f64,
    pub delta_z_apical: f64,
    /// Largest vertex force, pressure forces of the volume constraint included.
    pub max_force: f64,
    #[serde(rename = "box")]
    pub bbox: PeriodicBox,
}

impl Inspection {
    pub fn of(state: SimState) -> Result<Self, SimError> {
        let mut sim = state.into_simulation()?;
        let t = &sim.tissue;
        let mut energy: BTreeMap<String, f64> = sim
            .energy()
            .breakdown(t)
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect();
        energy.insert("total".into(), energy.values().sum());
        let geo = cell_geometry(t);
        let volumes = geo.iter().map(|g| g.volume);
        let mut inspection = Inspection {
            time: sim.time(),
            step: sim.tick,
            n_cells: t.n_cells(),
            n_vertices: t.n_vertices(),
            n_junctions: t.junctions.len(),
            sides: t.cells.iter().fold(BTreeMap::new(), |mut m, ring| {
                *m.entry(ring.len()).or_insert(0) += 1;
                m
            }),
            energy,
            min_volume: volumes.clone().fold(f64::INFINITY, f64::min),
            max_volume: volumes.fold(f64::NEG_INFINITY, f64::max),
            mean_height: geo.iter().map(|g| g.height).sum::<f64>() / geo.len() as f64,
            delta_z_apical: delta_z_apical(t),
            max_force: 0.0,
            bbox: t.bbox,
        };
        inspection.max_force = sim.constrained_force().0.max_norm();
        Ok(inspection)
    }
}
