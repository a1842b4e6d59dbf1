//! Tension fluctuations, T1 transitions and the solid–fluid transition.

mod common;

use common::{max_gradient_error, perturbed_mesh, shorten_junction};
use epimorph_core::constraint::{Projector, VolumeConstraint};
use epimorph_core::energy::{AreaPenalty, Gradient};
use epimorph_core::geometry::cell_volumes;
use epimorph_core::state::SimState;
use epimorph_core::topology::{RosetteTiming, merge_junction, split_rosette};
use epimorph_core::{
    Energy, Integrator, Layer, SimParams, Simulation, Strain, Tissue, V3, honeycomb,
};

fn neighbours(t: &Tissue, a: u32, b: u32) -> bool {
    t.live_junctions()
        .any(|(_, j)| j.cells.contains(&a) && j.cells.contains(&b))
}

fn check_volumes_and_gradient(t: &mut Tissue, what: &str) {
    Projector::default()
        .project(t, &VolumeConstraint::default())
        .unwrap();
    for v in cell_volumes(t) {
        assert!((v - 1.0).abs() <= 1e-9, "{what}: volume {v}");
    }
    t.validate().unwrap();
    let energy = Energy::new(0.6, 1.4, Layer::BOTH.map(|f| AreaPenalty::paper(f, 2.0)));
    let mut g = Gradient::zeros(t.n_vertices());
    energy.gradient(t, &mut g);
    let err = max_gradient_error(&|x| energy.total(x), &g, t);
    assert!(err <= 1e-6, "{what}: relative gradient error {err:e}");
    let net = g.sum().norm();
    assert!(
        net <= 1e-12 * g.iter().map(|x| x.norm()).sum::<f64>(),
        "{what}: net force {net}"
    );
}

#[test]
fn hand_built_t1_exchanges_neighbours_with_invariants_intact() {
    let mut t = perturbed_mesh(6, 6, 2.0, 0.03, 21);
    // Make one junction short by pulling its ends together on both layers.
    let k = 50;
    shorten_junction(&mut t, k, 0.008);
    check_volumes_and_gradient(&mut t, "short junction");
    let [c0, c1] = t.junctions[k].cells;

    let r = merge_junction(&mut t, k, 0).unwrap();
    let [_, _, cu, cv] = r.cells;
    assert!(!neighbours(&t, c0, c1) && !neighbours(&t, cu, cv));
    check_volumes_and_gradient(&mut t, "rosette");

    split_rosette(&mut t, 0, 0.0005);
    assert!(!neighbours(&t, c0, c1), "c0 and c1 are still neighbours");
    assert!(
        neighbours(&t, cu, cv),
        "cu and cv did not become neighbours"
    );
    check_volumes_and_gradient(&mut t, "after the T1");
}

#[test]
fn a_contracting_junction_goes_through_a_t1_in_the_dynamics() {
    let mut params = SimParams::new(2.0, 0.0);
    params.initial_noise = 0.01;
    // σ > 0 switches the active forces on; the tiny σ keeps the fluctuations out
    // of the way of the one strongly contracting junction set by hand.
    params.sigma = 1e-9;
    params.tau_m = 1e9;
    let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 2).unwrap();
    let k = 33;
    let [c0, c1] = sim.tissue.junctions[k].cells;
    // About 2σ at σ = 0.3: slow enough per step that the junction cannot jump
    // past l0 in one step.
    sim.dynamics.tensions[k] = 0.6;
    let mut saw_rosette = false;
    while sim.dynamics.t1_counts.resolved == 0 {
        sim.step().unwrap();
        sim.check_health().unwrap();
        sim.tissue.validate().unwrap();
        saw_rosette |= !sim.tissue.rosettes.is_empty();
        let err = cell_volumes(&sim.tissue)
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max);
        assert!(err <= 1e-6, "|V − 1| = {err:e}");
        assert!(sim.time() < 20.0, "no T1 by t = 20");
    }
    assert!(saw_rosette);
    assert_eq!(sim.dynamics.t1_counts.merged, 1);
    assert!(!neighbours(&sim.tissue, c0, c1));
    // The new junction draws a fresh tension from N(0, σ).
    assert!(sim.dynamics.tensions[k].abs() < 1e-7);
}

#[test]
fn active_force_matches_finite_differences_of_the_line_energy() {
    let t = perturbed_mesh(4, 6, 2.0, 0.04, 8);
    let gamma: Vec<f64> = (0..t.junctions.len())
        .map(|k| ((k * 7) % 11) as f64 / 10.0 - 0.5)
        .collect();
    let mut g = Gradient::zeros(t.n_vertices());
    epimorph_core::active::add_line_gradient(&t, &gamma, &mut g);
    let err = max_gradient_error(&|x| epimorph_core::active::line_energy(x, &gamma), &g, &t);
    assert!(err <= 1e-6, "relative gradient error {err:e}");
}

#[test]
fn active_run_with_t1s_resumes_bit_identically() {
    for integrator in [Integrator::Euler, Integrator::Heun] {
        for control in [None, Some((0.0025, 0.02))] {
            active_run_resumes_bit_identically(integrator, control);
        }
    }
}

/// `control`: the tick and the longest step of step control.
fn active_run_resumes_bit_identically(integrator: Integrator, control: Option<(f64, f64)>) {
    let mut params = SimParams::new(2.0, 0.8);
    params.sigma = 0.4;
    params.integrator = integrator;
    if let Some((dt, dt_max)) = control {
        params.dt = dt;
        params.dt_max = Some(dt_max);
    }
    params.strain = Strain::UniaxialX {
        eps: 0.1,
        duration: 10.0,
    };
    let start = honeycomb(6, 6, 2.0).unwrap();
    let mut straight = Simulation::new(start.clone(), params.clone(), 5).unwrap();
    straight.start_msd();
    // Controlled steps end at every time a run is asked to reach (as a sweep's
    // observations), so both runs stop at t = 3.
    straight.run_until(3.0).unwrap();
    straight.run_until(8.0).unwrap();
    assert!(
        straight.dynamics.t1_counts.merged > 0,
        "{integrator:?}: the run must exercise T1s"
    );
    if control.is_some() {
        assert!(
            2 * straight.steps_taken() < straight.tick,
            "{integrator:?}: step control must take long steps"
        );
    }

    let mut first = Simulation::new(start, params, 5).unwrap();
    first.start_msd();
    first.run_until(3.0).unwrap();
    let dir = std::env::temp_dir().join(format!("epimorph-active-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mid.state.json");
    SimState::of(&first).save(&path).unwrap();
    let mut second = SimState::load(&path).unwrap().into_simulation().unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    second.run_until(8.0).unwrap();

    assert_eq!(SimState::of(&second), SimState::of(&straight));
    let bits = |v: &[V3]| -> Vec<u64> {
        v.iter()
            .flat_map(|p| p.iter().map(|x| x.to_bits()))
            .collect()
    };
    assert_eq!(bits(&second.tissue.apical), bits(&straight.tissue.apical));
    assert_eq!(second.msd().unwrap(), straight.msd().unwrap());
}

#[test]
fn zero_sigma_draws_nothing_and_applies_no_active_force() {
    let params = SimParams::new(2.0, 0.0);
    let mut sim = Simulation::new(honeycomb(4, 4, 2.0).unwrap(), params, 3).unwrap();
    let (rng_a, rng_b) = (
        sim.dynamics.tension_rng.clone(),
        sim.dynamics.t1_rng.clone(),
    );
    sim.dynamics.tensions[3] = 5.0; // would dominate the motion if it were applied
    let mut reference =
        Simulation::new(honeycomb(4, 4, 2.0).unwrap(), SimParams::new(2.0, 0.0), 3).unwrap();
    sim.run_until(1.0).unwrap();
    reference.run_until(1.0).unwrap();
    assert_eq!(sim.tissue, reference.tissue);
    assert_eq!(
        (sim.dynamics.tension_rng, sim.dynamics.t1_rng),
        (rng_a, rng_b)
    );
}

/// D_eff = MSD/(4t) of the pinned-basal protocol at α = β, 8 × 8 cells (warm-up
/// of 100, measurement over 100 time units), and the
/// MSD ratio between t and t/2 (2 for diffusion, 1 for a solid's plateau).
fn pinned_run(sigma: f64, seed: u64) -> (f64, f64, u64) {
    let mut params = SimParams::new(2.0, 0.0);
    params.pinned_basal = true;
    params.sigma = sigma;
    params.t_start = -100.0;
    let mut sim = Simulation::new(honeycomb(8, 8, 2.0).unwrap(), params, seed).unwrap();
    sim.run_until(0.0).unwrap();
    sim.start_msd();
    let merged0 = sim.dynamics.t1_counts.merged;
    sim.run_until(50.0).unwrap();
    let (_, half) = sim.msd().unwrap();
    sim.run_until(100.0).unwrap();
    let (t, full) = sim.msd().unwrap();
    sim.check_health().unwrap();
    sim.tissue.validate().unwrap();
    (
        full / (4.0 * t),
        full / half,
        sim.dynamics.t1_counts.merged - merged0,
    )
}

#[test]
fn weak_activity_is_solid_and_strong_activity_fluid() {
    let (d_solid, ratio_solid, t1_solid) = pinned_run(0.10, 1);
    let (d_fluid, ratio_fluid, t1_fluid) = pinned_run(0.25, 1);
    // Solid: the MSD has reached its plateau, so D_eff is no more than the plateau
    // over 4t, and far below the fluid's.
    assert!(
        ratio_solid < 1.3,
        "σ = 0.10: MSD still growing ×{ratio_solid}"
    );
    assert!(d_solid < 1e-4, "σ = 0.10: D_eff = {d_solid:e}");
    // Fluid: diffusive growth (×2 in the mean; 64 strongly correlated cells
    // scatter it by about a quarter) and a D_eff two orders of magnitude larger.
    assert!(ratio_fluid > 1.3, "σ = 0.25: MSD grows only ×{ratio_fluid}");
    assert!(
        d_fluid > 1e-3 && d_fluid > 100.0 * d_solid,
        "σ = 0.25: D_eff = {d_fluid:e}"
    );
    assert!(
        t1_fluid > t1_solid + 100,
        "T1 counts {t1_solid} (σ = 0.10) vs {t1_fluid} (σ = 0.25)"
    );
}

/// A strongly contracting junction under long steps: at a fixed dt of 0.08 it
/// shrinks through the whole T1 window within one step and its T1 is lost; under
/// step control with the same longest step it is caught, in far fewer steps than
/// at the fine dt throughout.
#[test]
fn step_control_catches_a_t1_that_long_fixed_steps_skip() {
    let run = |dt: f64, dt_max: Option<f64>| {
        let mut params = SimParams::new(2.0, 0.0);
        params.initial_noise = 0.01;
        params.sigma = 1e-9;
        params.tau_m = 1e9;
        params.dt = dt;
        params.dt_max = dt_max;
        let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 2).unwrap();
        sim.dynamics.tensions[33] = 2.0;
        sim.run_until(3.0).unwrap();
        sim.check_health().unwrap();
        (sim.dynamics.t1_counts.merged, sim.steps_taken(), sim.tick)
    };
    let fine = run(0.005, None);
    let fixed = run(0.08, None);
    let controlled = run(0.005, Some(0.08));
    assert!(fine.0 >= 1, "the fine run has no T1");
    assert_eq!(fixed.0, 0, "the long fixed steps caught the T1");
    assert_eq!(controlled.0, fine.0);
    assert_eq!(controlled.2, fine.2, "both end at the same tick");
    assert!(4 * controlled.1 < fine.1, "{controlled:?} against {fine:?}");
}

/// The junction a T1 creates is 0.001 long; with a contractile fresh tension
/// it shrinks back through zero within a long step. Under step control with
/// steps up to 0.08 its shrinking is seen and merged again (a T1 undone,
/// `T1Counts::reversed`), while the steps away from any T1 stay long.
#[test]
fn step_control_sees_a_fresh_junction_shrink_back() {
    let mut params = SimParams::new(2.0, 0.0);
    params.initial_noise = 0.01;
    params.sigma = 1e-9;
    params.tau_m = 1e9;
    params.dt = 0.00125;
    params.dt_max = Some(0.08);
    let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 2).unwrap();
    let k = 33;
    sim.dynamics.tensions[k] = 2.0;
    while sim.dynamics.t1_counts.resolved == 0 {
        sim.step().unwrap();
        assert!(sim.time() < 5.0, "no T1 by t = 5");
    }
    assert_eq!(sim.dynamics.t1_counts.reversed, 0);
    // The fresh junction takes the slot of the one that collapsed.
    assert!(!sim.tissue.junctions[k].is_collapsed());
    sim.dynamics.tensions[k] = 3.0;
    let t = sim.time();
    while sim.dynamics.t1_counts.reversed == 0 {
        sim.step().unwrap();
        sim.check_health().unwrap();
        assert!(
            sim.time() < t + 1.0,
            "the fresh junction was not seen to shrink"
        );
    }
    assert_eq!(sim.dynamics.t1_counts.merged, 2);
    sim.run_until(sim.time() + 2.0).unwrap();
    assert!(
        20 * sim.steps_taken() < sim.tick,
        "{} steps for {} ticks",
        sim.steps_taken(),
        sim.tick
    );
}

/// Rosette timing under step control: `Exact` cuts steps to end on every
/// resolution (each rosette resolves at its due tick), `NearestStepEnd` does
/// not (each resolves less than the step that resolved it away from its due
/// tick, some early and some late, in fewer steps); without step control both
/// are the same run, bit for bit.
#[test]
fn rosettes_resolve_on_time_or_at_the_nearest_step_end() {
    let params = |timing: RosetteTiming, control: bool| {
        let mut p = SimParams::new(2.0, 0.8);
        p.sigma = 0.4;
        p.t1.timing = timing;
        if control {
            p.dt = 0.0003125;
            p.dt_max = Some(0.01);
        }
        p
    };
    // (worst |resolution tick − due tick| in steps of the resolving step,
    // rosettes resolved, of them early, late, steps taken), and the end state.
    let run = |timing: RosetteTiming, control: bool| {
        let mut sim =
            Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params(timing, control), 3).unwrap();
        let (mut worst, mut resolved, mut early, mut late) = (0.0_f64, 0, 0, 0);
        while sim.time() < 4.0 {
            let (before, due): (u64, Vec<(u32, u64)>) = (
                sim.tick,
                sim.tissue
                    .rosettes
                    .iter()
                    .map(|r| (r.vertex, r.resolve_step))
                    .collect(),
            );
            sim.step().unwrap();
            let ticks = sim.tick - before;
            for (vertex, at) in due {
                if !sim.tissue.rosettes.iter().any(|r| r.vertex == vertex) {
                    let off = sim.tick as f64 - at as f64;
                    resolved += 1;
                    early += usize::from(off < 0.0);
                    late += usize::from(off > 0.0);
                    worst = worst.max(off.abs() / ticks as f64);
                }
            }
        }
        (
            (worst, resolved, early, late, sim.steps_taken()),
            SimState::of(&sim),
        )
    };
    let (exact, _) = run(RosetteTiming::Exact, true);
    let (near, _) = run(RosetteTiming::NearestStepEnd, true);
    assert!(
        exact.1 > 10 && near.1 > 10,
        "too few T1s: {exact:?}, {near:?}"
    );
    assert_eq!((exact.0, exact.2, exact.3), (0.0, 0, 0), "exact: {exact:?}");
    assert!(
        near.2 > 0 && near.3 > 0,
        "nearest step end: {near:?}, some early and some late"
    );
    assert!(near.0 < 1.0, "off by {} steps", near.0);
    assert!(near.4 < exact.4, "{near:?} vs {exact:?}");
    let (_, fixed_exact) = run(RosetteTiming::Exact, false);
    let (_, mut fixed_near) = run(RosetteTiming::NearestStepEnd, false);
    fixed_near.params.t1.timing = RosetteTiming::Exact;
    assert_eq!(fixed_near, fixed_exact);
}
