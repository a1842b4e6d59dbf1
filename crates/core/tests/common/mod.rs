//! Shared helpers of the core integration tests.
#![allow(dead_code)]

use epimorph_core::energy::Gradient;
use epimorph_core::{Tissue, V3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A honeycomb translated so that many cells straddle the periodic boundary,
/// strained, and perturbed in every coordinate.
pub fn perturbed_mesh(
    rows: usize,
    cols: usize,
    alpha_plus_beta: f64,
    noise: f64,
    seed: u64,
) -> Tissue {
    let mut t = epimorph_core::honeycomb(rows, cols, alpha_plus_beta).unwrap();
    t.translate(V3::new(0.5 * t.bbox.lx + 0.013, 0.37 * t.bbox.ly, 0.0));
    let b = t.bbox;
    t.rescale_box(epimorph_core::PeriodicBox::new(0.83 * b.lx, 0.94 * b.ly));
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let n = Normal::new(0.0, noise).unwrap();
    for p in t.apical.iter_mut().chain(t.basal.iter_mut()) {
        *p += V3::new(n.sample(&mut rng), n.sample(&mut rng), n.sample(&mut rng));
    }
    t.wrap_positions();
    t
}

/// Pulls junction `k`'s second vertex towards its first on both layers until
/// the junction is `length` long (below l0, ready for a T1).
pub fn shorten_junction(t: &mut Tissue, k: usize, length: f64) {
    let [u, v] = t.junctions[k].vertices.map(|x| x as usize);
    for pos in [&mut t.apical, &mut t.basal] {
        let d = t.bbox.min_image(pos[v] - pos[u]);
        pos[v] = t.bbox.wrap(pos[u] + d * (length / d.norm()));
    }
}

fn coord(t: &mut Tissue, layer: usize, v: usize, d: usize) -> &mut f64 {
    if layer == 0 {
        &mut t.apical[v][d]
    } else {
        &mut t.basal[v][d]
    }
}

/// Worst error of an analytic gradient against central differences of `energy`,
/// relative to the largest analytic entry.
pub fn max_gradient_error(energy: &dyn Fn(&Tissue) -> f64, analytic: &Gradient, t: &Tissue) -> f64 {
    let h = 1e-6;
    let scale = analytic.max_norm().max(1e-12);
    let mut worst: f64 = 0.0;
    let mut probe = t.clone();
    for layer in 0..2 {
        for v in 0..t.n_vertices() {
            for d in 0..3 {
                let x0 = *coord(&mut probe, layer, v, d);
                *coord(&mut probe, layer, v, d) = x0 + h;
                let ep = energy(&probe);
                *coord(&mut probe, layer, v, d) = x0 - h;
                let em = energy(&probe);
                *coord(&mut probe, layer, v, d) = x0;
                let num = (ep - em) / (2.0 * h);
                let ana = if layer == 0 {
                    analytic.apical[v][d]
                } else {
                    analytic.basal[v][d]
                };
                worst = worst.max((num - ana).abs() / scale);
            }
        }
    }
    worst
}
