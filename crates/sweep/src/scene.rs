//! One run of the model with its outputs: time series, final state, height field
//! and per-cell table, each written atomically.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use epimorph_core::geometry::cell_geometry;
use epimorph_core::observe::{Snapshot, apical_height_field};
use epimorph_core::state::{SimState, StateError, write_atomic};
use epimorph_core::{SimError, SimParams, Simulation, Tissue, flat_height};

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error(transparent)]
    State(#[from] StateError),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// What to run and how often to look.
#[derive(Clone, Debug)]
pub struct Scene {
    pub tissue: Tissue,
    pub params: SimParams,
    pub seed: u64,
    pub t_end: f64,
    /// Observables are recorded every `cadence` time units.
    pub cadence: f64,
}

/// The final observables of a finished scene.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub final_snapshot: Snapshot,
    pub steps: u64,
}

fn write(path: &Path, text: &str) -> Result<(), SceneError> {
    write_atomic(path, text.as_bytes()).map_err(|source| SceneError::Io {
        path: path.into(),
        source,
    })
}

/// Runs `scene` and writes `params.json`, `timeseries.csv`, `final.state.json`,
/// `height_field.csv` and `cells.csv` into `dir`.
pub fn run_scene(
    scene: &Scene,
    dir: &Path,
    mut progress: impl FnMut(&Snapshot),
) -> Result<Outcome, SceneError> {
    std::fs::create_dir_all(dir).map_err(|source| SceneError::Io {
        path: dir.into(),
        source,
    })?;
    let params_json = serde_json::to_string_pretty(&scene.params).expect("parameters serialise");
    write(&dir.join("params.json"), &params_json)?;

    let mut sim = Simulation::new(scene.tissue.clone(), scene.params.clone(), scene.seed)?;
    let mut rows: Vec<Snapshot> = Vec::new();
    let record = |sim: &Simulation, rows: &mut Vec<Snapshot>| -> Result<Snapshot, SimError> {
        sim.check_health()?;
        let s = Snapshot::of(&sim.tissue, sim.energy(), sim.time());
        rows.push(s.clone());
        Ok(s)
    };
    progress(&record(&sim, &mut rows)?);
    let mut next = sim.time() + scene.cadence;
    let result = loop {
        if sim.time() >= scene.t_end - 0.5 * sim.params.dt {
            break Ok(());
        }
        if let Err(e) = sim.run_until(next.min(scene.t_end)) {
            break Err(e);
        }
        match record(&sim, &mut rows) {
            Ok(s) => progress(&s),
            Err(e) => break Err(e),
        }
        next += scene.cadence;
    };
    write(&dir.join("timeseries.csv"), &timeseries_csv(&rows))?;
    result?;

    SimState::of(&sim).save(&dir.join("final.state.json"))?;
    write(
        &dir.join("height_field.csv"),
        &height_field_csv(&sim.tissue),
    )?;
    write(
        &dir.join("cells.csv"),
        &cells_csv(&sim.tissue, flat_height(sim.params.alpha_plus_beta())),
    )?;
    Ok(Outcome {
        final_snapshot: rows.last().cloned().expect("at least the initial row"),
        steps: sim.step,
    })
}

fn timeseries_csv(rows: &[Snapshot]) -> String {
    let mut out = String::from("t,delta_z_apical,energy");
    if let Some(first) = rows.first() {
        for (name, _) in &first.energy_terms {
            write!(out, ",energy_{name}").unwrap();
        }
    }
    out.push_str(",max_volume_error,min_volume,max_volume,mean_height,lx,ly\n");
    for r in rows {
        write!(out, "{},{},{}", r.time, r.delta_z_apical, r.energy).unwrap();
        for (_, v) in &r.energy_terms {
            write!(out, ",{v}").unwrap();
        }
        writeln!(
            out,
            ",{},{},{},{},{},{}",
            r.max_volume_error, r.min_volume, r.max_volume, r.mean_height, r.lx, r.ly
        )
        .unwrap();
    }
    out
}

fn height_field_csv(t: &Tissue) -> String {
    let mut out = String::from("cell,x,y,z\n");
    for (c, p) in apical_height_field(t).iter().enumerate() {
        writeln!(out, "{c},{},{},{}", p.x, p.y, p.z).unwrap();
    }
    out
}

fn cells_csv(t: &Tissue, h0: f64) -> String {
    let mut out = String::from("cell,x,y,z,height,thickness_modulation,neighbours\n");
    for (c, (g, n)) in cell_geometry(t)
        .iter()
        .zip(t.neighbour_counts())
        .enumerate()
    {
        let p = g.apical_centroid;
        writeln!(
            out,
            "{c},{},{},{},{},{},{n}",
            p.x,
            p.y,
            p.z,
            g.height,
            (g.height - h0) / h0
        )
        .unwrap();
    }
    out
}
