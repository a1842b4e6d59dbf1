//! `sweep`: run a plan of epimorph simulations, resumably; inspect states.
//!
//! Exit codes: 0 all runs done; 1 some runs failed or are pending (left to
//! other sweeps), or an error while running; 2 bad input (plan, arguments, a
//! file of the results folder or a state that does not read); 130
//! interrupted (checkpoints written). Every error is printed once, naming
//! its file.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context;
use clap::{Parser, Subcommand};
use epimorph_classify::store::Folder;
use epimorph_core::state::SimState;
use epimorph_sweep::executor::{
    Options, Standing, SweepError, expected_s, standing_of, summary_records, sweep, write_summary,
};
use epimorph_sweep::expand::{Only, Run, expand, fnv1a, runs};
use epimorph_sweep::inspect::Inspection;
use epimorph_sweep::plan::{Plan, PlanError};
use epimorph_sweep::schedule::{Pace, lower_bound_s};
use epimorph_sweep::slurm;

#[derive(Parser)]
#[command(
    version,
    about = "Simulate compressed active epithelial monolayers",
    args_conflicts_with_subcommands = true
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// The plan to run (TOML).
    plan: Option<PathBuf>,
    /// List the runs and their estimated cost; run nothing.
    #[arg(long)]
    dry_run: bool,
    /// Runs side by side (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Threads inside each run (default 1); the results are the same on any
    /// count, the speed-up depends on the machine (docs/performance-log.md).
    #[arg(long, default_value_t = 1)]
    threads_per_run: usize,
    /// Results folder (default: results/PLAN_NAME).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue in a folder whose stored plan differs from this one.
    #[arg(long)]
    force: bool,
    /// Run only shard I of N (`I/N`, I from 0); Slurm's array variables set it.
    #[arg(long)]
    shard: Option<String>,
    /// Run only the runs with KEY=VALUE, or any of KEY=V1,V2,… (repeatable,
    /// all must hold; keys: sigma, beta_minus_alpha, alpha_plus_beta,
    /// duration, replica, strain), e.g. `--only sigma=0` for a plan's solid
    /// runs first, `--only sigma=0,0.15,0.2` for three of its columns.
    #[arg(long)]
    only: Vec<Only>,
    /// Run the failed runs (of those selected) again from their last
    /// checkpoint, e.g. after a fix of what failed them; each earlier failed
    /// status is kept as `status.failed.json`.
    #[arg(long)]
    retry_failed: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Print a state's energies, volumes, heights, largest force and box as JSON.
    Inspect {
        /// A state file written by a run (e.g. final.state.json).
        state: PathBuf,
    },
    /// Largest vertex distance between two states of one tissue (same topology),
    /// e.g. a run against a reference run at a smaller dt.
    Compare { state: PathBuf, reference: PathBuf },
    /// Rewrite a results folder's summary.csv from its runs (after the shards of
    /// a Slurm array); exit 1 if runs failed or are still pending.
    Merge {
        /// The results folder (holding plan.toml and runs/).
        dir: PathBuf,
        /// First recompute every done run's features, label and height map
        /// from its final state (after a change of the classification rules).
        #[arg(long)]
        relabel: bool,
    },
    /// Write Slurm batch scripts that run a plan as a job array and merge it.
    Slurm {
        plan: PathBuf,
        /// Array tasks (shards).
        #[arg(long, default_value_t = 4)]
        tasks: u64,
        /// CPUs per task (runs in parallel within a task).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: u64,
        #[arg(long)]
        partition: Option<String>,
        /// Wall-time limit per task, as Slurm takes it (e.g. 1-00:00:00).
        #[arg(long)]
        time: Option<String>,
        /// Memory per task, as Slurm takes it (e.g. 4G).
        #[arg(long)]
        mem: Option<String>,
        #[arg(long)]
        account: Option<String>,
        /// A further `#SBATCH` option for both scripts (repeatable), e.g.
        /// `--sbatch=--qos=long`.
        #[arg(long, allow_hyphen_values = true)]
        sbatch: Vec<String>,
        /// Results folder (default: results/PLAN_NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write the scripts for a folder whose stored plan differs.
        #[arg(long)]
        force: bool,
    },
}

static STOP: AtomicBool = AtomicBool::new(false);

/// Bad arguments: exit 2, like a bad plan.
#[derive(Debug, thiserror::Error)]
#[error("{0:#}")]
struct BadInput(anyhow::Error);

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", epimorph_classify::error_text(e.as_ref()));
            ExitCode::from(if is_bad_input(&e) { 2 } else { 1 })
        }
    }
}

/// Whether an error is the input's: the plan, the arguments, or a file of
/// the results folder that does not read (exit 2; else 1).
fn is_bad_input(e: &anyhow::Error) -> bool {
    use epimorph_classify::store::StoreError;
    use epimorph_sweep::runner::RunError;
    let store = |s: &StoreError| {
        matches!(
            s,
            StoreError::Corrupt { .. } | StoreError::Csv { .. } | StoreError::Inconsistent { .. }
        )
    };
    e.downcast_ref::<PlanError>().is_some()
        || e.downcast_ref::<BadInput>().is_some()
        || e.downcast_ref::<StoreError>().is_some_and(store)
        || match e.downcast_ref::<SweepError>() {
            Some(SweepError::PlanMismatch(_)) => true,
            Some(SweepError::Store(s) | SweepError::Run(RunError::Store(s))) => store(s),
            _ => false,
        }
}

fn shard_of(arg: Option<&str>) -> anyhow::Result<Option<(u64, u64)>> {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let parsed = match arg {
        Some(s) => {
            let (i, n) = s.split_once('/').context("--shard takes I/N, e.g. 0/4")?;
            Some((i.trim().parse()?, n.trim().parse()?))
        }
        None => match (env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_COUNT")) {
            (Some(i), Some(n)) => Some((i, n)),
            _ => None,
        },
    };
    if let Some((i, n)) = parsed {
        anyhow::ensure!(n > 0 && i < n, "shard {i}/{n}: need 0 ≤ I < N");
    }
    Ok(parsed)
}

/// Writes the labelled state diagram of the results in `folder` and prints it.
fn report_diagram(folder: &Folder) -> anyhow::Result<()> {
    let paper = epimorph_classify::plot::SigmaStarLine::paper();
    let drawn = match epimorph_classify::report::write_diagram(folder.root(), Some(&paper)) {
        Err(e @ epimorph_classify::report::ReportError::NothingToDraw(_)) => {
            eprintln!("{e}");
            return Ok(());
        }
        drawn => drawn?,
    };
    if let Some(why) = &drawn.rebuilt {
        eprintln!("warning: summary.csv {why}; rebuilt it from the run folders");
    }
    println!(
        "\nState diagram (majority label per grid point):\n\n{}",
        drawn.text
    );
    println!(
        "wrote {} and {}",
        folder.diagram_csv().display(),
        folder.diagram_png().display()
    );
    Ok(())
}

fn run() -> anyhow::Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Compare { state, reference }) => {
            let load = |p: &Path| SimState::load(p).map_err(|e| BadInput(e.into()));
            let (a, b) = (load(&state)?, load(&reference)?);
            let d = epimorph_core::observe::max_vertex_deviation(&a.tissue, &b.tissue)
                .with_context(|| {
                    format!(
                        "{} and {}: different topologies; the vertices do not correspond",
                        state.display(),
                        reference.display()
                    )
                })?;
            println!("{d:e}");
            return Ok(ExitCode::SUCCESS);
        }
        Some(Command::Inspect { state }) => {
            let loaded = SimState::load(&state).map_err(|e| BadInput(e.into()))?;
            let inspection =
                Inspection::of(loaded).with_context(|| format!("{}", state.display()))?;
            println!("{}", serde_json::to_string_pretty(&inspection)?);
            return Ok(ExitCode::SUCCESS);
        }
        Some(Command::Merge { dir, relabel }) => {
            let folder = Folder::new(dir);
            let plan = Plan::load(&folder.plan())?;
            if relabel {
                let mut n = 0;
                for run in expand(&plan).map_err(|m| anyhow::anyhow!(m))? {
                    n += epimorph_sweep::runner::relabel(&folder.run(&run.id))? as usize;
                }
                eprintln!("relabelled {n} runs");
            }
            let t = write_summary(&plan, &folder)?;
            report_diagram(&folder)?;
            eprintln!(
                "{}: {} done, {} failed, {} pending; wrote {}",
                plan.name,
                t.done,
                t.failed,
                t.interrupted,
                folder.summary().display()
            );
            return Ok(if t.failed + t.interrupted > 0 {
                ExitCode::from(1)
            } else {
                ExitCode::SUCCESS
            });
        }
        Some(Command::Slurm {
            plan,
            tasks,
            cpus_per_task,
            partition,
            time,
            mem,
            account,
            sbatch,
            out,
            force,
        }) => {
            let loaded = Plan::load(&plan)?;
            let folder =
                Folder::new(out.unwrap_or_else(|| Path::new("results").join(&loaded.name)));
            let spec = slurm::ArraySpec {
                tasks,
                cpus_per_task,
                partition: partition.as_deref(),
                time: time.as_deref(),
                mem: mem.as_deref(),
                account: account.as_deref(),
                extra: &sbatch,
            };
            spec.head().map_err(BadInput)?;
            epimorph_sweep::executor::keep_plan(&loaded, &folder, force)?;
            let scripts = slurm::write_scripts(&folder, &spec)?;
            println!("{}", scripts.submit);
            return Ok(ExitCode::SUCCESS);
        }
        None => {}
    }
    let Some(plan_path) = cli.plan else {
        return Err(BadInput(anyhow::anyhow!(
            "give a plan file (e.g. `sweep sweeps/quickstart.toml`), or a subcommand; see --help"
        ))
        .into());
    };
    let plan = Plan::load(&plan_path)?;
    let shard = shard_of(cli.shard.as_deref()).map_err(BadInput)?;
    let in_shard = |r: &Run| shard.is_none_or(|(i, n)| fnv1a(r.id.as_bytes()) % n == i);
    let only = |r: &Run| cli.only.iter().all(|o| o.matches(r));
    let out = Folder::new(
        cli.out
            .clone()
            .unwrap_or_else(|| Path::new("results").join(&plan.name)),
    );
    let no_run_meets_only = || PlanError {
        path: plan_path.clone(),
        line: None,
        key: "--only".into(),
        message: "--only: no run of this plan meets every condition".into(),
    };
    if cli.dry_run {
        let n = print_dry_run(&plan, |r| only(r) && in_shard(r), &out)?;
        if n == 0 && !cli.only.is_empty() && shard.is_none() {
            return Err(no_run_meets_only().into());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut n_chosen = 0;
    let mut selected = Vec::new();
    for run in runs(&plan) {
        let run = run.map_err(|message| PlanError {
            path: plan_path.clone(),
            line: None,
            key: String::new(),
            message,
        })?;
        if only(&run) {
            n_chosen += 1;
            if in_shard(&run) {
                selected.push(run);
            }
        }
    }
    if !cli.only.is_empty() && n_chosen == 0 {
        return Err(no_run_meets_only().into());
    }
    // Equal runs (the same id) are one run.
    let mut seen = std::collections::HashSet::new();
    let runs: Vec<Run> = selected
        .into_iter()
        .filter(|r| seen.insert(r.id.clone()))
        .collect();
    if let Some((i, n)) = shard
        && runs.is_empty()
    {
        eprintln!(
            "{}: shard {i}/{n} has none of the plan's {n_chosen} runs; nothing to do",
            plan.name
        );
        return Ok(ExitCode::SUCCESS);
    }
    let threads = cli
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 || cli.threads_per_run == 0 {
        return Err(BadInput(anyhow::anyhow!(
            "--threads and --threads-per-run: expected at least 1"
        ))
        .into());
    }
    ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::SeqCst) {
            eprintln!("second interrupt: exiting without waiting for checkpoints");
            std::process::exit(130);
        }
        eprintln!("interrupt: writing checkpoints of the active runs, then exiting");
    })
    .context("installing the interrupt handler")?;
    let tally = sweep(
        &plan,
        &runs,
        &out,
        &Options {
            threads_per_run: cli.threads_per_run,
            retry_failed: cli.retry_failed,
            ..Options::new(threads, cli.force, shard)
        },
        &STOP,
    )?;
    // A shard writes no shared table: `sweep merge` draws the diagram.
    if tally.interrupted == 0 && shard.is_none() {
        report_diagram(&out)?;
    }
    eprintln!(
        "{}: {} done, {} failed, {} interrupted, {} left to other sweeps; results in {}",
        plan.name,
        tally.done,
        tally.failed,
        tally.interrupted,
        tally.elsewhere,
        out.root().display()
    );
    Ok(if tally.interrupted > 0 {
        ExitCode::from(130)
    } else if tally.elsewhere > 0 {
        eprintln!(
            "error: {} runs are being run by other sweeps; `sweep merge` once they end",
            tally.elsewhere
        );
        ExitCode::from(1)
    } else if tally.failed > 0 {
        eprintln!(
            "error: {} of {} runs failed (see summary.csv)",
            tally.failed,
            runs.len()
        );
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Writes the dry-run table to stdout: the runs `chosen` of the plan with
/// their a-priori cost and, where `folder` holds results of the plan, where
/// each stands (done, failed, at its checkpoint's time, pending), the cost
/// still to come, and what that comes to at the pace of the plan's done runs
/// there. The runs are made, looked up and written one at a time, so that a
/// plan of 10⁶ runs lists in seconds in the memory of its grid points. A
/// reader that closes the pipe early (`sweep PLAN --dry-run | head`) ends it
/// quietly. Returns the number of runs listed.
fn print_dry_run(
    plan: &Plan,
    chosen: impl Fn(&Run) -> bool,
    folder: &Folder,
) -> anyhow::Result<usize> {
    use std::io::Write as _;
    let existing = folder.run_ids();
    let records = summary_records(folder)?;
    let present: Vec<Run> = runs(plan)
        .filter_map(Result::ok)
        .filter(|r| existing.contains(&r.id))
        .collect();
    let pace = Pace::of_folder(folder, &present);
    drop(present);
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let listed = (|| -> std::io::Result<usize> {
        writeln!(out, "plan {}", plan.name)?;
        if plan.points().iter().any(|p| p.dt_max.is_some()) {
            writeln!(
                out,
                "(step control: steps and cost are lower bounds, every step dt_max long)"
            )?;
        }
        writeln!(
            out,
            "run_id\treplica\tseed\talpha_plus_beta\tbeta_minus_alpha\tsigma\tstrain\tT\tt_end\tsteps\test_cpu_s\texpected_left_s\tstatus"
        )?;
        let (mut n, mut total, mut remaining, mut paced_s) = (0, 0.0, 0.0, 0.0);
        for run in runs(plan) {
            let r = run.map_err(std::io::Error::other)?;
            if !chosen(&r) {
                continue;
            }
            let standing =
                standing_of(folder, &r, &records, &existing).map_err(std::io::Error::other)?;
            let expected = expected_s(std::slice::from_ref(&r), &[standing], &pace)[0];
            let cost = lower_bound_s(&r, r.params.t_start);
            let (status, left) = match standing {
                Standing::Done => ("done".to_string(), 0.0),
                Standing::Failed => ("failed".to_string(), 0.0),
                Standing::At(t) => (format!("at t = {t}"), lower_bound_s(&r, t)),
                Standing::Pending => ("pending".to_string(), cost),
            };
            n += 1;
            total += cost;
            remaining += left;
            paced_s += expected;
            writeln!(
                out,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.0}\t{expected:.0}\t{status}",
                r.id,
                r.replica,
                r.seed,
                r.alpha_plus_beta,
                r.beta_minus_alpha,
                r.params.sigma,
                r.strain_mode,
                r.duration.map(|d| d.to_string()).unwrap_or_default(),
                r.t_end,
                r.steps(),
                cost
            )?;
        }
        writeln!(
            out,
            "{n} runs: estimated total {:.0} CPU s ({:.1} CPU h); still to run in {}: {:.0} CPU s ({:.1} CPU h)",
            total,
            total / 3600.0,
            folder.root().display(),
            remaining,
            remaining / 3600.0
        )?;
        if pace.runs() > 0 {
            writeln!(
                out,
                "at the pace of its {} done runs there: {paced_s:.0} s ({:.1} h) on one worker",
                pace.runs(),
                paced_s / 3600.0
            )?;
        }
        out.flush()?;
        Ok(n)
    })();
    match listed {
        Ok(n) => Ok(n),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(0),
        Err(e) => Err(e).context("writing the dry run to stdout"),
    }
}
