//! Labels of simulated states: the solid tissue's buckling patterns under the
//! paper's strains (CI-sized patches and compression times; the full-size runs
//! are the reproduction plans').

use epimorph_classify::features::{Features, Surfaces};
use epimorph_classify::field::Scene;
use epimorph_classify::labels::{Morphology, label};
use epimorph_core::{SimParams, Simulation, Strain, honeycomb};

fn final_label(
    rows: usize,
    beta_minus_alpha: f64,
    strain: Strain,
    seed: u64,
) -> (Morphology, Features) {
    let mut params = SimParams::new(2.0, beta_minus_alpha);
    params.strain = strain;
    let mut sim = Simulation::new(honeycomb(rows, rows, 2.0).unwrap(), params, seed).unwrap();
    sim.run_until(240.0).unwrap();
    let s = Surfaces::of(&Scene::of_simulation(&sim));
    (label(&s).morphology, s.apical)
}

#[test]
fn a_solid_tissue_compressed_uniaxially_folds_longitudinally() {
    for beta_minus_alpha in [0.0, 0.8] {
        let strain = Strain::UniaxialX {
            eps: 0.2775,
            duration: 200.0,
        };
        let (m, f) = final_label(12, beta_minus_alpha, strain, 1);
        assert_eq!(
            m,
            Morphology::Longitudinal,
            "β−α = {beta_minus_alpha}: {f:?}"
        );
        // Folds run along y: the wave vector is along the compression.
        assert!(f.orientation_deg.abs() < 0.3f64.to_degrees(), "{f:?}");
        // No T1 in a solid tissue: every cell keeps six neighbours.
        assert_eq!(f.sides6, 1.0, "{f:?}");
    }
}

/// After only T = 200 of isotropic compression (δz_a ≈ 0.5) the crests are
/// connected at the zero level but split into six regions of ≈ 18 cells at
/// +δz: by eye an early labyrinth, to the one-level excursion features of
/// rules v5 bumps and pits alike (previlli). Either way an isotropic pattern:
/// no axis, no villi.
#[test]
fn a_solid_tissue_compressed_isotropically_buckles_without_an_axis() {
    // 24 × 24 cells: on smaller patches (and at β−α = 0 on this one) the
    // buckling pattern can lock into a few straight diagonal folds fitting the
    // box, which are labelled longitudinal, as they look.
    let strain = Strain::Isotropic {
        eps: 0.15,
        duration: 200.0,
    };
    let (m, f) = final_label(24, 0.8, strain, 3);
    assert!(
        matches!(m, Morphology::Labyrinth | Morphology::Previlli),
        "{m:?} {f:?}"
    );
    assert!(f.nematic_order < 0.5 && f.skewness.abs() < 0.3, "{f:?}");
    assert_eq!(f.sides6, 1.0, "{f:?}");
}
