//! Literal run ids and seeds of a few plans, pinned: a change of the plan or
//! parameter types, of their serialisation or of the hashing that would
//! silently re-key every committed result (and so orphan it) fails here. A
//! change that must re-key (a new run format) updates these values and says
//! so in its commit.

use std::path::Path;

use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;

/// (σ, β−α, run id, seed) of every run of `plan`, in expansion order.
fn keys(plan: &str) -> Vec<(f64, f64, String, u64)> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../sweeps")
        .join(plan);
    let plan = Plan::load(&path).unwrap_or_else(|e| panic!("{e}"));
    expand(&plan)
        .unwrap()
        .into_iter()
        .map(|r| (r.params.sigma, r.beta_minus_alpha, r.id, r.seed))
        .collect()
}

#[test]
fn the_quickstarts_runs_keep_their_ids_and_seeds() {
    let mut got = keys("quickstart.toml");
    got.sort_by(|a, b| a.2.cmp(&b.2));
    let want = [
        (0.25, 0.8, "0e9f4aec4f51bc7f", 4400690560900581913),
        (0.0, 0.0, "5a26151a59dcdb7f", 9088672860259343678),
        (0.0, 0.8, "a4be24ebfc8d872d", 5434186686345180052),
        (0.25, 0.0, "d5499c40bb5d020c", 2193468840686391308),
    ];
    let want: Vec<(f64, f64, String, u64)> = want
        .iter()
        .map(|&(s, b, id, seed)| (s, b, id.to_string(), seed))
        .collect();
    assert_eq!(got, want);
}
