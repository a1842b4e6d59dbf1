//! Regressions that run the model, behind `#[ignore]` (`make regress`, about
//! four minutes in release): the committed CSVs cannot notice a change of the
//! model, these runs can.
//!
//! - σ*: the paper's σ* protocol at α+β = 2 (pinned basal plane, no strain,
//!   D_eff from the MSD after a warm-up) on an 8 × 8 patch, at σ = 0.125 and
//!   0.225 bracketing the paper's σ* ≈ 0.165: solid below, fluid above. The
//!   committed `sigma_star_8` runs put D_eff three orders of magnitude apart
//!   there (≤ 8e-7 against ≥ 1.2e-3, threshold 1e-4), so one replica each is
//!   decisive.
//! - Buckling: the quickstart's solid scene (12 × 12, σ = 0, β−α = 0,
//!   uniaxial 27.75 % over T = 200): its buckling time (δz_a first reaching
//!   0.3) and its fold count against the values this build measured.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use epimorph_classify::accuracy::{BUCKLED, crossing_time};
use epimorph_classify::phase::{FLUID_D_EFF, Phase};
use epimorph_classify::store::RunFolder;
use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;
use epimorph_sweep::runner::{Ended, Status, execute_run};

/// Runs every run of `plan` in a scratch folder: (σ, its status, its folder).
fn run_all(name: &str, plan: &str) -> Vec<(f64, Status, RunFolder)> {
    let dir = std::env::temp_dir().join(format!("epimorph-regress-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let plan = Plan::parse(plan, Path::new("regress.toml")).unwrap();
    expand(&plan)
        .unwrap()
        .into_iter()
        .map(|run| {
            let folder = RunFolder::at(dir.join(&run.id));
            let status = match execute_run(&run, &folder, &AtomicBool::new(false), |_| {}) {
                Ok(Ended::Finished(status)) => *status,
                other => panic!("run {}: {other:?}", run.id),
            };
            (run.params.sigma, status, folder)
        })
        .collect()
}

const SIGMA_STAR: &str = r#"
version = 1
name = "regress_sigma_star"
seed = 2021
[scene]
rows = 8
cols = 8
alpha_plus_beta = 2.0
pinned_basal = true
dt = 0.005
t_start = -500.0
t_end = 500.0
msd_from = 0.0
cadence = 10.0
checkpoint_every = 1000.0
[grid]
sigma = [0.125, 0.225]
"#;

#[test]
#[ignore = "minutes of simulation: make regress"]
fn the_tissue_is_solid_below_the_papers_sigma_star_and_fluid_above() {
    for (sigma, status, _) in run_all("sigma", SIGMA_STAR) {
        let d_eff = status.d_eff.expect("the σ* protocol measures D_eff");
        let phase = status.phase.expect("a phase").phase;
        eprintln!("σ = {sigma}: D_eff = {d_eff:e}, {}", phase.name());
        let (want, fluid) = if sigma < 0.165 {
            (Phase::Solid, false)
        } else {
            (Phase::Fluid, true)
        };
        assert_eq!(phase, want, "σ = {sigma}: D_eff = {d_eff:e}");
        // Decisively so: a decade from the threshold.
        if fluid {
            assert!(d_eff > 10.0 * FLUID_D_EFF, "σ = {sigma}: D_eff = {d_eff:e}");
        } else {
            assert!(d_eff < 0.1 * FLUID_D_EFF, "σ = {sigma}: D_eff = {d_eff:e}");
        }
    }
}

const BUCKLING: &str = r#"
version = 1
name = "regress_buckling"
seed = 1
[scene]
rows = 12
cols = 12
alpha_plus_beta = 2.0
dt = 0.0003125
dt_max = 0.01
duration = 200.0
t_end = 240.0
cadence = 1.0
checkpoint_every = 1000.0
strain = { mode = "uniaxial-x", eps = 0.2775 }
"#;

/// The buckling time and fold count this build measured (`make regress`
/// prints them). The run is deterministic; the tolerance of 1 % lets a
/// machine whose floating point differs in the last bits pass, while a change
/// of the model moves the buckling time by more (the noise amplitude alone
/// moves it by tens of percent, paper Fig. S1).
const BUCKLING_TIME: f64 = 191.994;
const FOLDS_X: u32 = 1;

#[test]
#[ignore = "a minute of simulation: make regress"]
fn a_solid_compressed_patch_buckles_when_and_as_it_did() {
    let runs = run_all("buckling", BUCKLING);
    let (_, status, folder) = &runs[0];
    let series = folder.read_timeseries().unwrap().unwrap();
    let t = crossing_time(&series.delta_z_apical(), BUCKLED).expect("it buckles");
    let folds = status.features.expect("features").folds_x;
    eprintln!("buckling time {t}, folds along x {folds}");
    assert!(
        (t - BUCKLING_TIME).abs() <= 0.01 * BUCKLING_TIME,
        "buckling time {t}, committed {BUCKLING_TIME}"
    );
    assert_eq!(folds, FOLDS_X, "folds along x");
}
