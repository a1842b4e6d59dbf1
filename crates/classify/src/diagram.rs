//! The state diagram of a sweep: its runs grouped by grid point (every
//! parameter but the replica and seed), with the majority label, the fraction of
//! each label, the majority phase (solid or fluid, measured apart from the
//! label) with its fraction of fluid runs, and mean ± standard deviation of the
//! continuous order parameters.
//!
//! It reads the sweep's tidy `summary.csv` (one row per run) as the store's
//! typed rows; a grid point is every run parameter but the replica and seed,
//! so it works on any plan's axes.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::labels::{MORPHOLOGIES, Morphology, SURE_CONFIDENCE, is_uncertain};
use crate::phase::Phase;
use crate::store::summary::{RowStatus, SummaryRow};
use epimorph_core::files::FileError;

/// Columns that identify a grid point: every run column but the run's id,
/// replica and seed, so that a point is the replicas of one protocol (two
/// orders of a sequential strain, two `dt_max`, two scenes are two points).
pub const KEY_COLUMNS: [&str; 17] = [
    "strain_mode",
    "alpha_plus_beta",
    "beta_minus_alpha",
    "sigma",
    "rows",
    "cols",
    "eps_x",
    "eps_y",
    "stages",
    "duration",
    "dt",
    "dt_max",
    "t_start",
    "t_end",
    "initial_noise",
    "initial_noise_mode",
    "scene",
];

/// The key columns of the diagram's plane; the others are the protocol.
pub const PLANE: [&str; 2] = ["sigma", "beta_minus_alpha"];

/// Order parameters averaged over replicas: the features the labels are decided
/// from, and the activity observables.
pub const ORDER_COLUMNS: [&str; 13] = [
    "confidence",
    "phase_confidence",
    "roughness",
    "skewness",
    "excess_kurtosis",
    "anisotropy",
    "nematic_order",
    "zigzag_angle_deg",
    "bumps",
    "pits",
    "d_eff",
    "t1_merged",
    "t1_rate_late",
];

#[derive(Debug, thiserror::Error)]
pub enum DiagramError {
    #[error(transparent)]
    Io(#[from] FileError),
    #[error("{path}: not a summary table: {source}")]
    Csv {
        path: PathBuf,
        #[source]
        source: csv::Error,
    },
    #[error("{path}: column `{column}` is missing; expected a sweep's summary.csv")]
    Column { path: PathBuf, column: String },
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error("{path}, row {row}: `{column}` = `{value}` is not a {expected}")]
    Value {
        path: PathBuf,
        row: usize,
        column: String,
        value: String,
        expected: &'static str,
    },
}

/// One run's row of `summary.csv`, by column.
pub type Row = BTreeMap<String, String>;

/// A run's values of [`KEY_COLUMNS`], as the summary writes them.
pub fn key_of(r: &SummaryRow) -> Vec<String> {
    let c = &r.run;
    let number = |x: Option<f64>| x.map(|x| x.to_string()).unwrap_or_default();
    vec![
        c.strain_mode.clone(),
        c.alpha_plus_beta.to_string(),
        c.beta_minus_alpha.to_string(),
        c.sigma.to_string(),
        c.rows.to_string(),
        c.cols.to_string(),
        c.eps_x.to_string(),
        c.eps_y.to_string(),
        c.stages.clone().unwrap_or_default(),
        number(c.duration),
        c.dt.to_string(),
        number(c.dt_max),
        number(c.t_start),
        c.t_end.to_string(),
        number(c.initial_noise),
        c.initial_noise_mode.clone().unwrap_or_default(),
        c.scene.clone().unwrap_or_default(),
    ]
}

/// A run's value of one of [`ORDER_COLUMNS`].
fn order_value(r: &SummaryRow, column: &str) -> Option<f64> {
    match column {
        "confidence" => r.label.confidence,
        "phase_confidence" => r.label.phase_confidence,
        "d_eff" => r.outcome.d_eff,
        "t1_merged" => r.outcome.t1_merged.map(|n| n as f64),
        "t1_rate_late" => r.label.t1_rate_late,
        feature => r.feature(feature),
    }
}

/// Reads a CSV table with a header, checking that `required` columns are there.
pub fn read_table(path: &Path, required: &[&str]) -> Result<Vec<Row>, DiagramError> {
    let csv_err = |source| DiagramError::Csv {
        path: path.into(),
        source,
    };
    let mut reader = csv::Reader::from_path(path).map_err(csv_err)?;
    let header: Vec<String> = reader
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(String::from)
        .collect();
    for column in required {
        if !header.iter().any(|h| h == column) {
            return Err(DiagramError::Column {
                path: path.into(),
                column: column.to_string(),
            });
        }
    }
    let mut rows = Vec::new();
    for record in reader.records() {
        let record = record.map_err(csv_err)?;
        rows.push(
            header
                .iter()
                .cloned()
                .zip(record.iter().map(String::from))
                .collect(),
        );
    }
    Ok(rows)
}

/// Mean and standard deviation (population) of the values present.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeanStd {
    pub mean: f64,
    pub std: f64,
    pub n: usize,
}

impl MeanStd {
    pub fn of(xs: &[f64]) -> Option<Self> {
        let s = crate::stats::Sample::of(xs)?;
        Some(Self {
            mean: s.mean,
            std: s.population_sd(),
            n: s.n,
        })
    }
}

/// One grid point of the diagram.
#[derive(Clone, Debug, PartialEq)]
pub struct DiagramPoint {
    /// Values of [`KEY_COLUMNS`], as written in the summary.
    pub key: Vec<String>,
    pub runs: usize,
    pub done: usize,
    pub failed: usize,
    /// Most frequent label among done runs (ties: the higher mean confidence);
    /// `None` when no run is done.
    pub majority: Option<Morphology>,
    /// Fraction of done runs with each label, in [`Morphology::ALL`] order.
    pub fractions: [f64; MORPHOLOGIES],
    /// Fraction of done runs whose label is uncertain (confidence below
    /// [`SURE_CONFIDENCE`]).
    pub fraction_uncertain: f64,
    /// Fraction of the done runs with a phase that are fluid; `None` when no
    /// done run has one.
    pub fraction_fluid: Option<f64>,
    /// Mean ± std of each of [`ORDER_COLUMNS`] over done runs.
    pub order: Vec<Option<MeanStd>>,
}

impl DiagramPoint {
    /// Whether every finished run of the point failed (none done, some failed).
    pub fn all_failed(&self) -> bool {
        self.majority.is_none() && self.failed > 0
    }

    /// Phase of most done runs with one (ties: fluid).
    pub fn phase(&self) -> Option<Phase> {
        self.fraction_fluid
            .map(|f| if f >= 0.5 { Phase::Fluid } else { Phase::Solid })
    }

    /// Whether the done runs of the point carry more than one label: its
    /// majority is then a vote, and the diagram marks it.
    pub fn split(&self) -> bool {
        self.fractions.iter().filter(|&&f| f > 0.0).count() > 1
    }

    /// Whether the point's label is uncertain: at least half of its done
    /// runs have a label the rules are unsure of. The diagrams draw it so,
    /// and `sweep refine` gives it more replicas.
    pub fn uncertain(&self) -> bool {
        self.majority.is_some() && self.fraction_uncertain >= 0.5
    }

    /// The value of a key column, as a number.
    pub fn number(&self, column: &str) -> Option<f64> {
        let i = KEY_COLUMNS.iter().position(|c| *c == column)?;
        self.key[i].parse().ok()
    }

    pub fn text(&self, column: &str) -> Option<&str> {
        let i = KEY_COLUMNS.iter().position(|c| *c == column)?;
        Some(&self.key[i])
    }

    /// The point's protocol: its key without the diagram's plane (σ, β−α).
    pub fn protocol(&self) -> Vec<&str> {
        KEY_COLUMNS
            .iter()
            .zip(&self.key)
            .filter(|(c, _)| !PLANE.contains(c))
            .map(|(_, v)| v.as_str())
            .collect()
    }
}

/// The protocols of `points` in order, each with its title: its strain mode
/// and α+β, and every other key column whose value differs between them
/// (`stages = …`, `dt_max = …`), so that two protocols never share a title.
pub fn protocols(points: &[DiagramPoint]) -> Vec<(Vec<&str>, String)> {
    let mut all: Vec<Vec<&str>> = points.iter().map(DiagramPoint::protocol).collect();
    all.sort();
    all.dedup();
    let columns: Vec<&str> = KEY_COLUMNS
        .iter()
        .copied()
        .filter(|c| !PLANE.contains(c))
        .collect();
    let varies = |k: usize| all.iter().any(|p| p[k] != all[0][k]);
    all.iter()
        .map(|p| {
            let mut title = format!("{}, α+β = {}", p[0], p[1]);
            for (k, column) in columns.iter().enumerate().skip(2) {
                if varies(k) {
                    let value = if p[k].is_empty() { "none" } else { p[k] };
                    write!(title, ", {column} = {value}").unwrap();
                }
            }
            (p.clone(), title)
        })
        .collect()
}

/// Groups the runs of a summary into grid points, in order of first appearance.
pub fn aggregate(path: &Path, rows: &[SummaryRow]) -> Result<Vec<DiagramPoint>, DiagramError> {
    let mut groups: Vec<(Vec<String>, Vec<usize>)> = Vec::new();
    for (i, row) in rows.iter().enumerate() {
        let key = key_of(row);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, members)) => members.push(i),
            None => groups.push((key, vec![i])),
        }
    }
    let mut points = Vec::new();
    for (key, members) in groups {
        let done: Vec<(usize, &SummaryRow)> = members
            .iter()
            .map(|&i| (i, &rows[i]))
            .filter(|(_, r)| r.outcome.status == RowStatus::Done)
            .collect();
        let mut counts = [0usize; MORPHOLOGIES];
        let mut confidence = [0.0f64; MORPHOLOGIES];
        let mut uncertain = 0usize;
        for &(i, r) in &done {
            let m = r.label.label.ok_or_else(|| DiagramError::Value {
                path: path.into(),
                row: i + 2,
                column: "label".into(),
                value: String::new(),
                expected: "morphology label",
            })?;
            let k = m as usize;
            counts[k] += 1;
            confidence[k] += r.label.confidence.unwrap_or(0.0);
            uncertain += usize::from(r.label.confidence.is_none_or(is_uncertain));
        }
        let majority = (0..MORPHOLOGIES)
            .filter(|&k| counts[k] > 0)
            .max_by(|&a, &b| {
                counts[a].cmp(&counts[b]).then(
                    (confidence[a] / counts[a] as f64)
                        .total_cmp(&(confidence[b] / counts[b] as f64)),
                )
            })
            .map(|k| Morphology::ALL[k]);
        let phases: Vec<Phase> = done.iter().filter_map(|(_, r)| r.label.phase).collect();
        let fluid = phases.iter().filter(|p| **p == Phase::Fluid).count();
        let fraction_fluid = (!phases.is_empty()).then(|| fluid as f64 / phases.len() as f64);
        let n_done = done.len().max(1) as f64;
        let mut order = Vec::new();
        for column in ORDER_COLUMNS {
            let xs: Vec<f64> = done
                .iter()
                .filter_map(|(_, r)| order_value(r, column))
                .collect();
            order.push(MeanStd::of(&xs));
        }
        points.push(DiagramPoint {
            key,
            runs: members.len(),
            done: done.len(),
            failed: members
                .iter()
                .filter(|&&i| rows[i].outcome.status == RowStatus::Failed)
                .count(),
            majority,
            fractions: counts.map(|c| c as f64 / n_done),
            fraction_uncertain: uncertain as f64 / n_done,
            fraction_fluid,
            order,
        });
    }
    Ok(points)
}

/// `diagram.csv`: one tidy row per grid point.
pub fn diagram_csv(points: &[DiagramPoint]) -> String {
    let mut out = KEY_COLUMNS.join(",");
    out.push_str(",runs,done,failed,label,uncertain");
    for m in Morphology::ALL {
        write!(out, ",fraction_{m}").unwrap();
    }
    out.push_str(",fraction_uncertain");
    out.push_str(",phase,fraction_fluid");
    for c in ORDER_COLUMNS {
        write!(out, ",{c}_mean,{c}_std").unwrap();
    }
    out.push('\n');
    for p in points {
        out.push_str(&p.key.join(","));
        write!(
            out,
            ",{},{},{},{},{}",
            p.runs,
            p.done,
            p.failed,
            p.majority.map(|m| m.name()).unwrap_or(""),
            if p.majority.is_some() {
                p.uncertain().to_string()
            } else {
                String::new()
            }
        )
        .unwrap();
        for f in p.fractions {
            write!(out, ",{f}").unwrap();
        }
        write!(out, ",{}", p.fraction_uncertain).unwrap();
        write!(
            out,
            ",{},{}",
            p.phase().map(Phase::name).unwrap_or(""),
            p.fraction_fluid.map(|f| f.to_string()).unwrap_or_default()
        )
        .unwrap();
        for o in &p.order {
            match o {
                Some(ms) => write!(out, ",{},{}", ms.mean, ms.std).unwrap(),
                None => out.push_str(",,"),
            }
        }
        out.push('\n');
    }
    out
}

/// A text state diagram per protocol ([`protocols`]: strain mode, α+β and
/// whatever else differs between the points): β−α down (largest first), σ
/// across, the majority label of each grid point (`-` none done yet, `*`
/// after a label whose replicas disagree, `?` after one the rules are unsure
/// of: [`DiagramPoint::uncertain`]) and its majority phase (`S` solid,
/// `F` fluid, `?` unmeasured; `S/F` where its replicas disagree).
pub fn diagram_text(points: &[DiagramPoint]) -> String {
    let panels: Vec<(String, Vec<&DiagramPoint>)> = protocols(points)
        .into_iter()
        .map(|(protocol, title)| {
            let ps = points.iter().filter(|p| p.protocol() == protocol).collect();
            (title, ps)
        })
        .collect();
    let mut out = String::new();
    for (title, ps) in panels {
        let mut sigmas: Vec<f64> = ps.iter().filter_map(|p| p.number("sigma")).collect();
        let mut dbetas: Vec<f64> = ps
            .iter()
            .filter_map(|p| p.number("beta_minus_alpha"))
            .collect();
        sigmas.sort_by(f64::total_cmp);
        sigmas.dedup();
        dbetas.sort_by(|a, b| b.total_cmp(a));
        dbetas.dedup();
        writeln!(out, "{title}  (rows β−α, columns σ)").unwrap();
        write!(out, "{:>8}", "β−α \\ σ").unwrap();
        for s in &sigmas {
            write!(out, " {s:>17}").unwrap();
        }
        out.push('\n');
        for db in &dbetas {
            write!(out, "{db:>8}").unwrap();
            for s in &sigmas {
                let cell: Vec<String> = ps
                    .iter()
                    .filter(|p| {
                        p.number("sigma") == Some(*s) && p.number("beta_minus_alpha") == Some(*db)
                    })
                    .map(|p| {
                        let phase = match p.fraction_fluid {
                            None => "?",
                            Some(f) if f > 0.0 && f < 1.0 => "S/F",
                            Some(f) if f > 0.0 => "F",
                            Some(_) => "S",
                        };
                        let marks = match (p.split(), p.uncertain()) {
                            (true, true) => "*?",
                            (true, false) => "*",
                            (false, true) => "?",
                            (false, false) => "",
                        };
                        match p.majority {
                            Some(m) => format!("{}{marks} {phase}", m.name()),
                            None => "-".into(),
                        }
                    })
                    .collect();
                let cell = if cell.is_empty() {
                    "-".to_string()
                } else {
                    cell.join("/")
                };
                write!(out, " {cell:>17}").unwrap();
            }
            out.push('\n');
        }
        out.push('\n');
    }
    if points.iter().any(DiagramPoint::split) {
        out.push_str("* the replicas of this point disagree; diagram.csv has the fractions\n");
    }
    if points.iter().any(DiagramPoint::uncertain) {
        writeln!(
            out,
            "? at least half of the point's labels have a confidence below {SURE_CONFIDENCE}: uncertain"
        )
        .unwrap();
    }
    out.push_str("S solid, F fluid (the phase, measured apart from the label: phase_measure in summary.csv)\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::summary;

    fn row(
        sigma: f64,
        db: f64,
        status: RowStatus,
        label: Option<Morphology>,
        skew: &str,
    ) -> SummaryRow {
        let mut r = SummaryRow::default();
        r.run.strain_mode = "uniaxial-x".into();
        (r.run.sigma, r.run.beta_minus_alpha) = (sigma, db);
        r.outcome.status = status;
        r.label.label = label;
        r.label.confidence = Some(0.9);
        let skewness = crate::features::COLUMNS
            .iter()
            .position(|c| *c == "skewness")
            .unwrap();
        r.feature_cells[skewness] = (!skew.is_empty()).then(|| skew.to_string());
        r.label.phase = label.map(|l| {
            if l == Morphology::Villi {
                Phase::Fluid
            } else {
                Phase::Solid
            }
        });
        r
    }

    #[test]
    fn replicas_aggregate_to_one_point_with_majority_and_fractions() {
        use Morphology::{Longitudinal, Previlli, Villi};
        use RowStatus::{Done, Failed};
        let rows = vec![
            row(0.2, 0.8, Done, Some(Villi), "1.0"),
            row(0.0, 0.0, Done, Some(Longitudinal), "0.0"),
            row(0.2, 0.8, Done, Some(Villi), "2.0"),
            row(0.2, 0.8, Done, Some(Previlli), "0.0"),
            row(0.2, 0.8, Failed, None, ""),
        ];
        let pts = aggregate(Path::new("summary.csv"), &rows).unwrap();
        assert_eq!(pts.len(), 2);
        let p = &pts[0];
        assert_eq!((p.runs, p.done, p.failed), (4, 3, 1));
        assert_eq!(p.majority, Some(Morphology::Villi));
        assert!((p.fractions[Morphology::Villi as usize] - 2.0 / 3.0).abs() < 1e-12);
        assert!((p.fractions[Morphology::Previlli as usize] - 1.0 / 3.0).abs() < 1e-12);
        let skew = p.order[ORDER_COLUMNS.iter().position(|c| *c == "skewness").unwrap()].unwrap();
        assert!((skew.mean - 1.0).abs() < 1e-12);
        assert!((skew.std - (2.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(skew.n, 3);
        // Two of the three done runs are fluid; the failed one has no phase.
        assert_eq!(p.phase(), Some(Phase::Fluid));
        assert!((p.fraction_fluid.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(
            (pts[1].phase(), pts[1].fraction_fluid),
            (Some(Phase::Solid), Some(0.0))
        );
        let csv = diagram_csv(&pts);
        assert_eq!(csv.lines().count(), 3);
        assert!(csv.lines().nth(1).unwrap().contains(",4,3,1,villi,"));
        assert!(csv.lines().nth(2).unwrap().contains(",solid,0,"), "{csv}");
        assert!(p.split() && !pts[1].split());
        let text = diagram_text(&pts);
        assert!(
            text.contains("villi* S/F")
                && text.contains("longitudinal S")
                && text.contains("disagree"),
            "{text}"
        );
    }

    #[test]
    fn a_bad_label_names_the_row_and_a_done_run_without_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("epimorph-diagram-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("summary.csv");
        let good = row(0.0, 0.0, RowStatus::Done, Some(Morphology::Flat), "0");
        let text = String::from_utf8(summary::to_csv([&good])).unwrap();
        std::fs::write(&path, text.replace(",flat,", ",villus,")).unwrap();
        let e = summary::read(&path).unwrap_err().to_string();
        assert!(e.contains("row 2") && e.contains("villus"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        let unlabelled = row(0.0, 0.0, RowStatus::Done, None, "0");
        let e = aggregate(Path::new("s.csv"), &[unlabelled])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "s.csv, row 2: `label` = `` is not a morphology label");
    }
}
