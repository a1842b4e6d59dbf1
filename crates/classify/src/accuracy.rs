//! Run time against error: the runs of a `dt` axis compared with the run at the
//! smallest dt (the reference) of the same replica, which shares their seed.
//!
//! Per run: the buckling time, where δz_a first reaches [`BUCKLED`] (log-linear
//! interpolation between the time-series samples: δz_a grows exponentially
//! through the instability), the dominant fold count, D_eff and the T1 count,
//! and the wall time. Per dt, the mean over replicas of each and of its relative
//! error against the reference.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::diagram::DiagramError;
use crate::store::Folder;
use crate::store::summary::{self, RowStatus};

/// δz_a that counts as buckled: ten times the initial noise amplitude.
pub const BUCKLED: f64 = 0.3;

/// First time δz_a reaches `level` in a time series `(t, δz_a)`.
pub fn crossing_time(series: &[(f64, f64)], level: f64) -> Option<f64> {
    let k = series.iter().position(|p| p.1 >= level)?;
    if k == 0 {
        return Some(series[0].0);
    }
    let ((t0, z0), (t1, z1)) = (series[k - 1], series[k]);
    if z0 > 0.0 && z1 > 0.0 {
        let u = (level.ln() - z0.ln()) / (z1.ln() - z0.ln());
        Some(t0 + u * (t1 - t0))
    } else {
        Some(t1)
    }
}

/// One run's observables.
#[derive(Clone, Debug, PartialEq)]
struct Observed {
    buckling: Option<f64>,
    folds: Option<f64>,
    d_eff: Option<f64>,
    t1: Option<f64>,
    /// T1s less the merges that undid one (see `T1Counts::reversed`).
    t1_net: Option<f64>,
    wall: f64,
    steps: Option<f64>,
}

/// A setting of the time stepping: the step (the shortest one under step
/// control) and the longest controlled step, empty for fixed steps.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Setting {
    controlled: bool,
    dt: Number,
    dt_max: Number,
}

/// A number as written in a table, ordered by value.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Number(String);

impl Number {
    fn value(&self) -> f64 {
        self.0.parse().unwrap_or(0.0)
    }
}

impl PartialOrd for Number {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Number {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.value().total_cmp(&other.value())
    }
}

/// `dt_table.csv` of a sweep with a dt (or dt_max) axis in `dir`, pooled with
/// the sweeps in `with` (whose runs of the same replica share the seed): one row
/// per setting with the mean of each observable, its mean relative error against
/// the run of the same replica at the reference (the smallest fixed dt), the
/// wall time and the steps taken.
pub fn dt_table(dir: &Path, with: &[&Path]) -> Result<String, DiagramError> {
    let mut runs: BTreeMap<(Setting, String), Observed> = BTreeMap::new();
    for dir in std::iter::once(dir).chain(with.iter().copied()) {
        let folder = Folder::new(dir);
        let summary = folder.summary();
        let rows = summary::read(&summary)?;
        for r in rows.iter().filter(|r| r.outcome.status == RowStatus::Done) {
            // A run kept without its time series has no buckling time.
            let buckling = match folder.run(&r.run.run_id).read_timeseries() {
                Ok(Some(series)) => crossing_time(&series.delta_z_apical(), BUCKLED),
                _ => None,
            };
            let setting = Setting {
                controlled: r.run.dt_max.is_some(),
                dt: Number(r.run.dt.to_string()),
                dt_max: Number(r.run.dt_max.map(|m| m.to_string()).unwrap_or_default()),
            };
            let o = &r.outcome;
            let count = |n: Option<u64>| n.map(|n| n as f64);
            runs.insert(
                (setting, r.run.replica.to_string()),
                Observed {
                    buckling,
                    folds: match (r.feature("folds_x"), r.feature("folds_y")) {
                        (Some(x), Some(y)) => Some(x.hypot(y)),
                        _ => None,
                    },
                    d_eff: o.d_eff,
                    t1: count(o.t1_merged),
                    t1_net: count(o.t1_merged).and_then(|m| Some(m - count(o.t1_reversed)?)),
                    wall: o.wall_s.unwrap_or(f64::NAN),
                    steps: count(o.steps),
                },
            );
        }
    }
    let mut settings: Vec<Setting> = runs.keys().map(|(s, _)| s.clone()).collect();
    settings.dedup();
    let mut out = String::from(
        "dt,dt_max,replicas,wall_s,steps,buckling_time,buckling_time_rel_error,fold_count,fold_count_exact,d_eff,d_eff_rel_error,t1_merged,t1_rel_error,t1_net,t1_net_rel_error\n",
    );
    let Some(reference) = settings.iter().find(|s| !s.controlled).cloned() else {
        return Ok(out);
    };
    for setting in settings {
        let members: Vec<(&String, &Observed)> = runs
            .iter()
            .filter(|((s, _), _)| *s == setting)
            .map(|((_, rep), o)| (rep, o))
            .collect();
        let of_reference = |rep: &String| runs.get(&(reference.clone(), rep.clone()));
        let mean = |f: &dyn Fn(&Observed) -> Option<f64>| {
            let v: Vec<f64> = members.iter().filter_map(|(_, o)| f(o)).collect();
            crate::stats::mean(&v)
        };
        let rel = |f: &dyn Fn(&Observed) -> Option<f64>| {
            let v: Vec<f64> = members
                .iter()
                .filter_map(|(rep, o)| {
                    let (x, x0) = (f(o)?, f(of_reference(rep)?)?);
                    (x0 != 0.0).then(|| ((x - x0) / x0).abs())
                })
                .collect();
            crate::stats::mean(&v)
        };
        let exact = members
            .iter()
            .filter_map(|(rep, o)| Some(o.folds? == of_reference(rep)?.folds?))
            .all(|x| x);
        let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{exact},{},{},{},{},{},{}",
            setting.dt.0,
            setting.dt_max.0,
            members.len(),
            o(mean(&|r| Some(r.wall))),
            o(mean(&|r| r.steps)),
            o(mean(&|r| r.buckling)),
            o(rel(&|r| r.buckling)),
            o(mean(&|r| r.folds)),
            o(mean(&|r| r.d_eff)),
            o(rel(&|r| r.d_eff)),
            o(mean(&|r| r.t1)),
            o(rel(&|r| r.t1)),
            o(mean(&|r| r.t1_net)),
            o(rel(&|r| r.t1_net)),
        )
        .unwrap();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::series::TimeSeries;

    #[test]
    fn the_crossing_of_an_exponential_is_found_between_samples() {
        // δz_a = 0.01 e^{t/50}: reaches 0.3 at t = 50 ln 30.
        let series: Vec<(f64, f64)> = (0..50)
            .map(|k| (10.0 * k as f64, 0.01 * (0.2 * k as f64).exp()))
            .collect();
        let t = crossing_time(&series, 0.3).unwrap();
        assert!((t - 50.0 * 30f64.ln()).abs() < 1e-9, "{t}");
        assert_eq!(crossing_time(&series[..5], 0.3), None);
        assert_eq!(crossing_time(&[(0.0, 1.0)], 0.3), Some(0.0));
    }

    /// (id, replica, dt, dt_max, buckling time, wall, D_eff, T1s, reversed T1s).
    type Fake<'a> = (&'a str, u32, f64, &'a str, f64, f64, f64, u32, u32);

    /// Writes a sweep folder with one run per [`Fake`], its δz_a crossing
    /// [`BUCKLED`] at the given time.
    fn fake_sweep(dir: &Path, runs: &[Fake]) {
        use crate::store::summary::{RunColumns, SummaryRow};
        let folder = Folder::new(dir);
        let mut rows = Vec::new();
        for &(id, rep, dt, dt_max, rate, wall, d, t1, reversed) in runs {
            let mut row = SummaryRow {
                run: RunColumns {
                    run_id: id.into(),
                    replica: rep,
                    dt,
                    dt_max: dt_max.parse().ok(),
                    ..RunColumns::default()
                },
                ..SummaryRow::default()
            };
            let o = &mut row.outcome;
            o.status = RowStatus::Done;
            (o.wall_s, o.steps, o.d_eff) = (Some(wall), Some(100), Some(d));
            (o.t1_merged, o.t1_reversed) = (Some(t1 as u64), Some(reversed as u64));
            for (name, value) in [("folds_x", "3"), ("folds_y", "0")] {
                let k = crate::features::COLUMNS
                    .iter()
                    .position(|c| *c == name)
                    .unwrap();
                row.feature_cells[k] = Some(value.into());
            }
            rows.push(row);
            let run = folder.run(id);
            std::fs::create_dir_all(run.dir()).unwrap();
            let ts = TimeSeries::of_delta_z((0..100).map(|k| {
                let t = 5.0 * k as f64;
                (t, BUCKLED * ((t - rate) / 20.0).exp())
            }));
            run.write_timeseries(&ts).unwrap();
        }
        summary::write(&folder.summary(), &rows).unwrap();
    }

    #[test]
    fn the_table_compares_each_replica_with_its_reference() {
        let root = std::env::temp_dir().join(format!("epimorph-dt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (fixed, controlled) = (root.join("fixed"), root.join("controlled"));
        // Replica 0 and 1 at dt = 0.01 (reference) and 0.02: buckling at t = 100
        // and 110 (+10 %), fold counts 3 and 3, D_eff 1.0 and 0.9 (−10 %), T1s
        // 10 of which 2 reversed, and 10 of which 6 reversed (net −50 %).
        fake_sweep(
            &fixed,
            &[
                ("a0", 0, 0.01, "", 100.0, 4.0, 1.0, 10, 2),
                ("a1", 1, 0.01, "", 100.0, 4.0, 1.0, 10, 2),
                ("b0", 0, 0.02, "", 110.0, 2.0, 0.9, 10, 6),
                ("b1", 1, 0.02, "", 110.0, 2.0, 0.9, 10, 6),
            ],
        );
        // Under step control (another sweep, pooled): buckling at 105 (+5 %).
        fake_sweep(
            &controlled,
            &[
                ("c0", 0, 0.005, "0.04", 105.0, 1.0, 1.0, 8, 0),
                ("c1", 1, 0.005, "0.04", 105.0, 1.0, 1.0, 8, 0),
            ],
        );
        let table = dt_table(&fixed, &[&controlled]).unwrap();
        let header: Vec<&str> = table.lines().next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let rows: Vec<Vec<&str>> = table
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows.len(), 3, "{table}");
        let f = |s: &str| s.parse::<f64>().unwrap();
        let close = |row: usize, name: &str, x: f64| {
            let v = f(rows[row][col(name)]);
            assert!(
                (v - x).abs() < 1e-9,
                "{name} of row {row}: {v} vs {x}\n{table}"
            );
        };
        // Fixed steps first, by dt; the reference is the smallest fixed dt.
        assert_eq!((rows[0][0], rows[0][1]), ("0.01", ""));
        close(0, "buckling_time", 100.0);
        close(0, "buckling_time_rel_error", 0.0);
        close(1, "buckling_time", 110.0);
        close(1, "buckling_time_rel_error", 0.1);
        assert_eq!(rows[1][col("fold_count_exact")], "true");
        close(1, "d_eff_rel_error", 0.1);
        close(1, "wall_s", 2.0);
        close(1, "t1_net", 4.0);
        close(1, "t1_net_rel_error", 0.5);
        assert_eq!((rows[2][0], rows[2][1]), ("0.005", "0.04"));
        close(2, "buckling_time_rel_error", 0.05);
        close(2, "t1_rel_error", 0.2);
        close(2, "t1_net_rel_error", 0.0);
        std::fs::remove_dir_all(&root).unwrap();
    }
}
