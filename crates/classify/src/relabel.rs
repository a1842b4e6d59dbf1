//! Labels of finished runs redone under the current rules from the features
//! their records already hold, so no state is needed: after a change of the
//! rules, `classify relabel DIR` brings a results folder's `runs/*/status.json`
//! and `summary.csv` up to date (the sweep rebuilds the summary from the
//! former, committed results may have only the latter), and `classify diagram
//! DIR` then redraws the diagram.
//!
//! The run's phase is measured again beside its label ([`crate::phase`]): from
//! the run folder's `timeseries.csv` and `params.json` where it has them, else
//! from the whole-run T1 rate and D_eff its records hold. Statuses of rules ≤ 4
//! carry that T1 rate among their features; it moves to the phase.

use std::path::{Path, PathBuf};

use epimorph_core::state::write_atomic;

use crate::features::Features;
use crate::labels::{Label, Morphology, label};
use crate::phase::{self, PhaseReading, Rates};

#[derive(Debug, thiserror::Error)]
pub enum RelabelError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: not a run status: {source}")]
    Json {
        path: PathBuf,
        #[source]
        source: serde_json::Error,
    },
    #[error("{path}: not a summary table: {source}")]
    Csv {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error("{path}: column `{column}` is missing; expected a sweep's summary.csv")]
    Column { path: PathBuf, column: &'static str },
    #[error("{path}: {message}")]
    Series { path: PathBuf, message: String },
    #[error("{path}, row {row}: feature column `{column}` is missing or not a number")]
    Feature {
        path: PathBuf,
        row: usize,
        column: &'static str,
    },
}

/// A run whose label the current rules change.
#[derive(Clone, Debug, PartialEq)]
pub struct Change {
    pub run_id: String,
    pub from: Morphology,
    pub to: Morphology,
}

/// What [`relabel`] did: labelled rows of `summary.csv`, run statuses
/// rewritten, and the labels that changed (from the summary, else the runs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Relabelled {
    pub summary_rows: usize,
    pub statuses: usize,
    pub changes: Vec<Change>,
}

/// Relabels the finished runs of the results folder `dir` under the current
/// rules, rewriting each file atomically (a file whose labels all stay as
/// they are is still rewritten, with the current rules version).
pub fn relabel(dir: &Path) -> Result<Relabelled, RelabelError> {
    let mut done = Relabelled::default();
    let mut run_changes = Vec::new();
    let mut phases = std::collections::HashMap::new();
    let runs = dir.join("runs");
    if runs.is_dir() {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&runs)
            .map_err(io(&runs))?
            .filter_map(|e| e.ok().map(|e| e.path().join("status.json")))
            .filter(|p| p.is_file())
            .collect();
        paths.sort();
        for path in paths {
            if let Some((change, phase)) = relabel_status(&path)? {
                done.statuses += 1;
                run_changes.extend(change);
                if let (Some(id), Some(phase)) = (path.parent().and_then(Path::file_name), phase) {
                    phases.insert(id.to_string_lossy().into_owned(), phase);
                }
            }
        }
    }
    let summary = dir.join("summary.csv");
    if summary.is_file() {
        let (rows, changes) = relabel_summary(&summary, &phases)?;
        done.summary_rows = rows;
        done.changes = changes;
    } else {
        done.changes = run_changes;
    }
    Ok(done)
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> RelabelError + '_ {
    move |source| RelabelError::Io {
        path: path.into(),
        source,
    }
}

/// The phase of the run in folder `dir` whose status is `status`: the whole
/// run's T1 rate from its T1 count, cell count and start time (`params.json`),
/// else `old_rate`; the late rate from `timeseries.csv`; D_eff from the status.
fn run_phase(
    dir: &Path,
    status: &serde_json::Value,
    old_rate: Option<f64>,
) -> Result<Option<PhaseReading>, RelabelError> {
    let params = std::fs::read_to_string(dir.join("params.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
    let n_cells = params.as_ref().and_then(|p| {
        let n = |k: &str| p.get(k).and_then(serde_json::Value::as_u64);
        Some((n("rows")? * n("cols")?) as usize)
    });
    let t_start = params
        .as_ref()
        .and_then(|p| p["params"]["t_start"].as_f64())
        .unwrap_or(0.0);
    let d_eff = status["d_eff"].as_f64();
    let rates = match (n_cells, status["t1_merged"].as_u64(), status["t"].as_f64()) {
        (Some(n), Some(merged), Some(t)) => {
            let path = dir.join("timeseries.csv");
            let series = std::fs::read_to_string(&path).ok();
            Rates::of_run(merged, n, (t_start, t), series.as_deref(), d_eff)
                .map_err(|message| RelabelError::Series { path, message })?
        }
        _ => Rates {
            t1_rate: old_rate,
            t1_rate_late: None,
            d_eff,
        },
    };
    Ok(PhaseReading::of(rates))
}

/// What relabelling one run did: its label's change, if any, and its phase.
type RunRelabelled = (Option<Change>, Option<PhaseReading>);

/// Relabels one `status.json` that holds features and measures its phase:
/// `Some((change if any, phase))`; `None` for a run without features (failed,
/// or not labelled).
fn relabel_status(path: &Path) -> Result<Option<RunRelabelled>, RelabelError> {
    let json = |source| RelabelError::Json {
        path: path.into(),
        source,
    };
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let mut status: serde_json::Value = serde_json::from_str(&text).map_err(json)?;
    let features = match status.get("features") {
        Some(f) if !f.is_null() => f.clone(),
        _ => return Ok(None),
    };
    let old_rate = features.get("t1_rate").and_then(serde_json::Value::as_f64);
    let features: Features = serde_json::from_value(features).map_err(json)?;
    let new = label(&features);
    let old: Option<Label> = status
        .get("label")
        .and_then(|l| serde_json::from_value(l.clone()).ok());
    let dir = path.parent().unwrap_or(Path::new("."));
    let phase = run_phase(dir, &status, old_rate)?;
    status["features"] = serde_json::to_value(features).map_err(json)?;
    status["label"] = serde_json::to_value(new).map_err(json)?;
    status["phase"] = serde_json::to_value(phase).map_err(json)?;
    let text = serde_json::to_string_pretty(&status).map_err(json)?;
    write_atomic(path, text.as_bytes()).map_err(io(path))?;
    let run_id = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let change = old
        .filter(|o| o.morphology != new.morphology)
        .map(|o| Change {
            run_id,
            from: o.morphology,
            to: new.morphology,
        });
    Ok(Some((change, phase)))
}

/// Relabels the labelled rows of `summary.csv` and writes their phase (from
/// `phases`, the run statuses', else from the row's own T1 rate and D_eff),
/// adding the phase columns a summary of rules ≤ 4 lacks; returns the number
/// of rows and the labels that changed.
fn relabel_summary(
    path: &Path,
    phases: &std::collections::HashMap<String, PhaseReading>,
) -> Result<(usize, Vec<Change>), RelabelError> {
    let csv_err = |source| RelabelError::Csv {
        path: path.into(),
        source,
    };
    let mut reader = csv::Reader::from_path(path).map_err(csv_err)?;
    let mut header = reader.headers().map_err(csv_err)?.clone();
    for column in std::iter::once("t1_rate").chain(phase::COLUMNS) {
        if !header.iter().any(|h| h == column) {
            header.push_field(column);
        }
    }
    let at = |column: &'static str| {
        header
            .iter()
            .position(|h| h == column)
            .ok_or(RelabelError::Column {
                path: path.into(),
                column,
            })
    };
    let (id, label_at, confidence_at, version_at) = (
        at("run_id")?,
        at("label")?,
        at("confidence")?,
        at("rules_version")?,
    );
    let rate_at = at("t1_rate")?;
    let d_eff_at = header.iter().position(|h| h == "d_eff");
    let phase_at = phase::COLUMNS.map(|c| at(c).expect("added above"));
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record(&header).map_err(csv_err)?;
    let (mut rows, mut changes) = (0, Vec::new());
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(csv_err)?;
        let mut fields: Vec<String> = record.iter().map(String::from).collect();
        fields.resize(header.len(), String::new());
        if !fields[label_at].is_empty() {
            let column = |name: &str| header.iter().position(|h| h == name).map(|k| &record[k]);
            let features =
                Features::from_columns(column).map_err(|column| RelabelError::Feature {
                    path: path.into(),
                    row: i + 2,
                    column,
                })?;
            let new = label(&features);
            if let Ok(old) = fields[label_at].parse::<Morphology>()
                && old != new.morphology
            {
                changes.push(Change {
                    run_id: fields[id].clone(),
                    from: old,
                    to: new.morphology,
                });
            }
            fields[label_at] = new.morphology.to_string();
            fields[confidence_at] = new.confidence.to_string();
            fields[version_at] = new.rules_version.to_string();
            let number = |k: usize| fields[k].parse::<f64>().ok();
            let phase = phases.get(&fields[id]).copied().or_else(|| {
                PhaseReading::of(Rates {
                    t1_rate: number(rate_at),
                    t1_rate_late: None,
                    d_eff: d_eff_at.and_then(number),
                })
            });
            let opt = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
            let [p, c, m, late] = phase_at;
            match phase {
                Some(ph) => {
                    fields[rate_at] = opt(ph.rates.t1_rate);
                    fields[p] = ph.phase.to_string();
                    fields[c] = ph.confidence.to_string();
                    fields[m] = ph.measure.to_string();
                    fields[late] = opt(ph.rates.t1_rate_late);
                }
                None => {
                    for k in phase_at {
                        fields[k].clear();
                    }
                }
            }
            rows += 1;
        }
        writer.write_record(&fields).map_err(csv_err)?;
    }
    let bytes = writer.into_inner().map_err(|e| RelabelError::Io {
        path: path.into(),
        source: e.into_error(),
    })?;
    write_atomic(path, &bytes).map_err(io(path))?;
    Ok((rows, changes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::COLUMNS;

    /// The Fig. 5b state's features (the committed `results/fig5b` run): a
    /// solid tissue of small isolated bumps, which rules v2 called a labyrinth.
    fn fig5b() -> Features {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/fig5b/summary.csv");
        let mut reader = csv::Reader::from_path(path).unwrap();
        let header = reader.headers().unwrap().clone();
        let record = reader.records().next().unwrap().unwrap();
        Features::from_columns(|name| header.iter().position(|h| h == name).map(|k| &record[k]))
            .unwrap()
    }

    /// A results folder of rules v2: the run's T1 rate among its features,
    /// no phase columns; the run folder keeps its time series and parameters.
    #[test]
    fn relabelling_updates_the_labels_and_measures_the_phase_apart() {
        let dir = std::env::temp_dir().join(format!("epimorph-relabel-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("runs/r1")).unwrap();
        let f = fig5b();
        let mut old_features = serde_json::to_value(f).unwrap();
        old_features["t1_rate"] = serde_json::json!(0.0025);
        let v2 = r#"{"morphology":"labyrinth","confidence":0.98,"rules_version":2}"#;
        let status = format!(
            r#"{{"status":"done","wall_s":1.5,"t":1000.0,"t1_merged":10240,"d_eff":null,"features":{old_features},"label":{v2}}}"#
        );
        std::fs::write(dir.join("runs/r1/status.json"), &status).unwrap();
        std::fs::write(
            dir.join("runs/r1/params.json"),
            r#"{"rows":64,"cols":64,"params":{"t_start":0.0}}"#,
        )
        .unwrap();
        // Every T1 while buckling (t ≤ 500), none in the last quarter: solid.
        let series: String = (0..=10)
            .map(|k| format!("{},{}\n", 100 * k, 2048 * k.min(5)))
            .collect();
        std::fs::write(
            dir.join("runs/r1/timeseries.csv"),
            format!("t,t1_merged\n{series}"),
        )
        .unwrap();
        // A pending run (no label) and a labelled one.
        let header = format!(
            "run_id,status,d_eff,{},t1_rate,label,confidence,rules_version",
            COLUMNS.join(",")
        );
        let pending = format!("r0,pending,{}", ",".repeat(COLUMNS.len() + 4));
        let done = format!("r1,done,,{},0.0025,labyrinth,0.98,2", f.values().join(","));
        std::fs::write(
            dir.join("summary.csv"),
            format!("{header}\n{pending}\n{done}\n"),
        )
        .unwrap();

        let r = relabel(&dir).unwrap();
        assert_eq!((r.summary_rows, r.statuses), (1, 1));
        let change = Change {
            run_id: "r1".into(),
            from: Morphology::Labyrinth,
            to: Morphology::Previlli,
        };
        assert_eq!(r.changes, vec![change]);
        let now = label(&f);
        assert_eq!(now.morphology, Morphology::Previlli);
        let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        let expected = format!(
            "{header},phase,phase_confidence,phase_measure,t1_rate_late\n{pending},,,,\nr1,done,,{},0.0025,previlli,{},{},solid,1,t1_rate_late,0\n",
            f.values().join(","),
            now.confidence,
            now.rules_version
        );
        assert_eq!(summary, expected);
        let s: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("runs/r1/status.json")).unwrap(),
        )
        .unwrap();
        let keys: Vec<&str> = s.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "status",
                "wall_s",
                "t",
                "t1_merged",
                "d_eff",
                "features",
                "label",
                "phase"
            ]
        );
        assert_eq!(s["label"]["morphology"], "previlli");
        assert_eq!(s["label"]["rules_version"], now.rules_version);
        assert!(s["features"].get("t1_rate").is_none(), "{s}");
        assert_eq!(
            serde_json::from_value::<Features>(s["features"].clone()).unwrap(),
            f
        );
        let phase: PhaseReading = serde_json::from_value(s["phase"].clone()).unwrap();
        assert_eq!(phase.phase, crate::phase::Phase::Solid);
        assert_eq!(phase.rates.t1_rate, Some(0.0025));
        assert_eq!(phase.rates.t1_rate_late, Some(0.0));
        // Again: nothing left to change, the same files.
        assert_eq!(relabel(&dir).unwrap().changes, vec![]);
        assert_eq!(
            std::fs::read_to_string(dir.join("summary.csv")).unwrap(),
            expected
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_summary_with_a_garbled_feature_names_its_row_and_column() {
        let dir = std::env::temp_dir().join(format!("epimorph-relabel-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = fig5b();
        let header = format!(
            "run_id,{},label,confidence,rules_version",
            COLUMNS.join(",")
        );
        let row =
            format!("r1,{},labyrinth,0.98,2", f.values().join(",")).replace(",104,", ",many,");
        std::fs::write(dir.join("summary.csv"), format!("{header}\n{row}\n")).unwrap();
        let e = relabel(&dir).unwrap_err().to_string();
        assert!(
            e.ends_with("summary.csv, row 2: feature column `bumps` is missing or not a number"),
            "{e}"
        );
        // Nothing was rewritten.
        let kept = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
        assert_eq!(kept, format!("{header}\n{row}\n"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
