//! `manifest.json` (a shard's: `manifest.shard-I-of-N.json`): what ran a
//! sweep, where and when.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub epimorph_version: String,
    /// Bumped whenever the meaning of a run's outputs changes.
    pub run_format: u32,
    pub plan: String,
    pub git_commit: Option<String>,
    pub host: Option<String>,
    pub started_unix_s: u64,
    pub finished_unix_s: Option<u64>,
    pub threads: usize,
    /// Threads inside each run.
    pub threads_per_run: usize,
    /// The runs this sweep was given (its shard's, or the plan's).
    pub runs: usize,
    /// The runs of the whole plan, which a complete `summary.csv` has one row
    /// each of (absent in manifests before the store).
    #[serde(default)]
    pub plan_runs: Option<usize>,
}

pub fn unix_now() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The commit of the working folder's git checkout, if any.
pub fn git_commit() -> Option<String> {
    let out = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}
