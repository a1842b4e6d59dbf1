//! Plan files: a named base scene, grid axes over it, replicas and a base seed.
//!
//! ```toml
//! version = 1
//! name = "quickstart"
//! seed = 1
//! replicas = 2
//!
//! [scene]
//! rows = 12
//! cols = 12
//! alpha_plus_beta = 2.0
//! beta_minus_alpha = 0.0
//! sigma = 0.0
//! duration = 200.0          # compression time T
//! strain = { mode = "uniaxial-x", eps = 0.2775 }
//!
//! [grid]
//! sigma = [0.0, 0.25]
//! strain = [{ mode = "uniaxial-x", eps = 0.2775 }, { mode = "isotropic", eps = 0.15 }]
//!
//! # Points off the grid (what `sweep refine` writes): the scene with these
//! # keys put in, with replicas of their own.
//! [[points]]
//! sigma = 0.125
//! strain = { mode = "uniaxial-x", eps = 0.2775 }
//! level = 1           # the refinement that added it (provenance only)
//!
//! [[points]]
//! sigma = 0.25        # a grid point's replicas 2 and 3
//! strain = { mode = "isotropic", eps = 0.15 }
//! first_replica = 2
//! replicas = 2
//! ```

use std::path::{Path, PathBuf};

use epimorph_core::params::NoiseMode;
use epimorph_core::topology::RosetteTiming;
use epimorph_core::{Integrator, SimParams, Strain, StrainStage};
use serde::{Deserialize, Serialize};

/// The newest plan format, which this build reads and new plans should name;
/// it reads version 1 too, with version 1's defaults (rosettes resolved
/// exactly under step control), so old plans and the plan copies in results
/// folders keep their runs and ids.
pub const PLAN_VERSION: u32 = 2;

/// A bad plan: the file, the line (when known), the key and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PlanError {
    pub path: PathBuf,
    pub line: Option<usize>,
    /// The offending key (dotted, e.g. `scene.dt`), empty for syntax errors.
    pub key: String,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    pub version: u32,
    pub name: String,
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "one")]
    pub replicas: u32,
    pub scene: SceneSpec,
    #[serde(default, skip_serializing_if = "Grid::is_empty")]
    pub grid: Grid,
    /// Points off the grid, each with its replicas: a refined diagram's
    /// midpoints and the extra replicas of its undecided points.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<PointSpec>,
}

fn one() -> u32 {
    1
}

/// The base scene every run starts from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    pub rows: usize,
    pub cols: usize,
    pub alpha_plus_beta: f64,
    #[serde(default)]
    pub beta_minus_alpha: f64,
    #[serde(default)]
    pub sigma: f64,
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Step control: steps up to this long (multiples of `dt`, shortened near
    /// the T1 window); absent, every step is `dt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    /// Time integrator: `euler` (default) or `heun`.
    #[serde(default, skip_serializing_if = "Integrator::is_euler")]
    pub integrator: Integrator,
    /// Under step control, when rosettes resolve: `exact` (steps are cut to
    /// end on each resolution) or `nearest-step-end`; absent, the plan
    /// version's default ([`Plan::rosette_timing`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rosette_timing: Option<RosetteTiming>,
    #[serde(default = "default_noise")]
    pub initial_noise: f64,
    /// How the initial displacement is drawn: `components` (default) or
    /// `random-direction` (the paper's §2, read literally).
    #[serde(default, skip_serializing_if = "NoiseMode::is_components")]
    pub initial_noise_mode: NoiseMode,
    #[serde(default)]
    pub strain: StrainSpec,
    /// Compression time T of a uniaxial or isotropic strain.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    /// End of the run (default: the end of the strain protocol).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_end: Option<f64>,
    /// Time at step 0; negative for an unmeasured warm-up.
    #[serde(default)]
    pub t_start: f64,
    /// Observables are recorded every `cadence` time units.
    #[serde(default = "default_cadence")]
    pub cadence: f64,
    /// Features and label of the state every `morphology_every` time units (a
    /// multiple of the cadence), with its height map: how a morphology comes
    /// about, e.g. between the stages of a sequential strain. Outputs only:
    /// the run's id, seed and trajectory are those without it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub morphology_every: Option<f64>,
    /// On a numerical failure (a blown-up step, an inverted cell, a failed
    /// volume projection), go back to the last observation and go on with the
    /// tick dt halved, at most this many times in a run; the tick stays halved
    /// to the end (under step control that shortens only the steps that were
    /// one tick long). 0 (the default): the first failure fails the run. The
    /// id and seed are those without it: it changes only runs that would fail.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tick_halvings: u32,
    /// On a numerical failure the tick halvings do not cure (or with none
    /// allowed), go back to the last observation once more and go on with
    /// the paper's basal-area penalty switched on (§3, Fig. S4: it suppresses
    /// the basal spikes of villus tips that fold cells over). Like
    /// `tick_halvings` it changes only runs that would fail, and not their id.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rescue_basal_penalty: bool,
    /// A checkpoint is written every `checkpoint_every` time units of simulation.
    #[serde(default = "default_checkpoint")]
    pub checkpoint_every: f64,
    #[serde(default)]
    pub basal_penalty: bool,
    #[serde(default)]
    pub pinned_basal: bool,
    /// Start tracking the mean-square displacement at this time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub msd_from: Option<f64>,
    /// Largest |V − 1| the volume projection leaves (at most 1e-6); absent,
    /// the plan version's default ([`Plan::volume_tolerance`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume_tolerance: Option<f64>,
}

pub(crate) fn is_zero(n: &u32) -> bool {
    *n == 0
}

/// Version 2 plans' volume tolerance ([`Plan::volume_tolerance`]).
const VERSION_2_VOLUME_TOLERANCE: f64 = 1e-8;

/// The most halvings a plan may ask for: a tick 1024 times finer.
pub const MAX_TICK_HALVINGS: u32 = 10;

fn default_dt() -> f64 {
    SimParams::new(2.0, 0.0).dt
}
fn default_noise() -> f64 {
    0.03
}
fn default_cadence() -> f64 {
    10.0
}
fn default_checkpoint() -> f64 {
    100.0
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StrainMode {
    #[default]
    None,
    UniaxialX,
    UniaxialY,
    Isotropic,
    Sequential,
}

impl StrainMode {
    pub fn name(self) -> &'static str {
        match self {
            StrainMode::None => "none",
            StrainMode::UniaxialX => "uniaxial-x",
            StrainMode::UniaxialY => "uniaxial-y",
            StrainMode::Isotropic => "isotropic",
            StrainMode::Sequential => "sequential",
        }
    }
}

/// A strain protocol as written in a plan; its duration comes from T.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrainSpec {
    pub mode: StrainMode,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps: Option<f64>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<StrainStage>,
}

/// Grid axes: each given axis replaces the scene's value by each of its values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grid {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_minus_alpha: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_plus_beta: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain: Option<Vec<StrainSpec>>,
    /// Compression time T.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub eps: Option<Vec<f64>>,
    /// Time step (run time against error).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<Vec<f64>>,
    /// Longest controlled step (run time against error).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<Vec<f64>>,
}

impl Grid {
    fn is_empty(&self) -> bool {
        *self == Grid::default()
    }
}

/// A point off the grid: the scene with the keys given put in (as a grid
/// axis would), run as replicas `first_replica …` of that point.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_minus_alpha: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_plus_beta: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    /// How many replicas (default: the plan's `replicas`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replicas: Option<u32>,
    /// The first replica's index: a grid point's extra replicas start after
    /// the grid's, so that their seeds and ids are new.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub first_replica: u32,
    /// The refinement level that added the point (`sweep refine`); provenance
    /// only, not part of the runs' ids.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<u32>,
    /// Last, so that TOML writes it as the point's own sub-table.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain: Option<StrainSpec>,
}

/// One point of the grid: the scene with the axes' values put in.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub sigma: f64,
    pub beta_minus_alpha: f64,
    pub alpha_plus_beta: f64,
    pub strain: StrainSpec,
    pub duration: Option<f64>,
    pub dt: f64,
    pub dt_max: Option<f64>,
    /// The replicas run at this point.
    pub replicas: std::ops::Range<u32>,
}

impl Point {
    /// Whether two points are one set of parameters (their replicas aside).
    pub fn same_parameters(&self, other: &Point) -> bool {
        self.sigma == other.sigma
            && self.beta_minus_alpha == other.beta_minus_alpha
            && self.alpha_plus_beta == other.alpha_plus_beta
            && self.duration == other.duration
            && self.dt == other.dt
            && self.dt_max == other.dt_max
            && self.strain == other.strain
    }

    /// The strain protocol of this point.
    pub fn strain(&self) -> Result<Strain, String> {
        let eps = || {
            self.strain
                .eps
                .ok_or_else(|| format!("strain mode `{}` needs `eps`", self.strain.mode.name()))
        };
        let duration = || {
            self.duration.ok_or_else(|| {
                format!(
                    "strain mode `{}` needs `duration` (T)",
                    self.strain.mode.name()
                )
            })
        };
        Ok(match self.strain.mode {
            StrainMode::None => Strain::None,
            StrainMode::UniaxialX => Strain::UniaxialX {
                eps: eps()?,
                duration: duration()?,
            },
            StrainMode::UniaxialY => Strain::UniaxialY {
                eps: eps()?,
                duration: duration()?,
            },
            StrainMode::Isotropic => Strain::Isotropic {
                eps: eps()?,
                duration: duration()?,
            },
            StrainMode::Sequential => {
                if self.strain.stages.is_empty() {
                    return Err("strain mode `sequential` needs `stages`".into());
                }
                Strain::Sequential {
                    stages: self.strain.stages.clone(),
                }
            }
        })
    }
}

impl Plan {
    /// Reads and checks a plan file.
    pub fn load(path: &Path) -> Result<Plan, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlanError {
            path: path.into(),
            line: None,
            key: String::new(),
            message: format!("cannot read the plan: {e}"),
        })?;
        Plan::parse(&text, path)
    }

    /// Parses and checks plan text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Plan, PlanError> {
        let plan: Plan = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start].matches('\n').count() + 1);
            let key = line.and_then(|l| key_at(text, l)).unwrap_or_default();
            let message = e.message().trim();
            PlanError {
                path: path.into(),
                line,
                message: if key.is_empty() {
                    message.to_string()
                } else {
                    format!("`{key}`: {message}")
                },
                key,
            }
        })?;
        plan.check().map_err(|(key, message)| PlanError {
            path: path.into(),
            line: find_key(text, &key),
            key: key.clone(),
            message: format!("`{key}`: {message}"),
        })?;
        Ok(plan)
    }

    /// The resolved plan as TOML (what is stored beside the results).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a plan always serialises")
    }

    /// Every point: the grid's, axes varying in a fixed order (later axes
    /// faster), then the listed `points` in their order.
    pub fn points(&self) -> Vec<Point> {
        let mut points = self.grid_points();
        points.extend(self.points.iter().map(|p| self.listed_point(p)));
        points
    }

    /// A listed point resolved against the scene.
    fn listed_point(&self, p: &PointSpec) -> Point {
        let s = &self.scene;
        let first = p.first_replica;
        Point {
            sigma: p.sigma.unwrap_or(s.sigma),
            beta_minus_alpha: p.beta_minus_alpha.unwrap_or(s.beta_minus_alpha),
            alpha_plus_beta: p.alpha_plus_beta.unwrap_or(s.alpha_plus_beta),
            strain: p.strain.clone().unwrap_or_else(|| s.strain.clone()),
            duration: p.duration.or(s.duration),
            dt: p.dt.unwrap_or(s.dt),
            dt_max: p.dt_max.or(s.dt_max),
            replicas: first..first.saturating_add(p.replicas.unwrap_or(self.replicas)),
        }
    }

    /// The points of the grid alone, with the plan's replicas.
    pub fn grid_points(&self) -> Vec<Point> {
        let s = &self.scene;
        let g = &self.grid;
        let mut points = vec![Point {
            sigma: s.sigma,
            beta_minus_alpha: s.beta_minus_alpha,
            alpha_plus_beta: s.alpha_plus_beta,
            strain: s.strain.clone(),
            duration: s.duration,
            dt: s.dt,
            dt_max: s.dt_max,
            replicas: 0..self.replicas,
        }];
        fn expand<T>(
            points: Vec<Point>,
            axis: &Option<Vec<T>>,
            set: impl Fn(&mut Point, &T),
        ) -> Vec<Point> {
            let Some(values) = axis else {
                return points;
            };
            let mut out = Vec::with_capacity(points.len() * values.len());
            for p in points {
                for v in values {
                    let mut q = p.clone();
                    set(&mut q, v);
                    out.push(q);
                }
            }
            out
        }
        points = expand(points, &g.alpha_plus_beta, |p, v| p.alpha_plus_beta = *v);
        points = expand(points, &g.strain, |p, v| p.strain = v.clone());
        points = expand(points, &g.eps, |p, v| p.strain.eps = Some(*v));
        points = expand(points, &g.duration, |p, v| p.duration = Some(*v));
        points = expand(points, &g.beta_minus_alpha, |p, v| p.beta_minus_alpha = *v);
        points = expand(points, &g.sigma, |p, v| p.sigma = *v);
        points = expand(points, &g.dt, |p, v| p.dt = *v);
        points = expand(points, &g.dt_max, |p, v| p.dt_max = Some(*v));
        points
    }

    /// How many runs the plan expands to.
    pub fn run_count(&self) -> usize {
        self.points().iter().map(|p| p.replicas.len()).sum()
    }

    /// When a point's rosettes resolve: as the scene says, else by default at
    /// the end of the step in which their hold ends — as the paper's own
    /// integration does (it has no step control), with answers unmoved beyond
    /// the replicas' scatter and up to a third fewer steps in developed tissues
    /// (docs/performance-log.md, issue 26) — in version 2 plans under step
    /// control, and exactly otherwise (version 1's default; without step
    /// control the two are one).
    pub fn rosette_timing(&self, p: &Point) -> RosetteTiming {
        self.scene
            .rosette_timing
            .unwrap_or(if self.version >= 2 && p.dt_max.is_some() {
                RosetteTiming::NearestStepEnd
            } else {
                RosetteTiming::Exact
            })
    }

    /// The largest |V − 1| the volume projection leaves, where it is not the
    /// model's default (1e-10, version 1's): as the scene says, else 1e-8 in
    /// version 2 plans — the tolerance study found the answers unmoved
    /// (buckling times, folds, D_eff and T1 counts; chaotic active runs within
    /// 1e-7 of their twins after 2000 time units) for 10–20 % less work a step
    /// (docs/performance-log.md).
    pub fn volume_tolerance(&self) -> Option<f64> {
        self.scene
            .volume_tolerance
            .or((self.version >= 2).then_some(VERSION_2_VOLUME_TOLERANCE))
    }

    /// The simulation parameters of a grid point.
    pub fn params(&self, p: &Point) -> Result<SimParams, String> {
        let s = &self.scene;
        let mut params = SimParams::new(p.alpha_plus_beta, p.beta_minus_alpha);
        params.sigma = p.sigma;
        params.dt = p.dt;
        params.dt_max = p.dt_max;
        params.integrator = s.integrator;
        params.t1.timing = self.rosette_timing(p);
        params.initial_noise = s.initial_noise;
        params.initial_noise_mode = s.initial_noise_mode;
        params.strain = p.strain()?;
        params.t_start = s.t_start;
        params.basal_penalty = s.basal_penalty;
        params.pinned_basal = s.pinned_basal;
        if let Some(tolerance) = self.volume_tolerance() {
            params.volume_tolerance = tolerance;
        }
        Ok(params)
    }

    /// End time of a point's runs.
    pub fn t_end(&self, p: &Point) -> Result<f64, String> {
        match self.scene.t_end {
            Some(t) => Ok(t),
            None => {
                let strain = p.strain()?;
                if strain.is_static() {
                    Err("`scene.t_end` is required when there is no strain".into())
                } else {
                    Ok(strain.end_time())
                }
            }
        }
    }

    /// Semantic checks, as (key, message).
    fn check(&self) -> Result<(), (String, String)> {
        let err = |k: &str, m: String| Err((k.to_string(), m));
        if !(1..=PLAN_VERSION).contains(&self.version) {
            return err(
                "version",
                format!(
                    "this build reads plan versions 1 to {PLAN_VERSION}, got {}",
                    self.version
                ),
            );
        }
        // The name is a folder under the results root: never `.`, `..` or
        // hidden, so it stays strictly inside the root.
        if self.name.starts_with('.')
            || !self.name.chars().any(|c| c.is_ascii_alphanumeric())
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return err(
                "name",
                format!(
                    "must be a non-empty folder name of letters, digits, `-`, `_`, `.`, not starting with `.`; got {:?}",
                    self.name
                ),
            );
        }
        if self.replicas == 0 {
            return err("replicas", "must be at least 1".into());
        }
        let s = &self.scene;
        if s.rows < 4 || !s.rows.is_multiple_of(2) {
            return err(
                "scene.rows",
                format!("must be even and at least 4, got {}", s.rows),
            );
        }
        if s.cols < 4 {
            return err("scene.cols", format!("must be at least 4, got {}", s.cols));
        }
        let positive = [
            ("scene.dt", s.dt),
            ("scene.cadence", s.cadence),
            ("scene.checkpoint_every", s.checkpoint_every),
        ];
        for (k, v) in positive {
            if !(v > 0.0 && v.is_finite()) {
                return err(k, format!("must be positive, got {v}"));
            }
        }
        if let Some(v) = s.morphology_every {
            let k = v / s.cadence;
            if !(v.is_finite() && k >= 1.0 - 1e-9 && (k - k.round()).abs() < 1e-9) {
                return err(
                    "scene.morphology_every",
                    format!(
                        "must be a positive multiple of the cadence {}, got {v}",
                        s.cadence
                    ),
                );
            }
        }
        if s.tick_halvings > MAX_TICK_HALVINGS {
            return err(
                "scene.tick_halvings",
                format!(
                    "must be at most {MAX_TICK_HALVINGS}, got {}",
                    s.tick_halvings
                ),
            );
        }
        let g = &self.grid;
        let axes: [(&str, Option<usize>); 8] = [
            ("grid.sigma", g.sigma.as_ref().map(Vec::len)),
            (
                "grid.beta_minus_alpha",
                g.beta_minus_alpha.as_ref().map(Vec::len),
            ),
            (
                "grid.alpha_plus_beta",
                g.alpha_plus_beta.as_ref().map(Vec::len),
            ),
            ("grid.strain", g.strain.as_ref().map(Vec::len)),
            ("grid.duration", g.duration.as_ref().map(Vec::len)),
            ("grid.eps", g.eps.as_ref().map(Vec::len)),
            ("grid.dt", g.dt.as_ref().map(Vec::len)),
            ("grid.dt_max", g.dt_max.as_ref().map(Vec::len)),
        ];
        for (k, n) in axes {
            if n == Some(0) {
                return err(
                    k,
                    "empty axis: give at least one value or leave the axis out".into(),
                );
            }
        }
        self.check_distinct()?;
        let s_end = s.t_end;
        if !s.t_start.is_finite() {
            return err(
                "scene.t_start",
                format!("must be finite, got {}", s.t_start),
            );
        }
        if let Some(t) = s_end
            && !(t.is_finite() && t > s.t_start)
        {
            return err(
                "scene.t_end",
                format!("must be finite and after t_start = {}, got {t}", s.t_start),
            );
        }
        self.check_points()?;
        let grid_points = self.grid_points().len();
        let n_runs: u64 = self.points().iter().map(|p| p.replicas.len() as u64).sum();
        if n_runs > MAX_RUNS {
            return err(
                "replicas",
                format!("the plan has {n_runs} runs; at most {MAX_RUNS} in one plan"),
            );
        }
        for (i, p) in self.points().into_iter().enumerate() {
            // The key a point's value comes from: a listed point's own, the
            // grid's axis, or the scene's.
            let listed = i.checked_sub(grid_points).map(|j| (j, &self.points[j]));
            let key_of = |what: &str| {
                if let Some((j, spec)) = listed {
                    let own = match what {
                        "sigma" => spec.sigma.is_some(),
                        "beta_minus_alpha" => spec.beta_minus_alpha.is_some(),
                        "alpha_plus_beta" => spec.alpha_plus_beta.is_some(),
                        "strain" => spec.strain.is_some(),
                        "duration" => spec.duration.is_some(),
                        "dt" => spec.dt.is_some(),
                        "dt_max" => spec.dt_max.is_some(),
                        _ => false,
                    };
                    if own {
                        return format!("points[{j}].{what}");
                    }
                    return format!("scene.{what}");
                }
                let on_grid = match what {
                    "sigma" => g.sigma.is_some(),
                    "beta_minus_alpha" => g.beta_minus_alpha.is_some(),
                    "alpha_plus_beta" => g.alpha_plus_beta.is_some(),
                    "strain" => g.strain.is_some() || g.eps.is_some(),
                    "duration" => g.duration.is_some(),
                    "dt" => g.dt.is_some(),
                    "dt_max" => g.dt_max.is_some(),
                    _ => false,
                };
                format!("{}.{what}", if on_grid { "grid" } else { "scene" })
            };
            if let Some(d) = p.duration
                && !(d > 0.0 && d.is_finite())
            {
                return err(&key_of("duration"), format!("must be positive, got {d}"));
            }
            let params = self.params(&p).map_err(|m| (key_of("strain"), m))?;
            // The model's own check, its field named as the plan's key.
            params.validate().map_err(|e| {
                let key = match e.field {
                    "alpha" | "beta" => key_of("alpha_plus_beta"),
                    "t1" | "tau_m" => "scene".into(),
                    field => key_of(field),
                };
                (key, e.message)
            })?;
            let t_end = self.t_end(&p).map_err(|m| ("scene.t_end".to_string(), m))?;
            self.check_times(&p, t_end, &key_of)?;
            let alpha = 0.5 * (p.alpha_plus_beta - p.beta_minus_alpha);
            let beta = 0.5 * (p.alpha_plus_beta + p.beta_minus_alpha);
            if !(alpha >= 0.0 && beta >= 0.0) {
                return err(
                    &key_of("beta_minus_alpha"),
                    format!(
                        "β−α = {} at α+β = {} makes α = {alpha} and β = {beta}: both tensions must be ≥ 0 (|β−α| ≤ α+β)",
                        p.beta_minus_alpha, p.alpha_plus_beta
                    ),
                );
            }
        }
        Ok(())
    }

    /// The times of a point's runs must mean what they say: a run from
    /// t_start to a later `t_end`, of at most [`MAX_TICKS`] ticks, observed
    /// every `cadence` (whole ticks, so that observations fall on the time
    /// grid), stepping up to `dt_max` (whole ticks), tracking the MSD from a
    /// tick inside the run.
    fn check_times(
        &self,
        p: &Point,
        t_end: f64,
        key_of: &dyn Fn(&str) -> String,
    ) -> Result<(), (String, String)> {
        let s = &self.scene;
        let err = |k: String, m: String| Err((k, m));
        let span = t_end - s.t_start;
        if !(t_end.is_finite() && span > 0.0) {
            return err(
                "scene.t_end".into(),
                format!(
                    "the runs end at t = {t_end}, not after t_start = {}: a run of no steps",
                    s.t_start
                ),
            );
        }
        let ticks = span / p.dt;
        if ticks > MAX_TICKS {
            return err(
                key_of("dt"),
                format!(
                    "dt = {} over t = {} … {t_end} is {ticks:.3e} ticks; at most {MAX_TICKS:e}",
                    p.dt, s.t_start
                ),
            );
        }
        if !multiple_of(s.cadence, p.dt) {
            return err(
                "scene.cadence".into(),
                format!(
                    "must be a whole number of ticks dt = {}, got {}",
                    p.dt, s.cadence
                ),
            );
        }
        if let Some(m) = p.dt_max
            && !multiple_of(m, p.dt)
        {
            return err(
                key_of("dt_max"),
                format!("must be a whole number of ticks dt = {}, got {m}", p.dt),
            );
        }
        if let Some(m) = s.msd_from
            && !(m >= s.t_start && m < t_end && multiple_of(m - s.t_start, p.dt))
        {
            return err(
                "scene.msd_from".into(),
                format!(
                    "must be a tick of the run, from t_start = {} and before t_end = {t_end}, got {m}",
                    s.t_start
                ),
            );
        }
        Ok(())
    }

    /// Each listed point runs replicas of its own: at least one, none of them
    /// a run the grid or an earlier point already has (one run twice).
    fn check_points(&self) -> Result<(), (String, String)> {
        let grid = self.grid_points();
        for (j, spec) in self.points.iter().enumerate() {
            if spec.replicas == Some(0) {
                return Err((format!("points[{j}].replicas"), "must be at least 1".into()));
            }
            if spec
                .first_replica
                .checked_add(spec.replicas.unwrap_or(self.replicas))
                .is_none()
            {
                return Err((
                    format!("points[{j}].first_replica"),
                    format!(
                        "{} and the replicas after it pass the largest index",
                        spec.first_replica
                    ),
                ));
            }
            if spec.level == Some(0) {
                return Err((
                    format!("points[{j}].level"),
                    "refinement levels count from 1 (the grid is level 0)".into(),
                ));
            }
            let p = self.listed_point(spec);
            let earlier = self.points[..j].iter().map(|q| self.listed_point(q));
            let overlaps = |q: &Point| {
                q.same_parameters(&p)
                    && q.replicas.start < p.replicas.end
                    && p.replicas.start < q.replicas.end
            };
            if let Some(q) = grid.iter().find(|q| overlaps(q)) {
                return Err((
                    format!("points[{j}]"),
                    format!(
                        "repeats replicas {:?} of a grid point, which runs replicas {:?}: give `first_replica` = {} or more",
                        p.replicas, q.replicas, q.replicas.end
                    ),
                ));
            }
            if let Some(k) = earlier
                .enumerate()
                .find(|(_, q)| overlaps(q))
                .map(|(k, _)| k)
            {
                return Err((
                    format!("points[{j}]"),
                    format!("repeats replicas of points[{k}], the same parameters"),
                ));
            }
        }
        Ok(())
    }

    /// Grid values equal after parsing (`0.1` and `0.10`) would be one run
    /// twice: refused, naming the axis.
    fn check_distinct(&self) -> Result<(), (String, String)> {
        fn first_repeat<T: PartialEq + std::fmt::Debug>(values: &[T]) -> Option<&T> {
            values
                .iter()
                .enumerate()
                .find(|(i, v)| values[..*i].contains(v))
                .map(|(_, v)| v)
        }
        let g = &self.grid;
        let numbers = [
            ("grid.sigma", &g.sigma),
            ("grid.beta_minus_alpha", &g.beta_minus_alpha),
            ("grid.alpha_plus_beta", &g.alpha_plus_beta),
            ("grid.duration", &g.duration),
            ("grid.eps", &g.eps),
            ("grid.dt", &g.dt),
            ("grid.dt_max", &g.dt_max),
        ];
        for (k, axis) in numbers {
            if let Some(v) = axis.as_deref().and_then(first_repeat) {
                return Err((
                    k.into(),
                    format!("{v} appears twice: each value of an axis is one set of runs"),
                ));
            }
        }
        if let Some(v) = g.strain.as_deref().and_then(first_repeat) {
            return Err((
                "grid.strain".into(),
                format!(
                    "{} appears twice: each value of an axis is one set of runs",
                    v.mode.name()
                ),
            ));
        }
        Ok(())
    }
}

/// The most runs one plan may expand to (a fine diagram with replicas is
/// 10⁵–10⁶).
pub const MAX_RUNS: u64 = 10_000_000;

/// The most ticks of dt a run may span: beyond it the clock would stall
/// (t + dt = t in floating point long before) or the run would outlast any
/// allocation.
pub const MAX_TICKS: f64 = 1e10;

/// Whether `x` is a whole positive multiple of `unit`, to a relative 1e-9.
fn multiple_of(x: f64, unit: f64) -> bool {
    let k = x / unit;
    k.is_finite() && k >= 1.0 - 1e-9 && (k - k.round()).abs() <= 1e-9 * k.max(1.0)
}

/// The line of `key` (dotted: `scene.dt`, `grid.sigma`) in plan text, found by
/// its table header and its `name =` line.
/// The dotted key that line `line` (1-based) of a plan sets, if it sets one:
/// the inverse of [`find_key`], to name the key of a value TOML rejects.
fn key_at(text: &str, line: usize) -> Option<String> {
    let mut tables = Tables::default();
    for l in text.lines().take(line - 1) {
        tables.header(l.trim());
    }
    let (name, _) = text.lines().nth(line - 1)?.split_once('=')?;
    let name = name.trim();
    if name.is_empty() || name.starts_with('[') {
        return None;
    }
    Some(if tables.current.is_empty() {
        name.to_string()
    } else {
        format!("{}.{name}", tables.current)
    })
}

/// The table a plan's lines are in, as [`PlanError`] names keys: `scene`,
/// `grid`, the `j`-th `[[points]]` as `points[j]` (and its sub-tables).
#[derive(Default)]
struct Tables {
    current: String,
    points: usize,
}

impl Tables {
    /// Follows a header line; whether `l` was one.
    fn header(&mut self, l: &str) -> bool {
        if l == "[[points]]" {
            self.current = format!("points[{}]", self.points);
            self.points += 1;
            return true;
        }
        let Some(h) = l.strip_prefix('[').and_then(|h| h.strip_suffix(']')) else {
            return false;
        };
        let h = h.trim();
        self.current = match h.strip_prefix("points.") {
            Some(sub) if self.points > 0 => format!("points[{}].{sub}", self.points - 1),
            _ => h.to_string(),
        };
        true
    }
}

fn find_key(text: &str, key: &str) -> Option<usize> {
    let (table, name) = match key.rsplit_once('.') {
        Some((t, n)) => (t, n),
        None => ("", key),
    };
    let mut tables = Tables::default();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if tables.header(l) {
            // A whole listed point (`points[j]`) is found at its header.
            if tables.current == key {
                return Some(i + 1);
            }
            continue;
        }
        if tables.current == table && l.split('=').next().is_some_and(|k| k.trim() == name) {
            return Some(i + 1);
        }
    }
    None
}
