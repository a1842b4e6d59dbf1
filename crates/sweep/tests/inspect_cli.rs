//! `sweep inspect` from outside, as a user runs it.

use std::process::Command;

use epimorph_core::state::SimState;
use epimorph_core::{SimParams, Simulation, honeycomb};

fn tmp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("epimorph-inspect-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn inspect_reports_the_flat_honeycomb() {
    let apb: f64 = 2.0;
    let mut params = SimParams::new(apb, 0.0);
    params.initial_noise = 0.0;
    let sim = Simulation::new(honeycomb(8, 8, apb).unwrap(), params, 0).unwrap();
    let dir = tmp("flat");
    let path = dir.join("flat.state.json");
    SimState::of(&sim).save(&path).unwrap();

    let out = Command::new(env!("CARGO_BIN_EXE_sweep"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(j["n_cells"], 64);
    assert!((j["min_volume"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!((j["max_volume"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(j["max_force"].as_f64().unwrap() < 1e-10);
    // At the flat equilibrium the lateral energy is twice the apical + basal one,
    // so w per cell = 3 (α+β) a0 = 3 (√3/2)^(1/3) (α+β)^(1/3).
    let per_cell = j["energy"]["total"].as_f64().unwrap() / 64.0;
    let closed = 3.0 * (3f64.sqrt() / 2.0).powf(1.0 / 3.0) * apb.powf(1.0 / 3.0);
    assert!(
        (per_cell / closed - 1.0).abs() < 1e-12,
        "{per_cell} vs {closed}"
    );
    let h0 = epimorph_core::flat_height(apb);
    assert!((j["mean_height"].as_f64().unwrap() - h0).abs() < 1e-12);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn inspect_names_a_bad_file() {
    let dir = tmp("bad");
    let path = dir.join("broken.state.json");
    std::fs::write(&path, "{ not json").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_sweep"))
        .arg("inspect")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken.state.json") && err.contains("not a valid state file"),
        "{err}"
    );
    assert_eq!(
        err.matches("line 1 column").count(),
        1,
        "the cause once: {err}"
    );
    std::fs::remove_dir_all(dir).unwrap();
}

/// A 4 × 4 state spoiled by `spoil`, saved as `name`, given to `sweep
/// inspect` and `sweep compare` (against the good state): each exits 2 with
/// a message that `says` holds, and prints no result.
fn refused_by_inspect_and_compare(
    name: &str,
    spoil: impl Fn(&mut SimState),
    says: impl Fn(&str) -> bool,
) {
    let dir = tmp(name);
    let mut state = SimState::of(
        &Simulation::new(honeycomb(4, 4, 2.0).unwrap(), SimParams::new(2.0, 0.0), 1).unwrap(),
    );
    let good = dir.join("good.state.json");
    state.save(&good).unwrap();
    spoil(&mut state);
    let path = dir.join(name);
    state.save(&path).unwrap();
    for args in [vec!["inspect"], vec!["compare"]] {
        let mut c = Command::new(env!("CARGO_BIN_EXE_sweep"));
        c.args(&args).arg(&path);
        if args[0] == "compare" {
            c.arg(&good);
        }
        let out = c.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(name) && says(&err), "{args:?}: {err}");
        assert!(out.stdout.is_empty(), "{args:?} printed a result");
    }
    std::fs::remove_dir_all(dir).unwrap();
}

/// A state whose arrays disagree (a cell ring naming a vertex that is not
/// there) is refused, exit 2, never a panic (exit 101).
#[test]
fn inspect_and_compare_refuse_an_inconsistent_state() {
    refused_by_inspect_and_compare(
        "lying.state.json",
        |s| {
            s.tissue.apical.pop();
            s.tissue.basal.pop();
        },
        |err| err.contains("not a consistent state"),
    );
}

/// A state whose numbers no run writes (a vertex 10³⁰⁰ outside its box) is
/// refused with the vertex, layer and axis named.
#[test]
fn inspect_and_compare_refuse_a_vertex_far_outside_the_box() {
    refused_by_inspect_and_compare(
        "far.state.json",
        |s| s.tissue.apical[17].x = 1e300,
        |err| {
            err.contains(
                "far.state.json: not a plausible state: vertex 17 apical position (1e300, ",
            ) && err.contains("lies 1e300 outside the box [0, ")
                && err.contains("along x")
        },
    );
}
