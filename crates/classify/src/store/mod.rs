//! The results folder of a sweep, in one place: its layout, the typed records
//! of its runs (`status.json`, [`status::Status`]), its tidy table
//! (`summary.csv`, [`summary::SummaryRow`]), the sweep's manifest and the claims
//! that keep two sweeps off one run. `sweep` and `classify` reach results only
//! through it.
//!
//! It lives in this crate, below `sweep`, because both binaries read and write
//! results, and a run's record holds this crate's features, label and phase.
//! Every file is written atomically ([`write_atomic`]): a crash leaves the old
//! file or the new one.
//!
//! ```text
//! DIR/plan.toml                      the plan as resolved (the sweep's copy)
//! DIR/manifest.json                  an unsharded sweep's facts (version, host, …)
//! DIR/manifest.shard-I-of-N.json     a shard's
//! DIR/summary.csv                    one row per run of the plan
//! DIR/summary.shard-I-of-N.csv       a shard's rows, joined by `sweep merge`
//! DIR/diagram.csv, DIR/diagram.png   the state diagram (`classify diagram`)
//! DIR/boundaries.csv                 where its labels change, ± half a spacing
//! DIR/timeseries_all.csv             every run's time series, under its parameters
//! DIR/morphology_all.csv             every run's morphology series, likewise
//! DIR/slurm/                         `sweep slurm`'s scripts and the tasks' logs
//! DIR/states-not-kept.txt            runs whose records are kept without their states
//! DIR/runs/ID/                       one run (see [`RunFolder`])
//! ```
//!
//! The run folders are the truth; every table is a view of them. A run is
//! finished only where its folder holds its whole record ([`Record`]): its
//! `status.json`, its `params.json` and, for a done run, its time series and
//! its final state (the final state may be absent only for the runs the
//! folder lists in `states-not-kept.txt`: results committed without their
//! states). A table row is never a run's record on its own.

mod columns;
use columns::RunSpec;
pub mod lock;
pub mod long;
pub mod manifest;
pub mod reconcile;
pub mod series;
pub mod stale;
pub mod status;
pub mod summary;
mod table;

use std::path::{Path, PathBuf};

pub use columns::{fnv1a, fnv1a_on};
pub use epimorph_core::state::write_atomic;

use epimorph_core::files::FileError;
use series::{CellRow, HeightPoint, ShapeRow, TimeSeries};
use status::Status;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(transparent)]
    Io(#[from] FileError),
    #[error("{path}: {message}")]
    Corrupt { path: PathBuf, message: String },
    #[error("{path}: not a summary table: {source}")]
    Csv {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error(transparent)]
    Claim(#[from] lock::ClaimError),
    /// A table that disagrees with the plan or the runs.
    #[error("{path}: {problem}")]
    Inconsistent { path: PathBuf, problem: String },
    /// A file that could not be written; [`write_atomic`]'s error names it.
    #[error("{0}")]
    Write(#[source] std::io::Error),
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| {
        StoreError::Io(FileError {
            path: path.into(),
            source,
        })
    }
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), StoreError> {
    write_atomic(path, text.as_bytes()).map_err(StoreError::Write)
}

/// A shard of a plan's runs: number `index` of `count`.
pub type Shard = (u64, u64);

/// A results folder.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Folder {
    root: PathBuf,
}

impl Folder {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// The plan as the sweep resolved it, which scripts and merges run from.
    pub fn plan(&self) -> PathBuf {
        self.root.join("plan.toml")
    }

    pub fn manifest(&self, shard: Option<Shard>) -> PathBuf {
        self.root.join(match shard {
            None => "manifest.json".to_string(),
            Some((i, n)) => format!("manifest.shard-{i}-of-{n}.json"),
        })
    }

    pub fn summary(&self) -> PathBuf {
        self.root.join("summary.csv")
    }

    /// A shard's own rows: shards never write one shared table.
    pub fn shard_summary(&self, (i, n): Shard) -> PathBuf {
        self.root.join(format!("summary.shard-{i}-of-{n}.csv"))
    }

    pub fn diagram_csv(&self) -> PathBuf {
        self.root.join("diagram.csv")
    }

    pub fn diagram_png(&self) -> PathBuf {
        self.root.join("diagram.png")
    }

    /// Where the diagram's labels change ([`crate::boundary`]).
    pub fn boundaries_csv(&self) -> PathBuf {
        self.root.join("boundaries.csv")
    }

    /// The Slurm scripts and their logs (`sweep slurm`).
    /// Every run's `timeseries.csv`, stacked ([`long::collect`]).
    pub fn timeseries_all(&self) -> PathBuf {
        self.root.join("timeseries_all.csv")
    }

    /// Every run's `morphology.csv`, stacked ([`long::collect`]).
    pub fn morphology_all(&self) -> PathBuf {
        self.root.join("morphology_all.csv")
    }

    /// The list of runs whose records this folder keeps without their final
    /// states (committed results: git keeps a run's small records only).
    pub fn states_not_kept(&self) -> PathBuf {
        self.root.join("states-not-kept.txt")
    }

    /// The folder's run records, read through its `states-not-kept.txt`.
    pub fn records(&self) -> Result<Records, StoreError> {
        let path = self.states_not_kept();
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
            Err(e) => return Err(io(&path)(e)),
        };
        let without_state = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with('#'))
            .map(str::to_string)
            .collect();
        Ok(Records {
            folder: self.clone(),
            without_state,
        })
    }

    pub fn slurm(&self) -> PathBuf {
        self.root.join("slurm")
    }

    pub fn runs(&self) -> PathBuf {
        self.root.join("runs")
    }

    pub fn run(&self, id: &str) -> RunFolder {
        RunFolder {
            dir: self.runs().join(id),
        }
    }

    /// The number of runs of the whole plan, as the sweeps' manifests state
    /// it (manifests before the store do not).
    pub fn plan_runs(&self) -> Option<usize> {
        let mut manifests = vec![self.manifest(None)];
        if let Ok(entries) = std::fs::read_dir(&self.root) {
            manifests.extend(
                entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with("manifest.shard-"))
                    }),
            );
        }
        manifests.iter().find_map(|p| {
            let bytes = std::fs::read(p).ok()?;
            serde_json::from_slice::<manifest::Manifest>(&bytes)
                .ok()?
                .plan_runs
        })
    }

    /// The ids of the run folders present (none where the folder cannot be
    /// read): a sweep of 10⁶ runs looks only into those.
    pub fn run_ids(&self) -> std::collections::HashSet<String> {
        std::fs::read_dir(self.runs())
            .map(|entries| {
                entries
                    .filter_map(|e| e.ok()?.file_name().into_string().ok())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// Removes the temporary files that writers killed mid-write left in the
    /// folder, in runs/ and in each run folder present ([`stale`]); returns
    /// how many. One listing a folder, no file opened: a folder of 10⁶ runs
    /// is read as the sweep's standings read it.
    pub fn remove_stale_temp_files(&self) -> usize {
        let now = std::time::SystemTime::now();
        let proc = Path::new("/proc");
        let runs = self.runs();
        let mut removed = stale::remove_in(&self.root, proc, now);
        removed += stale::remove_in(&runs, proc, now);
        if let Ok(entries) = std::fs::read_dir(&runs) {
            for entry in entries.flatten() {
                // A run folder linked from elsewhere is one too.
                if entry
                    .file_type()
                    .is_ok_and(|t| t.is_dir() || t.is_symlink())
                {
                    removed += stale::remove_in(&entry.path(), proc, now);
                }
            }
        }
        removed
    }

    /// The run folders present, in name order.
    pub fn run_folders(&self) -> Result<Vec<RunFolder>, StoreError> {
        let runs = self.runs();
        let mut dirs: Vec<PathBuf> = match std::fs::read_dir(&runs) {
            Ok(entries) => entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_dir())
                .collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io(&runs)(e)),
        };
        dirs.sort();
        Ok(dirs.into_iter().map(|dir| RunFolder { dir }).collect())
    }
}

/// What a run folder holds of its run's record.
#[derive(Clone, Debug, PartialEq)]
pub enum Record {
    /// The run finished (done or failed) and its record is whole.
    Finished(Status),
    /// A status whose record lacks the files named: the run is not finished
    /// and runs again.
    Incomplete {
        status: Status,
        lacks: Vec<&'static str>,
    },
    /// No status: the run has not finished (or has not begun).
    Unfinished,
}

impl Record {
    /// The status of a finished run.
    pub fn finished(&self) -> Option<&Status> {
        match self {
            Record::Finished(status) => Some(status),
            _ => None,
        }
    }
}

/// A folder's run records ([`Folder::records`]).
#[derive(Clone, Debug)]
pub struct Records {
    folder: Folder,
    without_state: std::collections::HashSet<String>,
}

impl Records {
    /// The record of run `id`.
    pub fn of(&self, id: &str) -> Result<Record, StoreError> {
        self.folder.run(id).record(self.without_state.contains(id))
    }

    pub fn folder(&self) -> &Folder {
        &self.folder
    }
}

/// The simulated time a saved state holds, read from its head: a state file
/// as the runs write it (compact JSON, `format` first, `time` within its
/// first few kB) whose last byte closes it, so that a record check of 10⁶
/// runs does not read 10⁶ states whole. A state written otherwise is read
/// whole ([`state_time`]).
fn saved_state_time(path: &Path) -> Result<f64, StoreError> {
    use std::io::{Read, Seek, SeekFrom};
    const HEAD: u64 = 8192;
    let corrupt = |message: &str| StoreError::Corrupt {
        path: path.into(),
        message: format!("not a state file ({message}); remove it to run the run again"),
    };
    let mut f = std::fs::File::open(path).map_err(io(path))?;
    let len = f.metadata().map_err(io(path))?.len();
    let mut head = vec![0; HEAD.min(len) as usize];
    f.read_exact(&mut head).map_err(io(path))?;
    if !head.starts_with(b"{\"format\":\"epimorph-state\"") {
        return state_time(path);
    }
    let mut last = [0u8];
    f.seek(SeekFrom::End(-1)).map_err(io(path))?;
    f.read_exact(&mut last).map_err(io(path))?;
    if last != *b"}" {
        return Err(corrupt("cut short"));
    }
    let key = b"\"time\":";
    let Some(at) = head.windows(key.len()).position(|w| w == key) else {
        return state_time(path);
    };
    let number: String = head[at + key.len()..]
        .iter()
        .take_while(|b| b.is_ascii_digit() || b"+-.eE".contains(b))
        .map(|&b| b as char)
        .collect();
    number
        .parse::<f64>()
        .map_err(|_| corrupt("its time does not read"))
}

/// The simulated time a state file holds, read without the rest of it.
fn state_time(path: &Path) -> Result<f64, StoreError> {
    #[derive(serde::Deserialize)]
    struct Time {
        time: f64,
    }
    let bytes = std::fs::read(path).map_err(io(path))?;
    serde_json::from_slice::<Time>(&bytes)
        .map(|t| t.time)
        .map_err(|e| StoreError::Corrupt {
            path: path.into(),
            message: format!("not a state file: {e}; remove it to run the run again"),
        })
}

/// One run's folder: `params.json` (the resolved run), `timeseries.csv`,
/// `checkpoint.state.json` and `progress.json` while unfinished,
/// `morphology.csv`, `height-tT.png` and `state-tT.state.json` where the
/// plan asks, and at the end
/// `final.state.json`, `height_field.csv`, `cells.csv`, `height.png` and
/// `status.json`, written last: its presence marks the run finished.
/// `status.failed.json` keeps an earlier failure of a run being retried;
/// `claim` is held by the sweep running it ([`lock::Claim`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunFolder {
    dir: PathBuf,
}

impl RunFolder {
    pub fn at(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The run's id (its folder's name).
    pub fn id(&self) -> String {
        self.dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }

    pub fn params(&self) -> PathBuf {
        self.dir.join("params.json")
    }
    pub fn status(&self) -> PathBuf {
        self.dir.join("status.json")
    }
    /// The record of an earlier failure of a run being retried.
    pub fn retried_status(&self) -> PathBuf {
        self.dir.join("status.failed.json")
    }
    /// A status whose record was not whole, set aside while its run runs
    /// again.
    pub fn incomplete_status(&self) -> PathBuf {
        self.dir.join("status.incomplete.json")
    }
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.state.json")
    }
    pub fn progress(&self) -> PathBuf {
        self.dir.join("progress.json")
    }
    pub fn timeseries(&self) -> PathBuf {
        self.dir.join("timeseries.csv")
    }
    pub fn morphology(&self) -> PathBuf {
        self.dir.join("morphology.csv")
    }
    pub fn final_state(&self) -> PathBuf {
        self.dir.join("final.state.json")
    }
    pub fn height_field(&self) -> PathBuf {
        self.dir.join("height_field.csv")
    }
    /// The final state's scene, what its features are computed from: kept
    /// with the run's records, so that a change of the rules relabels it.
    pub fn scene(&self) -> PathBuf {
        self.dir.join("scene.json")
    }
    pub fn cells(&self) -> PathBuf {
        self.dir.join("cells.csv")
    }
    pub fn height_png(&self) -> PathBuf {
        self.dir.join("height.png")
    }
    /// The height map of the state at time `t` (plan key `morphology_every`).
    /// The state at time `t` of a run with `morphology_every`.
    pub fn state_at(&self, t: f64) -> PathBuf {
        self.dir.join(format!("state-t{t}.state.json"))
    }

    /// The run's saved states — its `morphology_every` snapshots, its
    /// checkpoint and its final state — as `(t, path)` in time order; of
    /// two at one time, the final state or the checkpoint. Times are the
    /// snapshots' names' and the states' own (read from each file).
    pub fn saved_states(&self) -> Result<Vec<(f64, PathBuf)>, StoreError> {
        let entries = std::fs::read_dir(&self.dir).map_err(io(&self.dir))?;
        let mut states: Vec<(f64, u8, PathBuf)> = Vec::new();
        for e in entries {
            let path = e.map_err(io(&self.dir))?.path();
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if let Some(t) = name
                .strip_prefix("state-t")
                .and_then(|n| n.strip_suffix(".state.json"))
                .and_then(|t| t.parse::<f64>().ok())
            {
                states.push((t, 1, path));
            }
        }
        for (rank, path) in [(0, self.final_state()), (0, self.checkpoint())] {
            if path.exists() {
                states.push((state_time(&path)?, rank, path));
            }
        }
        states.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        states.dedup_by(|later, earlier| later.0 == earlier.0);
        Ok(states.into_iter().map(|(t, _, p)| (t, p)).collect())
    }

    pub fn height_png_at(&self, t: f64) -> PathBuf {
        self.dir.join(format!("height-t{t}.png"))
    }
    pub fn claim(&self) -> PathBuf {
        self.dir.join("claim")
    }

    /// The run's columns of `summary.csv`, from its `params.json` (the
    /// resolved run the sweep wrote); `None` without one.
    pub fn read_columns(&self) -> Result<Option<summary::RunColumns>, StoreError> {
        Ok(self.read_spec()?.map(|s| summary::RunColumns::of_spec(&s)))
    }

    /// The run's cell count and start time, from its `params.json`; `None`
    /// without one that says.
    pub fn read_start(&self) -> Option<(usize, f64)> {
        self.parse_params(RunSpec::parse).ok()??.start()
    }

    /// The run's status, if it has one (whether or not its record is whole:
    /// see [`RunFolder::record`]).
    pub fn read_status(&self) -> Result<Option<Status>, StoreError> {
        Status::read(&self.status())
    }

    /// What the folder holds of the run's record: finished only with its
    /// status, its parameters (naming this run) and, for a done run, its
    /// time series, its morphology series where its plan asks for one, and
    /// its final state at the status's time (absent only where
    /// `state_not_kept`). A file present that does not read is an error
    /// naming it.
    pub fn record(&self, state_not_kept: bool) -> Result<Record, StoreError> {
        let Some(status) = self.read_status()? else {
            return Ok(Record::Unfinished);
        };
        let mut lacks = Vec::new();
        let morphology = match self.read_spec()? {
            Some(spec) => spec.morphology_every.is_some(),
            None => {
                lacks.push("params.json");
                false
            }
        };
        if status.is_done() {
            if !self.timeseries().is_file() {
                lacks.push("timeseries.csv");
            }
            if morphology && !self.morphology().is_file() {
                lacks.push("morphology.csv");
            }
            let state = self.final_state();
            if state.is_file() {
                let t = saved_state_time(&state)?;
                if (t - status.t).abs() > 1e-9 * status.t.abs().max(1.0) {
                    return Err(StoreError::Inconsistent {
                        path: state,
                        problem: format!(
                            "holds the state at t = {t}, where the run's status.json says it ended at t = {}",
                            status.t
                        ),
                    });
                }
            } else if !state_not_kept {
                lacks.push("final.state.json");
            }
        }
        Ok(match lacks.is_empty() {
            true => Record::Finished(status),
            false => Record::Incomplete { status, lacks },
        })
    }

    /// `params.json` read by `parse`; `None` without one.
    fn parse_params<T>(
        &self,
        parse: impl FnOnce(&[u8]) -> Result<T, serde_json::Error>,
    ) -> Result<Option<T>, StoreError> {
        let path = self.params();
        let bytes = match std::fs::read(&path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(&path)(e)),
        };
        parse(&bytes).map(Some).map_err(|e| StoreError::Corrupt {
            path,
            message: format!("not a run's parameters: {e}"),
        })
    }

    /// The few facts of `params.json` the record needs; `None` without one.
    fn read_spec(&self) -> Result<Option<RunSpec>, StoreError> {
        let Some(spec) = self.parse_params(RunSpec::parse)? else {
            return Ok(None);
        };
        if spec.id != self.id() {
            return Err(StoreError::Corrupt {
                path: self.params(),
                message: format!("holds the parameters of run {}, not of this run", spec.id),
            });
        }
        Ok(Some(spec))
    }

    pub fn write_status(&self, status: &Status) -> Result<(), StoreError> {
        write_text(&self.status(), &status.to_json())
    }

    /// The run's time series so far; `None` before its first observation.
    pub fn read_timeseries(&self) -> Result<Option<TimeSeries>, StoreError> {
        TimeSeries::read(&self.timeseries())
    }

    pub fn write_timeseries(&self, series: &TimeSeries) -> Result<(), StoreError> {
        let path = self.timeseries();
        write_atomic(&path, &series.to_csv()).map_err(StoreError::Write)
    }

    /// The run's morphology series; `None` where the plan asks for none.
    pub fn read_shapes(&self) -> Result<Option<Vec<ShapeRow>>, StoreError> {
        ShapeRow::read(&self.morphology())
    }

    pub fn write_shapes(&self, rows: &[ShapeRow]) -> Result<(), StoreError> {
        let path = self.morphology();
        write_atomic(&path, &ShapeRow::to_csv(rows)).map_err(StoreError::Write)
    }

    /// The final state's cells; `None` for a run that has not finished.
    pub fn read_cells(&self) -> Result<Option<Vec<CellRow>>, StoreError> {
        series::read_rows(&self.cells())
    }

    pub fn write_cells(&self, rows: &[CellRow]) -> Result<(), StoreError> {
        series::write_rows(&self.cells(), rows)
    }

    /// The final state's scene; `None` where the run keeps none (a run
    /// finished before scenes were kept, or not finished).
    pub fn read_scene(&self) -> Result<Option<crate::field::Scene>, StoreError> {
        let path = self.scene();
        let text = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(io(&path)(e)),
        };
        crate::field::Scene::from_json(&text)
            .map(Some)
            .map_err(|message| StoreError::Corrupt { path, message })
    }

    pub fn write_scene(&self, scene: &crate::field::Scene) -> Result<(), StoreError> {
        write_atomic(&self.scene(), scene.to_json().as_bytes()).map_err(StoreError::Write)
    }

    pub fn write_height_field(&self, points: &[HeightPoint]) -> Result<(), StoreError> {
        series::write_rows(&self.height_field(), points)
    }

    /// A run whose failure is being retried: its earlier status kept aside,
    /// no new one yet.
    pub fn is_being_retried(&self) -> bool {
        self.retried_status().exists() && !self.status().exists()
    }

    /// The time of the run's checkpoint, where it resumes (its time series may
    /// run further, as a failed run's does when it is reset to be run again).
    pub fn checkpoint_time(&self) -> Option<f64> {
        saved_state_time(&self.checkpoint())
            .ok()
            .filter(|t| t.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table that cannot be written says so once, naming the table, not
    /// its temporary file, in words.
    #[test]
    fn a_failed_write_names_its_file_once() {
        let dir = std::env::temp_dir().join(format!("epimorph-unwritable-{}", std::process::id()));
        let folder = Folder::new(&dir);
        std::fs::create_dir_all(folder.summary()).unwrap();
        let e = write_text(&folder.summary(), "run_id\n").unwrap_err();
        assert!(matches!(e, StoreError::Write(_)), "{e:?}");
        let said = crate::error_text(&e);
        let path = folder.summary().display().to_string();
        assert!(said.starts_with(&format!("writing {path}: ")), "{said}");
        assert_eq!(said.matches(&path).count(), 1, "{said}");
        assert!(!said.contains(".tmp") && !said.contains("Os {"), "{said}");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "a file left");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A run reset after a failure keeps its time series to the failure; it
    /// resumes, and so stands, at its checkpoint.
    #[test]
    fn a_run_stands_at_its_checkpoint_not_at_its_last_observation() {
        let dir = std::env::temp_dir().join(format!("epimorph-standing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let run = RunFolder::at(&dir);
        assert_eq!(run.checkpoint_time(), None);
        std::fs::write(run.timeseries(), "t,x\n0,1\n10,1\n20,1\n").unwrap();
        assert_eq!(run.checkpoint_time(), None);
        std::fs::write(
            run.checkpoint(),
            r#"{"format": "f", "time": 10.0, "tissue": {"cells": []}}"#,
        )
        .unwrap();
        assert_eq!(run.checkpoint_time(), Some(10.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
