use epimorph_core::*;
fn main() {
    let arg = |i: usize, d: f64| {
        std::env::args()
            .nth(i)
            .map(|a| a.parse().unwrap())
            .unwrap_or(d)
    };
    let mut params = SimParams::new(2.0, arg(3, 0.8));
    params.sigma = arg(2, 0.3);
    params.dt = std::env::args()
        .nth(1)
        .map(|a| a.parse().unwrap())
        .unwrap_or(0.005);
    params.strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 1000.0,
    };
    let mut sim = Simulation::new(honeycomb(16, 16, 2.0).unwrap(), params, 2026).unwrap();
    let mut prev = sim.tissue.clone();
    let mut prevc;
    loop {
        prev.clone_from(&sim.tissue);
        prevc = sim.t1_counts;
        sim.step().unwrap();
        if sim.step % ((10.0 / sim.params.dt) as u64) == 0 {
            println!("t = {} counts {:?}", sim.time(), sim.t1_counts);
        }
        if let Err(e) = sim.check_health() {
            println!(
                "t={} {e}\n counts before {:?}\n counts after {:?}",
                sim.time(),
                prevc,
                sim.t1_counts
            );
            let c = match e {
                SimError::Mesh {
                    source: tissue::MeshError::NotSimple { cell, .. },
                    ..
                } => cell as u32,
                _ => panic!(),
            };
            for (name, t) in [("before", &prev), ("after", &sim.tissue)] {
                println!(
                    " {name}: ring {:?} rosettes {:?}",
                    t.cells[c as usize], t.rosettes
                );
                for (k, j) in t.live_junctions().filter(|(_, j)| j.cells.contains(&c)) {
                    let (da, db) = geometry::junction_edges(t, k);
                    println!(
                        "  j{k} {:?} la {:.4} lb {:.4} cos {:.3}",
                        j,
                        da.norm(),
                        db.norm(),
                        da.dot(&db) / (da.norm() * db.norm())
                    );
                }
                let o = t.apical[t.cells[c as usize][0] as usize];
                let pts: Vec<V3> = t.cells[c as usize]
                    .iter()
                    .map(|&v| t.bbox.min_image(t.apical[v as usize] - o))
                    .collect();
                let n = geometry::vector_area(&pts).normalize();
                let e1 = n.cross(&V3::x()).normalize();
                let e2 = n.cross(&e1);
                println!(
                    "  normal {:?} projected {:?}",
                    n,
                    pts.iter()
                        .map(|p| (
                            (p.dot(&e1) * 1e4).round() / 1e4,
                            (p.dot(&e2) * 1e4).round() / 1e4,
                            (p.dot(&n) * 1e4).round() / 1e4
                        ))
                        .collect::<Vec<_>>()
                );
                println!(
                    "  apical {:?}",
                    t.cells[c as usize]
                        .iter()
                        .map(|&v| {
                            let p = t.bbox.min_image(t.apical[v as usize] - o);
                            (v, (p.x * 1e4).round() / 1e4, (p.y * 1e4).round() / 1e4)
                        })
                        .collect::<Vec<_>>()
                );
            }
            break;
        }
    }
}
