//! The report files from small committed results folders (`tests/data/`): the
//! quickstart sweep's state diagram and the σ* pilot's analysis.

use std::path::{Path, PathBuf};

use epimorph_classify::diagram::read_table;
use epimorph_classify::features::Features;
use epimorph_classify::labels::{Label, Morphology, RULES_VERSION};
use epimorph_classify::plot::SigmaStarLine;
use epimorph_classify::report::{Drawn, ReportError, draw_diagram, write_series, write_sigma_star};
use epimorph_classify::store::series::ShapeRow;
use epimorph_classify::store::{Folder, summary};

/// A fresh copy of `tests/data/<name>` in a temporary folder of the test `test`
/// (tests run in parallel in one process, so each needs its own).
fn copy_of(name: &str, test: &str) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name);
    let dst = std::env::temp_dir().join(format!(
        "epimorph-classify-{name}-{test}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dst);
    std::fs::create_dir_all(&dst).unwrap();
    std::fs::copy(src.join("summary.csv"), dst.join("summary.csv")).unwrap();
    dst
}

/// The diagram of the folder's `summary.csv` as it stands (test data keep
/// the table only, no run folders).
fn drawn_from_table(dir: &Path, line: Option<&SigmaStarLine>) -> Result<Drawn, ReportError> {
    let rows = epimorph_classify::store::summary::read(&dir.join("summary.csv")).unwrap();
    draw_diagram(dir, &rows, line)
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"))
}

#[test]
fn the_quickstart_diagram_has_one_labelled_point_per_grid_point() {
    let dir = copy_of("quickstart", "labels");
    let drawn = drawn_from_table(&dir, Some(&SigmaStarLine::paper())).unwrap();
    let (points, text) = (drawn.points, drawn.text);
    assert_eq!(points.len(), 4);
    let label_at = |sigma: f64, db: f64| {
        points
            .iter()
            .find(|p| p.number("sigma") == Some(sigma) && p.number("beta_minus_alpha") == Some(db))
            .and_then(|p| p.majority)
            .unwrap()
    };
    // Paper Fig. 2a: folds for σ = 0; previlli (β−α = 0) and villi (0.8) above σ*.
    assert_eq!(label_at(0.0, 0.0), Morphology::Longitudinal);
    assert_eq!(label_at(0.0, 0.8), Morphology::Longitudinal);
    assert_eq!(label_at(0.25, 0.0), Morphology::Previlli);
    assert_eq!(label_at(0.25, 0.8), Morphology::Villi);
    assert!(text.contains("villi"), "{text}");
    let rows = read_table(
        &dir.join("diagram.csv"),
        &["sigma", "label", "fraction_villi", "skewness_mean"],
    )
    .unwrap();
    assert_eq!(rows.len(), 4);
    assert!(rows.iter().all(|r| r["runs"] == "1" && r["done"] == "1"));
    assert!(is_png(&dir.join("diagram.png")));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_sigma_star_pilot_gives_the_transition_and_its_law() {
    let dir = copy_of("sigma_star_pilot", "sigma-star");
    let a = write_sigma_star(std::slice::from_ref(&dir), &dir).unwrap();
    assert_eq!(a.transitions.len(), 5);
    for t in &a.transitions {
        let s = t.sigma_star.unwrap();
        // Every estimate inside its interval, near the bracket of solid and fluid runs.
        assert!(t.ci_low.unwrap() <= s && s <= t.ci_high.unwrap(), "{t:?}");
        assert!(
            s > t.last_solid.unwrap() - 0.025 && s < t.first_fluid.unwrap(),
            "{t:?}"
        );
    }
    // σ* grows with the tissue tension.
    let stars: Vec<f64> = a
        .transitions
        .iter()
        .map(|t| t.sigma_star.unwrap())
        .collect();
    assert!(stars.windows(2).all(|w| w[1] > w[0]), "{stars:?}");
    let law = a.fit.unwrap();
    assert!(law.exponent > 0.0 && law.prefactor > 0.0);
    for name in ["d_eff.csv", "sigma_star.csv"] {
        let rows = read_table(&dir.join(name), &["alpha_plus_beta"]).unwrap();
        assert_eq!(rows.len(), if name == "d_eff.csv" { 55 } else { 5 });
    }
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("fit.json")).unwrap()).unwrap();
    assert!(fit["law"]["exponent"].as_f64().is_some());
    assert!(is_png(&dir.join("d_eff.png")));
    assert!(is_png(&dir.join("d_eff_map.png")));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The committed calibration results (24 × 24 patches, `make calibration`)
/// carry the labels of the paper's panels: Fig. 2a's corners (uniaxial), 4a
/// (isotropic) and 4b (sequential), under the current rules.
#[test]
fn the_committed_calibration_labels_are_the_papers() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
    let expect = [
        ("uniaxial-x", "0", "0", "longitudinal"),
        ("uniaxial-x", "0", "0.8", "longitudinal"),
        ("uniaxial-x", "0.2", "0", "previlli"),
        ("uniaxial-x", "0.2", "0.8", "villi"),
        ("isotropic", "0", "0", "labyrinth"),
        ("isotropic", "0", "0.8", "labyrinth"),
        ("isotropic", "0.2", "0", "previlli"),
        ("isotropic", "0.2", "0.8", "villi"),
        ("sequential", "0", "0.2", "herringbone"),
    ];
    let mut rows = read_table(
        &results.join("calibration/summary.csv"),
        &["label", "uncertain", "rules_version"],
    )
    .unwrap();
    rows.extend(
        read_table(
            &results.join("herringbone_small/summary.csv"),
            &["label", "uncertain", "rules_version"],
        )
        .unwrap(),
    );
    assert_eq!(rows.len(), expect.len());
    for (mode, sigma, db, label) in expect {
        let r = rows
            .iter()
            .find(|r| {
                r["strain_mode"] == mode && r["sigma"] == sigma && r["beta_minus_alpha"] == db
            })
            .unwrap_or_else(|| panic!("no run {mode} σ = {sigma} β−α = {db}"));
        // At β−α = 0 the two sides are alike: bumps and pits in equal
        // measure are previlli or precrypts (§3), and the label says it is
        // unsure which.
        let mirrored = db == "0" && label == "previlli" && r["label"] == "precrypts";
        assert!(
            r["label"] == label || (mirrored && r["uncertain"] == "true"),
            "{mode} σ = {sigma} β−α = {db}: {} (uncertain: {})",
            r["label"],
            r["uncertain"]
        );
        assert_eq!(
            r["rules_version"],
            RULES_VERSION.to_string(),
            "relabel with `sweep merge DIR --relabel`"
        );
    }
}

/// A results folder of small solid tissues at σ ∈ {0, 0.1, 0.2} × β−α ∈ {0, 0.8}
/// in which σ = 0.1, β−α = 0.8 is still pending; returns it.
fn montage_folder() -> PathBuf {
    use epimorph_core::state::SimState;
    use epimorph_core::{SimParams, Simulation, honeycomb};
    let dir =
        std::env::temp_dir().join(format!("epimorph-classify-montage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    use epimorph_classify::store::summary::{self, RowStatus, RunColumns, SummaryRow};
    let mut rows = Vec::new();
    let row = |id: &str, replica: u32, status: RowStatus, sigma: f64, db: f64| {
        let mut r = SummaryRow {
            run: RunColumns {
                run_id: id.into(),
                replica,
                strain_mode: "none".into(),
                alpha_plus_beta: 2.0,
                sigma,
                beta_minus_alpha: db,
                ..RunColumns::default()
            },
            ..SummaryRow::default()
        };
        r.outcome.status = status;
        if status == RowStatus::Done {
            r.label.label = Some(Morphology::Flat);
        }
        r
    };
    let save = |id: &str, i: usize, db: f64| {
        let mut t = honeycomb(4, 4, 2.0).unwrap();
        t.apical[i].z += 0.1 * (i + 1) as f64;
        let sim = Simulation::new(t, SimParams::new(2.0, db), 1).unwrap();
        let path = dir.join("runs").join(id).join("final.state.json");
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        SimState::of(&sim).save(&path).unwrap();
    };
    for (i, (sigma, db)) in [0.0, 0.1, 0.2]
        .iter()
        .flat_map(|&s| [0.0, 0.8].map(move |d| (s, d)))
        .enumerate()
    {
        let id = format!("run{i}");
        let pending = sigma == 0.1 && db == 0.8;
        let status = if pending {
            RowStatus::Pending
        } else {
            RowStatus::Done
        };
        rows.push(row(&id, 0, status, sigma, db));
        if !pending {
            save(&id, i, db);
        }
        // A second replica of the σ = 0.2 points, done at β−α = 0 only.
        if sigma == 0.2 {
            let status = if db == 0.0 {
                RowStatus::Done
            } else {
                RowStatus::Failed
            };
            rows.push(row(&format!("{id}-1"), 1, status, sigma, db));
            if db == 0.0 {
                save(&format!("{id}-1"), i, db);
            }
        }
    }
    summary::write(&dir.join("summary.csv"), &rows).unwrap();
    dir
}

fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert!(is_png(path), "{}", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

#[test]
fn a_montage_keeps_every_grid_point_in_its_place_and_shows_a_selection() {
    use epimorph_classify::report::{MontageSelection, write_montages};
    let dir = montage_folder();
    // The whole grid, 3 σ across and 2 β−α down, the pending point blank.
    let all = write_montages(&dir, &MontageSelection::default()).unwrap();
    assert!(all.without_state.is_empty());
    let all = all.written;
    assert_eq!(all, [dir.join("montage-none.png")]);
    assert_eq!(png_size(&all[0]), (3 * 360 + 120, 2 * 360));
    // Two σ columns of it, under another name.
    let select = MontageSelection {
        sigma: vec![0.0, 0.2],
        beta_minus_alpha: vec![],
        name: "corners".into(),
        replica: 0,
    };
    let corners = write_montages(&dir, &select).unwrap().written;
    assert_eq!(corners, [dir.join("corners-none.png")]);
    assert_eq!(png_size(&corners[0]), (2 * 360 + 120, 2 * 360));
    // Nothing done among the selection: no file.
    let pending = MontageSelection {
        sigma: vec![0.1],
        beta_minus_alpha: vec![0.8],
        name: "pending".into(),
        replica: 0,
    };
    assert_eq!(
        write_montages(&dir, &pending).unwrap().written,
        Vec::<PathBuf>::new()
    );
    // The second replica: its own file, one σ column and two β−α rows (the
    // failed point blank).
    let second = MontageSelection {
        replica: 1,
        ..MontageSelection::default()
    };
    let second = write_montages(&dir, &second).unwrap().written;
    assert_eq!(second, [dir.join("montage-none-replica1.png")]);
    assert_eq!(png_size(&second[0]), (360 + 120, 2 * 360));
    // A done run whose state is not here (a fresh clone's): blank, named,
    // and the grid keeps its size; with no state at all, no file.
    std::fs::remove_file(dir.join("runs/run0/final.state.json")).unwrap();
    let clone = write_montages(&dir, &MontageSelection::default()).unwrap();
    assert_eq!(clone.without_state, ["run0"]);
    assert_eq!(png_size(&clone.written[0]), (3 * 360 + 120, 2 * 360));
    let only = MontageSelection {
        sigma: vec![0.0],
        beta_minus_alpha: vec![0.0],
        name: "gone".into(),
        replica: 0,
    };
    let gone = write_montages(&dir, &only).unwrap();
    assert_eq!((gone.written.len(), gone.without_state.len()), (0, 1));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Pixels of exactly the colour (150, 150, 150) in a PNG.
fn grey_pixels(path: &Path) -> usize {
    let img = image::open(path).unwrap().to_rgb8();
    img.pixels().filter(|p| p.0 == [150, 150, 150]).count()
}

#[test]
fn a_grid_point_whose_runs_all_failed_is_drawn_grey() {
    let dir = copy_of("quickstart", "failed");
    drawn_from_table(&dir, None).unwrap();
    let before = grey_pixels(&dir.join("diagram.png"));
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let failed = summary.replacen(
        "uniaxial-x,0.2775,0,,200,0.005,,,240,,,,done",
        "uniaxial-x,0.2775,0,,200,0.005,,,240,,,,failed",
        1,
    );
    assert_ne!(failed, summary);
    std::fs::write(dir.join("summary.csv"), failed).unwrap();
    let points = drawn_from_table(&dir, None).unwrap().points;
    assert_eq!(
        points
            .iter()
            .filter(|p| p.majority.is_none() && p.failed == 1)
            .count(),
        1
    );
    // The marker (radius 7) and its legend entry.
    let after = grey_pixels(&dir.join("diagram.png"));
    assert!(after >= before + 200, "{before} → {after} grey pixels");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_grid_point_whose_replicas_disagree_is_ringed() {
    let dir = copy_of("quickstart", "split");
    drawn_from_table(&dir, None).unwrap();
    let black = [0, 0, 0];
    let before = pixels_of(&dir.join("diagram.png"), black);
    // A second replica of the first run's grid point, with another label.
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut lines = summary.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let mut second: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    assert_eq!(second.len(), header.len());
    second[column("run_id")] = "second".into();
    second[column("replica")] = "1".into();
    let other = match second[column("label")].as_str() {
        "villi" => "previlli",
        _ => "villi",
    };
    second[column("label")] = other.into();
    std::fs::write(
        dir.join("summary.csv"),
        format!("{summary}{}\n", second.join(",")),
    )
    .unwrap();
    let drawn = drawn_from_table(&dir, None).unwrap();
    let (points, text) = (drawn.points, drawn.text);
    assert_eq!(points.iter().filter(|p| p.split()).count(), 1);
    assert!(text.contains("disagree"), "{text}");
    // The ring (radius 10, 2 px: ≈ 130 black pixels) around the marker, and
    // its legend entry (≈ 150).
    let after = pixels_of(&dir.join("diagram.png"), black);
    assert!(after >= before + 250, "{before} → {after} black pixels");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Pixels of exactly `rgb` in a PNG.
fn pixels_of(path: &Path, rgb: [u8; 3]) -> usize {
    let img = image::open(path).unwrap().to_rgb8();
    img.pixels().filter(|p| p.0 == rgb).count()
}

#[test]
fn a_morphology_series_is_tabled_and_drawn_with_its_labels() {
    let dir = copy_of("quickstart", "series");
    let folder = Folder::new(&dir);
    let run = folder.run("acd58aa3f66d7ef6");
    let features = summary::read(&folder.summary())
        .unwrap()
        .iter()
        .find(|r| r.run.run_id == run.id())
        .and_then(|r| r.features().unwrap())
        .unwrap();
    // (t, nematic order, zigzag angle, zigzag order, coherence, bump and pit
    // spanning, folds, label, confidence)
    let rows = [
        (
            100.0,
            0.95,
            6.0,
            0.8,
            0.96,
            0.4,
            0.6,
            5,
            Morphology::Longitudinal,
            0.9,
        ),
        (
            200.0,
            0.6,
            20.0,
            0.4,
            0.8,
            0.4,
            0.6,
            5,
            Morphology::Longitudinal,
            0.6,
        ),
        (
            300.0,
            0.3,
            35.0,
            0.1,
            0.5,
            0.3,
            0.3,
            3,
            Morphology::Labyrinth,
            0.95,
        ),
    ];
    let rows: Vec<ShapeRow> = rows
        .into_iter()
        .map(
            |(t, n, za, zo, c, bs, ps, folds_x, morphology, confidence)| ShapeRow {
                t,
                features: Features {
                    nematic_order: n,
                    zigzag_angle_deg: za,
                    zigzag_order: zo,
                    coherence: c,
                    bump_spanning: bs,
                    pit_spanning: ps,
                    folds_x,
                    ..features
                },
                basal: None,
                label: Label {
                    morphology,
                    confidence,
                    rules_version: RULES_VERSION,
                },
            },
        )
        .collect();
    std::fs::create_dir_all(run.dir()).unwrap();
    run.write_shapes(&rows).unwrap();
    assert_eq!(write_series(&dir).unwrap(), 1, "the one run with a series");
    let table = std::fs::read_to_string(dir.join("morphology_series.csv")).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 4, "{table}");
    assert!(
        lines[3].starts_with("acd58aa3f66d7ef6,0,300,labyrinth,0.95,0.3,35,0.1,"),
        "{table}"
    );
    let png = dir.join("morphology-acd58aa3f66d7ef6.png");
    assert!(is_png(&png));
    // The label band: longitudinal for two observations, labyrinth for one.
    let longitudinal = pixels_of(&png, [0, 114, 178]);
    let labyrinth = pixels_of(&png, [0, 158, 115]);
    assert!(labyrinth > 500, "{labyrinth}");
    assert!(longitudinal > labyrinth, "{longitudinal} vs {labyrinth}");
    assert_eq!(pixels_of(&png, [213, 94, 0]), 0, "no villi");
    // A label the rules do not know is refused, naming the file.
    let text = std::fs::read_to_string(run.morphology()).unwrap();
    std::fs::write(run.morphology(), text.replace(",longitudinal,", ",wiggly,")).unwrap();
    let e = write_series(&dir).unwrap_err().to_string();
    assert!(e.contains("morphology.csv") && e.contains("wiggly"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A diagram of negative β−α reaches down to its points: the crypts of the
/// committed `crypts` plan (β−α = −0.4 and −0.8) are drawn as markers rows
/// apart, not squeezed onto the axis.
#[test]
fn crypts_at_negative_beta_minus_alpha_are_drawn_where_they_are() {
    let dir = std::env::temp_dir().join(format!("epimorph-classify-crypts-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results/crypts/summary.csv");
    std::fs::copy(committed, dir.join("summary.csv")).unwrap();
    drawn_from_table(&dir, None).unwrap();
    let img = image::open(dir.join("diagram.png")).unwrap().to_rgb8();
    let crypts = epimorph_classify::plot::colour(Morphology::Crypts);
    // The plot's own area (the legend, right of x = 700, has a crypts swatch).
    let rows: Vec<u32> = img
        .enumerate_pixels()
        .filter(|(x, _, p)| *x < 700 && p.0 == [crypts.0, crypts.1, crypts.2])
        .map(|(_, y, _)| y)
        .collect();
    let (top, bottom) = (rows.iter().min().unwrap(), rows.iter().max().unwrap());
    assert!(
        bottom - top > 80,
        "crypts drawn between rows {top} and {bottom}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
