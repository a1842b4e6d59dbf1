//! The files `classify` writes into a results folder, each atomically (written
//! beside its destination, then renamed): a crash leaves the old file or the new.

use std::path::{Path, PathBuf};

use epimorph_core::Simulation;

use crate::boundary::{boundaries_csv, boundaries_text, diagram_crossings};
use crate::diagram::{DiagramError, DiagramPoint, aggregate, diagram_csv, diagram_text};
use crate::features::Surfaces;
use crate::field::Scene;
use crate::figures::ProfileClass;
use crate::labels::{Label, label};
use crate::plot::{
    Axes, Curve, DeffCurve, Panel, PlotError, SigmaStarLine, curves_png, deff_map_png, deff_png,
    diagram_png, height_png, montage_png,
};
use crate::sigma_star::{Analysis, analyse, d_eff_csv, mean_se, pool, read_series, sigma_star_csv};
use crate::store::summary::{RowStatus, SummaryRow};
use crate::store::{self, Folder, StoreError, write_text};
use epimorph_core::files::FileError;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    State(#[from] epimorph_core::state::StateError),
    #[error("{path}: {source}")]
    Sim {
        path: PathBuf,
        #[source]
        source: epimorph_core::SimError,
    },
    #[error(transparent)]
    Table(#[from] DiagramError),
    #[error(transparent)]
    Plot(#[from] PlotError),
    #[error(transparent)]
    Io(#[from] FileError),
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{0}: no finished run to draw; the diagram is left as it was")]
    NothingToDraw(PathBuf),
    #[error("{0}: no done run with D_eff to fit σ* from; nothing written")]
    NothingToFit(PathBuf),
    #[error("{0}: {1}")]
    NoStates(PathBuf, String),
}

/// Draws a PNG with `draw` into a temporary file beside `path`, then renames it.
fn png(path: &Path, draw: impl FnOnce(&Path) -> Result<(), PlotError>) -> Result<(), ReportError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp.png", std::process::id()));
    let drawn = draw(&tmp)
        .map_err(ReportError::from)
        .and_then(|()| Ok(std::fs::rename(&tmp, path).map_err(FileError::at(path))?));
    if drawn.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    drawn
}

/// A drawn state diagram.
#[derive(Clone, Debug)]
pub struct Drawn {
    pub points: Vec<DiagramPoint>,
    /// The text diagram.
    pub text: String,
    /// What making `summary.csv` true of the run folders found, a line each.
    pub warnings: Vec<String>,
}

/// The state diagram of the sweep in `dir`: `diagram.csv` and `diagram.png`
/// (with `sigma_star` drawn, if given), from the runs' records: its
/// `summary.csv` is first made true of the run folders
/// ([`Folder::reconcile_summary`]), and `warnings` says what that changed.
/// Where the table and the run folders do not tell every run of the plan,
/// it is refused and nothing is written (`sweep merge` rebuilds the table
/// from the plan); so is a folder with no finished run, so that a good
/// diagram is never replaced by a partial or an empty one.
pub fn write_diagram(dir: &Path, sigma_star: Option<&SigmaStarLine>) -> Result<Drawn, ReportError> {
    let folder = Folder::new(dir);
    let summary = folder.summary();
    let (rows, replaced) = folder.reconcile_summary()?;
    let mut drawn = draw_diagram(dir, &rows, sigma_star)?;
    drawn.warnings = replaced.warnings(&summary);
    Ok(drawn)
}

/// The state diagram of the table `rows` (of the sweep in `dir`, where it
/// is written): [`write_diagram`] once the table is made true of the runs.
pub fn draw_diagram(
    dir: &Path,
    rows: &[SummaryRow],
    sigma_star: Option<&SigmaStarLine>,
) -> Result<Drawn, ReportError> {
    let folder = Folder::new(dir);
    let summary = folder.summary();
    if !rows.iter().any(SummaryRow::is_finished) {
        return Err(ReportError::NothingToDraw(summary));
    }
    let points = aggregate(&summary, rows)?;
    let crossings = diagram_crossings(&points);
    write_text(&folder.diagram_csv(), &diagram_csv(&points))?;
    write_text(
        &folder.boundaries_csv(),
        &boundaries_csv(&points, &crossings),
    )?;
    png(&folder.diagram_png(), |p| {
        diagram_png(&points, &crossings, sigma_star, p)
    })?;
    let text = diagram_text(&points) + &boundaries_text(&points, &crossings);
    Ok(Drawn {
        points,
        text,
        warnings: Vec::new(),
    })
}

/// The σ* analysis of σ*-protocol sweeps of one patch size (their runs pooled,
/// e.g. a coarse σ grid and its refinements near the transition), written to
/// `out`: `d_eff.csv`, `sigma_star.csv`, `fit.json`, `d_eff.png` (curves) and
/// `d_eff_map.png` (paper Fig. 1b).
pub fn write_sigma_star(sweeps: &[PathBuf], out: &Path) -> Result<Analysis, ReportError> {
    let mut sets = Vec::new();
    for d in sweeps {
        let summary = Folder::new(d).summary();
        let rows = store::summary::read(&summary)?;
        sets.push(read_series(&summary, &rows)?);
    }
    let series = pool(sets);
    if series.iter().all(|s| s.runs.is_empty()) {
        let first = sweeps.first().map(|d| Folder::new(d).summary());
        return Err(ReportError::NothingToFit(first.unwrap_or_default()));
    }
    let analysis = analyse(&series);
    std::fs::create_dir_all(out).map_err(FileError::at(out))?;
    write_text(&out.join("d_eff.csv"), &d_eff_csv(&series))?;
    write_text(&out.join("sigma_star.csv"), &sigma_star_csv(&analysis))?;
    let fit = serde_json::json!({
        "estimator": "zero of the least-squares line through mean D_eff of the first \
            4 fluid σ values (D_eff > 1e-4); 95 % bootstrap intervals over replicas \
            (residuals for one replica), 2000 resamples; law σ* = A (α+β)^b by least \
            squares in log–log",
        "sweeps": sweeps.iter().map(|d| d.display().to_string()).collect::<Vec<_>>(),
        "transitions": analysis.transitions,
        "law": analysis.fit,
        "paper": {
            "prefactor": crate::paper::SIGMA_STAR_PREFACTOR,
            "exponent": crate::paper::SIGMA_STAR_EXPONENT,
            "sigma_star_at_2": crate::paper::SIGMA_STAR_AT_2,
        },
    });
    write_text(
        &out.join("fit.json"),
        &serde_json::to_string_pretty(&fit).expect("serialisable"),
    )?;
    let curves: Vec<DeffCurve> = series
        .iter()
        .zip(&analysis.transitions)
        .map(|(s, t)| DeffCurve {
            alpha_plus_beta: s.alpha_plus_beta,
            points: s
                .runs
                .iter()
                .map(|(sigma, v)| {
                    let (m, se) = mean_se(v);
                    (sigma.0, m, se)
                })
                .collect(),
            sigma_star: t.sigma_star,
        })
        .collect();
    png(&out.join("d_eff.png"), |p| deff_png(&curves, p))?;
    let law = analysis.fit.as_ref().map(|f| (f.prefactor, f.exponent));
    png(&out.join("d_eff_map.png"), |p| {
        deff_map_png(&curves, law, p)
    })?;
    Ok(analysis)
}

/// The scene of a simulation's state, its surfaces' features and its label,
/// and its height map at `path`, titled with its parameters, time and label.
pub fn classify_state(
    sim: &Simulation,
    path: &Path,
) -> Result<(Scene, Surfaces, Label), ReportError> {
    let scene = Scene::of_simulation(sim);
    let surfaces = Surfaces::of(&scene);
    let label = label(&surfaces);
    let title = format!(
        "σ = {}, β−α = {}, {}, t = {:.0}: {} ({:.2})",
        sim.params.sigma,
        // β − α from the derived α and β, rounded off their float error.
        ((sim.params.beta - sim.params.alpha) * 1e9).round() / 1e9,
        sim.params.strain.mode_name(),
        sim.time(),
        label.morphology,
        label.confidence
    );
    png(path, |p| height_png(&sim.tissue, &title, p))?;
    Ok((scene, surfaces, label))
}

/// Which grid points a montage shows, and the name of its files.
#[derive(Clone, Debug)]
pub struct MontageSelection {
    /// σ values to show (empty: all).
    pub sigma: Vec<f64>,
    /// β−α values to show (empty: all).
    pub beta_minus_alpha: Vec<f64>,
    /// File name before `-<mode>.png`.
    pub name: String,
    /// The replica shown (files of a replica other than 0 end in
    /// `-replica<k>.png`, beside the first replica's).
    pub replica: u32,
}

impl Default for MontageSelection {
    fn default() -> Self {
        Self {
            sigma: Vec::new(),
            beta_minus_alpha: Vec::new(),
            name: "montage".into(),
            replica: 0,
        }
    }
}

/// Height-map montages of the sweep in `dir`, one per strain mode and α+β:
/// `<name>-<mode>.png` (`<name>-<mode>-apb<α+β>.png` when α+β varies), σ
/// across and β−α down, the chosen replica of every selected grid point that
/// is done (a grid point not done yet, or whose final state is not here —
/// a fresh clone keeps no states — stays blank; a mode and α+β with no state
/// to show gets no file). Returns the files written and the runs passed over.
pub fn write_montages(dir: &Path, select: &MontageSelection) -> Result<Montages, ReportError> {
    let folder = Folder::new(dir);
    let summary = folder.summary();
    let rows = store::summary::read(&summary)?;
    let chosen = |values: &[f64], x: f64| values.is_empty() || values.contains(&x);
    let done = |r: &SummaryRow| r.outcome.status == RowStatus::Done;
    let mut groups: Vec<((String, f64), Vec<&SummaryRow>)> = Vec::new();
    for r in rows.iter().filter(|r| {
        r.run.replica == select.replica
            && chosen(&select.sigma, r.run.sigma)
            && chosen(&select.beta_minus_alpha, r.run.beta_minus_alpha)
    }) {
        let key = (r.run.strain_mode.clone(), r.run.alpha_plus_beta);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(r),
            None => groups.push((key, vec![r])),
        }
    }
    let mut apbs: Vec<f64> = groups.iter().map(|((_, a), _)| *a).collect();
    apbs.sort_by(f64::total_cmp);
    apbs.dedup();
    let several_apb = apbs.len() > 1;
    let mut written = Vec::new();
    let mut without_state = Vec::new();
    for ((mode, apb), members) in groups {
        // The grid of every selected point, done or not; panels for the done.
        let axis = |value: fn(&SummaryRow) -> f64| {
            let mut v: Vec<f64> = members.iter().map(|r| value(r)).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        };
        let sigmas = axis(|r| r.run.sigma);
        let differences = axis(|r| r.run.beta_minus_alpha);
        let place = |values: &[f64], x: f64| values.iter().position(|&v| v == x).unwrap_or(0);
        let mut states = Vec::new();
        for r in members.iter().filter(|r| done(r)) {
            let path = folder.run(&r.run.run_id).final_state();
            if !path.exists() {
                without_state.push(r.run.run_id.clone());
                continue;
            }
            let state = epimorph_core::state::SimState::load(&path)?;
            let label = r.label.label.map(|m| m.to_string()).unwrap_or_default();
            states.push((
                place(&differences, r.run.beta_minus_alpha),
                place(&sigmas, r.run.sigma),
                format!(
                    "σ = {}, β−α = {}: {label}",
                    r.run.sigma, r.run.beta_minus_alpha
                ),
                state.tissue,
            ));
        }
        if states.is_empty() {
            continue;
        }
        let panels: Vec<Panel> = states
            .iter()
            .map(|(row, column, title, tissue)| Panel {
                row: *row,
                column: *column,
                title: title.clone(),
                tissue,
            })
            .collect();
        let mut name = format!("{}-{mode}", select.name);
        if several_apb {
            name.push_str(&format!("-apb{apb}"));
        }
        if select.replica > 0 {
            name.push_str(&format!("-replica{}", select.replica));
        }
        let name = format!("{name}.png");
        let path = dir.join(name);
        png(&path, |p| {
            montage_png(&panels, differences.len(), sigmas.len(), p)
        })?;
        written.push(path);
    }
    Ok(Montages {
        written,
        without_state,
    })
}

/// What [`write_montages`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Montages {
    pub written: Vec<PathBuf>,
    /// Done runs of the selection whose final state is not in the folder,
    /// left blank.
    pub without_state: Vec<String>,
}

/// `dt_table.csv` of a sweep with a dt or dt_max axis, pooled with `with`
/// (run time against error), written to `out`; returns its text.
pub fn write_dt_table(dir: &Path, with: &[&Path], out: &Path) -> Result<String, ReportError> {
    let table = crate::accuracy::dt_table(dir, with)?;
    std::fs::create_dir_all(out).map_err(FileError::at(out))?;
    write_text(&out.join("dt_table.csv"), &table)?;
    let curves = error_against_cost(&table);
    if curves.iter().any(|c| !c.points.is_empty()) {
        let axes = Axes {
            title: "Run time against error (relative to the reference run)",
            x: "wall s per run",
            y: "relative error",
            x_from_zero: false,
            y_from_zero: false,
            log: true,
        };
        png(&out.join("dt_table.png"), |p| curves_png(&axes, &curves, p))?;
    }
    Ok(table)
}

/// Line-plot curves from (value, points) groups, labelled `name = value`.
fn labelled(name: &str, groups: &[crate::figures::GroupCurve]) -> Vec<Curve> {
    groups
        .iter()
        .map(|(v, points)| Curve {
            label: format!("{name} = {v}"),
            points: points.clone(),
            marks: Vec::new(),
        })
        .collect()
}

/// Fig. 2b of the sweep in `dir`: `delta_z.csv` (δz_a(t) per β−α, mean and sd
/// over the runs), `buckling.csv` (buckling times) and `delta_z.png`.
pub fn write_buckling(dir: &Path) -> Result<crate::figures::Buckling, ReportError> {
    let b = crate::figures::buckling(dir)?;
    write_text(&dir.join("delta_z.csv"), &b.curves_csv)?;
    write_text(&dir.join("buckling.csv"), &b.times_csv)?;
    if !b.curves.is_empty() {
        let mut curves = labelled("β−α", &b.curves);
        // About 25 error bars a curve: one per sample would hide the curves.
        for c in &mut curves {
            let stride = (c.points.len() / 25).max(1);
            for (i, p) in c.points.iter_mut().enumerate() {
                if i % stride != 0 {
                    p.2 = 0.0;
                }
            }
        }
        for (c, t) in curves.iter_mut().zip(&b.times) {
            c.marks = t.1.is_finite().then_some((t.1, 0.0)).into_iter().collect();
        }
        let axes = Axes {
            title: "δz_a(t), mean ± sd over runs (▲ mean buckling time)",
            x: "t",
            y: "δz_a",
            x_from_zero: true,
            y_from_zero: true,
            log: false,
        };
        png(&dir.join("delta_z.png"), |p| curves_png(&axes, &curves, p))?;
    }
    Ok(b)
}

/// Fig. 2c of the sweep in `dir`: `folds.csv` (folds across the compression
/// axis per β−α and T, mean and sd) and `folds.png`; returns the CSV text.
pub fn write_folds(dir: &Path) -> Result<String, ReportError> {
    let (csv, groups) = crate::figures::folds(dir)?;
    write_text(&dir.join("folds.csv"), &csv)?;
    if !groups.is_empty() {
        let axes = Axes {
            title: "Number of folds against the compression time (mean ± sd)",
            x: "T",
            y: "folds",
            x_from_zero: true,
            y_from_zero: true,
            log: false,
        };
        let curves = labelled("β−α", &groups);
        png(&dir.join("folds.png"), |p| curves_png(&axes, &curves, p))?;
    }
    Ok(csv)
}

/// Fig. 3b and Fig. 1h of the sweep in `dir`: `height_profile.csv`,
/// `height_profile_summary.csv`, and `thickness_profile.png` (ρ against
/// apical height) and `polygon_profile.png` (pentagon and heptagon fractions
/// against apical height), one curve per grid point; returns the summary.
pub fn write_profiles(dir: &Path) -> Result<String, ReportError> {
    let profiles = crate::figures::height_profiles(dir)?;
    write_text(
        &dir.join("height_profile.csv"),
        &crate::figures::profiles_csv(&profiles),
    )?;
    let summary = crate::figures::profiles_summary_csv(&profiles);
    write_text(&dir.join("height_profile_summary.csv"), &summary)?;
    if profiles.is_empty() {
        return Ok(summary);
    }
    // One curve of a class statistic against the classes' mean height.
    let curve = |what: &str, p: &crate::figures::Profile, f: fn(&ProfileClass) -> f64| Curve {
        label: format!(
            "{what}{}, σ = {}, β−α = {} ({})",
            p.strain_mode, p.sigma, p.beta_minus_alpha, p.label
        ),
        points: p.classes.iter().map(|c| (c.z, f(c), 0.0)).collect(),
        marks: Vec::new(),
    };
    let thickness: Vec<Curve> = profiles.iter().map(|p| curve("", p, |c| c.rho)).collect();
    let axes = Axes {
        title: "Thickness modulation ρ = (h − h0)/h0 by apical height (tenths of the cells)",
        x: "apical height z − mean z",
        y: "ρ",
        x_from_zero: false,
        y_from_zero: false,
        log: false,
    };
    png(&dir.join("thickness_profile.png"), |p| {
        curves_png(&axes, &thickness, p)
    })?;
    let polygons: Vec<Curve> = profiles
        .iter()
        .flat_map(|p| {
            [
                curve("pentagons, ", p, |c| c.pentagons),
                curve("heptagons, ", p, |c| c.heptagons),
            ]
        })
        .collect();
    let axes = Axes {
        title: "Pentagon and heptagon fractions by apical height (tenths of the cells)",
        x: "apical height z − mean z",
        y: "fraction of cells",
        x_from_zero: false,
        y_from_zero: true,
        log: false,
    };
    png(&dir.join("polygon_profile.png"), |p| {
        curves_png(&axes, &polygons, p)
    })?;
    Ok(summary)
}

/// The morphology series of the sweep in `dir` (runs with a `morphology.csv`):
/// `morphology_series.csv` and one `morphology-<run_id>.png` per run; returns
/// how many runs had one.
pub fn write_series(dir: &Path) -> Result<usize, ReportError> {
    let series = crate::figures::morphology_series(dir)?;
    write_text(
        &dir.join("morphology_series.csv"),
        &crate::figures::series_csv(&series),
    )?;
    for s in &series {
        let path = dir.join(format!("morphology-{}.png", s.run_id));
        png(&path, |p| crate::plot::series_png(s, p))?;
    }
    Ok(series.len())
}

/// The curves of `dt_table.png` from the text of `dt_table.csv`: per
/// observable with errors, (wall s, relative error) of the fixed-step and of
/// the step-controlled settings.
fn error_against_cost(table: &str) -> Vec<Curve> {
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(wall), Some(dt_max)) = (col("wall_s"), col("dt_max")) else {
        return Vec::new();
    };
    let mut curves = Vec::new();
    for (observable, name) in [
        ("buckling_time_rel_error", "buckling time"),
        ("t1_rel_error", "T1 count"),
        ("d_eff_rel_error", "D_eff"),
    ] {
        let Some(c) = col(observable) else { continue };
        for (controlled, kind) in [(false, "fixed dt"), (true, "step control")] {
            let mut points: Vec<(f64, f64, f64)> = rows
                .iter()
                .filter(|r| r.get(dt_max).is_some_and(|v| v.is_empty() != controlled))
                .filter_map(|r| Some((r.get(wall)?.parse().ok()?, r.get(c)?.parse().ok()?, 0.0)))
                .collect();
            points.sort_by(|a: &(f64, f64, f64), b| a.0.total_cmp(&b.0));
            if points.iter().any(|p| p.1 > 0.0) {
                curves.push(Curve {
                    label: format!("{name}, {kind}"),
                    points,
                    marks: Vec::new(),
                });
            }
        }
    }
    curves
}
