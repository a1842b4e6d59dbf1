//! The labeller judged on states it was not tuned on, and shown to read the
//! state's shape alone.
//!
//! `tests/data/eye_labels.csv` holds 190 committed states labelled by eye from
//! their height maps (untitled, shuffled tiles: `tests/eye_sheets.py`) before
//! rules v5 were run on any of them: a calibration set (92: `fig5a` replica 1
//! and the 24 × 24 scenes), on which the thresholds were set, and a
//! validation set (98: `fig5a` replica 0 and the 64 × 64 runs) that they
//! never saw. The labels are recomputed here from the features in the
//! committed `summary.csv` files.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use epimorph_classify::features::Features;
use epimorph_classify::labels::{Label, Morphology, label};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

type Row = BTreeMap<String, String>;

fn read(path: &Path) -> Vec<Row> {
    let mut reader = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let header = reader.headers().unwrap().clone();
    reader
        .records()
        .map(|r| {
            let r = r.unwrap();
            header
                .iter()
                .zip(r.iter())
                .map(|(h, v)| (h.into(), v.into()))
                .collect()
        })
        .collect()
}

fn features(row: &Row) -> Features {
    Features::from_columns(|c| row.get(c).map(String::as_str))
        .unwrap_or_else(|c| panic!("run {}: column {c}", row["run_id"]))
}

/// Every eye-labelled state: (set, eye label, rules' label).
fn judged() -> Vec<(String, Morphology, Label)> {
    let eye = read(&repo().join("crates/classify/tests/data/eye_labels.csv"));
    let mut summaries: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    eye.iter()
        .map(|e| {
            let rows = summaries.entry(e["sweep"].clone()).or_insert_with(|| {
                read(&repo().join("results").join(&e["sweep"]).join("summary.csv"))
            });
            let row = rows
                .iter()
                .find(|r| r["run_id"] == e["run_id"])
                .unwrap_or_else(|| {
                    panic!("{}: run {} not in its summary", e["sweep"], e["run_id"])
                });
            let truth: Morphology = e["eye_label"].parse().unwrap();
            (e["set"].clone(), truth, label(&features(row)))
        })
        .collect()
}

/// The confusion matrix of one set, rows the eye's label, columns the rules',
/// as the README's table; and the number right.
fn confusion(judged: &[(String, Morphology, Label)], set: &str) -> (String, usize, usize) {
    let shown = [
        Morphology::Longitudinal,
        Morphology::Herringbone,
        Morphology::Labyrinth,
        Morphology::Previlli,
        Morphology::Villi,
    ];
    let mut table = String::from("| eye \\ rules |");
    for m in shown {
        table.push_str(&format!(" {m} |"));
    }
    table.push_str(" recall |\n|---|");
    table.push_str(&"---:|".repeat(shown.len() + 1));
    table.push('\n');
    let of_set: Vec<_> = judged.iter().filter(|j| j.0 == set).collect();
    for truth in shown {
        let row: Vec<usize> = shown
            .iter()
            .map(|m| {
                of_set
                    .iter()
                    .filter(|j| j.1 == truth && j.2.morphology == *m)
                    .count()
            })
            .collect();
        let total = of_set.iter().filter(|j| j.1 == truth).count();
        let right = of_set
            .iter()
            .filter(|j| j.1 == truth && j.2.morphology == truth)
            .count();
        table.push_str(&format!("| {truth} |"));
        for n in row {
            table.push_str(&format!(" {n} |"));
        }
        table.push_str(&format!(" {right}/{total} |\n"));
    }
    let right = of_set.iter().filter(|j| j.1 == j.2.morphology).count();
    (table, right, of_set.len())
}

/// The accuracy the README reports: 85 of 98 validation states, 89 of 92
/// calibration states; a change of the rules that does worse fails here.
#[test]
fn the_labels_agree_with_the_eye_on_states_the_thresholds_never_saw() {
    let judged = judged();
    let (table, right, n) = confusion(&judged, "validation");
    println!("validation: {right}/{n}\n{table}");
    assert_eq!(n, 98);
    assert!(right >= 85, "validation accuracy {right}/{n}\n{table}");
    let (table, right, n) = confusion(&judged, "calibration");
    println!("calibration: {right}/{n}\n{table}");
    assert_eq!(n, 92);
    assert!(right >= 89, "calibration accuracy {right}/{n}\n{table}");
    // The states the rules get wrong are those the shape leaves in doubt.
    let wrong: Vec<f64> = judged
        .iter()
        .filter(|j| j.0 == "validation" && j.1 != j.2.morphology)
        .map(|j| j.2.confidence)
        .collect();
    let right: Vec<f64> = judged
        .iter()
        .filter(|j| j.0 == "validation" && j.1 == j.2.morphology)
        .map(|j| j.2.confidence)
        .collect();
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    println!(
        "mean confidence: right {:.3}, wrong {:.3}",
        mean(&right),
        mean(&wrong)
    );
    assert!(mean(&wrong) < mean(&right) - 0.1, "{wrong:?}");
}

/// A summary row's label from its features, after any of its dynamic columns
/// is rewritten: the T1 counts and rates, D_eff and MSD, σ, the strain, time
/// and steps, the phase. Rules v4 fail this (they read `t1_rate`).
#[test]
fn a_label_does_not_change_when_only_the_dynamics_do() {
    let dynamic = [
        "t1_rate",
        "t1_rate_late",
        "t1_merged",
        "t1_refused",
        "t1_reversed",
        "d_eff",
        "msd",
        "sigma",
        "eps_x",
        "eps_y",
        "duration",
        "t_end",
        "t",
        "steps",
        "wall_s",
        "phase",
        "phase_confidence",
        "phase_measure",
    ];
    let mut checked = 0;
    for sweep in [
        "fig5a",
        "fig2a",
        "fig4bc",
        "calibration",
        "fig2c",
        "sigma_star_8",
    ] {
        for row in read(&repo().join("results").join(sweep).join("summary.csv")) {
            if row["label"].is_empty() {
                continue;
            }
            let before = label(&features(&row));
            for values in [
                ["0", "solid"],
                ["1", "fluid"],
                ["1e-6", "solid"],
                ["1000", "fluid"],
            ] {
                let mut changed = row.clone();
                for column in dynamic {
                    let v = if column == "phase" {
                        values[1]
                    } else {
                        values[0]
                    };
                    changed.insert(column.into(), v.into());
                }
                let after = label(&features(&changed));
                assert_eq!(before, after, "{sweep} run {}", row["run_id"]);
            }
            checked += 1;
        }
    }
    assert!(checked > 390, "{checked}");
}
