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
//! DIR/runs/ID/                       one run (see [`RunFolder`])
//! ```

pub mod lock;
pub mod manifest;
pub mod status;
pub mod summary;

use std::path::{Path, PathBuf};

pub use epimorph_core::state::write_atomic;

use status::Status;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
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
}

pub(crate) fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StoreError + '_ {
    move |source| StoreError::Io {
        path: path.into(),
        source,
    }
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), StoreError> {
    write_atomic(path, text.as_bytes()).map_err(io(path))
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

    /// The shards' tables present in the folder, in name order.
    pub fn shard_summaries(&self) -> Result<Vec<PathBuf>, StoreError> {
        let mut paths = Vec::new();
        let entries = match std::fs::read_dir(&self.root) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(paths),
            Err(e) => return Err(io(&self.root)(e)),
        };
        for entry in entries {
            let path = entry.map_err(io(&self.root))?.path();
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
            if name.is_some_and(|n| n.starts_with("summary.shard-") && n.ends_with(".csv")) {
                paths.push(path);
            }
        }
        paths.sort();
        Ok(paths)
    }

    pub fn diagram_csv(&self) -> PathBuf {
        self.root.join("diagram.csv")
    }

    pub fn diagram_png(&self) -> PathBuf {
        self.root.join("diagram.png")
    }

    pub fn runs(&self) -> PathBuf {
        self.root.join("runs")
    }

    pub fn run(&self, id: &str) -> RunFolder {
        RunFolder {
            dir: self.runs().join(id),
        }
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

/// One run's folder: `params.json` (the resolved run), `timeseries.csv`,
/// `checkpoint.state.json` and `progress.json` while unfinished,
/// `morphology.csv` and `height-tT.png` where the plan asks, and at the end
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
    pub fn cells(&self) -> PathBuf {
        self.dir.join("cells.csv")
    }
    pub fn height_png(&self) -> PathBuf {
        self.dir.join("height.png")
    }
    /// The height map of the state at time `t` (plan key `morphology_every`).
    pub fn height_png_at(&self, t: f64) -> PathBuf {
        self.dir.join(format!("height-t{t}.png"))
    }
    pub fn claim(&self) -> PathBuf {
        self.dir.join("claim")
    }

    /// The run's finished status, if it has one.
    pub fn read_status(&self) -> Result<Option<Status>, StoreError> {
        Status::read(&self.status())
    }

    pub fn write_status(&self, status: &Status) -> Result<(), StoreError> {
        write_text(&self.status(), &status.to_json())
    }

    /// A run whose failure is being retried: its earlier status kept aside,
    /// no new one yet.
    pub fn is_being_retried(&self) -> bool {
        self.retried_status().exists() && !self.status().exists()
    }

    /// The time of the run's checkpoint, where it resumes (its time series may
    /// run further, as a failed run's does when it is reset to be run again).
    pub fn checkpoint_time(&self) -> Option<f64> {
        #[derive(serde::Deserialize)]
        struct Time {
            time: f64,
        }
        let text = std::fs::read(self.checkpoint()).ok()?;
        serde_json::from_slice::<Time>(&text)
            .ok()
            .map(|t| t.time)
            .filter(|t| t.is_finite())
    }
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
