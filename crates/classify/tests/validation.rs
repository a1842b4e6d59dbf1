//! The labeller judged on states it was not tuned on, and shown to read the
//! state's shape alone.
//!
//! `tests/data/eye_labels.csv` holds committed states labelled by eye from
//! their height maps (untitled, shuffled tiles: `tests/eye_sheets.py`) before
//! the rules that judge them were run on any of them: a calibration set
//! (`fig5a` replica 1 and the 24 × 24 scenes), on which the thresholds were
//! set; a validation set (`fig5a` replica 0 and the 64 × 64 runs) that they
//! never saw; and a held-out set of parameters no other plan uses, labelled
//! with crypts and precrypts offered. The labels are recomputed here from the
//! features in the committed `summary.csv` files, and docs/classification.md
//! holds what this file computes. A state may be labelled twice, from its
//! apical height map alone and from both surfaces and sections (`material`):
//! the richer material's label is the one judged, and the report lists where
//! the two disagree; a second blind eye (`eye_labels_second.csv`) labels the
//! held-out sheets again, and the report counts where the eyes agree.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use epimorph_classify::features::{Features, Surfaces};
use epimorph_classify::labels::{Label, Morphology, SURE_CONFIDENCE, Thresholds, label};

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

/// A row's surfaces: its features, and its basal ones where it has them.
fn features(row: &Row) -> Surfaces {
    let cell = |c: &str| row.get(c).map(String::as_str).filter(|v| !v.is_empty());
    let fail = |c| panic!("run {}: column {c}", row["run_id"]);
    let apical = Features::from_columns(cell).unwrap_or_else(fail);
    let basal = Features::basal_from_columns(cell).map(|b| b.unwrap_or_else(fail));
    Surfaces::of_record(apical, basal)
}

/// A yes-or-no column of an eye label: `yes` or `no`, nothing else.
fn flag(e: &Row, column: &str, yes: &str, no: &str) -> bool {
    match e[column].as_str() {
        v if v == yes => true,
        v if v == no => false,
        v => panic!("run {}: {column} = {v:?}", e["run_id"]),
    }
}

/// An eye-labelled state and the rules' label of it.
struct Judged {
    set: String,
    eye: Morphology,
    sure: bool,
    /// Whether the eye was offered crypts and precrypts: the sets labelled
    /// before those labels existed name a bump field by its shape alone.
    crypts_offered: bool,
    rules: Label,
    /// The eye's label from the apical map alone, where the judged label is
    /// from both surfaces and sections.
    apical_eye: Option<Morphology>,
    /// A second blind eye's label from the same sheets, crypts and
    /// precrypts offered, and whether it was sure (`eye_labels_second.csv`).
    second: Option<(Morphology, bool)>,
    surfaces: Surfaces,
    n_cells: usize,
    /// The plan the run belongs to.
    sweep: String,
    /// The run, as a reader finds it: sweep, patch, strain, σ, β−α.
    what: String,
}

impl Judged {
    /// The rules' label as the eye was asked: where crypts were not offered,
    /// precrypts count as previlli and crypts as villi.
    fn scored(&self) -> Morphology {
        match (self.crypts_offered, self.rules.morphology) {
            (false, Morphology::Precrypts) => Morphology::Previlli,
            (false, Morphology::Crypts) => Morphology::Villi,
            (_, m) => m,
        }
    }

    fn right(&self) -> bool {
        self.scored() == self.eye
    }
}

/// Every eye-labelled state, in the order of `eye_labels.csv`: a state
/// labelled from the apical map and again from both surfaces at the place
/// of its first label, with the second; one labelled from both surfaces
/// only at its own place. Each state has at most one label per material,
/// and every second eye's label is of a state labelled from both surfaces.
fn judged() -> Vec<Judged> {
    let rows = read(&repo().join("crates/classify/tests/data/eye_labels.csv"));
    let key = |e: &Row| (e["set"].clone(), e["sweep"].clone(), e["run_id"].clone());
    let (mut apical, mut richer) = (BTreeMap::new(), BTreeMap::new());
    for e in &rows {
        let material = match e["material"].as_str() {
            "apical" => &mut apical,
            "surfaces" => &mut richer,
            m => panic!("run {}: material = {m:?}", e["run_id"]),
        };
        assert!(
            material.insert(key(e), e).is_none(),
            "run {} labelled twice from its {}",
            e["run_id"],
            e["material"]
        );
    }
    let eye: Vec<(&Row, Option<&Row>)> = rows
        .iter()
        .filter_map(|e| match e["material"].as_str() {
            "apical" => Some(richer.get(&key(e)).map_or((e, None), |r| (*r, Some(e)))),
            _ => (!apical.contains_key(&key(e))).then_some((e, None)),
        })
        .collect();
    let mut second: BTreeMap<_, (Morphology, bool)> = BTreeMap::new();
    for e in &read(&repo().join("crates/classify/tests/data/eye_labels_second.csv")) {
        let sure = flag(e, "certainty", "sure", "unsure");
        assert!(
            richer.contains_key(&key(e)),
            "the second eye's run {} has no label from both surfaces",
            e["run_id"]
        );
        let label = (e["eye_label"].parse().unwrap(), sure);
        assert!(
            second.insert(key(e), label).is_none(),
            "run {} labelled twice by the second eye",
            e["run_id"]
        );
    }
    let mut summaries: BTreeMap<String, Vec<Row>> = BTreeMap::new();
    eye.iter()
        .map(|&(e, first)| {
            let rows = summaries.entry(e["sweep"].clone()).or_insert_with(|| {
                read(&repo().join("results").join(&e["sweep"]).join("summary.csv"))
            });
            let row = rows
                .iter()
                .find(|r| r["run_id"] == e["run_id"])
                .unwrap_or_else(|| {
                    panic!("{}: run {} not in its summary", e["sweep"], e["run_id"])
                });
            Judged {
                set: e["set"].clone(),
                eye: e["eye_label"].parse().unwrap(),
                sure: flag(e, "certainty", "sure", "unsure"),
                crypts_offered: flag(e, "crypts_offered", "yes", "no"),
                rules: label(&features(row)),
                apical_eye: first.map(|f| f["eye_label"].parse().unwrap()),
                second: second.get(&key(e)).copied(),
                sweep: e["sweep"].clone(),
                surfaces: features(row),
                n_cells: row["rows"].parse::<usize>().unwrap()
                    * row["cols"].parse::<usize>().unwrap(),
                what: format!(
                    "`{}` {} × {}, {}, α+β = {}, σ = {}, β−α = {}",
                    e["sweep"],
                    row["rows"],
                    row["cols"],
                    row["strain_mode"],
                    row["alpha_plus_beta"],
                    row["sigma"],
                    row["beta_minus_alpha"]
                ),
            }
        })
        .collect()
}

/// The sets in the order the docs give them.
const SETS: [&str; 3] = ["calibration", "validation", "heldout"];

/// One set's numbers and confusion matrix (rows the eye's label, columns
/// the rules' as scored), as docs/classification.md gives them.
struct SetReport {
    right: usize,
    n: usize,
    /// Per class the eye gave: the states the rules label so, and all.
    recall: Vec<(Morphology, usize, usize)>,
    text: String,
}

fn report(judged: &[Judged], set: &str) -> SetReport {
    let of_set: Vec<&Judged> = judged.iter().filter(|j| j.set == set).collect();
    let n = of_set.len();
    let right = of_set.iter().filter(|j| j.right()).count();
    let count = |f: &dyn Fn(&Judged) -> bool| of_set.iter().filter(|j| f(j)).count();
    let shown: Vec<Morphology> = Morphology::ALL
        .into_iter()
        .filter(|m| of_set.iter().any(|j| j.eye == *m || j.scored() == *m))
        .collect();
    let offered = count(&|j| j.crypts_offered);
    let mean = |f: &dyn Fn(&Judged) -> bool| {
        let c: Vec<f64> = of_set
            .iter()
            .filter(|j| f(j))
            .map(|j| j.rules.confidence)
            .collect();
        match c.len() {
            0 => "none".to_string(),
            k => format!("{:.2}", c.iter().sum::<f64>() / k as f64),
        }
    };
    let mut text = format!(
        "**{set}** ({n} states{}): {right}/{n} right ({:.1} %); {}/{} of the states the eye \
         was sure of. Mean confidence {} on the right labels, {} on the wrong ones. \
         {} labels are uncertain (confidence below {}), {} of them wrong; of the {} sure \
         ones, {} wrong.\n\n",
        match offered {
            k if k == n => ", crypts and precrypts offered to the eye".to_string(),
            0 => "; crypts were not offered to the eye, so the rules' precrypts count as \
                  previlli and their crypts as villi"
                .to_string(),
            k => format!(
                "; crypts were offered to the eye on {k} of them, and on the others the \
                 rules' precrypts count as previlli and their crypts as villi"
            ),
        },
        100.0 * right as f64 / n.max(1) as f64,
        count(&|j| j.sure && j.right()),
        count(&|j| j.sure),
        mean(&|j| j.right()),
        mean(&|j| !j.right()),
        count(&|j| j.rules.uncertain()),
        SURE_CONFIDENCE,
        count(&|j| j.rules.uncertain() && !j.right()),
        count(&|j| !j.rules.uncertain()),
        match count(&|j| !j.rules.uncertain() && !j.right()) {
            1 => "1 is".to_string(),
            k => format!("{k} are"),
        },
    );
    text.push_str("| eye \\ rules |");
    for m in &shown {
        text.push_str(&format!(" {m} |"));
    }
    text.push_str(" recall |\n|---|");
    text.push_str(&"---:|".repeat(shown.len() + 1));
    text.push('\n');
    let mut recall = Vec::new();
    for &truth in shown.iter().filter(|m| of_set.iter().any(|j| j.eye == **m)) {
        text.push_str(&format!("| {truth} |"));
        for &m in &shown {
            text.push_str(&format!(
                " {} |",
                count(&|j| j.eye == truth && j.scored() == m)
            ));
        }
        let total = count(&|j| j.eye == truth);
        let hit = count(&|j| j.eye == truth && j.right());
        text.push_str(&format!(" {hit}/{total} |\n"));
        recall.push((truth, hit, total));
    }
    if set == "heldout" {
        let mut plans: Vec<(&str, usize, usize)> = Vec::new();
        for j in &of_set {
            match plans.iter_mut().find(|p| p.0 == j.sweep) {
                Some(p) => {
                    p.1 += usize::from(j.right());
                    p.2 += 1;
                }
                None => plans.push((&j.sweep, usize::from(j.right()), 1)),
            }
        }
        let by_plan: Vec<String> = plans
            .iter()
            .map(|(sweep, right, n)| format!("`{sweep}` {right}/{n}"))
            .collect();
        text.push_str(&format!("\nBy plan: {}.\n", by_plan.join(", ")));
        text.push_str("\nThe held-out states the rules get wrong:\n");
        for j in of_set.iter().filter(|j| !j.right()) {
            text.push_str(&format!(
                "- {}: the eye {} ({}), the rules {} ({:.2})\n",
                j.what,
                j.eye,
                if j.sure { "sure" } else { "unsure" },
                j.scored(),
                j.rules.confidence
            ));
        }
    }
    let relabelled: Vec<&&Judged> = of_set.iter().filter(|j| j.apical_eye.is_some()).collect();
    if !relabelled.is_empty() {
        let changed: Vec<&Judged> = relabelled
            .iter()
            .copied()
            .copied()
            .filter(|j| j.apical_eye != Some(j.eye))
            .collect();
        text.push_str(&format!(
            "\n{} of these states were labelled again from both surfaces and sections; \
             the eye's label from the apical map alone differs on {}:\n",
            relabelled.len(),
            changed.len()
        ));
        for j in changed {
            text.push_str(&format!(
                "- {}: the apical map {}, both surfaces {} ({}), the rules {}\n",
                j.what,
                j.apical_eye.unwrap(),
                j.eye,
                if j.sure { "sure" } else { "unsure" },
                j.scored(),
            ));
        }
    }
    let twice: Vec<&&Judged> = of_set.iter().filter(|j| j.second.is_some()).collect();
    if !twice.is_empty() {
        let agree = |f: &dyn Fn(&Judged) -> bool| {
            twice
                .iter()
                .filter(|j| f(j) && j.second.unwrap().0 == j.eye)
                .count()
        };
        let both_sure = |j: &Judged| j.sure && j.second.unwrap().1;
        let rules_second = twice
            .iter()
            .filter(|j| j.second.unwrap().0 == j.scored())
            .count();
        text.push_str(&format!(
            "\nA second blind eye labelled {} of them from the same sheets: it agrees with \
             the first on {} ({} of the {} both were sure of), and the rules agree with it \
             on {}; on the states where the two eyes agree, the rules are right on {}.\n",
            twice.len(),
            agree(&|_| true),
            agree(&both_sure),
            twice.iter().filter(|j| both_sure(j)).count(),
            rules_second,
            agree(&|j| j.right()),
        ));
    }
    SetReport {
        right,
        n,
        recall,
        text,
    }
}

const BEGIN: &str =
    "<!-- validation: generated from the eye labels by crates/classify/tests/validation.rs -->";
const END: &str = "<!-- end of the validation -->";

/// The validation in docs/classification.md is the one the rules give
/// today; with `CLASSIFICATION_UPDATE=1` it is rewritten instead.
#[test]
fn the_validation_in_the_docs_is_what_the_rules_give() {
    let judged = judged();
    let block = SETS
        .iter()
        .filter(|set| judged.iter().any(|j| j.set == **set))
        .map(|set| report(&judged, set).text)
        .collect::<Vec<_>>()
        .join("\n");
    let path = repo().join("docs/classification.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let (head, rest) = doc.split_once(BEGIN).expect("the begin marker");
    let (_, tail) = rest.split_once(END).expect("the end marker");
    let fresh = format!("{head}{BEGIN}\n{block}{END}{tail}");
    if std::env::var_os("CLASSIFICATION_UPDATE").is_some() {
        std::fs::write(&path, fresh).unwrap();
    } else {
        assert!(
            fresh == doc,
            "docs/classification.md's validation is stale: \
             CLASSIFICATION_UPDATE=1 cargo test -p epimorph-classify --test validation\n{block}"
        );
    }
}

/// The accuracy the docs report, as floors: a change of the rules that does
/// worse on any set fails here, and so does one whose wrong labels are no
/// less confident than its right ones.
#[test]
fn the_labels_agree_with_the_eye_on_states_the_thresholds_never_saw() {
    let judged = judged();
    for (set, n, floor) in [
        ("calibration", 112, 104),
        ("validation", 98, 86),
        ("heldout", 91, 77),
    ] {
        let r = report(&judged, set);
        println!("{}", r.text);
        assert_eq!(r.n, n, "{set}");
        assert!(r.right >= floor, "{set}: {}/{}", r.right, r.n);
    }
    let confidence = |right: bool| {
        let c: Vec<f64> = judged
            .iter()
            .filter(|j| j.set != "calibration" && j.right() == right)
            .map(|j| j.rules.confidence)
            .collect();
        c.iter().sum::<f64>() / c.len() as f64
    };
    assert!(confidence(false) < confidence(true) - 0.1);
    // docs/classification.md names the held-out classes (of at least three
    // states) whose recall is below 2/3.
    let short: Vec<Morphology> = report(&judged, "heldout")
        .recall
        .into_iter()
        .filter(|&(_, hit, total)| total >= 3 && 3 * hit < 2 * total)
        .map(|(m, ..)| m)
        .collect();
    assert_eq!(short, [Morphology::Previlli, Morphology::Precrypts]);
    // docs/classification.md: the two eyes differ only where both are unsure.
    for j in &judged {
        if let Some((second, sure)) = j.second {
            assert!(
                second == j.eye || !(sure || j.sure),
                "{}: the eyes differ ({} against {second}) and one was sure",
                j.what,
                j.eye
            );
        }
    }
}

/// The confidence below which a label is marked uncertain is the one the
/// calibration set gives: every calibration label at or above it agrees with
/// the eye, and on the states the thresholds never saw a label marked
/// uncertain is wrong more often than a sure one.
#[test]
fn a_label_marked_uncertain_is_the_one_to_doubt() {
    let judged = judged();
    for j in judged.iter().filter(|j| j.set == "calibration") {
        assert!(
            j.right() || j.rules.uncertain(),
            "a sure wrong calibration label: eye {}, rules {:?}",
            j.eye,
            j.rules
        );
    }
    let rate = |uncertain: bool| {
        let of: Vec<&Judged> = judged
            .iter()
            .filter(|j| j.set != "calibration" && j.rules.uncertain() == uncertain)
            .collect();
        of.iter().filter(|j| !j.right()).count() as f64 / of.len() as f64
    };
    println!(
        "wrong: {:.2} of the uncertain labels, {:.2} of the sure",
        rate(true),
        rate(false)
    );
    assert!(rate(true) > 2.0 * rate(false));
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

/// The 95th percentile of `xs` (the value below which 95 % lie).
fn p95(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[(0.95 * xs.len() as f64).ceil() as usize - 1]
}

/// The side's scale is the one its calibration gives: where the model is its
/// own mirror image (β−α = 0) the side is noise, and the scale leaves 95 % of
/// it below confidence 0.7, on the measured states of the `sides` plan and
/// on the committed records with the apical surface alone
/// (side twice the apical skewness); docs/classification.md states these
/// numbers, and the villi's and crypts' sides, as computed here.
#[test]
fn the_side_scale_leaves_the_mirror_symmetric_states_in_doubt() {
    let logit = (SURE_CONFIDENCE / (1.0 - SURE_CONFIDENCE)).ln();
    let side = |r: &Row| features(r).apical.skewness - features(r).basal.skewness;
    let done = |r: &Row| r["status"] == "done" && !r["label"].is_empty();
    let balanced = |r: &Row| r["beta_minus_alpha"].parse::<f64>() == Ok(0.0);
    let mut measured = Vec::new();
    let mut protruding = Vec::new();
    for sweep in ["sides", "crypts"] {
        for r in read(&repo().join("results").join(sweep).join("summary.csv")) {
            // The crypts plan's own β−α = 0 states are held out: they set
            // nothing.
            if done(&r) && balanced(&r) && sweep == "sides" {
                measured.push(side(&r).abs());
            } else if done(&r) && ["villi", "crypts"].contains(&r["label"].as_str()) {
                protruding.push(side(&r).abs());
            }
        }
    }
    let mut records = Vec::new();
    for entry in std::fs::read_dir(repo().join("results")).unwrap() {
        let path = entry.unwrap().path().join("summary.csv");
        if !path.is_file() {
            continue;
        }
        for r in read(&path) {
            let bumps = ["previlli", "precrypts"].contains(&r["label"].as_str());
            let apical_only = r.get("basal_roughness").is_none_or(|v| v.is_empty());
            if done(&r) && balanced(&r) && bumps && apical_only {
                records.push(side(&r).abs());
            }
        }
    }
    let (n, m) = (measured.len(), records.len());
    let (q_measured, q_records) = (p95(measured), p95(records));
    let (s_measured, s_records) = (q_measured / logit, q_records / logit);
    let scale = Thresholds::DEFAULT.side.scale;
    assert!(
        scale >= s_measured.max(s_records) && scale - s_measured.max(s_records) < 0.05,
        "side scale {scale}: measured {s_measured}, records {s_records}"
    );
    let lo = protruding.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = protruding.iter().cloned().fold(0.0, f64::max);
    assert!(
        lo / scale > logit,
        "villi and crypts sure of their side: {lo}"
    );
    let doc = std::fs::read_to_string(repo().join("docs/classification.md")).unwrap();
    let doc = doc.split_whitespace().collect::<Vec<_>>().join(" ");
    for fragment in [
        format!("Over the {n} measured β−α = 0 states"),
        format!("95 % of |side| lies below {q_measured:.2} (scale {s_measured:.2})"),
        format!("over the {m} committed β−α = 0 previlli records"),
        format!("below {q_records:.2} (scale {s_records:.2})"),
        format!("have |side| {lo:.1} to {hi:.1}"),
    ] {
        assert!(
            doc.contains(&fragment),
            "docs/classification.md lacks “{fragment}”"
        );
    }
}

/// The periods' scale: on 24 × 24 and 32 × 32 an isotropic tissue's folds
/// are one or two bent bands across the box, which the eye calls a
/// herringbone, unsure, and the rules a labyrinth (too few periods); the
/// scale is the smallest that leaves every such calibration label uncertain,
/// and docs/classification.md states it as computed here.
#[test]
fn the_band_scale_leaves_the_small_chevrons_in_doubt() {
    let logit = (SURE_CONFIDENCE / (1.0 - SURE_CONFIDENCE)).ln();
    let th = Thresholds::DEFAULT;
    let (mut needed, mut periods, mut n) = (0.0f64, Vec::new(), 0);
    let (mut needed_order, mut orders) = (0.0f64, Vec::new());
    let (mut herringbones, mut labyrinths) = (Vec::new(), Vec::new());
    for j in judged().iter().filter(|j| j.set == "calibration") {
        let s = &j.surfaces;
        let (Some(fa), Some(fb), Some(pa), Some(pb), Some(oa), Some(ob)) = (
            s.apical.band_fraction,
            s.basal.band_fraction,
            s.apical.band_periods,
            s.basal.band_periods,
            s.apical.band_order,
            s.basal.band_order,
        ) else {
            continue;
        };
        let (fraction, p, order) = (fa.max(fb), pa.max(pb), oa.max(ob));
        if fraction < th.band_fraction.value {
            continue;
        }
        let few = p < th.band_periods.value;
        let chevron = j.eye == Morphology::Herringbone && !j.right();
        if chevron && few {
            needed = needed.max((th.band_periods.value - p) / logit);
            periods.push(p);
            n += 1;
        }
        if chevron && order < th.band_order.value {
            needed_order = needed_order.max((th.band_order.value - order) / logit);
            orders.push(order);
        }
        if !chevron && j.eye == Morphology::Herringbone {
            herringbones.push((p, order));
        } else if j.eye == Morphology::Labyrinth {
            labyrinths.push((p, order));
        }
    }
    // The herringbones lie above both thresholds; each labyrinth with bands
    // lies below one.
    let range = |xs: Vec<f64>| {
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
        (lo, xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max))
    };
    for &(p, o) in &herringbones {
        assert!(
            p > th.band_periods.value && o > th.band_order.value,
            "{p} {o}"
        );
    }
    for &(p, o) in &labyrinths {
        assert!(
            p < th.band_periods.value || o < th.band_order.value,
            "{p} {o}"
        );
    }
    let h = range(herringbones.iter().map(|x| x.0).collect());
    let l = range(labyrinths.iter().map(|x| x.0).collect());
    let ho = range(herringbones.iter().map(|x| x.1).collect());
    let lo_order = range(labyrinths.iter().map(|x| x.1).collect());
    let scale_order = th.band_order.scale;
    assert!(
        scale_order >= needed_order && scale_order - needed_order < 0.05,
        "band order scale {scale_order}: the chevrons need {needed_order}"
    );
    assert!(n > 0, "no calibration chevron");
    let scale = th.band_periods.scale;
    assert!(
        scale >= needed && scale - needed < 0.1,
        "band periods scale {scale}: the chevrons need {needed}"
    );
    let lo = periods.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = periods.iter().cloned().fold(0.0, f64::max);
    let doc = std::fs::read_to_string(repo().join("docs/classification.md")).unwrap();
    let doc = doc.split_whitespace().collect::<Vec<_>>().join(" ");
    for fragment in [
        format!(
            "the {n} calibration chevrons lie across {lo:.2} to {hi:.2} periods (scale {needed:.2})"
        ),
        format!("herringbones lie across {:.1}–{:.1} fold periods", h.0, h.1),
        format!(
            "where their crests and grooves are bands at all, across {:.1}–{:.1}",
            l.0, l.1
        ),
        format!("band order {:.2} to {:.2} for the herringbones", ho.0, ho.1),
        format!(
            "{:.2} to {:.2} for those labyrinths",
            lo_order.0, lo_order.1
        ),
        format!(
            "{} chevrons below it, down to {:.2} (scale {needed_order:.2})",
            orders.len(),
            range(orders.clone()).0
        ),
    ] {
        assert!(
            doc.contains(&fragment),
            "docs/classification.md lacks “{fragment}”"
        );
    }
}

/// Paper Fig. 4b,c on its own 64 × 64 patch: the sequentially compressed
/// tissue is a herringbone, in the eye-labelled run and in most replicas.
#[test]
fn fig_4bc_at_64_by_64_is_a_herringbone() {
    let rows = read(&repo().join("results/fig4bc/summary.csv"));
    let labels: Vec<Label> = rows.iter().map(|r| label(&features(r))).collect();
    let herringbones = labels
        .iter()
        .filter(|l| l.morphology == Morphology::Herringbone)
        .count();
    assert!(2 * herringbones > labels.len(), "{labels:?}");
    let eye = judged()
        .into_iter()
        .find(|j| j.set == "validation" && j.eye == Morphology::Herringbone && j.n_cells == 4096)
        .expect("the eye-labelled Fig. 4b,c run");
    assert_eq!(eye.rules.morphology, Morphology::Herringbone);
    assert!(!eye.rules.uncertain(), "{:?}", eye.rules);
}
