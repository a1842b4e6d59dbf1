use epimorph_core::geometry::{CellPoints, centroid, junction_lengths, polygon_area, vector_area};
use epimorph_core::state::SimState;

fn describe(sim: &epimorph_core::Simulation, c: usize) {
    let t = &sim.tissue;
    let mut pts = CellPoints::new();
    pts.load(t, c);
    let axis = centroid(&pts.apical) - centroid(&pts.basal);
    let va = vector_area(&pts.apical);
    let vb = vector_area(&pts.basal);
    println!(
        "cell {c}: ring {:?} n={} axis {:?} |axis| {:.4}",
        t.cells[c],
        t.cells[c].len(),
        axis.as_slice(),
        axis.norm()
    );
    println!(
        "  apical vec area {:?} (|.|={:.4}, area {:.4}) basal vec area {:?} (area {:.4})",
        va.as_slice(),
        va.norm(),
        polygon_area(&pts.apical),
        vb.as_slice(),
        polygon_area(&pts.basal)
    );
    println!(
        "  va·axis {:.5}  vb·axis {:.5}",
        va.dot(&axis),
        vb.dot(&axis)
    );
    for (k, p) in pts.apical.iter().enumerate() {
        println!(
            "   a{k} {:.4} {:.4} {:.4}   b{k} {:.4} {:.4} {:.4}",
            p.x, p.y, p.z, pts.basal[k].x, pts.basal[k].y, pts.basal[k].z
        );
    }
    for (j, jn) in t.junctions.iter().enumerate() {
        if jn.cells.contains(&(c as u32)) && !jn.is_collapsed() {
            println!(
                "  junction {j} cells {:?} verts {:?} len {:?} prev {:.5} tension {:.4}",
                jn.cells,
                jn.vertices,
                junction_lengths(t, j),
                sim.dynamics.previous_lengths[j],
                sim.dynamics.tensions[j]
            );
        }
    }
    for r in &t.rosettes {
        if r.cells.contains(&(c as u32)) {
            println!("  rosette {:?}", r);
        }
    }
}

fn main() {
    let path = std::env::args().nth(1).unwrap();
    let cell: Option<usize> = std::env::args().nth(2).and_then(|s| s.parse().ok());
    let mut sim = SimState::load(std::path::Path::new(&path))
        .unwrap()
        .into_simulation()
        .unwrap();
    println!("t = {} counts {:?}", sim.time(), sim.dynamics.t1_counts);
    if let Some(c) = cell {
        describe(&sim, c);
    }
    let mut last = sim.dynamics.t1_counts;
    loop {
        let r = sim.step();
        let inv = epimorph_core::geometry::inverted_cells(&sim.tissue);
        let cnt = sim.dynamics.t1_counts;
        if cnt.refused() != last.refused() {
            if let Some(c) = cell {
                let _ = c;
            }
        }
        last = cnt;
        if let Err(e) = r {
            println!("step error at {}: {e}", sim.time());
            break;
        }
        if !inv.is_empty() {
            println!("t = {}: inverted {:?}; counts {:?}", sim.time(), inv, cnt);
            for &c in &inv {
                describe(&sim, c);
            }
            break;
        }
    }
}
