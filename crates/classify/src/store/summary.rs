//! `summary.csv`: one tidy row per run, typed. A row is the run's parameters
//! ([`RunColumns`]), how it stands and its final observables
//! ([`OutcomeColumns`]), its features (named by [`crate::features::COLUMNS`])
//! and its label and phase ([`LabelColumns`]). The header is the fields'
//! names, in that order; a table of an older header is read by column name.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::status::{Outcome, Status};
use super::{StoreError, table, write_atomic};
use crate::features::{
    COLUMNS as FEATURE_COLUMNS, Features, SURFACE_COLUMNS, Surfaces, basal_columns,
};

/// A surface's cells in [`SURFACE_COLUMNS`] order.
fn basal_cells(f: &Features) -> BasalCells {
    let mut cells = BasalCells::default();
    for (cell, value) in cells.iter_mut().zip(f.surface_values()) {
        *cell = known(value);
    }
    cells
}

/// A feature's cell: empty (a feature the record predates) is `None`, as a
/// table reads it back.
fn known(value: String) -> Option<String> {
    (!value.is_empty()).then_some(value)
}

/// The feature cells of `f`.
pub fn feature_cells(f: &Features) -> FeatureCells {
    f.values().map(known)
}
use crate::labels::Morphology;
use crate::phase::{Measure, Phase};

/// Where a run of the table stands.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RowStatus {
    Done,
    Failed,
    #[default]
    Pending,
}

impl From<Outcome> for RowStatus {
    fn from(o: Outcome) -> Self {
        match o {
            Outcome::Done => RowStatus::Done,
            Outcome::Failed => RowStatus::Failed,
        }
    }
}

/// A run's parameters, as the plan resolved them ([`RunColumns::of_params`]):
/// with `scene`, every parameter its results depend on. The columns a table
/// of an older header lacks read as empty.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunColumns {
    pub run_id: String,
    pub replica: u32,
    pub seed: u64,
    pub rows: usize,
    pub cols: usize,
    pub alpha_plus_beta: f64,
    pub beta_minus_alpha: f64,
    pub sigma: f64,
    pub strain_mode: String,
    pub eps_x: f64,
    pub eps_y: f64,
    /// A sequential strain's stages in order, `x=ε_x y=ε_y T=T; …`.
    pub stages: Option<String>,
    /// Compression time T, if the strain has one.
    pub duration: Option<f64>,
    pub dt: f64,
    pub dt_max: Option<f64>,
    pub t_start: Option<f64>,
    pub t_end: f64,
    pub initial_noise: Option<f64>,
    pub initial_noise_mode: Option<String>,
    /// A hash of the parameters without a column of their own (16 hex
    /// digits): equal for the runs of one plan's scene.
    pub scene: Option<String>,
}

/// How the run stands, and its final observables (a finished run's).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutcomeColumns {
    pub status: RowStatus,
    pub reason: Option<String>,
    pub failed_at: Option<f64>,
    pub wall_s: Option<f64>,
    pub steps: Option<u64>,
    pub t: Option<f64>,
    pub delta_z_apical: Option<f64>,
    pub energy: Option<f64>,
    pub max_volume_error: Option<f64>,
    pub mean_height: Option<f64>,
    pub t1_merged: Option<u64>,
    pub t1_refused: Option<u64>,
    pub t1_reversed: Option<u64>,
    pub msd: Option<f64>,
    pub d_eff: Option<f64>,
}

/// The whole run's T1 rate, the label and the phase.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LabelColumns {
    pub t1_rate: Option<f64>,
    pub label: Option<Morphology>,
    pub confidence: Option<f64>,
    /// The label's confidence is below [`crate::labels::SURE_CONFIDENCE`].
    pub uncertain: Option<bool>,
    pub rules_version: Option<u32>,
    pub phase: Option<Phase>,
    pub phase_confidence: Option<f64>,
    pub phase_measure: Option<Measure>,
    pub t1_rate_late: Option<f64>,
}

/// One row of `summary.csv`. The features are kept as the table's cells,
/// so that a table of an older feature set keeps the ones it has.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SummaryRow {
    pub run: RunColumns,
    pub outcome: OutcomeColumns,
    pub feature_cells: FeatureCells,
    pub basal_cells: BasalCells,
    pub label: LabelColumns,
}

/// The cells of the feature columns, in [`crate::features::COLUMNS`] order.
pub type FeatureCells = [Option<String>; FEATURE_COLUMNS.len()];

/// The cells of the basal surface's columns (`basal_` and each of
/// [`SURFACE_COLUMNS`]), empty in rows of records that keep none.
pub type BasalCells = [Option<String>; SURFACE_COLUMNS.len()];

/// A record's cells in [`SummaryRow::header`] order.
type Cells = (
    RunColumns,
    OutcomeColumns,
    FeatureCells,
    BasalCells,
    LabelColumns,
);

impl SummaryRow {
    /// The row of a run: finished as `status` says, or pending.
    pub fn of(run: RunColumns, status: Option<&Status>) -> Self {
        let Some(s) = status else {
            return Self {
                run,
                ..Self::default()
            };
        };
        let phase = s.phase.as_ref();
        Self {
            run,
            outcome: OutcomeColumns {
                status: s.outcome.into(),
                reason: s.reason.clone(),
                failed_at: s.failed_at,
                wall_s: Some(s.wall_s),
                steps: Some(s.steps),
                t: Some(s.t),
                delta_z_apical: s.delta_z_apical,
                energy: s.energy,
                max_volume_error: s.max_volume_error,
                mean_height: s.mean_height,
                t1_merged: Some(s.t1_merged),
                t1_refused: Some(s.t1_refused),
                t1_reversed: s.t1_reversed,
                msd: s.msd,
                d_eff: s.d_eff,
            },
            feature_cells: s
                .features
                .map_or_else(Default::default, |f| feature_cells(&f)),
            basal_cells: s
                .basal_features
                .map_or_else(Default::default, |f| basal_cells(&f)),
            label: LabelColumns {
                t1_rate: phase.and_then(|p| p.rates.t1_rate),
                label: s.label.map(|l| l.morphology),
                confidence: s.label.map(|l| l.confidence),
                uncertain: s.label.map(|l| l.uncertain()),
                rules_version: s.label.map(|l| l.rules_version),
                phase: phase.map(|p| p.phase),
                phase_confidence: phase.map(|p| p.confidence),
                phase_measure: phase.map(|p| p.measure),
                t1_rate_late: phase.and_then(|p| p.rates.t1_rate_late),
            },
        }
    }

    /// The table's columns.
    pub fn header() -> Vec<String> {
        let mut h = table::names::<RunColumns>();
        h.extend(table::names::<OutcomeColumns>());
        h.extend(FEATURE_COLUMNS.iter().map(|c| c.to_string()));
        h.extend(basal_columns());
        h.extend(table::names::<LabelColumns>());
        h
    }

    pub fn is_finished(&self) -> bool {
        self.outcome.status != RowStatus::Pending
    }

    /// One feature's value, by its column name (a table of an older feature
    /// set may have some and not others).
    pub fn feature(&self, name: &str) -> Option<f64> {
        let k = FEATURE_COLUMNS.iter().position(|c| *c == name)?;
        self.feature_cells[k].as_deref()?.parse().ok()
    }

    /// The run's features; `None` where the row has none, `Err` naming the
    /// first missing or unreadable one where it has some.
    pub fn features(&self) -> Result<Option<Features>, &'static str> {
        if self.feature_cells.iter().all(Option::is_none) {
            return Ok(None);
        }
        let at = |name: &str| {
            let k = FEATURE_COLUMNS.iter().position(|c| *c == name)?;
            self.feature_cells[k].as_deref()
        };
        Features::from_columns(at).map(Some)
    }

    /// The run's surfaces: its features and, where the row has them, its
    /// basal ones ([`Surfaces::of_record`]); `None` where it has no features.
    pub fn surfaces(&self) -> Result<Option<Surfaces>, &'static str> {
        let Some(apical) = self.features()? else {
            return Ok(None);
        };
        let at = |name: &str| {
            let cell = match name.strip_prefix("basal_") {
                Some(base) => {
                    let k = SURFACE_COLUMNS.iter().position(|c| *c == base)?;
                    &self.basal_cells[k]
                }
                None => &self.feature_cells[FEATURE_COLUMNS.iter().position(|c| *c == name)?],
            };
            cell.as_deref().filter(|v| !v.is_empty())
        };
        let basal = Features::basal_from_columns(at).transpose()?;
        Ok(Some(Surfaces::of_record(apical, basal)))
    }

    /// Sets the basal cells from `basal` (emptied where `None`).
    pub fn set_basal(&mut self, basal: Option<&Features>) {
        self.basal_cells = basal.map_or_else(Default::default, basal_cells);
    }

    fn from_cells((run, outcome, feature_cells, basal_cells, label): Cells) -> Self {
        Self {
            run,
            outcome,
            feature_cells,
            basal_cells,
            label,
        }
    }
}

/// The rows of a `summary.csv`, in its order. A table of an older header
/// (fewer columns, or others) is read by column name; one without `run_id`
/// or `status`, or with a row that does not parse, is refused, naming the row.
pub fn read(path: &Path) -> Result<Vec<SummaryRow>, StoreError> {
    let csv_err = |source| StoreError::Csv {
        path: path.into(),
        source,
    };
    let corrupt = |message: String| StoreError::Corrupt {
        path: path.into(),
        message,
    };
    let mut reader = csv::Reader::from_path(path).map_err(csv_err)?;
    let found = reader.headers().map_err(csv_err)?.clone();
    let header = SummaryRow::header();
    for required in ["run_id", "status"] {
        if !found.iter().any(|h| h == required) {
            return Err(corrupt(format!(
                "column `{required}` is missing; expected a sweep's summary.csv"
            )));
        }
    }
    let same = found.iter().eq(header.iter().map(String::as_str));
    // Each column's place in the table; a feature renamed since (angles that
    // now carry their unit) is read from its older column, converted.
    let place = |c: &str| found.iter().position(|h| h == c);
    let at: Vec<Option<(usize, Option<crate::features::Convert>)>> = header
        .iter()
        .map(|c| {
            place(c).map(|k| (k, None)).or_else(|| {
                let (old, convert) = crate::features::renamed_from(c)?;
                Some((place(old)?, Some(convert)))
            })
        })
        .collect();
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(csv_err)?;
        let record = if same {
            record
        } else {
            at.iter()
                .map(|k| match *k {
                    None => String::new(),
                    Some((k, None)) => record[k].to_string(),
                    Some((k, Some(convert))) => match record[k].parse::<f64>() {
                        Ok(v) => convert(v).to_string(),
                        Err(_) => record[k].to_string(),
                    },
                })
                .collect::<csv::StringRecord>()
        };
        let cells: Cells = record
            .deserialize(None)
            .map_err(|e| corrupt(format!("row {}: {e}", i + 2)))?;
        rows.push(SummaryRow::from_cells(cells));
    }
    Ok(rows)
}

/// The text of a table of `rows`.
pub fn to_csv<'a>(rows: impl IntoIterator<Item = &'a SummaryRow>) -> Vec<u8> {
    table::to_csv(
        &SummaryRow::header(),
        rows.into_iter().map(|row| {
            let mut record: csv::StringRecord = table::cells(&row.run).collect();
            record.extend(table::cells(&row.outcome));
            record.extend(row.feature_cells.iter().map(|v| v.as_deref().unwrap_or("")));
            record.extend(row.basal_cells.iter().map(|v| v.as_deref().unwrap_or("")));
            record.extend(table::cells(&row.label));
            record
        }),
    )
}

/// Writes `rows` as the table at `path`, atomically.
pub fn write<'a>(
    path: &Path,
    rows: impl IntoIterator<Item = &'a SummaryRow>,
) -> Result<(), StoreError> {
    write_atomic(path, &to_csv(rows)).map_err(StoreError::Write)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn committed(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../results")
            .join(name)
            .join("summary.csv")
    }

    /// Every committed table reads, and writes back to the same text where
    /// it has the current header (a table is its rows).
    #[test]
    fn committed_tables_read_and_write_back_unchanged() {
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
        let mut current = 0;
        for entry in std::fs::read_dir(results).unwrap() {
            let path = entry.unwrap().path().join("summary.csv");
            if !path.is_file() {
                continue;
            }
            let rows = read(&path).unwrap_or_else(|e| panic!("{e}"));
            let text = std::fs::read(&path).unwrap();
            if text.starts_with(SummaryRow::header().join(",").as_bytes()) {
                assert_eq!(
                    String::from_utf8(to_csv(&rows)).unwrap(),
                    String::from_utf8(text).unwrap(),
                    "{}",
                    path.display()
                );
                current += 1;
            }
        }
        assert!(current > 10, "{current} tables of the current header");
        assert!(!read(&committed("fig5a")).unwrap().is_empty());
    }

    #[test]
    fn a_row_has_a_cell_for_every_column_pending_or_not() {
        let pending = SummaryRow::default();
        let text = String::from_utf8(to_csv([&pending])).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0].split(',').count(), SummaryRow::header().len());
        assert_eq!(lines[1].split(',').count(), SummaryRow::header().len());
        assert!(lines[1].contains(",pending,"));
    }

    fn read_text(path: &Path, text: &str) -> Vec<SummaryRow> {
        std::fs::write(path, text).unwrap();
        read(path).unwrap()
    }

    #[test]
    fn a_table_without_the_run_columns_or_with_a_bad_cell_is_refused_by_row() {
        let dir = std::env::temp_dir().join(format!("epimorph-summary-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.csv");
        std::fs::write(&path, "a,b\n1,2\n").unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("`run_id` is missing"), "{e}");
        let good =
            String::from_utf8(to_csv([&SummaryRow::default(), &SummaryRow::default()])).unwrap();
        assert_eq!(read_text(&path, &good).len(), 2);
        for (from, to) in [(",pending,", ",finished,"), (",0,0,0,0,", ",0,abc,0,0,")] {
            let mut lines: Vec<String> = good.lines().map(String::from).collect();
            lines[2] = lines[2].replacen(from, to, 1);
            std::fs::write(&path, lines.join("\n")).unwrap();
            let e = read(&path).unwrap_err().to_string();
            assert!(e.contains("row 3"), "{from} → {to}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A table of the older angle columns reads as the renamed ones:
    /// `orientation` (radians) as `orientation_deg`, `zigzag_angle` as
    /// `zigzag_angle_deg`; every other cell as it stands.
    #[test]
    fn a_table_of_the_older_angle_columns_reads_in_degrees() {
        let rows = read(&committed("fig5b")).unwrap();
        let text = String::from_utf8(to_csv(&rows)).unwrap();
        let k = |name: &str| FEATURE_COLUMNS.iter().position(|c| *c == name).unwrap();
        let deg: f64 = rows[0].feature_cells[k("orientation_deg")]
            .as_deref()
            .unwrap()
            .parse()
            .unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        lines[0] = lines[0]
            .replace("orientation_deg", "orientation")
            .replace("zigzag_angle_deg", "zigzag_angle");
        lines[1] = lines[1].replace(&format!(",{deg},"), &format!(",{},", deg.to_radians()));
        let dir = std::env::temp_dir().join(format!("epimorph-renamed-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.csv");
        std::fs::write(&path, lines.join("\n") + "\n").unwrap();
        let old = read(&path).unwrap();
        assert!((old[0].feature("orientation_deg").unwrap() - deg).abs() < 1e-12);
        assert_eq!(
            old[0].feature("zigzag_angle_deg"),
            rows[0].feature("zigzag_angle_deg")
        );
        assert_eq!(
            old[0].run, rows[0].run,
            "the seed and the other cells as they stand"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
