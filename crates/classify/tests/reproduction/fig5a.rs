//! Every point of the committed Fig. 5a, a row: the paper's label read off
//! §4's description of the diagram (the reading below, stated once in
//! REPRODUCTION.md), ours from the runs, and the verdict.

use std::collections::BTreeMap;

use epimorph_classify::diagram::Row;

/// The paper's label at a point, by §4's text on Fig. 5a: the fold domain
/// extends to σ ≲ σ* ≈ 0.17, "slightly higher at lower β−α" (so at
/// σ = 0.175 the folds hold for β−α ≤ 0.2); above it, villi from the
/// boundary β−α ≈ 1 just above σ*, ≈ 0.4 at σ = 0.2, ≈ 0.3 at σ = 0.25 (the
/// "relatively vertical" stretch) and ≈ 0.2 at σ = 0.3, previlli below it.
/// The folds are longitudinal under uniaxial strain and a labyrinth under
/// isotropic strain; villi and previlli do not depend on the strain.
pub fn paper_label(strain: &str, sigma: f64, beta_minus_alpha: f64) -> &'static str {
    let folds = sigma <= 0.15 + 1e-9 || (sigma <= 0.175 + 1e-9 && beta_minus_alpha <= 0.2 + 1e-9);
    if folds {
        return if strain == "isotropic" {
            "labyrinth"
        } else {
            "longitudinal"
        };
    }
    let boundary = [(0.175, 1.0), (0.2, 0.4), (0.25, 0.3), (0.3, 0.2)]
        .iter()
        .find(|(s, _)| (s - sigma).abs() < 1e-9)
        .map(|&(_, b)| b)
        .unwrap_or_else(|| panic!("σ = {sigma} is not a Fig. 5a column"));
    if beta_minus_alpha >= boundary - 1e-9 {
        "villi"
    } else {
        "previlli"
    }
}

/// One point's runs: (label, confidence, uncertain, phase) per replica.
pub type Runs = Vec<(String, f64, bool, String)>;

/// The points of a Fig. 5a summary, by (strain, σ, β−α) as written.
pub fn points(rows: &[Row]) -> BTreeMap<(String, String, String), Runs> {
    let mut out: BTreeMap<(String, String, String), Runs> = BTreeMap::new();
    for r in rows.iter().filter(|r| r["status"] == "done") {
        out.entry((
            r["strain_mode"].clone(),
            r["sigma"].clone(),
            r["beta_minus_alpha"].clone(),
        ))
        .or_default()
        .push((
            r["label"].clone(),
            r["confidence"].parse().unwrap(),
            r["uncertain"] == "true",
            r["phase"].clone(),
        ));
    }
    out
}

/// The generated block: the counts of the verdicts, then the table.
pub fn block(rows: &[Row], verdict: impl Fn(&str, &str, &[&str]) -> &'static str) -> String {
    let mut table = String::from(
        "| id | claim | strain | σ | β−α | paper | ours | confidence | phase | verdict |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    let mut counts: BTreeMap<&str, usize> = BTreeMap::new();
    let mut order: Vec<_> = points(rows).into_iter().collect();
    let num = |s: &str| s.parse::<f64>().unwrap();
    order.sort_by(|a, b| {
        (a.0.0.as_str(), num(&a.0.1), num(&a.0.2))
            .partial_cmp(&(b.0.0.as_str(), num(&b.0.1), num(&b.0.2)))
            .unwrap()
    });
    for ((strain, sigma, db), runs) in &order {
        let paper = paper_label(strain, num(sigma), num(db));
        let labels: Vec<&str> = runs.iter().map(|r| r.0.as_str()).collect();
        let v = verdict(paper, db, &labels);
        *counts.entry(v).or_default() += 1;
        // Ours: the paper's label where any run has it, else the first run's.
        let shown = labels
            .iter()
            .copied()
            .find(|l| verdict(paper, db, &[l]) == "agrees")
            .unwrap_or(labels[0]);
        let k = labels.iter().filter(|l| **l == shown).count();
        let ours = if k == labels.len() {
            shown.to_string()
        } else {
            format!("{shown} ({k} of {})", labels.len())
        };
        let confidence: Vec<String> = runs
            .iter()
            .map(|r| format!("{:.2}{}", r.1, if r.2 { "?" } else { "" }))
            .collect();
        let phases: Vec<&str> = runs.iter().map(|r| r.3.as_str()).collect();
        let phase = if phases.iter().all(|p| *p == phases[0]) {
            phases[0].to_string()
        } else {
            phases.join(", ")
        };
        let mode = if strain == "isotropic" { "i" } else { "u" };
        table.push_str(&format!(
            "| 5a-{mode}-{sigma}-{db} | Fig. 5a point | {strain} | {sigma} | {db} | {paper} (derived: §4 on Fig. 5a) | {ours} | {} | {phase} | {v} |\n",
            confidence.join(", ")
        ));
    }
    let n: usize = counts.values().sum();
    let count = |v: &str| counts.get(v).copied().unwrap_or(0);
    format!(
        "\nOf the {n} grid points, {} agree, {} split and {} differ. The runs by \
         the paper's domain, with the skewness of each label's runs (the rules \
         call villi from skewness {:.2}):\n{}\n{table}",
        count("agrees"),
        count("split"),
        count("differs"),
        epimorph_classify::labels::Thresholds::DEFAULT
            .villi_skewness
            .value,
        domains(rows)
    )
}

/// The runs by the paper's domain, per strain: how many, their labels, and
/// the skewness of each label's runs (the villi rule reads it).
pub fn domains(rows: &[Row]) -> String {
    let num = |s: &str| s.parse::<f64>().unwrap();
    let mut out = String::new();
    for (strain, name) in [("uniaxial-x", "Uniaxial"), ("isotropic", "Isotropic")] {
        out.push_str(&format!("- {name}:\n"));
        let folds = if strain == "isotropic" {
            "labyrinth"
        } else {
            "longitudinal"
        };
        for domain in [folds, "previlli", "villi"] {
            let of: Vec<&Row> = rows
                .iter()
                .filter(|r| r["status"] == "done" && r["strain_mode"] == strain)
                .filter(|r| {
                    paper_label(strain, num(&r["sigma"]), num(&r["beta_minus_alpha"])) == domain
                })
                .collect();
            let mut labels: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
            for r in &of {
                labels
                    .entry(r["label"].as_str())
                    .or_default()
                    .push(num(&r["skewness"]));
            }
            let mut by: Vec<(&str, Vec<f64>)> = labels.into_iter().collect();
            by.sort_by_key(|(l, v)| (std::cmp::Reverse(v.len()), *l));
            let parts: Vec<String> = by
                .iter()
                .map(|(l, v)| {
                    let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
                    let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                    if v.len() == 1 {
                        format!("1 {l} (skewness {lo:.2})")
                    } else {
                        format!("{} {l} (skewness {lo:.2} to {hi:.2})", v.len())
                    }
                })
                .collect();
            out.push_str(&format!(
                "  - where the paper has {domain}: {} runs, {}\n",
                of.len(),
                parts.join(", ")
            ));
        }
    }
    out
}
