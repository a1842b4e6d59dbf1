//! A run's own tables: `timeseries.csv` (one [`Observation`] per cadence),
//! `morphology.csv` (one [`ShapeRow`] per `morphology_every`) and, at the end,
//! `height_field.csv` ([`HeightPoint`]) and `cells.csv` ([`CellRow`]). Each
//! header is its row type's field names (the time series adds a column per
//! energy term); rows are read by column name.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::table::{self, Read};
use super::{StoreError, write_atomic};
use crate::features::{
    COLUMNS as FEATURE_COLUMNS, Features, SURFACE_COLUMNS, Surfaces, basal_columns,
};
use crate::labels::{Label, Morphology};

pub use epimorph_core::observe::Observation;

/// Where the terms' columns go: after this one.
const TERMS_AFTER: &str = "energy";
const TERM_PREFIX: &str = "energy_";

/// Where the terms' columns go among [`Observation`]'s: after `energy`.
fn terms_at() -> usize {
    let names = table::names::<Observation>();
    names
        .iter()
        .position(|n| n == TERMS_AFTER)
        .expect("a field `energy`")
        + 1
}

/// A run's time series: its energy terms (the run's as planned) and its
/// observations in time order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TimeSeries {
    pub terms: Vec<String>,
    pub rows: Vec<Observation>,
}

impl TimeSeries {
    pub fn new(terms: Vec<String>) -> Self {
        Self {
            terms,
            rows: Vec::new(),
        }
    }

    /// `fixed` (the fields' cells) with the terms' cells spliced in after
    /// `energy`, at `at` ([`terms_at`]).
    fn with_terms<T>(
        &self,
        at: usize,
        mut fixed: Vec<T>,
        term: impl Fn(usize, &str) -> T,
    ) -> Vec<T> {
        let terms = self.terms.iter().enumerate().map(|(k, t)| term(k, t));
        fixed.splice(at..at, terms);
        fixed
    }

    pub fn header(&self) -> Vec<String> {
        self.with_terms(terms_at(), table::names::<Observation>(), |_, t| {
            format!("{TERM_PREFIX}{t}")
        })
    }

    pub fn to_csv(&self) -> Vec<u8> {
        let at = terms_at();
        table::to_csv(
            &self.header(),
            self.rows.iter().map(|o| {
                self.with_terms(at, table::cells(o).collect(), |k, _| {
                    o.energy_terms
                        .get(k)
                        .map_or_else(String::new, f64::to_string)
                })
                .into_iter()
                .collect::<csv::StringRecord>()
            }),
        )
    }

    /// The series at `path`; `None` where there is none.
    pub fn read(path: &Path) -> Result<Option<Self>, StoreError> {
        let Some(table) = Read::of(path)? else {
            return Ok(None);
        };
        let at = table.positions(&table::names::<Observation>(), path)?;
        let mut rows: Vec<Observation> = table.rows(&at, path)?;
        let (terms, term_at): (Vec<String>, Vec<usize>) = table
            .header
            .iter()
            .enumerate()
            .filter_map(|(k, h)| Some((h.strip_prefix(TERM_PREFIX)?.to_string(), k)))
            .unzip();
        let values: Vec<Vec<f64>> = table.rows(&term_at, path)?;
        for (row, values) in rows.iter_mut().zip(values) {
            row.energy_terms = values;
        }
        Ok(Some(Self { terms, rows }))
    }

    /// The observations up to `time` only (a resumed run's, to its checkpoint).
    pub fn truncate_after(&mut self, time: f64) {
        self.rows.retain(|o| o.t <= time);
    }

    /// The `(t, t1_merged)` samples.
    pub fn t1_samples(&self) -> Vec<(f64, u64)> {
        self.rows.iter().map(|o| (o.t, o.t1_merged)).collect()
    }

    /// A series of `(t, δz_a)` samples alone (every other observable 0): what
    /// the buckling analyses read, for their tests.
    #[cfg(test)]
    pub(crate) fn of_delta_z(samples: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self {
            terms: Vec::new(),
            rows: samples
                .into_iter()
                .map(|(t, delta_z_apical)| Observation {
                    t,
                    delta_z_apical,
                    ..Observation::default()
                })
                .collect(),
        }
    }

    /// The `(t, δz_a)` samples.
    pub fn delta_z_apical(&self) -> Vec<(f64, f64)> {
        self.rows.iter().map(|o| (o.t, o.delta_z_apical)).collect()
    }
}

/// One morphology observation: the time, the state's features and its label.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeRow {
    pub t: f64,
    pub features: Features,
    /// The basal surface's features (absent in series written before they
    /// were kept).
    pub basal: Option<Features>,
    pub label: Label,
}

/// The columns of `morphology.csv` after the time and the features.
#[derive(Default, Serialize, Deserialize)]
struct LabelCells {
    label: Option<Morphology>,
    confidence: Option<f64>,
    rules_version: Option<u32>,
}

const TIME: &str = "t";

impl ShapeRow {
    pub fn header() -> Vec<String> {
        let mut h = vec![TIME.to_string()];
        h.extend(FEATURE_COLUMNS.iter().map(|c| c.to_string()));
        h.extend(basal_columns());
        h.extend(table::names::<LabelCells>());
        h
    }

    /// The row's surfaces ([`Surfaces::of_record`]).
    pub fn surfaces(&self) -> Surfaces {
        Surfaces::of_record(self.features, self.basal)
    }

    pub fn to_csv(rows: &[ShapeRow]) -> Vec<u8> {
        table::to_csv(
            &Self::header(),
            rows.iter().map(|r| {
                let mut record = csv::StringRecord::new();
                record.push_field(&r.t.to_string());
                record.extend(r.features.values());
                match &r.basal {
                    Some(b) => record.extend(b.surface_values()),
                    None => record.extend(SURFACE_COLUMNS.map(|_| "")),
                }
                record.extend(table::cells(&LabelCells {
                    label: Some(r.label.morphology),
                    confidence: Some(r.label.confidence),
                    rules_version: Some(r.label.rules_version),
                }));
                record
            }),
        )
    }

    /// The series at `path`; `None` where there is none. A series of an
    /// older feature set reads where it has every current feature.
    pub fn read(path: &Path) -> Result<Option<Vec<Self>>, StoreError> {
        let Some(table) = Read::of(path)? else {
            return Ok(None);
        };
        let label_at = table.positions(&table::names::<LabelCells>(), path)?;
        let labels: Vec<LabelCells> = table.rows(&label_at, path)?;
        let time_at = table.positions(&[TIME.to_string()], path)?;
        let times: Vec<(f64,)> = table.rows(&time_at, path)?;
        let corrupt = |i: usize, what: String| StoreError::Corrupt {
            path: path.into(),
            message: format!("row {}: {what}", i + 2),
        };
        table
            .records
            .iter()
            .zip(labels.into_iter().zip(times))
            .enumerate()
            .map(|(i, (record, (l, (t,))))| {
                let cell = |name: &str| {
                    let k = table.header.iter().position(|h| h == name)?;
                    record.get(k)
                };
                let missing = |c| corrupt(i, format!("feature `{c}` is missing or not a number"));
                let features = Features::from_columns(cell).map_err(missing)?;
                let present = |name: &str| cell(name).filter(|v| !v.is_empty());
                let basal = Features::basal_from_columns(present)
                    .transpose()
                    .map_err(missing)?;
                let label = match l {
                    LabelCells {
                        label: Some(morphology),
                        confidence: Some(confidence),
                        rules_version: Some(rules_version),
                    } => Label {
                        morphology,
                        confidence,
                        rules_version,
                    },
                    _ => return Err(corrupt(i, "no label".into())),
                };
                Ok(Self {
                    t,
                    features,
                    basal,
                    label,
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map(Some)
    }
}

/// One cell's apical centroid: the height map's sample.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeightPoint {
    pub cell: usize,
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// One cell of the final state: apical centroid, height, thickness
/// modulation (h − h0)/h0 against the flat honeycomb's h0, and neighbours.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CellRow {
    pub cell: usize,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub height: f64,
    pub thickness_modulation: f64,
    pub neighbours: usize,
}

/// Writes a table of `rows` at `path`, atomically.
pub(super) fn write_rows<T: Serialize + Default>(
    path: &Path,
    rows: &[T],
) -> Result<(), StoreError> {
    write_atomic(path, &table::rows_to_csv(rows)).map_err(StoreError::Write)
}

pub(super) use table::read_rows;

#[cfg(test)]
mod tests {
    use super::*;

    fn observation(t: f64) -> Observation {
        Observation {
            t,
            delta_z_apical: 0.03,
            energy: 2.5,
            energy_terms: vec![1.0, 1.5],
            max_volume_error: 1e-12,
            min_volume: 0.999,
            max_volume: 1.001,
            mean_height: 1.75,
            lx: 10.0,
            ly: 8.5,
            t1_merged: 4,
            t1_resolved: 3,
            t1_refused: 1,
            rosettes: 1,
            non_simple_faces: 0,
            msd: (t > 5.0).then_some(0.25),
        }
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("epimorph-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn a_time_series_has_a_column_per_term_and_reads_back() {
        let mut s = TimeSeries::new(vec!["apical".into(), "lateral".into()]);
        s.rows = (0..4).map(|k| observation(5.0 * k as f64)).collect();
        let text = String::from_utf8(s.to_csv()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert!(
            lines[0].starts_with(
                "t,delta_z_apical,energy,energy_apical,energy_lateral,max_volume_error,"
            ),
            "{}",
            lines[0]
        );
        assert_eq!(
            lines[1],
            "0,0.03,2.5,1,1.5,0.000000000001,0.999,1.001,1.75,10,8.5,4,3,1,1,0,"
        );
        let path = temp("timeseries.csv");
        std::fs::write(&path, &text).unwrap();
        let back = TimeSeries::read(&path).unwrap().unwrap();
        assert_eq!(back, s);
        s.truncate_after(5.0);
        assert_eq!(s.t1_samples(), vec![(0.0, 4), (5.0, 4)]);
        std::fs::write(&path, text.replace(",4,3,1,", ",four,3,1,")).unwrap();
        let e = TimeSeries::read(&path).unwrap_err().to_string();
        assert!(e.contains("row 2"), "{e}");
        std::fs::write(&path, "t,x\n0,1\n").unwrap();
        let e = TimeSeries::read(&path).unwrap_err().to_string();
        assert!(e.contains("`delta_z_apical` is missing"), "{e}");
        assert_eq!(TimeSeries::read(&temp("none.csv")).unwrap(), None);
    }

    /// Every committed time series and morphology series reads; the time
    /// series write back to the same text.
    #[test]
    fn committed_series_read_and_time_series_write_back_unchanged() {
        let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
        let (mut series, mut shapes) = (0, 0);
        for sweep in std::fs::read_dir(results).unwrap() {
            let Ok(runs) = std::fs::read_dir(sweep.unwrap().path().join("runs")) else {
                continue;
            };
            for run in runs {
                let run = super::super::RunFolder::at(run.unwrap().path());
                if let Some(s) = TimeSeries::read(&run.timeseries()).unwrap() {
                    let text = std::fs::read(run.timeseries()).unwrap();
                    assert_eq!(s.to_csv(), text, "{}", run.dir().display());
                    series += 1;
                }
                if let Some(rows) = ShapeRow::read(&run.morphology()).unwrap() {
                    assert!(!rows.is_empty());
                    let again = temp(&format!("m-{}.csv", run.id()));
                    std::fs::write(&again, ShapeRow::to_csv(&rows)).unwrap();
                    assert_eq!(ShapeRow::read(&again).unwrap().unwrap(), rows);
                    shapes += 1;
                }
            }
        }
        assert!(
            series > 100 && shapes > 3,
            "{series} series, {shapes} morphology series"
        );
    }

    #[test]
    fn cells_read_back_by_column_name() {
        let rows = vec![CellRow {
            cell: 3,
            x: 1.5,
            y: 2.0,
            z: -0.25,
            height: 1.8,
            thickness_modulation: 0.02,
            neighbours: 7,
        }];
        let path = temp("cells.csv");
        write_rows(&path, &rows).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "cell,x,y,z,height,thickness_modulation,neighbours\n3,1.5,2,-0.25,1.8,0.02,7\n"
        );
        assert_eq!(read_rows::<CellRow>(&path).unwrap().unwrap(), rows);
    }
}
