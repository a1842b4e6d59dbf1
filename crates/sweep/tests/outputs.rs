//! A sweep's outputs: the summary and run files, the same on any thread
//! count, and the morphology series as outputs only.

mod common;

use std::path::Path;

use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;

use common::*;

#[test]
fn a_sweep_writes_its_outputs_and_summary_and_is_the_same_on_any_thread_count() {
    let dir = scratch("threads");
    let plan = write_plan(&dir, TINY);
    let one = dir.join("one");
    let two = dir.join("two");
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        sweep_with(&plan, out, "--threads", threads);
    }
    let s = summary(&one);
    assert_eq!(s.len(), 4);
    let header = std::fs::read_to_string(one.join("summary.csv")).unwrap();
    let cols: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    // Columns after wall_s moved one to the left in `summary`.
    let status = cols.iter().position(|c| *c == "status").unwrap();
    let steps = cols.iter().position(|c| *c == "steps").unwrap() - 1;
    let phase = cols.iter().position(|c| *c == "phase").unwrap() - 1;
    let measure = cols.iter().position(|c| *c == "phase_measure").unwrap() - 1;
    for row in s.values() {
        assert_eq!(row[status], "done");
        assert_eq!(row[steps], "500");
        assert!(matches!(row[phase].as_str(), "solid" | "fluid"), "{row:?}");
        assert_eq!(row[measure], "t1_rate_late");
    }
    for f in ["plan.toml", "manifest.json"] {
        assert!(one.join(f).exists(), "{f}");
    }
    let run = std::fs::read_dir(one.join("runs"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    for f in [
        "params.json",
        "timeseries.csv",
        "final.state.json",
        "height_field.csv",
        "cells.csv",
        "status.json",
    ] {
        assert!(run.join(f).exists(), "{f}");
    }
    assert!(!run.join("checkpoint.state.json").exists());
    let series = std::fs::read_to_string(run.join("timeseries.csv")).unwrap();
    assert_eq!(series.lines().count(), 1 + 6, "t = 0, 1, …, 5");
    assert_eq!(summary(&one), summary(&two));
    assert_eq!(outputs(&one), outputs(&two));
    // Running again does nothing and changes nothing.
    let before = outputs(&one);
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), one.as_os_str()]);
    assert!(o.status.success());
    assert_eq!(outputs(&one), before);
    // `merge --relabel` measures again the phase a status lacks (rules ≤ 4).
    let path = run.join("status.json");
    let mut status: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    status.as_object_mut().unwrap().remove("phase");
    std::fs::write(&path, serde_json::to_string(&status).unwrap()).unwrap();
    let o = sweep(&["merge".as_ref(), one.as_os_str(), "--relabel".as_ref()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&one), summary(&two));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// One active run of 24 × 24 cells (several blocks of cells) on two threads
/// inside the run gives the outputs of one thread.
#[test]
fn a_run_on_two_threads_inside_gives_the_bits_of_one() {
    let dir = scratch("threads-in-run");
    let text = TINY
        .replace("replicas = 2", "replicas = 1")
        .replace("rows = 4\ncols = 4", "rows = 24\ncols = 24")
        .replace("sigma = [0.0, 0.3]", "sigma = [0.3]")
        .replace("t_end = 5.0", "t_end = 2.0")
        .replace("checkpoint_every = 2.0", "checkpoint_every = 0.5");
    let plan = write_plan(&dir, &text);
    let one = dir.join("one");
    let two = dir.join("two");
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        sweep_with(&plan, out, "--threads-per-run", threads);
        let manifest: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("manifest.json")).unwrap()).unwrap();
        assert_eq!(
            manifest["threads_per_run"].as_u64().unwrap().to_string(),
            threads
        );
    }
    assert_eq!(summary(&one), summary(&two));
    assert_eq!(outputs(&one), outputs(&two));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `morphology_every` classifies the state along the way: rows at its
/// multiples, the last one the run's final features and label, a height map
/// for each; the run's id and every other output are those without it.
#[test]
fn a_morphology_series_adds_rows_and_changes_nothing_else() {
    let dir = scratch("morphology");
    let plain = write_plan(&dir, TINY);
    let with = dir.join("with.toml");
    std::fs::write(
        &with,
        TINY.replace("cadence = 1.0", "cadence = 1.0\nmorphology_every = 2.0"),
    )
    .unwrap();
    let ids = |p: &Path| -> Vec<String> {
        expand(&Plan::load(p).unwrap())
            .unwrap()
            .into_iter()
            .map(|r| r.id)
            .collect()
    };
    assert_eq!(ids(&plain), ids(&with));
    let (a, b) = (dir.join("plain"), dir.join("with"));
    for (p, o) in [(&plain, &a), (&with, &b)] {
        let o = sweep(&[p.as_os_str(), "--out".as_ref(), o.as_os_str()]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(summary(&a), summary(&b));
    assert_eq!(outputs(&a).len(), 4);
    for (id, (state, series)) in outputs(&a) {
        let run = b.join("runs").join(&id);
        assert_eq!(std::fs::read(run.join("final.state.json")).unwrap(), state);
        assert_eq!(std::fs::read(run.join("timeseries.csv")).unwrap(), series);
        assert!(!a.join("runs").join(&id).join("morphology.csv").exists());
        let text = std::fs::read_to_string(run.join("morphology.csv")).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let times: Vec<&str> = rows[1..].iter().map(|r| r[0]).collect();
        assert_eq!(times, ["2", "4"], "t_end = 5 is not a multiple of 2");
        for t in ["2", "4"] {
            assert!(run.join(format!("height-t{t}.png")).exists());
        }
        assert_eq!(rows[0][0], "t");
        assert_eq!(rows[0].last(), Some(&"rules_version"));
    }
    // At a multiple that is the end, the last row is the run's summary.
    let every_five = dir.join("five.toml");
    std::fs::write(
        &every_five,
        TINY.replace("cadence = 1.0", "cadence = 1.0\nmorphology_every = 5.0"),
    )
    .unwrap();
    let c = dir.join("five");
    let o = sweep(&[every_five.as_os_str(), "--out".as_ref(), c.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let header = std::fs::read_to_string(c.join("summary.csv")).unwrap();
    let columns: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    for (id, row) in summary(&c) {
        let text =
            std::fs::read_to_string(c.join("runs").join(&id).join("morphology.csv")).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2, "{text}");
        let names: Vec<&str> = lines[0].split(',').collect();
        let last: Vec<&str> = lines[1].split(',').collect();
        for (name, value) in names.iter().zip(&last).skip(1) {
            // `summary` drops the wall-time column: find by name among the rest.
            let at = columns
                .iter()
                .filter(|c| **c != "wall_s")
                .position(|c| c == name)
                .unwrap();
            assert_eq!(&row[at], value, "{name}");
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
