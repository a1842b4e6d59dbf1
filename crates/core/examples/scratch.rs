use epimorph_core::*;
fn main() {
    let n: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let warm: f64 = std::env::args().nth(2).unwrap().parse().unwrap();
    let meas: f64 = std::env::args().nth(3).unwrap().parse().unwrap();
    for sigma in [0.1, 0.15, 0.2, 0.25, 0.3] {
        let mut p = SimParams::new(2.0, 0.0);
        p.pinned_basal = true;
        p.sigma = sigma;
        p.t_start = -warm;
        let mut sim = Simulation::new(honeycomb(n, n, 2.0).unwrap(), p, 7).unwrap();
        let s = std::time::Instant::now();
        sim.run_until(0.0).unwrap();
        sim.start_msd();
        let c0 = sim.t1_counts;
        let mut out = vec![];
        for k in 1..=4 {
            sim.run_until(meas * k as f64 / 4.0).unwrap();
            let (t, m) = sim.msd().unwrap();
            out.push(format!("{:.0}:{:.2e}", t, m / (4.0 * t)));
        }
        sim.check_health().unwrap();
        println!(
            "sigma {sigma}: D {:?} T1 merged {} (warm {}) refused {} wall {:.1}s",
            out,
            sim.t1_counts.merged - c0.merged,
            c0.merged,
            sim.t1_counts.refused(),
            s.elapsed().as_secs_f64()
        );
    }
}
