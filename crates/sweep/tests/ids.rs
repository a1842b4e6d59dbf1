//! Run ids and seeds: stable under expansion, and the committed results are
//! the runs their plans expand to.

mod common;

use epimorph_core::topology::RosetteTiming;
use std::path::Path;

use epimorph_sweep::expand::expand;
use epimorph_sweep::plan::Plan;

use common::*;

/// The ids of committed results are those their plans expand to today: a
/// change of the id or seed function (or of the one-at-a-time expansion)
/// would orphan every results folder.
#[test]
fn committed_results_are_the_runs_their_plans_expand_to() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
    for name in ["quickstart_replicas", "fig5a", "sigma_star_8", "fig2c"] {
        let folder = epimorph_classify::store::Folder::new(results.join(name));
        let plan = Plan::load(&folder.plan()).unwrap();
        let runs = expand(&plan).unwrap();
        assert_eq!(runs.len(), plan.run_count(), "{name}");
        let one_at_a_time: Vec<_> = epimorph_sweep::expand::runs(&plan)
            .map(Result::unwrap)
            .collect();
        assert_eq!(one_at_a_time, runs, "{name}");
        // Run folders where they are kept, else the table's rows.
        let mut committed = folder.run_ids();
        if committed.is_empty() {
            let rows = epimorph_classify::store::summary::read(&folder.summary()).unwrap();
            committed = rows.into_iter().map(|r| r.run.run_id).collect();
        }
        assert_eq!(committed.len(), runs.len(), "{name}");
        for r in &runs {
            assert!(
                committed.contains(&r.id),
                "{name}: run {} is not committed",
                r.id
            );
        }
    }
}

#[test]
fn expansion_ids_and_seeds_are_stable() {
    let dir = scratch("expand");
    let path = write_plan(&dir, TINY);
    let plan = Plan::load(&path).unwrap();
    let runs = expand(&plan).unwrap();
    assert_eq!(runs.len(), 4);
    let ids: std::collections::BTreeSet<_> = runs.iter().map(|r| r.id.clone()).collect();
    let seeds: std::collections::BTreeSet<_> = runs.iter().map(|r| r.seed).collect();
    assert_eq!(
        (ids.len(), seeds.len()),
        (4, 4),
        "ids and seeds are distinct"
    );
    // Same plan, same runs.
    assert_eq!(expand(&Plan::load(&path).unwrap()).unwrap(), runs);
    // A new axis value and a new axis leave the existing runs' ids and seeds be.
    let grown = TINY.replace("sigma = [0.0, 0.3]", "sigma = [0.0, 0.1, 0.3]");
    let more = expand(&Plan::parse(&grown, &path).unwrap()).unwrap();
    assert_eq!(more.len(), 6);
    for r in &runs {
        assert!(
            more.iter().any(|m| m.id == r.id && m.seed == r.seed),
            "run {} changed",
            r.id
        );
    }
    let other_seed =
        expand(&Plan::parse(&TINY.replace("seed = 3", "seed = 4"), &path).unwrap()).unwrap();
    assert!(other_seed.iter().all(|r| !ids.contains(&r.id)));
    // A dt axis: one physical run at several resolutions, so its runs share the
    // seed of the scene's dt (the existing runs, at that dt, are unchanged) and
    // differ in id.
    let with_dt = TINY.replace(
        "sigma = [0.0, 0.3]",
        "sigma = [0.0, 0.3]\ndt = [0.01, 0.005]",
    );
    let resolved = expand(&Plan::parse(&with_dt, &path).unwrap()).unwrap();
    assert_eq!(resolved.len(), 8);
    for r in &runs {
        assert!(resolved.iter().any(|m| m.id == r.id && m.seed == r.seed));
        let finer = resolved
            .iter()
            .find(|m| {
                m.params.dt == 0.005 && m.params.sigma == r.params.sigma && m.replica == r.replica
            })
            .unwrap();
        assert_eq!(finer.seed, r.seed);
        assert_ne!(finer.id, r.id);
        assert_eq!(finer.steps(), 2 * r.steps());
    }
    // Another integrator is the same physical run too: same seeds, other ids; and
    // an explicit `euler` is the default, the very same runs.
    let with_integrator = |name: &str| {
        let text = TINY.replace("dt = 0.01", &format!("dt = 0.01\nintegrator = \"{name}\""));
        expand(&Plan::parse(&text, &path).unwrap()).unwrap()
    };
    let heun = with_integrator("heun");
    for (h, r) in heun.iter().zip(&runs) {
        assert_eq!(h.params.integrator, epimorph_core::Integrator::Heun);
        assert_eq!(h.seed, r.seed);
        assert_ne!(h.id, r.id);
    }
    assert_eq!(with_integrator("euler"), runs);
    // A looser volume tolerance reaches the run: another run of the same seed.
    let loose = TINY.replace("dt = 0.01", "dt = 0.01\nvolume_tolerance = 1e-8");
    let loose = expand(&Plan::parse(&loose, &path).unwrap()).unwrap();
    for (l, r) in loose.iter().zip(&runs) {
        assert_eq!(l.params.volume_tolerance, 1e-8);
        assert_eq!(r.params.volume_tolerance, 1e-10);
        assert_eq!(l.seed, r.seed);
        assert_ne!(l.id, r.id);
    }
    // So is a run under step control.
    let controlled = TINY.replace("dt = 0.01", "dt = 0.01\ndt_max = 0.04");
    let controlled = expand(&Plan::parse(&controlled, &path).unwrap()).unwrap();
    for (c, r) in controlled.iter().zip(&runs) {
        assert_eq!(c.params.dt_max, Some(0.04));
        assert_eq!(c.seed, r.seed);
        assert_ne!(c.id, r.id);
    }
    // And one whose rosettes resolve at the nearest step end; an explicit
    // `exact` is the default, the very same runs; another value is refused.
    let timing = |value: &str| {
        let text = TINY.replace(
            "dt = 0.01",
            &format!("dt = 0.01\ndt_max = 0.04\nrosette_timing = \"{value}\""),
        );
        Plan::parse(&text, &path).map(|p| expand(&p).unwrap())
    };
    let nearest = timing("nearest-step-end").unwrap();
    for (n, c) in nearest.iter().zip(&controlled) {
        assert_eq!(n.params.t1.timing, RosetteTiming::NearestStepEnd);
        assert_eq!(n.seed, c.seed);
        assert_ne!(n.id, c.id);
    }
    assert_eq!(timing("exact").unwrap(), controlled);
    // Version 2 plans project the volumes to 1e-8 by default (the same runs
    // as naming it) and resolve rosettes at the nearest step end by default
    // under step control, exactly without it or where they name `exact`;
    // where they name 1e-10 and `exact`, they are version 1's runs.
    let v2 = |text: &str| {
        let text = text.replace("version = 1", "version = 2");
        expand(&Plan::parse(&text, &path).unwrap()).unwrap()
    };
    let with = |keys: &str| TINY.replace("dt = 0.01", &format!("dt = 0.01\n{keys}"));
    assert_eq!(v2(TINY), loose);
    assert_eq!(
        v2(&with(
            "dt_max = 0.04\nvolume_tolerance = 1e-8\nrosette_timing = \"nearest-step-end\""
        )),
        v2(&with("dt_max = 0.04"))
    );
    assert_eq!(v2(&with("volume_tolerance = 1e-10")), runs);
    assert_eq!(
        v2(&with("dt_max = 0.04\nvolume_tolerance = 1e-10")),
        nearest
    );
    assert_eq!(
        v2(&with(
            "dt_max = 0.04\nvolume_tolerance = 1e-10\nrosette_timing = \"exact\""
        )),
        controlled
    );
    for r in v2(&with("dt_max = 0.04")) {
        assert_eq!(r.params.volume_tolerance, 1e-8);
        assert_eq!(r.params.t1.timing, RosetteTiming::NearestStepEnd);
    }
    let err = timing("late").unwrap_err().to_string();
    assert!(
        err.contains("rosette_timing") && err.contains("nearest-step-end"),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A point listed off the grid is the run the grid would have made there,
/// replica for replica: a refined diagram's runs are those of a finer grid,
/// and listing points leaves the grid's ids as they were.
#[test]
fn listed_points_are_the_runs_of_a_grid_with_their_values() {
    let grid = |sigmas: &str, replicas: u32, points: &str| {
        let text = format!(
            "version = 1\nname = \"p\"\nseed = 4\nreplicas = {replicas}\n[scene]\nrows = 4\ncols = 4\nalpha_plus_beta = 2.0\nt_end = 1.0\n[grid]\nsigma = [{sigmas}]\n{points}"
        );
        expand(&Plan::parse(&text, Path::new("p.toml")).unwrap()).unwrap()
    };
    let coarse = grid("0.0, 0.2", 2, "");
    let listed = grid(
        "0.0, 0.2",
        2,
        "[[points]]\nsigma = 0.1\n[[points]]\nsigma = 0.2\nfirst_replica = 2\nreplicas = 2\n",
    );
    let fine = grid("0.0, 0.1, 0.2", 4, "");
    assert_eq!(listed.len(), 4 + 2 + 2);
    assert_eq!(listed[..4], coarse[..]);
    let id = |sigma: f64, replica: u32, runs: &[epimorph_sweep::expand::Run]| {
        runs.iter()
            .find(|r| r.params.sigma == sigma && r.replica == replica)
            .map(|r| (r.id.clone(), r.seed))
    };
    for (sigma, replica) in [(0.1, 0), (0.1, 1), (0.2, 2), (0.2, 3)] {
        assert_eq!(id(sigma, replica, &listed), id(sigma, replica, &fine));
        assert!(id(sigma, replica, &listed).is_some());
    }
}

/// A small seeded generator of plan text (SplitMix64 steps), so that the
/// plans below are the same on every run.
struct Draw(u64);

impl Draw {
    fn below(&mut self, n: usize) -> usize {
        self.0 = epimorph_core::rng::mix64(self.0);
        (self.0 % n as u64) as usize
    }
    fn pick<'a, T>(&mut self, items: &'a [T]) -> &'a T {
        &items[self.below(items.len())]
    }
    /// A value of `pool`, or one a few ulps from it, as the plan writes it.
    fn number(&mut self, pool: &[f64]) -> String {
        let v = *self.pick(pool);
        match self.below(6) {
            0 => format!(
                "{:?}",
                f64::from_bits(v.to_bits() + 1 + self.below(3) as u64)
            ),
            1 if v != 0.0 => format!("{v:e}"),
            _ => format!("{v:?}"),
        }
    }
}

/// The lines of a generated plan, each key's element marked by a comment
/// (`# grid.sigma[2]`) so that a test can find the line an error must name.
fn generated_plan(draw: &mut Draw) -> String {
    let mut text = String::from("version = 2\nname = \"generated\"\nseed = 7\n");
    text += &format!("replicas = {}\n", 1 + draw.below(3));
    text += "[scene]\nrows = 4\ncols = 4\nalpha_plus_beta = 2.0\nduration = 5.0\nt_end = 10.0\n";
    let pools: [(&str, &[f64]); 5] = [
        ("sigma", &[0.0, 0.1, 0.25]),
        ("beta_minus_alpha", &[0.0, 0.1, 0.5, -0.3]),
        ("alpha_plus_beta", &[1.0, 2.0, 3.0]),
        ("duration", &[5.0, 10.0]),
        ("eps", &[0.1, 0.2]),
    ];
    let strains = [
        "{ mode = \"none\" }",
        "{ mode = \"none\", eps = 0.1 }",
        "{ mode = \"uniaxial-x\", eps = 0.1 }",
        "{ mode = \"isotropic\", eps = 0.2 }",
        "{ mode = \"sequential\", stages = [{ eps_x = 0.1, eps_y = 0.0, duration = 2.0 }] }",
    ];
    text += &format!("strain = {}\n[grid]\n", draw.pick(&strains));
    for (name, pool) in pools {
        if draw.below(3) > 0 {
            continue;
        }
        // Distinct values of the pool, and now and then one more: a
        // repeat, or a value a few ulps from one.
        let start = draw.below(pool.len());
        let mut values: Vec<String> = (0..1 + draw.below(pool.len()))
            .map(|i| format!("{:?}", pool[(start + i) % pool.len()]))
            .collect();
        if draw.below(2) == 0 {
            values.push(draw.number(pool));
        }
        text += &format!("{name} = [\n");
        for (i, v) in values.iter().enumerate() {
            text += &format!("  {v},  # grid.{name}[{i}]\n");
        }
        text += "]\n";
    }
    let n_strains = draw.below(4);
    let tables = draw.below(2) == 0;
    if n_strains > 0 && !tables {
        text += "strain = [\n";
    }
    for k in 0..n_strains {
        let entry = draw.pick(&strains);
        if tables {
            let body = entry.trim_matches(|c| c == '{' || c == '}').trim();
            // Sub-tables aside, the entry's keys one a line.
            let body = body
                .replacen(", stages", "\nstages", 1)
                .replacen(", eps =", "\neps =", 1);
            text += &format!("[[grid.strain]]  # grid.strain[{k}]\n{body}\n");
        } else {
            text += &format!("  {entry},  # grid.strain[{k}]\n");
        }
    }
    if n_strains > 0 && !tables {
        text += "]\n";
    }
    for j in 0..draw.below(4) {
        text += &format!("[[points]]  # points[{j}]\n");
        for (name, pool) in &pools[..4] {
            if draw.below(2) == 0 {
                text += &format!("{name} = {}\n", draw.number(pool));
            }
        }
        text += &format!("first_replica = {}\n", draw.below(3));
        text += &format!("replicas = {}\n", 1 + draw.below(2));
    }
    text
}

/// Over many generated plans (axes of values a few ulps apart or repeated,
/// strain entries that resolve to one protocol, listed points near the
/// grid's, replicas that overlap): every plan the check accepts expands to
/// distinct ids, and every plan it refuses would have listed an id twice
/// (its expansion unchecked shows it) and names the axis value or point at
/// fault, on that value's line, with both values as written.
#[test]
fn generated_plans_list_no_id_twice_or_are_refused_naming_the_axis() {
    use std::collections::HashSet;
    let mut draw = Draw(20_260_101);
    let (mut accepted, mut refused) = (0, 0);
    for n in 0..600 {
        let text = generated_plan(&mut draw);
        let unchecked: Plan = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        let ids: Vec<String> = expand(&unchecked)
            .unwrap_or_else(|e| panic!("plan {n}: {e}\n{text}"))
            .into_iter()
            .map(|r| r.id)
            .collect();
        let distinct = ids.iter().collect::<HashSet<_>>().len() == ids.len();
        match Plan::parse(&text, Path::new("generated.toml")) {
            Ok(plan) => {
                accepted += 1;
                assert!(distinct, "plan {n} accepted with an id twice:\n{text}");
                assert_eq!(expand(&plan).unwrap().len(), ids.len());
            }
            Err(e) => {
                refused += 1;
                assert!(!distinct, "plan {n} refused with distinct ids: {e}\n{text}");
                let key = &e.key;
                let marked = text
                    .lines()
                    .position(|l| l.ends_with(&format!("# {key}")))
                    .unwrap_or_else(|| panic!("plan {n}: `{key}` names no value: {e}\n{text}"));
                assert_eq!(e.line, Some(marked + 1), "plan {n}: {e}\n{text}");
                if key.starts_with("grid.") && !key.starts_with("grid.strain") {
                    // Both numbers as the plan writes them.
                    let written = |line: &str| line.trim().split(',').next().unwrap().to_string();
                    assert!(
                        e.message
                            .contains(&written(text.lines().nth(marked).unwrap())),
                        "plan {n}: {e}\n{text}"
                    );
                    let axis = key.split('[').next().unwrap();
                    let other = text
                        .lines()
                        .filter(|l| {
                            l.contains(&format!("# {axis}[")) && !l.ends_with(&format!("# {key}"))
                        })
                        .find(|l| {
                            e.message
                                .contains(&format!("`{}`", l.rsplit("# ").next().unwrap()))
                        })
                        .unwrap_or_else(|| panic!("plan {n}: the other value unnamed: {e}"));
                    assert!(e.message.contains(&written(other)), "plan {n}: {e}");
                }
            }
        }
    }
    // The generator makes both kinds in numbers.
    assert!(
        accepted > 100 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}
