//! One run of a plan, resumable: observables at their cadence, checkpoints at
//! theirs, outputs written atomically, failures recorded rather than raised.
//!
//! The run's folder, its files and their rows are the store's ([`RunFolder`],
//! [`epimorph_classify::store::series`]); `status.json`, written last, marks
//! the run finished.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use epimorph_classify::store::series::{CellRow, HeightPoint, Observation, ShapeRow, TimeSeries};
use epimorph_classify::store::{Record, RunFolder, StoreError, write_text};
use epimorph_core::geometry::cell_geometry;
use epimorph_core::observe::apical_height_field;
use epimorph_core::state::{SimState, StateError};
use epimorph_core::{Layer, SimError, Simulation, Tissue, flat_height, honeycomb};
use serde::{Deserialize, Serialize};

pub use epimorph_classify::store::status::{Outcome, Rewind, Status};

use crate::expand::Run;
use epimorph_classify::phase::{PhaseReading, Rates};
use epimorph_classify::report::{ReportError, classify_state};
use epimorph_core::files::FileError;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Io(#[from] FileError),
    #[error(transparent)]
    State(#[from] StateError),
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    /// A checkpoint that does not load (the error names its file).
    #[error(
        "{}; remove it and progress.json from that run's folder to run it again from its start",
        epimorph_classify::error_text(.0)
    )]
    Checkpoint(StateError),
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
    |source| FileError::at(path)(source).into()
}

fn corrupt(path: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Corrupt {
        path: path.into(),
        message: e.to_string(),
    }
}

/// The phase of a run of `n_cells` cells from `t0` to its end.
fn run_phase(
    status: &Status,
    n_cells: usize,
    t0: f64,
    series: Option<&TimeSeries>,
) -> Option<PhaseReading> {
    let samples = series.map(TimeSeries::t1_samples);
    PhaseReading::of(Rates::of_run(
        status.t1_merged,
        n_cells,
        (t0, status.t),
        samples.as_deref(),
        status.d_eff,
    ))
}

/// Recomputes the features, label, phase and height map of a done run from
/// its final state and records (after a change of the classification rules);
/// returns whether the run had one to relabel (a run whose folder keeps no
/// final state has none).
pub fn relabel(run: &RunFolder) -> Result<bool, RunError> {
    let Some(mut status) = run.read_status()? else {
        return Ok(false);
    };
    let path = run.final_state();
    if !status.is_done() || !path.is_file() {
        return Ok(false);
    }
    let sim = SimState::load(&path)?
        .into_simulation()
        .map_err(|e| corrupt(&path, e))?;
    let (scene, surfaces, label) = classify_state(&sim, &run.height_png())?;
    run.write_scene(&scene)?;
    status.features = Some(surfaces.apical);
    status.basal_features = Some(surfaces.basal);
    status.label = Some(label);
    let series = run.read_timeseries()?;
    status.phase = run_phase(
        &status,
        sim.tissue.n_cells(),
        sim.params.t_start,
        series.as_ref(),
    );
    run.write_status(&status)?;
    Ok(true)
}

/// The names of the terms of `energy`, whose columns the time series has.
fn term_names(energy: &epimorph_core::energy::Energy) -> Vec<String> {
    energy.terms.iter().map(|t| t.name().to_string()).collect()
}

/// One observation with a value for each of `terms` (the run's at its start:
/// a term a rescue adds later, the basal penalty, counts in the total energy
/// only, so that every row fits the header); also checks the mesh (a failed
/// check fails the run).
fn observe(sim: &mut Simulation, terms: &[String]) -> Result<Observation, SimError> {
    sim.check_health()?;
    let c = sim.dynamics.t1_counts;
    Ok(Observation {
        t1_merged: c.merged,
        t1_resolved: c.resolved,
        t1_refused: c.refused(),
        msd: sim.msd().map(|(_, m)| m),
        ..Observation::of(
            &sim.tissue,
            sim.energy(),
            sim.time(),
            terms,
            sim.params.t1.l0,
        )
    })
}

/// Runs (or resumes, or skips) `run` in `folder`, which the caller has
/// claimed. `stop` requests a checkpoint and an early return; `on_observe` is
/// told the simulated time at each observation.
pub fn execute_run(
    run: &Run,
    folder: &RunFolder,
    stop: &AtomicBool,
    on_observe: impl FnMut(f64),
) -> Result<Ended, RunError> {
    if let Record::Finished(status) = folder.record(false)? {
        return Ok(Ended::Finished(Box::new(status)));
    }
    let mut going = match Going::start(run, folder)? {
        Ok(going) => going,
        Err(status) => {
            folder.write_status(&status)?;
            return Ok(Ended::Finished(Box::new(status)));
        }
    };
    match going.advance(stop, on_observe)? {
        Advanced::Interrupted => Ok(Ended::Interrupted),
        Advanced::Failed(e) => going.finish_failed(&e),
        Advanced::Done => going.finish(),
    }
}

/// Something done every `period` of the run's clock (observations,
/// checkpoints, morphology snapshots): due at `from + k·period`, k from 1,
/// at the first tick within half a tick of it or after.
#[derive(Clone, Copy, Debug)]
struct Periodic {
    from: f64,
    period: f64,
    k: i64,
}

impl Periodic {
    /// On the grid `from + k·period`, first due after `now` (a resumed run
    /// keeps the times of an uninterrupted one).
    fn on_grid(from: f64, period: f64, now: f64) -> Self {
        let k = ((now - from) / period + 1e-9).floor() as i64 + 1;
        Self { from, period, k }
    }

    /// Every `period` from `now` on.
    fn from_now(now: f64, period: f64) -> Self {
        Self {
            from: now,
            period,
            k: 1,
        }
    }

    /// The time it is next due.
    fn next(&self) -> f64 {
        self.from + self.k as f64 * self.period
    }

    /// Whether it is due at `now`, on ticks `dt` long.
    fn due(&self, now: f64, dt: f64) -> bool {
        now - self.from >= self.k as f64 * self.period - 0.5 * dt
    }

    /// On to its next time.
    fn advance(&mut self) {
        self.k += 1;
    }
}

/// How a run's stretch of steps came to an end.
enum Advanced {
    Done,
    Failed(SimError),
    Interrupted,
}

/// A run under way: its simulation and what it has recorded so far.
struct Going<'a> {
    run: &'a Run,
    folder: &'a RunFolder,
    sim: Simulation,
    series: TimeSeries,
    shapes: Vec<ShapeRow>,
    rewinds: Vec<Rewind>,
    /// When the next morphology snapshot is due (`morphology_every`).
    shapes_due: Option<Periodic>,
    /// With rewinds allowed, the state of the last observation, to go back
    /// to. A run resumes from an observation too (its checkpoint), so an
    /// interrupted run goes back to the same states as an uninterrupted one.
    anchor: Option<SimState>,
    /// Wall time before this process took the run up.
    wall_before: f64,
    started: Instant,
}

impl<'a> Going<'a> {
    /// The run from its checkpoint, else from its start; `Err` holds the
    /// status of a run that cannot start.
    fn start(run: &'a Run, folder: &'a RunFolder) -> Result<Result<Self, Status>, RunError> {
        let started = Instant::now();
        let dir = folder.dir();
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        write_text(
            &folder.params(),
            &serde_json::to_string_pretty(run).expect("a run serialises"),
        )?;
        // The columns of the run as planned, whatever a rescue added since.
        let terms = term_names(&run.params.energy());
        let checkpoint = folder.checkpoint();
        let (sim, series, shapes, progress) = if checkpoint.exists() {
            let sim = resumed(&checkpoint)?;
            let mut series = folder
                .read_timeseries()?
                .unwrap_or_else(|| TimeSeries::new(terms));
            series.truncate_after(sim.time());
            let mut shapes = match run.morphology_every {
                Some(_) => folder.read_shapes()?.unwrap_or_default(),
                None => Vec::new(),
            };
            shapes.retain(|r| r.t <= sim.time());
            let progress = std::fs::read(folder.progress())
                .ok()
                .and_then(|b| serde_json::from_slice::<Progress>(&b).ok());
            (sim, series, shapes, progress)
        } else {
            let tissue = honeycomb(run.rows, run.cols, run.params.alpha_plus_beta())
                .map_err(|e| corrupt(dir, e))?;
            match Simulation::new(tissue, run.params.clone(), run.seed) {
                Ok(sim) => (sim, TimeSeries::new(terms), Vec::new(), None),
                Err(e) => return Ok(Err(failed(&e, 0.0, None, Vec::new()))),
            }
        };
        let (wall_before, mut rewinds) =
            progress.map_or((0.0, Vec::new()), |p| (p.wall_s, p.rewinds));
        // One rewind per halving of the state's tick: the progress file is
        // written before the state, so after a crash between the two it may
        // list a rewind the state has not had.
        let halvings = (run.params.dt / sim.params.dt).log2().round() as usize;
        let face = run.params.spiking_face();
        let rescued = usize::from(sim.params.penalises(face) && !run.params.penalises(face));
        rewinds.truncate(halvings + rescued);
        let anchor =
            (run.tick_halvings > 0 || run.rescue_basal_penalty).then(|| SimState::of(&sim));
        let shapes_due = run
            .morphology_every
            .map(|every| Periodic::on_grid(run.params.t_start, every, sim.time()));
        Ok(Ok(Self {
            run,
            folder,
            sim,
            series,
            shapes,
            rewinds,
            shapes_due,
            anchor,
            wall_before,
            started,
        }))
    }

    fn wall(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Steps to the end of the run, observing at the cadence (the first
    /// observation is the initial state), going back on a failure as the
    /// plan allows and writing checkpoints at theirs.
    fn advance(
        &mut self,
        stop: &AtomicBool,
        mut on_observe: impl FnMut(f64),
    ) -> Result<Advanced, RunError> {
        let run = self.run;
        if self.series.rows.is_empty() {
            match observe(&mut self.sim, &self.series.terms) {
                Ok(o) => self.series.rows.push(o),
                Err(e) => return Ok(Advanced::Failed(e)),
            }
        }
        let mut checkpoints = Periodic::from_now(self.sim.time(), run.checkpoint_every);
        let mut observations = Periodic::on_grid(run.params.t_start, run.cadence, self.sim.time());
        loop {
            let target = observations.next().min(run.t_end);
            let observed = match self.step_to(target, stop) {
                Ok(true) => observe(&mut self.sim, &self.series.terms),
                Ok(false) => {
                    let state = self
                        .anchor
                        .take()
                        .unwrap_or_else(|| SimState::of(&self.sim));
                    self.save_checkpoint(&state)?;
                    return Ok(Advanced::Interrupted);
                }
                Err(e) => Err(e),
            };
            match observed {
                Ok(o) => self.series.rows.push(o),
                Err(e) => match self.rewind(&e)? {
                    true => continue,
                    false => return Ok(Advanced::Failed(e)),
                },
            }
            on_observe(self.sim.time());
            self.observe_shape()?;
            if self.anchor.is_some() {
                self.anchor = Some(SimState::of(&self.sim));
            }
            let dt = self.sim.params.dt;
            if self.sim.time() >= run.t_end - 0.5 * dt {
                return Ok(Advanced::Done);
            }
            if checkpoints.due(self.sim.time(), dt) {
                // The anchor, when kept, is this very state: no second copy.
                match &self.anchor {
                    Some(state) => self.save_checkpoint(state)?,
                    None => self.save_checkpoint(&SimState::of(&self.sim))?,
                }
                checkpoints = Periodic::from_now(self.sim.time(), run.checkpoint_every);
            }
            observations.advance();
        }
    }

    /// Controlled steps to `target` (ending on it, and on the plan's MSD
    /// start on the way); `Ok(false)` where `stop` asked to stop first.
    fn step_to(&mut self, target: f64, stop: &AtomicBool) -> Result<bool, SimError> {
        let sim = &mut self.sim;
        let dt = sim.params.dt;
        let mut msd_from = self.run.msd_from.filter(|_| sim.dynamics.msd.is_none());
        while sim.time() < target - 0.5 * dt {
            if stop.load(Ordering::Relaxed) {
                return Ok(false);
            }
            if let Some(m) = msd_from
                && sim.time() >= m - 0.5 * dt
            {
                sim.start_msd();
                msd_from = None;
            }
            let until = msd_from.map_or(target, |m| m.min(target));
            sim.step_within(sim.tick_at(until))?;
        }
        if msd_from.is_some_and(|m| sim.time() >= m - 0.5 * dt) {
            sim.start_msd();
        }
        Ok(true)
    }

    /// Back to the last observation with the tick halved, as often as the
    /// plan allows; then once, with the paper's cure of basal spikes (§3,
    /// Fig. S4), or its mirror image on the apical face where β < α, if it
    /// asks for it. `false`: the failure `e` stands.
    fn rewind(&mut self, e: &SimError) -> Result<bool, RunError> {
        let Some(state) = &self.anchor else {
            return Ok(false);
        };
        let path = self.folder.checkpoint();
        let halved = match self.rewinds.len() < self.run.tick_halvings as usize {
            true => halved(state, &path)?,
            false => None,
        };
        let face = self.sim.params.spiking_face();
        let next = match halved {
            Some(sim) => (sim, None),
            None if self.run.rescue_basal_penalty && !self.sim.params.penalises(face) => {
                (penalised(state, face, &path)?, Some(face))
            }
            None => return Ok(false),
        };
        let (sim, penalty) = next;
        self.rewinds.push(Rewind {
            failed_at: e.time(),
            reason: e.to_string(),
            to: sim.time(),
            dt: sim.params.dt,
            basal_penalty: penalty == Some(Layer::Basal),
            apical_penalty: penalty == Some(Layer::Apical),
        });
        self.anchor = Some(SimState::of(&sim));
        self.sim = sim;
        Ok(true)
    }

    /// The state's features and label where the plan's `morphology_every`
    /// falls on this observation.
    fn observe_shape(&mut self) -> Result<(), RunError> {
        let (time, dt) = (self.sim.time(), self.sim.params.dt);
        if let Some(due) = &mut self.shapes_due
            && due.due(time, dt)
        {
            due.advance();
            // The time as written in the plan (no float noise, decimals kept).
            let t = (time * 1e6).round() / 1e6;
            let (_, surfaces, label) = classify_state(&self.sim, &self.folder.height_png_at(t))?;
            self.shapes.push(ShapeRow {
                t,
                features: surfaces.apical,
                basal: Some(surfaces.basal),
                label,
            });
            // The state too: the frames of `classify movie` and ParaView's series.
            SimState::of(&self.sim).save(&self.folder.state_at(t))?;
        }
        Ok(())
    }

    /// The time series and morphology series so far.
    fn save_series(&self) -> Result<(), RunError> {
        self.folder.write_timeseries(&self.series)?;
        if self.run.morphology_every.is_some() {
            self.folder.write_shapes(&self.shapes)?;
        }
        Ok(())
    }

    /// The series, the progress and `state` as the run's checkpoint (the
    /// state last: a checkpoint is never ahead of its records).
    fn save_checkpoint(&self, state: &SimState) -> Result<(), RunError> {
        self.save_series()?;
        let progress = Progress {
            wall_s: self.wall(),
            rewinds: self.rewinds.clone(),
        };
        write_text(
            &self.folder.progress(),
            &serde_json::to_string(&progress).unwrap(),
        )?;
        state.save(&self.folder.checkpoint())?;
        Ok(())
    }

    /// Records a failed run: its series so far and its `failed` status; the
    /// last checkpoint (the last good state) stays.
    fn finish_failed(self, e: &SimError) -> Result<Ended, RunError> {
        self.save_series()?;
        let status = failed(e, self.wall(), Some(&self.sim), self.rewinds.clone());
        self.folder.write_status(&status)?;
        Ok(Ended::Finished(Box::new(status)))
    }

    /// Records a finished run: its series, final state, height map, cells,
    /// features, label and phase, and last its `done` status.
    fn finish(self) -> Result<Ended, RunError> {
        let (sim, folder, run) = (&self.sim, self.folder, self.run);
        self.save_series()?;
        SimState::of(sim).save(&folder.final_state())?;
        folder.write_height_field(&height_field(&sim.tissue))?;
        folder.write_cells(&cells(
            &sim.tissue,
            flat_height(run.params.alpha_plus_beta()),
        ))?;
        let (scene, surfaces, label) = classify_state(sim, &folder.height_png())?;
        folder.write_scene(&scene)?;
        let last = self
            .series
            .rows
            .last()
            .expect("a finished run has observations");
        let msd_time = sim.dynamics.msd.as_ref().map(|m| sim.time() - m.t0);
        let d_eff = last
            .msd
            .zip(msd_time)
            .filter(|(_, t)| *t > 0.0)
            .map(|(m, t)| m / (4.0 * t));
        let mut status = Status {
            outcome: Outcome::Done,
            reason: None,
            failed_at: None,
            wall_s: self.wall(),
            steps: sim.steps_taken(),
            t: sim.time(),
            delta_z_apical: Some(last.delta_z_apical),
            energy: Some(last.energy),
            max_volume_error: Some(last.max_volume_error),
            mean_height: Some(last.mean_height),
            t1_merged: sim.dynamics.t1_counts.merged,
            t1_refused: sim.dynamics.t1_counts.refused(),
            t1_reversed: Some(sim.dynamics.t1_counts.reversed),
            msd: last.msd,
            d_eff,
            features: Some(surfaces.apical),
            basal_features: Some(surfaces.basal),
            label: Some(label),
            phase: None,
            rewinds: self.rewinds.clone(),
        };
        status.phase = run_phase(
            &status,
            sim.tissue.n_cells(),
            run.params.t_start,
            Some(&self.series),
        );
        folder.write_status(&status)?;
        let _ = std::fs::remove_file(folder.checkpoint());
        let _ = std::fs::remove_file(folder.progress());
        Ok(Ended::Finished(Box::new(status)))
    }
}

/// The simulation of a checkpoint; one that does not load says how to start
/// the run afresh.
fn resumed(checkpoint: &Path) -> Result<Simulation, RunError> {
    let state = SimState::load(checkpoint).map_err(RunError::Checkpoint)?;
    state.into_simulation().map_err(|e| corrupt(checkpoint, e))
}

/// The simulation of `state` with its tick halved; `None` if it cannot be
/// halved (the failure then stands).
fn halved(state: &SimState, path: &Path) -> Result<Option<Simulation>, RunError> {
    let mut sim = state
        .clone()
        .into_simulation()
        .map_err(|e| corrupt(path, e))?;
    Ok(sim.halve_tick().is_ok().then_some(sim))
}

/// The simulation of `state` with the area penalty of `face` switched on.
fn penalised(state: &SimState, face: Layer, path: &Path) -> Result<Simulation, RunError> {
    let mut state = state.clone();
    state.params.penalise(face);
    state.into_simulation().map_err(|e| corrupt(path, e))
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
        basal_features: None,
        label: None,
        phase: None,
        rewinds,
    }
}

/// The apical height field: each cell's apical centroid.
fn height_field(t: &Tissue) -> Vec<HeightPoint> {
    apical_height_field(t)
        .iter()
        .enumerate()
        .map(|(cell, p)| HeightPoint {
            cell,
            x: p.x,
            y: p.y,
            z: p.z,
        })
        .collect()
}

/// The cells of `t`, their thickness modulation against the flat height `h0`.
fn cells(t: &Tissue, h0: f64) -> Vec<CellRow> {
    cell_geometry(t)
        .iter()
        .zip(t.neighbour_counts())
        .enumerate()
        .map(|(cell, (g, neighbours))| CellRow {
            cell,
            x: g.apical_centroid.x,
            y: g.apical_centroid.y,
            z: g.apical_centroid.z,
            height: g.height,
            thickness_modulation: (g.height - h0) / h0,
            neighbours,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rescue switches the basal penalty on mid-run: its observations keep
    /// the terms of the run as planned (the penalty counts in the total
    /// energy only), so that the time series stays one table.
    #[test]
    fn an_observation_has_the_planned_terms_after_the_penalty_is_switched_on() {
        let planned = epimorph_core::SimParams::new(2.0, 0.4);
        let terms = term_names(&planned.energy());
        let mut params = planned.clone();
        params.basal_penalty = true;
        let mut sim =
            Simulation::new(epimorph_core::honeycomb(4, 4, 2.0).unwrap(), params, 1).unwrap();
        assert!(term_names(sim.energy()).len() > terms.len());
        let o = observe(&mut sim, &terms).unwrap();
        assert_eq!(o.energy_terms.len(), terms.len());
        let breakdown = sim.energy().breakdown(&sim.tissue);
        for (k, term) in terms.iter().enumerate() {
            let (_, v) = breakdown.iter().find(|(n, _)| n == term).unwrap();
            assert_eq!(o.energy_terms[k], *v, "{term}");
        }
        let all: f64 = breakdown.iter().map(|(_, v)| v).sum();
        assert!(
            (o.energy - all).abs() <= 1e-9 * all.abs(),
            "the total has the penalty"
        );
        let mut series = TimeSeries::new(terms.clone());
        series.rows.push(o);
        let text = String::from_utf8(series.to_csv()).unwrap();
        let widths: Vec<usize> = text.lines().map(|l| l.split(',').count()).collect();
        assert_eq!(widths[0], widths[1], "{text}");
    }

    /// A checkpoint that does not load fails the run's sweep with its path,
    /// said once, and how to start the run afresh.
    #[test]
    fn a_corrupt_checkpoint_is_named_once_with_the_cure() {
        let text = "version = 1\nname = \"c\"\nseed = 1\n[scene]\nrows = 4\ncols = 4\nalpha_plus_beta = 2.0\ndt = 0.01\nt_end = 0.1\ncadence = 0.05\nstrain = { mode = \"none\" }\n";
        let plan = crate::plan::Plan::parse(text, Path::new("plan.toml")).unwrap();
        let run = crate::expand::expand(&plan).unwrap().remove(0);
        let dir = std::env::temp_dir().join(format!("epimorph-checkpoint-{}", std::process::id()));
        let folder = RunFolder::at(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(folder.checkpoint(), "{\"time\": 1").unwrap();
        let e = execute_run(&run, &folder, &AtomicBool::new(false), |_| {}).unwrap_err();
        let said = epimorph_classify::error_text(&e);
        let path = folder.checkpoint().display().to_string();
        assert_eq!(said.matches(&path).count(), 1, "{said}");
        assert!(said.contains("remove it and progress.json"), "{said}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
