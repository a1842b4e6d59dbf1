use epimorph_core::*;
fn main() {
    let arg = |i: usize, d: f64| {
        std::env::args()
            .nth(i)
            .map(|a| a.parse().unwrap())
            .unwrap_or(d)
    };
    let mut params = SimParams::new(2.0, arg(2, 0.8));
    params.sigma = arg(1, 0.25);
    params.dt = arg(3, 0.005);
    params.strain = Strain::UniaxialX {
        eps: 0.2775,
        duration: 200.0,
    };
    let n = arg(4, 12.0) as usize;
    let mut sim =
        Simulation::new(honeycomb(n, n, 2.0).unwrap(), params, arg(5, 1.0) as u64).unwrap();
    let mut prev = sim.tissue.clone();
    loop {
        prev.clone_from(&sim.tissue);
        let r = sim.step();
        let h = r.as_ref().err().cloned().or_else(|| {
            if sim.step % 20 == 0 {
                sim.check_health().err()
            } else {
                None
            }
        });
        if sim.step % 4000 == 0 {
            println!(
                "t = {:.1} counts {:?} dz {:.3}",
                sim.time(),
                sim.t1_counts,
                observe::delta_z_apical(&sim.tissue)
            );
        }
        if let Some(e) = h {
            println!("t={} {e}\n counts {:?}", sim.time(), sim.t1_counts);
            if let SimError::Mesh {
                source: tissue::MeshError::NotSimple { cell, layer },
                ..
            } = &e
            {
                let t = &sim.tissue;
                let pos = if *layer == "apical" {
                    &t.apical
                } else {
                    &t.basal
                };
                let o = pos[t.cells[*cell][0] as usize];
                let pts: Vec<V3> = t.cells[*cell]
                    .iter()
                    .map(|&v| t.bbox.min_image(pos[v as usize] - o))
                    .collect();
                let n = geometry::vector_area(&pts);
                let area = n.norm();
                let n = n / area;
                let h = if n.x.abs() < 0.9 { V3::x() } else { V3::y() };
                let e1 = n.cross(&h).normalize();
                let e2 = n.cross(&e1);
                println!(" area {area:.4} ring {:?}", t.cells[*cell]);
                for (k, p) in pts.iter().enumerate() {
                    let q = pts[(k + 1) % pts.len()];
                    println!(
                        "   {:>4} ({:.4}, {:.4}, {:.4})  edge {:.4}",
                        t.cells[*cell][k],
                        p.dot(&e1),
                        p.dot(&e2),
                        p.dot(&n),
                        (q - p).norm()
                    );
                }
            }
            let geo = geometry::cell_geometry(&prev);
            let mut worst: Vec<(usize, f64, f64, f64, usize)> = geo
                .iter()
                .enumerate()
                .map(|(c, g)| {
                    (
                        c,
                        g.apical_area,
                        g.basal_area,
                        g.height,
                        prev.cells[c].len(),
                    )
                })
                .collect();
            worst.sort_by(|a, b| a.2.partial_cmp(&b.2).unwrap());
            println!(
                " smallest basal areas (cell, a_a, a_b, h, n): {:?}",
                &worst[..5]
            );
            worst.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap());
            println!(" smallest apical areas: {:?}", &worst[..5]);
            let mut lens: Vec<(usize, f64, f64)> = prev
                .live_junctions()
                .map(|(k, _)| {
                    let (a, b) = geometry::junction_lengths(&prev, k);
                    (k, a, b)
                })
                .collect();
            lens.sort_by(|a, b| a.1.min(a.2).partial_cmp(&b.1.min(b.2)).unwrap());
            println!(" shortest edges: {:?}", &lens[..5]);
            break;
        }
    }
}
