//! Fold bands: the topology on the torus of the height field's crests (z
//! above its mean by `LEVEL`·δz, δz the field's standard deviation) and
//! grooves (below it by as much).
//!
//! Folds that run across the box, straight or bent (longitudinal folds, a
//! herringbone), cut it into bands: regions that wrap around the box along
//! one direction, crests and grooves alternating. A labyrinth's crests and
//! grooves are a network and islands, and villi's crests are islands in a
//! network of table. Three measures, all free of the patch's size:
//! - the band fraction: the smaller of the crests' and the grooves' area
//!   fractions that lie in bands (1 for folds across the box, 0 for islands
//!   in a network);
//! - the periods: how many fold wavelengths fit across the box normal to
//!   the bands, (L_x L_y / |(p L_x, q L_y)|) / λ for bands of winding (p, q).
//!   A band on a patch only one or two wavelengths wide can be a single bent
//!   domain of a labyrinth; across many it is a fold;
//! - the band order: the nematic order of the local wave directions
//!   ([`crate::orientation`]) about the bands' normal, ⟨cos 2(θ − θ_n)⟩: 1 for
//!   straight folds along the bands, cos 2φ for a zig-zag of arms at ±φ about
//!   them, and about 0 where an isotropic field happens to wrap in bands, its
//!   folds not running along them.
//!
//! Disjoint bands of a torus are parallel, so every band, crest or groove,
//! has the same winding.
//!
//! The sets are taken a little off the mean: at the mean itself both sets of
//! an isotropic random field (a labyrinth) are at the percolation threshold,
//! and on a torus they often wrap around it along one direction, as bands; a
//! quarter δz off it, they rarely do, while folds across the box stay bands,
//! and the band order refuses the chance bands left
//! (`chance_bands_of_a_random_field_are_not_folds` counts them).

use crate::excursion::{Wrap, regions};
use crate::field::HeightGrid;

/// How far off the mean the crests and grooves are taken, in units of δz.
pub const LEVEL: f64 = 0.25;

/// The band measures of one height field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bands {
    /// The smaller of the crests' and grooves' area fractions in bands.
    pub fraction: f64,
    /// Fold wavelengths across the box normal to the bands (0 without bands).
    pub periods: f64,
    /// Order of the local wave directions about the bands' normal (0
    /// without bands).
    pub order: f64,
}

/// The bands of `grid`, whose folds have wavelength `wavelength` and local
/// wave directions `histogram` (weights of θ in equal bins over [−90°, 90°),
/// as [`crate::orientation::Orientation::histogram`]).
pub fn bands(grid: &HeightGrid, wavelength: f64, histogram: &[f64]) -> Bands {
    bands_at(grid, wavelength, histogram, LEVEL)
}

/// [`bands`] with the crests and grooves taken `level`·δz off the mean.
fn bands_at(grid: &HeightGrid, wavelength: f64, histogram: &[f64], level: f64) -> Bands {
    let n = grid.values.len() as f64;
    let mean = grid.values.iter().sum::<f64>() / n;
    let gap = level * grid.std();
    let mut winding = None;
    let mut in_bands = |inside: &dyn Fn(f64) -> bool| {
        let rs = regions(grid, inside);
        let total: usize = rs.iter().map(|r| r.nodes).sum();
        let banded: usize = rs
            .iter()
            .filter_map(|r| match r.wrap {
                Wrap::Band(p, q) => {
                    winding = Some((p, q));
                    Some(r.nodes)
                }
                _ => None,
            })
            .sum();
        if total == 0 {
            0.0
        } else {
            banded as f64 / total as f64
        }
    };
    let crests = in_bands(&|v| v - mean > gap);
    let grooves = in_bands(&|v| mean - v > gap);
    let (lx, ly) = (grid.nx as f64 * grid.dx, grid.ny as f64 * grid.dy);
    let Some((p, q)) = winding else {
        return Bands {
            fraction: 0.0,
            periods: 0.0,
            order: 0.0,
        };
    };
    let (dx, dy) = (p as f64 * lx, q as f64 * ly);
    let periods = if wavelength > 0.0 {
        lx * ly / dx.hypot(dy) / wavelength
    } else {
        0.0
    };
    // The wave direction of folds along the bands: their normal.
    let normal = dx.atan2(-dy);
    let bin = std::f64::consts::PI / histogram.len() as f64;
    let order = histogram
        .iter()
        .enumerate()
        .map(|(k, w)| {
            let theta = -std::f64::consts::FRAC_PI_2 + (k as f64 + 0.5) * bin;
            w * (2.0 * (theta - normal)).cos()
        })
        .sum();
    Bands {
        fraction: crests.min(grooves),
        periods,
        order,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::synthetic::{dist2, grid_of, triangle};
    use crate::orientation::orientation;
    use std::f64::consts::TAU;

    const L: f64 = 48.0;

    fn grid(f: impl Fn(f64, f64) -> f64) -> HeightGrid {
        grid_of(L, L, 96, f)
    }

    fn of_grid(g: &HeightGrid, wavelength: f64) -> Bands {
        bands(g, wavelength, &orientation(g, wavelength / 4.0).histogram)
    }

    fn of(f: impl Fn(f64, f64) -> f64, wavelength: f64) -> Bands {
        of_grid(&grid(f), wavelength)
    }

    #[test]
    fn straight_folds_are_bands_across_their_periods() {
        let b = of(|x, _| (TAU * 4.0 * x / L).sin(), L / 4.0);
        assert_eq!(b.fraction, 1.0);
        assert!((b.periods - 4.0).abs() < 1e-12, "{b:?}");
        // Folds along the bands, up to the histogram's 10° bins.
        assert!(b.order > 0.98, "{b:?}");
    }

    #[test]
    fn diagonal_folds_count_the_periods_normal_to_them() {
        // Crests along x + y = const, winding (1, −1): a band's loop is L√2
        // long, so the box is L/√2 wide across the bands, three wavelengths
        // L/(3√2); three crests cross the x axis.
        let b = of(
            |x, y| (TAU * 3.0 * (x + y) / L).sin(),
            L / (3.0 * 2f64.sqrt()),
        );
        assert_eq!(b.fraction, 1.0);
        assert!((b.periods - 3.0).abs() < 1e-9, "{b:?}");
        assert!(b.order > 0.95, "{b:?}");
    }

    #[test]
    fn zigzag_folds_are_bands() {
        let tri = |y: f64| triangle(y, 24.0);
        let b = of(|x, y| (TAU * 4.0 * (x - 4.0 * tri(y)) / L).sin(), L / 4.0);
        assert_eq!(b.fraction, 1.0);
        assert!((b.periods - 4.0).abs() < 1e-12, "{b:?}");
        // Arms at ±φ, tan φ = 8/12 (cos 2φ ≈ 0.38); the structure tensor's
        // window rounds the corners, where the folds run along the bands, so
        // the order lies between the arms' and straight folds'.
        let arms = (2.0 * (8.0f64 / 12.0).atan()).cos();
        assert!(b.order > arms && b.order < 0.8, "{b:?}");
    }

    /// Saturated random-phase fields of six wavelengths (a labyrinth's
    /// stand-in) wrap the torus in bands by chance, at the mean more often
    /// than a quarter δz off it; the chance bands left there have no fold
    /// order along them, so the rules' band order refuses them.
    #[test]
    fn chance_bands_of_a_random_field_are_not_folds() {
        use rand::{RngExt, SeedableRng};
        let waves: Vec<(f64, f64)> = (-6i32..=6)
            .flat_map(|m| (-6i32..=6).map(move |n| (m, n)))
            .filter(|&(m, n)| {
                let r = ((m * m + n * n) as f64).sqrt();
                (r - 6.0).abs() < 0.5 && (m > 0 || (m == 0 && n > 0))
            })
            .map(|(m, n)| (m as f64, n as f64))
            .collect();
        let order = crate::labels::Thresholds::DEFAULT.band_order.value;
        let (mut banded, mut at_mean) = (0, 0);
        for seed in 0..20 {
            let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
            let phases: Vec<f64> = waves.iter().map(|_| rng.random_range(0.0..TAU)).collect();
            let g = grid(|x: f64, y: f64| -> f64 {
                let g: f64 = waves
                    .iter()
                    .zip(&phases)
                    .map(|(&(m, n), ph)| (TAU * (m * x + n * y) / L + ph).cos())
                    .sum();
                (2.0 * g).tanh()
            });
            let histogram = orientation(&g, L / 24.0).histogram;
            let b = bands(&g, L / 6.0, &histogram);
            if bands_at(&g, L / 6.0, &histogram, 0.0).fraction >= 0.5 {
                at_mean += 1;
            }
            if b.fraction >= 0.5 {
                banded += 1;
                assert!(b.order < order, "seed {seed}: {b:?}");
            }
        }
        assert!(at_mean > banded, "{at_mean} at the mean, {banded} off it");
    }

    #[test]
    fn bumps_and_a_checkerboard_have_no_bands() {
        let centres: Vec<(f64, f64)> = (0..4)
            .flat_map(|i| (0..4).map(move |j| (6.0 + 12.0 * i as f64, 6.0 + 12.0 * j as f64)))
            .collect();
        let bumps = grid(|x, y| {
            centres
                .iter()
                .map(|&c| (-dist2((x, y), c, L, L) / 8.0).exp())
                .sum()
        });
        assert_eq!(
            of_grid(&bumps, 12.0),
            Bands {
                fraction: 0.0,
                periods: 0.0,
                order: 0.0
            }
        );
        // Crests and grooves both islands, touching at corners only.
        let board = grid(|x, y| (TAU * 4.0 * x / L).sin() * (TAU * 4.0 * y / L).sin() + 0.01);
        assert_eq!(of_grid(&board, 12.0).fraction, 0.0);
    }
}
