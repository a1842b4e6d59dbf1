use super::*;

/// The r.m.s. length of the initial displacements: √3 s drawn by
/// components, s by random direction (before the volume projection).
#[test]
fn each_noise_mode_draws_the_displacement_it_names() {
    let s = 0.03;
    for (mode, rms) in [
        (NoiseMode::Components, 3f64.sqrt() * s),
        (NoiseMode::RandomDirection, s),
    ] {
        let flat = crate::honeycomb(16, 16, 2.0).unwrap();
        let mut params = SimParams::new(2.0, 0.0);
        params.initial_noise_mode = mode;
        let mut sim = Simulation::from_parts(
            flat.clone(),
            params,
            7,
            0,
            flat.bbox,
            Simulation::new(flat.clone(), SimParams::new(2.0, 0.0), 7)
                .unwrap()
                .dynamics,
        )
        .unwrap();
        sim.apply_initial_noise();
        let t = &sim.tissue;
        let squares: Vec<f64> = (t.apical.iter().zip(&flat.apical))
            .chain(t.basal.iter().zip(&flat.basal))
            .map(|(p, q)| t.bbox.min_image(p - q).norm_squared())
            .collect();
        let got = (squares.iter().sum::<f64>() / squares.len() as f64).sqrt();
        assert!(
            (got / rms - 1.0).abs() < 0.1,
            "{mode:?}: r.m.s. {got}, expected {rms}"
        );
    }
}

/// A step reports its force projection's CG iterations (Heun, two force
/// projections a step, at least as many as Euler), and a projection alone
/// none.
#[test]
fn a_step_counts_its_force_projections_iterations() {
    let mut counts = Vec::new();
    for integrator in [Integrator::Euler, Integrator::Heun] {
        let mut params = SimParams::new(2.0, 0.0);
        params.sigma = 0.2;
        params.integrator = integrator;
        let mut sim = Simulation::new(crate::honeycomb(8, 8, 2.0).unwrap(), params, 3).unwrap();
        let steps: Vec<usize> = (0..3)
            .map(|_| sim.step().unwrap().force_cg_iterations)
            .collect();
        assert!(steps.iter().all(|&n| n > 0), "{integrator:?}: {steps:?}");
        assert_eq!(sim.project().unwrap().force_cg_iterations, 0);
        counts.push(steps[0]);
    }
    assert!(
        counts[1] >= counts[0],
        "Euler {}, Heun {}",
        counts[0],
        counts[1]
    );
}
