//! Strained runs: volumes, buckling, pinned basal plane, save → load → continue.

mod common;

use epimorph_core::geometry::cell_volumes;
use epimorph_core::observe::{apical_height_field, delta_z_apical};
use epimorph_core::state::SimState;
use epimorph_core::{Integrator, Layer, SimParams, Simulation, Strain, Tissue, V3, honeycomb};

fn max_volume_error(sim: &Simulation) -> f64 {
    cell_volumes(&sim.tissue)
        .iter()
        .map(|v| (v - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn volumes_stay_fixed_during_a_strained_noisy_run() {
    for strain in [
        Strain::Isotropic {
            eps: 0.15,
            duration: 20.0,
        },
        Strain::UniaxialY {
            eps: 0.2775,
            duration: 20.0,
        },
    ] {
        let mut params = SimParams::new(2.0, 0.8);
        params.dt = 0.01;
        params.strain = strain.clone();
        let mut sim = Simulation::new(honeycomb(8, 8, 2.0).unwrap(), params, 3).unwrap();
        assert!(max_volume_error(&sim) <= 1e-6);
        while sim.time() < 25.0 {
            sim.step().unwrap();
            let err = max_volume_error(&sim);
            assert!(
                err <= 1e-6,
                "{strain:?}: |V − 1| = {err:e} at t = {}",
                sim.time()
            );
        }
        sim.tissue.validate().unwrap();
    }
}

/// Power of the apical height field in the Fourier mode (m, n) of the box.
fn mode_power(sim: &Simulation, m: i32, n: i32) -> f64 {
    let b = sim.tissue.bbox;
    let (qx, qy) = (
        std::f64::consts::TAU * m as f64 / b.lx,
        std::f64::consts::TAU * n as f64 / b.ly,
    );
    let (mut re, mut im) = (0.0, 0.0);
    for p in apical_height_field(&sim.tissue) {
        let phase = qx * p.x + qy * p.y;
        re += p.z * phase.cos();
        im += p.z * phase.sin();
    }
    re * re + im * im
}

#[test]
fn uniaxial_compression_buckles_into_folds_across_the_axis() {
    let mut params = SimParams::new(2.0, 0.0);
    params.dt = 0.01;
    params.strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 200.0,
    };
    let mut sim = Simulation::new(honeycomb(16, 16, 2.0).unwrap(), params, 1).unwrap();
    let dz0 = delta_z_apical(&sim.tissue);
    sim.run_until(60.0).unwrap();
    let dz_early = delta_z_apical(&sim.tissue);
    // A delay: the initial roughness first decays rather than grows.
    assert!(dz_early < dz0, "δz_a grew right away: {dz0} → {dz_early}");
    sim.run_until(260.0).unwrap();
    let dz_end = delta_z_apical(&sim.tissue);
    assert!(
        dz_end > 100.0 * dz_early,
        "no buckling: δz_a {dz_early} → {dz_end}"
    );
    sim.tissue.validate().unwrap();
    // Folds perpendicular to the x axis: the height varies along x only, so the
    // dominant Fourier modes have n = 0.
    let mut along_x = 0.0;
    let mut total = 0.0;
    let mut best = (0, 0, 0.0);
    for m in -4i32..=4 {
        for n in -4i32..=4 {
            if (m, n) == (0, 0) {
                continue;
            }
            let p = mode_power(&sim, m, n);
            total += p;
            if n == 0 {
                along_x += p;
            }
            if p > best.2 {
                best = (m, n, p);
            }
        }
    }
    assert_eq!(best.1, 0, "dominant mode {best:?} is not a fold across x");
    assert!(
        along_x > 0.8 * total,
        "only {:.2} of the power in folds across x",
        along_x / total
    );
}

#[test]
fn pinned_basal_plane_stays_flat() {
    let mut params = SimParams::new(2.0, 0.0);
    params.pinned_basal = true;
    params.dt = 0.01;
    params.strain = Strain::Isotropic {
        eps: 0.1,
        duration: 10.0,
    };
    let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 4).unwrap();
    sim.run_until(12.0).unwrap();
    assert!(sim.tissue.basal.iter().all(|p| p.z == 0.0));
    assert!(delta_z_apical(&sim.tissue) > 0.0);
    assert!(max_volume_error(&sim) <= 1e-6);
}

#[test]
fn save_load_continue_is_bit_identical() {
    let mut params = SimParams::new(2.0, 0.4);
    params.dt = 0.01;
    params.strain = Strain::UniaxialX {
        eps: 0.2,
        duration: 5.0,
    };
    params.basal_penalty = true;
    let start = honeycomb(6, 6, 2.0).unwrap();
    let mut straight = Simulation::new(start.clone(), params.clone(), 9).unwrap();
    straight.run_until(6.0).unwrap();

    let mut first = Simulation::new(start, params, 9).unwrap();
    first.run_until(2.5).unwrap();
    let dir = std::env::temp_dir().join(format!("epimorph-state-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mid.state.json");
    SimState::of(&first).save(&path).unwrap();
    drop(first);
    let mut second = SimState::load(&path).unwrap().into_simulation().unwrap();
    second.run_until(6.0).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();

    assert_eq!(second.tick, straight.tick);
    assert_eq!(second.tissue.bbox, straight.tissue.bbox);
    let bits = |v: &[V3]| -> Vec<u64> {
        v.iter()
            .flat_map(|p| p.iter().map(|x| x.to_bits()))
            .collect()
    };
    assert_eq!(bits(&second.tissue.apical), bits(&straight.tissue.apical));
    assert_eq!(bits(&second.tissue.basal), bits(&straight.tissue.basal));
}

#[test]
fn same_seed_same_run_other_seed_other_run() {
    let run = |seed| {
        let mut p = SimParams::new(2.0, 0.0);
        p.dt = 0.01;
        let mut sim = Simulation::new(honeycomb(4, 4, 2.0).unwrap(), p, seed).unwrap();
        sim.run_until(0.5).unwrap();
        sim.tissue
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn health_check_catches_an_inverted_cell() {
    let mut p = SimParams::new(2.0, 0.0);
    p.initial_noise = 0.0;
    let mut sim = Simulation::new(honeycomb(4, 4, 2.0).unwrap(), p, 1).unwrap();
    sim.check_health().unwrap();
    // Push one cell's apical face below its basal face.
    for &v in &sim.tissue.cells[5].clone() {
        sim.tissue.apical[v as usize].z = -1.0;
    }
    let err = sim.check_health().unwrap_err();
    let message = err.to_string();
    let epimorph_core::SimError::InvertedCell {
        cell,
        cosine,
        apical_area,
        basal_area,
        ..
    } = err
    else {
        panic!("expected an inverted cell, got {err}");
    };
    // The diagnostic tells how far the cell has turned and its faces' areas.
    assert!(
        cosine <= epimorph_core::geometry::INVERTED_COSINE,
        "{message}"
    );
    assert!(apical_area > 0.0 && basal_area > 0.0, "{message}");
    assert!(message.contains(&format!("cos {cosine:.2}")), "{message}");
    // The cell itself (all of its apical vertices moved) is the first one found
    // or one of its neighbours, which share some of those vertices.
    let ring = &sim.tissue.cells[5];
    assert!(cell == 5 || sim.tissue.cells[cell].iter().any(|v| ring.contains(v)));
}

/// A cell counts as inverted only when its apical face faces into it (at 120° or
/// more from its axis): a cell sheared until its axis lies in the apical plane,
/// as a basal spike leaves one, is whole.
#[test]
fn a_sheared_cell_is_not_inverted_until_its_apical_face_faces_into_it() {
    let t0 = honeycomb(4, 4, 2.0).unwrap();
    let c = 5;
    // Every lateral edge of cell 5 set to `d` (apical to basal): its axis is −d
    // against the apical normal +z.
    let with_lateral = |d: V3| {
        let mut t = t0.clone();
        for &v in &t0.cells[c] {
            t.basal[v as usize] = t.apical[v as usize] + d;
        }
        epimorph_core::geometry::inverted_cells(&t).contains(&c)
    };
    assert!(!with_lateral(V3::new(0.0, 0.0, -1.3)), "upright");
    // cos = −0.10 (the axis 96° from the normal): sheared, not inverted.
    assert!(!with_lateral(V3::new(-5.0, 0.0, 0.5)), "sheared");
    // cos = −0.45 and −0.89: the first still whole, the second inverted.
    assert!(!with_lateral(V3::new(-1.0, 0.0, 0.5)), "cos −0.45");
    assert!(with_lateral(V3::new(-0.5, 0.0, 1.0)), "cos −0.89");
}

/// The check is the same on a cell and on its mirror image (z → −z, apical ↔
/// basal): a cell whose basal face has shrunk to a spike is judged by its
/// apical face, its mirror (an apical spike, as crypts grow) by its basal
/// face, and the two read alike.
/// The tissue mirrored through its mid-plane: z → −z, apical ↔ basal.
fn mirror(t: &Tissue) -> Tissue {
    let flip = |v: &V3| V3::new(v.x, v.y, -v.z);
    Tissue {
        apical: t.basal.iter().map(flip).collect(),
        basal: t.apical.iter().map(flip).collect(),
        ..t.clone()
    }
}

/// The spike rescue's penalty is the mirror image of the paper's: it acts on
/// the face that shrinks (basal where β ≥ α, apical where β < α), and the
/// mirrored tissue at α ↔ β with the apical penalty has the energy of the
/// tissue with the basal one, wherever the penalty acts.
#[test]
fn the_rescue_penalises_the_spiking_face_as_its_mirror_image_does() {
    let villi = SimParams::new(2.0, 0.8);
    let crypts = SimParams::new(2.0, -0.8);
    assert_eq!(villi.spiking_face(), Layer::Basal);
    assert_eq!(crypts.spiking_face(), Layer::Apical);
    let (mut p, mut q) = (villi.clone(), crypts.clone());
    p.penalise(p.spiking_face());
    q.penalise(q.spiking_face());
    assert!(p.basal_penalty && !p.apical_penalty && q.apical_penalty && !q.basal_penalty);
    assert!(p.penalises(Layer::Basal) && q.penalises(Layer::Apical));
    assert_eq!((q.alpha, q.beta), (p.beta, p.alpha));
    // A tissue with one basal face small enough for the penalty to act.
    let mut t = honeycomb(4, 4, 2.0).unwrap();
    let ring = t.cells[5].clone();
    let centre = ring.iter().map(|&v| t.basal[v as usize]).sum::<V3>() / ring.len() as f64;
    for &v in &ring {
        let b = &mut t.basal[v as usize];
        *b = centre + 0.2 * (*b - centre);
    }
    let (with, without) = (p.energy().total(&t), villi.energy().total(&t));
    assert!(
        with > without,
        "the basal penalty acts: {with} against {without}"
    );
    let mirrored = q.energy().total(&mirror(&t));
    assert!(
        (mirrored - with).abs() <= 1e-12 * with,
        "{mirrored} against {with}"
    );
}

#[test]
fn a_cell_and_its_mirror_image_are_inverted_alike() {
    let t0 = honeycomb(4, 4, 2.0).unwrap();
    let c = 5;
    // The basal ring of cell 5 shrunk about a point drawn sideways: a spike.
    for (shift, shrink) in [(-0.5, 0.05), (-1.5, 0.05), (-3.0, 0.02), (0.0, 0.5)] {
        let mut t = t0.clone();
        let ring = &t0.cells[c];
        let centre = ring.iter().map(|&v| t0.basal[v as usize]).sum::<V3>() / ring.len() as f64;
        for &v in ring {
            let b = &mut t.basal[v as usize];
            *b = centre + shrink * (*b - centre) + V3::new(shift, 0.0, 0.3);
        }
        let inverted = |t: &Tissue| epimorph_core::geometry::inverted_cells(t).contains(&c);
        let mut pts = epimorph_core::geometry::CellPoints::new();
        pts.load(&t, c);
        let (cos, face) = epimorph_core::geometry::axis_cosine(&pts);
        pts.load(&mirror(&t), c);
        let (mirror_cos, mirror_face) = epimorph_core::geometry::axis_cosine(&pts);
        assert_eq!((face, mirror_face), (Layer::Apical, Layer::Basal));
        assert!((cos - mirror_cos).abs() < 1e-12, "{cos} {mirror_cos}");
        assert_eq!(inverted(&t), inverted(&mirror(&t)), "shift {shift}");
    }
}

/// Explicit Euler is first order and Heun second order in dt: the largest vertex
/// distance at t = 1 from a Heun run at dt = 0.000625 (a noisy 6 × 6 patch under
/// uniaxial strain, so the box moves too) halves per halving of dt for Euler and
/// quarters for Heun, and Heun is the more accurate at every dt.
#[test]
fn euler_is_first_order_and_heun_second_order() {
    let run = |integrator, dt| {
        let mut p = SimParams::new(2.0, 0.4);
        p.dt = dt;
        p.integrator = integrator;
        p.strain = Strain::UniaxialX {
            eps: 0.2,
            duration: 5.0,
        };
        let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), p, 13).unwrap();
        sim.run_until(1.0).unwrap();
        sim.tissue
    };
    let reference = run(Integrator::Heun, 0.000625);
    let error = |integrator, dt| {
        let t = run(integrator, dt);
        t.apical
            .iter()
            .zip(&reference.apical)
            .chain(t.basal.iter().zip(&reference.basal))
            .map(|(a, b)| t.bbox.min_image(a - b).norm())
            .fold(0.0, f64::max)
    };
    let dts = [0.02, 0.01, 0.005];
    let euler: Vec<f64> = dts.iter().map(|&dt| error(Integrator::Euler, dt)).collect();
    let heun: Vec<f64> = dts.iter().map(|&dt| error(Integrator::Heun, dt)).collect();
    for k in 0..2 {
        let (re, rh) = (euler[k] / euler[k + 1], heun[k] / heun[k + 1]);
        assert!((1.6..2.6).contains(&re), "Euler ratio {re} ({euler:?})");
        assert!((3.2..5.0).contains(&rh), "Heun ratio {rh} ({heun:?})");
    }
    for (e, h) in euler.iter().zip(&heun) {
        assert!(h < e, "Heun {heun:?} vs Euler {euler:?}");
    }
}

/// A version-2 state (basal positions wrapped on their own) loads into the same
/// geometry: lateral edges joined back by minimum image, volumes unchanged.
#[test]
fn version_two_states_load_with_lateral_edges_joined() {
    let mut params = SimParams::new(2.0, 0.4);
    params.dt = 0.01;
    let mut sim = Simulation::new(honeycomb(6, 6, 2.0).unwrap(), params, 21).unwrap();
    sim.tissue
        .translate(V3::new(0.5 * sim.tissue.bbox.lx, 0.3, 0.0));
    sim.run_until(0.5).unwrap();
    let mut old = SimState::of(&sim);
    old.version = 2;
    let b = sim.tissue.bbox;
    let wrapped: Vec<V3> = sim.tissue.basal.iter().map(|p| b.wrap(*p)).collect();
    assert!(
        wrapped.iter().zip(&sim.tissue.basal).any(|(p, q)| p != q),
        "some basal position must wrap apart from its apical one"
    );
    old.tissue.basal = wrapped;
    let dir = std::env::temp_dir().join(format!("epimorph-v2-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("old.state.json");
    old.save(&path).unwrap();
    let loaded = SimState::load(&path).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(loaded.version, epimorph_core::state::VERSION);
    for v in 0..sim.tissue.n_vertices() {
        let d = loaded.tissue.lateral_edge(v) - sim.tissue.lateral_edge(v);
        assert!(d.norm() < 1e-12, "vertex {v}: lateral edge off by {d:?}");
    }
    for (a, b) in cell_volumes(&loaded.tissue)
        .iter()
        .zip(cell_volumes(&sim.tissue))
    {
        assert!((a - b).abs() < 1e-12);
    }
}

/// An active 8 × 8 patch at dt = 0.4, beyond the explicit step's stability:
/// good at t = 1.6, blown up by t = 2.4 (a cell grown too wide for the box).
fn unstable_at_its_tick() -> Simulation {
    let mut p = SimParams::new(2.0, 0.0);
    p.dt = 0.4;
    p.sigma = 0.3;
    Simulation::new(honeycomb(8, 8, 2.0).unwrap(), p, 5).unwrap()
}

#[test]
fn a_run_unstable_at_its_tick_goes_on_from_its_last_good_state_at_half_the_tick() {
    let mut sim = unstable_at_its_tick();
    sim.run_until(1.6).unwrap();
    sim.check_health().unwrap();
    let good = SimState::of(&sim);
    let failed = sim
        .run_until(3.2)
        .and_then(|()| sim.check_health())
        .expect_err("dt = 0.4 is beyond the explicit step's stability");
    assert!(failed.time().is_some_and(|t| t > 1.6), "{failed}");

    let mut sim = good.clone().into_simulation().unwrap();
    sim.halve_tick().unwrap();
    assert_eq!(sim.params.dt, 0.2);
    assert_eq!(sim.time().to_bits(), good.time.to_bits());
    assert_eq!(sim.steps_taken(), good.step);
    let taken = sim.steps_taken();
    sim.run_until(3.2).unwrap();
    sim.check_health().unwrap();
    assert_eq!(
        sim.steps_taken() - taken,
        8,
        "eight steps of 0.2 to t = 3.2"
    );
    assert!(max_volume_error(&sim) <= 1e-6);
}

/// Halving the tick under step control with a rosette held: the clock and the
/// steps taken stay, and the rosette resolves when it was due, to the bit.
#[test]
fn halving_the_tick_keeps_the_rosettes_resolving_on_time() {
    let mut p = SimParams::new(2.0, 0.0);
    p.dt = 0.005;
    p.dt_max = Some(0.04);
    p.sigma = 0.3;
    let mut sim = Simulation::new(honeycomb(8, 8, 2.0).unwrap(), p, 3).unwrap();
    while sim.tissue.rosettes.is_empty() {
        sim.step().unwrap();
    }
    let due = |sim: &Simulation| -> Vec<u64> {
        sim.tissue
            .rosettes
            .iter()
            .map(|r| (sim.params.t_start + r.resolve_step as f64 * sim.params.dt).to_bits())
            .collect()
    };
    let before = due(&sim);
    let (time, taken) = (sim.time(), sim.steps_taken());
    sim.halve_tick().unwrap();
    assert_eq!(sim.params.dt, 0.0025);
    assert_eq!(sim.time().to_bits(), time.to_bits());
    assert_eq!(sim.steps_taken(), taken);
    assert_eq!(due(&sim), before);
    let first = sim
        .tissue
        .rosettes
        .iter()
        .map(|r| r.resolve_step)
        .min()
        .unwrap();
    let resolved = sim.dynamics.t1_counts.resolved;
    while sim.dynamics.t1_counts.resolved == resolved {
        sim.step().unwrap();
    }
    assert_eq!(sim.tick, first, "resolved at its resolve step");
    let earliest = before
        .iter()
        .map(|&b| f64::from_bits(b))
        .fold(f64::INFINITY, f64::min);
    assert_eq!(sim.time(), earliest);
}

/// The box is continuous in time for every strain mode, whatever the start
/// time: from a warm-up before t = 0 (the protocol begins at 0), from 0, and
/// from a later `t_start` (the protocol begins there, in the uncompressed
/// box). Between two steps no box length moves more than the protocol's
/// fastest rate allows, and the protocol ends at its own end.
#[test]
fn the_box_is_continuous_in_time_for_every_strain_and_start() {
    use epimorph_core::StrainStage;
    let stage = |eps_x, eps_y| StrainStage {
        eps_x,
        eps_y,
        duration: 2.0,
    };
    let strains = [
        Strain::UniaxialX {
            eps: 0.2,
            duration: 2.0,
        },
        Strain::UniaxialY {
            eps: 0.2,
            duration: 2.0,
        },
        Strain::Isotropic {
            eps: 0.1,
            duration: 2.0,
        },
        Strain::Sequential {
            stages: vec![stage(0.1, 0.0), stage(0.0, 0.1)],
        },
    ];
    for strain in strains {
        for t_start in [-1.0, 0.0, 10.0] {
            let mut params = SimParams::new(2.0, 0.0);
            params.dt = 0.01;
            params.t_start = t_start;
            params.strain = strain.clone();
            let mut sim = Simulation::new(honeycomb(4, 4, 2.0).unwrap(), params, 1).unwrap();
            let box0 = sim.tissue.bbox;
            let fastest = strain
                .stages()
                .iter()
                .map(|s| s.eps_x.max(s.eps_y) / s.duration)
                .fold(0.0, f64::max);
            let begins = t_start.max(0.0);
            let (mut lx, mut ly) = (box0.lx, box0.ly);
            while sim.time() < begins + strain.end_time() + 1.0 {
                sim.step().unwrap();
                let b = sim.tissue.bbox;
                let most = 1.0001 * fastest * sim.params.dt * box0.lx.max(box0.ly);
                assert!(
                    (b.lx - lx).abs() <= most && (b.ly - ly).abs() <= most,
                    "{strain:?} from t = {t_start}: the box jumps from {lx} × {ly} to {} × {} at t = {}",
                    b.lx,
                    b.ly,
                    sim.time()
                );
                if sim.time() <= begins {
                    assert_eq!((b.lx, b.ly), (box0.lx, box0.ly), "before the protocol");
                }
                (lx, ly) = (b.lx, b.ly);
            }
            let (ex, ey) = strain.strain_at(f64::INFINITY);
            assert!(
                (lx - box0.lx * (1.0 - ex)).abs() < 1e-12,
                "{strain:?}: {lx}"
            );
            assert!(
                (ly - box0.ly * (1.0 - ey)).abs() < 1e-12,
                "{strain:?}: {ly}"
            );
        }
    }
}
