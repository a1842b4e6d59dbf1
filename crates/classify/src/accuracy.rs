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

use crate::diagram::{DiagramError, Row, read_table};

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
    wall: f64,
}

/// `dt_table.csv` of a sweep with a dt axis in `dir`: one row per dt with the
/// mean of each observable, its mean relative error against the smallest dt of
/// the same replica, and the wall time.
pub fn dt_table(dir: &Path) -> Result<String, DiagramError> {
    let summary = dir.join("summary.csv");
    let rows = read_table(&summary, &["run_id", "replica", "dt", "status", "wall_s"])?;
    let num = |r: &Row, c: &str| r.get(c).and_then(|v| v.parse::<f64>().ok());
    let mut runs: BTreeMap<(String, String), Observed> = BTreeMap::new();
    for r in rows.iter().filter(|r| r["status"] == "done") {
        let series_path = dir.join("runs").join(&r["run_id"]).join("timeseries.csv");
        let buckling = match read_table(&series_path, &["t", "delta_z_apical"]) {
            Ok(ts) => {
                let series: Vec<(f64, f64)> = ts
                    .iter()
                    .filter_map(|s| Some((num(s, "t")?, num(s, "delta_z_apical")?)))
                    .collect();
                crossing_time(&series, BUCKLED)
            }
            Err(_) => None,
        };
        runs.insert(
            (r["dt"].clone(), r["replica"].clone()),
            Observed {
                buckling,
                folds: match (num(r, "folds_x"), num(r, "folds_y")) {
                    (Some(x), Some(y)) => Some(x.hypot(y)),
                    _ => None,
                },
                d_eff: num(r, "d_eff"),
                t1: num(r, "t1_merged"),
                wall: num(r, "wall_s").unwrap_or(f64::NAN),
            },
        );
    }
    let reference_dt = runs.keys().map(|(dt, _)| dt.clone()).min_by(|a, b| {
        a.parse::<f64>()
            .unwrap_or(0.0)
            .total_cmp(&b.parse::<f64>().unwrap_or(0.0))
    });
    let mut dts: Vec<String> = runs.keys().map(|(dt, _)| dt.clone()).collect();
    dts.sort_by(|a, b| {
        a.parse::<f64>()
            .unwrap_or(0.0)
            .total_cmp(&b.parse::<f64>().unwrap_or(0.0))
    });
    dts.dedup();
    let mut out = String::from(
        "dt,replicas,wall_s,buckling_time,buckling_time_rel_error,fold_count,fold_count_exact,d_eff,d_eff_rel_error,t1_merged,t1_rel_error\n",
    );
    let Some(reference_dt) = reference_dt else {
        return Ok(out);
    };
    for dt in dts {
        let members: Vec<(&String, &Observed)> = runs
            .iter()
            .filter(|((d, _), _)| *d == dt)
            .map(|((_, rep), o)| (rep, o))
            .collect();
        let mean = |f: &dyn Fn(&Observed) -> Option<f64>| {
            let v: Vec<f64> = members.iter().filter_map(|(_, o)| f(o)).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let rel = |f: &dyn Fn(&Observed) -> Option<f64>| {
            let v: Vec<f64> = members
                .iter()
                .filter_map(|(rep, o)| {
                    let r = runs.get(&(reference_dt.clone(), (*rep).clone()))?;
                    let (x, x0) = (f(o)?, f(r)?);
                    (x0 != 0.0).then(|| ((x - x0) / x0).abs())
                })
                .collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let exact = members
            .iter()
            .filter_map(|(rep, o)| {
                Some(o.folds? == runs.get(&(reference_dt.clone(), (*rep).clone()))?.folds?)
            })
            .all(|x| x);
        let o = |x: Option<f64>| x.map(|v| v.to_string()).unwrap_or_default();
        writeln!(
            out,
            "{dt},{},{},{},{},{},{exact},{},{},{},{}",
            members.len(),
            o(mean(&|r| Some(r.wall))),
            o(mean(&|r| r.buckling)),
            o(rel(&|r| r.buckling)),
            o(mean(&|r| r.folds)),
            o(mean(&|r| r.d_eff)),
            o(rel(&|r| r.d_eff)),
            o(mean(&|r| r.t1)),
            o(rel(&|r| r.t1)),
        )
        .unwrap();
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_table_compares_each_replica_with_its_reference() {
        let dir = std::env::temp_dir().join(format!("epimorph-dt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut summary =
            String::from("run_id,replica,dt,status,wall_s,folds_x,folds_y,d_eff,t1_merged\n");
        // Replica 0 and 1 at dt = 0.01 (reference) and 0.02: buckling at t = 100
        // and 110 (+10 %), fold counts 3 and 3, D_eff 1.0 and 0.9 (−10 %).
        for (id, rep, dt, rate, wall, d) in [
            ("a0", 0, 0.01, 100.0, 4.0, 1.0),
            ("a1", 1, 0.01, 100.0, 4.0, 1.0),
            ("b0", 0, 0.02, 110.0, 2.0, 0.9),
            ("b1", 1, 0.02, 110.0, 2.0, 0.9),
        ] {
            summary.push_str(&format!("{id},{rep},{dt},done,{wall},3,0,{d},10\n"));
            let run = dir.join("runs").join(id);
            std::fs::create_dir_all(&run).unwrap();
            let mut ts = String::from("t,delta_z_apical\n");
            for k in 0..100 {
                let t = 5.0 * k as f64;
                ts.push_str(&format!("{t},{}\n", BUCKLED * ((t - rate) / 20.0).exp()));
            }
            std::fs::write(run.join("timeseries.csv"), ts).unwrap();
        }
        std::fs::write(dir.join("summary.csv"), summary).unwrap();
        let table = dt_table(&dir).unwrap();
        let rows: Vec<Vec<&str>> = table
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect())
            .collect();
        assert_eq!(rows.len(), 2);
        let f = |s: &str| s.parse::<f64>().unwrap();
        assert_eq!(rows[0][0], "0.01");
        assert!((f(rows[0][3]) - 100.0).abs() < 1e-9 && f(rows[0][4]) == 0.0);
        assert!((f(rows[1][3]) - 110.0).abs() < 1e-9, "{table}");
        assert!((f(rows[1][4]) - 0.1).abs() < 1e-9, "{table}");
        assert_eq!(rows[1][6], "true");
        assert!((f(rows[1][8]) - 0.1).abs() < 1e-9, "{table}");
        assert!((f(rows[1][2]) - 2.0).abs() < 1e-12);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
