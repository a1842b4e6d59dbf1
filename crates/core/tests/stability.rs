//! Long runs, behind `#[ignore]`: `make stability` runs them in release mode.

use epimorph_core::geometry::{cell_volumes, non_simple_faces};
use epimorph_core::observe::delta_z_apical;
use epimorph_core::state::SimState;
use epimorph_core::{SimParams, Simulation, Strain, honeycomb};

/// Where a failing long run leaves its last state that passed a health check, so
/// the failure can be replayed (`SimState::load(..).into_simulation()`).
const FAILURE_STATE: &str = "../../target/stability-last-good.state.json";

/// Panics with `what`, first saving `last_good` for replay.
fn fail(last_good: &SimState, what: String) -> ! {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(FAILURE_STATE);
    match last_good.save(&path) {
        Ok(()) => panic!(
            "{what}; last good state (t = {}) saved to {}",
            last_good.time,
            path.display()
        ),
        Err(e) => panic!("{what}; saving the last good state failed: {e}"),
    }
}

/// 16 × 16 cells at σ = 0.3, α+β = 2, β−α = 0.8, compressed uniaxially by 27.75 %
/// over T = 1000 and held to t = 3000: the mesh is topologically valid and no cell
/// inverted at every check (every 0.5 time units), and every cell volume within
/// 1e-6 of 1 after every step. Faces that fold over themselves (spikes) are
/// counted and reported. Result (third round): passes, 6000 checks, max
/// |V − 1| = 1e-10, 232 117 T1s; the two earlier failures were needle cells whose
/// lateral edges outgrew half the box (`results/stability-diagnosis.txt`).
#[test]
#[ignore = "long: about fifteen minutes in release mode; run with `make stability`"]
fn strongly_active_villus_regime_runs_for_thousands_of_time_units() {
    let mut params = SimParams::new(2.0, 0.8);
    params.sigma = 0.3;
    params.strain = Strain::PAPER_UNIAXIAL;
    let mut sim = Simulation::new(honeycomb(16, 16, 2.0).unwrap(), params, 2026).unwrap();
    let t_end = 3000.0;
    let mut worst: f64 = 0.0;
    let mut checks = 0u64;
    let mut most_non_simple = 0usize;
    let start = std::time::Instant::now();
    let mut last_good = SimState::of(&sim);
    while sim.time() < t_end {
        if let Err(e) = sim.step() {
            fail(&last_good, format!("step failed: {e}"));
        }
        let err = cell_volumes(&sim.tissue)
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max);
        worst = worst.max(err);
        if err > 1e-6 {
            fail(&last_good, format!("t = {}: |V − 1| = {err:e}", sim.time()));
        }
        if sim.tick.is_multiple_of(100) {
            if let Err(e) = sim.check_health() {
                fail(&last_good, format!("health check failed: {e}"));
            }
            last_good = SimState::of(&sim);
            most_non_simple = most_non_simple.max(non_simple_faces(&sim.tissue, sim.params.t1.l0));
            checks += 1;
        }
        if sim.tick.is_multiple_of(20_000) {
            eprintln!(
                "t = {:7.1}  δz_a = {:.3}  T1 merged {}  refused {}  rosettes now {}  non-simple faces now {} (most {most_non_simple})  max|V−1| so far {worst:.1e}  wall {:.0} s",
                sim.time(),
                delta_z_apical(&sim.tissue),
                sim.dynamics.t1_counts.merged,
                sim.dynamics.t1_counts.refused(),
                sim.tissue.rosettes.len(),
                non_simple_faces(&sim.tissue, sim.params.t1.l0),
                start.elapsed().as_secs_f64()
            );
        }
    }
    eprintln!(
        "done: t = {t_end}, {} steps, {checks} health checks passed, max |V − 1| = {worst:.1e}, at most {most_non_simple} non-simple faces at a check, T1s: {:?}",
        sim.tick, sim.dynamics.t1_counts
    );
}
