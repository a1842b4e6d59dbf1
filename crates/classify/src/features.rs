//! The scalar features of one tissue state: what the labels are decided from and
//! what the sweep records per run (one column each in `summary.csv`). They are
//! measurements of the state's shape alone: nothing of the run's history (T1s,
//! D_eff, time, σ, strain) is among them, so a label cannot borrow it; the
//! run's solid or fluid phase is measured apart ([`crate::phase`]).

use serde::{Deserialize, Serialize};

use crate::bands::bands;
use crate::excursion::excursion_sets;
use crate::field::{HeightGrid, Scene};
use crate::moments::HeightMoments;
use crate::orientation::orientation;
use crate::spectrum::spectrum;

/// Highest Fourier mode index examined along each axis.
pub const MAX_MODE: i32 = 8;

/// The shortest fold, in cell spacings, that the fold wavelength of the bands
/// counts. Heights are one per cell, so the lattice carries no wave shorter
/// than two spacings, and the narrowest fold of the calibration states spans
/// 11; three lies between. The spectrum's modes go to [`MAX_MODE`] whatever
/// the box, so on a small patch the upper ones reach the cells' roughness,
/// which counted as folds made one fold across a 12 × 12 box read as four
/// to seven periods.
pub const SHORTEST_FOLD: f64 = 3.0;

/// Features of one state. Heights are apical face centres; "bumps" and "pits"
/// are the excursion sets above +δz and below −δz of the resampled field.
/// Statuses written under rules ≤ 4 also hold the run's `t1_rate` here; it is
/// not a feature and is ignored when read.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Features {
    /// δz_a, skewness and excess kurtosis of the apical heights.
    pub roughness: f64,
    pub skewness: f64,
    pub excess_kurtosis: f64,
    /// Structure factor: wavelength and fold counts of the dominant mode, the
    /// spectral anisotropy (1 parallel folds, 0 isotropic) and the dominant wave
    /// direction (degrees, in (−180, 180]; 0 for folds along y).
    pub dominant_wavelength: f64,
    pub folds_x: u32,
    pub folds_y: u32,
    pub anisotropy: f64,
    pub orientation_deg: f64,
    /// Structure tensor: mean local coherence, nematic order of the local wave
    /// directions, zig-zag angle (degrees) and zig-zag order.
    pub coherence: f64,
    pub nematic_order: f64,
    pub zigzag_angle_deg: f64,
    pub zigzag_order: f64,
    /// Excursion sets: count, mean area (cells), elongation, spanning fraction.
    pub bumps: usize,
    pub bump_area: f64,
    pub bump_elongation: f64,
    pub bump_spanning: f64,
    pub pits: usize,
    pub pit_area: f64,
    pub pit_elongation: f64,
    pub pit_spanning: f64,
    /// Fractions of 4-, 5-, 6-, 7- and 8-sided cells.
    pub sides4: f64,
    pub sides5: f64,
    pub sides6: f64,
    pub sides7: f64,
    pub sides8: f64,
    /// Pearson correlation of the topological charge 6 − n with the height:
    /// positive when pentagons sit on tips and heptagons at bases (paper Fig. 1h).
    pub defect_height_correlation: f64,
    /// Amplitude √2·std(ρ) of the thickness modulation, and its correlation with
    /// the height (positive: thick crests, thin grooves; paper Fig. 3b).
    pub thickness_amplitude: f64,
    pub thickness_height_correlation: f64,
    /// Zero-level bands ([`crate::bands`]): the fraction of crests and of
    /// grooves that wrap around the box along one direction, and the fold
    /// periods across the box normal to them. `None` (an empty column) in
    /// records written before they were measured.
    #[serde(default)]
    pub band_fraction: Option<f64>,
    #[serde(default)]
    pub band_periods: Option<f64>,
    /// The local wave directions' order about the bands' normal.
    #[serde(default)]
    pub band_order: Option<f64>,
}

/// The features of both surfaces of a state, each with its heights measured
/// outward from the tissue: the apical surface's upward, the basal surface's
/// downward (the apical features of the state's mirror image,
/// [`Scene::mirrored`]). The labels read both, so that a state and its mirror
/// get mirrored labels (villi ↔ crypts), exactly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Surfaces {
    pub apical: Features,
    pub basal: Features,
}

impl Surfaces {
    pub fn of(scene: &Scene) -> Self {
        Self {
            apical: Features::of(scene),
            basal: Features::of(&scene.mirrored()),
        }
    }

    /// The surfaces of a state whose record keeps only its apical features
    /// (written before the basal ones were kept): the basal surface taken
    /// parallel to the apical one, its outward heights the apical heights
    /// negated ([`Features::negated`]).
    pub fn parallel(apical: Features) -> Self {
        Self {
            apical,
            basal: apical.negated(),
        }
    }

    /// The surfaces of a record: its apical features and, where it keeps
    /// them, its basal ones ([`Surfaces::parallel`] where not).
    pub fn of_record(apical: Features, basal: Option<Features>) -> Self {
        basal.map_or(Self::parallel(apical), |basal| Self { apical, basal })
    }

    /// The surfaces of the mirror image: the two swapped.
    pub fn mirrored(self) -> Self {
        Self {
            apical: self.basal,
            basal: self.apical,
        }
    }
}

/// The features that are the cells', not a surface's: equal on both.
const CELL_COLUMNS: [&str; 6] = [
    "sides4",
    "sides5",
    "sides6",
    "sides7",
    "sides8",
    "thickness_amplitude",
];

/// The features of a surface that the basal one has of its own (the others,
/// `CELL_COLUMNS`, are the cells'), each a `basal_` column beside the
/// apical one; in the order of [`COLUMNS`].
pub const SURFACE_COLUMNS: [&str; COLUMNS.len() - CELL_COLUMNS.len()] = surface_columns();

const fn surface_columns() -> [&'static str; COLUMNS.len() - CELL_COLUMNS.len()] {
    const fn same(a: &str, b: &str) -> bool {
        let (a, b) = (a.as_bytes(), b.as_bytes());
        if a.len() != b.len() {
            return false;
        }
        let mut i = 0;
        while i < a.len() {
            if a[i] != b[i] {
                return false;
            }
            i += 1;
        }
        true
    }
    let mut out = [""; COLUMNS.len() - CELL_COLUMNS.len()];
    let (mut i, mut k) = (0, 0);
    while i < COLUMNS.len() {
        let mut cell = false;
        let mut j = 0;
        while j < CELL_COLUMNS.len() {
            cell |= same(COLUMNS[i], CELL_COLUMNS[j]);
            j += 1;
        }
        if !cell {
            out[k] = COLUMNS[i];
            k += 1;
        }
        i += 1;
    }
    assert!(k == out.len(), "every cell column is a column");
    out
}

/// The basal surface's columns: `basal_` and each of [`SURFACE_COLUMNS`].
pub fn basal_columns() -> Vec<String> {
    SURFACE_COLUMNS
        .iter()
        .map(|c| format!("basal_{c}"))
        .collect()
}

impl Features {
    /// The features of the same scene with every height negated, bit for bit
    /// those [`Features::of`] computes from it: the moments' odd ones and the
    /// height correlations change sign, bumps and pits trade places, and the
    /// spectrum and the structure tensor (quadratic in the heights) stay.
    pub fn negated(self) -> Self {
        Self {
            skewness: -self.skewness,
            bumps: self.pits,
            bump_area: self.pit_area,
            bump_elongation: self.pit_elongation,
            bump_spanning: self.pit_spanning,
            pits: self.bumps,
            pit_area: self.bump_area,
            pit_elongation: self.bump_elongation,
            pit_spanning: self.bump_spanning,
            defect_height_correlation: -self.defect_height_correlation,
            thickness_height_correlation: -self.thickness_height_correlation,
            ..self
        }
    }

    /// The cells of [`SURFACE_COLUMNS`], in their order.
    pub fn surface_values(&self) -> Vec<String> {
        let values = self.values();
        SURFACE_COLUMNS
            .iter()
            .map(|c| {
                let k = COLUMNS.iter().position(|x| x == c).expect("a column");
                values[k].clone()
            })
            .collect()
    }

    /// The basal features from a row's columns: the `basal_` ones for those
    /// of [`SURFACE_COLUMNS`], the apical (the cells') for the rest. `None`
    /// where the row has no basal column (written before they were kept).
    pub fn basal_from_columns<'a>(
        column: impl Fn(&str) -> Option<&'a str>,
    ) -> Option<Result<Self, &'static str>> {
        column("basal_roughness")?;
        let at = |name: &str| {
            if SURFACE_COLUMNS.contains(&name) {
                column(&format!("basal_{name}"))
            } else {
                column(name)
            }
        };
        Some(Self::from_columns(at))
    }
}

/// Column names, in the order of [`Features::values`].
pub const COLUMNS: [&str; 31] = [
    "roughness",
    "skewness",
    "excess_kurtosis",
    "dominant_wavelength",
    "folds_x",
    "folds_y",
    "anisotropy",
    "orientation_deg",
    "coherence",
    "nematic_order",
    "zigzag_angle_deg",
    "zigzag_order",
    "bumps",
    "bump_area",
    "bump_elongation",
    "bump_spanning",
    "pits",
    "pit_area",
    "pit_elongation",
    "pit_spanning",
    "sides4",
    "sides5",
    "sides6",
    "sides7",
    "sides8",
    "defect_height_correlation",
    "thickness_amplitude",
    "thickness_height_correlation",
    "band_fraction",
    "band_periods",
    "band_order",
];

impl Features {
    /// Features of a scene.
    pub fn of(scene: &Scene) -> Self {
        let z = scene.heights();
        let m = HeightMoments::of(&z);
        let ell = scene.spacing();
        let s = spectrum(
            &scene.points(),
            &z,
            scene.lx,
            scene.ly,
            MAX_MODE,
            SHORTEST_FOLD * ell,
        );
        let grid = HeightGrid::of_heights(scene);
        let window = (0.25 * s.dominant_wavelength).max(ell);
        let o = orientation(&grid, window);
        let (up, down) = excursion_sets(&grid, ell * ell);
        let b = bands(&grid, s.mean_wavelength, &o.histogram);
        let n = scene.cells.len() as f64;
        let sides = |k: u32| scene.cells.iter().filter(|c| c.neighbours == k).count() as f64 / n;
        let charge: Vec<f64> = scene
            .cells
            .iter()
            .map(|c| 6.0 - c.neighbours as f64)
            .collect();
        let rho: Vec<f64> = scene.cells.iter().map(|c| c.rho).collect();
        Self {
            roughness: m.roughness,
            skewness: m.skewness,
            excess_kurtosis: m.excess_kurtosis,
            dominant_wavelength: s.dominant_wavelength,
            folds_x: s.folds_x,
            folds_y: s.folds_y,
            anisotropy: s.anisotropy,
            orientation_deg: s.orientation.to_degrees(),
            coherence: o.coherence,
            nematic_order: o.nematic_order,
            zigzag_angle_deg: o.zigzag_angle,
            zigzag_order: o.zigzag_order,
            bumps: up.count,
            bump_area: up.mean_area,
            bump_elongation: up.elongation,
            bump_spanning: up.spanning_fraction,
            pits: down.count,
            pit_area: down.mean_area,
            pit_elongation: down.elongation,
            pit_spanning: down.spanning_fraction,
            sides4: sides(4),
            sides5: sides(5),
            sides6: sides(6),
            sides7: sides(7),
            sides8: sides(8),
            defect_height_correlation: correlation(&charge, &z),
            thickness_amplitude: 2f64.sqrt() * HeightMoments::of(&rho).roughness,
            thickness_height_correlation: correlation(&rho, &z),
            band_fraction: Some(b.fraction),
            band_periods: Some(b.periods),
            band_order: Some(b.order),
        }
    }
}

impl Features {
    /// The values as text, in the order of [`COLUMNS`].
    pub fn values(&self) -> [String; 31] {
        let f = |x: f64| x.to_string();
        let known = |x: Option<f64>| x.map_or(String::new(), |x| x.to_string());
        [
            f(self.roughness),
            f(self.skewness),
            f(self.excess_kurtosis),
            f(self.dominant_wavelength),
            self.folds_x.to_string(),
            self.folds_y.to_string(),
            f(self.anisotropy),
            f(self.orientation_deg),
            f(self.coherence),
            f(self.nematic_order),
            f(self.zigzag_angle_deg),
            f(self.zigzag_order),
            self.bumps.to_string(),
            f(self.bump_area),
            f(self.bump_elongation),
            f(self.bump_spanning),
            self.pits.to_string(),
            f(self.pit_area),
            f(self.pit_elongation),
            f(self.pit_spanning),
            f(self.sides4),
            f(self.sides5),
            f(self.sides6),
            f(self.sides7),
            f(self.sides8),
            f(self.defect_height_correlation),
            f(self.thickness_amplitude),
            f(self.thickness_height_correlation),
            known(self.band_fraction),
            known(self.band_periods),
            known(self.band_order),
        ]
    }

    /// The inverse of [`Features::values`]: the features from their columns,
    /// `column(name)` giving each one's text (other columns of the row, such as
    /// its T1 rate, are not read). `Err` names the first column that is
    /// missing or not a number.
    pub fn from_columns<'a>(
        column: impl Fn(&str) -> Option<&'a str>,
    ) -> Result<Self, &'static str> {
        let number = |name: &str| column(name).and_then(|v| v.parse::<f64>().ok());
        // A column of an older name (and unit) stands for its renamed one.
        let x = |name: &'static str| {
            number(name)
                .or_else(|| {
                    let (old, convert) = renamed_from(name)?;
                    number(old).map(convert)
                })
                .ok_or(name)
        };
        let n = |name: &'static str| column(name).and_then(|v| v.parse::<u64>().ok()).ok_or(name);
        // Measured later than the rest: absent or empty is unknown.
        let optional = |name: &'static str| match column(name) {
            None | Some("") => Ok(None),
            Some(v) => v.parse::<f64>().map(Some).map_err(|_| name),
        };
        Ok(Self {
            roughness: x("roughness")?,
            skewness: x("skewness")?,
            excess_kurtosis: x("excess_kurtosis")?,
            dominant_wavelength: x("dominant_wavelength")?,
            folds_x: n("folds_x")? as u32,
            folds_y: n("folds_y")? as u32,
            anisotropy: x("anisotropy")?,
            orientation_deg: x("orientation_deg")?,
            coherence: x("coherence")?,
            nematic_order: x("nematic_order")?,
            zigzag_angle_deg: x("zigzag_angle_deg")?,
            zigzag_order: x("zigzag_order")?,
            bumps: n("bumps")? as usize,
            bump_area: x("bump_area")?,
            bump_elongation: x("bump_elongation")?,
            bump_spanning: x("bump_spanning")?,
            pits: n("pits")? as usize,
            pit_area: x("pit_area")?,
            pit_elongation: x("pit_elongation")?,
            pit_spanning: x("pit_spanning")?,
            sides4: x("sides4")?,
            sides5: x("sides5")?,
            sides6: x("sides6")?,
            sides7: x("sides7")?,
            sides8: x("sides8")?,
            defect_height_correlation: x("defect_height_correlation")?,
            thickness_amplitude: x("thickness_amplitude")?,
            thickness_height_correlation: x("thickness_height_correlation")?,
            band_fraction: optional("band_fraction")?,
            band_periods: optional("band_periods")?,
            band_order: optional("band_order")?,
        })
    }
}

/// A renamed feature's old value to its new one.
pub type Convert = fn(f64) -> f64;

/// Features renamed since results were first written, so that angles carry
/// their unit: (old name, new name, old value → new value). Readers of older
/// tables and statuses map them ([`renamed_from`]).
pub const RENAMED: [(&str, &str, Convert); 2] = [
    ("orientation", "orientation_deg", f64::to_degrees),
    ("zigzag_angle", "zigzag_angle_deg", std::convert::identity),
];

/// The older name of feature `name` and its conversion, if it was renamed.
pub fn renamed_from(name: &str) -> Option<(&'static str, Convert)> {
    RENAMED
        .iter()
        .find(|(_, new, _)| *new == name)
        .map(|&(old, _, convert)| (old, convert))
}

/// Pearson correlation; 0 when either sample is constant.
pub fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma) * (x - ma);
        sbb += (y - mb) * (y - mb);
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::synthetic::points;
    use std::f64::consts::TAU;

    #[test]
    fn topology_and_thickness_features_of_a_known_scene() {
        // Folds along y; pentagons on the crests, heptagons in the grooves, and
        // the thickness modulation 0.1·z.
        let (l, n) = (24.0, 30);
        let p = points(l, l, n);
        let z: Vec<f64> = p.iter().map(|&(x, _)| (TAU * 3.0 * x / l).sin()).collect();
        let mut scene = Scene::of_heights(l, l, &p, &z);
        for c in &mut scene.cells {
            c.neighbours = if c.z > 0.5 {
                5
            } else if c.z < -0.5 {
                7
            } else {
                6
            };
            c.rho = 0.1 * c.z;
        }
        let f = Features::of(&scene);
        let frac = |k: u32| {
            scene.cells.iter().filter(|c| c.neighbours == k).count() as f64 / (n * n) as f64
        };
        assert_eq!((f.sides5, f.sides6, f.sides7), (frac(5), frac(6), frac(7)));
        assert_eq!(f.sides4 + f.sides8, 0.0);
        assert!(f.defect_height_correlation > 0.8, "{f:?}");
        assert!((f.thickness_height_correlation - 1.0).abs() < 1e-9);
        // √2·std(0.1 sin) = 0.1.
        assert!((f.thickness_amplitude - 0.1).abs() < 0.005, "{f:?}");
        assert_eq!(f.values().len(), COLUMNS.len());
        // The columns read back to the very same features; a missing or
        // garbled column is named.
        let values = f.values();
        let column = |name: &str| {
            let i = COLUMNS.iter().position(|c| *c == name)?;
            Some(values[i].as_str())
        };
        assert_eq!(Features::from_columns(column), Ok(f));
        // A status of rules ≤ 4 holds the run's T1 rate among its features.
        let mut old = serde_json::to_value(f).unwrap();
        old["t1_rate"] = serde_json::json!(0.02);
        assert_eq!(serde_json::from_value::<Features>(old).unwrap(), f);
        let garbled = |name: &str| (name != "pits").then_some("1").or(Some("many"));
        assert_eq!(Features::from_columns(garbled), Err("pits"));
        assert_eq!(Features::from_columns(|_| None), Err("roughness"));
    }

    #[test]
    fn correlation_is_pearsons() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((correlation(&a, &[2.0, 4.0, 6.0, 8.0]) - 1.0).abs() < 1e-12);
        assert!((correlation(&a, &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        assert_eq!(correlation(&a, &[1.0; 4]), 0.0);
    }
}
