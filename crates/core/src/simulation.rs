//! Overdamped dynamics ṙ = −∇w (+ active forces) in the strained periodic box, with
//! the cell volumes held fixed by projection after every explicit step.

use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use rand_pcg::Pcg64;

use crate::active::{OrnsteinUhlenbeck, add_line_gradient};
use crate::constraint::{ConstraintError, ProjectionStats, Projector};
use crate::energy::{Energy, Gradient, GradientScratch};
use crate::observe::MsdTracker;
pub use crate::params::{Integrator, NoiseMode, ParamError, SimParams};
use crate::rng::{Purpose, stream};
use crate::stepcontrol;
pub use crate::timings::StageTimings;
use crate::timings::lap;
use crate::topology::T1Counts;
use crate::{PeriodicBox, Tissue, V3};

/// Why a run stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("invalid parameters: {0}")]
    Params(String),
    #[error("invalid parameter {0}")]
    Param(#[from] ParamError),
    #[error("t = {time}: {source}")]
    Constraint {
        time: f64,
        #[source]
        source: ConstraintError,
    },
    #[error("t = {time}: non-finite position at vertex {vertex}")]
    NonFinite { time: f64, vertex: usize },
    #[error(
        "t = {time}: cell {cell} is inverted ({} face turned into the cell: normal at cos {cosine:.2} to its axis; apical area {apical_area:.3}, basal {basal_area:.3})", face.name()
    )]
    InvertedCell {
        time: f64,
        cell: usize,
        /// The cosine between its larger face's normal and its axis, and the face.
        cosine: f64,
        face: crate::Layer,
        apical_area: f64,
        basal_area: f64,
    },
    #[error(
        "t = {time}: cell {cell} spans {span:.2} of the box, which the minimum image cannot unwrap (a blow-up, or a patch too small for this deformation)"
    )]
    CellTooWide { time: f64, cell: usize, span: f64 },
    #[error("t = {time}: invalid mesh: {source}")]
    Mesh {
        time: f64,
        #[source]
        source: crate::tissue::MeshError,
    },
}

impl SimError {
    /// Simulated time of the failure, if the failure happened during a run.
    pub fn time(&self) -> Option<f64> {
        match *self {
            SimError::Params(_) | SimError::Param(_) => None,
            SimError::Constraint { time, .. }
            | SimError::NonFinite { time, .. }
            | SimError::InvertedCell { time, .. }
            | SimError::CellTooWide { time, .. }
            | SimError::Mesh { time, .. } => Some(time),
        }
    }
}

/// Scratch memory of a Heun step.
struct HeunScratch {
    force: Gradient,
    apical: Vec<V3>,
    basal: Vec<V3>,
    lambda: Vec<f64>,
}

/// A running simulation: the tissue plus the clock and the scratch memory.
pub struct Simulation {
    pub tissue: Tissue,
    pub params: SimParams,
    /// The box at t = 0, from which the strain protocol is measured.
    pub box0: PeriodicBox,
    /// Ticks (time steps of `params.dt`) since t_start: the clock. Under step
    /// control a step spans several ticks ([`Simulation::steps_taken`]).
    pub tick: u64,
    pub seed: u64,
    pub dynamics: Dynamics,
    energy: Energy,
    projector: Projector,
    /// ṙ of the current step: the force made tangent to the fixed volumes
    /// (the flow is overdamped, so force and velocity are one).
    velocity: Gradient,
    /// The energy gradient's block buffers, reused from step to step.
    gradient_scratch: GradientScratch,
    /// Heun's scratch: the force at the start of the step, the start positions
    /// and the predictor's Lagrange multipliers.
    heun: Option<HeunScratch>,
    /// The vertices T1s moved in this step: they get [`T1_MOBILITY`] in the
    /// projection after the T1s.
    touched: Vec<u32>,
    /// Scratch of the T1 test: every junction's length.
    lengths: Vec<f64>,
    /// Wall time per stage of [`Simulation::step`], when enabled (benchmarks).
    pub timings: Option<StageTimings>,
}

/// The state of a run beyond its tissue and clock: what a resumed run needs to
/// continue bit-identically.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dynamics {
    /// Junction tensions γ_k (0 in collapsed slots).
    pub tensions: Vec<f64>,
    /// Junction lengths at the previous step, for the "shrinking" test of T1s.
    pub previous_lengths: Vec<f64>,
    /// The Ornstein–Uhlenbeck noise stream.
    pub tension_rng: Pcg64,
    /// The stream of tensions of junctions created by T1s.
    pub t1_rng: Pcg64,
    pub t1_counts: T1Counts,
    /// Mean-square displacement tracking, once started.
    pub msd: Option<MsdTracker>,
    /// Lagrange multipliers of the volume constraint at the last step (the cell
    /// pressures); they warm-start the next step's solve.
    pub pressures: Vec<f64>,
    /// The first volume correction of the last step (per cell), the next one's
    /// starting guess. Absent in states written before it existed.
    #[serde(default)]
    pub correction: Vec<f64>,
    /// The rate (error after over before) of the last step's first volume
    /// correction, which forecasts the next one's. Absent in older states and
    /// before the first correction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub correction_rate: Option<f64>,
    /// Per junction: created by a T1 and not longer than l0 since (a merge of
    /// it counts as [`T1Counts::reversed`]). Empty in older states: none.
    #[serde(default)]
    pub since_t1: Vec<bool>,
    /// Ticks of dt that controlled steps longer than dt spared: the steps taken
    /// are `step − ticks_saved`. Zero (and absent) without step control.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ticks_saved: u64,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// Mobility, in the projection after T1s, of the vertices the T1s just placed: a
/// fresh junction is 0.001 long, and restoring the volumes of the cells around a
/// T1 moves the other vertices of those cells by up to ~0.01; at this mobility
/// the fresh vertices move a thousandth of that and the fresh junction keeps
/// its shape.
const T1_MOBILITY: f64 = 1e-3;

/// Relative CG residual of the force projection in a step.
const STEP_FORCE_TOLERANCE: f64 = 1e-8;

impl Simulation {
    /// Starts a run: displaces every vertex by the initial noise drawn from the
    /// run's own stream, restores the volumes, and draws the junction tensions from
    /// their stationary distribution N(0, σ²).
    pub fn new(tissue: Tissue, params: SimParams, seed: u64) -> Result<Self, SimError> {
        let box0 = tissue.bbox;
        let mut tension_rng = stream(seed, Purpose::Tension);
        let tensions = if params.sigma > 0.0 {
            (0..tissue.junctions.len())
                .map(|_| {
                    let x: f64 = StandardNormal.sample(&mut tension_rng);
                    params.sigma * x
                })
                .collect()
        } else {
            vec![0.0; tissue.junctions.len()]
        };
        let dynamics = Dynamics {
            tensions,
            previous_lengths: Vec::new(),
            tension_rng,
            t1_rng: stream(seed, Purpose::T1),
            t1_counts: T1Counts::default(),
            msd: None,
            pressures: Vec::new(),
            correction: Vec::new(),
            correction_rate: None,
            since_t1: Vec::new(),
            ticks_saved: 0,
        };
        let mut sim = Self::from_parts(tissue, params, seed, 0, box0, dynamics)?;
        sim.apply_initial_noise();
        sim.project()?;
        sim.dynamics.previous_lengths = t1::all_lengths(&sim.tissue);
        Ok(sim)
    }

    /// Continues a run from its parts (e.g. a loaded state), with no initial noise.
    pub fn from_parts(
        tissue: Tissue,
        params: SimParams,
        seed: u64,
        tick: u64,
        box0: PeriodicBox,
        dynamics: Dynamics,
    ) -> Result<Self, SimError> {
        params.validate()?;
        let nv = tissue.n_vertices();
        let nj = tissue.junctions.len();
        if dynamics.tensions.len() != nj
            || !(dynamics.previous_lengths.is_empty() || dynamics.previous_lengths.len() == nj)
        {
            return Err(SimError::Params(format!(
                "{} tensions and {} previous lengths for {nj} junctions",
                dynamics.tensions.len(),
                dynamics.previous_lengths.len()
            )));
        }
        let mut dynamics = dynamics;
        if dynamics.previous_lengths.is_empty() {
            dynamics.previous_lengths = t1::all_lengths(&tissue);
        }
        if dynamics.since_t1.len() != nj {
            dynamics.since_t1 = vec![false; nj];
        }
        Ok(Self {
            energy: params.energy(),
            tissue,
            params,
            box0,
            tick,
            seed,
            dynamics,
            projector: Projector::default(),
            velocity: Gradient::zeros(nv),
            gradient_scratch: GradientScratch::default(),
            heun: None,
            touched: Vec::new(),
            lengths: Vec::new(),
            timings: None,
        })
    }

    pub fn time(&self) -> f64 {
        self.params.t_start + self.tick as f64 * self.params.dt
    }

    /// The strain protocol's clock: it begins at t = 0, or at `t_start` where
    /// the run starts later (the tissue starts in its uncompressed box, so
    /// the box is continuous in time); a negative `t_start` is a warm-up in
    /// the uncompressed box before the protocol begins at t = 0.
    pub fn protocol_time(&self) -> f64 {
        self.time() - self.params.t_start.max(0.0)
    }

    /// The step index (in ticks of dt) nearest to time `t`.
    pub fn tick_at(&self, t: f64) -> u64 {
        ((t - self.params.t_start) / self.params.dt)
            .round()
            .max(0.0) as u64
    }

    /// Steps taken so far (fewer than [`Simulation::step`] under step control).
    pub fn steps_taken(&self) -> u64 {
        self.tick - self.dynamics.ticks_saved
    }

    /// Halves the tick dt from now on: every step is half as long without
    /// step control, and steps may be as short as the new tick with it (the
    /// cure of a mode that the old tick left unstable). The clock, the steps
    /// taken and the times at which rosettes resolve stay as they were: the
    /// step index and the rosettes' resolve steps double, exactly (a power of
    /// two). Fails if the halved tick is no longer a usable dt.
    pub fn halve_tick(&mut self) -> Result<(), SimError> {
        let taken = self.steps_taken();
        let mut params = self.params.clone();
        params.dt *= 0.5;
        params.validate()?;
        self.params = params;
        self.tick *= 2;
        self.dynamics.ticks_saved = self.tick - taken;
        for r in &mut self.tissue.rosettes {
            r.resolve_step *= 2;
        }
        Ok(())
    }

    pub fn energy(&self) -> &Energy {
        &self.energy
    }

    fn apply_initial_noise(&mut self) {
        let s = self.params.initial_noise;
        if s == 0.0 {
            return;
        }
        let mut rng = stream(self.seed, Purpose::InitialNoise);
        let mut gauss = || -> f64 { StandardNormal.sample(&mut rng) };
        let pinned = self.params.pinned_basal;
        let t = &mut self.tissue;
        let mode = self.params.initial_noise_mode;
        let mut draw = || {
            let v = V3::new(gauss(), gauss(), gauss());
            match mode {
                NoiseMode::Components => v * s,
                // v/|v| is uniform on the sphere; the length is N(0, s²).
                NoiseMode::RandomDirection => v.normalize() * (gauss() * s),
            }
        };
        for v in 0..t.n_vertices() {
            let da = draw();
            let mut db = draw();
            if pinned {
                db.z = 0.0;
            }
            t.apical[v] += da;
            t.basal[v] += db;
        }
        t.wrap_positions();
    }

    /// The projection after T1s, local to the cells around them, in which the
    /// vertices they placed hardly move.
    fn project_after_transitions(&mut self) -> Result<ProjectionStats, SimError> {
        let settings = self.params.constraint();
        let time = self.time();
        self.projector
            .project_near(&mut self.tissue, &settings, &self.touched, T1_MOBILITY)
            .map_err(|source| SimError::Constraint { time, source })
    }

    fn project(&mut self) -> Result<ProjectionStats, SimError> {
        let settings = self.params.constraint();
        let time = self.time();
        self.projector
            .project(&mut self.tissue, &settings)
            .map_err(|source| SimError::Constraint { time, source })
    }

    /// One step with no limit but the run's own (see [`Simulation::step_within`]).
    pub fn step(&mut self) -> Result<ProjectionStats, SimError> {
        self.step_within(u64::MAX)
    }

    /// One step that ends at step index `limit` at the latest: forces (passive
    /// and, for σ > 0, active) made tangent to the fixed-volume manifold, the
    /// step length (dt, or under step control a multiple of it), move, box update,
    /// volume projection, T1 transitions (and a second projection if they changed
    /// the topology), tension update.
    pub fn step_within(&mut self, limit: u64) -> Result<ProjectionStats, SimError> {
        let mut mark = self.timings.map(|_| std::time::Instant::now());
        let active = self.params.sigma > 0.0;
        let (ticks, force_cg_iterations) = match self.params.integrator {
            Integrator::Euler => {
                let force_cg =
                    self.constrained_velocity_into(&mut mark, None, None, STEP_FORCE_TOLERANCE);
                // The box update after the move carries the tissue affinely.
                let affine = if self.params.strain.is_static() {
                    (0.0, 0.0)
                } else {
                    self.params.strain.affine_rate_at(self.protocol_time())
                };
                let ticks = self.controlled_ticks(limit, affine);
                lap(&mut self.timings, &mut mark, |t| &mut t.step_control);
                self.move_by(ticks as f64 * self.params.dt);
                self.advance_clock(ticks);
                self.update_box();
                (ticks, force_cg)
            }
            Integrator::Heun => self.heun_step(&mut mark, limit)?,
        };
        let dt = ticks as f64 * self.params.dt;
        self.check_finite()?;
        lap(&mut self.timings, &mut mark, |t| &mut t.move_and_box);
        let settings = self.params.constraint();
        let time = self.time();
        let mut stats = self
            .projector
            .project_after_step(
                &mut self.tissue,
                &settings,
                &mut self.dynamics.correction,
                &mut self.dynamics.correction_rate,
            )
            .map_err(|source| self.explain(SimError::Constraint { time, source }))?;
        lap(&mut self.timings, &mut mark, |t| &mut t.project);
        // T1s act on the projected positions, so that what they test is the
        // geometry the next step starts from. They move vertices, so the volumes
        // are projected again, but only in the steps that had topology changes.
        self.touched.clear();
        if self.transitions(ticks) {
            let again = self
                .project_after_transitions()
                .map_err(|e| self.explain(e))?;
            stats.newton_iterations += again.newton_iterations;
            stats.cg_iterations += again.cg_iterations;
            stats.max_error = again.max_error;
        }
        stats.force_cg_iterations = force_cg_iterations;
        lap(&mut self.timings, &mut mark, |t| &mut t.t1);
        if active {
            OrnsteinUhlenbeck::new(self.params.sigma, self.params.tau_m, dt).advance(
                &self.tissue,
                &mut self.dynamics.tensions,
                &mut self.dynamics.tension_rng,
            );
        }
        lap(&mut self.timings, &mut mark, |t| &mut t.ou);
        let stride = self.msd_stride();
        if let Some(m) = &mut self.dynamics.msd
            && self.tick.is_multiple_of(stride)
        {
            m.update(&self.tissue);
        }
        lap(&mut self.timings, &mut mark, |t| &mut t.observables);
        if let Some(t) = &mut self.timings {
            t.steps += 1;
        }
        Ok(stats)
    }

    /// Ticks between MSD updates (every half time unit; the unwrapping of the
    /// basal centres needs them to move less than half a box in between).
    fn msd_stride(&self) -> u64 {
        ((0.5 / self.params.dt).round() as u64).max(1)
    }

    /// Advances the clock by `ticks` ticks of dt.
    fn advance_clock(&mut self, ticks: u64) {
        self.tick += ticks;
        self.dynamics.ticks_saved += ticks - 1;
    }

    /// The length of the next step in ticks of dt, given the projected velocity
    /// in `self.velocity` and the box's affine rate the move adds to it: 1 without
    /// step control; with it, as many as `dt_max` allows, no more than
    /// [`stepcontrol::t1_window_dt`] allows (at least one), and never past
    /// `limit`, a rosette's resolution or an MSD update.
    fn controlled_ticks(&self, limit: u64, affine: (f64, f64)) -> u64 {
        let Some(dt_max) = self.params.dt_max else {
            return 1;
        };
        let dt = self.params.dt;
        let window =
            stepcontrol::t1_window_dt(&self.tissue, &self.velocity, affine, self.params.t1.l0);
        let mut ticks = ((dt_max.min(window) / dt + 1e-9).floor() as u64).max(1);
        let mut cap = |at: u64| {
            if at > self.tick {
                ticks = ticks.min(at - self.tick);
            }
        };
        cap(limit);
        if self.params.t1.timing.is_exact() {
            for r in &self.tissue.rosettes {
                cap(r.resolve_step);
            }
        }
        if self.dynamics.msd.is_some() {
            let stride = self.msd_stride();
            cap((self.tick / stride + 1) * stride);
        }
        ticks
    }

    /// Heun's step of ṙ = P(r) [F(r) + a(t) r], where a r is the affine velocity
    /// that carries the tissue with a deforming box (a = L̇/L along x and y; see
    /// [`Strain::affine_rate_at`]): including it in the projected field, rather
    /// than rescaling positions after the move as the Euler step does, keeps the
    /// scheme second order under strain. The predictor's positions stay
    /// unwrapped, so that a r means the same image in both stages. Returns the
    /// step's ticks and its two force projections' CG iterations.
    fn heun_step(
        &mut self,
        mark: &mut Option<std::time::Instant>,
        limit: u64,
    ) -> Result<(u64, usize), SimError> {
        let nv = self.tissue.n_vertices();
        let rate = |sim: &Self| {
            (!sim.params.strain.is_static())
                .then(|| sim.params.strain.affine_rate_at(sim.protocol_time()))
        };
        let mut h = self.heun.take().unwrap_or_else(|| HeunScratch {
            force: Gradient::zeros(nv),
            apical: Vec::new(),
            basal: Vec::new(),
            lambda: Vec::new(),
        });
        let mut force_cg =
            self.constrained_velocity_into(mark, None, rate(self), STEP_FORCE_TOLERANCE);
        // Heun's force already holds the affine velocity.
        let ticks = self.controlled_ticks(limit, (0.0, 0.0));
        lap(&mut self.timings, mark, |t| &mut t.step_control);
        let dt = ticks as f64 * self.params.dt;
        h.apical.clone_from(&self.tissue.apical);
        h.basal.clone_from(&self.tissue.basal);
        self.move_by(dt);
        self.advance_clock(ticks);
        if !self.params.strain.is_static() {
            self.tissue.bbox = self.params.strain.box_at(self.box0, self.protocol_time());
        }
        self.check_finite()?;
        std::mem::swap(&mut h.force, &mut self.velocity);
        // The predictor's multipliers start from the step's own (in the run
        // state), so a resumed run solves from the same guess.
        h.lambda.clone_from(&self.dynamics.pressures);
        lap(&mut self.timings, mark, |t| &mut t.move_and_box);
        force_cg += self.constrained_velocity_into(
            mark,
            Some(&mut h.lambda),
            rate(self),
            STEP_FORCE_TOLERANCE,
        );
        let t = &mut self.tissue;
        for ((p, p0), (f0, f1)) in t
            .apical
            .iter_mut()
            .zip(&h.apical)
            .zip(h.force.apical.iter().zip(&self.velocity.apical))
        {
            *p = p0 + 0.5 * dt * (f0 + f1);
        }
        for ((p, p0), (f0, f1)) in t
            .basal
            .iter_mut()
            .zip(&h.basal)
            .zip(h.force.basal.iter().zip(&self.velocity.basal))
        {
            *p = p0 + 0.5 * dt * (f0 + f1);
        }
        t.wrap_positions();
        self.heun = Some(h);
        Ok((ticks, force_cg))
    }

    /// A failed projection after a cell outgrew half the box is that cell's fault:
    /// say so rather than that the volumes did not converge.
    fn explain(&self, e: SimError) -> SimError {
        match crate::geometry::too_wide_cell(&self.tissue) {
            Some((cell, span)) => SimError::CellTooWide {
                time: self.time(),
                cell,
                span,
            },
            None => e,
        }
    }

    /// Overwrites `self.velocity` with the force −∇w (+ the active line forces, + the
    /// affine velocity (a_x x, a_y y, 0) of a deforming box if given) made tangent
    /// to the fixed-volume manifold; the multipliers warm-start from and end in
    /// `lambda`, or in the run's pressures. Returns the CG iterations of the
    /// force projection.
    fn constrained_velocity_into(
        &mut self,
        mark: &mut Option<std::time::Instant>,
        lambda: Option<&mut Vec<f64>>,
        affine_rate: Option<(f64, f64)>,
        rel_tol: f64,
    ) -> usize {
        self.energy
            .gradient_with(&self.tissue, &mut self.velocity, &mut self.gradient_scratch);
        lap(&mut self.timings, mark, |t| &mut t.forces);
        if self.params.sigma > 0.0 {
            add_line_gradient(&self.tissue, &self.dynamics.tensions, &mut self.velocity);
        }
        lap(&mut self.timings, mark, |t| &mut t.active);
        for g in self.velocity.iter_mut() {
            *g = -*g;
        }

        let lambda = lambda.unwrap_or(&mut self.dynamics.pressures);
        let iterations = self.projector.constrain_force(
            &self.tissue,
            &mut self.velocity,
            self.params.pinned_basal,
            lambda,
            rel_tol,
            affine_rate,
        );
        lap(&mut self.timings, mark, |t| &mut t.constrain);
        iterations
    }

    /// r ← r + dt · `self.velocity`, unwrapped (the box update wraps).
    fn move_by(&mut self, dt: f64) {
        let t = &mut self.tissue;
        for (p, f) in t.apical.iter_mut().zip(&self.velocity.apical) {
            *p += dt * f;
        }
        for (p, f) in t.basal.iter_mut().zip(&self.velocity.basal) {
            *p += dt * f;
        }
    }

    /// The box of the current time (positions rescaled with it), or a wrap.
    fn update_box(&mut self) {
        if self.params.strain.is_static() {
            self.tissue.wrap_positions();
        } else {
            let new_box = self.params.strain.box_at(self.box0, self.protocol_time());
            self.tissue.rescale_box(new_box);
        }
    }

    /// Starts tracking the mean-square displacement of the basal centres from now.
    pub fn start_msd(&mut self) {
        self.dynamics.msd = Some(MsdTracker::start(&self.tissue, self.time()));
    }

    /// The mean-square displacement since [`Simulation::start_msd`], brought up to
    /// date, with the elapsed time.
    pub fn msd(&mut self) -> Option<(f64, f64)> {
        let now = self.time();
        let m = self.dynamics.msd.as_mut()?;
        m.update(&self.tissue);
        Some((now - m.t0, m.msd()))
    }

    /// Steps until the clock reaches `t_end` (to within half a step).
    pub fn run_until(&mut self, t_end: f64) -> Result<(), SimError> {
        let limit = self.tick_at(t_end);
        while self.time() < t_end - 0.5 * self.params.dt {
            self.step_within(limit)?;
        }
        Ok(())
    }

    /// The health check of a running simulation, run at the observation cadence:
    /// a topologically valid mesh and no inverted cell (non-finite positions and
    /// volumes are caught every step).
    ///
    /// The shapes of the faces are not part of it: at strong activity the model
    /// grows spikes and crumpled faces (paper §3, "Villi", for the basal side)
    /// that can fold over themselves in projection; they are an artifact of the
    /// model, not a numerical failure, and are counted
    /// ([`crate::geometry::non_simple_faces`]) rather than fatal.
    pub fn check_health(&self) -> Result<(), SimError> {
        let time = self.time();
        self.tissue
            .validate_topology()
            .map_err(|source| SimError::Mesh { time, source })?;
        if let Some((cell, span)) = crate::geometry::too_wide_cell(&self.tissue) {
            return Err(SimError::CellTooWide { time, cell, span });
        }
        match crate::geometry::inverted_cells(&self.tissue).first() {
            Some(&cell) => {
                let mut pts = crate::geometry::CellPoints::new();
                pts.load(&self.tissue, cell);
                let (cosine, face) = crate::geometry::axis_cosine(&pts);
                Err(SimError::InvertedCell {
                    time,
                    cell,
                    cosine,
                    face,
                    apical_area: crate::geometry::polygon_area(&pts.apical),
                    basal_area: crate::geometry::polygon_area(&pts.basal),
                })
            }
            None => Ok(()),
        }
    }

    fn check_finite(&self) -> Result<(), SimError> {
        let t = &self.tissue;
        let bad = t.apical.iter().zip(&t.basal).position(|(a, b)| {
            !(a.iter().all(|x| x.is_finite()) && b.iter().all(|x| x.is_finite()))
        });
        match bad {
            Some(vertex) => Err(SimError::NonFinite {
                time: self.time(),
                vertex,
            }),
            None => Ok(()),
        }
    }

    /// The force on every vertex with the pressure forces that hold the volumes
    /// fixed included (tangent to the constraint manifold), and the Lagrange
    /// multipliers of the cells (solved afresh to a relative residual of 1e-13).
    pub fn constrained_force(&mut self) -> (Gradient, Vec<f64>) {
        let mut lambda = Vec::new();
        self.constrained_velocity_into(&mut None, Some(&mut lambda), None, 1e-13);
        (self.velocity.clone(), lambda)
    }
}

mod t1;

pub(crate) use t1::junction_length;

#[cfg(test)]
mod tests;
