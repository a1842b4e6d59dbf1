//! The flat honeycomb against the paper's closed forms.

mod common;

use epimorph_core::generate::honeycomb_with_area;
use epimorph_core::geometry::{cell_geometry, cell_volumes};
use epimorph_core::observe::delta_z_apical;
use epimorph_core::{Energy, SimParams, Simulation, flat_area, flat_height, honeycomb};

#[test]
fn flat_honeycomb_is_force_free_with_unit_volumes() {
    for apb in [1.0, 2.0, 3.0] {
        let t = honeycomb(6, 6, apb).unwrap();
        for v in cell_volumes(&t) {
            assert!((v - 1.0).abs() < 1e-12, "α+β={apb}: volume {v}");
        }
        let mut params = SimParams::new(apb, 0.0);
        params.initial_noise = 0.0;
        let mut sim = Simulation::new(t, params, 0).unwrap();
        let (force, lambda) = sim.constrained_force();
        let worst = force.max_norm();
        assert!(worst < 1e-10, "α+β={apb}: largest vertex force {worst:e}");
        // Every cell carries the same pressure, and it is not zero: the surface
        // tensions are balanced by it, not absent.
        assert!(
            lambda
                .iter()
                .all(|l| (l - lambda[0]).abs() < 1e-9 && l.abs() > 0.1)
        );
    }
}

/// Energy per cell of the flat honeycomb whose faces have area `a`.
fn energy_per_cell(apb: f64, a: f64) -> f64 {
    let t = honeycomb_with_area(4, 4, a).unwrap();
    Energy::new(0.5 * apb, 0.5 * apb, None).total(&t) / t.n_cells() as f64
}

/// Golden-section search for the minimum of `f` on [lo, hi].
fn golden_min(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut f1, mut f2) = (f(x1), f(x2));
    while hi - lo > 1e-9 * hi {
        if f1 < f2 {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn box_scan_finds_the_closed_form_equilibrium() {
    for apb in [1.0, 2.0, 3.0] {
        // Scan a wide bracket of face areas, independent of the closed form.
        let a_min = golden_min(|a| energy_per_cell(apb, a), 0.05, 5.0);
        let a0 = flat_area(apb);
        assert!(
            (a_min / a0 - 1.0).abs() < 1e-4,
            "α+β={apb}: minimum at {a_min}, formula {a0}"
        );
        let t = honeycomb_with_area(4, 4, a_min).unwrap();
        let g = cell_geometry(&t)[0];
        let h = g.height;
        assert!(
            (h / flat_height(apb) - 1.0).abs() < 1e-4,
            "α+β={apb}: h = {h}"
        );
        // Width across flats of a regular hexagon of area a: √(2a/√3).
        let width = (2.0 * g.apical_area / 3f64.sqrt()).sqrt();
        assert!(
            (width / h * apb - 1.0).abs() < 1e-4,
            "α+β={apb}: width/height {}",
            width / h
        );
    }
}

#[test]
fn perturbed_flat_tissue_relaxes_back() {
    let apb = 2.0;
    let t = honeycomb(4, 4, apb).unwrap();
    let e_flat = Energy::new(1.0, 1.0, None).total(&t);
    let mut params = SimParams::new(apb, 0.0);
    params.initial_noise = 0.02;
    let mut sim = Simulation::new(t, params, 11).unwrap();
    let e_start = sim.energy().total(&sim.tissue);
    assert!(e_start > e_flat + 1e-3);
    sim.run_until(150.0).unwrap();
    let e_end = sim.energy().total(&sim.tissue);
    assert!(
        (e_end - e_flat).abs() < 1e-6 * e_flat,
        "energy {e_end} vs flat {e_flat}"
    );
    assert!(delta_z_apical(&sim.tissue) < 1e-3);
    for g in cell_geometry(&sim.tissue) {
        assert!((g.height / flat_height(apb) - 1.0).abs() < 1e-3);
        assert!((g.apical_area / flat_area(apb) - 1.0).abs() < 1e-3);
    }
}
