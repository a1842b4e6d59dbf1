//! `sweep refine`: the next level of a state diagram's refinement, as a plan.
//!
//! A diagram's labels change between neighbouring points of its grid lines
//! ([`epimorph_classify::boundary`]). Refining runs the midpoint of every
//! such pair on the lines of the plan's grid (bisection along each line, so
//! that each level halves the bracket of each crossing), and more replicas
//! of the points whose replicas leave the label or phase undecided, or whose
//! label the rules are unsure of ([`DiagramPoint::uncertain`]). The
//! result is the folder's plan with those points added (`[[points]]`, each
//! with its `level`): a normal plan, run into the same folder, where the
//! runs already done are kept and only the new ones run.

use std::collections::HashSet;
use std::fmt::Write as _;

use epimorph_classify::boundary::{Crossing, crossings, round, symbol};
use epimorph_classify::diagram::{DiagramPoint, aggregate, key_of};
use epimorph_classify::labels::Morphology;
use epimorph_classify::store::summary::SummaryRow;
use epimorph_classify::store::{Folder, StoreError};

pub use crate::axis::Axis;
use crate::expand::{Run, expand};
use crate::plan::{Plan, Point, PointSpec};
use crate::schedule::{Pace, lower_bound_s};
use crate::select::{Only, meets};

/// What to refine.
#[derive(Clone, Debug)]
pub struct Options {
    /// The axes to refine along; empty: σ and β−α, those of them that the
    /// grid varies.
    pub axes: Vec<Axis>,
    /// Replicas of each midpoint and extra replicas of each undecided point
    /// (default: the plan's `replicas`).
    pub replicas: Option<u32>,
    /// Only the points whose runs meet these (e.g. `strain=uniaxial-x`).
    pub only: Vec<Only>,
}

/// The share of its replicas a point's majority needs to be decided: at
/// most one in four of them may disagree.
pub const DECIDED: f64 = 0.75;

#[derive(Debug, thiserror::Error)]
pub enum RefineError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error(transparent)]
    Diagram(#[from] epimorph_classify::diagram::DiagramError),
    #[error("{0}")]
    Plan(String),
    /// Bad arguments for this folder's plan.
    #[error("{0}")]
    Arguments(String),
    #[error(
        "{dir}: {pending} of the plan's {runs} runs are not finished (e.g. {example}); run `sweep {dir}/plan.toml --out {dir}` first"
    )]
    Unfinished {
        dir: String,
        pending: usize,
        runs: usize,
        example: String,
    },
}

/// A new point: the midpoint of a crossing.
#[derive(Clone, Debug)]
pub struct Midpoint {
    pub crossing: Crossing,
    pub point: Point,
}

/// More replicas of a point the replicas leave undecided.
#[derive(Clone, Debug)]
pub struct Extra {
    pub point: Point,
    /// The share of the majority label and of the majority phase.
    pub label_share: f64,
    pub phase_share: Option<f64>,
    /// Whether the point's label is uncertain ([`DiagramPoint::uncertain`]).
    pub uncertain: bool,
}

/// Runs and expected CPU seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Cost {
    pub runs: usize,
    pub cpu_s: f64,
}

/// One level of refinement of a folder's plan.
#[derive(Clone, Debug)]
pub struct Refinement {
    /// The level the new points carry (the grid is level 0).
    pub level: u32,
    pub plan: Plan,
    pub midpoints: Vec<Midpoint>,
    pub extras: Vec<Extra>,
    /// Runs of `plan` that the folder does not have yet.
    pub new_runs: Vec<Run>,
    /// This level's runs; the refined plan's runs, all levels (those `--only`
    /// selects); a uniform grid of the same final spacing (the grid's
    /// intervals along the refined axes split into 2^level, with the plan's
    /// replicas, the same `--only`).
    pub this_level: Cost,
    pub refined: Cost,
    pub uniform: Cost,
    /// The uniform grid's values per refined axis.
    pub uniform_values: Vec<(Axis, usize)>,
}

/// The diagram points of a plan's finished runs, and for each the plan's
/// points (parameters) that it pools.
struct Diagram {
    points: Vec<DiagramPoint>,
    /// Per diagram point: one plan point of it and every replica index run
    /// there so far.
    members: Vec<(Point, Vec<u32>)>,
}

fn diagram_of(
    folder: &Folder,
    plan: &Plan,
    runs: &[Run],
    rows: &[SummaryRow],
) -> Result<Diagram, RefineError> {
    let by_id: std::collections::HashMap<&str, &SummaryRow> =
        rows.iter().map(|r| (r.run.run_id.as_str(), r)).collect();
    let mut mine = Vec::with_capacity(runs.len());
    let mut pending = Vec::new();
    for run in runs {
        match by_id.get(run.id.as_str()) {
            Some(r) if r.is_finished() => mine.push((*r).clone()),
            _ => pending.push(run.id.clone()),
        }
    }
    if let Some(example) = pending.first() {
        return Err(RefineError::Unfinished {
            dir: folder.root().display().to_string(),
            pending: pending.len(),
            runs: runs.len(),
            example: example.clone(),
        });
    }
    let points = aggregate(&folder.summary(), &mine)?;
    let mut members: Vec<Option<(Point, Vec<u32>)>> = vec![None; points.len()];
    let plan_points = plan.points();
    // The runs follow the points in order, replicas innermost.
    let mut at = 0;
    for p in &plan_points {
        let n = p.replicas.len();
        let key = key_of(by_id[runs[at].id.as_str()]);
        let i = points
            .iter()
            .position(|d| d.key == key)
            .expect("every finished run is in a diagram point");
        let entry = members[i].get_or_insert_with(|| (p.clone(), Vec::new()));
        entry.1.extend(p.replicas.clone());
        at += n;
    }
    Ok(Diagram {
        points,
        members: members
            .into_iter()
            .map(|m| m.expect("every diagram point has a plan point"))
            .collect(),
    })
}

/// The refinement level of a plan: its listed points' highest (0 for a
/// plan no refinement has grown).
pub fn level_of(plan: &Plan) -> u32 {
    plan.points
        .iter()
        .filter_map(|p| p.level)
        .max()
        .unwrap_or(0)
}

/// The next level of refinement of the plan in `folder`, from its runs'
/// records (never from its tables alone).
pub fn refine(folder: &Folder, opts: &Options) -> Result<Refinement, RefineError> {
    let plan = Plan::load(&folder.plan()).map_err(|e| RefineError::Plan(e.to_string()))?;
    let runs = expand(&plan).map_err(RefineError::Plan)?;
    let (rows, _) = crate::executor::summary_rows_of(&runs, folder)?;
    refine_plan(folder, &plan, &runs, &rows, opts)
}

/// [`refine`] of `plan`, whose runs are `runs`, with the summary rows `rows`.
pub fn refine_plan(
    folder: &Folder,
    plan: &Plan,
    runs: &[Run],
    rows: &[SummaryRow],
    opts: &Options,
) -> Result<Refinement, RefineError> {
    let two_values = |a: &Axis| a.grid_numbers(&plan.grid).is_some_and(|v| v.len() >= 2);
    let axes: Vec<Axis> = if opts.axes.is_empty() {
        [Axis::Sigma, Axis::BetaMinusAlpha]
            .into_iter()
            .filter(two_values)
            .collect()
    } else {
        opts.axes.clone()
    };
    if axes.is_empty() {
        return Err(RefineError::Arguments(
            "the plan's grid has neither σ nor β−α with two or more values: name the axes to refine with --axes".into(),
        ));
    }
    let opts = &Options {
        axes,
        ..opts.clone()
    };
    for axis in &opts.axes {
        if !axis.refines() {
            return Err(RefineError::Arguments(format!(
                "--axes: `{}` is not an axis refinement bisects: expected one of {}",
                axis.key(),
                Axis::keys(Axis::refines)
            )));
        }
        if !two_values(axis) {
            return Err(RefineError::Arguments(format!(
                "--axes: `{}` is not an axis of two or more values of the plan's grid",
                axis.key()
            )));
        }
    }
    if opts.replicas == Some(0) {
        return Err(RefineError::Arguments(
            "--replicas: expected at least 1".into(),
        ));
    }
    let replicas = opts.replicas.unwrap_or(plan.replicas);
    let diagram = diagram_of(folder, plan, runs, rows)?;
    let level = plan
        .points
        .iter()
        .filter_map(|p| p.level)
        .max()
        .unwrap_or(0)
        + 1;
    if !opts.only.is_empty() && !runs.iter().any(|r| meets(r, &opts.only)) {
        return Err(RefineError::Arguments(
            "--only: no run of the folder's plan meets every condition".into(),
        ));
    }
    let chosen = |p: &Point| {
        let mut probe = p.clone();
        probe.replicas = 0..1;
        point_runs(plan, &probe).is_some_and(|r| r.iter().all(|r| meets(r, &opts.only)))
    };
    let existing = plan.points();
    let mut seen: Vec<Point> = Vec::new();
    let mut midpoints = Vec::new();
    for &axis in &opts.axes {
        for c in crossings(&diagram.points, axis.key()) {
            let (lower, upper) = (&diagram.members[c.lower].0, &diagram.members[c.upper].0);
            if !on_grid_line(plan, &opts.axes, axis, lower) || !chosen(lower) || !chosen(upper) {
                continue;
            }
            let mut point = lower.clone();
            axis.set(&mut point, round(c.estimate()));
            point.replicas = 0..replicas;
            // A midpoint already run (every run of it failed, so the
            // neighbours either side are neighbours) is not run twice.
            if existing.iter().any(|q| q.same_parameters(&point))
                || seen.iter().any(|q| q.same_parameters(&point))
            {
                continue;
            }
            seen.push(point.clone());
            midpoints.push(Midpoint { crossing: c, point });
        }
    }
    let mut extras = Vec::new();
    for (d, (point, indices)) in diagram.points.iter().zip(&diagram.members) {
        let Some(majority) = d.majority else {
            continue;
        };
        let label_share = d.fractions[Morphology::ALL
            .iter()
            .position(|m| *m == majority)
            .expect("a label of ALL")];
        let phase_share = d.fraction_fluid.map(|f| f.max(1.0 - f));
        let undecided =
            label_share < DECIDED || phase_share.is_some_and(|s| s < DECIDED) || d.uncertain();
        if !undecided || !chosen(point) {
            continue;
        }
        let first = indices.iter().max().map_or(0, |m| m + 1);
        let mut point = point.clone();
        point.replicas = first..first + replicas;
        extras.push(Extra {
            point,
            label_share,
            phase_share,
            uncertain: d.uncertain(),
        });
    }
    let mut refined = plan.clone();
    for m in &midpoints {
        refined.points.push(spec_of(plan, &m.point, Some(level)));
    }
    for e in &extras {
        refined.points.push(spec_of(plan, &e.point, Some(level)));
    }
    // The plan as `sweep` will read it: every check passes.
    let text = refined.to_toml();
    let refined =
        Plan::parse(&text, &folder.plan()).map_err(|e| RefineError::Plan(e.to_string()))?;
    let old: HashSet<&str> = runs.iter().map(|r| r.id.as_str()).collect();
    let all = expand(&refined).map_err(RefineError::Plan)?;
    let new_runs: Vec<Run> = all
        .iter()
        .filter(|r| !old.contains(r.id.as_str()))
        .cloned()
        .collect();
    let pace = Pace::of_folder(folder, runs);
    let cost = |runs: &mut dyn Iterator<Item = &Run>| {
        runs.fold(Cost::default(), |c, r| Cost {
            runs: c.runs + 1,
            cpu_s: c.cpu_s
                + pace
                    .expected_s(r, r.params.t_start)
                    .unwrap_or_else(|| lower_bound_s(r, r.params.t_start)),
        })
    };
    let (uniform_plan, uniform_values) = uniform(plan, &opts.axes, level);
    let uniform_runs = expand(&uniform_plan).map_err(RefineError::Plan)?;
    Ok(Refinement {
        level,
        this_level: cost(&mut new_runs.iter()),
        refined: cost(&mut all.iter().filter(|r| meets(r, &opts.only))),
        uniform: cost(&mut uniform_runs.iter().filter(|r| meets(r, &opts.only))),
        uniform_values,
        plan: refined,
        midpoints,
        extras,
        new_runs,
    })
}

/// The runs of one point (its replicas), resolved as the plan would.
fn point_runs(plan: &Plan, point: &Point) -> Option<Vec<Run>> {
    crate::expand::point_runs(plan, point).ok()
}

/// Whether `p` lies on a line of the plan's grid along `axis`: its value of
/// every other refined axis is one of the grid's. Refinement bisects the
/// grid's lines; a midpoint's own line across them is not refined.
fn on_grid_line(plan: &Plan, axes: &[Axis], axis: Axis, p: &Point) -> bool {
    axes.iter().filter(|a| **a != axis).all(|a| {
        let values = a.grid_numbers(&plan.grid).unwrap_or_default();
        a.of(p).is_some_and(|x| values.contains(&x))
    })
}

/// A point as a plan entry: the values that differ from the scene's, the
/// replicas and the level.
pub fn spec_of(plan: &Plan, p: &Point, level: Option<u32>) -> PointSpec {
    let mut spec = PointSpec {
        replicas: (p.replicas.len() as u32 != plan.replicas).then_some(p.replicas.len() as u32),
        first_replica: p.replicas.start,
        level,
        strain: (p.strain != plan.scene.strain).then(|| p.strain.clone()),
        ..PointSpec::default()
    };
    for axis in Axis::ALL {
        if let Some(slot) = axis.spec_slot(&mut spec) {
            *slot = axis
                .of(p)
                .filter(|x| Some(*x) != axis.scene_number(&plan.scene));
        }
    }
    spec
}

/// A plan of the uniform grid with the refined axes' intervals split into
/// 2^level, and the number of values per refined axis.
fn uniform(plan: &Plan, axes: &[Axis], level: u32) -> (Plan, Vec<(Axis, usize)>) {
    let mut uniform = plan.clone();
    uniform.points.clear();
    let parts = 1u32 << level.min(20);
    let mut sizes = Vec::new();
    for &axis in axes {
        let mut values: Vec<f64> = axis.grid_numbers(&plan.grid).unwrap_or_default().to_vec();
        values.sort_by(f64::total_cmp);
        let mut fine = Vec::new();
        for pair in values.windows(2) {
            for k in 0..parts {
                fine.push(round(
                    pair[0] + (pair[1] - pair[0]) * f64::from(k) / f64::from(parts),
                ));
            }
        }
        fine.extend(values.last());
        sizes.push((axis, fine.len()));
        *axis
            .grid_numbers_mut(&mut uniform.grid)
            .expect("a refined axis is numeric") = Some(fine);
    }
    (uniform, sizes)
}

impl Refinement {
    /// What the level adds and what it costs, against the uniform grid.
    pub fn report(&self, dir: &str) -> String {
        let mut out = String::new();
        let h = |s: f64| s / 3600.0;
        writeln!(
            out,
            "{dir}: refinement level {}: midpoints of neighbours that differ: {}; undecided points given more replicas: {}",
            self.level,
            self.midpoints.len(),
            self.extras.len()
        )
        .unwrap();
        for m in &self.midpoints {
            let c = &m.crossing;
            let below = c.below.label.name();
            let above = c.above.label.name();
            let phase = |p: Option<epimorph_classify::phase::Phase>| p.map_or("?", |p| p.name());
            writeln!(
                out,
                "  {} = {} between {} ({below}, {}) and {} ({above}, {}) at {}",
                symbol(c.axis),
                round(c.estimate()),
                round(c.lo),
                phase(c.below.phase),
                round(c.hi),
                phase(c.above.phase),
                where_(&m.point, c.axis)
            )
            .unwrap();
        }
        for e in &self.extras {
            writeln!(
                out,
                "  replicas {}…{} at {} (majority label {:.0} %{}{})",
                e.point.replicas.start,
                e.point.replicas.end - 1,
                where_(&e.point, ""),
                100.0 * e.label_share,
                e.phase_share
                    .map(|s| format!(", phase {:.0} %", 100.0 * s))
                    .unwrap_or_default(),
                if e.uncertain { ", label uncertain" } else { "" }
            )
            .unwrap();
        }
        let sizes: Vec<String> = self
            .uniform_values
            .iter()
            .map(|(a, n)| format!("{n} values of {}", symbol(a.key())))
            .collect();
        writeln!(
            out,
            "cost: this level {} runs, {:.2} CPU h expected; all levels {} runs, {:.2} CPU h; a uniform grid of the same spacing ({}) {} runs, {:.2} CPU h: {:.0} % of its runs",
            self.this_level.runs,
            h(self.this_level.cpu_s),
            self.refined.runs,
            h(self.refined.cpu_s),
            sizes.join(" × "),
            self.uniform.runs,
            h(self.uniform.cpu_s),
            100.0 * self.refined.runs as f64 / self.uniform.runs.max(1) as f64
        )
        .unwrap();
        out
    }
}

/// A point's coordinates in words, but `axis`.
fn where_(p: &Point, axis: &str) -> String {
    let mut parts = Vec::new();
    for (name, x) in [
        ("sigma", p.sigma),
        ("beta_minus_alpha", p.beta_minus_alpha),
        ("alpha_plus_beta", p.alpha_plus_beta),
    ] {
        if name != axis {
            parts.push(format!("{} = {}", symbol(name), round(x)));
        }
    }
    parts.push(p.strain.mode.name().to_string());
    parts.join(", ")
}
