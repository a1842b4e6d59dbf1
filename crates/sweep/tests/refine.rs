//! `sweep refine` on synthetic results folders: the labels are given by a
//! known boundary, so the refined plan's points are known exactly, and two
//! levels must bracket the boundary to a quarter of the grid's spacing.

mod common;

use std::collections::BTreeSet;

use common::{TINY, scratch};
use epimorph_classify::boundary::crossings;
use epimorph_classify::diagram::aggregate;
use epimorph_classify::labels::{Label, Morphology};
use epimorph_classify::phase::{Measure, Phase, PhaseReading, Rates};
use epimorph_classify::store::Folder;
use epimorph_classify::store::status::{Outcome, Status};
use epimorph_classify::store::summary::{self, RowStatus, SummaryRow};
use epimorph_sweep::executor::keep_plan;
use epimorph_sweep::expand::{Run, expand};
use epimorph_sweep::plan::Plan;
use epimorph_sweep::refine::{Axis, Options, RefineError, refine};

/// A coarse 4 × 3 grid of [`TINY`]'s scene, to T.
fn coarse_text() -> String {
    TINY.replace("name = \"tiny\"", "name = \"refine-synthetic\"")
        .replace("seed = 3", "seed = 9")
        .replace("t_end = 5.0", "t_end = 4.0")
        .replace("checkpoint_every = 2.0\n", "")
        .replace(
            "sigma = [0.0, 0.3]",
            "sigma = [0.0, 0.1, 0.2, 0.3]\nbeta_minus_alpha = [0.0, 0.5, 1.0]",
        )
}

/// The known folds boundary: folds (and solid) below σ_b(β−α).
fn sigma_b(db: f64) -> f64 {
    0.131 + 0.04 * db
}

/// The known previlli/villi boundary above σ_b.
const DB_VILLI: f64 = 0.35;

/// The label and phase the known boundaries give.
fn truth(sigma: f64, db: f64) -> (Morphology, Phase) {
    if sigma < sigma_b(db) {
        (Morphology::Longitudinal, Phase::Solid)
    } else if db < DB_VILLI {
        (Morphology::Previlli, Phase::Fluid)
    } else {
        (Morphology::Villi, Phase::Fluid)
    }
}

fn row(run: &Run, label: Morphology, phase: Phase, confidence: f64) -> SummaryRow {
    let mut r = SummaryRow {
        run: run.columns(),
        ..SummaryRow::default()
    };
    r.outcome.status = RowStatus::Done;
    r.label.label = Some(label);
    r.label.confidence = Some(confidence);
    r.label.phase = Some(phase);
    r
}

/// A folder holding `plan` with every run finished as `label_of` says: each
/// run's record (parameters, status, series; listed as kept without its
/// state) and the table.
fn finish(folder: &Folder, plan: &Plan, label_of: &dyn Fn(&Run) -> (Morphology, Phase, f64)) {
    keep_plan(plan, folder, false).unwrap();
    let runs = expand(plan).unwrap();
    let mut rows = Vec::new();
    for run in &runs {
        let (m, p, c) = label_of(run);
        let f = folder.run(&run.id);
        std::fs::create_dir_all(f.dir()).unwrap();
        std::fs::write(f.params(), serde_json::to_string(run).unwrap()).unwrap();
        std::fs::write(f.timeseries(), "t,energy\n0.0,1.0\n").unwrap();
        f.write_status(&status(run, m, p, c)).unwrap();
        rows.push(row(run, m, p, c));
    }
    let ids: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
    std::fs::write(folder.states_not_kept(), ids.join("\n") + "\n").unwrap();
    summary::write(&folder.summary(), &rows).unwrap();
}

/// A done run's status labelled `label` and `phase`.
fn status(run: &Run, label: Morphology, phase: Phase, confidence: f64) -> Status {
    Status {
        outcome: Outcome::Done,
        reason: None,
        failed_at: None,
        wall_s: 1.0,
        steps: 1,
        t: run.t_end,
        delta_z_apical: Some(0.1),
        energy: Some(1.0),
        max_volume_error: Some(0.0),
        mean_height: Some(1.0),
        t1_merged: 0,
        t1_refused: 0,
        t1_reversed: Some(0),
        msd: None,
        d_eff: None,
        features: None,
        basal_features: None,
        label: Some(Label {
            morphology: label,
            confidence,
            rules_version: 5,
        }),
        phase: Some(PhaseReading {
            phase,
            measure: Measure::DEff,
            confidence: 0.9,
            rates: Rates::default(),
        }),
        rewinds: Vec::new(),
    }
}

fn by_truth(run: &Run) -> (Morphology, Phase, f64) {
    let (m, p) = truth(run.params.sigma, run.beta_minus_alpha);
    (m, p, 0.9)
}

fn options() -> Options {
    Options {
        axes: vec![Axis::Sigma, Axis::BetaMinusAlpha],
        replicas: None,
        only: Vec::new(),
    }
}

/// The (σ, β−α, first replica, replicas) of a plan's listed points of `level`.
fn listed(plan: &Plan, level: u32) -> BTreeSet<(String, String, u32, usize)> {
    plan.points()
        .into_iter()
        .skip(plan.grid_points().len())
        .zip(&plan.points)
        .filter(|(_, spec)| spec.level == Some(level))
        .map(|(p, _)| {
            (
                p.sigma.to_string(),
                p.beta_minus_alpha.to_string(),
                p.replicas.start,
                p.replicas.len(),
            )
        })
        .collect()
}

fn points(list: &[(&str, &str, u32, usize)]) -> BTreeSet<(String, String, u32, usize)> {
    list.iter()
        .map(|(s, b, f, n)| (s.to_string(), b.to_string(), *f, *n))
        .collect()
}

#[test]
fn two_levels_run_the_midpoints_of_the_straddling_pairs_and_bracket_the_boundary() {
    let dir = scratch("refine-levels");
    let folder = Folder::new(&dir);
    let coarse = Plan::parse(&coarse_text(), &dir.join("coarse.toml")).unwrap();
    finish(&folder, &coarse, &by_truth);

    // Level 1: along σ every row crosses the folds boundary between 0.1 and
    // 0.2; along β−α the columns σ = 0.2, 0.3 cross previlli/villi between 0
    // and 0.5. Exactly those midpoints, nothing else.
    let one = refine(&folder, &options()).unwrap();
    assert_eq!(one.level, 1);
    assert_eq!(
        listed(&one.plan, 1),
        points(&[
            ("0.15", "0", 0, 2),
            ("0.15", "0.5", 0, 2),
            ("0.15", "1", 0, 2),
            ("0.2", "0.25", 0, 2),
            ("0.3", "0.25", 0, 2),
        ])
    );
    assert!(one.extras.is_empty());
    assert_eq!(one.new_runs.len(), 10);
    // The plan is a normal plan: it reads back as written, and it continues
    // in the folder of the plan it refines (a plan that drops runs does not).
    let text = one.plan.to_toml();
    assert_eq!(Plan::parse(&text, &dir.join("r.toml")).unwrap(), one.plan);
    let mut fewer = coarse.clone();
    fewer.replicas = 1;
    assert!(keep_plan(&fewer, &folder, false).is_err());
    finish(&folder, &one.plan, &by_truth);
    assert_eq!(
        std::fs::read_to_string(folder.plan()).unwrap(),
        one.plan.to_toml()
    );

    // Level 2: each crossing's bracket halves again. The line σ = 0.15 that
    // level 1 made (previlli at β−α = 0, folds above) is not a grid line: not
    // refined.
    let two = refine(&folder, &options()).unwrap();
    assert_eq!(two.level, 2);
    assert_eq!(
        listed(&two.plan, 2),
        points(&[
            ("0.125", "0", 0, 2),
            ("0.175", "0.5", 0, 2),
            ("0.175", "1", 0, 2),
            ("0.2", "0.375", 0, 2),
            ("0.3", "0.375", 0, 2),
        ])
    );
    assert_eq!(listed(&two.plan, 1), listed(&one.plan, 1));
    // Runs: 12 + 5 + 5 points of 2 replicas, against the uniform grid of
    // spacing 0.025 × 0.125: 13 × 9 points.
    assert_eq!((two.refined.runs, two.uniform.runs), (44, 234));
    finish(&folder, &two.plan, &by_truth);

    // Converged: every crossing on a grid line brackets the known boundary
    // in a quarter of the grid's spacing, its estimate within an eighth.
    let rows = summary::read(&folder.summary()).unwrap();
    let diagram = aggregate(&folder.summary(), &rows).unwrap();
    let along_sigma: Vec<_> = crossings(&diagram, "sigma")
        .into_iter()
        .filter(|c| [0.0, 0.5, 1.0].contains(&diagram[c.lower].number("beta_minus_alpha").unwrap()))
        .collect();
    assert_eq!(along_sigma.len(), 3);
    for c in &along_sigma {
        let db = diagram[c.lower].number("beta_minus_alpha").unwrap();
        assert!((c.hi - c.lo - 0.025).abs() < 1e-12, "{c:?}");
        assert!(c.lo < sigma_b(db) && sigma_b(db) < c.hi, "{c:?}");
        assert!((c.estimate() - sigma_b(db)).abs() <= c.half_width());
    }
    let along_db: Vec<_> = crossings(&diagram, "beta_minus_alpha")
        .into_iter()
        .filter(|c| [0.2, 0.3].contains(&diagram[c.lower].number("sigma").unwrap()))
        .collect();
    assert_eq!(along_db.len(), 2);
    for c in &along_db {
        assert_eq!((c.lo, c.hi), (0.25, 0.375));
        assert_eq!(c.kind(), "previlli|villi");
    }
    // A third level halves them once more; a level after a finished one
    // never repeats a run.
    let three = refine(&folder, &options()).unwrap();
    let before: BTreeSet<String> = expand(&two.plan)
        .unwrap()
        .into_iter()
        .map(|r| r.id)
        .collect();
    assert!(three.new_runs.iter().all(|r| !before.contains(&r.id)));
    assert_eq!(three.new_runs.len(), 10);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_undecided_point_gets_more_replicas_after_its_own() {
    let dir = scratch("refine-replicas");
    let folder = Folder::new(&dir);
    let coarse = Plan::parse(&coarse_text(), &dir.join("coarse.toml")).unwrap();
    // Deep in the villi, replica 1 says previlli: the point is undecided
    // (its majority, villi by the higher confidence, holds half the runs).
    let split = |run: &Run| {
        let (m, p, c) = by_truth(run);
        if run.params.sigma == 0.3 && run.beta_minus_alpha == 1.0 && run.replica == 1 {
            (Morphology::Previlli, p, 0.5)
        } else {
            (m, p, c)
        }
    };
    finish(&folder, &coarse, &split);
    let opts = Options {
        replicas: Some(3),
        ..options()
    };
    let one = refine(&folder, &opts).unwrap();
    assert_eq!(one.extras.len(), 1);
    let extra = &one.extras[0].point;
    assert_eq!((extra.sigma, extra.beta_minus_alpha), (0.3, 1.0));
    assert_eq!(extra.replicas, 2..5);
    assert_eq!(one.extras[0].label_share, 0.5);
    // Midpoints run the asked-for replicas too.
    assert!(one.midpoints.iter().all(|m| m.point.replicas == (0..3)));
    assert_eq!(one.new_runs.len(), 5 * 3 + 3);
    // With its extra replicas villi, the point is decided: no more of them.
    finish(&folder, &one.plan, &split);
    let two = refine(&folder, &opts).unwrap();
    assert!(two.extras.is_empty(), "{:?}", two.extras);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unfinished_runs_and_bad_axes_are_refused() {
    let dir = scratch("refine-refused");
    let folder = Folder::new(&dir);
    let coarse = Plan::parse(&coarse_text(), &dir.join("coarse.toml")).unwrap();
    finish(&folder, &coarse, &by_truth);
    let rows = summary::read(&folder.summary()).unwrap();
    std::fs::remove_file(folder.run(&rows[3].run.run_id).status()).unwrap();
    let e = refine(&folder, &options()).unwrap_err();
    assert!(
        matches!(
            e,
            RefineError::Unfinished {
                pending: 1,
                runs: 24,
                ..
            }
        ),
        "{e}"
    );
    finish(&folder, &coarse, &by_truth);
    let e = refine(
        &folder,
        &Options {
            axes: vec![Axis::AlphaPlusBeta],
            ..options()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`alpha_plus_beta` is not an axis"), "{e}");
    assert!(
        "tau"
            .parse::<Axis>()
            .unwrap_err()
            .contains("unknown axis `tau`")
    );
    // A filter no run of the plan meets (it has no isotropic runs) is refused.
    let e = refine(
        &folder,
        &Options {
            only: vec!["strain=isotropic".parse().unwrap()],
            ..options()
        },
    )
    .unwrap_err();
    assert!(matches!(e, RefineError::Arguments(_)), "{e}");
    assert!(
        e.to_string().contains("no run of the folder's plan meets"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--only` on any key a plan's `--only` takes refines exactly that subset
/// of the committed Fig. 5a: the unfiltered level's points that meet it.
#[test]
fn only_refines_the_subset_it_names_on_every_key() {
    let committed =
        Folder::new(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/fig5a"));
    let all = refine(&committed, &options()).unwrap();
    let key = |r: &Run| {
        (
            r.id.clone(),
            r.strain_mode.clone(),
            r.params.sigma.to_string(),
            r.beta_minus_alpha.to_string(),
            r.replica,
        )
    };
    for (filter, keep) in [
        (
            "strain=uniaxial-x",
            &(|r: &Run| r.strain_mode == "uniaxial-x") as &dyn Fn(&Run) -> bool,
        ),
        ("strain=isotropic", &|r: &Run| r.strain_mode == "isotropic"),
        // A midpoint between two points the filter chooses is refined too.
        ("beta_minus_alpha=0.4,0.6", &|r: &Run| {
            (0.4..=0.6).contains(&r.beta_minus_alpha)
        }),
        ("alpha_plus_beta=2", &|_: &Run| true),
    ] {
        let only = refine(
            &committed,
            &Options {
                only: vec![filter.parse().unwrap()],
                ..options()
            },
        )
        .unwrap();
        let got: BTreeSet<_> = only.new_runs.iter().map(key).collect();
        assert!(!got.is_empty(), "{filter}: nothing to refine");
        let want: BTreeSet<_> = all.new_runs.iter().filter(|r| keep(r)).map(key).collect();
        assert_eq!(got, want, "{filter}");
    }
    for bad in ["strain=sheared", "sigma=0.33", "replica=7"] {
        let e = refine(
            &committed,
            &Options {
                only: vec![bad.parse().unwrap()],
                ..options()
            },
        )
        .unwrap_err();
        assert!(matches!(e, RefineError::Arguments(_)), "{bad}: {e}");
    }
}

/// The binary end to end on real runs: a tiny σ grid (its σ = 0.3 point
/// undecided between solid and fluid), two levels planned and run in turn
/// into the folder, then one more planned and not run.
#[test]
fn the_command_plans_and_runs_levels_into_the_same_folder() {
    let dir = scratch("refine-cli");
    let plan = common::write_plan(&dir, common::TINY);
    let out = dir.join("r");
    let sweep = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_sweep"))
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let ran = sweep(&[plan.to_str().unwrap(), "--out", "r", "--threads", "1"]);
    assert!(
        ran.status.success(),
        "{}",
        String::from_utf8_lossy(&ran.stderr)
    );
    let refined = sweep(&["refine", "r", "--levels", "2", "--threads", "1"]);
    let text = String::from_utf8_lossy(&refined.stdout);
    assert!(
        refined.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&refined.stderr)
    );
    assert!(
        text.contains("refinement level 1") && text.contains("refinement level 2"),
        "{text}"
    );
    assert!(
        text.contains("a uniform grid of the same spacing (5 values of σ)"),
        "{text}"
    );
    // Each level's plan is a plan of the folder; the last is its plan now,
    // every one of its runs finished, none run twice.
    let folder = Folder::new(&out);
    let two = Plan::load(&out.join("refine-2.toml")).unwrap();
    let one = Plan::load(&out.join("refine-1.toml")).unwrap();
    assert_eq!(Plan::load(&folder.plan()).unwrap(), two);
    let ids: BTreeSet<String> = expand(&two).unwrap().into_iter().map(|r| r.id).collect();
    assert!(expand(&one).unwrap().iter().all(|r| ids.contains(&r.id)));
    let rows = summary::read(&folder.summary()).unwrap();
    assert_eq!(rows.len(), ids.len());
    assert!(rows.iter().all(|r| r.outcome.status == RowStatus::Done));
    assert!(
        std::fs::read_to_string(folder.boundaries_csv())
            .unwrap()
            .lines()
            .count()
            >= 2
    );
    // Without --levels: one plan written, and the command to run it.
    let next = sweep(&["refine", "r"]);
    let text = String::from_utf8_lossy(&next.stdout);
    assert!(next.status.success(), "{text}");
    assert!(
        text.contains("next: sweep r/refine-3.toml --out r"),
        "{text}"
    );
    assert_eq!(
        expand(&Plan::load(&folder.plan()).unwrap()).unwrap().len(),
        ids.len()
    );
    // Bad arguments: exit 2, named.
    let bad = sweep(&["refine", "r", "--levels", "1", "--out", "x.toml"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--out and --levels"));
    let bad = sweep(&["refine", "r", "--axes", "beta_minus_alpha"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("`beta_minus_alpha` is not an axis"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `sweep refine --levels 2` killed at any moment and run again ends at
/// exactly level 2, with the folder (its summary, its levels' plans) an
/// uninterrupted command leaves; run again once more, it has nothing to do.
#[test]
fn an_interrupted_refinement_resumes_to_exactly_its_levels() {
    let dir = scratch("refine-resume");
    // Runs long enough (a few tenths of a second) to be killed inside a level.
    let plan = common::write_plan(&dir, &common::TINY.replace("dt = 0.01", "dt = 0.002"));
    let sweep = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_sweep"))
            .args(args)
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let p = plan.to_str().unwrap();
    assert!(
        sweep(&[p, "--out", "whole", "--threads", "1"])
            .status
            .success()
    );
    let whole = sweep(&["refine", "whole", "--levels", "2", "--threads", "1"]);
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let levels = |out: &str| {
        let mut names: Vec<String> = std::fs::read_dir(dir.join(out))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with("refine-"))
            .collect();
        names.sort();
        names
    };
    assert_eq!(levels("whole"), ["refine-1.toml", "refine-2.toml"]);
    let mut cut_inside_a_level = 0;
    for delay_ms in [0, 100, 250, 600] {
        let out = format!("cut-{delay_ms}");
        assert!(
            sweep(&[p, "--out", &out, "--threads", "1"])
                .status
                .success()
        );
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sweep"))
            .args(["refine", &out, "--levels", "2", "--threads", "1"])
            .current_dir(&dir)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        // From the first run of level 1 on (its folder made as it starts).
        let runs = dir.join(&out).join("runs");
        let count = || std::fs::read_dir(&runs).unwrap().count();
        let base = count();
        while count() == base && child.try_wait().unwrap().is_none() {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = child.kill();
        child.wait().unwrap();
        let folder = Folder::new(dir.join(&out));
        let cut = Plan::load(&folder.plan()).unwrap();
        let (_, tally) = epimorph_sweep::executor::summary_rows(&cut, &folder).unwrap();
        cut_inside_a_level += usize::from(tally.interrupted > 0);
        let again = sweep(&["refine", &out, "--levels", "2", "--threads", "1"]);
        assert!(
            again.status.success(),
            "killed after {delay_ms} ms: {}",
            String::from_utf8_lossy(&again.stderr)
        );
        assert_eq!(levels(&out), levels("whole"), "killed after {delay_ms} ms");
        assert_eq!(
            common::summary(&dir.join(&out)),
            common::summary(&dir.join("whole")),
            "killed after {delay_ms} ms"
        );
        let once_more = sweep(&["refine", &out, "--levels", "2", "--threads", "1"]);
        assert!(once_more.status.success());
        assert!(
            String::from_utf8_lossy(&once_more.stdout).contains("refined to level 2"),
            "nothing left to do"
        );
        assert_eq!(levels(&out), levels("whole"));
    }
    assert!(cut_inside_a_level > 0, "no kill fell inside a level's runs");
    std::fs::remove_dir_all(&dir).unwrap();
}
