//! End-to-end runs of tiny plans: expansion, ids and seeds, summaries,
//! determinism across thread counts, kill-and-resume, lock and plan checks.

use epimorph_core::topology::RosetteTiming;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("epimorph-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_plan(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("plan.toml");
    std::fs::write(&p, text).unwrap();
    p
}

const TINY: &str = r#"
version = 1
name = "tiny"
seed = 3
replicas = 2

[scene]
rows = 4
cols = 4
alpha_plus_beta = 2.0
dt = 0.01
duration = 4.0
t_end = 5.0
cadence = 1.0
checkpoint_every = 2.0
strain = { mode = "uniaxial-x", eps = 0.2 }

[grid]
sigma = [0.0, 0.3]
"#;

/// [`TINY`] grown so that a sweep of it lasts several seconds even on a quiet
/// machine: long enough to be killed or interrupted in the middle of its runs.
fn long_enough_to_interrupt() -> String {
    TINY.replace("rows = 4\ncols = 4", "rows = 8\ncols = 8")
        .replace("dt = 0.01", "dt = 0.005")
        .replace("t_end = 5.0", "t_end = 60.0")
        .replace("duration = 4.0", "duration = 45.0")
}

/// [`TINY`] with a dt far beyond stability: the explicit step blows up at
/// σ = 0.3, so some runs fail.
fn blowing_up() -> String {
    TINY.replace("dt = 0.01", "dt = 0.5")
        .replace("t_end = 5.0", "t_end = 50.0")
}

fn sweep(args: &[&std::ffi::OsStr]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_sweep"))
        .args(args)
        .output()
        .unwrap()
}

/// summary.csv as rows keyed by run id, without the wall-time column.
/// Runs `plan` into `out` with one more option and its value; it must succeed.
fn sweep_with(plan: &Path, out: &Path, option: &str, value: &str) {
    let o = sweep(&[
        plan.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        option.as_ref(),
        value.as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn summary(dir: &Path) -> BTreeMap<String, Vec<String>> {
    let text = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_s").unwrap();
    lines
        .map(|l| {
            let cells: Vec<String> = l.split(',').map(str::to_string).collect();
            let mut kept = cells.clone();
            kept.remove(wall);
            (cells[0].clone(), kept)
        })
        .collect()
}

/// Every run's final state and time series (with its morphology series, if
/// any), by run id.
fn outputs(dir: &Path) -> BTreeMap<String, (Vec<u8>, Vec<u8>)> {
    std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            let id = p.file_name().unwrap().to_string_lossy().into_owned();
            let state = std::fs::read(p.join("final.state.json")).unwrap();
            let mut series = std::fs::read(p.join("timeseries.csv")).unwrap();
            series.extend(std::fs::read(p.join("morphology.csv")).unwrap_or_default());
            (id, (state, series))
        })
        .collect()
}

/// The ids of committed results are those their plans expand to today: a
/// change of the id or seed function (or of the one-at-a-time expansion)
/// would orphan every results folder.
#[test]
fn committed_results_are_the_runs_their_plans_expand_to() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
    for name in ["quickstart_replicas", "fig5a", "sigma_star_8", "fig2c"] {
        let folder = epimorph_classify::store::Folder::new(results.join(name));
        let plan = Plan::load(&folder.plan()).unwrap();
        let runs = expand(&plan).unwrap();
        assert_eq!(runs.len(), plan.run_count(), "{name}");
        let one_at_a_time: Vec<_> = epimorph_sweep::expand::runs(&plan)
            .map(Result::unwrap)
            .collect();
        assert_eq!(one_at_a_time, runs, "{name}");
        // Run folders where they are kept, else the table's rows.
        let mut committed = folder.run_ids();
        if committed.is_empty() {
            let rows = epimorph_classify::store::summary::read(&folder.summary()).unwrap();
            committed = rows.into_iter().map(|r| r.run.run_id).collect();
        }
        assert_eq!(committed.len(), runs.len(), "{name}");
        for r in &runs {
            assert!(
                committed.contains(&r.id),
                "{name}: run {} is not committed",
                r.id
            );
        }
    }
}

#[test]
fn expansion_ids_and_seeds_are_stable() {
    let dir = scratch("expand");
    let path = write_plan(&dir, TINY);
    let plan = Plan::load(&path).unwrap();
    let runs = expand(&plan).unwrap();
    assert_eq!(runs.len(), 4);
    let ids: std::collections::BTreeSet<_> = runs.iter().map(|r| r.id.clone()).collect();
    let seeds: std::collections::BTreeSet<_> = runs.iter().map(|r| r.seed).collect();
    assert_eq!(
        (ids.len(), seeds.len()),
        (4, 4),
        "ids and seeds are distinct"
    );
    // Same plan, same runs.
    assert_eq!(expand(&Plan::load(&path).unwrap()).unwrap(), runs);
    // A new axis value and a new axis leave the existing runs' ids and seeds be.
    let grown = TINY.replace("sigma = [0.0, 0.3]", "sigma = [0.0, 0.1, 0.3]");
    let more = expand(&Plan::parse(&grown, &path).unwrap()).unwrap();
    assert_eq!(more.len(), 6);
    for r in &runs {
        assert!(
            more.iter().any(|m| m.id == r.id && m.seed == r.seed),
            "run {} changed",
            r.id
        );
    }
    let other_seed =
        expand(&Plan::parse(&TINY.replace("seed = 3", "seed = 4"), &path).unwrap()).unwrap();
    assert!(other_seed.iter().all(|r| !ids.contains(&r.id)));
    // A dt axis: one physical run at several resolutions, so its runs share the
    // seed of the scene's dt (the existing runs, at that dt, are unchanged) and
    // differ in id.
    let with_dt = TINY.replace(
        "sigma = [0.0, 0.3]",
        "sigma = [0.0, 0.3]\ndt = [0.01, 0.005]",
    );
    let resolved = expand(&Plan::parse(&with_dt, &path).unwrap()).unwrap();
    assert_eq!(resolved.len(), 8);
    for r in &runs {
        assert!(resolved.iter().any(|m| m.id == r.id && m.seed == r.seed));
        let finer = resolved
            .iter()
            .find(|m| {
                m.params.dt == 0.005 && m.params.sigma == r.params.sigma && m.replica == r.replica
            })
            .unwrap();
        assert_eq!(finer.seed, r.seed);
        assert_ne!(finer.id, r.id);
        assert_eq!(finer.steps(), 2 * r.steps());
    }
    // Another integrator is the same physical run too: same seeds, other ids; and
    // an explicit `euler` is the default, the very same runs.
    let with_integrator = |name: &str| {
        let text = TINY.replace("dt = 0.01", &format!("dt = 0.01\nintegrator = \"{name}\""));
        expand(&Plan::parse(&text, &path).unwrap()).unwrap()
    };
    let heun = with_integrator("heun");
    for (h, r) in heun.iter().zip(&runs) {
        assert_eq!(h.params.integrator, epimorph_core::Integrator::Heun);
        assert_eq!(h.seed, r.seed);
        assert_ne!(h.id, r.id);
    }
    assert_eq!(with_integrator("euler"), runs);
    // A looser volume tolerance reaches the run: another run of the same seed.
    let loose = TINY.replace("dt = 0.01", "dt = 0.01\nvolume_tolerance = 1e-8");
    let loose = expand(&Plan::parse(&loose, &path).unwrap()).unwrap();
    for (l, r) in loose.iter().zip(&runs) {
        assert_eq!(l.params.volume_tolerance, 1e-8);
        assert_eq!(r.params.volume_tolerance, 1e-10);
        assert_eq!(l.seed, r.seed);
        assert_ne!(l.id, r.id);
    }
    // So is a run under step control.
    let controlled = TINY.replace("dt = 0.01", "dt = 0.01\ndt_max = 0.04");
    let controlled = expand(&Plan::parse(&controlled, &path).unwrap()).unwrap();
    for (c, r) in controlled.iter().zip(&runs) {
        assert_eq!(c.params.dt_max, Some(0.04));
        assert_eq!(c.seed, r.seed);
        assert_ne!(c.id, r.id);
    }
    // And one whose rosettes resolve at the nearest step end; an explicit
    // `exact` is the default, the very same runs; another value is refused.
    let timing = |value: &str| {
        let text = TINY.replace(
            "dt = 0.01",
            &format!("dt = 0.01\ndt_max = 0.04\nrosette_timing = \"{value}\""),
        );
        Plan::parse(&text, &path).map(|p| expand(&p).unwrap())
    };
    let nearest = timing("nearest-step-end").unwrap();
    for (n, c) in nearest.iter().zip(&controlled) {
        assert_eq!(n.params.t1.timing, RosetteTiming::NearestStepEnd);
        assert_eq!(n.seed, c.seed);
        assert_ne!(n.id, c.id);
    }
    assert_eq!(timing("exact").unwrap(), controlled);
    let err = timing("late").unwrap_err().to_string();
    assert!(
        err.contains("rosette_timing") && err.contains("nearest-step-end"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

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

/// `--only sigma=0` runs the solid half of a plan, lists the rest as pending,
/// and then the full sweep finishes the rest with the same results as a sweep
/// run in one go; a condition that no run meets, or an unknown key, is refused.
#[test]
fn only_runs_a_subset_and_the_rest_follows() {
    let dir = scratch("only");
    let plan = write_plan(&dir, TINY);
    let parts = dir.join("parts");
    let whole = dir.join("whole");
    fn out(o: &Path) -> [&std::ffi::OsStr; 2] {
        ["--out".as_ref(), o.as_os_str()]
    }
    let o = sweep(
        &[
            &[plan.as_os_str()][..],
            &out(&parts),
            &["--only".as_ref(), "sigma=0".as_ref()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&parts);
    let header = std::fs::read_to_string(parts.join("summary.csv")).unwrap();
    let cols: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    let (sigma, status) = (
        cols.iter().position(|c| *c == "sigma").unwrap(),
        cols.iter().position(|c| *c == "status").unwrap(),
    );
    assert_eq!(s.len(), 4);
    for row in s.values() {
        let expected = if row[sigma] == "0" { "done" } else { "pending" };
        assert_eq!(row[status], expected);
    }
    // The dry run tells the same, run by run, and what is left.
    let o = sweep(&[&[plan.as_os_str(), "--dry-run".as_ref()][..], &out(&parts)].concat());
    let listing = String::from_utf8_lossy(&o.stdout);
    let ending = |word: &str| listing.lines().filter(|l| l.ends_with(word)).count();
    assert_eq!((ending("\tdone"), ending("\tpending")), (2, 2), "{listing}");
    assert!(listing.contains("still to run in"), "{listing}");
    for args in [&out(&parts)[..], &out(&whole)[..]] {
        let o = sweep(&[&[plan.as_os_str()][..], args].concat());
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(summary(&parts), summary(&whole));
    assert_eq!(outputs(&parts), outputs(&whole));
    // Alternatives: both σ of the plan, one of its replicas.
    let listed = |only: &[&str]| -> usize {
        let mut args: Vec<&std::ffi::OsStr> = vec![plan.as_os_str(), "--dry-run".as_ref()];
        for o in only {
            args.extend(["--only".as_ref(), std::ffi::OsStr::new(o)]);
        }
        let o = sweep(&args);
        assert!(o.status.success(), "{only:?}");
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .filter(|l| l.len() > 16 && l.as_bytes()[16] == b'\t')
            .count()
    };
    assert_eq!(listed(&["sigma=0"]), 2);
    assert_eq!(listed(&["sigma=0,0.3"]), 4);
    assert_eq!(listed(&["sigma=0, 0.3", "replica=1"]), 2);
    for bad in ["strain=none", "sigmx=0", "sigma=zero", "sigma=0,zero"] {
        let o = sweep(
            &[
                &[plan.as_os_str()][..],
                &out(&dir.join("bad")),
                &["--only".as_ref(), bad.as_ref()],
            ]
            .concat(),
        );
        assert_eq!(o.status.code(), Some(2), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--only"), "{bad}: {err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A sweep takes its runs longest expected first, by the pace of the plan's
/// done runs in the folder: here the twins of the replica-0 runs, whose
/// recorded wall times are set to make σ = 0.3 the long one (plan order puts
/// σ = 0 first).
#[test]
fn runs_are_taken_longest_expected_first() {
    let dir = scratch("order");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    sweep_with(&plan, &out, "--only", "replica=0");
    let runs = expand(&Plan::load(&plan).unwrap()).unwrap();
    for run in runs.iter().filter(|r| r.replica == 0) {
        let path = out.join("runs").join(&run.id).join("status.json");
        let mut status: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
        status["wall_s"] = (if run.params.sigma > 0.0 { 100.0 } else { 1.0 }).into();
        std::fs::write(&path, status.to_string()).unwrap();
    }
    let o = sweep(&[
        plan.as_os_str(),
        "--dry-run".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let listing = String::from_utf8_lossy(&o.stdout);
    assert!(
        listing.contains("at the pace of its 2 done runs there: 101 s"),
        "{listing}"
    );
    let o = sweep(&[
        plan.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--threads".as_ref(),
        "1".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = String::from_utf8_lossy(&o.stderr);
    let finished: Vec<&str> = log
        .lines()
        .filter_map(|l| l.split("run ").nth(1)?.split(' ').next())
        .collect();
    let id = |sigma: f64| {
        let r = runs
            .iter()
            .find(|r| r.replica == 1 && r.params.sigma == sigma)
            .unwrap();
        r.id.as_str()
    };
    // The done runs cost nothing and are not run again.
    assert_eq!(finished, [id(0.3), id(0.0)], "{log}");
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

/// `sweep PLAN --dry-run | head -1`: a reader that closes the pipe at once
/// ends the listing quietly (no panic, exit 0).
#[test]
fn a_dry_run_into_a_closed_pipe_ends_quietly() {
    let dir = scratch("dry-pipe");
    let plan = write_plan(&dir, &TINY.replace("replicas = 2", "replicas = 2000"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_sweep"))
        .arg(&plan)
        .arg("--dry-run")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A fresh clone holds only the small records git keeps of each run
/// (`status.json`, `params.json`, `timeseries.csv`): the sweep skips the runs
/// they mark finished and rewrites the same summary.
#[test]
fn a_folder_with_only_the_kept_records_is_skipped() {
    let dir = scratch("kept");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    let go = || sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(go().status.success());
    let before = summary(&out);
    for run in std::fs::read_dir(out.join("runs")).unwrap() {
        for f in std::fs::read_dir(run.unwrap().path()).unwrap() {
            let f = f.unwrap().path();
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            if !["status.json", "params.json", "timeseries.csv"].contains(&name.as_str()) {
                std::fs::remove_file(f).unwrap();
            }
        }
    }
    std::fs::remove_file(out.join("summary.csv")).unwrap();
    assert!(go().status.success());
    assert_eq!(summary(&out), before);
    let states = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .filter(|r| r.as_ref().unwrap().path().join("final.state.json").exists())
        .count();
    assert_eq!(states, 0, "no run was redone");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Results committed before the runs' records were kept have only their
/// `summary.csv`, some with an older header: its finished rows are their
/// record, so nothing is redone and no row turns `pending`.
#[test]
fn a_folder_with_only_its_summary_is_skipped_and_keeps_its_rows() {
    let dir = scratch("summary-only");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    let go = || sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(go().status.success());
    let text = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    std::fs::remove_dir_all(out.join("runs")).unwrap();
    // An older table without the `t1_reversed` column, and one run not in it.
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let gone = header.iter().position(|h| *h == "t1_reversed").unwrap();
    let drop_column = |l: &str| {
        let mut cells: Vec<&str> = l.split(',').collect();
        cells.remove(gone);
        cells.join(",")
    };
    let lines: Vec<&str> = text.lines().collect();
    let older: Vec<String> = lines[..lines.len() - 1]
        .iter()
        .map(|l| drop_column(l))
        .collect();
    std::fs::write(out.join("summary.csv"), older.join("\n") + "\n").unwrap();
    let missing = lines.last().unwrap().split(',').next().unwrap().to_string();

    assert!(go().status.success());
    let before = |l: &str| -> Vec<String> {
        let mut cells: Vec<String> = l.split(',').map(str::to_string).collect();
        cells[gone].clear();
        cells
    };
    let after = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let after: Vec<&str> = after.lines().collect();
    assert_eq!(after[0], lines[0], "the current header");
    for (old, new) in lines[1..lines.len() - 1].iter().zip(&after[1..]) {
        let new: Vec<String> = new.split(',').map(str::to_string).collect();
        assert_eq!(
            new,
            before(old),
            "the kept row, with the column it lacked empty"
        );
    }
    let redone: Vec<String> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|r| r.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        redone,
        std::slice::from_ref(&missing),
        "only the run the table lacked ran"
    );
    assert!(after.last().unwrap().starts_with(&format!("{missing},")));
    assert!(after.last().unwrap().contains(",done,"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn killed_and_resumed_sweeps_match_an_uninterrupted_one() {
    killed_and_resumed_sweep_matches("kill", &long_enough_to_interrupt());
}

/// The same under step control: a controlled run's steps depend on its state
/// and on the observation times only, so a resumed run takes the same steps.
/// Its morphology series too resumes where its checkpoint was.
#[test]
fn killed_and_resumed_controlled_sweeps_match_an_uninterrupted_one() {
    let text = long_enough_to_interrupt()
        .replace(
            "dt = 0.005",
            "dt = 0.0003125\ndt_max = 0.01\nmorphology_every = 5.0",
        )
        .replace("t_end = 60.0", "t_end = 40.0");
    killed_and_resumed_sweep_matches("kill-controlled", &text);
}

fn killed_and_resumed_sweep_matches(name: &str, text: &str) {
    let dir = scratch(name);
    let plan = write_plan(&dir, text);
    let straight = dir.join("straight");
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), straight.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let resumed = dir.join("resumed");
    let mut kills = 0;
    for delay_ms in [400u64, 700, 300, 900, 500, 1100, 600, 800] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_sweep"))
            .arg(&plan)
            .arg("--out")
            .arg(&resumed)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap(); // SIGKILL
            kills += 1;
        }
        child.wait().unwrap();
    }
    assert!(
        kills >= 3,
        "the sweep finished too soon to be killed ({kills} kills)"
    );
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), resumed.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&resumed), summary(&straight));
    assert_eq!(outputs(&resumed), outputs(&straight));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A run another sweep holds is left to it (exit 1, the run named); a claim
/// a killed sweep of this host left is taken over; one naming another host
/// is never taken over, and the message names the file to remove.
#[test]
fn a_claimed_run_is_left_to_its_holder_and_a_changed_plan_is_refused() {
    use epimorph_classify::store::{Folder, lock::Claim};
    let dir = scratch("lock");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    let folder = Folder::new(&out);
    let runs = expand(&Plan::load(&plan).unwrap()).unwrap();
    let (held, foreign, stale) = (&runs[0], &runs[1], &runs[2]);
    for r in [held, foreign, stale] {
        std::fs::create_dir_all(folder.run(&r.id).dir()).unwrap();
    }
    // Held by a live sweep: this test process.
    let claim = Claim::take(&folder.run(&held.id).claim()).unwrap();
    std::fs::write(folder.run(&foreign.id).claim(), "node-b17.cluster 4242\n").unwrap();
    std::fs::write(
        folder.run(&stale.id).claim(),
        format!("{} 4194303\n", epimorph_classify::store::lock::this_host()),
    )
    .unwrap();
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let log = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{log}");
    assert!(log.contains(&format!("run {}: skipped", held.id)), "{log}");
    assert!(
        log.contains(&format!("process {}", std::process::id())),
        "{log}"
    );
    assert!(log.contains("node-b17.cluster"), "{log}");
    assert!(log.contains("remove"), "{log}");
    assert!(
        log.contains("2 done, 0 failed, 0 interrupted, 2 left to other sweeps"),
        "{log}"
    );
    assert!(
        folder.run(&stale.id).status().exists(),
        "the stale claim is taken over"
    );
    assert!(!folder.run(&held.id).status().exists());
    drop(claim);
    std::fs::remove_file(folder.run(&foreign.id).claim()).unwrap();
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for r in &runs {
        assert!(!folder.run(&r.id).claim().exists(), "claims are released");
    }
    // The same folder with another plan.
    let changed = write_plan(
        &dir,
        &TINY.replace("sigma = [0.0, 0.3]", "sigma = [0.0, 0.2]"),
    );
    let o = sweep(&[changed.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different plan"));
    let o = sweep(&[
        changed.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--force".as_ref(),
    ]);
    assert!(o.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An unsharded sweep and the shards of one plan, started together on one
/// folder, never run one run twice: every run is run once, by one of them,
/// and the merge of their work is the sweep of one process.
#[test]
fn sweeps_of_every_shard_layout_side_by_side_run_each_run_once() {
    let dir = scratch("side-by-side");
    let plan = write_plan(&dir, &long_enough_to_interrupt());
    let out = dir.join("out");
    let start = |extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_sweep"));
        c.arg(&plan).arg("--out").arg(&out).args(["--threads", "1"]);
        c.args(extra)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let children = [
        start(&[]),
        start(&["--shard", "0/2"]),
        start(&["--shard", "1/2"]),
        start(&["--shard", "0/3"]),
    ];
    let mut ran: BTreeMap<String, usize> = BTreeMap::new();
    for child in children {
        let o = child.wait_with_output().unwrap();
        let log = String::from_utf8_lossy(&o.stderr);
        assert!(matches!(o.status.code(), Some(0 | 1)), "{log}");
        for line in log.lines().filter(|l| l.ends_with("): done")) {
            let id = line
                .split("run ")
                .nth(1)
                .unwrap()
                .split(' ')
                .next()
                .unwrap();
            *ran.entry(id.to_string()).or_default() += 1;
        }
    }
    let runs = expand(&Plan::load(&plan).unwrap()).unwrap();
    assert_eq!(ran.len(), runs.len(), "{ran:?}");
    assert!(ran.values().all(|&n| n == 1), "{ran:?}");
    let o = sweep(&["merge".as_ref(), out.as_os_str()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let alone = dir.join("alone");
    sweep_with(&plan, &alone, "--threads", "2");
    assert_eq!(summary(&out), summary(&alone));
    assert_eq!(outputs(&out), outputs(&alone));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failing_run_is_recorded_and_the_sweep_goes_on() {
    let dir = scratch("fail");
    let text = blowing_up()
        .replace("cadence = 1.0", "cadence = 1.0\nmorphology_every = 1.0")
        .replace("checkpoint_every = 2.0", "checkpoint_every = 10.0");
    let plan = write_plan(&dir, &text);
    let out = dir.join("out");
    let o = sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    let s = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let failed = s.lines().filter(|l| l.contains(",failed,")).count();
    assert!(failed > 0, "no failure to test; stderr: {err}");
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(&format!("{failed} of 4 runs failed")), "{err}");
    assert_eq!(s.lines().count(), 5, "every run has its row");
    // A failed run's series, observables and morphology alike, run to its
    // last observation.
    for run in std::fs::read_dir(out.join("runs")).unwrap() {
        let run = run.unwrap().path();
        let last = |name: &str| {
            let text = std::fs::read_to_string(run.join(name)).unwrap();
            text.lines()
                .last()
                .unwrap()
                .split(',')
                .next()
                .unwrap()
                .to_string()
        };
        // (none at t = 0: the series starts at its first multiple)
        let observed = last("timeseries.csv");
        let expected = if observed == "0" {
            "t".to_string()
        } else {
            observed
        };
        assert_eq!(last("morphology.csv"), expected, "{}", run.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--retry-failed` runs a failed run again from its last checkpoint: with
/// nothing changed it fails again at the same time with the same reason,
/// its earlier status kept beside. A run whose retry was cut short (its
/// failed status moved aside, no new one yet) is resumed by a plain sweep,
/// not taken for failed by its old summary row.
#[test]
fn a_failed_run_is_retried_from_its_checkpoint() {
    let dir = scratch("retry");
    let plan = write_plan(&dir, &blowing_up());
    let out = dir.join("out");
    let go = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> =
            vec![plan.as_os_str(), "--out".as_ref(), out.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        sweep(&args)
    };
    assert_eq!(go(&[]).status.code(), Some(1));
    let statuses = || -> BTreeMap<String, serde_json::Value> {
        std::fs::read_dir(out.join("runs"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter_map(|p| {
                let s: serde_json::Value =
                    serde_json::from_slice(&std::fs::read(p.join("status.json")).ok()?).unwrap();
                Some((p.file_name().unwrap().to_string_lossy().into_owned(), s))
            })
            .collect()
    };
    let before = statuses();
    let failed: Vec<&String> = before
        .keys()
        .filter(|k| before[*k]["status"] == "failed")
        .collect();
    assert!(!failed.is_empty(), "no failure to retry");
    let rows = summary(&out);
    let o = go(&["--retry-failed"]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let after = statuses();
    for id in &failed {
        let run = out.join("runs").join(id);
        let kept: serde_json::Value =
            serde_json::from_slice(&std::fs::read(run.join("status.failed.json")).unwrap())
                .unwrap();
        assert_eq!(kept, before[*id], "the earlier status, kept");
        for key in ["status", "reason", "failed_at", "steps", "t"] {
            assert_eq!(after[*id][key], before[*id][key], "{id}: {key}");
        }
    }
    assert_eq!(summary(&out).len(), rows.len());
    // A retry cut short: the status moved aside and nothing new yet.
    let id = failed[0];
    let run = out.join("runs").join(id);
    std::fs::rename(run.join("status.json"), run.join("status.failed.json")).unwrap();
    let o = go(&[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        run.join("status.json").exists(),
        "the cut-short retry was run"
    );
    assert_eq!(statuses()[id]["failed_at"], before[id]["failed_at"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_interrupt_checkpoints_and_exits_130_and_the_resumed_sweep_is_identical() {
    interrupted_sweep_matches("sigint", &long_enough_to_interrupt(), false);
}

/// With halvings allowed, what an interrupt saves is the state of the last
/// observation (the one a failure would go back to), not that of the step it
/// came in: observations are every 1.0, and 200 steps apart.
#[test]
fn an_interrupt_with_halvings_allowed_checkpoints_the_last_observation() {
    let text = long_enough_to_interrupt().replace("cadence", "tick_halvings = 1\ncadence");
    interrupted_sweep_matches("sigint-halvings", &text, true);
}

fn interrupted_sweep_matches(name: &str, text: &str, on_observations: bool) {
    let dir = scratch(name);
    let text = text.replace("checkpoint_every = 2.0", "checkpoint_every = 1000.0");
    let plan = write_plan(&dir, &text);
    let straight = dir.join("straight");
    assert!(
        sweep(&[plan.as_os_str(), "--out".as_ref(), straight.as_os_str()])
            .status
            .success()
    );

    let out = dir.join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_sweep"))
        .arg(&plan)
        .arg("--out")
        .arg(&out)
        .args(["--threads", "2"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(600));
    let pid = child.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let o = child.wait_with_output().unwrap();
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // With checkpoints only every 1000 time units, any checkpoint here was
    // written by the interrupt.
    let checkpoints: Vec<PathBuf> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path().join("checkpoint.state.json"))
        .filter(|p| p.exists())
        .collect();
    let off_grid = checkpoints
        .iter()
        .filter(|p| {
            let state: serde_json::Value =
                serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
            let t = state["time"].as_f64().unwrap();
            (t - t.round()).abs() > 1e-9
        })
        .count();
    if on_observations {
        assert_eq!(
            off_grid, 0,
            "an interrupt saved a state between observations"
        );
    }
    let checkpoints = checkpoints.len();
    assert!(checkpoints > 0, "no checkpoint written on interrupt");
    // Only the runs in progress (two workers) checkpoint; none is begun after
    // the interrupt.
    assert!(checkpoints <= 2, "{checkpoints} checkpoints from 2 workers");
    assert!(!out.join(".lock").exists(), "the lock outlived the sweep");
    assert!(
        sweep(&[plan.as_os_str(), "--out".as_ref(), out.as_os_str()])
            .status
            .success()
    );
    assert_eq!(summary(&out), summary(&straight));
    assert_eq!(outputs(&out), outputs(&straight));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An active 8 × 8 patch at dt = 0.8, far beyond the explicit step's
/// stability (0.2 holds it): observed every 0.8 time units, on its tick.
const UNSTABLE: &str = r#"
version = 1
name = "unstable"
seed = 11
replicas = 1

[scene]
rows = 8
cols = 8
alpha_plus_beta = 2.0
sigma = 0.3
dt = 0.8
t_end = 8.0
cadence = 0.8
checkpoint_every = 1.6
strain = { mode = "none" }
"#;

/// The one run of a plan text, and the run's folder under `dir`.
fn only_run(text: &str) -> epimorph_sweep::expand::Run {
    let plan = Plan::parse(text, Path::new("plan.toml")).unwrap();
    let mut runs = expand(&plan).unwrap();
    assert_eq!(runs.len(), 1);
    runs.remove(0)
}

/// Runs `run` in `dir` to its end, raising the stop flag at the observation
/// at `stop_at` (then resuming); the status it ends with.
fn run_to_end(
    run: &epimorph_sweep::expand::Run,
    dir: &Path,
    stop_at: Option<f64>,
) -> epimorph_sweep::runner::Status {
    use epimorph_sweep::runner::{Ended, execute_run};
    use std::sync::atomic::{AtomicBool, Ordering};
    let dir = &epimorph_classify::store::RunFolder::at(dir);
    let stop = AtomicBool::new(false);
    let first = execute_run(run, dir, &stop, |t| {
        if stop_at.is_some_and(|s| (t - s).abs() < 1e-9) {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    let ended = match first {
        Ended::Interrupted => {
            stop.store(false, Ordering::Relaxed);
            execute_run(run, dir, &stop, |_| {}).unwrap()
        }
        done => done,
    };
    match ended {
        Ended::Finished(status) => *status,
        Ended::Interrupted => panic!("not interrupted the second time"),
    }
}

/// With `tick_halvings`, a run that blows up goes back to its last
/// observation and on with the tick halved, as often as it must and the plan
/// allows; interrupted at any observation, before or after its rewinds, and
/// resumed, it ends bit for bit as the uninterrupted run.
#[test]
fn a_blown_up_run_goes_back_to_its_last_observation_and_on_at_half_the_tick() {
    let dir = scratch("halve");
    let plain = only_run(UNSTABLE);
    let failed = run_to_end(&plain, &dir.join("plain"), None);
    assert!(!failed.is_done());
    assert!(failed.rewinds.is_empty());

    // One halving is not enough at dt = 0.8: the run fails at dt = 0.4.
    let once = only_run(&UNSTABLE.replace("cadence", "tick_halvings = 1\ncadence"));
    assert_eq!(once.id, plain.id, "the key is not part of the id");
    let still = run_to_end(&once, &dir.join("once"), None);
    assert!(!still.is_done());
    assert_eq!(still.rewinds.len(), 1);
    assert_eq!(still.rewinds[0].dt, 0.4);

    let run = only_run(&UNSTABLE.replace("cadence", "tick_halvings = 3\ncadence"));
    let out = dir.join("straight");
    let straight = run_to_end(&run, &out, None);
    assert!(straight.is_done(), "{:?}", straight.reason);
    assert_eq!(straight.t, 8.0);
    let ticks: Vec<f64> = straight.rewinds.iter().map(|r| r.dt).collect();
    assert_eq!(ticks, [0.4, 0.2], "two halvings, the third not needed");
    for r in &straight.rewinds {
        let at = r.failed_at.unwrap();
        let k = r.to / 0.8;
        assert!(
            (k - k.round()).abs() < 1e-9,
            "back to an observation: {r:?}"
        );
        assert!(r.to < at && at <= r.to + 0.8 + 1e-9, "the last one: {r:?}");
    }
    let state = |dir: &Path| std::fs::read(dir.join("final.state.json")).unwrap();
    let final_state: serde_json::Value = serde_json::from_slice(&state(&out)).unwrap();
    assert_eq!(final_state["params"]["dt"], 0.2, "the tick stays halved");
    let series = |dir: &Path| std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let times: Vec<f64> = series(&out)
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let expected: Vec<f64> = (0..=10).map(|k| k as f64 * 0.8).collect();
    assert_eq!(
        times.len(),
        expected.len(),
        "one row per observation: {times:?}"
    );
    for (t, e) in times.iter().zip(&expected) {
        assert!((t - e).abs() < 1e-9, "{times:?}");
    }

    let without_wall = |mut s: epimorph_sweep::runner::Status| {
        s.wall_s = 0.0;
        s
    };
    for k in 1..10 {
        let stop_at = k as f64 * 0.8;
        let resumed = dir.join(format!("stopped-at-{k}"));
        let status = run_to_end(&run, &resumed, Some(stop_at));
        assert_eq!(
            without_wall(status),
            without_wall(straight.clone()),
            "{stop_at}"
        );
        assert_eq!(state(&resumed), state(&out), "{stop_at}");
        assert_eq!(series(&resumed), series(&out), "{stop_at}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `sweep slurm` writes scripts that run the folder's plan copy (an edit of
/// the plan after submission changes nothing) with the shard passed
/// explicitly, so that any task run alone runs its own shard; a shard with no
/// runs says so and exits 0; the options reach `#SBATCH` lines, and a bad one
/// is refused with nothing written. The tasks run here by hand, as Slurm
/// would run them (the real Slurm test: tests/slurm/local-array.sh).
#[test]
fn slurm_scripts_run_their_shards_alone_and_empty_shards_exit_0() {
    let dir = scratch("slurm-scripts");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    let slurm = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "slurm".as_ref(),
            plan.as_os_str(),
            "--tasks".as_ref(),
            "9".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        sweep(&args)
    };
    let o = slurm(&["--sbatch", "qos=long"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("qos=long"));
    assert!(!out.exists(), "nothing written for a bad option");
    let o = slurm(&["--mem", "2G", "--account", "lab", "--sbatch=--qos=long"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let array = std::fs::read_to_string(out.join("slurm/array.sbatch")).unwrap();
    for line in [
        "#SBATCH --mem=2G",
        "#SBATCH --account=lab",
        "#SBATCH --qos=long",
        "#SBATCH --array=0-8",
        "/task-%A_%a.log",
        "--shard \"$SLURM_ARRAY_TASK_ID/9\"",
        "/out/plan.toml'",
    ] {
        assert!(array.contains(line), "{line} not in:\n{array}");
    }
    // The plan is edited after submission: the tasks run the stored copy.
    write_plan(&dir, &TINY.replace("sigma = [0.0, 0.3]", "sigma = [0.1]"));
    let mut empty = 0;
    for task in (0..9).rev() {
        let o = Command::new("bash")
            .arg(out.join("slurm/array.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "1")
            .output()
            .unwrap();
        let log = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "task {task}: {log}");
        empty +=
            usize::from(log.contains(&format!("shard {task}/9 has none of the plan's 4 runs")));
    }
    assert!(empty >= 5, "{empty} empty shards of 9 for 4 runs");
    let o = Command::new("bash")
        .arg(out.join("slurm/merge.sbatch"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let alone = dir.join("alone");
    sweep_with(&write_plan(&dir, TINY), &alone, "--threads", "2");
    assert_eq!(summary(&out), summary(&alone));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `rescue_basal_penalty`: once the halvings are spent, a failing run goes
/// back to its last observation once more with the paper's basal-area
/// penalty switched on (listed among its rewinds, its id unchanged). The
/// penalty cures spikes, not a step far beyond stability, so here the failure
/// then stands; interrupted at the observation it goes back to and resumed,
/// the run ends bit for bit as the uninterrupted one.
#[test]
fn a_run_the_halvings_do_not_cure_goes_on_once_with_the_basal_penalty() {
    let dir = scratch("rescue");
    let plain = only_run(UNSTABLE);
    let run = only_run(&UNSTABLE.replace(
        "cadence",
        "tick_halvings = 1\nrescue_basal_penalty = true\ncadence",
    ));
    assert_eq!(run.id, plain.id, "the key is not part of the id");
    let straight = run_to_end(&run, &dir.join("straight"), None);
    assert!(!straight.is_done());
    let kinds: Vec<(f64, bool)> = straight
        .rewinds
        .iter()
        .map(|r| (r.dt, r.basal_penalty))
        .collect();
    assert_eq!(kinds, [(0.4, false), (0.4, true)], "{:?}", straight.rewinds);
    let series = |d: &Path| std::fs::read_to_string(d.join("timeseries.csv")).unwrap();
    let without_wall = |mut s: epimorph_sweep::runner::Status| {
        s.wall_s = 0.0;
        s
    };
    let resumed = dir.join("resumed");
    let status = run_to_end(&run, &resumed, Some(straight.rewinds[1].to));
    assert_eq!(without_wall(status), without_wall(straight.clone()));
    assert_eq!(series(&resumed), series(&dir.join("straight")));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A status or table of the results folder that does not read is bad input:
/// exit 2, the file named, and for a status how to run its run again.
#[test]
fn a_corrupt_status_or_table_is_bad_input_and_says_what_to_do() {
    let dir = scratch("corrupt");
    let plan = write_plan(&dir, TINY);
    let out = dir.join("out");
    sweep_with(&plan, &out, "--threads", "2");
    let folder = epimorph_classify::store::Folder::new(&out);
    let run = &expand(&Plan::load(&plan).unwrap()).unwrap()[0];
    let status = folder.run(&run.id).status();
    let good = std::fs::read(&status).unwrap();
    std::fs::write(&status, &good[..good.len() / 2]).unwrap();
    for args in [
        vec![plan.as_os_str(), "--out".as_ref(), out.as_os_str()],
        vec!["merge".as_ref(), out.as_os_str()],
    ] {
        let o = sweep(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(&format!("{}/status.json", run.id)), "{err}");
        assert!(err.contains("remove it to run the run again"), "{err}");
        assert_eq!(err.matches("error:").count(), 1, "printed once: {err}");
    }
    std::fs::write(&status, &good).unwrap();
    std::fs::write(folder.summary(), "run_id,status\nx,maybe\n").unwrap();
    let o = sweep(&["merge".as_ref(), out.as_os_str()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("summary.csv") && err.contains("row 2"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
