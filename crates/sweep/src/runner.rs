//! One run of a plan, resumable: observables at their cadence, checkpoints at
//! theirs, outputs written atomically, failures recorded rather than raised.
//!
//! The run's folder and its files are [`RunFolder`]'s; `status.json`, written
//! last, marks the run finished.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use epimorph_classify::store::{RunFolder, StoreError};
use epimorph_core::geometry::{cell_geometry, non_simple_faces};
use epimorph_core::observe::{Snapshot, apical_height_field};
use epimorph_core::state::{SimState, StateError, write_atomic};
use epimorph_core::{SimError, Simulation, Tissue, flat_height, honeycomb};
use serde::{Deserialize, Serialize};

pub use epimorph_classify::store::status::{Outcome, Rewind, Status};

use crate::expand::Run;
use epimorph_classify::features::{COLUMNS, Features};
use epimorph_classify::labels::Label;
use epimorph_classify::phase::{PhaseReading, Rates};
use epimorph_classify::report::{ReportError, classify_state};

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    State(#[from] StateError),
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error(transparent)]
    Report(#[from] ReportError),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What [`execute_run`] came to.
#[derive(Clone, Debug, PartialEq)]
pub enum Ended {
    Finished(Box<Status>),
    /// Stopped on request, after writing a checkpoint.
    Interrupted,
}

#[derive(Serialize, Deserialize)]
struct Progress {
    wall_s: f64,
    /// The rewinds so far, for the status at the end.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    rewinds: Vec<Rewind>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.into(),
        source,
    }
}

fn write(path: &Path, text: &str) -> Result<(), RunError> {
    write_atomic(path, text.as_bytes()).map_err(io(path))
}

/// The phase of a run (`Rates::of_run`); a time series at `path` that does
/// not read is corrupt.
fn run_phase(
    path: &Path,
    merged: u64,
    n_cells: usize,
    span: (f64, f64),
    series: Option<&str>,
    d_eff: Option<f64>,
) -> Result<Option<PhaseReading>, RunError> {
    let rates = Rates::of_run(merged, n_cells, span, series, d_eff).map_err(|message| {
        RunError::Corrupt {
            path: path.into(),
            message,
        }
    })?;
    Ok(PhaseReading::of(rates))
}

/// Recomputes the features, label, phase and height map of a done run from
/// its final state and records (after a change of the classification rules);
/// returns whether the run had one to relabel.
pub fn relabel(run: &RunFolder) -> Result<bool, RunError> {
    let Some(mut status) = run.read_status()? else {
        return Ok(false);
    };
    if !status.is_done() {
        return Ok(false);
    }
    let path = run.final_state();
    let sim = SimState::load(&path)?
        .into_simulation()
        .map_err(|e| RunError::Corrupt {
            path: path.clone(),
            message: e.to_string(),
        })?;
    let (features, label) = classify_state(&sim, &run.height_png())?;
    status.features = Some(features);
    status.label = Some(label);
    let series = run.timeseries();
    let text = std::fs::read_to_string(&series).ok();
    status.phase = run_phase(
        &series,
        status.t1_merged,
        sim.tissue.n_cells(),
        (sim.params.t_start, status.t),
        text.as_deref(),
        status.d_eff,
    )?;
    run.write_status(&status)?;
    Ok(true)
}

const HEADER_TAIL: &str = "max_volume_error,min_volume,max_volume,mean_height,lx,ly,t1_merged,t1_resolved,t1_refused,rosettes,non_simple_faces,msd";

/// The names of the terms of `energy`, whose columns the time series has.
fn term_names(energy: &epimorph_core::energy::Energy) -> Vec<String> {
    energy.terms.iter().map(|t| t.name().to_string()).collect()
}

fn header(terms: &[String]) -> String {
    let mut h = String::from("t,delta_z_apical,energy");
    for term in terms {
        write!(h, ",energy_{term}").unwrap();
    }
    write!(h, ",{HEADER_TAIL}").unwrap();
    h
}

/// One time-series line with a column for each of `terms` (the run's at its
/// start: a term a rescue adds later, the basal penalty, counts in the total
/// energy only, so that every line fits the header); also checks the mesh (a
/// failed check fails the run).
fn observe(
    sim: &mut Simulation,
    terms: &[String],
) -> Result<(String, Snapshot, Option<f64>), SimError> {
    sim.check_health()?;
    let s = Snapshot::of(&sim.tissue, sim.energy(), sim.time());
    let msd = sim.msd().map(|(_, m)| m);
    let c = sim.dynamics.t1_counts;
    let mut line = format!("{},{},{}", s.time, s.delta_z_apical, s.energy);
    for term in terms {
        let v = s
            .energy_terms
            .iter()
            .find(|(name, _)| name == term)
            .map_or(0.0, |(_, v)| *v);
        write!(line, ",{v}").unwrap();
    }
    write!(
        line,
        ",{},{},{},{},{},{},{},{},{},{},{},{}",
        s.max_volume_error,
        s.min_volume,
        s.max_volume,
        s.mean_height,
        s.lx,
        s.ly,
        c.merged,
        c.resolved,
        c.refused(),
        sim.tissue.rosettes.len(),
        non_simple_faces(&sim.tissue, sim.params.t1.l0),
        msd.map(|m| m.to_string()).unwrap_or_default()
    )
    .unwrap();
    Ok((line, s, msd))
}

fn timeseries(header: &str, rows: &[String]) -> String {
    let mut out = String::with_capacity(rows.len() * 200);
    out.push_str(header);
    out.push('\n');
    for r in rows {
        out.push_str(r);
        out.push('\n');
    }
    out
}

/// Runs (or resumes, or skips) `run` in `folder`, which the caller has
/// claimed. `stop` requests a checkpoint and an early return; `on_observe` is
/// told the simulated time at each observation.
pub fn execute_run(
    run: &Run,
    folder: &RunFolder,
    stop: &AtomicBool,
    mut on_observe: impl FnMut(f64),
) -> Result<Ended, RunError> {
    if let Some(status) = folder.read_status()? {
        return Ok(Ended::Finished(Box::new(status)));
    }
    let dir = folder.dir();
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    write(
        &folder.params(),
        &serde_json::to_string_pretty(run).expect("a run serialises"),
    )?;
    let started = Instant::now();
    let checkpoint = folder.checkpoint();
    let series = folder.timeseries();
    let morphology = folder.morphology();
    let (mut sim, mut rows, progress) = if checkpoint.exists() {
        let state = SimState::load(&checkpoint).map_err(|e| RunError::Corrupt {
            path: checkpoint.clone(),
            message: format!(
                "{}; remove it and progress.json from that run's folder to run it again from its start",
                epimorph_classify::error_text(&e)
            ),
        })?;
        let time = state.time;
        let sim = state.into_simulation().map_err(|e| RunError::Corrupt {
            path: checkpoint.clone(),
            message: e.to_string(),
        })?;
        let text = std::fs::read_to_string(&series).map_err(io(&series))?;
        let rows = rows_until(&text, time);
        let progress = std::fs::read(folder.progress())
            .ok()
            .and_then(|b| serde_json::from_slice::<Progress>(&b).ok());
        (sim, rows, progress)
    } else {
        let tissue = honeycomb(run.rows, run.cols, run.params.alpha_plus_beta()).map_err(|e| {
            RunError::Corrupt {
                path: dir.into(),
                message: e.to_string(),
            }
        })?;
        match Simulation::new(tissue, run.params.clone(), run.seed) {
            Ok(sim) => (sim, Vec::new(), None),
            Err(e) => {
                let status = failed(&e, 0.0, None, Vec::new());
                folder.write_status(&status)?;
                return Ok(Ended::Finished(Box::new(status)));
            }
        }
    };
    let (wall_before, mut rewinds) = progress.map_or((0.0, Vec::new()), |p| (p.wall_s, p.rewinds));
    // One rewind per halving of the state's tick: the progress file is
    // written before the state, so after a crash between the two it may list
    // a rewind the state has not had.
    let halvings = (run.params.dt / sim.params.dt).log2().round() as usize;
    let rescued = usize::from(sim.params.basal_penalty && !run.params.basal_penalty);
    rewinds.truncate(halvings + rescued);
    // The morphology rows up to the checkpoint's time (none for a fresh run).
    let mut shapes = match std::fs::read_to_string(&morphology) {
        Ok(text) if run.morphology_every.is_some() => rows_until(&text, sim.time()),
        _ => Vec::new(),
    };
    // The columns of the run as planned, whatever a rescue added since.
    let terms = term_names(&run.params.energy());
    let head = header(&terms);
    let wall = |wall_before: f64| wall_before + started.elapsed().as_secs_f64();
    let save_shapes = |shapes: &[String]| match run.morphology_every {
        Some(_) => write(&morphology, &timeseries(&morphology_header(), shapes)),
        None => Ok(()),
    };
    let save_checkpoint = |state: &SimState,
                           rows: &[String],
                           shapes: &[String],
                           wall_s: f64,
                           rewinds: &[Rewind]|
     -> Result<(), RunError> {
        write(&series, &timeseries(&head, rows))?;
        save_shapes(shapes)?;
        let progress = Progress {
            wall_s,
            rewinds: rewinds.to_vec(),
        };
        write(
            &folder.progress(),
            &serde_json::to_string(&progress).unwrap(),
        )?;
        state.save(&checkpoint)?;
        Ok(())
    };

    let t0 = run.params.t_start;
    // Observations fall on t_start + k·cadence; the first is the initial state.
    let index_of = |t: f64| ((t - t0) / run.cadence + 1e-9).floor() as i64;
    let time_of = |k: i64| t0 + k as f64 * run.cadence;
    let mut last_checkpoint = sim.time();
    if rows.is_empty() {
        match observe(&mut sim, &terms) {
            Ok((line, _, _)) => rows.push(line),
            Err(e) => {
                save_shapes(&shapes)?;
                let status = failed(&e, wall(wall_before), Some(&sim), rewinds);
                return finish_failed(folder, &head, &rows, status);
            }
        }
    }
    // With halvings allowed, the state of the last observation, to go back
    // to. A run resumes from an observation too (its checkpoint), so an
    // interrupted run goes back to the same states as an uninterrupted one.
    let mut anchor =
        (run.tick_halvings > 0 || run.rescue_basal_penalty).then(|| SimState::of(&sim));
    let mut next_obs = index_of(sim.time()) + 1;
    let (snapshot, msd) = loop {
        let dt = sim.params.dt;
        let target = time_of(next_obs).min(run.t_end);
        let mut msd_target = run.msd_from.filter(|_| sim.dynamics.msd.is_none());
        let mut failure = None;
        while sim.time() < target - 0.5 * dt {
            if stop.load(Ordering::Relaxed) {
                let state = anchor.take().unwrap_or_else(|| SimState::of(&sim));
                save_checkpoint(&state, &rows, &shapes, wall(wall_before), &rewinds)?;
                return Ok(Ended::Interrupted);
            }
            if let Some(m) = msd_target
                && sim.time() >= m - 0.5 * dt
            {
                sim.start_msd();
                msd_target = None;
            }
            // Controlled steps end on the next observation or the MSD start.
            let until = msd_target.map_or(target, |m| m.min(target));
            if let Err(e) = sim.step_within(sim.step_index_at(until)) {
                failure = Some(e);
                break;
            }
        }
        let observed = match failure {
            Some(e) => Err(e),
            None => {
                if msd_target.is_some_and(|m| sim.time() >= m - 0.5 * dt) {
                    sim.start_msd();
                }
                observe(&mut sim, &terms)
            }
        };
        let (snapshot, msd) = match observed {
            Ok((line, s, m)) => {
                rows.push(line);
                (s, m)
            }
            Err(e) => {
                // Back to the last observation with the tick halved, as often
                // as the plan allows; then once, with the paper's cure of
                // basal spikes (§3, Fig. S4), if it asks for it.
                let halving = match &anchor {
                    Some(state) if rewinds.len() < run.tick_halvings as usize => {
                        halved(state, &checkpoint)?
                    }
                    _ => None,
                };
                let next = match (halving, &anchor) {
                    (Some(halved), _) => Some((halved, false)),
                    (None, Some(state))
                        if run.rescue_basal_penalty && !sim.params.basal_penalty =>
                    {
                        Some((penalised(state, &checkpoint)?, true))
                    }
                    _ => None,
                };
                if let Some((next, basal_penalty)) = next {
                    rewinds.push(Rewind {
                        failed_at: e.time(),
                        reason: e.to_string(),
                        to: next.time(),
                        dt: next.params.dt,
                        basal_penalty,
                    });
                    sim = next;
                    anchor = Some(SimState::of(&sim));
                    continue;
                }
                save_shapes(&shapes)?;
                let status = failed(&e, wall(wall_before), Some(&sim), rewinds);
                return finish_failed(folder, &head, &rows, status);
            }
        };
        on_observe(sim.time());
        if let Some(every) = run.morphology_every {
            let k = (sim.time() - t0) / every;
            if k > 0.5 && (k - k.round()).abs() * every < 0.5 * dt {
                // The time as written in the plan (no float noise, decimals kept).
                let t = (sim.time() * 1e6).round() / 1e6;
                let png = folder.height_png_at(t);
                let (features, label) = classify_state(&sim, &png)?;
                shapes.push(morphology_row(t, &features, &label));
            }
        }
        if anchor.is_some() {
            anchor = Some(SimState::of(&sim));
        }
        if sim.time() >= run.t_end - 0.5 * dt {
            break (snapshot, msd);
        }
        if sim.time() - last_checkpoint >= run.checkpoint_every - 0.5 * dt {
            // The anchor, when kept, is this very state: no second copy.
            let fresh;
            let state = match &anchor {
                Some(state) => state,
                None => {
                    fresh = SimState::of(&sim);
                    &fresh
                }
            };
            save_checkpoint(state, &rows, &shapes, wall(wall_before), &rewinds)?;
            last_checkpoint = sim.time();
        }
        next_obs += 1;
    };
    let series_text = timeseries(&head, &rows);
    write(&series, &series_text)?;
    save_shapes(&shapes)?;
    SimState::of(&sim).save(&folder.final_state())?;
    write(&folder.height_field(), &height_field_csv(&sim.tissue))?;
    write(
        &folder.cells(),
        &cells_csv(&sim.tissue, flat_height(run.params.alpha_plus_beta())),
    )?;
    let msd_time = sim.dynamics.msd.as_ref().map(|m| sim.time() - m.t0);
    let (features, label) = classify_state(&sim, &folder.height_png())?;
    let d_eff = msd
        .zip(msd_time)
        .filter(|(_, t)| *t > 0.0)
        .map(|(m, t)| m / (4.0 * t));
    let phase = run_phase(
        &series,
        sim.dynamics.t1_counts.merged,
        sim.tissue.n_cells(),
        (run.params.t_start, sim.time()),
        Some(&series_text),
        d_eff,
    )?;
    let status = Status {
        outcome: Outcome::Done,
        reason: None,
        failed_at: None,
        wall_s: wall(wall_before),
        steps: sim.steps_taken(),
        t: sim.time(),
        delta_z_apical: Some(snapshot.delta_z_apical),
        energy: Some(snapshot.energy),
        max_volume_error: Some(snapshot.max_volume_error),
        mean_height: Some(snapshot.mean_height),
        t1_merged: sim.dynamics.t1_counts.merged,
        t1_refused: sim.dynamics.t1_counts.refused(),
        t1_reversed: Some(sim.dynamics.t1_counts.reversed),
        msd,
        d_eff,
        features: Some(features),
        label: Some(label),
        phase,
        rewinds,
    };
    folder.write_status(&status)?;
    let _ = std::fs::remove_file(&checkpoint);
    let _ = std::fs::remove_file(folder.progress());
    Ok(Ended::Finished(Box::new(status)))
}

/// The simulation of `state` with its tick halved; `None` if it cannot be
/// halved (the failure then stands).
fn halved(state: &SimState, path: &Path) -> Result<Option<Simulation>, RunError> {
    let mut sim = state
        .clone()
        .into_simulation()
        .map_err(|e| RunError::Corrupt {
            path: path.into(),
            message: e.to_string(),
        })?;
    Ok(sim.halve_tick().is_ok().then_some(sim))
}

/// The simulation of `state` with the basal-area penalty switched on.
fn penalised(state: &SimState, path: &Path) -> Result<Simulation, RunError> {
    let mut state = state.clone();
    state.params.basal_penalty = true;
    state.into_simulation().map_err(|e| RunError::Corrupt {
        path: path.into(),
        message: e.to_string(),
    })
}

fn failed(e: &SimError, wall_s: f64, sim: Option<&Simulation>, rewinds: Vec<Rewind>) -> Status {
    Status {
        outcome: Outcome::Failed,
        reason: Some(e.to_string()),
        failed_at: e.time(),
        wall_s,
        steps: sim.map_or(0, Simulation::steps_taken),
        t: sim.map_or(0.0, |s| s.time()),
        delta_z_apical: None,
        energy: None,
        max_volume_error: None,
        mean_height: None,
        t1_merged: sim.map_or(0, |s| s.dynamics.t1_counts.merged),
        t1_refused: sim.map_or(0, |s| s.dynamics.t1_counts.refused()),
        t1_reversed: sim.map(|s| s.dynamics.t1_counts.reversed),
        msd: None,
        d_eff: None,
        features: None,
        label: None,
        phase: None,
        rewinds,
    }
}

/// Records a failed run: its time series so far (the caller writes its
/// morphology series) and its `failed` status; the last checkpoint (the last
/// good state) stays.
fn finish_failed(
    folder: &RunFolder,
    head: &str,
    rows: &[String],
    status: Status,
) -> Result<Ended, RunError> {
    write(&folder.timeseries(), &timeseries(head, rows))?;
    folder.write_status(&status)?;
    Ok(Ended::Finished(Box::new(status)))
}

/// The data lines of a CSV text whose first column is a time, up to `time`
/// (a resumed run's rows up to its checkpoint).
fn rows_until(text: &str, time: f64) -> Vec<String> {
    text.lines()
        .skip(1)
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|t| t.parse::<f64>().ok())
                .is_some_and(|t| t <= time)
        })
        .map(str::to_string)
        .collect()
}

/// Columns of `morphology.csv`: the time, the features, the label.
fn morphology_header() -> String {
    format!("t,{},label,confidence,rules_version", COLUMNS.join(","))
}

fn morphology_row(t: f64, features: &Features, label: &Label) -> String {
    let mut row = t.to_string();
    for v in features.values() {
        write!(row, ",{v}").unwrap();
    }
    write!(
        row,
        ",{},{},{}",
        label.morphology, label.confidence, label.rules_version
    )
    .unwrap();
    row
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A rescue switches the basal penalty on mid-run: its lines keep the
    /// columns of the run as planned (the penalty counts in the total energy
    /// only), so that the time series stays one table.
    #[test]
    fn a_line_has_the_planned_columns_after_the_penalty_is_switched_on() {
        let planned = epimorph_core::SimParams::new(2.0, 0.4);
        let terms = term_names(&planned.energy());
        let mut params = planned.clone();
        params.basal_penalty = true;
        let mut sim =
            Simulation::new(epimorph_core::honeycomb(4, 4, 2.0).unwrap(), params, 1).unwrap();
        assert!(term_names(sim.energy()).len() > terms.len());
        let (line, snapshot, _) = observe(&mut sim, &terms).unwrap();
        assert_eq!(
            line.split(',').count(),
            header(&terms).split(',').count(),
            "{line}"
        );
        let cells: Vec<f64> = line
            .split(',')
            .map(|v| v.parse().unwrap_or(f64::NAN))
            .collect();
        for (k, term) in terms.iter().enumerate() {
            let (_, v) = snapshot
                .energy_terms
                .iter()
                .find(|(n, _)| n == term)
                .unwrap();
            assert_eq!(cells[3 + k], *v, "{term}");
        }
        let all: f64 = snapshot.energy_terms.iter().map(|(_, v)| v).sum();
        assert!(
            (cells[2] - all).abs() <= 1e-9 * all.abs(),
            "the total has the penalty"
        );
    }
}
