//! Labels of finished runs redone under the current rules from what their
//! records already hold, so no state is needed: the final state's scene
//! (`scene.json`, from which the features are computed again) where the run
//! keeps one, else the features its status and `summary.csv` hold (the basal
//! surface taken parallel to the apical one where they keep no basal
//! features: [`crate::features::Surfaces::parallel`]). After a change of the
//! rules, `classify relabel DIR` brings a results folder's run statuses and
//! `summary.csv` up to date (the sweep rebuilds the summary from the former,
//! committed results may have only the latter), and `classify diagram DIR`
//! then redraws the diagram. A summary of an older header is rewritten in the
//! current one (the migration of results written before the store).
//!
//! The run's phase is measured again beside its label ([`crate::phase`]): from
//! the run folder's time series and parameters where it has them, else from
//! the whole-run T1 rate and D_eff its records hold. Statuses of rules ≤ 4
//! carry that T1 rate among their features; it moves to the phase.

use std::collections::HashMap;
use std::path::Path;

use crate::features::Surfaces;
use crate::labels::{Morphology, label};
use crate::phase::{PhaseReading, Rates};
use crate::store::lock::{Claim, ClaimError, live_holder};
use crate::store::status::Status;
use crate::store::{Folder, Record, RunFolder, StoreError, summary};

#[derive(Debug, thiserror::Error)]
pub enum RelabelError {
    #[error(transparent)]
    Store(#[from] StoreError),
    #[error("{path}, row {row}: feature column `{column}` is missing or not a number")]
    Feature {
        path: std::path::PathBuf,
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
/// rewritten, the labels that changed (from the summary, else the runs), and
/// the rows of the runs' morphology series relabelled and changed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Relabelled {
    pub summary_rows: usize,
    pub statuses: usize,
    pub changes: Vec<Change>,
    pub series_rows: usize,
    pub series_changes: usize,
    /// Runs in progress (held by a live sweep), left to it.
    pub in_progress: usize,
    /// What making `summary.csv` true of the run folders found, a line each.
    pub warnings: Vec<String>,
}

/// Relabels the finished runs of the results folder `dir` under the current
/// rules, rewriting each file atomically (a file whose labels all stay as
/// they are is still rewritten, with the current rules version). Every file
/// is read and checked before any is written. The caller holds the folder's
/// lock ([`crate::store::lock::FolderLock`]); each run is rewritten under
/// its claim, and runs in progress are left to their sweep.
pub fn relabel(dir: &Path) -> Result<Relabelled, RelabelError> {
    let folder = Folder::new(dir);
    if !folder.summary().is_file() && !folder.runs().is_dir() {
        return Err(StoreError::Corrupt {
            path: dir.into(),
            message: "not a results folder: it has neither summary.csv nor runs/".into(),
        }
        .into());
    }
    let summary_path = folder.summary();
    let rows = if summary_path.is_file() {
        Some(summary::read(&summary_path)?)
    } else {
        None
    };
    // Only finished runs are relabelled, each under its claim: a run in
    // progress (its series still growing) is its sweep's, left as it is.
    let records = folder.records()?;
    let mut finished = Vec::new();
    let mut done = Relabelled::default();
    for run in folder.run_folders()? {
        match records.of(&run.id())? {
            Record::Finished(_) => finished.push(run),
            _ if live_holder(&run.claim()).is_some() => done.in_progress += 1,
            _ => {}
        }
    }
    // Every file read and checked before any is written.
    for run in &finished {
        relabelled(run)?;
    }
    let mut run_changes = Vec::new();
    let mut phases = HashMap::new();
    let mut surfaces = HashMap::new();
    for run in finished {
        let _claim = match Claim::take(&run.claim()) {
            Ok(claim) => claim,
            Err(ClaimError::Held { .. } | ClaimError::OtherHost { .. }) => {
                done.in_progress += 1;
                continue;
            }
            Err(e) => return Err(StoreError::from(e).into()),
        };
        let Some(r) = relabelled(&run)? else {
            continue;
        };
        if let Some(shapes) = &r.shapes {
            done.series_changes += r.series_changes;
            done.series_rows += shapes.len();
            run.write_shapes(shapes)?;
        }
        if let Some((status, change)) = r.status {
            run_changes.extend(change);
            run.write_status(&status)?;
            if let Some(phase) = status.phase {
                phases.insert(run.id(), phase);
            }
            // A row's basal cells are the measured ones only, never the
            // parallel surface a record without them is labelled with.
            if let (Some(apical), Some(basal)) = (status.features, status.basal_features) {
                surfaces.insert(run.id(), Surfaces { apical, basal });
            }
            done.statuses += 1;
        }
    }
    match rows {
        Some(mut rows) => {
            done.changes = relabel_rows(&summary_path, &mut rows, &phases, &surfaces)?;
            done.summary_rows = rows.iter().filter(|r| r.label.label.is_some()).count();
            summary::write(&summary_path, &rows)?;
        }
        None => done.changes = run_changes,
    }
    // A folder with run folders: the table then says what they hold (a
    // folder of a table alone, results kept before the runs' records, is
    // relabelled as a table).
    if folder.runs().is_dir() && summary_path.is_file() {
        let (_, replaced) = folder.reconcile_summary()?;
        done.warnings = replaced.warnings(&summary_path);
    }
    Ok(done)
}

/// A finished run's files relabelled: its morphology series (with the
/// rows whose label changed) and its status (with the change of its label).
struct RunRelabelled {
    shapes: Option<Vec<crate::store::series::ShapeRow>>,
    series_changes: usize,
    status: Option<(Status, Option<Change>)>,
}

/// The run's files as the current rules label them; `None` where it has
/// neither a series nor a labelled status.
fn relabelled(run: &RunFolder) -> Result<Option<RunRelabelled>, RelabelError> {
    let mut series_changes = 0;
    let shapes = run.read_shapes()?.map(|mut shapes| {
        for row in &mut shapes {
            let new = label(&row.surfaces());
            series_changes += usize::from(new.morphology != row.label.morphology);
            row.label = new;
        }
        shapes
    });
    let scene = run.read_scene()?;
    let status = match run.read_status()? {
        Some(mut status) if status.features.is_some() => {
            if let Some(scene) = &scene {
                let s = Surfaces::of(scene);
                status.features = Some(s.apical);
                status.basal_features = Some(s.basal);
            }
            let new = label(&status.surfaces().expect("checked"));
            let change = status
                .label
                .filter(|o| o.morphology != new.morphology)
                .map(|old| Change {
                    run_id: run.id(),
                    from: old.morphology,
                    to: new.morphology,
                });
            let legacy_rate = std::fs::read(run.status())
                .ok()
                .and_then(|b| Status::legacy_t1_rate(&b));
            status.label = Some(new);
            status.phase = run_phase(run, &status, legacy_rate)?;
            Some((status, change))
        }
        _ => None,
    };
    if shapes.is_none() && status.is_none() {
        return Ok(None);
    }
    Ok(Some(RunRelabelled {
        shapes,
        series_changes,
        status,
    }))
}

/// The phase of the run in `run` whose status is `status`: the whole run's T1
/// rate from its T1 count, cell count and start time (`params.json`), else
/// `old_rate`; the late rate from `timeseries.csv`; D_eff from the status.
fn run_phase(
    run: &RunFolder,
    status: &Status,
    old_rate: Option<f64>,
) -> Result<Option<PhaseReading>, RelabelError> {
    let rates = match run.read_start() {
        Some((n_cells, t_start)) => {
            let series = run.read_timeseries()?;
            Rates::of_run(
                status.t1_merged,
                n_cells,
                (t_start, status.t),
                series.map(|s| s.t1_samples()).as_deref(),
                status.d_eff,
            )
        }
        None => Rates {
            t1_rate: old_rate,
            t1_rate_late: None,
            d_eff: status.d_eff,
        },
    };
    Ok(PhaseReading::of(rates))
}

/// Relabels the labelled rows of a summary and sets their phase (from
/// `phases`, the run statuses', else from the row's own T1 rate and D_eff)
/// and their features (from `surfaces`, those the statuses now hold, else
/// the row's own); returns the labels that changed.
fn relabel_rows(
    path: &Path,
    rows: &mut [summary::SummaryRow],
    phases: &HashMap<String, PhaseReading>,
    surfaces: &HashMap<String, Surfaces>,
) -> Result<Vec<Change>, RelabelError> {
    let mut changes = Vec::new();
    for (i, row) in rows.iter_mut().enumerate() {
        let Some(old) = row.label.label else {
            continue;
        };
        if let Some(s) = surfaces.get(&row.run.run_id) {
            row.feature_cells = summary::feature_cells(&s.apical);
            row.set_basal(Some(&s.basal));
        }
        let surfaces = row
            .surfaces()
            .map_err(|column| RelabelError::Feature {
                path: path.into(),
                row: i + 2,
                column,
            })?
            .ok_or(RelabelError::Feature {
                path: path.into(),
                row: i + 2,
                column: crate::features::COLUMNS[0],
            })?;
        let new = label(&surfaces);
        if old != new.morphology {
            changes.push(Change {
                run_id: row.run.run_id.clone(),
                from: old,
                to: new.morphology,
            });
        }
        let l = &mut row.label;
        l.label = Some(new.morphology);
        l.confidence = Some(new.confidence);
        l.uncertain = Some(new.uncertain());
        l.rules_version = Some(new.rules_version);
        let phase = phases.get(&row.run.run_id).copied().or_else(|| {
            PhaseReading::of(Rates {
                t1_rate: l.t1_rate,
                t1_rate_late: None,
                d_eff: row.outcome.d_eff,
            })
        });
        l.phase = phase.map(|p| p.phase);
        l.phase_confidence = phase.map(|p| p.confidence);
        l.phase_measure = phase.map(|p| p.measure);
        l.t1_rate_late = phase.and_then(|p| p.rates.t1_rate_late);
        if let Some(p) = phase {
            l.t1_rate = p.rates.t1_rate;
        }
    }
    Ok(changes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::Features;
    use crate::labels::Label;
    use crate::phase::Phase;
    use crate::store::series::{Observation, TimeSeries};
    use crate::store::summary::{RowStatus, RunColumns, SummaryRow};

    /// The Fig. 5b state's features (the committed `results/fig5b` run): a
    /// solid tissue of small isolated bumps, which rules v2 called a labyrinth.
    fn fig5b() -> Features {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/fig5b/summary.csv");
        summary::read(&path).unwrap()[0]
            .features()
            .unwrap()
            .unwrap()
    }

    /// A summary of rules ≤ 4: the current columns but the phase's.
    fn old_table(rows: &[SummaryRow]) -> String {
        let text = String::from_utf8(summary::to_csv(rows)).unwrap();
        let keep = SummaryRow::header().len() - crate::phase::COLUMNS.len();
        text.lines()
            .map(|l| l.split(',').take(keep).collect::<Vec<_>>().join(",") + "\n")
            .collect()
    }

    /// A results folder of rules v2: the run's T1 rate among its features,
    /// no phase columns; the run folder keeps its time series and parameters.
    #[test]
    fn relabelling_updates_the_labels_and_measures_the_phase_apart() {
        let dir = std::env::temp_dir().join(format!("epimorph-relabel-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let folder = Folder::new(&dir);
        let run = folder.run("r1");
        std::fs::create_dir_all(run.dir()).unwrap();
        let f = fig5b();
        let mut old_features = serde_json::to_value(f).unwrap();
        old_features["t1_rate"] = serde_json::json!(0.0025);
        let v2 = r#"{"morphology":"labyrinth","confidence":0.98,"rules_version":2}"#;
        let status = format!(
            r#"{{"status":"done","reason":null,"failed_at":null,"wall_s":1.5,"steps":10,"t":1000.0,"delta_z_apical":0.5,"energy":1.0,"max_volume_error":0.0,"mean_height":1.6,"t1_merged":10240,"t1_refused":0,"msd":null,"d_eff":null,"features":{old_features},"label":{v2}}}"#
        );
        std::fs::write(run.status(), &status).unwrap();
        std::fs::write(
            run.params(),
            r#"{"id":"r1","seed":1,"replica":0,"rows":64,"cols":64,"params":{"sigma":0.0,"dt":0.01,"dt_max":null,"t_start":0.0},"t_end":1000.0,"alpha_plus_beta":2.0,"beta_minus_alpha":0.0,"strain_mode":"uniaxial-x","duration":1000.0,"eps":[0.2775,0.0]}"#,
        )
        .unwrap();
        // Its record kept without its state, as committed results are.
        std::fs::write(folder.states_not_kept(), "r1\n").unwrap();
        // Every T1 while buckling (t ≤ 500), none in the last quarter: solid.
        let series = TimeSeries {
            terms: Vec::new(),
            rows: (0..=10)
                .map(|k| Observation {
                    t: 100.0 * k as f64,
                    t1_merged: 2048 * k.min(5),
                    ..Observation::default()
                })
                .collect(),
        };
        run.write_timeseries(&series).unwrap();
        // A pending run (no label) and a labelled one.
        let columns = |id: &str| RunColumns {
            run_id: id.into(),
            ..RunColumns::default()
        };
        let pending = SummaryRow::of(columns("r0"), None);
        let mut done = SummaryRow::of(columns("r1"), Some(&serde_json::from_str(&status).unwrap()));
        done.label.t1_rate = Some(0.0025);
        std::fs::write(folder.summary(), old_table(&[pending, done])).unwrap();

        // Its morphology series, labelled by rules v2.
        let old_label: Label = serde_json::from_str(v2).unwrap();
        let shapes = |label| {
            vec![crate::store::series::ShapeRow {
                t: 500.0,
                features: f,
                basal: None,
                label,
            }]
        };
        run.write_shapes(&shapes(old_label)).unwrap();

        let r = relabel(&dir).unwrap();
        assert_eq!((r.summary_rows, r.statuses), (1, 1));
        assert_eq!((r.series_rows, r.series_changes), (1, 1));
        assert_eq!(
            run.read_shapes().unwrap(),
            Some(shapes(label(&Surfaces::parallel(f))))
        );
        let change = Change {
            run_id: "r1".into(),
            from: Morphology::Labyrinth,
            to: Morphology::Previlli,
        };
        assert_eq!(r.changes, vec![change]);
        let now = label(&Surfaces::parallel(f));
        assert_eq!(now.morphology, Morphology::Previlli);
        let text = std::fs::read_to_string(folder.summary()).unwrap();
        assert!(
            text.starts_with(&SummaryRow::header().join(",")),
            "migrated"
        );
        let rows = summary::read(&folder.summary()).unwrap();
        assert_eq!(rows[0].outcome.status, RowStatus::Pending);
        assert_eq!(rows[0].label.label, None);
        let l = &rows[1].label;
        assert_eq!(l.label, Some(Morphology::Previlli));
        assert_eq!(l.rules_version, Some(now.rules_version));
        assert_eq!(l.phase, Some(Phase::Solid));
        assert_eq!((l.t1_rate, l.t1_rate_late), (Some(0.0025), Some(0.0)));
        assert_eq!(rows[1].features().unwrap(), Some(f));

        let s = run.read_status().unwrap().unwrap();
        assert_eq!(s.label, Some(now));
        assert_eq!(s.features, Some(f));
        let phase = s.phase.unwrap();
        assert_eq!(phase.phase, Phase::Solid);
        assert_eq!(phase.rates.t1_rate, Some(0.0025));
        assert_eq!(phase.rates.t1_rate_late, Some(0.0));
        let written: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(run.status()).unwrap()).unwrap();
        assert!(written["features"].get("t1_rate").is_none(), "{written}");
        // Again: nothing left to change, the same files.
        let again = relabel(&dir).unwrap();
        assert_eq!((again.changes, again.series_changes), (vec![], 0));
        assert_eq!(std::fs::read_to_string(folder.summary()).unwrap(), text);

        // A run in progress (no status yet, its series growing, its claim
        // held) is its sweep's, and so is a finished run a sweep holds:
        // both are left as they are, and counted.
        let going = folder.run("r2");
        std::fs::create_dir_all(going.dir()).unwrap();
        going.write_shapes(&shapes(old_label)).unwrap();
        let _going = crate::store::lock::Claim::take(&going.claim()).unwrap();
        std::fs::write(run.status(), &status).unwrap();
        let _held = crate::store::lock::Claim::take(&run.claim()).unwrap();
        let before = |r: &RunFolder| {
            (
                std::fs::read(r.morphology()).unwrap(),
                std::fs::read(r.status()).ok(),
            )
        };
        let (going_before, held_before) = (before(&going), before(&run));
        let r = relabel(&dir).unwrap();
        assert_eq!((r.in_progress, r.statuses, r.series_rows), (2, 0, 0));
        assert_eq!(before(&going), going_before);
        assert_eq!(before(&run), held_before);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_summary_with_a_garbled_feature_names_its_row_and_column() {
        let dir = std::env::temp_dir().join(format!("epimorph-relabel-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.csv");
        let mut row = summary::read(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/fig5b/summary.csv"),
        )
        .unwrap()
        .remove(0);
        let bumps = crate::features::COLUMNS
            .iter()
            .position(|c| *c == "bumps")
            .unwrap();
        row.feature_cells[bumps] = Some("many".into());
        let text = summary::to_csv([&row]);
        std::fs::write(&path, &text).unwrap();
        let e = relabel(&dir).unwrap_err().to_string();
        assert!(
            e.ends_with("summary.csv, row 2: feature column `bumps` is missing or not a number"),
            "{e}"
        );
        // Nothing was rewritten.
        assert_eq!(std::fs::read(&path).unwrap(), text);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
