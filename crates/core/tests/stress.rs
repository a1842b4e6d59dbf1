//! Numerical stress tests, behind `#[ignore]`: `make stress` runs them in release
//! mode, one at a time, and keeps their tables in `results/stress.log`.
//!
//! Every run is checked throughout: each step restores the volumes to 1e-10 or
//! fails (the projection's own convergence check), non-finite positions fail the
//! step, and the health check (valid topology, no inverted cell) runs every 0.5
//! time units. A run therefore ends either valid at every check or with a
//! [`SimError`] that names the time and the fault: never a silent garbage state.

use std::time::Instant;

use epimorph_core::observe::delta_z_apical;
use epimorph_core::{Integrator, SimError, SimParams, Simulation, Strain, honeycomb};

/// How one stress run ended.
struct Outcome {
    /// Time reached (the failure time if it failed).
    t: f64,
    steps: u64,
    /// Largest |V − 1| after any step.
    max_volume_error: f64,
    t1s: u64,
    /// δz_a at the end: the morphology's amplitude, to compare across dt.
    delta_z: f64,
    failure: Option<SimError>,
    wall_s: f64,
}

impl Outcome {
    fn survived(&self) -> bool {
        self.failure.is_none()
    }

    fn row(&self, label: &str) -> String {
        format!(
            "{label}\t{}\t{:.1}\t{}\t{:.1e}\t{}\t{:.4}\t{:.1}",
            match &self.failure {
                None => "valid".to_string(),
                Some(e) => format!("FAILED: {e}"),
            },
            self.t,
            self.steps,
            self.max_volume_error,
            self.t1s,
            self.delta_z,
            self.wall_s
        )
    }
}

const HEADER: &str = "run\toutcome\tt\tsteps\tmax|V-1|\tT1s\tdelta_z_a\twall_s";

/// Runs a `rows × rows` patch to `t_end` with the checks of the module doc.
fn run(rows: usize, params: SimParams, t_end: f64, seed: u64) -> Outcome {
    let start = Instant::now();
    let check_every = ((0.5 / params.dt).round() as u64).max(1);
    let mut outcome = Outcome {
        t: 0.0,
        steps: 0,
        max_volume_error: 0.0,
        t1s: 0,
        delta_z: 0.0,
        failure: None,
        wall_s: 0.0,
    };
    let mut sim = match Simulation::new(
        honeycomb(rows, rows, params.alpha_plus_beta()).unwrap(),
        params,
        seed,
    ) {
        Ok(s) => s,
        Err(e) => {
            outcome.failure = Some(e);
            return outcome;
        }
    };
    while sim.time() < t_end - 0.5 * sim.params.dt {
        let checked = match sim.step() {
            Ok(stats) => {
                outcome.max_volume_error = outcome.max_volume_error.max(stats.max_error);
                if sim.tick % check_every == 0 {
                    sim.check_health()
                } else {
                    Ok(())
                }
            }
            Err(e) => Err(e),
        };
        if let Err(e) = checked {
            outcome.failure = Some(e);
            break;
        }
    }
    outcome.t = sim.time();
    outcome.steps = sim.tick;
    outcome.t1s = sim.dynamics.t1_counts.merged;
    outcome.delta_z = delta_z_apical(&sim.tissue);
    outcome.wall_s = start.elapsed().as_secs_f64();
    outcome
}

fn uniaxial(sigma: f64, beta_minus_alpha: f64, dt: f64) -> SimParams {
    let mut p = SimParams::new(2.0, beta_minus_alpha);
    p.sigma = sigma;
    p.dt = dt;
    p.strain = Strain::PAPER_UNIAXIAL;
    p
}

/// Asserts what every stress run must satisfy: survived with volumes within 1e-6,
/// or failed with a diagnostic that names its time.
fn assert_clean(label: &str, o: &Outcome) {
    match &o.failure {
        None => assert!(
            o.max_volume_error <= 1e-6,
            "{label}: |V − 1| reached {:e}",
            o.max_volume_error
        ),
        Some(e) => assert!(e.time().is_some(), "{label}: failure without a time: {e}"),
    }
}

/// One integrator at growing dt, on the solid compression (12 × 12, σ = 0,
/// β−α = 0.2, to t = 1000: buckling and folds) and on the active one (σ = 0.2,
/// β−α = 0.8, to t = 300: T1s and rosettes). Every run ends valid or fails
/// cleanly; the default dt is stable in both; the solid scene fails, with a
/// diagnostic, at the largest dt tried. The active scene stays valid far beyond
/// its accuracy limit, because junctions then shrink past the T1 threshold
/// within one step and no T1 happens: there the T1 count at the default dt must
/// match the finest dt's (within 10 %), and the table shows where it falls off.
fn dt_scan(integrator: Integrator) {
    let default_dt = SimParams::new(2.0, 0.0).dt;
    println!("\n# {integrator:?}, dt scan\n{HEADER}");
    for (scene, sigma, beta_minus_alpha, t_end, dts) in [
        (
            "solid",
            0.0,
            0.2,
            1000.0,
            &[0.005, 0.02, 0.08, 0.16, 0.32, 0.64, 1.28][..],
        ),
        (
            "active",
            0.2,
            0.8,
            300.0,
            &[0.0025, 0.005, 0.01, 0.02, 0.04, 0.08][..],
        ),
    ] {
        let mut largest_stable = None;
        let mut outcomes = Vec::new();
        for &dt in dts {
            let mut params = uniaxial(sigma, beta_minus_alpha, dt);
            params.integrator = integrator;
            let o = run(12, params, t_end, 7);
            let label = format!("{integrator:?} {scene} dt={dt}");
            println!("{}", o.row(&label));
            assert_clean(&label, &o);
            if o.survived() && largest_stable.is_none_or(|d| dt > d) {
                largest_stable = Some(dt);
            }
            outcomes.push((dt, o.survived(), o.t1s));
        }
        println!("{integrator:?} {scene}: largest stable dt = {largest_stable:?}");
        let default = outcomes.iter().find(|o| o.0 == default_dt).unwrap();
        assert!(default.1, "{scene}: the default dt {default_dt} failed");
        if sigma == 0.0 {
            assert!(
                !outcomes.last().unwrap().1,
                "{scene}: even dt = {} is stable: widen the scan",
                dts.last().unwrap()
            );
        } else {
            let (finest, at_default) = (outcomes[0].2 as f64, default.2 as f64);
            assert!(
                (at_default - finest).abs() <= 0.1 * finest,
                "{scene}: {at_default} T1s at dt = {default_dt} against {finest} at dt = {}",
                dts[0]
            );
        }
    }
}

#[test]
#[ignore = "long: a few minutes in release mode; run with `make stress`"]
fn euler_largest_stable_dt() {
    dt_scan(Integrator::Euler);
}

#[test]
#[ignore = "long: a few minutes in release mode; run with `make stress`"]
fn heun_largest_stable_dt() {
    dt_scan(Integrator::Heun);
}

/// Tension fluctuations far above σ* (paper: σ ≤ 0.3), 12 × 12, β−α = 0.8,
/// uniaxial compression, to t = 300: each run stays valid or fails cleanly.
#[test]
#[ignore = "long: a few minutes in release mode; run with `make stress`"]
fn strong_activity_up_to_sigma_one() {
    println!("\n# strong activity, dt = 0.005\n{HEADER}");
    for sigma in [0.3, 0.5, 0.75, 1.0] {
        let o = run(12, uniaxial(sigma, 0.8, 0.005), 300.0, 11);
        let label = format!("sigma={sigma}");
        println!("{}", o.row(&label));
        assert_clean(&label, &o);
    }
}

/// The smallest patch (4 × 4: 16 cells, box ≈ 4 × 3.5, so the minimum image is
/// tested hard) through the whole compression, solid and active; and the largest
/// (256 × 256: 65 536 cells) for a few steps. All must survive but the active
/// 4 × 4 patch, whose cells may outgrow half its box: it must then fail as
/// [`SimError::CellTooWide`], not with a garbage state.
#[test]
#[ignore = "long: a minute in release mode; run with `make stress`"]
fn tiny_and_large_patches() {
    println!("\n# patch sizes, dt = 0.005\n{HEADER}");
    for (label, rows, params, t_end) in [
        ("4x4 solid", 4, uniaxial(0.0, 0.2, 0.005), 1000.0),
        ("4x4 active", 4, uniaxial(0.3, 0.8, 0.005), 1000.0),
        ("256x256 solid", 256, uniaxial(0.0, 0.2, 0.005), 0.1),
        ("256x256 active", 256, uniaxial(0.2, 0.8, 0.005), 0.1),
    ] {
        let o = run(rows, params, t_end, 3);
        println!("{}", o.row(label));
        assert_clean(label, &o);
        match &o.failure {
            None => {}
            Some(SimError::CellTooWide { .. }) if label == "4x4 active" => {}
            Some(e) => panic!("{label}: {e}"),
        }
    }
}

/// 10⁴ time units without strain, 12 × 12: the paper's Fig. 5b case (α+β = 3,
/// β−α = 2.4, σ = 0: previllous bumps by t = 10 000) and its Fig. 5d case run
/// long (α+β = 2, β−α = 0.8, σ = 0.2), valid at every check.
#[test]
#[ignore = "long: about half an hour in release mode; run with `make stress`"]
fn long_runs_of_ten_thousand_time_units() {
    println!("\n# long runs, no strain, dt = 0.005\n{HEADER}");
    let mut fig5b = SimParams::new(3.0, 2.4);
    fig5b.sigma = 0.0;
    let mut fig5d = SimParams::new(2.0, 0.8);
    fig5d.sigma = 0.2;
    for (label, params) in [("fig5b-like", fig5b), ("fig5d-like", fig5d)] {
        let o = run(12, params, 10_000.0, 5);
        println!("{}", o.row(label));
        assert!(o.survived(), "{label}: {}", o.row(label));
        assert_clean(label, &o);
    }
}
