//! The long tables of a results folder: `timeseries_all.csv` and
//! `morphology_all.csv`, every run's `timeseries.csv` and `morphology.csv`
//! stacked, each row led by its run's id, parameters ([`RunColumns`]), the
//! seed again as 16 hex digits (`seed_hex`, for readers without unsigned
//! 64-bit integers) and where the run stands. One `read_csv` and a
//! `group_by` give any curve of the paper, without gluing files by path.
//!
//! Runs go in parameter order (strain mode, α+β, β−α, σ, T, replica), rows in
//! time order. Runs whose series carry different energy terms share one
//! header, the union of their terms in first-seen order, with empty cells
//! where a run has no such term.

use std::cmp::Ordering;
use std::path::{Path, PathBuf};

use super::reconcile::Missing;
use super::series::{ShapeRow, TimeSeries};
use super::summary::{RowStatus, RunColumns};
use super::{Folder, Record, RunFolder, StoreError, table, write_atomic};
use epimorph_core::files::FileError;

/// Columns every long table leads with, after the run's parameters.
const SEED_HEX: &str = "seed_hex";
const STATUS: &str = "status";
/// What [`collect`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Collected {
    /// Runs with a time series, and their rows in `timeseries_all.csv`.
    pub timeseries_runs: usize,
    pub timeseries_rows: usize,
    /// Runs with a morphology series, and their rows in `morphology_all.csv`.
    pub morphology_runs: usize,
    pub morphology_rows: usize,
    pub timeseries: PathBuf,
    /// `None` where no run has a morphology series (the file is not written).
    pub morphology: Option<PathBuf>,
    /// Run folders whose records are not whole (they stand pending).
    pub incomplete: Vec<Missing>,
}

/// A run's leading cells: its parameters, `seed_hex` and its status.
fn lead_header() -> Vec<String> {
    let mut h = table::names::<RunColumns>();
    h.push(SEED_HEX.into());
    h.push(STATUS.into());
    h
}

/// A value as a typed cell: a float always with a decimal point (`10.0`,
/// not `10`), so that a reader infers a column of floats as floats even
/// where its first rows happen to be whole; integers and text as they are.
fn typed(value: &serde_json::Value) -> String {
    match value {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Number(n) if n.is_f64() => float(n.as_f64().unwrap_or(f64::NAN)),
        serde_json::Value::Number(n) => n.to_string(),
        other => other.to_string(),
    }
}

fn float(x: f64) -> String {
    if x.is_finite() && x.fract() == 0.0 {
        format!("{x:.1}")
    } else {
        x.to_string()
    }
}

/// The named cells of a flat serde struct, typed.
fn named_cells<T: serde::Serialize>(x: &T) -> Vec<(String, String)> {
    match serde_json::to_value(x) {
        Ok(serde_json::Value::Object(map)) => {
            map.iter().map(|(k, v)| (k.clone(), typed(v))).collect()
        }
        _ => unreachable!("a struct of scalars serialises as a map"),
    }
}

fn lead_cells(run: &RunColumns, status: RowStatus) -> Vec<String> {
    let mut cells: Vec<String> = named_cells(run).into_iter().map(|(_, c)| c).collect();
    cells.push(format!("{:016x}", run.seed));
    cells.push(
        serde_json::to_value(status)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_default(),
    );
    cells
}

/// The order of runs in a long table.
fn parameter_order(a: &RunColumns, b: &RunColumns) -> Ordering {
    a.strain_mode
        .cmp(&b.strain_mode)
        .then(a.alpha_plus_beta.total_cmp(&b.alpha_plus_beta))
        .then(a.beta_minus_alpha.total_cmp(&b.beta_minus_alpha))
        .then(a.sigma.total_cmp(&b.sigma))
        .then(
            a.duration
                .unwrap_or(f64::NAN)
                .total_cmp(&b.duration.unwrap_or(f64::NAN)),
        )
        .then(a.replica.cmp(&b.replica))
        .then(a.run_id.cmp(&b.run_id))
}

/// A run folder that has its parameters, with them and its status.
struct Entry {
    folder: RunFolder,
    run: RunColumns,
    status: RowStatus,
}

/// The run folders with their parameters, each standing as its record says
/// (a status whose record is not whole stands pending, and is named in
/// `incomplete`).
fn entries(folder: &Folder, incomplete: &mut Vec<Missing>) -> Result<Vec<Entry>, StoreError> {
    let records = folder.records()?;
    let mut entries = Vec::new();
    for f in folder.run_folders()? {
        let Some(run) = f.read_columns()? else {
            if f.status().exists() || f.timeseries().exists() {
                incomplete.push(Missing {
                    run_id: f.id(),
                    lacks: vec!["params.json"],
                });
            }
            continue;
        };
        let status = match records.of(&run.run_id)? {
            Record::Finished(s) => s.outcome.into(),
            Record::Incomplete { lacks, .. } => {
                incomplete.push(Missing {
                    run_id: run.run_id.clone(),
                    lacks,
                });
                RowStatus::Pending
            }
            Record::Unfinished => RowStatus::Pending,
        };
        entries.push(Entry {
            folder: f,
            run,
            status,
        });
    }
    entries.sort_by(|a, b| parameter_order(&a.run, &b.run));
    Ok(entries)
}

/// A record of `header`'s columns from a row's named cells (empty where
/// the row has no such column), after the run's leading cells.
fn record(lead: &[String], header: &[String], cells: &[(String, String)]) -> csv::StringRecord {
    let mut record: csv::StringRecord = lead.iter().cloned().collect();
    for name in header {
        let cell = cells
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, c)| c.as_str());
        record.push_field(cell.unwrap_or(""));
    }
    record
}

/// Stacks the time series of `entries` into one table.
fn timeseries_table(entries: &[Entry]) -> Result<(Vec<u8>, usize, usize), StoreError> {
    let mut series: Vec<(&Entry, TimeSeries)> = Vec::new();
    for e in entries {
        if let Some(s) = TimeSeries::read(&e.folder.timeseries())? {
            series.push((e, s));
        }
    }
    let mut terms: Vec<String> = Vec::new();
    for (_, s) in &series {
        for t in &s.terms {
            if !terms.contains(t) {
                terms.push(t.clone());
            }
        }
    }
    let columns = TimeSeries::new(terms.clone()).header();
    let mut header = lead_header();
    header.extend(columns.iter().cloned());
    let mut records = Vec::new();
    for (e, s) in &series {
        let lead = lead_cells(&e.run, e.status);
        // The terms' columns are named as the series names them.
        let term_names = TimeSeries::new(s.terms.clone()).header();
        let term_names: Vec<&String> = term_names
            .iter()
            .filter(|h| !columns_of_observation().contains(h))
            .collect();
        for o in &s.rows {
            let mut cells = named_cells(o);
            cells.extend(
                term_names
                    .iter()
                    .zip(&o.energy_terms)
                    .map(|(name, &v)| (name.to_string(), float(v))),
            );
            records.push(record(&lead, &columns, &cells));
        }
    }
    let rows = records.len();
    Ok((table::to_csv(&header, records), series.len(), rows))
}

/// The columns of an observation's own fields.
fn columns_of_observation() -> Vec<String> {
    table::names::<super::series::Observation>()
}

/// The cells of a label, as `morphology.csv` names them.
#[derive(serde::Serialize)]
struct LabelCells {
    label: crate::labels::Morphology,
    confidence: f64,
    uncertain: bool,
    rules_version: u32,
}

/// Stacks the morphology series of `entries` into one table; `None` where
/// no run has one.
fn morphology_table(entries: &[Entry]) -> Result<Option<(Vec<u8>, usize, usize)>, StoreError> {
    let columns = ShapeRow::header();
    let mut header = lead_header();
    header.extend(columns.iter().cloned());
    let mut records = Vec::new();
    let mut runs = 0;
    for e in entries {
        let Some(rows) = ShapeRow::read(&e.folder.morphology())? else {
            continue;
        };
        runs += 1;
        let lead = lead_cells(&e.run, e.status);
        for r in &rows {
            let mut cells = vec![("t".to_string(), float(r.t))];
            cells.extend(named_cells(&r.features));
            if let Some(basal) = &r.basal {
                cells.extend(
                    crate::features::basal_columns()
                        .into_iter()
                        .zip(basal.surface_values()),
                );
            }
            cells.extend(named_cells(&LabelCells {
                label: r.label.morphology,
                confidence: r.label.confidence,
                uncertain: r.label.uncertain(),
                rules_version: r.label.rules_version,
            }));
            records.push(record(&lead, &columns, &cells));
        }
    }
    if runs == 0 {
        return Ok(None);
    }
    let rows = records.len();
    Ok(Some((table::to_csv(&header, records), runs, rows)))
}

/// Writes `timeseries_all.csv` (and `morphology_all.csv` where runs have
/// morphology series) into `folder`, each atomically.
pub fn collect(folder: &Folder) -> Result<Collected, StoreError> {
    if !folder.runs().is_dir() {
        return Err(StoreError::Corrupt {
            path: folder.root().into(),
            message: "not a results folder: it has no runs/".into(),
        });
    }
    let mut incomplete = Vec::new();
    let entries = entries(folder, &mut incomplete)?;
    let (timeseries, timeseries_runs, timeseries_rows) = timeseries_table(&entries)?;
    let write = |path: &Path, bytes: &[u8]| write_atomic(path, bytes).map_err(StoreError::Write);
    write(&folder.timeseries_all(), &timeseries)?;
    let (morphology, morphology_runs, morphology_rows) = match morphology_table(&entries)? {
        Some((bytes, runs, rows)) => {
            write(&folder.morphology_all(), &bytes)?;
            (Some(folder.morphology_all()), runs, rows)
        }
        None => {
            // An older table of series no run holds now would disagree.
            let old = folder.morphology_all();
            match std::fs::remove_file(&old) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                    return Err(StoreError::Io(FileError {
                        path: old,
                        source: e,
                    }));
                }
                _ => {}
            }
            (None, 0, 0)
        }
    };
    Ok(Collected {
        timeseries_runs,
        timeseries_rows,
        morphology_runs,
        morphology_rows,
        timeseries: folder.timeseries_all(),
        morphology,
        incomplete,
    })
}

/// The columns of `timeseries_all.csv` for series of `terms`.
pub fn timeseries_header(terms: &[String]) -> Vec<String> {
    let mut h = lead_header();
    h.extend(TimeSeries::new(terms.to_vec()).header());
    h
}

/// The columns of `morphology_all.csv`.
pub fn morphology_header() -> Vec<String> {
    let mut h = lead_header();
    h.extend(ShapeRow::header());
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::series::Observation;

    fn params(id: &str, seed: u64, sigma: f64, replica: u32) -> String {
        serde_json::json!({
            "id": id, "seed": seed, "replica": replica, "rows": 4, "cols": 4,
            "params": {"sigma": sigma, "dt": 0.001, "dt_max": null},
            "t_end": 2.0, "alpha_plus_beta": 2.0, "beta_minus_alpha": 0.5,
            "strain_mode": "none", "duration": null, "eps": [0.0, 0.0]
        })
        .to_string()
    }

    fn run(dir: &Path, id: &str, seed: u64, sigma: f64, replica: u32, terms: &[&str], n: usize) {
        let f = Folder::new(dir).run(id);
        std::fs::create_dir_all(f.dir()).unwrap();
        std::fs::write(f.params(), params(id, seed, sigma, replica)).unwrap();
        let mut s = TimeSeries::new(terms.iter().map(|t| t.to_string()).collect());
        for k in 0..n {
            s.rows.push(Observation {
                t: k as f64,
                energy: 10.0 + k as f64,
                energy_terms: (0..terms.len()).map(|j| j as f64 + 0.5).collect(),
                ..Observation::default()
            });
        }
        f.write_timeseries(&s).unwrap();
    }

    #[test]
    fn every_run_series_is_stacked_under_its_parameters_in_parameter_order() {
        let dir = std::env::temp_dir().join(format!("epimorph-long-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let refused = collect(&Folder::new(&dir)).unwrap_err().to_string();
        assert!(refused.contains("no runs/"), "{refused}");
        // Seeds above 2^63, which a signed 64-bit reader cannot hold.
        run(&dir, "bbbb", u64::MAX - 1, 0.2, 0, &["apical"], 3);
        run(&dir, "aaaa", 1 << 63, 0.1, 1, &["apical", "basal"], 2);
        run(&dir, "cccc", 7, 0.1, 0, &[], 1);
        let c = collect(&Folder::new(&dir)).unwrap();
        assert_eq!((c.timeseries_runs, c.timeseries_rows), (3, 6));
        assert_eq!(c.morphology, None);
        assert!(!Folder::new(&dir).morphology_all().exists());

        let table = table::Read::of(&c.timeseries).unwrap().unwrap();
        let header: Vec<&str> = table.header.iter().collect();
        let names = timeseries_header(&["apical".into(), "basal".into()]);
        assert_eq!(header, names.iter().map(String::as_str).collect::<Vec<_>>());
        let mut unique = names.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), names.len(), "a column name twice: {names:?}");
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let cells =
            |name: &str| -> Vec<&str> { table.records.iter().map(|r| &r[col(name)]).collect() };
        // σ = 0.1 replica 0, σ = 0.1 replica 1, then σ = 0.2.
        assert_eq!(
            cells("run_id"),
            ["cccc", "aaaa", "aaaa", "bbbb", "bbbb", "bbbb"]
        );
        assert_eq!(cells("t"), ["0.0", "0.0", "1.0", "0.0", "1.0", "2.0"]);
        assert_eq!(
            cells("energy"),
            ["10.0", "10.0", "11.0", "10.0", "11.0", "12.0"]
        );
        // Integers stay integers; whole floats keep their point.
        assert_eq!(cells("t1_merged")[0], "0");
        assert_eq!(cells("alpha_plus_beta")[0], "2.0");
        assert_eq!(
            cells("energy_apical"),
            ["", "0.5", "0.5", "0.5", "0.5", "0.5"]
        );
        assert_eq!(cells("energy_basal"), ["", "1.5", "1.5", "", "", ""]);
        assert_eq!(cells("seed")[1], (1u64 << 63).to_string());
        assert_eq!(cells("seed_hex")[1], "8000000000000000");
        assert_eq!(cells("seed_hex")[3], "fffffffffffffffe");
        assert_eq!(cells("seed_hex")[0], "0000000000000007");
        assert!(cells("status").iter().all(|s| *s == "pending"));
        assert!(cells("sigma").starts_with(&["0.1", "0.1", "0.1", "0.2"]));

        // A morphology series on one run: its own table, led likewise.
        let features = crate::features::Features::from_columns(|c| {
            let counts = ["folds_x", "folds_y", "bumps", "pits"];
            Some(if counts.contains(&c) { "2" } else { "0.25" })
        })
        .unwrap();
        let shape = |t: f64| ShapeRow {
            t,
            features,
            basal: Some(features),
            label: crate::labels::Label {
                morphology: crate::labels::Morphology::Villi,
                confidence: 0.9,
                rules_version: 3,
            },
        };
        let f = Folder::new(&dir).run("bbbb");
        f.write_shapes(&[shape(1.0), shape(2.0)]).unwrap();
        let c = collect(&Folder::new(&dir)).unwrap();
        assert_eq!((c.morphology_runs, c.morphology_rows), (1, 2));
        let table = table::Read::of(&c.morphology.unwrap()).unwrap().unwrap();
        let header: Vec<String> = table.header.iter().map(String::from).collect();
        assert_eq!(header, morphology_header());
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        assert_eq!(&table.records[1][col("run_id")], "bbbb");
        assert_eq!(&table.records[1][col("t")], "2.0");
        assert_eq!(&table.records[1][col("folds_x")], "2");
        // Every feature and label cell is filled: the names agree.
        for name in ShapeRow::header() {
            assert!(!table.records[1][col(&name)].is_empty(), "{name} is empty");
        }
        assert_eq!(&table.records[1][col("label")], "villi");
        assert_eq!(&table.records[1][col("roughness")], "0.25");
        assert_eq!(&table.records[1][col("seed_hex")], "fffffffffffffffe");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
