//! The initial honeycomb of hexagonal prisms, sized to the flat equilibrium prism.

use std::collections::HashMap;

use crate::{Junction, PeriodicBox, Tissue, V3};

/// Apical (= basal) area of the flat equilibrium prism of volume 1,
/// a0 = (√3/2)^(1/3) (α+β)^(−2/3).
pub fn flat_area(alpha_plus_beta: f64) -> f64 {
    (3f64.sqrt() / 2.0).powf(1.0 / 3.0) * alpha_plus_beta.powf(-2.0 / 3.0)
}

/// Height of the flat equilibrium prism, h0 = (√3/2)^(−1/3) (α+β)^(2/3) = 1/a0.
pub fn flat_height(alpha_plus_beta: f64) -> f64 {
    (3f64.sqrt() / 2.0).powf(-1.0 / 3.0) * alpha_plus_beta.powf(2.0 / 3.0)
}

/// Errors in the generator's arguments.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GenerateError {
    #[error("rows must be even and at least 4, got {0}")]
    Rows(usize),
    #[error("cols must be at least 4, got {0}")]
    Cols(usize),
    #[error("cell area must be positive and finite, got {0}")]
    Area(f64),
}

/// The flat equilibrium honeycomb of `rows × cols` prisms for tissue tension α+β.
///
/// Rows of pointy-top hexagons are offset by half a cell, so `rows` must be even;
/// with `rows = cols` the box has the paper's aspect 1 : √3/2.
pub fn honeycomb(rows: usize, cols: usize, alpha_plus_beta: f64) -> Result<Tissue, GenerateError> {
    honeycomb_with_area(rows, cols, flat_area(alpha_plus_beta))
}

/// A flat honeycomb of regular hexagonal prisms of face area `area` and volume 1
/// (height 1/area); basal face at z = 0, apical at z = 1/area.
pub fn honeycomb_with_area(rows: usize, cols: usize, area: f64) -> Result<Tissue, GenerateError> {
    if rows < 4 || !rows.is_multiple_of(2) {
        return Err(GenerateError::Rows(rows));
    }
    if cols < 4 {
        return Err(GenerateError::Cols(cols));
    }
    if !(area > 0.0 && area.is_finite()) {
        return Err(GenerateError::Area(area));
    }
    let side = (2.0 * area / (3.0 * 3f64.sqrt())).sqrt();
    let width = 3f64.sqrt() * side;
    let bbox = PeriodicBox::new(cols as f64 * width, rows as f64 * 1.5 * side);
    let height = 1.0 / area;

    // Vertices are found by their position on a lattice fine enough to tell them
    // apart: x in units of width/2, y in units of side/2, both modulo the box.
    let (nx, ny) = (2 * cols as i64, 3 * rows as i64);
    let mut index: HashMap<(i64, i64), u32> = HashMap::new();
    let mut apical = Vec::new();
    let mut basal = Vec::new();
    let mut cells = Vec::with_capacity(rows * cols);
    for r in 0..rows {
        for c in 0..cols {
            // Centre at lattice (2c + r mod 2 + 1, 3r + 1).
            let (cx, cy) = (2 * c as i64 + (r % 2) as i64 + 1, 3 * r as i64 + 1);
            // Counter-clockwise from the lower-right corner (angle −30°).
            let corners = [(1, -1), (1, 1), (0, 2), (-1, 1), (-1, -1), (0, -2)];
            let ring = corners
                .iter()
                .map(|&(dx, dy)| {
                    let key = ((cx + dx).rem_euclid(nx), (cy + dy).rem_euclid(ny));
                    *index.entry(key).or_insert_with(|| {
                        let p = V3::new(key.0 as f64 * width / 2.0, key.1 as f64 * side / 2.0, 0.0);
                        apical.push(p + V3::new(0.0, 0.0, height));
                        basal.push(p);
                        (apical.len() - 1) as u32
                    })
                })
                .collect();
            cells.push(ring);
        }
    }
    let junctions = junctions_of(&cells);
    Ok(Tissue {
        bbox,
        apical,
        basal,
        cells,
        junctions,
        rosettes: Vec::new(),
    })
}

/// Junctions of a set of counter-clockwise rings: each undirected edge once, with
/// the cell that traverses it forward first.
pub fn junctions_of(cells: &[Vec<u32>]) -> Vec<Junction> {
    let mut seen: HashMap<(u32, u32), usize> = HashMap::new();
    let mut junctions: Vec<Junction> = Vec::new();
    for (c, ring) in cells.iter().enumerate() {
        for k in 0..ring.len() {
            let (a, b) = (ring[k], ring[(k + 1) % ring.len()]);
            if let Some(&j) = seen.get(&(b, a)) {
                junctions[j].cells[1] = c as u32;
            } else {
                seen.insert((a, b), junctions.len());
                junctions.push(Junction {
                    vertices: [a, b],
                    cells: [c as u32, u32::MAX],
                });
            }
        }
    }
    junctions
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn honeycomb_counts_and_validity() {
        for (rows, cols) in [(4, 4), (6, 5), (8, 12), (64, 64)] {
            let t = honeycomb(rows, cols, 2.0).unwrap();
            assert_eq!(t.n_cells(), rows * cols);
            assert_eq!(t.n_vertices(), 2 * rows * cols);
            assert_eq!(t.junctions.len(), 3 * rows * cols);
            t.validate().unwrap();
        }
    }

    #[test]
    fn paper_patch_has_the_paper_aspect() {
        let t = honeycomb(64, 64, 2.0).unwrap();
        assert!((t.bbox.ly / t.bbox.lx - 3f64.sqrt() / 2.0).abs() < 1e-12);
    }

    #[test]
    fn bad_sizes_are_refused() {
        assert_eq!(honeycomb(5, 8, 2.0).unwrap_err(), GenerateError::Rows(5));
        assert_eq!(honeycomb(2, 8, 2.0).unwrap_err(), GenerateError::Rows(2));
        assert_eq!(honeycomb(4, 3, 2.0).unwrap_err(), GenerateError::Cols(3));
        assert!(honeycomb_with_area(4, 4, -1.0).is_err());
    }

    #[test]
    fn closed_forms_agree() {
        for s in [1.0, 2.0, 3.0] {
            assert!((flat_area(s) * flat_height(s) - 1.0).abs() < 1e-14);
        }
    }
}
