//! The sweep's time-left estimate against a recorded schedule: the log of a
//! real quickstart (`sweep sweeps/quickstart.toml --log-every 1`, two
//! threads, this project's 2-core machine, 2026-12-22), replayed into the
//! estimator with the runs' expected costs as the sweep had them (a fresh
//! folder: the a-priori lower bounds, the same for all four runs though the
//! fluid ones cost half as much again).

use std::path::Path;

use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;
use epimorph_sweep::progress::{Expected, Progress};
use epimorph_sweep::schedule::lower_bound_s;

/// One line of the log: wall time, run id, and what happened.
#[derive(Debug)]
enum Line {
    Started(f64, String),
    Observed(f64, String, f64),
    Done(f64, String),
    /// The sweep's own line: its time-left estimate as printed.
    Standing(f64, f64),
}

fn seconds(text: &str) -> f64 {
    // "42 s", "3 min 20 s", "2 h 05 min".
    let words: Vec<&str> = text.split_whitespace().collect();
    words
        .chunks(2)
        .map(|w| {
            let n: f64 = w[0].parse().unwrap();
            n * match w[1] {
                "s" => 1.0,
                "min" => 60.0,
                _ => 3600.0,
            }
        })
        .sum()
}

fn parse(log: &str) -> Vec<Line> {
    let mut lines = Vec::new();
    for line in log.lines() {
        let Some(rest) = line.strip_prefix('[') else {
            continue;
        };
        let (wall, rest) = rest.split_once(" s] ").unwrap();
        let wall: f64 = wall.trim().parse().unwrap();
        if let Some(p) = rest.strip_prefix("progress: ") {
            let eta = p.split("eta ").nth(1).unwrap().split(';').next().unwrap();
            lines.push(Line::Standing(wall, seconds(eta)));
            continue;
        }
        let Some(rest) = rest.strip_prefix("run ") else {
            continue;
        };
        let id = rest[..16].to_string();
        if rest.contains(": started") {
            lines.push(Line::Started(wall, id));
        } else if rest.ends_with(": done") {
            lines.push(Line::Done(wall, id));
        } else if let Some(t) = rest.strip_prefix(&format!("{id}: t = ")) {
            let t: f64 = t.split(" / ").next().unwrap().parse().unwrap();
            lines.push(Line::Observed(wall, id, t));
        }
    }
    lines
}

#[test]
fn halfway_through_the_quickstart_the_time_left_is_within_30_percent() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let plan = Plan::load(&root.join("sweeps/quickstart.toml")).unwrap();
    let runs = expand(&plan).unwrap();
    let log = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/quickstart-progress.log"),
    )
    .unwrap();
    let lines = parse(&log);
    let index = |id: &str| runs.iter().position(|r| r.id == id).unwrap();
    let order: Vec<usize> = lines
        .iter()
        .filter_map(|l| match l {
            Line::Started(_, id) => Some(index(id)),
            _ => None,
        })
        .collect();
    assert_eq!(order.len(), runs.len(), "every run of the plan starts once");
    let expected: Vec<Expected> = runs
        .iter()
        .map(|r| Expected {
            from: r.params.t_start,
            t_end: r.t_end,
            expected_s: lower_bound_s(r, r.params.t_start),
        })
        .collect();
    let end = lines
        .iter()
        .filter_map(|l| match l {
            Line::Done(w, _) => Some(*w),
            _ => None,
        })
        .fold(0.0, f64::max);
    let replay = |until: f64| {
        let mut p = Progress::new(&expected, &order, 2);
        for l in &lines {
            match l {
                Line::Started(w, id) if *w <= until => p.start(index(id), *w),
                Line::Observed(w, id, t) if *w <= until => p.observe(index(id), *t, *w),
                Line::Done(w, id) if *w <= until => p.end(index(id), *w),
                _ => {}
            }
        }
        p
    };
    let mut report = String::new();
    for fraction in [0.25, 0.5, 0.75] {
        let now = fraction * end;
        let p = replay(now);
        let left = end - now;
        let eta = p.eta(now);
        let error = (eta - left) / left;
        report.push_str(&format!(
            "at {now:.1} s of {end:.1}: eta {eta:.1} s, real {left:.1} s ({:+.0} %); work {:.0} %\n",
            100.0 * error,
            100.0 * p.done_s() / p.total_s()
        ));
        if fraction == 0.5 {
            assert!(error.abs() <= 0.3, "{report}");
            // The estimate the sweep printed nearest halfway, likewise.
            let (w, printed) = lines
                .iter()
                .filter_map(|l| match l {
                    Line::Standing(w, eta) => Some((*w, *eta)),
                    _ => None,
                })
                .min_by(|a, b| (a.0 - now).abs().total_cmp(&(b.0 - now).abs()))
                .unwrap();
            let printed_error = (printed - (end - w)) / (end - w);
            assert!(
                printed_error.abs() <= 0.3,
                "printed at {w} s: eta {printed} s against {:.1} s",
                end - w
            );
        }
    }
    // What a bar counting runs says halfway: elapsed × runs left / runs done.
    let now = 0.5 * end;
    let done = lines
        .iter()
        .filter(|l| matches!(l, Line::Done(w, _) if *w <= now))
        .count();
    let by_runs = now * (runs.len() - done) as f64 / done.max(1) as f64;
    report.push_str(&format!(
        "counting runs at {now:.1} s: {done} of {} done, eta {by_runs:.1} s\n",
        runs.len()
    ));
    eprintln!("{report}");
}
