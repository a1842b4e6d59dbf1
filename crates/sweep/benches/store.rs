//! Scale of the results store: `cargo bench -p epimorph-sweep --bench store
//! [-- RUNS PLAN_RUNS]`.
//!
//! On a synthetic results folder of RUNS finished runs (default 10⁴; each run
//! folder with its `params.json` and a done `status.json`, as a sweep leaves
//! it) it times `sweep merge`'s join (`write_summary`: every status read, the
//! table written) and the reading of the table back. On a plan of PLAN_RUNS
//! runs (default 10⁶) it times their expansion one at a time (what
//! `--dry-run` and a shard do) and the plan's check. Memory of the dry run:
//! `/usr/bin/time -v sweep PLAN --dry-run` (docs/performance-log.md).

use std::path::Path;
use std::time::Instant;

use epimorph_classify::store::Folder;
use epimorph_classify::store::status::{Outcome, Status};
use epimorph_sweep::executor::write_summary;
use epimorph_sweep::expand::runs;
use epimorph_sweep::plan::Plan;

/// A plan of `n` runs: a 100-value σ axis times n/100 replicas.
fn plan(n: usize) -> Plan {
    let sigma: Vec<String> = (0..100)
        .map(|i| format!("{:.3}", 0.005 * i as f64))
        .collect();
    let text = format!(
        "version = 1\nname = \"scale\"\nseed = 1\nreplicas = {}\n[scene]\nrows = 12\ncols = 12\nalpha_plus_beta = 2.0\ndt = 0.0003125\ndt_max = 0.01\nduration = 200.0\nt_end = 240.0\ncadence = 10.0\nstrain = {{ mode = \"uniaxial-x\", eps = 0.2775 }}\n[grid]\nsigma = [{}]\n",
        n.div_ceil(100),
        sigma.join(", ")
    );
    Plan::parse(&text, Path::new("scale.toml")).expect("a valid plan")
}

fn status() -> Status {
    Status {
        outcome: Outcome::Done,
        reason: None,
        failed_at: None,
        wall_s: 12.5,
        steps: 24000,
        t: 240.0,
        delta_z_apical: Some(0.41),
        energy: Some(212.0),
        max_volume_error: Some(1e-11),
        mean_height: Some(1.66),
        t1_merged: 120,
        t1_refused: 3,
        t1_reversed: Some(10),
        msd: None,
        d_eff: None,
        features: None,
        basal_features: None,
        label: None,
        phase: None,
        rewinds: Vec::new(),
    }
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let n_runs = args.first().copied().unwrap_or(10_000);
    let n_plan = args.get(1).copied().unwrap_or(1_000_000);

    let small = plan(n_runs);
    let dir = std::env::temp_dir().join(format!("epimorph-store-bench-{}", std::process::id()));
    let folder = Folder::new(&dir);
    let t = Instant::now();
    let status = status();
    // Each run's whole record: a 4 × 4 state at the status's time, a series.
    let mut params = epimorph_core::SimParams::new(2.0, 0.0);
    params.t_start = status.t;
    let sim =
        epimorph_core::Simulation::new(epimorph_core::honeycomb(4, 4, 2.0).unwrap(), params, 1)
            .unwrap();
    let state = serde_json::to_vec(&epimorph_core::state::SimState::of(&sim)).unwrap();
    for run in runs(&small) {
        let run = run.unwrap();
        let f = folder.run(&run.id);
        std::fs::create_dir_all(f.dir()).unwrap();
        std::fs::write(f.params(), serde_json::to_vec(&run).unwrap()).unwrap();
        std::fs::write(f.timeseries(), "t,energy\n240.0,1.0\n").unwrap();
        std::fs::write(f.final_state(), &state).unwrap();
        f.write_status(&status).unwrap();
    }
    let built = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let (tally, _) = write_summary(&small, &folder).unwrap();
    let merged = t.elapsed().as_secs_f64();
    assert_eq!(tally.done, small.run_count());
    let t = Instant::now();
    let rows = epimorph_classify::store::summary::read(&folder.summary()).unwrap();
    let read = t.elapsed().as_secs_f64();
    assert_eq!(rows.len(), small.run_count());
    std::fs::remove_dir_all(&dir).unwrap();
    println!(
        "{} finished runs: folder written in {built:.2} s; merge (every status read, summary.csv written) {merged:.2} s ({:.0} µs a run); summary.csv read back {read:.2} s",
        small.run_count(),
        1e6 * merged / small.run_count() as f64
    );

    let t = Instant::now();
    let big = plan(n_plan);
    let parsed = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let n = runs(&big).filter(|r| r.is_ok()).count();
    let expanded = t.elapsed().as_secs_f64();
    println!(
        "a plan of {n} runs: parsed and checked in {parsed:.2} s, expanded one run at a time in {expanded:.2} s ({:.2} µs a run)",
        1e6 * expanded / n as f64
    );
}
