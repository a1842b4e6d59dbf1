//! Threads inside a run change its speed, not its bits.

use epimorph_core::state::SimState;
use epimorph_core::{SimParams, Simulation, Strain, honeycomb};

/// An active, compressed 24 × 24 run (3 blocks of cells, 7 of junctions) with
/// step control, far enough for T1s, on `threads` threads (1: no pool at all).
fn run(threads: usize) -> Simulation {
    let mut params = SimParams::new(2.0, 0.8);
    params.sigma = 0.3;
    params.dt = 0.0025;
    params.dt_max = Some(0.01);
    params.strain = Strain::UniaxialX {
        eps: 0.2,
        duration: 20.0,
    };
    let mut sim = Simulation::new(honeycomb(24, 24, 2.0).unwrap(), params, 31).unwrap();
    let go = |sim: &mut Simulation| sim.run_until(1.5).unwrap();
    if threads == 1 {
        go(&mut sim);
    } else {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| go(&mut sim));
    }
    sim
}

#[test]
fn a_run_is_bit_identical_on_one_two_and_three_threads() {
    let serial = run(1);
    assert!(
        serial.dynamics.t1_counts.merged > 0,
        "the run has T1s, so their projections are exercised too"
    );
    let reference = SimState::of(&serial);
    for threads in [2, 3] {
        let parallel = run(threads);
        assert_eq!(parallel.tick, serial.tick);
        assert!(
            SimState::of(&parallel) == reference,
            "{threads} threads: the state differs"
        );
    }
}
