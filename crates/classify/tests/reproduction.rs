//! `REPRODUCTION.md` against the committed results: every label and σ* in its
//! tables must be what the named results folder holds.

use std::path::{Path, PathBuf};

use epimorph_classify::diagram::read_table;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The body rows of the markdown table whose header starts with `header`.
fn table(text: &str, header: &str) -> Vec<Vec<String>> {
    let mut lines = text.lines().skip_while(|l| !l.starts_with(header));
    assert!(lines.next().is_some(), "no table `{header}`");
    lines
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|c| c.trim().to_string())
                .collect()
        })
        .collect()
}

fn same_number(a: &str, b: &str) -> bool {
    matches!((a.parse::<f64>(), b.parse::<f64>()), (Ok(x), Ok(y)) if x == y)
}

#[test]
fn the_morphology_table_matches_the_committed_summaries() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let rows = table(&text, "| claim | strain |");
    assert!(rows.len() >= 9);
    for row in rows {
        let [_, strain, sigma, db, _, ours, _, results] = &row[..] else {
            panic!("row {row:?} does not have 8 columns");
        };
        let summary = read_table(&repo().join(results).join("summary.csv"), &["label"]).unwrap();
        let run = summary
            .iter()
            .find(|r| {
                r["strain_mode"] == *strain
                    && same_number(&r["sigma"], sigma)
                    && same_number(&r["beta_minus_alpha"], db)
            })
            .unwrap_or_else(|| panic!("{results}: no run {strain} σ = {sigma} β−α = {db}"));
        assert_eq!(
            &run["label"], ours,
            "{results}: {strain} σ = {sigma} β−α = {db}"
        );
    }
}

#[test]
fn the_sigma_star_table_matches_the_committed_analysis() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let rows = table(&text, "| α+β | paper σ* |");
    assert_eq!(rows.len(), 5);
    for row in rows {
        let (apb, ours, results) = (&row[0], &row[2], &row[4]);
        let numbers: Vec<&str> = ours
            .split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        let stars = read_table(
            &repo().join(results).join("sigma_star.csv"),
            &["sigma_star"],
        )
        .unwrap();
        let r = stars
            .iter()
            .find(|r| same_number(&r["alpha_plus_beta"], apb))
            .unwrap_or_else(|| panic!("{results}: no α+β = {apb}"));
        for (shown, column) in numbers.iter().zip(["sigma_star", "ci_low", "ci_high"]) {
            let value: f64 = r[column].parse().unwrap();
            assert_eq!(
                format!("{value:.3}"),
                *shown,
                "{results}: α+β = {apb}, {column}"
            );
        }
    }
}
