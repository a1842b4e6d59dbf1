//! Morphology labels from explicit, versioned rules over [`Features`].
//!
//! The rules (version [`RULES_VERSION`]) are a short decision list:
//! 1. `flat` if the apical roughness δz_a is below `flat_roughness`;
//! 2. otherwise it is *folded* if its crests and its grooves both span the box
//!    or are both elongated (`ridge_spanning`, `ridge_elongation`; villi have
//!    compact crests on a connected, branched table, so one side is not
//!    enough; elongation counts only where the heights are not skewed as
//!    villi's, since touching villi make elongated crests), or if it is solid (T1 rate below `solid_t1_rate`, when known)
//!    with large crests (mean crest area above `solid_log_crest_area`): the
//!    paper's compressed solid morphologies are folds (§3, Fig. 5a: σ ≲ σ*),
//!    whose buckling pattern on a small patch may show only a couple of crests,
//!    but an unstrained solid tissue can instead break into small isolated
//!    bumps (Fig. 5b); else it has *bumps*;
//! 3. folds are `herringbone` if they zig-zag (deviation angle in
//!    `zigzag_angle_min..max`, zig-zag order ≥ `zigzag_order`, coherence ≥
//!    `zigzag_coherence`) along crests and grooves that span the box (≥
//!    `ridge_spanning`: a labyrinth's bent ridges are finite), else `longitudinal` if their local directions are
//!    aligned (nematic order ≥ `aligned_order`), else `labyrinth`;
//! 4. bumps are `villi` if the heights are strongly skewed upward (skewness ≥
//!    `villi_skewness`: tall bumps on a flat table, more bumps than pits) and
//!    the tissue is not solid (villi grow by cell rearrangements, above σ*;
//!    the paper calls the bumps of its solid Fig. 5b case previllous), else
//!    `previlli` (bumps and pits alike, or the bumps of a solid tissue).
//!
//! Each label carries a confidence in [0.5, 1]: the logistic of the smallest
//! margin, in units of each feature's scale, among the comparisons that decided
//! it (0.5 on a threshold, → 1 far from all). The paper itself calls the
//! previlli/villi boundary blurry, so the skewness is reported alongside.
//! Thresholds live in [`Thresholds::DEFAULT`], with the data that set them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::features::Features;

/// Version of the rules; a change of any threshold or rule bumps it.
///
/// - 1: first rules.
/// - 2: "folded" needs crests *and* grooves to span or be elongated, and
///   herringbone needs spanning ridges. On the 24 × 24 calibration runs, v1
///   called the villi of a uniaxially compressed σ = 0.2, β−α = 0.8 tissue
///   longitudinal (their connected table between villi is a branched region
///   below −δz) and an isotropic σ = 0, β−α = 0.8 labyrinth herringbone (its
///   bends zig-zag locally; its ridges do not span the box).
/// - 3: a solid tissue is folded only if its crests are large, and its bumps
///   are previlli. v2 called the unstrained solid Fig. 5b state (α+β = 3,
///   β−α = 2.4, 64 × 64: 104 isolated round bumps of 7.8 cells each on a
///   connected table, skewness 0.77) a labyrinth, since every solid tissue
///   went to the folded branch. Every other committed label is unchanged.
/// - 4: elongated crests and grooves make folds only if the heights are not
///   skewed as villi's (skewness below `villi_skewness`). v3 called the
///   `fig5a` uniaxial σ = 0.3, β−α = 1 state (24 × 24: nine round villi
///   touching along y on a flat table, skewness 1.04, T1 rate 0.54)
///   longitudinal, its segmented crests and grooves being elongated (2.96,
///   3.36) though neither spans the box; every fold folded by elongation alone
///   in the committed results has skewness ≤ 0.28. Every other committed
///   label is unchanged.
pub const RULES_VERSION: u32 = 4;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Morphology {
    Flat,
    Longitudinal,
    Herringbone,
    Labyrinth,
    Previlli,
    Villi,
}

impl Morphology {
    pub const ALL: [Morphology; 6] = [
        Morphology::Flat,
        Morphology::Longitudinal,
        Morphology::Herringbone,
        Morphology::Labyrinth,
        Morphology::Previlli,
        Morphology::Villi,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Morphology::Flat => "flat",
            Morphology::Longitudinal => "longitudinal",
            Morphology::Herringbone => "herringbone",
            Morphology::Labyrinth => "labyrinth",
            Morphology::Previlli => "previlli",
            Morphology::Villi => "villi",
        }
    }
}

impl fmt::Display for Morphology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Morphology {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Morphology::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown morphology `{s}`"))
    }
}

/// A label and how sure the rules are of it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Label {
    pub morphology: Morphology,
    pub confidence: f64,
    pub rules_version: u32,
}

/// A threshold and the scale over which crossing it becomes certain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threshold {
    pub value: f64,
    pub scale: f64,
}

/// Every threshold of the rules, in one place.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Thresholds {
    pub flat_roughness: Threshold,
    pub ridge_spanning: Threshold,
    pub ridge_elongation: Threshold,
    /// log₁₀ of T1s per cell per unit time.
    pub solid_log_t1_rate: Threshold,
    /// log₁₀ of the mean crest area (cells) that makes a solid tissue folded.
    pub solid_log_crest_area: Threshold,
    pub aligned_order: Threshold,
    /// Zig-zag angle window, degrees.
    pub zigzag_angle_min: Threshold,
    pub zigzag_angle_max: Threshold,
    pub zigzag_order: Threshold,
    pub zigzag_coherence: Threshold,
    pub villi_skewness: Threshold,
}

impl Thresholds {
    /// The rules' thresholds, with the data behind them (`results/calibration`
    /// and `results/herringbone_small`, 24 × 24, T = 1000; the quickstart,
    /// 12 × 12; the σ* pilot; the synthetic fields of the tests):
    /// - flat: δz_a below 0.1, a tenth of a cell width; the calibration and
    ///   quickstart runs have δz_a ≥ 0.78 (a 24 × 24 patch compressed
    ///   isotropically over only T = 200 had 0.29), the flat pinned σ* runs
    ///   0.003–0.11;
    /// - ridges: stripes span the box (spanning fraction 1 on both sides in
    ///   every longitudinal and herringbone run), bumps never (0 in every
    ///   previlli and villi run), so one half; elongation 2.5 lies above the
    ///   bumps' and pits' of previlli (≤ 2.0 simulated, ≤ 1.5 synthetic);
    /// - solid: 0.01 T1s per cell per unit time. In the σ* pilot solid runs
    ///   (D_eff < 10⁻⁵) have ≤ 0.006 and fluid ones ≥ 0.013; σ = 0 runs have
    ///   none, σ = 0.2 ones 0.037–0.041;
    /// - solid crests: 15 cells (log₁₀ 1.18), the geometric mean of the largest
    ///   isolated bumps (Fig. 5b, 7.8) and the smallest fold crests (29.9 in
    ///   the `fig2c` runs; 30–190 in every fold and labyrinth run);
    /// - aligned: 0.7, between straight folds (nematic order ≥ 0.985) and
    ///   labyrinths (0.34–0.51);
    /// - zig-zag: arms 15°–60° off the mean axis, ordered (≥ 0.4) and coherent
    ///   (≥ 0.5): the simulated herringbone has 35°, 0.57, 0.73; the synthetic
    ///   zig-zag φ ≈ 30°, order ≈ 0.8; straight folds ≤ 4°;
    /// - villi: skewness 0.6; previlli have −0.01–0.16, villi 0.89–1.37.
    pub const DEFAULT: Thresholds = Thresholds {
        flat_roughness: Threshold {
            value: 0.1,
            scale: 0.03,
        },
        ridge_spanning: Threshold {
            value: 0.5,
            scale: 0.2,
        },
        ridge_elongation: Threshold {
            value: 2.5,
            scale: 0.5,
        },
        solid_log_t1_rate: Threshold {
            value: -2.0,
            scale: 0.5,
        },
        solid_log_crest_area: Threshold {
            value: 1.18,
            scale: 0.15,
        },
        aligned_order: Threshold {
            value: 0.7,
            scale: 0.1,
        },
        zigzag_angle_min: Threshold {
            value: 15.0,
            scale: 5.0,
        },
        zigzag_angle_max: Threshold {
            value: 60.0,
            scale: 5.0,
        },
        zigzag_order: Threshold {
            value: 0.4,
            scale: 0.1,
        },
        zigzag_coherence: Threshold {
            value: 0.5,
            scale: 0.1,
        },
        villi_skewness: Threshold {
            value: 0.6,
            scale: 0.25,
        },
    };
}

/// Margin of `x` above `t`, in units of its scale (negative below).
fn above(x: f64, t: Threshold) -> f64 {
    (x - t.value) / t.scale
}

/// The label of a state with features `f`.
pub fn label(f: &Features) -> Label {
    label_with(f, &Thresholds::DEFAULT)
}

pub fn label_with(f: &Features, th: &Thresholds) -> Label {
    let mut margins = Vec::new();
    let morphology = decide(f, th, &mut margins);
    let smallest = margins.iter().fold(f64::INFINITY, |m, x| m.min(x.abs()));
    Label {
        morphology,
        confidence: 1.0 / (1.0 + (-smallest).exp()),
        rules_version: RULES_VERSION,
    }
}

/// Walks the decision list, pushing the margin of every comparison that decided.
fn decide(f: &Features, th: &Thresholds, margins: &mut Vec<f64>) -> Morphology {
    let flat = above(f.roughness, th.flat_roughness);
    margins.push(flat);
    if flat < 0.0 {
        return Morphology::Flat;
    }
    let spanning = above(f.bump_spanning.min(f.pit_spanning), th.ridge_spanning);
    // Elongated crests and grooves are folds unless the heights are skewed as
    // villi's: touching villi make elongated crests without folds.
    let elongated = above(f.bump_elongation.min(f.pit_elongation), th.ridge_elongation)
        .min(-above(f.skewness, th.villi_skewness));
    let solid = f.t1_rate.map_or(f64::NEG_INFINITY, |r| {
        -above(r.log10(), th.solid_log_t1_rate)
    });
    let large_crests = above(f.bump_area.log10(), th.solid_log_crest_area);
    let folded = spanning.max(elongated).max(solid.min(large_crests));
    margins.push(folded);
    if folded < 0.0 {
        let villi = above(f.skewness, th.villi_skewness).min(-solid);
        margins.push(villi);
        return if villi >= 0.0 {
            Morphology::Villi
        } else {
            Morphology::Previlli
        };
    }
    let zigzag = [
        above(f.zigzag_angle, th.zigzag_angle_min),
        -above(f.zigzag_angle, th.zigzag_angle_max),
        above(f.zigzag_order, th.zigzag_order),
        above(f.coherence, th.zigzag_coherence),
        spanning,
    ];
    let weakest = zigzag.iter().fold(f64::INFINITY, |m, &x| m.min(x));
    margins.push(weakest);
    if weakest >= 0.0 {
        return Morphology::Herringbone;
    }
    let aligned = above(f.nematic_order, th.aligned_order);
    margins.push(aligned);
    if aligned >= 0.0 {
        Morphology::Longitudinal
    } else {
        Morphology::Labyrinth
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Scene;
    use crate::field::synthetic::{dist2, points};
    use std::f64::consts::TAU;

    const L: f64 = 48.0;

    fn features(f: impl Fn(f64, f64) -> f64) -> Features {
        let p = points(L, L, 56);
        let z: Vec<f64> = p.iter().map(|&(x, y)| f(x, y)).collect();
        Features::of(&Scene::of_heights(L, L, &p, &z))
    }

    fn lattice(spacing: f64) -> Vec<(f64, f64)> {
        let n = (L / spacing) as usize;
        (0..n)
            .flat_map(|i| {
                (0..n).map(move |j| ((i as f64 + 0.5) * spacing, (j as f64 + 0.5) * spacing))
            })
            .collect()
    }

    #[test]
    fn a_flat_tissue_is_flat() {
        let l = label(&features(|x, _| 0.01 * (TAU * x / L).sin()));
        assert_eq!(l.morphology, Morphology::Flat);
        assert!(l.confidence > 0.9, "{l:?}");
    }

    #[test]
    fn parallel_folds_are_longitudinal() {
        let f = features(|x, _| (TAU * 4.0 * x / L).sin());
        let l = label(&f);
        assert_eq!(l.morphology, Morphology::Longitudinal, "{f:?}");
        assert!(l.confidence > 0.8, "{l:?} {f:?}");
    }

    #[test]
    fn zigzag_folds_are_herringbone() {
        let tri = |y: f64| {
            let u = (y / 24.0).rem_euclid(1.0);
            if u < 0.5 {
                4.0 * u - 1.0
            } else {
                3.0 - 4.0 * u
            }
        };
        let f = features(|x, y| (TAU * 4.0 * (x - 4.0 * tri(y)) / L).sin());
        assert_eq!(label(&f).morphology, Morphology::Herringbone, "{f:?}");
    }

    #[test]
    fn a_saturated_random_phase_field_is_a_labyrinth() {
        let mut s = 3u64;
        let mut rnd = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        // Periodic waves on the box's own wave vectors of one |q| (6 wavelengths
        // across), every direction, random phases.
        let mut waves = Vec::new();
        for m in -6i32..=6 {
            for n in -6i32..=6 {
                let r = ((m * m + n * n) as f64).sqrt();
                if (r - 6.0).abs() < 0.5 && (m > 0 || (m == 0 && n > 0)) {
                    waves.push((m as f64, n as f64, TAU * rnd()));
                }
            }
        }
        let g = |x: f64, y: f64| -> f64 {
            waves
                .iter()
                .map(|&(m, n, ph)| (TAU * (m * x + n * y) / L + ph).cos())
                .sum()
        };
        // The Gaussian field itself is bumps and pits alike (previlli); saturated
        // about its zero level it becomes a maze of ridges of one width.
        let f = features(g);
        assert_eq!(label(&f).morphology, Morphology::Previlli, "{f:?}");
        let f = features(|x, y| (2.0 * g(x, y)).tanh());
        assert!(f.excess_kurtosis < -1.0, "{f:?}");
        assert_eq!(label(&f).morphology, Morphology::Labyrinth, "{f:?}");
    }

    #[test]
    fn tall_bumps_on_a_flat_table_are_villi_and_bumps_with_pits_previlli() {
        let centres = lattice(8.0);
        let bumps = |x: f64, y: f64| -> f64 {
            centres
                .iter()
                .map(|&c| (-dist2((x, y), c, L, L) / (2.0 * 1.5 * 1.5)).exp())
                .sum()
        };
        let f = features(bumps);
        assert!(f.skewness > 1.0, "{f:?}");
        assert!(f.bump_elongation < 1.5 && f.bump_spanning == 0.0, "{f:?}");
        assert!(f.bumps > 3 * f.pits.max(1), "{f:?}");
        assert_eq!(label(&f).morphology, Morphology::Villi, "{f:?}");
        // An egg crate: as many pits as bumps, no skew.
        let q = TAU * 6.0 / L;
        let f = features(|x, y| (q * x).cos() * (q * y).cos());
        assert!(f.skewness.abs() < 0.2, "{f:?}");
        assert_eq!(label(&f).morphology, Morphology::Previlli, "{f:?}");
    }

    /// Villi that touch make elongated crests and grooves (the `fig5a`
    /// σ = 0.3, β−α = 1 state: 2.96 and 3.36, spanning 0, skewness 1.04, fluid):
    /// still villi; the same elongation without the skew is a fold.
    #[test]
    fn touching_villi_are_villi_though_their_crests_are_elongated() {
        let centres = lattice(8.0);
        let mut f = features(|x, y| {
            centres
                .iter()
                .map(|&c| (-dist2((x, y), c, L, L) / (2.0 * 1.5 * 1.5)).exp())
                .sum()
        });
        f.bump_elongation = 2.96;
        f.pit_elongation = 3.36;
        f.bump_spanning = 0.0;
        f.pit_spanning = 0.0;
        f.skewness = 1.04;
        f.t1_rate = Some(0.54);
        assert_eq!(label(&f).morphology, Morphology::Villi, "{f:?}");
        f.skewness = 0.2;
        assert!(
            matches!(
                label(&f).morphology,
                Morphology::Longitudinal | Morphology::Labyrinth | Morphology::Herringbone
            ),
            "{f:?}"
        );
    }

    #[test]
    fn a_solid_tissue_folds_with_large_crests_and_has_previlli_with_small_ones() {
        let solid = |mut f: Features| {
            f.t1_rate = Some(0.0);
            label(&f).morphology
        };
        // Isolated round bumps (Fig. 5b): previlli when solid, villi when fluid.
        let centres = lattice(6.0);
        let f = features(|x, y| {
            centres
                .iter()
                .map(|&c| (-dist2((x, y), c, L, L) / (2.0 * 1.1 * 1.1)).exp())
                .sum()
        });
        assert!(f.bump_area < 15.0 && f.skewness > 0.6, "{f:?}");
        assert_eq!(solid(f), Morphology::Previlli, "{f:?}");
        let fluid = Features {
            t1_rate: Some(0.04),
            ..f
        };
        assert_eq!(label(&fluid).morphology, Morphology::Villi);
        // Broken folds whose crests neither span nor are elongated enough stay
        // folds in a solid tissue: short stripes, staggered.
        let f = features(|x, y| {
            let shift = if (y / 12.0).rem_euclid(2.0) < 1.0 {
                0.0
            } else {
                3.0
            };
            (TAU * 4.0 * (x + shift) / L).sin() * (TAU * y / 24.0).sin().abs().sqrt()
        });
        assert!(f.bump_area > 15.0, "{f:?}");
        assert_eq!(solid(f), Morphology::Longitudinal, "{f:?}");
        // Fluid, the same field is bumps: being solid is what makes it folded.
        let fluid = Features {
            t1_rate: Some(0.04),
            ..f
        };
        assert_eq!(label(&fluid).morphology, Morphology::Previlli, "{f:?}");
    }

    #[test]
    fn confidence_is_one_half_on_a_threshold_and_grows_away_from_it() {
        let mut f = features(|x, _| (TAU * 4.0 * x / L).sin());
        let th = Thresholds::DEFAULT;
        f.nematic_order = th.aligned_order.value;
        let on = label(&f);
        assert!((on.confidence - 0.5).abs() < 1e-12, "{on:?}");
        f.nematic_order = th.aligned_order.value + 3.0 * th.aligned_order.scale;
        assert!(label(&f).confidence > 0.9);
    }

    #[test]
    fn morphology_names_round_trip() {
        for m in Morphology::ALL {
            assert_eq!(m.name().parse::<Morphology>(), Ok(m));
        }
        assert!("villus".parse::<Morphology>().is_err());
    }
}
