//! Finite-difference checks of every energy term and of the total, and the
//! symmetries of the energy, on perturbed, strained meshes straddling the boundary.

mod common;

use common::{max_gradient_error, perturbed_mesh, shorten_junction};
use epimorph_core::energy::{
    ApicalTension, AreaPenalty, BasalTension, EnergyTerm, Gradient, LateralTension,
};
use epimorph_core::geometry::{cell_volumes, polygon_area};
use epimorph_core::topology::{merge_junction, split_rosette};
use epimorph_core::{Energy, Layer, Tissue, V3, flat_area};

fn check_term(term: &dyn EnergyTerm, t: &Tissue) {
    let mut g = Gradient::zeros(t.n_vertices());
    let e = term.add_gradient(t, &mut g);
    assert!((e - term.energy(t)).abs() <= 1e-12 * e.abs().max(1.0));
    let err = max_gradient_error(&|x| term.energy(x), &g, t);
    assert!(
        err <= 1e-6,
        "{}: relative gradient error {err:e}",
        term.name()
    );
}

#[test]
fn each_term_matches_finite_differences() {
    let t = perturbed_mesh(6, 6, 2.0, 0.05, 1);
    check_term(&ApicalTension { alpha: 0.6 }, &t);
    check_term(&BasalTension { beta: 1.4 }, &t);
    check_term(&LateralTension, &t);
    // A threshold near the typical face area so that the penalty is active in
    // some cells and not in others, on either face.
    for face in Layer::BOTH {
        let penalty = AreaPenalty {
            face,
            k: 200.0,
            a0: flat_area(2.0),
        };
        let mut g = Gradient::zeros(t.n_vertices());
        penalty.add_gradient(&t, &mut g);
        assert!(g.max_norm() > 0.0, "the penalty must be active somewhere");
        let other = match face {
            Layer::Apical => &g.basal,
            Layer::Basal => &g.apical,
        };
        assert!(
            other.iter().all(|v| *v == V3::zeros()),
            "{face:?}: one face only"
        );
        check_term(&penalty, &t);
    }
}

#[test]
fn total_energy_gradient_matches_finite_differences() {
    for (apb, bma, seed) in [(1.0, 0.0, 2), (2.0, 0.8, 3), (3.0, 2.4, 4)] {
        let t = perturbed_mesh(4, 5, apb, 0.04, seed);
        let alpha = 0.5 * (apb - bma);
        let beta = 0.5 * (apb + bma);
        let energy = Energy::new(
            alpha,
            beta,
            Layer::BOTH.map(|face| AreaPenalty::paper(face, apb)),
        );
        let mut g = Gradient::zeros(t.n_vertices());
        energy.gradient(&t, &mut g);
        let err = max_gradient_error(&|x| energy.total(x), &g, &t);
        assert!(err <= 1e-6, "α+β={apb}: relative gradient error {err:e}");
    }
}

#[test]
fn volume_gradient_matches_finite_differences() {
    // The volume of one cell, as a function of all positions, through the same
    // check as the energies.
    let t = perturbed_mesh(4, 4, 2.0, 0.05, 5);
    let mut jac = epimorph_core::constraint::VolumeJacobian::default();
    jac.compute(&t, false);
    for c in [0, 7, 15] {
        let mut mu = vec![0.0; t.n_cells()];
        mu[c] = 1.0;
        let mut g = Gradient::zeros(t.n_vertices());
        jac.transpose_into(&mu, &mut g);
        let err = max_gradient_error(&|x| cell_volumes(x)[c], &g, &t);
        assert!(
            err <= 1e-6,
            "cell {c}: relative volume-gradient error {err:e}"
        );
    }
}

/// The lateral term counts each live junction's quad once, by one of its two
/// cells: its energy is the sum of the quads taken junction by junction, on a
/// fresh mesh, at a four-fold rosette and after the T1 resolves it.
#[test]
fn the_lateral_term_counts_every_junction_quad_once() {
    let mut t = perturbed_mesh(6, 6, 2.0, 0.03, 21);
    // Junction by junction: the quad [a0, a1, b1, b0] seen from its first vertex.
    let by_junction = |t: &Tissue| -> f64 {
        t.live_junctions()
            .map(|(_, j)| {
                let [v0, v1] = j.vertices.map(|v| v as usize);
                let a1 = t.seen_from(v0, v1, Layer::Apical);
                let quad = [V3::zeros(), a1, a1 + t.lateral_edge(v1), t.lateral_edge(v0)];
                polygon_area(&quad)
            })
            .sum()
    };
    let check = |t: &Tissue, what: &str| {
        let (cells, junctions) = (LateralTension.energy(t), by_junction(t));
        assert!(
            (cells - junctions).abs() <= 1e-12 * junctions,
            "{what}: {cells} counted by cells, {junctions} by junctions"
        );
    };
    check(&t, "fresh mesh");
    let k = 50;
    shorten_junction(&mut t, k, 0.008);
    merge_junction(&mut t, k, 0).unwrap();
    check(&t, "rosette");
    split_rosette(&mut t, 0, 0.0005);
    check(&t, "after the T1");
}

#[test]
fn net_force_vanishes() {
    let t = perturbed_mesh(6, 6, 2.0, 0.05, 6);
    let energy = Energy::new(
        0.6,
        1.4,
        Layer::BOTH.map(|face| AreaPenalty {
            face,
            k: 200.0,
            a0: flat_area(2.0),
        }),
    );
    let mut g = Gradient::zeros(t.n_vertices());
    energy.gradient(&t, &mut g);
    let scale: f64 = g.iter().map(|x| x.norm()).sum();
    assert!(g.sum().norm() <= 1e-13 * scale, "net force {:?}", g.sum());
}

#[test]
fn energy_and_volumes_are_invariant_under_symmetries() {
    let t = perturbed_mesh(6, 6, 2.0, 0.05, 7);
    let energy = Energy::new(0.6, 1.4, None);
    let e0 = energy.total(&t);
    let v0 = cell_volumes(&t);
    let same = |u: &Tissue, what: &str| {
        let e = energy.total(u);
        assert!((e - e0).abs() <= 1e-12 * e0, "{what}: energy {e} vs {e0}");
        for (a, b) in cell_volumes(u).iter().zip(&v0) {
            assert!((a - b).abs() <= 1e-12, "{what}: volume {a} vs {b}");
        }
    };
    // Across the periodic boundary, by arbitrary amounts, several times.
    let mut u = t.clone();
    for k in 1..=5 {
        u.translate(V3::new(0.31 * k as f64 * u.bbox.lx, -0.77 * u.bbox.ly, 0.0));
        same(&u, "in-plane translation");
    }
    let mut u = t.clone();
    u.translate(V3::new(0.0, 0.0, 12.5));
    same(&u, "translation along z");
    // Rotation by π about the z axis maps the periodic box onto itself.
    let mut u = t.clone();
    for p in u.apical.iter_mut().chain(u.basal.iter_mut()) {
        *p = V3::new(-p.x, -p.y, p.z);
    }
    u.wrap_positions();
    same(&u, "rotation by π about z");
}

/// A needle cell: one vertex's lateral edge longer than half the box (seen in
/// strongly active villi under compression). Energies, volumes and their
/// gradients treat it as one polyhedron: finite differences agree, and any
/// translation across the boundary leaves everything unchanged, which a minimum
/// image of basal positions alone could not (it would fold the needle back).
#[test]
fn a_lateral_edge_longer_than_half_the_box_is_unambiguous() {
    let mut t = perturbed_mesh(6, 6, 2.0, 0.05, 8);
    let v = 11;
    let needle = V3::new(0.62 * t.bbox.lx, 0.1, -1.3);
    t.basal[v] = t.apical[v] + needle;
    assert!(needle.x > 0.5 * t.bbox.lx);
    let energy = Energy::new(0.6, 1.4, None);
    let mut g = Gradient::zeros(t.n_vertices());
    energy.gradient(&t, &mut g);
    let err = max_gradient_error(&|x| energy.total(x), &g, &t);
    assert!(err <= 1e-6, "relative gradient error {err:e}");
    let mut jac = epimorph_core::constraint::VolumeJacobian::default();
    jac.compute(&t, false);
    let ring_of_v = (0..t.n_cells())
        .find(|&c| t.cells[c].contains(&(v as u32)))
        .unwrap();
    let mut mu = vec![0.0; t.n_cells()];
    mu[ring_of_v] = 1.0;
    let mut gv = Gradient::zeros(t.n_vertices());
    jac.transpose_into(&mu, &mut gv);
    let err = max_gradient_error(&|x| cell_volumes(x)[ring_of_v], &gv, &t);
    assert!(err <= 1e-6, "relative volume-gradient error {err:e}");
    let (e0, v0) = (energy.total(&t), cell_volumes(&t));
    let mut u = t.clone();
    for k in 1..=5 {
        u.translate(V3::new(0.29 * k as f64 * u.bbox.lx, 0.41 * u.bbox.ly, 0.0));
        assert!((u.lateral_edge(v) - needle).norm() < 1e-12);
        let e = energy.total(&u);
        assert!((e - e0).abs() <= 1e-12 * e0, "energy {e} vs {e0}");
        for (a, b) in cell_volumes(&u).iter().zip(&v0) {
            assert!((a - b).abs() <= 1e-12, "volume {a} vs {b}");
        }
    }
}
