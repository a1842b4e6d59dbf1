//! The paper's claims on label and phase, judged on `fig5a`: two columns
//! measured apart (the label from the shape, the phase from the late T1
//! rate), so that their correlation is a finding, not a definition.

use std::collections::BTreeMap;

use epimorph_classify::diagram::read_table;
use epimorph_classify::paper::SIGMA_STAR_AT_2 as SIGMA_STAR;
use epimorph_classify::phase::{FLUID_D_EFF, FLUID_T1_RATE, LATE_FRACTION};
use epimorph_classify::sigma_star::FIT_POINTS;

use crate::{generated, repo, reproduction};

pub const HEADER: &str = "| id | claim | paper says (where) | paper | ours | verdict |";
const BEGIN: &str = "<!-- label and phase: generated from results/fig5a by crates/classify/tests/reproduction.rs -->";
const END: &str = "<!-- end of label and phase -->";

type Row = BTreeMap<String, String>;

/// The fold labels, whose tissue the paper calls low-activity.
const FOLDS: [&str; 3] = ["longitudinal", "herringbone", "labyrinth"];

/// The done runs of `fig5a` whose label is one of `labels`.
fn runs<'a>(summary: &'a [Row], labels: &[&str]) -> Vec<&'a Row> {
    summary
        .iter()
        .filter(|r| r["status"] == "done" && labels.contains(&r["label"].as_str()))
        .collect()
}

fn in_phase<'a>(runs: &[&'a Row], phase: &str) -> Vec<&'a Row> {
    runs.iter()
        .copied()
        .filter(|r| r["phase"] == phase)
        .collect()
}

/// Where a label's runs should all be in one phase: `agrees` when they
/// are, `split` when some are, `differs` when none is.
fn all_in(k: usize, n: usize) -> &'static str {
    match k {
        _ if k == n => "agrees",
        0 => "differs",
        _ => "split",
    }
}

/// The runs not in `phase`, each with its point and late T1 rate.
fn exceptions(runs: &[&Row], phase: &str) -> String {
    let odd: Vec<String> = runs
        .iter()
        .filter(|r| r["phase"] != phase)
        .map(|r| {
            format!(
                "{} σ = {}, β−α = {}, late T1 rate {:.4} against the threshold {FLUID_T1_RATE}",
                r["strain_mode"],
                r["sigma"],
                r["beta_minus_alpha"],
                r["t1_rate_late"].parse::<f64>().unwrap()
            )
        })
        .collect();
    if odd.is_empty() {
        String::new()
    } else {
        format!("; not: {}", odd.join(", "))
    }
}

/// The runs not in `phase`, counted by σ.
fn by_point(runs: &[&Row], phase: &str) -> String {
    let mut counts: Vec<(String, usize)> = Vec::new();
    for r in runs.iter().filter(|r| r["phase"] != phase) {
        match counts.iter_mut().find(|(s, _)| *s == r["sigma"]) {
            Some((_, n)) => *n += 1,
            None => counts.push((r["sigma"].clone(), 1)),
        }
    }
    if counts.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = counts
        .iter()
        .map(|(s, n)| format!("{n} at σ = {s}"))
        .collect();
    format!("; not: {}", parts.join(", "))
}

fn block(summary: &[Row]) -> String {
    let folds = runs(summary, &FOLDS);
    let villi = runs(summary, &["villi"]);
    let previlli = runs(summary, &["previlli"]);
    let (folds_solid, villi_fluid) = (in_phase(&folds, "solid"), in_phase(&villi, "fluid"));
    let (previlli_fluid, previlli_solid) =
        (in_phase(&previlli, "fluid"), in_phase(&previlli, "solid"));
    let both = if previlli_fluid.is_empty() || previlli_solid.is_empty() {
        "differs"
    } else {
        "agrees"
    };
    let by_sigma = |below: bool| -> Vec<&Row> {
        summary
            .iter()
            .filter(|r| r["status"] == "done")
            .filter(|r| (r["sigma"].parse::<f64>().unwrap() < SIGMA_STAR) == below)
            .collect()
    };
    let (below, above) = (by_sigma(true), by_sigma(false));
    let (below_solid, above_fluid) = (in_phase(&below, "solid"), in_phase(&above, "fluid"));
    let sstar = "§2.3: \"At the tissue tension of α+β = 2 … the threshold is σ = σ* ≈ 0.165\"";
    let rows = [
        (
            "lp-below",
            "below the paper's σ*, the compressed tissue is solid",
            sstar,
            "solid",
            format!(
                "solid ({} of {}{})",
                below_solid.len(),
                below.len(),
                by_point(&below, "solid")
            ),
            all_in(below_solid.len(), below.len()),
        ),
        (
            "lp-above",
            "above it, fluid",
            sstar,
            "fluid",
            format!(
                "fluid ({} of {}{})",
                above_fluid.len(),
                above.len(),
                by_point(&above, "fluid")
            ),
            all_in(above_fluid.len(), above.len()),
        ),
        (
            "lp-folds",
            "the folds (longitudinal, herringbone, labyrinth) are solid",
            "§4: \"This allows us to group the two low-activity fold morphologies—longitudinal and labyrinthine—in a single domain\"",
            "solid",
            format!(
                "solid ({} of {}{})",
                folds_solid.len(),
                folds.len(),
                exceptions(&folds, "solid")
            ),
            all_in(folds_solid.len(), folds.len()),
        ),
        (
            "lp-villi",
            "villi only in fluid tissue",
            "§4: \"villi appear only in fluidized tissues at a large enough differential tension\"",
            "fluid",
            format!(
                "fluid ({} of {}{})",
                villi_fluid.len(),
                villi.len(),
                exceptions(&villi, "fluid")
            ),
            all_in(villi_fluid.len(), villi.len()),
        ),
        (
            "lp-previlli",
            "previlli in fluid tissue and, by differential tension, in solid tissue",
            "§4: \"previllous morphologies may arise in fludized epithelia by themselves or due to differential tension in solid-like tissues\"",
            "fluid and solid",
            format!(
                "fluid {}, solid {} (of {})",
                previlli_fluid.len(),
                previlli_solid.len(),
                previlli.len()
            ),
            both,
        ),
    ];
    let mut out = format!("\n{HEADER}\n|---|---|---|---|---|---|\n");
    for (id, claim, quote, paper, ours, verdict) in rows {
        out.push_str(&format!(
            "| {id} | {claim} | {quote} | {paper} | {ours} | {verdict} |\n"
        ));
    }
    out
}

/// The label-and-phase table is what `fig5a`'s summary gives, and the
/// counts that README and REPRODUCTION.md state in prose are its counts:
/// the folds all solid, the villi nearly all fluid, the solid previlli
/// mostly at σ = 0.175, just above σ*.
#[test]
fn the_fig5a_villi_are_fluid_and_its_folds_solid() {
    let summary = read_table(
        &repo().join("results/fig5a/summary.csv"),
        &["label", "phase", "sigma", "t1_rate_late"],
    )
    .unwrap();
    generated((BEGIN, END), &block(&summary), "label and phase");

    let count = |labels: &[&str], phase: &str| {
        let r = runs(&summary, labels);
        if phase.is_empty() {
            r.len()
        } else {
            in_phase(&r, phase).len()
        }
    };
    let [villi, villi_fluid] = [count(&["villi"], ""), count(&["villi"], "fluid")];
    let [folded, folded_solid] = [count(&FOLDS, ""), count(&FOLDS, "solid")];
    let [previlli, previlli_fluid, previlli_solid] =
        ["", "fluid", "solid"].map(|p| count(&["previlli"], p));
    let [precrypts, precrypts_fluid] = [count(&["precrypts"], ""), count(&["precrypts"], "fluid")];
    let solid_previlli_at_0175 = summary
        .iter()
        .filter(|r| r["label"] == "previlli" && r["phase"] == "solid" && r["sigma"] == "0.175")
        .count();
    assert_eq!(folded_solid, folded, "every folded run solid");
    assert!(
        villi_fluid * 20 >= villi * 19,
        "{villi_fluid} of {villi} villi fluid"
    );
    assert!(solid_previlli_at_0175 * 4 >= previlli_solid * 3);
    let prose = |file: &str| {
        let text = std::fs::read_to_string(repo().join(file)).unwrap();
        text.split_whitespace().collect::<Vec<_>>().join(" ")
    };
    let reproduction = prose("REPRODUCTION.md");
    for fragment in [
        format!("of the {villi} `fig5a` runs labelled villi, {villi_fluid} are fluid"),
        format!(
            "of the {folded} folded runs (longitudinal, herringbone, labyrinth), all {folded_solid} are solid"
        ),
        format!(
            "of the {previlli} previlli, {previlli_fluid} are fluid and {previlli_solid} solid ({solid_previlli_at_0175} at σ = 0.175"
        ),
        format!("the {precrypts} precrypts are fluid"),
    ] {
        assert!(
            reproduction.contains(&fragment),
            "REPRODUCTION.md lacks “{fragment}”"
        );
    }
    assert_eq!(precrypts, precrypts_fluid);
    let readme = prose("README.md");
    for fragment in [
        format!("{villi_fluid} of the {villi} villi are fluid"),
        format!("all {folded} folded runs are solid"),
        format!(
            "the previlli are {previlli_fluid} fluid and {previlli_solid} solid: {solid_previlli_at_0175} of the solid ones at σ = 0.175"
        ),
        format!("the {precrypts} precrypts"),
    ] {
        assert!(readme.contains(&fragment), "README.md lacks “{fragment}”");
    }
}

#[test]
fn a_phase_verdict_needs_every_run() {
    assert_eq!(all_in(76, 76), "agrees");
    assert_eq!(all_in(59, 60), "split");
    assert_eq!(all_in(0, 3), "differs");
}

/// The thresholds the prose states are the classifier's: the phase from the
/// T1 rate over the run's last quarter, and σ* from D_eff and the line
/// through the first fluid σ values.
#[test]
fn the_thresholds_in_the_prose_are_the_rules() {
    let text = reproduction()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let quarter = match LATE_FRACTION {
        0.25 => "quarter",
        other => panic!("the late fraction {other} has no word here"),
    };
    let four = ["", "one", "two", "three", "four", "five", "six"][FIT_POINTS];
    for fragment in [
        format!(
            "T1 rate over the last {quarter} of each run, fluid above {FLUID_T1_RATE} per cell per unit time"
        ),
        format!("a run is fluid when D_eff > {FLUID_D_EFF:e}"),
        format!("the mean D_eff of the first {four} fluid σ values"),
    ] {
        assert!(
            text.contains(&fragment),
            "REPRODUCTION.md lacks “{fragment}”"
        );
    }
}
