//! Per-cell samples of a tissue state, and their height field resampled onto a
//! regular periodic grid, where gradients and excursion sets are well defined.
//!
//! The grid value at node g is the Gaussian-weighted mean of the cell heights,
//! z(g) = Σ_i w_i z_i / Σ_i w_i with w_i = exp(−|r_i − g|²/(2s²)) over minimum
//! images, s = ¾ of the mean cell spacing ℓ = √(L_x L_y / N): it removes the
//! cell-scale graininess and keeps every feature at least two cells wide.

use epimorph_core::geometry::cell_geometry;
use epimorph_core::{Simulation, Tissue, flat_height};

/// The columns of a cell's row in `scene.json`.
pub const SCENE_COLUMNS: [&str; 8] = [
    "x",
    "y",
    "z",
    "basal_x",
    "basal_y",
    "basal_z",
    "neighbours",
    "rho",
];

/// What the classifier knows of one cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellSample {
    /// In-plane position of the apical face centre.
    pub x: f64,
    pub y: f64,
    /// Apical height (the mean over cells removed).
    pub z: f64,
    /// The basal face centre: in-plane position and height (upward, the
    /// mean over cells removed).
    pub basal_x: f64,
    pub basal_y: f64,
    pub basal_z: f64,
    /// Number of neighbours.
    pub neighbours: u32,
    /// Thickness modulation ρ = (h − h0)/h0 (paper Eq. 10).
    pub rho: f64,
}

/// The cells of one state in their periodic box: what a label is computed
/// from, kept with every run (`scene.json`, [`Scene::to_json`]) so that a
/// change of the rules relabels results whose states are not kept.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub lx: f64,
    pub ly: f64,
    pub cells: Vec<CellSample>,
}

impl Scene {
    /// Samples of a tissue at tissue tension α+β (h0 is the flat honeycomb height).
    pub fn of(t: &Tissue, alpha_plus_beta: f64) -> Self {
        let h0 = flat_height(alpha_plus_beta);
        let geometry = cell_geometry(t);
        let n = geometry.len() as f64;
        let mean = geometry.iter().map(|g| g.apical_centroid.z).sum::<f64>() / n;
        let basal_mean = geometry.iter().map(|g| g.basal_centroid.z).sum::<f64>() / n;
        let cells = geometry
            .iter()
            .zip(t.neighbour_counts())
            .map(|(g, n)| CellSample {
                x: g.apical_centroid.x.rem_euclid(t.bbox.lx),
                y: g.apical_centroid.y.rem_euclid(t.bbox.ly),
                z: g.apical_centroid.z - mean,
                basal_x: g.basal_centroid.x.rem_euclid(t.bbox.lx),
                basal_y: g.basal_centroid.y.rem_euclid(t.bbox.ly),
                basal_z: g.basal_centroid.z - basal_mean,
                neighbours: n as u32,
                rho: (g.height - h0) / h0,
            })
            .collect();
        Self {
            lx: t.bbox.lx,
            ly: t.bbox.ly,
            cells,
        }
    }

    /// The scene of a simulation state.
    pub fn of_simulation(sim: &Simulation) -> Self {
        Self::of(&sim.tissue, sim.params.alpha_plus_beta())
    }

    /// The scene's mirror image through the tissue's mid-plane (z → −z,
    /// apical ↔ basal): the state at β−α of the opposite sign whose apical
    /// surface is this one's basal surface, seen from below. Exact: the
    /// mirror of the mirror is the scene, bit for bit.
    pub fn mirrored(&self) -> Self {
        Self {
            lx: self.lx,
            ly: self.ly,
            cells: self
                .cells
                .iter()
                .map(|c| CellSample {
                    x: c.basal_x,
                    y: c.basal_y,
                    z: -c.basal_z,
                    basal_x: c.x,
                    basal_y: c.y,
                    basal_z: -c.z,
                    ..*c
                })
                .collect(),
        }
    }

    /// A scene of heights only (every cell hexagonal, ρ = 0, the basal
    /// surface a copy of the apical one): synthetic fields.
    pub fn of_heights(lx: f64, ly: f64, points: &[(f64, f64)], z: &[f64]) -> Self {
        assert_eq!(points.len(), z.len());
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        Self {
            lx,
            ly,
            cells: points
                .iter()
                .zip(z)
                .map(|(&(x, y), &z)| CellSample {
                    x,
                    y,
                    z: z - mean,
                    basal_x: x,
                    basal_y: y,
                    basal_z: z - mean,
                    neighbours: 6,
                    rho: 0.0,
                })
                .collect(),
        }
    }

    /// The scene as `scene.json`: the box and one row per cell, in
    /// [`SCENE_COLUMNS`] order, every number to its last bit.
    pub fn to_json(&self) -> String {
        let cells: Vec<[f64; 8]> = self
            .cells
            .iter()
            .map(|c| {
                [
                    c.x,
                    c.y,
                    c.z,
                    c.basal_x,
                    c.basal_y,
                    c.basal_z,
                    f64::from(c.neighbours),
                    c.rho,
                ]
            })
            .collect();
        serde_json::json!({
            "lx": self.lx,
            "ly": self.ly,
            "columns": SCENE_COLUMNS,
            "cells": cells,
        })
        .to_string()
    }

    /// The inverse of [`Scene::to_json`]; `Err` says what does not fit.
    pub fn from_json(text: &str) -> Result<Self, String> {
        #[derive(serde::Deserialize)]
        struct File {
            lx: f64,
            ly: f64,
            columns: Vec<String>,
            cells: Vec<[f64; 8]>,
        }
        let f: File = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if f.columns != SCENE_COLUMNS {
            return Err(format!(
                "columns {:?}, expected {SCENE_COLUMNS:?}",
                f.columns
            ));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(f.lx) || !positive(f.ly) || f.cells.is_empty() {
            return Err("expected a positive box and at least one cell".into());
        }
        let mut cells = Vec::with_capacity(f.cells.len());
        for (i, c) in f.cells.iter().enumerate() {
            let n = c[6];
            if c.iter().any(|v| !v.is_finite()) || n.fract() != 0.0 || !(3.0..=64.0).contains(&n) {
                return Err(format!("cell {i}: {c:?} is not a cell's row"));
            }
            cells.push(CellSample {
                x: c[0],
                y: c[1],
                z: c[2],
                basal_x: c[3],
                basal_y: c[4],
                basal_z: c[5],
                neighbours: n as u32,
                rho: c[7],
            });
        }
        Ok(Self {
            lx: f.lx,
            ly: f.ly,
            cells,
        })
    }

    /// Mean distance between cell centres, √(L_x L_y / N).
    pub fn spacing(&self) -> f64 {
        (self.lx * self.ly / self.cells.len() as f64).sqrt()
    }

    pub fn points(&self) -> Vec<(f64, f64)> {
        self.cells.iter().map(|c| (c.x, c.y)).collect()
    }

    pub fn heights(&self) -> Vec<f64> {
        self.cells.iter().map(|c| c.z).collect()
    }
}

/// A periodic scalar field on an `nx × ny` grid of spacing `dx × dy`, row-major
/// in y (index `j * nx + i` is the node at (i dx, j dy)).
#[derive(Clone, Debug, PartialEq)]
pub struct HeightGrid {
    pub nx: usize,
    pub ny: usize,
    pub dx: f64,
    pub dy: f64,
    pub values: Vec<f64>,
}

impl HeightGrid {
    /// The scene's heights resampled with nodes about half a cell spacing apart.
    pub fn of_heights(scene: &Scene) -> Self {
        let ell = scene.spacing();
        let nx = ((2.0 * scene.lx / ell).ceil() as usize).max(4);
        let ny = ((2.0 * scene.ly / ell).ceil() as usize).max(4);
        let (dx, dy) = (scene.lx / nx as f64, scene.ly / ny as f64);
        let s = 0.75 * ell;
        let cutoff = 4.0 * s;
        let (reach_x, reach_y) = ((cutoff / dx).ceil() as i64, (cutoff / dy).ceil() as i64);
        let mut sum = vec![0.0; nx * ny];
        let mut weight = vec![0.0; nx * ny];
        for c in &scene.cells {
            let (ci, cj) = ((c.x / dx).round() as i64, (c.y / dy).round() as i64);
            for dj in -reach_y..=reach_y {
                for di in -reach_x..=reach_x {
                    let (gi, gj) = (ci + di, cj + dj);
                    let (rx, ry) = (gi as f64 * dx - c.x, gj as f64 * dy - c.y);
                    let r2 = rx * rx + ry * ry;
                    if r2 > cutoff * cutoff {
                        continue;
                    }
                    let w = (-r2 / (2.0 * s * s)).exp();
                    let k =
                        gj.rem_euclid(ny as i64) as usize * nx + gi.rem_euclid(nx as i64) as usize;
                    sum[k] += w * c.z;
                    weight[k] += w;
                }
            }
        }
        let values = sum
            .iter()
            .zip(&weight)
            .map(|(s, w)| if *w > 0.0 { s / w } else { 0.0 })
            .collect();
        Self {
            nx,
            ny,
            dx,
            dy,
            values,
        }
    }

    /// Value at node (i, j), indices taken periodically.
    pub fn at(&self, i: i64, j: i64) -> f64 {
        self.values[self.index(i, j)]
    }

    pub fn index(&self, i: i64, j: i64) -> usize {
        j.rem_euclid(self.ny as i64) as usize * self.nx + i.rem_euclid(self.nx as i64) as usize
    }

    /// Central-difference gradient (∂x z, ∂y z) at every node.
    pub fn gradient(&self) -> Vec<(f64, f64)> {
        let mut g = Vec::with_capacity(self.values.len());
        for j in 0..self.ny as i64 {
            for i in 0..self.nx as i64 {
                g.push((
                    (self.at(i + 1, j) - self.at(i - 1, j)) / (2.0 * self.dx),
                    (self.at(i, j + 1) - self.at(i, j - 1)) / (2.0 * self.dy),
                ));
            }
        }
        g
    }

    /// The field smoothed by a periodic Gaussian of standard deviation `s`
    /// (separable: along x, then along y).
    pub fn smoothed(&self, s: f64) -> Self {
        let kernel = |d: f64| -> Vec<f64> {
            let reach = (3.0 * s / d).ceil() as i64;
            let w: Vec<f64> = (-reach..=reach)
                .map(|k| (-(k as f64 * d).powi(2) / (2.0 * s * s)).exp())
                .collect();
            let total: f64 = w.iter().sum();
            w.into_iter().map(|x| x / total).collect()
        };
        let (kx, ky) = (kernel(self.dx), kernel(self.dy));
        let (rx, ry) = ((kx.len() / 2) as i64, (ky.len() / 2) as i64);
        let mut along_x = self.clone();
        for j in 0..self.ny as i64 {
            for i in 0..self.nx as i64 {
                along_x.values[self.index(i, j)] = kx
                    .iter()
                    .enumerate()
                    .map(|(k, w)| w * self.at(i + k as i64 - rx, j))
                    .sum();
            }
        }
        let mut out = along_x.clone();
        for j in 0..self.ny as i64 {
            for i in 0..self.nx as i64 {
                out.values[self.index(i, j)] = ky
                    .iter()
                    .enumerate()
                    .map(|(k, w)| w * along_x.at(i, j + k as i64 - ry))
                    .sum();
            }
        }
        out
    }

    /// Standard deviation of the values about their mean.
    pub fn std(&self) -> f64 {
        let n = self.values.len() as f64;
        let mean = self.values.iter().sum::<f64>() / n;
        (self.values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
    }
}

/// Synthetic samples for tests: cell-like points and fields of known shape.
#[cfg(test)]
pub(crate) mod synthetic {
    /// Points of an `n × n` jittered grid in the box, like cell centres.
    pub fn points(lx: f64, ly: f64, n: usize) -> Vec<(f64, f64)> {
        let mut s = 12345u64;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut p = Vec::new();
        for i in 0..n {
            for j in 0..n {
                p.push((
                    (i as f64 + 0.3 * rnd()) * lx / n as f64,
                    (j as f64 + 0.3 * rnd()) * ly / n as f64,
                ));
            }
        }
        p
    }

    /// `f` sampled at `n × n` cell-like points, resampled onto the grid.
    pub fn grid_of(lx: f64, ly: f64, n: usize, f: impl Fn(f64, f64) -> f64) -> super::HeightGrid {
        let p = points(lx, ly, n);
        let z: Vec<f64> = p.iter().map(|&(x, y)| f(x, y)).collect();
        super::HeightGrid::of_heights(&super::Scene::of_heights(lx, ly, &p, &z))
    }

    /// A triangle wave of unit amplitude and period `period`: −1 at 0, 1 at
    /// half the period (a zig-zag fold's crest line, slope ±4/period).
    pub fn triangle(y: f64, period: f64) -> f64 {
        let u = (y / period).rem_euclid(1.0);
        if u < 0.5 {
            4.0 * u - 1.0
        } else {
            3.0 - 4.0 * u
        }
    }

    /// Minimum-image distance squared in an `lx × ly` box.
    pub fn dist2(a: (f64, f64), b: (f64, f64), lx: f64, ly: f64) -> f64 {
        let mut dx = (a.0 - b.0).rem_euclid(lx);
        let mut dy = (a.1 - b.1).rem_euclid(ly);
        dx = dx.min(lx - dx);
        dy = dy.min(ly - dy);
        dx * dx + dy * dy
    }
}

#[cfg(test)]
mod tests {
    use super::synthetic::points;
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn resampling_keeps_a_smooth_field_and_its_gradient() {
        let (lx, ly) = (20.0, 16.0);
        let p = points(lx, ly, 40);
        let z: Vec<f64> = p.iter().map(|&(x, _)| (TAU * 2.0 * x / lx).sin()).collect();
        let g = HeightGrid::of_heights(&Scene::of_heights(lx, ly, &p, &z));
        // Gaussian smoothing of width s damps a mode of wave number q by e^{−q²s²/2}.
        let s = 0.75 * (lx * ly / p.len() as f64).sqrt();
        let q = TAU * 2.0 / lx;
        let damp = (-q * q * s * s / 2.0).exp();
        let grad = g.gradient();
        let (mut worst, mut sq) = (0.0f64, 0.0);
        for j in 0..g.ny {
            for i in 0..g.nx {
                let x = i as f64 * g.dx;
                let k = j * g.nx + i;
                worst = worst.max((g.values[k] - damp * (q * x).sin()).abs());
                sq += (grad[k].0 - damp * q * (q * x).cos()).powi(2) + grad[k].1.powi(2);
            }
        }
        // Values to 5 % of the amplitude; gradients to 8 % of q in RMS (the
        // jitter of the sample points roughens the field on the node scale).
        assert!(worst < 0.05, "{worst}");
        let rms = (sq / g.values.len() as f64).sqrt();
        assert!(rms < 0.08 * q, "{rms}");
    }

    #[test]
    fn smoothing_conserves_the_mean_and_damps_the_variance() {
        let p = points(10.0, 10.0, 20);
        let z: Vec<f64> = (0..p.len()).map(|i| ((i * 7919) % 13) as f64).collect();
        let g = HeightGrid::of_heights(&Scene::of_heights(10.0, 10.0, &p, &z));
        let s = g.smoothed(1.0);
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        assert!((mean(&g.values) - mean(&s.values)).abs() < 1e-9);
        assert!(s.std() < g.std());
    }
}
