use super::*;

use crate::constraint::tests::uniform;

/// A tissue of irregular, non-planar cells of 3 to 9 sides (a honeycomb
/// after T1s and noise), and a few degenerate faces.
fn rough_tissue() -> Tissue {
    let mut t = crate::honeycomb(8, 8, 2.0).unwrap();
    let mut rnd = uniform(17);
    for v in 0..t.n_vertices() {
        let d = V3::new(0.3 * rnd(), 0.3 * rnd(), 0.4 * rnd());
        t.apical[v] += d;
        t.basal[v] += V3::new(0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd());
    }
    t.wrap_positions();
    // Ring sizes from 3 up: rosettes on a spread of junctions, half of
    // them resolved.
    let mut merged = 0;
    for j in (0..t.junctions.len()).step_by(5) {
        if crate::topology::merge_junction(&mut t, j, 0).is_ok() {
            merged += 1;
        }
    }
    assert!(merged > 5, "{merged} rosettes");
    for r in (0..t.rosettes.len()).rev().step_by(2) {
        crate::topology::split_rosette(&mut t, r, 0.0005);
    }
    // A degenerate apical face: one cell's ring collapsed onto a point.
    let ring = t.cells[3].clone();
    for &v in &ring {
        t.apical[v as usize] = t.apical[ring[0] as usize];
    }
    t
}

/// Every output of a block pass over the whole tissue, as bits.
fn run(path: Path, t: &Tissue) -> Vec<(&'static str, Vec<u64>)> {
    let n = t.n_cells();
    let entries: usize = t.cells.iter().map(Vec::len).sum();
    let mut e = vec![f64::NAN; n];
    let (mut ea, mut eb) = (vec![V3::zeros(); entries], vec![V3::zeros(); entries]);
    let mut v = vec![f64::NAN; n];
    let (mut va, mut vb) = (vec![V3::zeros(); entries], vec![V3::zeros(); entries]);
    let mut vol = vec![f64::NAN; n];
    block_pass(
        path,
        t,
        0..n,
        BlockOut {
            surface: Some((0.6, 1.4, (&mut e, &mut ea, &mut eb))),
            volume_grad: Some((&mut v, &mut va, &mut vb)),
            volume: Some(&mut vol),
            skip: None,
        },
    );
    assert!(e.iter().chain(&v).chain(&vol).all(|x| x.is_finite()));
    let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect();
    let flat = |g: &[V3]| {
        g.iter()
            .flat_map(|v| v.iter().map(|x| x.to_bits()))
            .collect()
    };
    vec![
        ("surface energies", bits(&e)),
        ("surface gradients, apical", flat(&ea)),
        ("surface gradients, basal", flat(&eb)),
        ("volumes", bits(&v)),
        ("volume gradients, apical", flat(&va)),
        ("volume gradients, basal", flat(&vb)),
        ("volumes alone", bits(&vol)),
    ]
}

fn assert_paths_agree(t: &Tissue) {
    let reference = run(Path::Scalar, t);
    for path in Path::available() {
        for ((what, got), (_, want)) in run(path, t).iter().zip(&reference) {
            assert!(got == want, "{path:?}: {what} differ from the scalar pass");
        }
    }
}

/// Cells of every ring size from 3 to beyond [`MAX_RING`], skew and
/// non-planar, many straddling the box's edge, their vertices numbered at
/// random (so each counts a random set of its lateral quads), some with
/// a collapsed face; five of each size, so that groups fill lanes unevenly.
fn ring_zoo() -> Tissue {
    let mut rnd = uniform(5);
    let bbox = crate::PeriodicBox::new(6.0, 5.0);
    let (mut apical, mut basal, mut cells) = (Vec::new(), Vec::new(), Vec::new());
    for n in 3..=MAX_RING + 2 {
        for copy in 0..5 {
            let centre = V3::new(6.0 * (rnd() + 0.5), 5.0 * (rnd() + 0.5), rnd());
            let first = apical.len() as u32;
            for k in 0..n {
                let a = std::f64::consts::TAU * (k as f64 + 0.3 * rnd()) / n as f64;
                let r = 0.6 * (1.0 + 0.4 * rnd());
                let mut p = centre + V3::new(r * a.cos(), r * a.sin(), 0.3 * rnd());
                if copy == 4 && n % 3 == 0 {
                    p = centre;
                }
                apical.push(bbox.wrap(p));
                basal.push(bbox.wrap(p) + V3::new(0.2 * rnd(), 0.2 * rnd(), -1.0 + 0.3 * rnd()));
            }
            let mut ring: Vec<u32> = (first..first + n as u32).collect();
            // Renumber the ring's vertices at random, keeping its order.
            let mut ids = ring.clone();
            for i in (1..n).rev() {
                let j = ((rnd() + 0.5) * (i + 1) as f64) as usize % (i + 1);
                ids.swap(i, j);
            }
            let (a0, b0): (Vec<V3>, Vec<V3>) = ring
                .iter()
                .map(|&v| (apical[v as usize], basal[v as usize]))
                .unzip();
            for (k, &id) in ids.iter().enumerate() {
                apical[id as usize] = a0[k];
                basal[id as usize] = b0[k];
            }
            ring.copy_from_slice(&ids);
            cells.push(ring);
        }
    }
    Tissue {
        bbox,
        apical,
        basal,
        cells,
        junctions: Vec::new(),
        rosettes: Vec::new(),
    }
}

/// The lane paths against the scalar reference on cells of every ring size.
#[test]
fn every_ring_size_gives_the_scalar_bits() {
    assert_paths_agree(&ring_zoo());
}

/// `t` with every seventh vertex moved by whole box lengths out of the
/// box (as no step leaves it, but a caller may): the same cells, whose
/// separations the box now shifts by rounded multiples.
fn unwrapped(t: &Tissue) -> Tissue {
    let mut u = t.clone();
    let (lx, ly) = (t.bbox.lx, t.bbox.ly);
    for v in (0..u.n_vertices()).step_by(7) {
        let shift = V3::new(2.0 * lx * (1 + v % 3) as f64, -3.0 * ly, 0.0);
        u.apical[v] += shift;
        u.basal[v] += shift;
    }
    let seen = |t: &Tissue| -> Vec<V3> {
        t.cells
            .iter()
            .flat_map(|r| {
                r.iter()
                    .map(|&v| t.seen_from(r[0] as usize, v as usize, Layer::Apical))
            })
            .collect()
    };
    for (a, b) in seen(&u).iter().zip(seen(t)) {
        assert!((a - b).norm() < 1e-12, "{a} vs {b}");
    }
    u
}

/// Positions outside the box take the box's rounded shift, in lanes as
/// in the scalar pass.
#[test]
fn far_images_give_the_scalar_bits() {
    assert_paths_agree(&unwrapped(&ring_zoo()));
}

/// The step control's window on every path, against the scalar one:
/// junctions inside, entering and leaving the T1 window, edges of zero
/// length, collapsed junctions, a deforming box; and the minimum is that
/// of the junction that sets it wherever it lies among the lanes.
#[test]
fn the_t1_window_has_the_scalar_bits() {
    let mut rnd = uniform(29);
    // A noisy honeycomb (every junction far above l0), and the same with
    // every seventh junction inside the window, opening fast.
    let mut long = crate::honeycomb(8, 8, 2.0).unwrap();
    for p in long.apical.iter_mut().chain(long.basal.iter_mut()) {
        *p += V3::new(0.1 * rnd(), 0.1 * rnd(), 0.1 * rnd());
    }
    long.wrap_positions();
    let mut v = crate::energy::Gradient::zeros(long.n_vertices());
    for g in v.iter_mut() {
        *g = V3::new(rnd(), rnd(), rnd()) * 0.01;
    }
    let mut short = long.clone();
    let mut opening = v.clone();
    for k in (0..short.junctions.len()).step_by(7) {
        let [v0, v1] = short.junctions[k].vertices.map(|v| v as usize);
        let e = short.edge(v0, v1, Layer::Apical).normalize();
        short.apical[v1] = short
            .bbox
            .wrap(short.apical[v0] + e * (0.009 * (rnd() + 0.5)));
        // The basal edge as short: v1's lateral edge that of v0.
        short.basal[v1] = short.apical[v1] + short.basal[v0] - short.apical[v0];
        for layer in [&mut opening.apical, &mut opening.basal] {
            layer[v1] += e;
            layer[v0] -= e;
        }
    }
    let minus = |g: &crate::energy::Gradient| {
        let mut m = g.clone();
        m.iter_mut().for_each(|x| *x = -*x);
        m
    };
    // Entering, leaving and shrinking inside the window each set the step
    // in one of these cases (and rosettes, their fresh junctions and a
    // zero-length edge in the last).
    let mut rough = rough_tissue();
    let mut vr = crate::energy::Gradient::zeros(rough.n_vertices());
    vr.iter_mut()
        .for_each(|g| *g = V3::new(rnd(), rnd(), rnd()));
    // A junction whose apical edge has no length and whose basal edge
    // closes fast: it sets the step through its basal rate alone.
    let (_, j) = rough.live_junctions().next().unwrap();
    let [v0, v1] = j.vertices.map(|v| v as usize);
    rough.apical[v1] = rough.apical[v0];
    rough.basal[v1] = rough.basal[v0] + V3::new(0.004, 0.0, 0.0);
    vr.basal[v1] = V3::new(-10.0, 0.0, 0.0);
    let far = unwrapped(&rough);
    let cases = [
        (&far, vr.clone()),
        (&long, v.clone()),
        (&long, minus(&v)),
        (&short, opening.clone()),
        (&short, minus(&opening)),
        (&rough, vr),
    ];
    let mut bounds = std::collections::BTreeSet::new();
    for (t, v) in &cases {
        for affine in [(0.0, 0.0), (-2.5e-4, 0.0), (-1e-3, 3e-4)] {
            let want = crate::stepcontrol::t1_window_dt_scalar(t, v, affine, 0.01);
            assert!(want.is_finite() && want > 0.0, "{want}");
            bounds.insert(want.to_bits());
            for path in Path::available() {
                let got = t1_window_dt(path, t, v, affine, 0.01);
                assert_eq!(got.to_bits(), want.to_bits(), "{path:?} {affine:?}");
            }
        }
    }
    assert!(bounds.len() >= 10, "the cases set different steps");
    let still = crate::energy::Gradient::zeros(short.n_vertices());
    for path in Path::available() {
        assert_eq!(
            t1_window_dt(path, &short, &still, (0.0, 0.0), 0.01),
            f64::INFINITY
        );
    }
}

/// The junctions' mean lengths on every path, against the scalar ones.
#[test]
fn junction_lengths_have_the_scalar_bits() {
    let rough = rough_tissue();
    assert!(rough.junctions.iter().any(|j| j.is_collapsed()));
    for t in [&rough, &unwrapped(&rough)] {
        let mut want = Vec::new();
        mean_junction_lengths(Path::Scalar, t, &mut want);
        for (k, w) in want.iter().enumerate() {
            if !t.junctions[k].is_collapsed() {
                let (la, lb) = crate::geometry::junction_lengths(t, k);
                assert_eq!(w.to_bits(), (0.5 * (la + lb)).to_bits());
            }
        }
        for path in Path::available() {
            let mut got = vec![1.0; 3];
            mean_junction_lengths(path, t, &mut got);
            assert_eq!(got.len(), t.junctions.len());
            for (k, (g, w)) in got.iter().zip(&want).enumerate() {
                if !t.junctions[k].is_collapsed() {
                    assert_eq!(g.to_bits(), w.to_bits(), "{path:?}: junction {k}");
                }
            }
        }
    }
}

/// The active tensions' gradient on every path, against the scalar one:
/// tensions of both signs and zeros, collapsed junctions, an edge of no
/// length, positions outside the box.
#[test]
fn the_line_gradient_has_the_scalar_bits() {
    let mut rough = rough_tissue();
    let (_, j) = rough.live_junctions().next().unwrap();
    let [v0, v1] = j.vertices.map(|v| v as usize);
    rough.apical[v1] = rough.apical[v0];
    let mut rnd = uniform(41);
    let gamma: Vec<f64> = (0..rough.junctions.len())
        .map(|k| if k % 5 == 2 { 0.0 } else { rnd() })
        .collect();
    for t in [&rough, &unwrapped(&rough)] {
        let mut start = crate::energy::Gradient::zeros(t.n_vertices());
        start
            .iter_mut()
            .for_each(|g| *g = V3::new(rnd(), rnd(), rnd()));
        let mut want = start.clone();
        crate::active::add_line_gradient_scalar(t, &gamma, &mut want);
        assert!(want != start);
        for path in Path::available() {
            let mut got = start.clone();
            add_line_gradient(path, t, &gamma, &mut got);
            for (g, w) in got.iter().zip(want.iter()) {
                let bits = |v: &V3| v.map(f64::to_bits);
                assert_eq!(bits(g), bits(w), "{path:?}");
            }
        }
    }
}

/// Skipped cells keep their outputs; the others get the full pass's.
#[test]
fn skipped_cells_are_left_as_they_are() {
    let t = ring_zoo();
    let n = t.n_cells();
    let skip: Vec<bool> = (0..n).map(|c| c % 3 == 1).collect();
    let mut full = vec![0.0; n];
    block_pass(
        Path::Scalar,
        &t,
        0..n,
        BlockOut {
            volume: Some(&mut full),
            ..Default::default()
        },
    );
    for path in Path::available() {
        let mut v = vec![f64::NAN; n];
        block_pass(
            path,
            &t,
            0..n,
            BlockOut {
                volume: Some(&mut v),
                skip: Some(&skip),
                ..Default::default()
            },
        );
        for c in 0..n {
            if skip[c] {
                assert!(v[c].is_nan(), "{path:?}: cell {c} was skipped");
            } else {
                assert_eq!(v[c].to_bits(), full[c].to_bits(), "{path:?}: cell {c}");
            }
        }
    }
}

/// Every lane path gives the scalar reference's bits on every term, for
/// every ring size present, degenerate faces included.
#[test]
fn lanes_give_the_scalar_bits() {
    let t = rough_tissue();
    let sizes: std::collections::BTreeSet<usize> = t.cells.iter().map(Vec::len).collect();
    assert!(sizes.len() >= 4, "ring sizes {sizes:?}");
    assert_paths_agree(&t);
}
