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

/// `ours` is a label that every done run of the row's grid point carries, or
/// `label (k of n)`: k of its n done runs carry it; the replicas column ends
/// with n, the number of done runs; `agrees` says whether `ours` is the
/// paper's label (`yes`), is it in only some runs (`split`) or is not (`no`),
/// followed by the label of rules v4 where v5 changed it.
#[test]
fn the_morphology_table_matches_the_committed_summaries() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let rows = table(&text, "| claim | strain |");
    assert!(rows.len() >= 9);
    for row in rows {
        let [_, strain, sigma, db, paper, ours, patch, results, agrees] = &row[..] else {
            panic!("row {row:?} does not have 9 columns");
        };
        let summary = read_table(&repo().join(results).join("summary.csv"), &["label"]).unwrap();
        let labels: Vec<&str> = summary
            .iter()
            .filter(|r| {
                r["strain_mode"] == *strain
                    && same_number(&r["sigma"], sigma)
                    && same_number(&r["beta_minus_alpha"], db)
                    && r["status"] == "done"
            })
            .map(|r| r["label"].as_str())
            .collect();
        let what = format!("{results}: {strain} σ = {sigma} β−α = {db}");
        assert!(!labels.is_empty(), "{what}: no done run");
        let (label, k) = match ours.split_once(" (") {
            Some((label, count)) => {
                let (k, n) = count
                    .trim_end_matches(')')
                    .split_once(" of ")
                    .unwrap_or_else(|| panic!("{what}: `{ours}` is not `label (k of n)`"));
                assert_eq!(n.parse::<usize>().unwrap(), labels.len(), "{what}: runs");
                (label, k.parse::<usize>().unwrap())
            }
            None => (ours.as_str(), labels.len()),
        };
        let paper_label = paper.replace("previllous bumps", "previlli");
        let verdict = match (label == paper_label, k == labels.len()) {
            (true, true) => "yes",
            (true, false) => "split",
            (false, _) => "no",
        };
        assert_eq!(
            agrees.split(" (v4: ").next(),
            Some(verdict),
            "{what}: paper {paper}, ours {ours}"
        );
        let carrying = labels.iter().filter(|l| **l == label).count();
        assert_eq!(
            carrying, k,
            "{what}: runs labelled {label} among {labels:?}"
        );
        let replicas = patch.rsplit(", ").next().unwrap();
        assert_eq!(
            replicas.parse::<usize>().ok(),
            Some(labels.len()),
            "{what}: `{patch}`"
        );
    }
}

fn numbers(cell: &str) -> Vec<&str> {
    cell.split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .collect()
}

/// Checks a σ* row (`ours` as `σ* [low, high]`, `bracket` as `solid, fluid`)
/// against `results/sigma_star.csv`.
fn check_sigma_star_row(apb: &str, ours: &str, bracket: &str, results: &str) {
    let stars = read_table(
        &repo().join(results).join("sigma_star.csv"),
        &["sigma_star", "last_solid", "first_fluid"],
    )
    .unwrap();
    let r = stars
        .iter()
        .find(|r| same_number(&r["alpha_plus_beta"], apb))
        .unwrap_or_else(|| panic!("{results}: no α+β = {apb}"));
    for (shown, column) in numbers(ours)
        .iter()
        .zip(["sigma_star", "ci_low", "ci_high"])
    {
        let value: f64 = r[column].parse().unwrap();
        assert_eq!(
            format!("{value:.3}"),
            *shown,
            "{results}: α+β = {apb}, {column}"
        );
    }
    for (shown, column) in numbers(bracket).iter().zip(["last_solid", "first_fluid"]) {
        assert!(
            same_number(&r[column], shown),
            "{results}: α+β = {apb}, {column}"
        );
    }
}

#[test]
fn the_sigma_star_tables_match_the_committed_analysis() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let rows = table(&text, "| α+β | paper σ* |");
    assert_eq!(rows.len(), 5);
    for row in &rows {
        let [apb, _, ours, bracket, _, results] = &row[..] else {
            panic!("row {row:?} does not have 6 columns");
        };
        check_sigma_star_row(apb, ours, bracket, results);
    }
    // The finite-size check: the same α+β on two patch sizes.
    for row in table(&text, "| patch | α+β |") {
        let [_, apb, ours, bracket, _, results] = &row[..] else {
            panic!("row {row:?} does not have 6 columns");
        };
        check_sigma_star_row(apb, ours, bracket, results);
    }
    // The law σ* = A (α+β)^b against fit.json.
    let fits = table(&text, "| law | paper |");
    assert_eq!(fits.len(), 3);
    for row in fits {
        let [quantity, _, ours, _, results] = &row[..] else {
            panic!("row {row:?} does not have 5 columns");
        };
        let fit: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(repo().join(results).join("fit.json")).unwrap(),
        )
        .unwrap();
        let law = &fit["law"];
        let (value, ci) = match quantity.as_str() {
            "A" => ("prefactor", "prefactor_ci"),
            "b" => ("exponent", "exponent_ci"),
            "σ*(2)" => ("sigma_star_at_2", "sigma_star_at_2_ci"),
            other => panic!("unknown law row {other}"),
        };
        let expected = [
            law[value].as_f64().unwrap(),
            law[ci][0].as_f64().unwrap(),
            law[ci][1].as_f64().unwrap(),
        ];
        for (shown, v) in numbers(ours).iter().zip(expected) {
            assert_eq!(format!("{v:.3}"), *shown, "{results}: {quantity}");
        }
    }
}

/// Every number of the figure tables: the `ours` cell's numbers, in order,
/// are the named columns (`a, b`) of the row of `file` whose `key = value`
/// pairs (`k1 = v1; k2 = v2`) match, printed at the cell's precision.
#[test]
fn the_figure_tables_match_the_committed_analyses() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let rows = table(&text, "| figure claim | paper |");
    assert!(!rows.is_empty(), "no figure rows");
    for row in rows {
        let [claim, _, ours, file, key, columns] = &row[..] else {
            panic!("row {row:?} does not have 6 columns");
        };
        let columns: Vec<&str> = columns.split(',').map(str::trim).collect();
        let data = read_table(&repo().join(file), &columns).unwrap();
        let keys: Vec<(&str, &str)> = key
            .split(';')
            .map(|kv| {
                let (k, v) = kv.split_once('=').expect("key = value");
                (k.trim(), v.trim())
            })
            .collect();
        let r = data
            .iter()
            .find(|r| {
                keys.iter()
                    .all(|(k, v)| same_number(&r[*k], v) || r[*k] == *v)
            })
            .unwrap_or_else(|| panic!("{file}: no row {key} ({claim})"));
        let shown: Vec<&str> = numbers(ours)
            .into_iter()
            .filter(|s| s.parse::<f64>().is_ok())
            .collect();
        assert!(
            shown.len() >= columns.len(),
            "{claim}: `{ours}` shows fewer numbers than {columns:?}"
        );
        for (s, c) in shown.iter().zip(&columns) {
            let decimals = s.split_once('.').map_or(0, |(_, d)| d.len());
            let value: f64 = r[*c].parse().unwrap();
            assert_eq!(
                format!("{value:.decimals$}"),
                *s,
                "{file}: {c} of {key} ({claim})"
            );
        }
    }
}

/// Every results file or folder that `REPRODUCTION.md` names (pictures
/// included) is in the repository; names with a placeholder (`<run>`, `*`)
/// are left out.
#[test]
fn every_results_path_the_table_names_exists() {
    let text = std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap();
    let allowed = |c: char| c.is_ascii_alphanumeric() || "_./-".contains(c);
    let mut checked = 0;
    for (at, _) in text.match_indices("results/") {
        let rest = &text[at..];
        let end = rest.find(|c: char| !allowed(c)).unwrap_or(rest.len());
        if rest[end..].starts_with(['<', '*', '{']) {
            continue;
        }
        let path = rest[..end].trim_end_matches('.');
        assert!(
            repo().join(path).exists(),
            "REPRODUCTION.md names `{path}`, which is not in the repository"
        );
        checked += 1;
    }
    assert!(checked > 50, "only {checked} results paths found");
}

/// The correlation between label and phase that README and REPRODUCTION.md
/// state for `fig5a`, two columns measured apart: of 60 villi 59 fluid, all 75
/// folded runs solid, the 33 previlli 21 fluid and 12 solid (10 at σ = 0.175,
/// just above σ*, 2 below it where isotropic replicas split).
#[test]
fn the_fig5a_villi_are_fluid_and_its_folds_solid() {
    let summary = read_table(
        &repo().join("results/fig5a/summary.csv"),
        &["label", "phase", "sigma"],
    )
    .unwrap();
    let count = |labels: &[&str], phase: &str| {
        summary
            .iter()
            .filter(|r| r["status"] == "done" && labels.contains(&r["label"].as_str()))
            .filter(|r| r["phase"] == phase)
            .count()
    };
    assert_eq!(
        (count(&["villi"], "fluid"), count(&["villi"], "solid")),
        (59, 1)
    );
    let folds = ["longitudinal", "herringbone", "labyrinth"];
    assert_eq!((count(&folds, "solid"), count(&folds, "fluid")), (75, 0));
    assert_eq!(
        (count(&["previlli"], "fluid"), count(&["previlli"], "solid")),
        (21, 12)
    );
    let solid_previlli_at = |sigma: &str| {
        summary
            .iter()
            .filter(|r| r["label"] == "previlli" && r["phase"] == "solid")
            .filter(|r| r["sigma"] == sigma)
            .count()
    };
    assert_eq!(solid_previlli_at("0.175"), 10);
}
