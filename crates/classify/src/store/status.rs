//! `status.json`: how a finished run ended, with its final observables,
//! features, label and phase.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::{StoreError, io};
use crate::features::{Features, Surfaces};
use crate::labels::Label;
use crate::phase::PhaseReading;

/// How a finished run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    Done,
    Failed,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Done => "done",
            Outcome::Failed => "failed",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// How a finished run ended, with its final observables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Status {
    #[serde(rename = "status")]
    pub outcome: Outcome,
    pub reason: Option<String>,
    pub failed_at: Option<f64>,
    pub wall_s: f64,
    pub steps: u64,
    /// Time reached; at a failure, the observables below are those of the last
    /// good observation.
    pub t: f64,
    pub delta_z_apical: Option<f64>,
    pub energy: Option<f64>,
    pub max_volume_error: Option<f64>,
    pub mean_height: Option<f64>,
    pub t1_merged: u64,
    pub t1_refused: u64,
    /// Merges that undid a T1 (absent in older statuses).
    #[serde(default)]
    pub t1_reversed: Option<u64>,
    pub msd: Option<f64>,
    pub d_eff: Option<f64>,
    /// Morphology features of the final state's apical surface, and its label
    /// (done runs).
    pub features: Option<Features>,
    /// Those of its basal surface, heights measured downward (absent in
    /// statuses written before they were kept: the labels then take the
    /// basal surface parallel to the apical one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub basal_features: Option<Features>,
    pub label: Option<Label>,
    /// The run's solid or fluid phase, measured apart from the label (done
    /// runs; absent in statuses of rules ≤ 4 not relabelled since).
    #[serde(default)]
    pub phase: Option<PhaseReading>,
    /// The numerical failures the run went back from (plan key `tick_halvings`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rewinds: Vec<Rewind>,
}

/// A numerical failure a run went back from, to its last observation, and
/// went on from with the tick halved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rewind {
    pub failed_at: Option<f64>,
    pub reason: String,
    /// The time of the observation it went back to.
    pub to: f64,
    /// The tick from there on.
    pub dt: f64,
    /// Whether it went on with the paper's basal-area penalty switched on
    /// (plan key `rescue_basal_penalty`) rather than with the tick halved.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub basal_penalty: bool,
    /// Its mirror image, the apical-area penalty, where β < α (crypts).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub apical_penalty: bool,
}

/// What statuses of rules ≤ 4 held among their features and no longer do:
/// the run's whole T1 rate (a phase measure now).
#[derive(Deserialize)]
struct Legacy {
    features: Option<LegacyFeatures>,
}

#[derive(Deserialize)]
struct LegacyFeatures {
    t1_rate: Option<f64>,
}

impl Status {
    /// The status at `path`; `None` where there is none (the run has not
    /// finished). One that does not parse is corrupt: the error says so.
    pub fn read(path: &Path) -> Result<Option<Status>, StoreError> {
        match std::fs::read(path) {
            Ok(bytes) => Self::parse(&bytes)
                .map(Some)
                .map_err(|message| StoreError::Corrupt {
                    path: path.into(),
                    message: format!(
                        "not a run status ({message}); remove it to run the run again from its checkpoint"
                    ),
                }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(io(path)(e)),
        }
    }

    fn parse(bytes: &[u8]) -> Result<Status, String> {
        let mut value: serde_json::Value =
            serde_json::from_slice(bytes).map_err(|e| e.to_string())?;
        // Features of an older name (and unit) read as their renamed ones.
        if let Some(features) = value.get_mut("features").and_then(|f| f.as_object_mut()) {
            for (old, new, convert) in crate::features::RENAMED {
                if !features.contains_key(new)
                    && let Some(v) = features.remove(old).and_then(|v| v.as_f64())
                {
                    features.insert(new.into(), convert(v).into());
                }
            }
        }
        let status: Status = serde_json::from_value(value).map_err(|e| e.to_string())?;
        status.check()?;
        Ok(status)
    }

    /// What a status must be to mean something: finite times, a done run
    /// with its observables, a failed run with its reason.
    fn check(&self) -> Result<(), String> {
        if !(self.t.is_finite() && self.wall_s.is_finite() && self.wall_s >= 0.0) {
            return Err(format!(
                "t = {}, wall_s = {}: expected finite, wall_s ≥ 0",
                self.t, self.wall_s
            ));
        }
        match self.outcome {
            Outcome::Failed if self.reason.is_none() => {
                Err("a failed status without its reason".into())
            }
            Outcome::Done if self.delta_z_apical.is_none() => {
                Err("a done status without its final observables".into())
            }
            _ => Ok(()),
        }
    }

    /// The whole run's T1 rate a status of rules ≤ 4 kept among its features.
    pub fn legacy_t1_rate(bytes: &[u8]) -> Option<f64> {
        serde_json::from_slice::<Legacy>(bytes)
            .ok()?
            .features?
            .t1_rate
    }

    pub fn is_done(&self) -> bool {
        self.outcome == Outcome::Done
    }

    /// The final state's surfaces, where the status has its features.
    pub fn surfaces(&self) -> Option<Surfaces> {
        self.features
            .map(|apical| Surfaces::of_record(apical, self.basal_features))
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a status serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Statuses written before the store (rules 1–5, with and without
    /// phases and rewinds) read as typed statuses, and write back the same.
    #[test]
    fn every_committed_status_reads_and_writes_back_the_same() {
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
        let mut n = 0;
        for sweep in std::fs::read_dir(results).unwrap() {
            let folder = super::super::Folder::new(sweep.unwrap().path());
            if !folder.runs().is_dir() {
                continue;
            }
            for run in folder.run_folders().unwrap() {
                let Some(status) = run.read_status().unwrap_or_else(|e| panic!("{e}")) else {
                    continue;
                };
                let again: Status = serde_json::from_str(&status.to_json()).unwrap();
                assert_eq!(again, status);
                n += 1;
            }
        }
        assert!(n > 300, "{n} statuses");
    }

    #[test]
    fn a_status_that_means_nothing_is_corrupt_and_says_how_to_run_again() {
        let dir = std::env::temp_dir().join(format!("epimorph-status-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("status.json");
        for text in [
            "{",
            r#"{"status":"done","reason":null,"failed_at":null,"wall_s":1,"steps":1,"t":1,"delta_z_apical":null,"energy":null,"max_volume_error":null,"mean_height":null,"t1_merged":0,"t1_refused":0,"msd":null,"d_eff":null,"features":null,"label":null}"#,
            r#"{"status":"failed","reason":null,"failed_at":null,"wall_s":1,"steps":1,"t":1,"delta_z_apical":null,"energy":null,"max_volume_error":null,"mean_height":null,"t1_merged":0,"t1_refused":0,"msd":null,"d_eff":null,"features":null,"label":null}"#,
            r#"{"status":"finished"}"#,
        ] {
            std::fs::write(&path, text).unwrap();
            let e = Status::read(&path).unwrap_err().to_string();
            assert!(e.contains("remove it to run the run again"), "{text}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(Status::read(&path).unwrap().is_none());
    }

    /// A status written before the angles carried their unit reads as the
    /// renamed features: `orientation` (radians) as `orientation_deg`,
    /// `zigzag_angle` as `zigzag_angle_deg`; written back, it has the new names.
    #[test]
    fn a_status_of_the_older_feature_names_reads_in_degrees() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../results/fig5b/runs/43b515562e0ff94d/status.json");
        let current = Status::read(&path).unwrap().unwrap();
        let f = current.features.unwrap();
        let mut old: serde_json::Value = serde_json::from_str(&current.to_json()).unwrap();
        let features = old["features"].as_object_mut().unwrap();
        let (o, z) = (
            features.remove("orientation_deg").unwrap(),
            features.remove("zigzag_angle_deg").unwrap(),
        );
        features.insert(
            "orientation".into(),
            (o.as_f64().unwrap().to_radians()).into(),
        );
        features.insert("zigzag_angle".into(), z);
        let read = Status::parse(old.to_string().as_bytes()).unwrap();
        let g = read.features.unwrap();
        assert!(
            (g.orientation_deg - f.orientation_deg).abs() < 1e-12,
            "{} vs {}",
            g.orientation_deg,
            f.orientation_deg
        );
        assert_eq!(g.zigzag_angle_deg, f.zigzag_angle_deg);
        assert!(read.to_json().contains("\"orientation_deg\""));
    }
}
