//! The `classify` command line: its arguments and what each command does
//! (the binary's `main` calls [`main`]).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::features::Surfaces;
use crate::field::Scene;
use crate::frames::{MovieOptions, write_movie, write_paraview};
use crate::labels::label;
use crate::plot::SigmaStarLine;
use crate::report::{
    MontageSelection, classify_state, write_buckling, write_diagram, write_dt_table, write_folds,
    write_montages, write_profiles, write_series, write_sigma_star,
};
use crate::store::Folder;
use crate::store::lock::FolderLock;
use crate::vtk::{Encoding, vtp};
use crate::{errln, exit, out, outln};
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use epimorph_core::state::{SimState, write_atomic};

#[derive(Parser)]
#[command(
    version,
    about = "Morphology labels, state diagrams and the σ* fit of epimorph results"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// State diagram of a sweep: RESULTS_DIR/diagram.csv and diagram.png.
    Diagram {
        results_dir: PathBuf,
        /// σ* to draw; default: the law of a σ* analysis's fit.json at α+β = 2,
        /// if `--fit` names one, else the paper's 0.165.
        #[arg(long)]
        sigma_star: Option<f64>,
        /// A fit.json written by `classify sigma-star`.
        #[arg(long)]
        fit: Option<PathBuf>,
    },
    /// Run time against error of a sweep with a dt or dt_max axis:
    /// RESULTS_DIR/dt_table.csv (or OUT/dt_table.csv).
    DtTable {
        results_dir: PathBuf,
        /// Further sweeps of the same runs (same seeds) at other settings, e.g.
        /// the fixed-dt reference of a step-control sweep.
        #[arg(long = "with")]
        with: Vec<PathBuf>,
        /// Where the table goes (default: RESULTS_DIR).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Fig. 2b: δz_a(t) of the σ = 0 runs averaged over replicas per β−α, and
    /// buckling times: RESULTS_DIR/delta_z.csv, buckling.csv, delta_z.png.
    Buckling { results_dir: PathBuf },
    /// Fig. 2c: folds across the compression axis against T per β−α:
    /// RESULTS_DIR/folds.csv, folds.png.
    Folds { results_dir: PathBuf },
    /// Fig. 3b and 1h: thickness modulation and pentagon/heptagon fractions by
    /// apical height: RESULTS_DIR/height_profile.csv,
    /// height_profile_summary.csv, thickness_profile.png, polygon_profile.png.
    Profiles { results_dir: PathBuf },
    /// Morphology series of a sweep's runs with `morphology_every`:
    /// RESULTS_DIR/morphology_series.csv and morphology-<run_id>.png.
    Series { results_dir: PathBuf },
    /// Height-map montages of a sweep (σ across, β−α down, blank where a grid
    /// point is not done yet): `<name>-<mode>.png`.
    Montage {
        results_dir: PathBuf,
        /// Only these σ, comma-separated (default: all).
        #[arg(long, value_delimiter = ',')]
        sigma: Vec<f64>,
        /// Only these β−α, comma-separated (default: all).
        #[arg(long, value_delimiter = ',')]
        beta_minus_alpha: Vec<f64>,
        /// File name before `-<mode>.png`.
        #[arg(long, default_value = "montage")]
        name: String,
        /// The replica to show; files of a replica other than 0 end in
        /// `-replica<k>.png`.
        #[arg(long, default_value_t = 0)]
        replica: u32,
    },
    /// σ* from a σ*-protocol sweep: d_eff.csv, sigma_star.csv, fit.json, d_eff.png
    /// (and d_eff_map.png), written to RESULTS_DIR.
    SigmaStar {
        results_dir: PathBuf,
        /// Further sweeps of the same protocol and patch size (e.g. finer σ near
        /// the transition), pooled with RESULTS_DIR's runs.
        #[arg(long = "with")]
        with: Vec<PathBuf>,
        /// Where the analysis goes (default: RESULTS_DIR).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Labels of a sweep's finished runs redone under the current rules, from
    /// the features in RESULTS_DIR/runs/*/status.json and summary.csv (no
    /// states needed); then `classify diagram` redraws the diagram.
    Relabel { results_dir: PathBuf },
    /// The long tables: every run's time series and morphology series stacked
    /// under its id and parameters, RESULTS_DIR/timeseries_all.csv and
    /// morphology_all.csv (a sweep writes them at its end too).
    Collect { results_dir: PathBuf },
    /// Features and label of one state file, as JSON on standard output.
    Label { state: PathBuf },
    /// Apical height map of one state file, titled with its label.
    Picture {
        state: PathBuf,
        #[arg(short, long, default_value = "height.png")]
        output: PathBuf,
    },
    /// ParaView export: of one state file, a .vtp (OUTPUT); of a run folder,
    /// RUN_DIR/paraview/tT.vtp for each saved state and run.pvd over them.
    Vtk {
        /// A state file, or a run folder (results/NAME/runs/ID).
        path: PathBuf,
        /// The .vtp of a state file.
        #[arg(short, long, default_value = "tissue.vtp")]
        output: PathBuf,
        /// Decimal text instead of compressed binary (larger; for reading by eye).
        #[arg(long)]
        ascii: bool,
    },
    /// A run's movie from its saved states (set `morphology_every` in the plan
    /// for frames): RUN_DIR/movie/frame-NNN.png and RUN_DIR/movie.gif.
    Movie {
        run_dir: PathBuf,
        /// Frame height in pixels (the width follows the box's shape).
        #[arg(long, default_value_t = 400)]
        height: u32,
        /// Seconds each frame is shown.
        #[arg(long, default_value_t = 0.25)]
        frame_s: f64,
    },
}

/// Takes the lock of the results folder `dir` that a command writes into
/// (waiting for another writer of its tables to end) and says which of its
/// runs are in progress: they stand pending in what it writes. `None` where
/// `dir` is not a folder (the command says what it is).
fn writing_into(dir: &Path) -> Result<Option<FolderLock>> {
    if !dir.is_dir() {
        return Ok(None);
    }
    let lock = FolderLock::take(dir)?;
    if let Some(note) = Folder::new(dir).in_progress_note()? {
        errln!("classify: {note}");
    }
    Ok(Some(lock))
}

fn load(path: &Path) -> Result<SimState> {
    Ok(SimState::load(path)?)
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Diagram {
            results_dir,
            sigma_star,
            fit,
        } => {
            let line = match (sigma_star, fit) {
                (Some(value), _) => SigmaStarLine {
                    value,
                    source: "--sigma-star".into(),
                },
                (None, Some(f)) => SigmaStarLine::from_fit(&f).map_err(anyhow::Error::msg)?,
                (None, None) => SigmaStarLine::paper(),
            };
            let _lock = writing_into(&results_dir)?;
            let drawn = write_diagram(&results_dir, Some(&line))?;
            for warning in &drawn.warnings {
                errln!("classify: {warning}");
            }
            out!("{}", drawn.text);
            let folder = Folder::new(&results_dir);
            outln!(
                "{} grid points → {}, {}",
                drawn.points.len(),
                folder.diagram_csv().display(),
                folder.diagram_png().display()
            );
        }
        Command::DtTable {
            results_dir,
            with,
            out,
        } => {
            let with: Vec<&std::path::Path> = with.iter().map(PathBuf::as_path).collect();
            let out = out.unwrap_or_else(|| results_dir.clone());
            let _lock = writing_into(&out)?;
            out!("{}", write_dt_table(&results_dir, &with, &out)?);
        }
        Command::Buckling { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            let b = write_buckling(&results_dir)?;
            out!("{}", b.times_csv);
        }
        Command::Folds { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            out!("{}", write_folds(&results_dir)?);
        }
        Command::Profiles { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            out!("{}", write_profiles(&results_dir)?);
        }
        Command::Series { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            let n = write_series(&results_dir)?;
            outln!(
                "{n} morphology series: {}",
                results_dir.join("morphology_series.csv").display()
            );
        }
        Command::Montage {
            results_dir,
            sigma,
            beta_minus_alpha,
            name,
            replica,
        } => {
            let select = MontageSelection {
                sigma,
                beta_minus_alpha,
                name,
                replica,
            };
            let _lock = writing_into(&results_dir)?;
            let m = write_montages(&results_dir, &select)?;
            if !m.without_state.is_empty() {
                errln!(
                    "classify: warning: {} done runs have no final.state.json here (states are not kept in git); their panels are blank",
                    m.without_state.len()
                );
            }
            for path in m.written {
                outln!("wrote {}", path.display());
            }
        }
        Command::SigmaStar {
            results_dir,
            with,
            out,
        } => {
            let out = out.unwrap_or_else(|| results_dir.clone());
            let _lock = writing_into(&out)?;
            let sweeps: Vec<PathBuf> = std::iter::once(results_dir).chain(with).collect();
            let a = write_sigma_star(&sweeps, &out)?;
            out!("{}", a.text());
        }
        Command::Relabel { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            let r = crate::relabel::relabel(&results_dir)?;
            for warning in &r.warnings {
                errln!("classify: {warning}");
            }
            outln!(
                "{}: {} summary rows and {} run statuses relabelled (rules version {})",
                results_dir.display(),
                r.summary_rows,
                r.statuses,
                crate::labels::RULES_VERSION
            );
            for c in &r.changes {
                outln!("run {}: {} → {}", c.run_id, c.from, c.to);
            }
            if r.series_rows > 0 {
                outln!(
                    "morphology series: {} rows relabelled, {} changed",
                    r.series_rows,
                    r.series_changes
                );
            }
        }
        Command::Collect { results_dir } => {
            let _lock = writing_into(&results_dir)?;
            let folder = Folder::new(&results_dir);
            let c = crate::store::long::collect(&folder)?;
            if let Some(w) = crate::store::reconcile::incomplete_warning(&c.incomplete) {
                errln!("classify: {w}");
            }
            outln!(
                "{}: {} runs, {} rows",
                c.timeseries.display(),
                c.timeseries_runs,
                c.timeseries_rows
            );
            match &c.morphology {
                Some(m) => outln!(
                    "{}: {} runs, {} rows",
                    m.display(),
                    c.morphology_runs,
                    c.morphology_rows
                ),
                None => outln!("no run has a morphology series (`morphology_every`)"),
            }
        }
        Command::Label { state } => {
            let sim = load(&state)?
                .into_simulation()
                .with_context(|| format!("{}", state.display()))?;
            let s = Surfaces::of(&Scene::of_simulation(&sim));
            let out = serde_json::json!({
                "label": label(&s),
                "features": s.apical,
                "basal_features": s.basal,
            });
            outln!("{}", serde_json::to_string_pretty(&out)?);
        }
        Command::Picture { state, output } => {
            let sim = load(&state)?
                .into_simulation()
                .with_context(|| format!("{}", state.display()))?;
            let (_, _, l) = classify_state(&sim, &output)?;
            outln!(
                "{}: {} ({:.2})",
                output.display(),
                l.morphology,
                l.confidence
            );
        }
        Command::Vtk {
            path,
            output,
            ascii,
        } => {
            let encoding = if ascii {
                Encoding::Ascii
            } else {
                Encoding::Binary
            };
            if path.is_dir() {
                let w = write_paraview(&path, encoding)?;
                outln!(
                    "{}: {} states ({})",
                    w.path.display(),
                    w.frames,
                    w.folder.display()
                );
            } else {
                let s = load(&path)?;
                let doc = vtp(&s.tissue, s.params.alpha_plus_beta(), encoding);
                write_atomic(&output, doc.as_bytes())?;
            }
        }
        Command::Movie {
            run_dir,
            height,
            frame_s,
        } => {
            if !(frame_s.is_finite() && (0.01..=600.0).contains(&frame_s)) {
                anyhow::bail!("--frame-s: expected seconds between 0.01 and 600; got {frame_s}");
            }
            if !(160..=4000).contains(&height) {
                anyhow::bail!("--height: expected pixels between 160 and 4000; got {height}");
            }
            let opts = MovieOptions {
                height,
                delay_cs: (frame_s * 100.0).round() as u16,
            };
            let w = write_movie(&run_dir, &opts)?;
            outln!(
                "{}: {} frames ({})",
                w.path.display(),
                w.frames,
                w.folder.display()
            );
        }
    }
    Ok(())
}

/// The `classify` binary: its arguments parsed and run, its error printed
/// once, and the exit code of the exit-code table.
pub fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            errln!("classify: {}", crate::error_text(e.as_ref()));
            ExitCode::from(exit::code_of(e.as_ref()))
        }
    }
}
