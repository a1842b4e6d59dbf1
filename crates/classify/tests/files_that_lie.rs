//! `classify` on results that lie: a state whose arrays disagree, a summary
//! cut short or emptied, a summary that lags its runs, a run whose record is
//! gone. It refuses (exit 2, the file named) or rewrites the table from the
//! runs with a warning; it never panics and never replaces a good diagram
//! with a partial or empty one.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use epimorph_classify::features::Surfaces;
use epimorph_classify::labels::label;
use epimorph_classify::store::Folder;
use epimorph_classify::store::manifest::Manifest;
use epimorph_classify::store::status::{Outcome, Status};
use epimorph_classify::store::summary::{self, SummaryRow};
use epimorph_core::state::SimState;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("epimorph-lies-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn classify(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_classify"))
        .args(args)
        .output()
        .unwrap()
}

/// A 4 × 4 state spoiled by `spoil`, saved as `name`, given to `label`,
/// `picture` and `vtk`: each exits 2 with a message that `says` holds,
/// prints no result and writes nothing.
fn refused_by_label_picture_and_vtk(
    name: &str,
    spoil: impl Fn(&mut SimState),
    says: impl Fn(&str) -> bool,
) {
    let dir = scratch(name);
    let sim = epimorph_core::Simulation::new(
        epimorph_core::honeycomb(4, 4, 2.0).unwrap(),
        epimorph_core::SimParams::new(2.0, 0.0),
        1,
    )
    .unwrap();
    let mut state = SimState::of(&sim);
    spoil(&mut state);
    let path = dir.join(name);
    state.save(&path).unwrap();
    for command in ["label", "picture", "vtk"] {
        let out_file = dir.join("out");
        let mut args = vec![command.as_ref(), path.as_os_str()];
        if command != "label" {
            args.extend(["--output".as_ref(), out_file.as_os_str()]);
        }
        let o = classify(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{command}: {err}");
        assert!(err.contains(name) && says(&err), "{command}: {err}");
        assert!(o.stdout.is_empty(), "{command} printed a result");
        assert!(!out_file.exists(), "{command} wrote its output");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_state_whose_arrays_disagree_is_refused_by_label_picture_and_vtk() {
    refused_by_label_picture_and_vtk(
        "lying.state.json",
        |s| s.tissue.cells[3][1] = 999,
        |err| err.contains("not a consistent state"),
    );
}

/// A state with a vertex 10³⁰⁰ outside its box, which a label once called
/// flat: refused with the vertex named.
#[test]
fn a_state_with_a_vertex_far_outside_its_box_is_refused_by_label_picture_and_vtk() {
    refused_by_label_picture_and_vtk(
        "far.state.json",
        |s| s.tissue.basal[9].y = -1e300,
        |err| {
            err.contains("far.state.json: not a plausible state: vertex 9 basal position (")
                && err.contains("lies 1e300 outside the box [0, ")
                && err.contains("along y")
        },
    );
}

/// A results folder of three done runs at two grid points, as a clone of
/// committed results holds it: the manifest, the runs' parameters, statuses
/// and series, the table, and the runs listed as kept without their states.
fn three_runs(name: &str) -> (Folder, Vec<SummaryRow>) {
    let folder = Folder::new(scratch(name));
    let fig5b = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/fig5b/summary.csv");
    let features = summary::read(&fig5b).unwrap()[0].features().unwrap();
    let mut rows = Vec::new();
    for (k, sigma) in [0.0, 0.0, 0.3].into_iter().enumerate() {
        let id = format!("run{k}");
        let run = folder.run(&id);
        std::fs::create_dir_all(run.dir()).unwrap();
        let params = serde_json::json!({
            "id": id, "seed": k, "replica": k, "rows": 8, "cols": 8,
            "params": { "sigma": sigma, "dt": 0.01, "dt_max": null },
            "t_end": 10.0, "alpha_plus_beta": 2.0, "beta_minus_alpha": 0.5,
            "strain_mode": "uniaxial-x", "duration": 10.0, "eps": [0.2, 0.0]
        });
        std::fs::write(run.params(), params.to_string()).unwrap();
        let status = Status {
            outcome: Outcome::Done,
            reason: None,
            failed_at: None,
            wall_s: 1.0,
            steps: 1000,
            t: 10.0,
            delta_z_apical: Some(0.3),
            energy: Some(100.0),
            max_volume_error: Some(1e-12),
            mean_height: Some(1.6),
            t1_merged: 0,
            t1_refused: 0,
            t1_reversed: Some(0),
            msd: None,
            d_eff: None,
            features,
            basal_features: None,
            label: features.map(|f| label(&Surfaces::parallel(f))),
            phase: None,
            rewinds: Vec::new(),
        };
        run.write_status(&status).unwrap();
        std::fs::write(run.timeseries(), "t,energy\n10.0,100.0\n").unwrap();
        rows.push(SummaryRow::of(
            run.read_columns().unwrap().unwrap(),
            Some(&status),
        ));
    }
    let manifest = Manifest {
        epimorph_version: "0".into(),
        run_format: 1,
        plan: name.into(),
        git_commit: None,
        host: None,
        started_unix_s: 0,
        finished_unix_s: Some(0),
        threads: 1,
        threads_per_run: 1,
        runs: 3,
        plan_runs: Some(3),
    };
    std::fs::write(
        folder.manifest(None),
        serde_json::to_string(&manifest).unwrap(),
    )
    .unwrap();
    summary::write(&folder.summary(), &rows).unwrap();
    std::fs::write(folder.states_not_kept(), "run0\nrun1\nrun2\n").unwrap();
    (folder, rows)
}

fn diagram(folder: &Folder) -> Output {
    classify(&["diagram".as_ref(), folder.root().as_os_str()])
}

#[test]
fn a_summary_cut_short_is_rebuilt_from_the_runs_or_refused_never_drawn_partial() {
    let (folder, rows) = three_runs("cut");
    let o = diagram(&folder);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let good = std::fs::read(folder.diagram_csv()).unwrap();
    // Cut at a row boundary: rebuilt from the run folders, with a warning.
    summary::write(&folder.summary(), &rows[..2]).unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("did not say of 1 finished runs") && err.contains("run2"),
        "{err}"
    );
    assert_eq!(summary::read(&folder.summary()).unwrap().len(), 3);
    assert_eq!(std::fs::read(folder.diagram_csv()).unwrap(), good);
    // A header alone, and a run folder gone: refused, the diagram kept.
    summary::write(&folder.summary(), &[]).unwrap();
    std::fs::remove_dir_all(folder.run("run2").dir()).unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("holds no runs") || err.contains("sweep merge"),
        "{err}"
    );
    assert!(err.contains("summary.csv"), "{err}");
    assert_eq!(std::fs::read(folder.diagram_csv()).unwrap(), good);
    std::fs::remove_dir_all(folder.root()).unwrap();
}

#[test]
fn a_summary_that_lags_its_runs_or_has_no_finished_run_leaves_the_diagram() {
    let (folder, rows) = three_runs("lag");
    assert!(diagram(&folder).status.success());
    let good = std::fs::read(folder.diagram_csv()).unwrap();
    // The table says pending where the run has finished: rebuilt.
    let mut lagging = rows.clone();
    lagging[1] = SummaryRow::of(lagging[1].run.clone(), None);
    summary::write(&folder.summary(), &lagging).unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("did not say of 1 finished runs") && err.contains("run1"),
        "{err}"
    );
    assert_eq!(summary::read(&folder.summary()).unwrap(), rows);
    assert_eq!(std::fs::read(folder.diagram_csv()).unwrap(), good);
    // No run finished at all (a table of pending runs, no run folders): refused.
    std::fs::remove_dir_all(folder.runs()).unwrap();
    std::fs::remove_file(folder.manifest(None)).unwrap();
    let pending: Vec<SummaryRow> = rows
        .iter()
        .map(|r| SummaryRow::of(r.run.clone(), None))
        .collect();
    summary::write(&folder.summary(), &pending).unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("no finished run to draw"), "{err}");
    assert_eq!(std::fs::read(folder.diagram_csv()).unwrap(), good);
    std::fs::remove_dir_all(folder.root()).unwrap();
}

/// A run whose status is gone, or whose record the folder no longer lists
/// as kept without its state, is pending: the table says so, and names it.
#[test]
fn a_run_whose_record_is_gone_turns_pending_and_is_named() {
    let (folder, _) = three_runs("gone");
    assert!(diagram(&folder).status.success());
    std::fs::remove_file(folder.run("run0").status()).unwrap();
    std::fs::write(folder.states_not_kept(), "run0\nrun2\n").unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("called 2 runs finished"), "{err}");
    assert!(err.contains("run0 (lacks status.json)"), "{err}");
    assert!(err.contains("run1 (lacks final.state.json)"), "{err}");
    let rows = summary::read(&folder.summary()).unwrap();
    let status = |id: &str| {
        rows.iter()
            .find(|r| r.run.run_id == id)
            .map(|r| r.outcome.status)
            .unwrap()
    };
    use epimorph_classify::store::summary::RowStatus;
    assert_eq!(status("run0"), RowStatus::Pending);
    assert_eq!(status("run1"), RowStatus::Pending);
    assert_eq!(status("run2"), RowStatus::Done);
    let diagram = std::fs::read_to_string(folder.diagram_csv()).unwrap();
    let header: Vec<&str> = diagram.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let done: Vec<(String, String)> = diagram
        .lines()
        .skip(1)
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            (cells[column("sigma")].into(), cells[column("done")].into())
        })
        .collect();
    let expected = [("0", "0"), ("0.3", "1")].map(|(a, b)| (a.to_string(), b.to_string()));
    assert_eq!(done, expected, "{diagram}");
    std::fs::remove_dir_all(folder.root()).unwrap();
}

/// A table cut mid-line is rebuilt from the run folders, which hold every
/// run of the plan, and the damaged copy is kept beside it.
#[test]
fn a_table_cut_mid_line_is_rebuilt_and_the_damaged_copy_kept() {
    let (folder, rows) = three_runs("mid-line");
    let text = std::fs::read_to_string(folder.summary()).unwrap();
    let cut = &text[..text.len() - 20];
    std::fs::write(folder.summary(), cut).unwrap();
    let o = diagram(&folder);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("did not read") && err.contains("summary.csv.damaged"),
        "{err}"
    );
    assert_eq!(summary::read(&folder.summary()).unwrap(), rows);
    let kept = std::fs::read_to_string(folder.root().join("summary.csv.damaged")).unwrap();
    assert_eq!(kept, cut);
    std::fs::remove_dir_all(folder.root()).unwrap();
}

/// Two damages in a row keep both old tables: a kept copy never replaces
/// another.
#[test]
fn kept_copies_never_replace_each_other() {
    let (folder, _) = three_runs("kept-twice");
    for k in 1..=2 {
        std::fs::write(folder.summary(), format!("run_id,status\nx{k},maybe\n")).unwrap();
        assert!(diagram(&folder).status.success());
    }
    let first = std::fs::read_to_string(folder.root().join("summary.csv.damaged")).unwrap();
    let second = std::fs::read_to_string(folder.root().join("summary.csv.damaged.2")).unwrap();
    assert!(
        first.contains("x1") && second.contains("x2"),
        "{first} / {second}"
    );
    std::fs::remove_dir_all(folder.root()).unwrap();
}
