//! Runs a plan's runs across worker threads into one results folder: a lock,
//! the resolved plan and manifest, progress, and `summary.csv` rewritten
//! atomically after every finished run. With `threads_per_run` > 1 each run
//! steps on a rayon pool of that many threads (see `epimorph_core::par`: the
//! results do not depend on it).

use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use epimorph_classify::features::COLUMNS;
use epimorph_classify::phase::COLUMNS as PHASE_COLUMNS;
use epimorph_core::state::write_atomic;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::expand::{RUN_FORMAT, Run};
use crate::plan::Plan;
use crate::runner::{Ended, RunError, Status, execute_run, finished_status};
use crate::schedule::{Pace, longest_first, lower_bound_s};

#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error(
        "{0} is being written by another sweep (process {1}); wait for it or remove the stale lock file"
    )]
    Locked(PathBuf, String),
    #[error(
        "{0} holds results of a different plan (its plan.toml differs from this one); use another --out, or --force to continue anyway"
    )]
    PlanMismatch(PathBuf),
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Run(#[from] RunError),
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io {
        path: path.into(),
        source,
    }
}

/// Holds `DIR/.lock` while alive.
pub struct Lock(PathBuf);

impl Lock {
    /// Takes the folder's lock (`.lock`, or `.lock.shard-I` for shard I, so that
    /// the shards of a Slurm array can share one folder).
    pub fn acquire(dir: &Path, shard: Option<(u64, u64)>) -> Result<Lock, SweepError> {
        let path = dir.join(match shard {
            None => ".lock".to_string(),
            Some((i, _)) => format!(".lock.shard-{i}"),
        });
        for _ in 0..2 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    writeln!(f, "{}", std::process::id()).map_err(io(&path))?;
                    return Ok(Lock(path));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = std::fs::read_to_string(&path)
                        .unwrap_or_default()
                        .trim()
                        .to_string();
                    let alive = holder
                        .parse::<u32>()
                        .is_ok_and(|pid| Path::new(&format!("/proc/{pid}")).exists());
                    if alive {
                        return Err(SweepError::Locked(dir.into(), holder));
                    }
                    // The holder is gone (killed): the lock is stale.
                    std::fs::remove_file(&path).map_err(io(&path))?;
                }
                Err(e) => return Err(io(&path)(e)),
            }
        }
        Err(SweepError::Locked(dir.into(), "unknown".into()))
    }
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

#[derive(Serialize)]
struct Manifest<'a> {
    epimorph_version: &'a str,
    run_format: u32,
    plan: &'a str,
    git_commit: Option<String>,
    host: Option<String>,
    started_unix_s: u64,
    finished_unix_s: Option<u64>,
    threads: usize,
    /// Threads inside each run.
    threads_per_run: usize,
    runs: usize,
}

fn unix_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The counts a sweep ends with (for a summary, `interrupted` counts the runs
/// still pending).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Tally {
    pub done: usize,
    pub failed: usize,
    pub interrupted: usize,
}

/// Options of one sweep invocation.
pub struct Options {
    /// Runs side by side.
    pub threads: usize,
    /// Threads inside each run.
    pub threads_per_run: usize,
    pub force: bool,
    /// Draw indicatif bars (when stderr is a terminal) rather than log lines.
    pub bars: bool,
    /// This invocation runs shard I of N.
    pub shard: Option<(u64, u64)>,
    /// Run failed runs again from their last checkpoint ([`RETRIED_STATUS`]).
    pub retry_failed: bool,
}

/// Where a failed run's status goes when `--retry-failed` runs it again: the
/// record of the earlier failure. A folder with it and no `status.json` holds
/// a run being retried, whatever `summary.csv` still says of it.
pub const RETRIED_STATUS: &str = "status.failed.json";

impl Options {
    pub fn new(threads: usize, force: bool, shard: Option<(u64, u64)>) -> Self {
        Self {
            threads,
            threads_per_run: 1,
            force,
            bars: std::io::stderr().is_terminal(),
            shard,
            retry_failed: false,
        }
    }
}

/// Runs `runs` (all of `plan`'s, or a shard of them) into `out`.
pub fn sweep(
    plan: &Plan,
    runs: &[Run],
    out: &Path,
    opts: &Options,
    stop: &AtomicBool,
) -> Result<Tally, SweepError> {
    std::fs::create_dir_all(out.join("runs")).map_err(io(out))?;
    let _lock = Lock::acquire(out, opts.shard)?;
    let plan_path = out.join("plan.toml");
    let text = plan.to_toml();
    match std::fs::read_to_string(&plan_path) {
        Ok(old) if old != text && !opts.force => return Err(SweepError::PlanMismatch(out.into())),
        Ok(old) if old == text => {}
        _ => write_atomic(&plan_path, text.as_bytes()).map_err(io(&plan_path))?,
    }
    if opts.retry_failed {
        for run in runs {
            let dir = out.join("runs").join(&run.id);
            if finished_status(&dir)?.is_some_and(|s| s.status == "failed") {
                let (from, to) = (dir.join("status.json"), dir.join(RETRIED_STATUS));
                std::fs::rename(&from, &to).map_err(io(&from))?;
            }
        }
    }
    let host = std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|h| h.trim().to_string());
    let mut manifest = Manifest {
        epimorph_version: env!("CARGO_PKG_VERSION"),
        run_format: RUN_FORMAT,
        plan: &plan.name,
        git_commit: git_commit(),
        host,
        started_unix_s: unix_now(),
        finished_unix_s: None,
        threads: opts.threads,
        threads_per_run: opts.threads_per_run.max(1),
        runs: runs.len(),
    };
    let records = summary_records(out);
    let unrecorded = |r: &Run| {
        let status = finished_status(&out.join("runs").join(&r.id));
        status.map_or(true, |s| s.is_none())
    };
    let pending = runs
        .iter()
        .filter(|r| unrecorded(r) && !records.contains_key(&r.id))
        .count();
    let workers = opts.threads.max(1).min(pending.max(1));
    let manifest_path = out.join(match opts.shard {
        None => "manifest.json".to_string(),
        Some((i, n)) => format!("manifest.shard-{i}-of-{n}.json"),
    });
    let write_manifest = |m: &Manifest| {
        write_atomic(
            &manifest_path,
            serde_json::to_string_pretty(m).unwrap().as_bytes(),
        )
        .map_err(io(&manifest_path))
    };
    write_manifest(&manifest)?;

    let bars = MultiProgress::new();
    let overall = if opts.bars {
        let b = bars.add(ProgressBar::new(runs.len() as u64));
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} runs  elapsed {elapsed}  eta {eta}")
                .unwrap(),
        );
        Some(b)
    } else {
        None
    };
    let summary_lock = Mutex::new(());
    let tally = Mutex::new(Tally::default());
    let begun = Instant::now();
    let work = |run: &Run| -> Result<(), SweepError> {
        let dir = out.join("runs").join(&run.id);
        if let Some(record) = records.get(&run.id).filter(|_| unrecorded(run)) {
            let mut t = tally.lock().unwrap();
            if record.done {
                t.done += 1;
            } else {
                t.failed += 1;
            }
            if let Some(b) = &overall {
                b.inc(1);
            }
            return Ok(());
        }
        let line = overall.as_ref().map(|_| {
            let b = bars.add(ProgressBar::new_spinner());
            b.set_style(ProgressStyle::with_template("  {prefix} {msg}").unwrap());
            b.set_prefix(run.id.clone());
            b
        });
        let mut last_log = Instant::now();
        // Rate since the first report, so that a resumed run counts only
        // the steps of this process.
        let mut first: Option<(f64, Instant)> = None;
        let ended = execute_run(run, &dir, stop, |t| {
            let (t0, since) = *first.get_or_insert((t, Instant::now()));
            let rate = (t - t0) / run.params.dt / since.elapsed().as_secs_f64().max(1e-9);
            match &line {
                Some(b) => {
                    b.set_message(format!("t = {t:.1} / {:.0}  {rate:.0} steps/s", run.t_end))
                }
                None if last_log.elapsed().as_secs() >= 30 => {
                    eprintln!(
                        "[{:6.0} s] run {}: t = {t:.1} / {:.0}, {rate:.0} steps/s",
                        begun.elapsed().as_secs_f64(),
                        run.id,
                        run.t_end
                    );
                    last_log = Instant::now();
                }
                None => {}
            }
        })?;
        if let Some(b) = line {
            b.finish_and_clear();
        }
        {
            let mut t = tally.lock().unwrap();
            match &ended {
                Ended::Finished(s) if s.status == "done" => t.done += 1,
                Ended::Finished(_) => t.failed += 1,
                Ended::Interrupted => t.interrupted += 1,
            }
        }
        match &ended {
            Ended::Finished(s) => {
                let mut what = s
                    .reason
                    .as_deref()
                    .map_or(String::from("done"), |r| format!("FAILED: {r}"));
                if let Some(last) = s.rewinds.last() {
                    let n = s.rewinds.len();
                    let plural = if n == 1 { "" } else { "s" };
                    write!(
                        what,
                        " ({n} rewind{plural} on numerical failures; tick now {})",
                        last.dt
                    )
                    .unwrap();
                }
                let msg = format!(
                    "run {} (σ = {}, β−α = {:.3}, {}): {what}",
                    run.id, run.params.sigma, run.beta_minus_alpha, run.strain_mode
                );
                match &overall {
                    Some(b) => b.println(msg),
                    None => eprintln!("[{:6.0} s] {msg}", begun.elapsed().as_secs_f64()),
                }
            }
            Ended::Interrupted => {}
        }
        if let Some(b) = &overall {
            b.inc(1);
        }
        let _guard = summary_lock.lock().unwrap();
        write_summary(plan, out).map(|_| ())
    };
    // Workers take the runs longest expected first (`schedule`); each steps
    // its runs on a pool of `threads_per_run` threads (none for one).
    let pace = Pace::of_folder(
        out,
        &crate::expand::expand(plan).expect("a checked plan expands"),
    );
    let order = longest_first(&expected_s(runs, &standings(out, runs)?, &pace));
    let next = AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<(), SweepError>>>> =
        runs.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                let pool = (manifest.threads_per_run > 1).then(|| {
                    rayon::ThreadPoolBuilder::new()
                        .num_threads(manifest.threads_per_run)
                        .build()
                        .expect("a thread pool")
                });
                loop {
                    // After a stop request no run is begun (beginning one
                    // would only write its t = 0 checkpoint).
                    if stop.load(Ordering::Relaxed) {
                        break;
                    }
                    let Some(&i) = order.get(next.fetch_add(1, Ordering::Relaxed)) else {
                        break;
                    };
                    let run = &runs[i];
                    let result = match &pool {
                        Some(pool) => pool.install(|| work(run)),
                        None => work(run),
                    };
                    *results[i].lock().unwrap() = Some(result);
                }
            });
        }
    });
    let results: Vec<Option<Result<(), SweepError>>> = results
        .into_iter()
        .map(|r| r.into_inner().unwrap())
        .collect();
    if let Some(b) = overall {
        b.finish_and_clear();
    }
    // The runs a stop left untaken: finished earlier, or interrupted.
    let untaken: Vec<Run> = runs
        .iter()
        .zip(&results)
        .filter(|(_, r)| r.is_none())
        .map(|(run, _)| run.clone())
        .collect();
    {
        let mut t = tally.lock().unwrap();
        for standing in standings(out, &untaken)? {
            match standing {
                Standing::Done => t.done += 1,
                Standing::Failed => t.failed += 1,
                Standing::At(_) | Standing::Pending => t.interrupted += 1,
            }
        }
    }
    results
        .into_iter()
        .flatten()
        .collect::<Result<Vec<()>, _>>()?;
    manifest.finished_unix_s = Some(unix_now());
    write_manifest(&manifest)?;
    Ok(*tally.lock().unwrap())
}

/// Columns of `summary.csv` before the run's features, which follow (their
/// names are [`epimorph_classify::features::COLUMNS`]), then its label.
const SUMMARY_RUN_COLUMNS: &str = "run_id,replica,seed,rows,cols,alpha_plus_beta,beta_minus_alpha,sigma,strain_mode,eps_x,eps_y,duration,dt,dt_max,t_end,status,reason,failed_at,wall_s,steps,t,delta_z_apical,energy,max_volume_error,mean_height,t1_merged,t1_refused,t1_reversed,msd,d_eff";

/// Columns of `summary.csv` after the features: the whole run's T1 rate and
/// the label, then the phase's ([`epimorph_classify::phase::COLUMNS`], which
/// `classify relabel` appends to a summary of rules ≤ 4 in this order).
const SUMMARY_LABEL_COLUMNS: &str = "t1_rate,label,confidence,rules_version";

/// The header line of `summary.csv`.
pub fn summary_header() -> String {
    format!(
        "{SUMMARY_RUN_COLUMNS},{},{SUMMARY_LABEL_COLUMNS},{}",
        COLUMNS.join(","),
        PHASE_COLUMNS.join(",")
    )
}

/// Where a run of a results folder stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Standing {
    Done,
    Failed,
    /// Started: it resumes from its checkpoint at this time.
    At(f64),
    Pending,
}

/// The standing of each of `runs` in the results folder `out`: its status, or
/// its row in `summary.csv` (see [`write_summary`]), or the time of its
/// checkpoint, else pending.
pub fn standings(out: &Path, runs: &[Run]) -> Result<Vec<Standing>, SweepError> {
    let records = summary_records(out);
    runs.iter()
        .map(|run| {
            let dir = out.join("runs").join(&run.id);
            if let Some(status) = finished_status(&dir)? {
                return Ok(if status.status == "done" {
                    Standing::Done
                } else {
                    Standing::Failed
                });
            }
            if let Some(record) = records.get(&run.id) {
                return Ok(if record.done {
                    Standing::Done
                } else {
                    Standing::Failed
                });
            }
            Ok(checkpoint_time(&dir).map_or(Standing::Pending, Standing::At))
        })
        .collect()
}

/// The expected cost still to come of each of `runs`, standing as
/// `standings` says: at the pace of the plan's done runs ([`Pace`]), else the
/// a-priori lower bound. Finished runs cost nothing.
pub fn expected_s(runs: &[Run], standings: &[Standing], pace: &Pace) -> Vec<f64> {
    runs.iter()
        .zip(standings)
        .map(|(run, standing)| {
            let from = match *standing {
                Standing::Done | Standing::Failed => return 0.0,
                Standing::At(t) => t,
                Standing::Pending => run.params.t_start,
            };
            pace.expected_s(run, from)
                .unwrap_or_else(|| lower_bound_s(run, from))
        })
        .collect()
}

/// The time of a run's checkpoint, where it resumes (its time series may run
/// further, as a failed run's does when it is reset to be run again).
fn checkpoint_time(dir: &Path) -> Option<f64> {
    #[derive(serde::Deserialize)]
    struct Time {
        time: f64,
    }
    let text = std::fs::read(dir.join("checkpoint.state.json")).ok()?;
    serde_json::from_slice::<Time>(&text).ok().map(|t| t.time)
}

/// A finished run's row of an existing `summary.csv`, in the current columns.
struct Record {
    row: String,
    done: bool,
}

/// The finished (done or failed) rows of the folder's `summary.csv`, by run
/// id, rewritten in the current column order (columns an older table lacks
/// stay empty). They are the record of runs whose folders keep no status
/// file, such as results committed before the runs' records were kept: such
/// a run is finished, not pending. A run being retried ([`RETRIED_STATUS`])
/// has no record. No table, or an unreadable one: none.
fn summary_records(out: &Path) -> HashMap<String, Record> {
    let mut records = HashMap::new();
    let Ok(mut reader) = csv::Reader::from_path(out.join("summary.csv")) else {
        return records;
    };
    let Ok(header) = reader.headers().cloned() else {
        return records;
    };
    let at = |name: &str| header.iter().position(|h| h == name);
    let (Some(id), Some(status)) = (at("run_id"), at("status")) else {
        return records;
    };
    let columns: Vec<Option<usize>> = summary_header().split(',').map(at).collect();
    for record in reader.records() {
        let Ok(record) = record else {
            return HashMap::new();
        };
        let done = match &record[status] {
            "done" => true,
            "" | "pending" => continue,
            _ => false,
        };
        let run = out.join("runs").join(&record[id]);
        if run.join(RETRIED_STATUS).exists() && !run.join("status.json").exists() {
            continue;
        }
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(Vec::new());
        let fields = columns.iter().map(|c| c.map_or("", |c| &record[c]));
        if w.write_record(fields).is_err() {
            return HashMap::new();
        }
        let bytes = w.into_inner().unwrap_or_default();
        let row = String::from_utf8_lossy(&bytes).trim_end().to_string();
        records.insert(record[id].to_string(), Record { row, done });
    }
    records
}

/// Rewrites `summary.csv` from the runs' folders: one row per run of the plan,
/// the table's own row for a finished run whose folder keeps no status, and
/// `pending` for runs without either. Shards sharing a folder each rewrite it
/// whole (atomically); `sweep merge` writes the final one once all are done.
pub fn write_summary(plan: &Plan, out: &Path) -> Result<Tally, SweepError> {
    let runs = crate::expand::expand(plan).expect("a checked plan expands");
    let records = summary_records(out);
    let mut csv = summary_header();
    csv.push('\n');
    let mut tally = Tally::default();
    for run in &runs {
        let status = finished_status(&out.join("runs").join(&run.id))?;
        match (status.as_ref(), records.get(&run.id)) {
            (None, Some(record)) => {
                if record.done {
                    tally.done += 1;
                } else {
                    tally.failed += 1;
                }
                csv.push_str(&record.row);
            }
            (status, _) => {
                match status.map(|s| s.status.as_str()) {
                    Some("done") => tally.done += 1,
                    Some(_) => tally.failed += 1,
                    None => tally.interrupted += 1,
                }
                csv.push_str(&summary_row(run, status));
            }
        }
        csv.push('\n');
    }
    let path = out.join("summary.csv");
    write_atomic(&path, csv.as_bytes()).map_err(io(&path))?;
    Ok(tally)
}

fn opt<T: std::fmt::Display>(x: Option<T>) -> String {
    x.map(|v| v.to_string()).unwrap_or_default()
}

fn quote(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

fn summary_row(run: &Run, status: Option<&Status>) -> String {
    let p = &run.params;
    let mut row = String::new();
    write!(
        row,
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        run.id,
        run.replica,
        run.seed,
        run.rows,
        run.cols,
        run.alpha_plus_beta,
        run.beta_minus_alpha,
        p.sigma,
        run.strain_mode,
        run.eps.0,
        run.eps.1,
        opt(run.duration),
        p.dt,
        opt(p.dt_max),
        run.t_end
    )
    .unwrap();
    match status {
        None => {
            let empty = SUMMARY_RUN_COLUMNS.split(',').count() - 16
                + COLUMNS.len()
                + SUMMARY_LABEL_COLUMNS.split(',').count()
                + PHASE_COLUMNS.len();
            row.push_str(",pending");
            row.push_str(&",".repeat(empty));
        }
        Some(s) => {
            write!(
                row,
                ",{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.status,
                s.reason.as_deref().map(quote).unwrap_or_default(),
                opt(s.failed_at),
                s.wall_s,
                s.steps,
                s.t,
                opt(s.delta_z_apical),
                opt(s.energy),
                opt(s.max_volume_error),
                opt(s.mean_height),
                s.t1_merged,
                s.t1_refused,
                opt(s.t1_reversed),
                opt(s.msd),
                opt(s.d_eff)
            )
            .unwrap();
            match &s.features {
                Some(f) => {
                    for v in f.values() {
                        write!(row, ",{v}").unwrap();
                    }
                }
                None => row.push_str(&",".repeat(COLUMNS.len())),
            }
            write!(row, ",{}", opt(s.phase.and_then(|p| p.rates.t1_rate))).unwrap();
            match &s.label {
                Some(l) => write!(
                    row,
                    ",{},{},{}",
                    l.morphology, l.confidence, l.rules_version
                )
                .unwrap(),
                None => row.push_str(",,,"),
            }
            match &s.phase {
                Some(p) => write!(
                    row,
                    ",{},{},{},{}",
                    p.phase,
                    p.confidence,
                    p.measure,
                    opt(p.rates.t1_rate_late)
                )
                .unwrap(),
                None => row.push_str(",,,,"),
            }
        }
    }
    row
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run reset after a failure keeps its time series to the failure; it
    /// resumes, and so stands, at its checkpoint.
    #[test]
    fn a_run_stands_at_its_checkpoint_not_at_its_last_observation() {
        let dir = std::env::temp_dir().join(format!("epimorph-standing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        assert_eq!(checkpoint_time(&dir), None);
        std::fs::write(dir.join("timeseries.csv"), "t,x\n0,1\n10,1\n20,1\n").unwrap();
        assert_eq!(checkpoint_time(&dir), None);
        std::fs::write(
            dir.join("checkpoint.state.json"),
            r#"{"format": "f", "time": 10.0, "tissue": {"cells": []}}"#,
        )
        .unwrap();
        assert_eq!(checkpoint_time(&dir), Some(10.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
