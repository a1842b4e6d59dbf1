//! The labels' sign symmetry: a state mirrored through the tissue's mid-plane
//! (z → −z, apical ↔ basal) gets the mirrored label (villi ↔ crypts,
//! previlli ↔ precrypts, folds their own) with the same confidence, bit for
//! bit, on synthetic states, on simulated ones and on every committed scene.

use std::f64::consts::TAU;
use std::path::Path;

use epimorph_classify::features::{Features, Surfaces};
use epimorph_classify::field::{CellSample, Scene};
use epimorph_classify::labels::{Label, Morphology, label};
use epimorph_core::{SimParams, Simulation, Strain, Tissue, V3, honeycomb};

/// A scene of `n × n` jittered points whose apical heights are `f` and whose
/// basal surface lies `h(x, y)` below, shifted in the plane by `shift`: the
/// two surfaces differ, as a tissue's do.
fn scene(l: f64, f: impl Fn(f64, f64) -> f64, h: impl Fn(f64, f64) -> f64) -> Scene {
    use rand::{RngExt, SeedableRng};
    let n = 40;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    let mut rnd = || rng.random::<f64>();
    let mut cells = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let x = (i as f64 + 0.3 + 0.4 * rnd()) * l / n as f64;
            let y = (j as f64 + 0.3 + 0.4 * rnd()) * l / n as f64;
            let z = f(x, y);
            let (bx, by) = (
                (x + 0.1 * rnd()).rem_euclid(l),
                (y - 0.1 * rnd()).rem_euclid(l),
            );
            cells.push(CellSample {
                x,
                y,
                z,
                basal_x: bx,
                basal_y: by,
                basal_z: z - h(x, y),
                neighbours: 5 + (rnd() * 3.0) as u32,
                rho: h(x, y) - 1.0,
            });
        }
    }
    Scene {
        lx: l,
        ly: l,
        cells,
    }
}

/// Synthetic states of every kind: folds, a zig-zag, a maze, bumps on a
/// table (villi), pits in a table (crypts), bumps and pits alike.
fn synthetic() -> Vec<(&'static str, Scene)> {
    let l = 40.0;
    let q = TAU * 4.0 / l;
    let thick = |x: f64, y: f64| 1.0 + 0.1 * (q * x).cos() * (0.7 * q * y).sin();
    let bumps = move |x: f64, y: f64| {
        let (u, v) = (
            (x / 8.0).rem_euclid(1.0) - 0.5,
            (y / 8.0).rem_euclid(1.0) - 0.5,
        );
        2.0 * (-(u * u + v * v) / 0.02).exp()
    };
    vec![
        ("folds", scene(l, move |x, _| (q * x).sin(), thick)),
        (
            "zig-zag",
            scene(
                l,
                move |x, y| (q * (x - 2.0 * ((y / 10.0).rem_euclid(1.0) - 0.5).abs())).sin(),
                thick,
            ),
        ),
        (
            "maze",
            scene(
                l,
                move |x, y| {
                    (2.0 * ((q * x).sin() + (q * y).cos() + (0.7 * q * (x + y)).sin())).tanh()
                },
                thick,
            ),
        ),
        ("villi", scene(l, bumps, thick)),
        ("crypts", scene(l, move |x, y| -bumps(x, y), thick)),
        (
            "egg crate",
            scene(l, move |x, y| (q * x).cos() * (q * y).cos(), thick),
        ),
        ("flat", scene(l, |x, _| 0.01 * (q * x).sin(), |_, _| 1.0)),
    ]
}

/// Simulated states: a folded, a villus-forming and a crypt-forming tissue
/// (short runs on small patches).
fn simulated() -> Vec<(String, Scene)> {
    let mut out = Vec::new();
    for (sigma, beta_minus_alpha) in [(0.0, 0.4), (0.2, 0.8), (0.2, -0.8)] {
        let mut params = SimParams::new(2.0, beta_minus_alpha);
        params.sigma = sigma;
        params.strain = Strain::UniaxialX {
            eps: 0.2775,
            duration: 100.0,
        };
        let mut sim = Simulation::new(honeycomb(8, 8, 2.0).unwrap(), params, 5).unwrap();
        sim.run_until(110.0).unwrap();
        out.push((
            format!("σ = {sigma}, β−α = {beta_minus_alpha}"),
            Scene::of_simulation(&sim),
        ));
    }
    out
}

/// Every scene the committed results keep.
fn committed() -> Vec<(String, Scene)> {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
    let mut out = Vec::new();
    for sweep in std::fs::read_dir(&results).unwrap() {
        let runs = sweep.unwrap().path().join("runs");
        let Ok(runs) = std::fs::read_dir(&runs) else {
            continue;
        };
        for run in runs {
            let path = run.unwrap().path().join("scene.json");
            if let Ok(text) = std::fs::read_to_string(&path) {
                let scene = Scene::from_json(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
                out.push((path.display().to_string(), scene));
            }
        }
    }
    out
}

fn assert_mirrored(name: &str, scene: &Scene) -> Label {
    let mirror = scene.mirrored();
    assert_eq!(
        &mirror.mirrored(),
        scene,
        "{name}: the mirror of the mirror"
    );
    let (s, m) = (Surfaces::of(scene), Surfaces::of(&mirror));
    assert_eq!(m, s.mirrored(), "{name}: the mirror's surfaces are swapped");
    let (a, b) = (label(&s), label(&m));
    assert_eq!(b.morphology, a.morphology.mirror(), "{name}: {a:?} {b:?}");
    assert_eq!(
        b.confidence.to_bits(),
        a.confidence.to_bits(),
        "{name}: {a:?} {b:?}"
    );
    a
}

#[test]
fn a_mirrored_synthetic_state_gets_the_mirrored_label() {
    let mut seen = Vec::new();
    for (name, scene) in synthetic() {
        seen.push((name, assert_mirrored(name, &scene).morphology));
    }
    let of = |name: &str| seen.iter().find(|s| s.0 == name).unwrap().1;
    assert_eq!(of("villi"), Morphology::Villi, "{seen:?}");
    assert_eq!(of("crypts"), Morphology::Crypts, "{seen:?}");
    assert_eq!(of("folds"), Morphology::Longitudinal, "{seen:?}");
    assert_eq!(of("flat"), Morphology::Flat, "{seen:?}");
}

#[test]
fn a_mirrored_simulated_state_gets_the_mirrored_label() {
    for (name, scene) in simulated() {
        assert_mirrored(&name, &scene);
    }
}

#[test]
fn every_committed_scene_and_its_mirror_get_mirrored_labels() {
    let scenes = committed();
    for (name, scene) in &scenes {
        assert_mirrored(name, scene);
    }
    assert!(scenes.len() >= 15, "{} committed scenes", scenes.len());
}

/// The tissue mirrored (apical ↔ basal positions, z negated) has the
/// mirrored scene, to rounding: the classifier's mirror is the model's.
#[test]
fn the_scene_of_a_mirrored_tissue_is_the_mirrored_scene() {
    let (_, sim_scene) = &simulated()[1];
    let mut params = SimParams::new(2.0, 0.8);
    params.sigma = 0.2;
    params.strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 100.0,
    };
    let mut sim = Simulation::new(honeycomb(8, 8, 2.0).unwrap(), params, 5).unwrap();
    sim.run_until(110.0).unwrap();
    let t: &Tissue = &sim.tissue;
    let flip = |v: &V3| V3::new(v.x, v.y, -v.z);
    let mirror = Tissue {
        apical: t.basal.iter().map(flip).collect(),
        basal: t.apical.iter().map(flip).collect(),
        ..t.clone()
    };
    let a = Scene::of(&mirror, 2.0);
    let b = sim_scene.mirrored();
    let close = |x: f64, y: f64, period: f64| {
        let d = (x - y).rem_euclid(period);
        d.min(period - d) < 1e-9
    };
    for (p, q) in a.cells.iter().zip(&b.cells) {
        assert!(
            close(p.x, q.x, a.lx) && close(p.y, q.y, a.ly),
            "{p:?} {q:?}"
        );
        assert!((p.z - q.z).abs() < 1e-9 && (p.basal_z - q.basal_z).abs() < 1e-9);
        assert_eq!(p.neighbours, q.neighbours);
    }
    assert_eq!(
        label(&Surfaces::of(&a)).morphology,
        label(&Surfaces::of(sim_scene)).morphology.mirror()
    );
}

/// Every height negated, the features are [`Features::negated`], bit for bit:
/// what lets a record of apical features alone be labelled with a parallel
/// basal surface.
#[test]
fn the_features_of_negated_heights_are_the_negated_features() {
    let negate = |s: &Scene| Scene {
        cells: s
            .cells
            .iter()
            .map(|c| CellSample {
                z: -c.z,
                basal_z: -c.basal_z,
                ..*c
            })
            .collect(),
        ..s.clone()
    };
    let scenes: Vec<(String, Scene)> = synthetic()
        .into_iter()
        .map(|(n, s)| (n.to_string(), s))
        .chain(simulated())
        .collect();
    for (name, scene) in &scenes {
        let f = Features::of(scene);
        assert_eq!(Features::of(&negate(scene)), f.negated(), "{name}");
        assert_eq!(f.negated().negated(), f, "{name}");
    }
}

/// A scene reads back from its file to the very same bits; a file that is
/// not a scene is refused with what is wrong.
#[test]
fn a_scene_file_round_trips_and_a_bad_one_is_refused() {
    for (name, scene) in synthetic().into_iter().take(2) {
        let back = Scene::from_json(&scene.to_json()).unwrap();
        assert_eq!(back, scene, "{name}");
    }
    let scene = &synthetic()[0].1;
    let text = scene.to_json();
    for (from, to, says) in [
        ("\"lx\":40.0", "\"lx\":-1.0", "positive box"),
        ("\"rho\"", "\"thickness\"", "columns"),
    ] {
        assert!(text.contains(from), "{from}");
        let e = Scene::from_json(&text.replacen(from, to, 1)).unwrap_err();
        assert!(e.contains(says), "{e}");
    }
    assert!(Scene::from_json("{}").is_err());
}

const CRYPTS_BEGIN: &str =
    "<!-- crypts: generated from results/crypts by crates/classify/tests/mirror.rs -->";
const CRYPTS_END: &str = "<!-- end of the crypts -->";

/// The committed `crypts` plan (uniaxial, β−α from −0.8 to 0.8) against its
/// own mirror, point for point: the label at −β−α is the mirror of the label
/// at +β−α wherever both are sure (the runs differ in their seeds, so the
/// states are alike, not mirror images), and the side changes sign. The
/// table in docs/classification.md is this comparison
/// (`CLASSIFICATION_UPDATE=1` rewrites it).
#[test]
fn the_crypts_plan_at_negative_beta_minus_alpha_mirrors_its_positive_half() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let path = root.join("results/crypts/summary.csv");
    let rows = epimorph_classify::store::summary::read(&path).unwrap();
    let at = |sigma: f64, db: f64| {
        let r = rows
            .iter()
            .find(|r| r.run.sigma == sigma && r.run.beta_minus_alpha == db && r.is_finished())
            .unwrap_or_else(|| panic!("no done run at σ = {sigma}, β−α = {db}"));
        let s = r.surfaces().unwrap().expect("features");
        (label(&s), s.apical.skewness - s.basal.skewness)
    };
    let cell = |l: &Label| {
        format!(
            "{}{} ({:.2})",
            l.morphology,
            if l.uncertain() { "?" } else { "" },
            l.confidence
        )
    };
    let mut table = String::from(
        "| σ | \\|β−α\\| | label at −\\|β−α\\| | label at +\\|β−α\\| | mirrored | side at − | side at + |\n|---:|---:|---|---|---|---:|---:|\n",
    );
    let mut crypts = 0;
    for sigma in [0.0, 0.2, 0.3] {
        for db in [0.0, 0.4, 0.8] {
            let ((minus, side_minus), (plus, side_plus)) = (at(sigma, -db), at(sigma, db));
            let mirrored = minus.morphology == plus.morphology.mirror();
            let sure = !minus.uncertain() && !plus.uncertain();
            if db > 0.0 && sure {
                assert!(
                    mirrored,
                    "σ = {sigma}, β−α = ±{db}: {minus:?} against {plus:?}"
                );
            }
            if db > 0.0 && sure && plus.morphology != plus.morphology.mirror() {
                assert!(side_minus < 0.0 && side_plus > 0.0, "σ = {sigma}, ±{db}");
            }
            crypts += usize::from(minus.morphology == Morphology::Crypts);
            let verdict = match (db == 0.0, mirrored, sure) {
                (true, ..) => "its own mirror (one run)",
                (false, true, _) => "yes",
                (false, false, true) => "no",
                (false, false, false) => "no (uncertain)",
            };
            table.push_str(&format!(
                "| {sigma} | {db} | {} | {} | {verdict} | {side_minus:.2} | {side_plus:.2} |\n",
                cell(&minus),
                cell(&plus)
            ));
        }
    }
    assert!(crypts >= 2, "{crypts} crypts states\n{table}");
    let doc_path = root.join("docs/classification.md");
    let doc = std::fs::read_to_string(&doc_path).unwrap();
    let (head, rest) = doc.split_once(CRYPTS_BEGIN).expect("the begin marker");
    let (_, tail) = rest.split_once(CRYPTS_END).expect("the end marker");
    let fresh = format!("{head}{CRYPTS_BEGIN}\n{table}{CRYPTS_END}{tail}");
    if std::env::var_os("CLASSIFICATION_UPDATE").is_some() {
        std::fs::write(&doc_path, fresh).unwrap();
    } else {
        assert!(
            fresh == doc,
            "docs/classification.md's crypts table is stale: \
             CLASSIFICATION_UPDATE=1 cargo test -p epimorph-classify --test mirror\n{table}"
        );
    }
}
