use epimorph_core::{SimParams, Simulation, Strain, honeycomb};
fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(32);
    let steps: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let mut params = SimParams::new(2.0, 0.8);
    params.sigma = 0.2;
    params.strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 1000.0,
    };
    let mut sim = Simulation::new(honeycomb(n, n, 2.0).unwrap(), params, 1).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let nv = sim.tissue.n_vertices();
    println!(
        "{:.0} ns/vertex/step",
        t.elapsed().as_secs_f64() * 1e9 / (steps * nv) as f64
    );
}
