//! Step cost of the model: `cargo bench -p epimorph-core --bench step [-- SIZES…]`.
//!
//! For each patch size (rows = cols) it runs a uniaxially compressed, noisy tissue
//! for a fixed number of steps and reports the cost of a whole step and of its
//! energy-gradient stage in ns per vertex per step (a vertex = one network vertex,
//! which carries an apical and a basal position), and the cost of one volume
//! Jacobian (volumes and gradients) and of the volumes alone, each computed
//! afresh at the run's last positions. The rest of a step is the volume
//! projection (Newton + conjugate gradients) and the box update.
//!
//! A second table breaks the step into its stages ([`StageTimings`]) for this
//! solid scene and for an active one (σ = 0.2, β−α = 0.8, dt = 0.005, the same
//! strain), in ns per vertex per step: stages a scene does not need stay at ~0.
//! The same two scenes under step control (the figure plans' settings: tick
//! 0.00125 and steps up to 0.08 at σ = 0, tick 0.0003125 and steps up to 0.01
//! when active) add the mean step and the wall time per unit of simulated time.
//!
//! `-- --threads N …` runs the whole bench on N threads inside each run (the
//! results are bit-identical to one thread's; see `epimorph_core::par`).
//!
//! `-- --volume-tolerance X …` sets the volume projection's tolerance (default
//! 1e-10) in every scene.
//!
//! `-- --steps N …` times N steps at every size (default: about 2 s of work
//! each, at least 20), after `--warmup W` untimed ones (default 0): a fresh
//! honeycomb's first steps relax its initial noise and cost more, so sizes
//! are compared fairly at equal step counts.
//!
//! `-- --repeat K …` times the whole step K times in turn (K blocks of the
//! timed steps, one after another on the same run) and reports the median and
//! the fastest and slowest block: on a shared virtual machine one block can be
//! 20–30 % off another, so a single number says little.
//!
//! `-- --state FILE [STEPS]` instead times STEPS (default 200) steps continuing a
//! saved run state (a sweep's `checkpoint.state.json`), with the same stage
//! breakdown: a developed active tissue has many more T1s per step than one
//! that starts from a honeycomb. With it, `--for T` runs T time units instead
//! of a number of steps, `--fixed-step` drops the state's step control (every
//! step one tick) and `--rosette-timing exact|nearest-step-end` sets when
//! controlled steps resolve rosettes; the T1s of the timed stretch are
//! reported (merged, of them undoing a fresh T1, and the rest).

use std::time::Instant;

use epimorph_core::constraint::VolumeJacobian;
use epimorph_core::energy::Gradient;
use epimorph_core::geometry::cell_volumes_into;
use epimorph_core::{SimParams, Simulation, StageTimings, Strain, honeycomb};

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let mut take = |flag: &str| -> Option<String> {
        let i = args.iter().position(|a| a == flag)?;
        let value = args.get(i + 1).cloned();
        args.drain(i..(i + 2).min(args.len()));
        Some(value.unwrap_or_else(|| panic!("{flag} needs a value")))
    };
    let threads: usize = take("--threads").map_or(1, |n| n.parse().expect("--threads N"));
    let tolerance: Option<f64> =
        take("--volume-tolerance").map(|x| x.parse().expect("--volume-tolerance X"));
    let counts = Counts {
        steps: take("--steps").map(|n| n.parse().expect("--steps N")),
        warmup: take("--warmup").map_or(0, |n| n.parse().expect("--warmup W")),
        repeat: take("--repeat").map_or(1, |n| n.parse().expect("--repeat K")),
    };
    assert!(counts.repeat >= 1, "--repeat K: K must be at least 1");
    println!("threads in the run: {threads}");
    if let Some(x) = tolerance {
        println!("volume tolerance: {x:e}");
    }
    if threads > 1 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool")
            .install(|| bench(&args, tolerance, counts));
    } else {
        bench(&args, tolerance, counts);
    }
}

/// Timed steps per size (`None`: about 2 s of work) after `warmup` untimed ones,
/// in `repeat` blocks.
#[derive(Clone, Copy)]
struct Counts {
    steps: Option<u64>,
    warmup: u64,
    repeat: usize,
}

impl Counts {
    fn timed(&self, nv: usize) -> u64 {
        self.steps
            .unwrap_or((4_000_000 / nv as u64).clamp(20, 20_000))
    }
}

fn bench(args: &[String], tolerance: Option<f64>, counts: Counts) {
    let tolerance = |p: &mut SimParams| {
        if let Some(x) = tolerance {
            p.volume_tolerance = x;
        }
    };
    if let Some(i) = args.iter().position(|a| a == "--state") {
        let path = args.get(i + 1).expect("--state needs a file");
        let steps = args.get(i + 2).and_then(|s| s.parse().ok()).unwrap_or(200);
        let flag = |name: &str| args.iter().position(|a| a == name).map(|k| args.get(k + 1));
        let stretch = match flag("--for") {
            Some(t) => Stretch::Time(t.and_then(|t| t.parse().ok()).expect("--for T")),
            None => Stretch::Steps(steps),
        };
        let fixed = args.iter().any(|a| a == "--fixed-step");
        let timing = flag("--rosette-timing").map(|v| {
            let v = v.expect("--rosette-timing exact|nearest-step-end");
            serde_json::from_value(serde_json::Value::String(v.clone()))
                .expect("--rosette-timing exact|nearest-step-end")
        });
        let adjust = |p: &mut SimParams| {
            tolerance(p);
            if fixed {
                p.dt_max = None;
            }
            if let Some(t) = timing {
                p.t1.timing = t;
            }
        };
        return from_state(std::path::Path::new(path), stretch, adjust);
    }
    let sizes: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let sizes = if sizes.is_empty() {
        vec![16, 32, 64]
    } else {
        sizes
    };
    println!(
        "cells\tvertices\tsteps\tstep_ns_per_vertex\tfastest\tslowest\tenergy_ns_per_vertex\tjacobian_ns_per_vertex\tvolumes_ns_per_vertex\tnewton_per_step\tcg_per_step\tforce_cg_per_step"
    );
    for &n in &sizes {
        let mut params = SimParams::new(2.0, 0.0);
        params.dt = 0.01;
        params.strain = Strain::PAPER_UNIAXIAL;
        tolerance(&mut params);
        let mut sim = Simulation::new(honeycomb(n, n, 2.0).unwrap(), params, 1).unwrap();
        let nv = sim.tissue.n_vertices();
        timed_steps(&mut sim, counts.warmup);
        let steps = counts.timed(nv) as usize;
        let (mut newton, mut cg, mut force_cg) = (0, 0, 0);
        let mut blocks: Vec<f64> = (0..counts.repeat)
            .map(|_| {
                let start = Instant::now();
                let (n, c, f) = timed_steps(&mut sim, steps as u64);
                newton += n;
                cg += c;
                force_cg += f;
                start.elapsed().as_secs_f64() * 1e9 / (steps * nv) as f64
            })
            .collect();
        blocks.sort_by(f64::total_cmp);
        let step_ns = median(&blocks);
        let (fastest, slowest) = (blocks[0], blocks[blocks.len() - 1]);
        let all_steps = steps * counts.repeat;
        let mut g = Gradient::zeros(nv);
        let start = Instant::now();
        for _ in 0..steps {
            sim.energy().gradient(&sim.tissue, &mut g);
        }
        let energy_ns = start.elapsed().as_secs_f64() * 1e9 / (steps * nv) as f64;
        // The volume Jacobian (volumes and their gradients) and the volumes
        // alone, each computed afresh at the same positions.
        let mut jacobian = VolumeJacobian::default();
        let start = Instant::now();
        for _ in 0..steps {
            jacobian.compute(&sim.tissue, false);
        }
        let jacobian_ns = start.elapsed().as_secs_f64() * 1e9 / (steps * nv) as f64;
        let mut volumes = Vec::new();
        let start = Instant::now();
        for _ in 0..steps {
            cell_volumes_into(&sim.tissue, &mut volumes);
        }
        let volumes_ns = start.elapsed().as_secs_f64() * 1e9 / (steps * nv) as f64;
        println!(
            "{}\t{nv}\t{all_steps}\t{step_ns:.0}\t{fastest:.0}\t{slowest:.0}\t{energy_ns:.0}\t{jacobian_ns:.0}\t{volumes_ns:.0}\t{:.2}\t{:.2}\t{:.2}",
            n * n,
            newton as f64 / all_steps as f64,
            cg as f64 / all_steps as f64,
            force_cg as f64 / all_steps as f64
        );
    }
    println!(
        "\nscene\tcells\tsteps\t{}\tnewton_per_step\tcg_per_step\tforce_cg_per_step\tmean_dt\tms_per_time_unit\t(stages in ns per vertex per step)",
        stage_names()
    );
    for n in &sizes {
        for (scene, sigma, beta_minus_alpha, dt, dt_max) in [
            ("solid", 0.0, 0.0, 0.01, None),
            ("active", 0.2, 0.8, 0.005, None),
            ("solid-controlled", 0.0, 0.0, 0.00125, Some(0.08)),
            ("active-controlled", 0.2, 0.8, 0.0003125, Some(0.01)),
        ] {
            let mut params = SimParams::new(2.0, beta_minus_alpha);
            params.dt = dt;
            params.dt_max = dt_max;
            params.sigma = sigma;
            params.strain = Strain::PAPER_UNIAXIAL;
            tolerance(&mut params);
            let mut sim = Simulation::new(honeycomb(*n, *n, 2.0).unwrap(), params, 1).unwrap();
            let nv = sim.tissue.n_vertices();
            timed_steps(&mut sim, counts.warmup);
            let steps = counts.timed(nv);
            sim.timings = Some(StageTimings::default());
            let t0 = sim.time();
            let start = Instant::now();
            let iterations = timed_steps(&mut sim, steps);
            report(scene, n * n, &sim, iterations, start, t0);
        }
    }
}

/// The median of sorted values.
fn median(sorted: &[f64]) -> f64 {
    let m = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[m]
    } else {
        0.5 * (sorted[m - 1] + sorted[m])
    }
}

/// The stages' names, tab-separated, for a table header.
fn stage_names() -> String {
    let names: Vec<&str> = StageTimings::default()
        .stages()
        .iter()
        .map(|s| s.0)
        .collect();
    names.join("\t")
}

/// The Newton (chord) corrections, the projections' CG iterations and the
/// force projections' CG iterations of a stretch of steps.
type Iterations = (usize, usize, usize);

/// Takes `steps` steps; returns the iterations they needed.
fn timed_steps(sim: &mut Simulation, steps: u64) -> Iterations {
    let mut taken = 0;
    steps_while(sim, u64::MAX, |_| {
        taken += 1;
        taken <= steps
    })
}

/// Steps, none past step index `limit`, while `more` says so; returns the
/// iterations they needed.
fn steps_while(
    sim: &mut Simulation,
    limit: u64,
    mut more: impl FnMut(&Simulation) -> bool,
) -> Iterations {
    let (mut newton, mut cg, mut force_cg) = (0, 0, 0);
    while more(sim) {
        let s = sim.step_within(limit).unwrap();
        newton += s.newton_iterations;
        cg += s.cg_iterations;
        force_cg += s.force_cg_iterations;
    }
    (newton, cg, force_cg)
}

/// Prints one row of the stage table for a run timed since `start` (at time `t0`).
fn report(
    scene: &str,
    cells: usize,
    sim: &Simulation,
    (newton, cg, force_cg): Iterations,
    start: Instant,
    t0: f64,
) {
    let wall = start.elapsed().as_secs_f64();
    let simulated = sim.time() - t0;
    let t = sim.timings.unwrap();
    let nv = sim.tissue.n_vertices();
    let per = |x: f64| x * 1e9 / (t.steps as f64 * nv as f64);
    let cols: Vec<String> = t
        .stages()
        .iter()
        .map(|s| format!("{:.0}", per(s.1)))
        .collect();
    let steps = t.steps as f64;
    println!(
        "{scene}\t{cells}\t{}\t{}\t{:.2}\t{:.2}\t{:.2}\t{:.4}\t{:.1}",
        t.steps,
        cols.join("\t"),
        newton as f64 / steps,
        cg as f64 / steps,
        force_cg as f64 / steps,
        simulated / steps,
        wall * 1e3 / simulated
    );
}

/// How long to continue a saved state: a number of steps, or of time units.
enum Stretch {
    Steps(u64),
    Time(f64),
}

/// The stage table for a stretch of steps from a saved run state.
fn from_state(path: &std::path::Path, stretch: Stretch, adjust: impl Fn(&mut SimParams)) {
    let mut state = epimorph_core::state::SimState::load(path).unwrap();
    adjust(&mut state.params);
    let t_state = state.time;
    let mut sim = state.into_simulation().unwrap();
    println!(
        "# {} at t = {t_state}\nscene\tcells\tsteps\t{}\tnewton_per_step\tcg_per_step\tforce_cg_per_step\tmean_dt\tms_per_time_unit",
        path.display(),
        stage_names()
    );
    sim.timings = Some(StageTimings::default());
    let before = sim.dynamics.t1_counts;
    let t0 = sim.time();
    let start = Instant::now();
    let iterations = match stretch {
        Stretch::Steps(steps) => timed_steps(&mut sim, steps),
        Stretch::Time(duration) => {
            let end = sim.tick_at(t0 + duration);
            steps_while(&mut sim, end, |sim| sim.tick < end)
        }
    };
    let after = sim.dynamics.t1_counts;
    report("state", sim.tissue.n_cells(), &sim, iterations, start, t0);
    let reversed = after.reversed - before.reversed;
    let merged = after.merged - before.merged;
    println!(
        "# T1s in the timed stretch (t = {t0} to {}): {merged} merged, {} resolved, {reversed} of them undoing a fresh T1, {} others",
        sim.time(),
        after.resolved - before.resolved,
        merged - reversed,
    );
}
