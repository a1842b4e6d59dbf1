//! Excursion sets: the connected regions of the height field above +k·δz
//! (crests, bumps) and below −k·δz (grooves, pits), δz the field's standard
//! deviation.
//!
//! Regions are 4-connected sets of grid nodes on the torus, found by a flood
//! fill that carries unwrapped coordinates: meeting an already-visited node of
//! the same region at a different image means the region wraps around the box
//! (it spans it: a stripe does, a bump never). Per region: area A, and the
//! elongation P²/(4πA), P the perimeter: 1 for a disc, about ℓ/(πw) for a ridge
//! of length ℓ and width w, and large for a branched maze, which a gyration
//! tensor would call round. P counts the region's boundary edges on the grid,
//! scaled by π/4 (the mean ratio of Euclidean to grid-edge length over
//! orientations). Regions smaller than one cell are noise and are dropped.

use serde::{Deserialize, Serialize};

use crate::field::HeightGrid;

/// Threshold k in units of the field's standard deviation.
pub const LEVEL: f64 = 1.0;

/// Statistics of the regions on one side of the threshold.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExcursionSet {
    /// Number of regions.
    pub count: usize,
    /// Fraction of the box they cover.
    pub area_fraction: f64,
    /// Mean region area in cell areas.
    pub mean_area: f64,
    /// Area-weighted mean elongation.
    pub elongation: f64,
    /// Fraction of the set's area in regions that wrap around the box.
    pub spanning_fraction: f64,
}

/// One connected region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Region {
    pub nodes: usize,
    pub elongation: f64,
    /// How the region wraps around the torus: not at all, along one
    /// direction (a band), or along two (a network).
    pub wrap: Wrap,
}

/// The loops a region of the torus holds that go around the box, as box
/// windings (p, q): p times along x and q times along y.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Wrap {
    /// An island: every loop in it can be shrunk to a point.
    None,
    /// A band: every loop around the box winds along this one primitive
    /// direction (p ≥ 0, and q > 0 where p = 0).
    Band(i64, i64),
    /// A network: loops along two independent directions.
    Network,
}

impl Wrap {
    /// The wrap after meeting a loop of winding `w` (non-zero).
    fn with(self, w: (i64, i64)) -> Self {
        let g = gcd(w.0.abs(), w.1.abs());
        let (p, q) = (w.0 / g, w.1 / g);
        let (p, q) = if p < 0 || (p == 0 && q < 0) {
            (-p, -q)
        } else {
            (p, q)
        };
        match self {
            Wrap::None => Wrap::Band(p, q),
            Wrap::Band(a, b) if (a, b) == (p, q) => self,
            _ => Wrap::Network,
        }
    }
}

fn gcd(a: i64, b: i64) -> i64 {
    if b == 0 { a } else { gcd(b, a % b) }
}

/// The regions above `+LEVEL·δz` and below `−LEVEL·δz`; `cell_area` is the
/// area of one cell (regions smaller than it are dropped).
pub fn excursion_sets(grid: &HeightGrid, cell_area: f64) -> (ExcursionSet, ExcursionSet) {
    let dz = grid.std();
    let mean = grid.values.iter().sum::<f64>() / grid.values.len() as f64;
    let above = regions(grid, |v| v - mean > LEVEL * dz && dz > 0.0);
    let below = regions(grid, |v| mean - v > LEVEL * dz && dz > 0.0);
    let node_area = grid.dx * grid.dy;
    let summarise = |rs: Vec<Region>| {
        let kept: Vec<Region> = rs
            .into_iter()
            .filter(|r| r.nodes as f64 * node_area >= cell_area)
            .collect();
        let nodes: usize = kept.iter().map(|r| r.nodes).sum();
        let total = grid.values.len() as f64;
        let weighted = |f: fn(&Region) -> f64| {
            if nodes == 0 {
                0.0
            } else {
                kept.iter().map(|r| r.nodes as f64 * f(r)).sum::<f64>() / nodes as f64
            }
        };
        ExcursionSet {
            count: kept.len(),
            area_fraction: nodes as f64 / total,
            mean_area: if kept.is_empty() {
                0.0
            } else {
                nodes as f64 * node_area / kept.len() as f64 / cell_area
            },
            elongation: weighted(|r| r.elongation),
            spanning_fraction: weighted(|r| if r.wrap == Wrap::None { 0.0 } else { 1.0 }),
        }
    };
    (summarise(above), summarise(below))
}

/// The 4-connected regions of the nodes whose value is `inside`.
pub(crate) fn regions(grid: &HeightGrid, inside: impl Fn(f64) -> bool) -> Vec<Region> {
    let (nx, ny) = (grid.nx as i64, grid.ny as i64);
    // Unwrapped (i, j) of each visited node.
    let mut seen: Vec<Option<(i64, i64)>> = vec![None; grid.values.len()];
    let mut out = Vec::new();
    let mut stack = Vec::new();
    for start in 0..grid.values.len() {
        if seen[start].is_some() || !inside(grid.values[start]) {
            continue;
        }
        let s = (start as i64 % nx, start as i64 / nx);
        seen[start] = Some(s);
        stack.push(s);
        let mut nodes = 0usize;
        let mut wrap = Wrap::None;
        let mut perimeter = 0.0;
        while let Some((i, j)) = stack.pop() {
            nodes += 1;
            for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
                let (a, b) = (i + di, j + dj);
                let k = grid.index(a, b);
                if !inside(grid.values[k]) {
                    perimeter += if di == 0 { grid.dx } else { grid.dy };
                    continue;
                }
                match seen[k] {
                    None => {
                        seen[k] = Some((a, b));
                        stack.push((a, b));
                    }
                    Some(u) if u != (a, b) => {
                        wrap = wrap.with(((a - u.0) / nx, (b - u.1) / ny));
                    }
                    Some(_) => {}
                }
            }
        }
        let area = nodes as f64 * grid.dx * grid.dy;
        let perimeter = std::f64::consts::FRAC_PI_4 * perimeter;
        out.push(Region {
            nodes,
            elongation: perimeter * perimeter / (4.0 * std::f64::consts::PI * area),
            wrap,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::synthetic::{dist2, grid_of};
    use std::f64::consts::TAU;

    fn grid(lx: f64, ly: f64, f: impl Fn(f64, f64) -> f64) -> HeightGrid {
        grid_of(lx, ly, 48, f)
    }

    #[test]
    fn stripes_span_the_box() {
        let (lx, ly) = (40.0, 40.0);
        let g = grid(lx, ly, |x, _| (TAU * 4.0 * x / lx).sin());
        let (up, down) = excursion_sets(&g, 1.0);
        assert_eq!((up.count, down.count), (4, 4));
        assert_eq!(up.spanning_fraction, 1.0);
        assert_eq!(down.spanning_fraction, 1.0);
        assert!(up.elongation > 3.0, "{up:?}");
    }

    #[test]
    fn gaussian_bumps_are_compact_and_outnumber_pits() {
        let (lx, ly) = (40.0, 40.0);
        let centres: Vec<(f64, f64)> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (5.0 + 10.0 * i as f64, 5.0 + 10.0 * j as f64)))
            .collect();
        let g = grid(lx, ly, |x, y| {
            centres
                .iter()
                .map(|&c| (-dist2((x, y), c, lx, ly) / (2.0 * 1.5 * 1.5)).exp())
                .sum()
        });
        let (up, down) = excursion_sets(&g, 1.0);
        assert_eq!(up.count, 16, "{up:?}");
        assert_eq!(up.spanning_fraction, 0.0);
        assert!(up.elongation < 1.6, "{up:?}");
        assert!(up.mean_area > 3.0 && up.mean_area < 40.0, "{up:?}");
        // The table between bumps is flat, never a full δz below the mean.
        assert_eq!(down.count, 0, "{down:?}");
    }

    #[test]
    fn a_flat_field_has_no_regions() {
        let g = grid(10.0, 10.0, |_, _| 0.0);
        let (up, down) = excursion_sets(&g, 1.0);
        assert_eq!((up.count, down.count), (0, 0));
        assert_eq!(up.area_fraction, 0.0);
    }
}
