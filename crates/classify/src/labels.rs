//! Morphology labels from explicit, versioned rules over the [`Surfaces`]'
//! features: the shape of the state alone (heights, excursion sets,
//! orientation), never the run's history: the solid or fluid phase is its own
//! column ([`crate::phase`]).
//!
//! The model is symmetric under the mirror through the tissue's mid-plane
//! (z → −z, apical ↔ basal, α ↔ β; paper §4: "a villus at a given β−α > 0 can
//! also be regarded as a crypt at an equal and opposite β−α < 0"), and so are
//! the rules. Each surface's heights are measured outward from the tissue.
//! The *side* of a state is the apical skewness less the basal one: positive
//! where the tissue protrudes apically, negative where it protrudes basally.
//! The decision list below is run on the protruding surface's features; on
//! the basal side, villi are `crypts` and previlli `precrypts` (folds stay
//! folds). A mirrored state has its surfaces swapped and its side negated, so
//! its label is the mirror of the state's, with the same confidence, bit for
//! bit (at a side of exactly zero, the surface whose label is the surer).
//!
//! The decision list, on one surface:
//! 1. `flat` if the apical roughness δz_a is below `flat_roughness`;
//! 2. `villi` if the heights are strongly skewed upward (skewness ≥
//!    `villi_skewness`: tall compact bumps on a flat table) and the crests do
//!    not span the box;
//! 3. folds that run across the box in bands ([`crate::bands`]: crests and
//!    grooves a quarter δz off the mean both mostly bands, band fraction ≥
//!    `band_fraction`, over at least `band_periods` fold periods, the local
//!    fold directions along them, band order ≥ `band_order`) are
//!    `longitudinal` if aligned (nematic order ≥ `aligned_order`), else
//!    `herringbone`: bent or zig-zag folds on any patch size. The bands
//!    decide only where they change the label of the steps below (straight
//!    folds are longitudinal either way), and records written before the
//!    bands were measured skip this step;
//! 4. otherwise the state has *long ridges* if its crests and its grooves both
//!    span the box (`ridge_spanning`), or are both elongated
//!    (`ridge_elongation`), or are both fairly elongated
//!    (`straight_elongation`) along one axis (nematic order ≥
//!    `straight_order`: straight folds a small patch breaks into segments);
//!    it is *folded* if it has long ridges or large crests (mean crest area ≥
//!    `large_crest_area`: a labyrinth's bent crests on a small patch are few,
//!    finite and not elongated by perimeter, but they are large), else it has
//!    bumps: `previlli`;
//! 5. long ridges are `herringbone` if they zig-zag (deviation angle in
//!    `zigzag_angle_min..max`, zig-zag order ≥ `zigzag_order`, coherence ≥
//!    `zigzag_coherence`) and span the box, else `longitudinal` if aligned
//!    (nematic order ≥ `aligned_order`), else `labyrinth`;
//! 6. large crests without long ridges are a `labyrinth` if their directions
//!    are not aligned, else rows of large bumps: `previlli`.
//!
//! Each label carries a confidence in [0.5, 1]: the logistic of the smallest
//! margin, in units of each feature's scale, among the comparisons that decided
//! it (0.5 on a threshold, → 1 far from all); for villi, previlli, crypts and
//! precrypts the side is one of them (bumps and pits alike are previlli or
//! precrypts only as surely as one side protrudes). Where shape alone cannot tell two
//! morphologies apart (a labyrinth of few round crests against large previlli,
//! pale bumps against villi) the margin is small and so is the confidence.
//! Thresholds live in [`Thresholds::DEFAULT`], with the data that set them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::features::{Features, Surfaces};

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
///   are previlli (the unstrained solid Fig. 5b state).
/// - 4: elongated crests and grooves make folds only if the heights are not
///   skewed as villi's (the touching villi of `fig5a` uniaxial σ = 0.3,
///   β−α = 1).
/// - 5: shape alone. v4 took the run's T1 rate as an input (a solid tissue
///   with large crests was folded; a solid tissue could not have villi), so
///   that setting every `fig5a` run's T1 rate to 1 changed 43 of its 166
///   labels with no height changed: its shape features did not recognise a
///   labyrinth. v5 reads no dynamic quantity: large crests (≥ 40 cells) make a
///   labyrinth whatever the phase, villi are decided first, by skewness ≥ 0.78
///   (was 0.6, with the phase), and aligned, fairly elongated ridges are
///   folds. Thresholds set on 92 calibration states labelled by eye
///   (`tests/data/eye_labels.csv`); judged on 98 validation states they never
///   saw (docs/classification.md).
/// - 6: both surfaces, and crypts and precrypts: the decision list of v5 is
///   run on the protruding surface (the side: apical less basal skewness),
///   and the side's margin (scale 0.95, set where β−α = 0) bounds the
///   confidence of villi, previlli, crypts and precrypts. Records that keep
///   only the apical features are labelled with the basal surface taken
///   parallel to the apical one ([`Surfaces::parallel`]).
/// - 7: folds across the box in bands. v6 called Fig. 4b,c's 64 × 64
///   herringbone a labyrinth (its crests above +δz are pinched, so they do
///   not span the box, and its zig-zag order is low); the topology of its
///   crests and grooves a quarter δz off the mean sees its folds cross the
///   box in bands over five periods, the fold directions along them.
///   Thresholds set on 20 calibration states of 24 × 24 to 64 × 64
///   (`folds_*` plans); records without the band features are labelled as
///   by v6.
/// - 8: the bands' fold periods count fold-scale modes only (wavelength ≥
///   [`crate::features::SHORTEST_FOLD`] cell spacings). The spectrum's
///   modes go to index 8 whatever the box, so on patches up to about 34
///   cells across its corner modes reach the cells' roughness: on 12 × 12
///   one fold across the box read as four to seven periods, and a bump and
///   a pit the box's size passed for folds across it in bands. The
///   calibration states' periods fall by up to 0.43 (24 × 24 herringbones,
///   3.59–3.71 → 3.21–3.28); none of their labels changes, and the
///   thresholds stay. It was found on a held-out miss (12 × 12), so the
///   held-out plans before `heldout_16` are not blind to it.
pub const RULES_VERSION: u32 = 8;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Morphology {
    Flat,
    Longitudinal,
    Herringbone,
    Labyrinth,
    Previlli,
    Villi,
    Precrypts,
    Crypts,
}

/// How many morphologies there are.
pub const MORPHOLOGIES: usize = 8;

impl Morphology {
    pub const ALL: [Morphology; MORPHOLOGIES] = [
        Morphology::Flat,
        Morphology::Longitudinal,
        Morphology::Herringbone,
        Morphology::Labyrinth,
        Morphology::Previlli,
        Morphology::Villi,
        Morphology::Precrypts,
        Morphology::Crypts,
    ];

    /// The morphology of the mirror image (z → −z, apical ↔ basal):
    /// villi ↔ crypts, previlli ↔ precrypts; flat and folds are their own.
    pub fn mirror(self) -> Self {
        match self {
            Morphology::Villi => Morphology::Crypts,
            Morphology::Crypts => Morphology::Villi,
            Morphology::Previlli => Morphology::Precrypts,
            Morphology::Precrypts => Morphology::Previlli,
            m => m,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Morphology::Flat => "flat",
            Morphology::Longitudinal => "longitudinal",
            Morphology::Herringbone => "herringbone",
            Morphology::Labyrinth => "labyrinth",
            Morphology::Previlli => "previlli",
            Morphology::Villi => "villi",
            Morphology::Precrypts => "precrypts",
            Morphology::Crypts => "crypts",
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

/// Labels of a confidence below this are marked uncertain (in `summary.csv`,
/// `diagram.csv`, both diagrams and `boundaries.csv`), and `sweep refine`
/// gives their points more replicas. Set on the calibration states: the
/// smallest value above which every calibration label agrees with the eye
/// (docs/classification.md reports it on the validation states).
pub const SURE_CONFIDENCE: f64 = 0.7;

/// Whether a label of confidence `confidence` is uncertain.
pub fn is_uncertain(confidence: f64) -> bool {
    confidence < SURE_CONFIDENCE
}

impl Label {
    /// Whether the rules are unsure of it (confidence below [`SURE_CONFIDENCE`]).
    pub fn uncertain(&self) -> bool {
        is_uncertain(self.confidence)
    }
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
    /// Elongation and nematic order of straight ridges broken into segments.
    pub straight_elongation: Threshold,
    pub straight_order: Threshold,
    /// log₁₀ of the mean crest area (cells) that makes a state folded.
    pub large_crest_area: Threshold,
    pub aligned_order: Threshold,
    /// Zig-zag angle window, degrees.
    pub zigzag_angle_min: Threshold,
    pub zigzag_angle_max: Threshold,
    pub zigzag_order: Threshold,
    pub zigzag_coherence: Threshold,
    pub villi_skewness: Threshold,
    /// The side: apical less basal skewness (0: neither protrudes).
    pub side: Threshold,
    /// Folds across the box: the band fraction, the fold periods across
    /// the bands and the fold directions' order along them
    /// ([`crate::bands`]).
    pub band_fraction: Threshold,
    pub band_periods: Threshold,
    pub band_order: Threshold,
}

impl Thresholds {
    /// The rules' thresholds, with the data behind them. The calibration
    /// states are the 112 of `tests/data/eye_labels.csv` (`fig5a` replica 1,
    /// the 24 × 24 `calibration`, `herringbone_small` and `fig5de_small` runs,
    /// and the `folds_*` runs of 24 × 24 to 64 × 64 that set the bands),
    /// labelled by eye from their height maps; the synthetic fields are the
    /// tests'; the flat runs are the σ* protocol's.
    /// - flat: δz_a below 0.1, a tenth of a cell width (unchanged since v1);
    ///   the eye-labelled states have δz_a ≥ 0.37 (Fig. 5b's small bumps), the
    ///   flat pinned σ* runs 0.003–0.1, and the few small active runs just
    ///   above 0.1 (σ* protocol, rosette studies) are labelled near 0.5;
    /// - villi: skewness 0.78, between the calibration previlli (≤ 0.73) and
    ///   villi (≥ 0.82); straight folds and labyrinths have ≤ 0.53;
    /// - ridges: stripes span the box (spanning fraction 1 on both sides in
    ///   every longitudinal and herringbone run), bumps never, so one half;
    ///   elongation 2.5 lies above the bumps' and pits' of previlli (crests
    ///   ≤ 1.73 simulated, ≤ 1.5 synthetic);
    /// - straight ridges: both sides elongated ≥ 2.0 at nematic order ≥ 0.9,
    ///   the broken straight folds of the 24 × 24 `fig2c` runs (crests
    ///   2.03–2.46, order ≥ 0.97) against aligned previlli (crests ≤ 1.73);
    /// - large crests: 40 cells (log₁₀ 1.6), between the calibration
    ///   previlli (mostly 24–37 cells) and labyrinths (mostly ≥ 40); the
    ///   round-crested states between them are where confidence is low;
    /// - aligned: 0.7, between straight folds (nematic order ≥ 0.985) and
    ///   labyrinths (0.13–0.69);
    /// - zig-zag: arms 15°–60° off the mean axis, ordered (≥ 0.4) and coherent
    ///   (≥ 0.5): the simulated herringbone has 35°, 0.57, 0.73; the synthetic
    ///   zig-zag φ ≈ 30°, order ≈ 0.8; straight folds ≤ 4°;
    /// - bands: on the 20 `folds_*` calibration states (24 × 24 to 64 × 64),
    ///   folds across the box are bands on at least one surface (band
    ///   fraction 1 in every calibration herringbone and straight fold), so
    ///   one half, and zero for bumps; the herringbones of sequential
    ///   compression lie across 3.2–5.3 fold periods, the labyrinths of
    ///   isotropic compression on 48 × 48 and 64 × 64 across 1.8–3.0 (where
    ///   their crests and grooves are bands at all), so 3; their band order
    ///   is 0.20–0.72 against −0.38 to 0.07, so 0.1 (a random field's chance
    ///   bands fall below it: `bands.rs` tests). On 24 × 24 and 32 × 32 an
    ///   isotropic tissue's folds are one or two bent bands (1.4–1.9
    ///   periods, some with band order near 0) that the eye calls a
    ///   herringbone, unsure, and the rules a labyrinth: the scales (1.9 and
    ///   0.1) are the smallest that leave each of them uncertain (the test
    ///   `the_band_scale_leaves_the_small_chevrons_in_doubt` recomputes them).
    ///   A patch of fewer than about five fold periods cannot tell a
    ///   herringbone from a labyrinth surely.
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
        straight_elongation: Threshold {
            value: 2.0,
            scale: 0.25,
        },
        straight_order: Threshold {
            value: 0.9,
            scale: 0.05,
        },
        large_crest_area: Threshold {
            value: 1.6,
            scale: 0.1,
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
            value: 0.78,
            scale: 0.15,
        },
        // Where the model is its own mirror image (β−α = 0) neither side is
        // preferred, so the side measured there is noise, and the scale
        // leaves 95 % of it in doubt (confidence below 0.7): 95 % of |side|
        // is below 0.73 over the 12 measured β−α = 0 states of the `sides`
        // plan (scale 0.86), and below 0.78 over the 84
        // committed β−α = 0 previlli records with the apical surface alone,
        // whose side is twice their apical skewness (0.92); the test
        // `the_side_scale_leaves_the_mirror_symmetric_states_in_doubt`
        // recomputes both.
        side: Threshold {
            value: 0.0,
            scale: 0.95,
        },
        band_fraction: Threshold {
            value: 0.5,
            scale: 0.15,
        },
        band_periods: Threshold {
            value: 3.0,
            scale: 1.9,
        },
        band_order: Threshold {
            value: 0.1,
            scale: 0.1,
        },
    };
}

/// Margin of `x` above `t`, in units of its scale (negative below).
fn above(x: f64, t: Threshold) -> f64 {
    (x - t.value) / t.scale
}

/// The label of a state whose surfaces have features `s`.
pub fn label(s: &Surfaces) -> Label {
    label_with(s, &Thresholds::DEFAULT)
}

pub fn label_with(s: &Surfaces, th: &Thresholds) -> Label {
    let side = above(s.apical.skewness - s.basal.skewness, th.side);
    // Bands are the tissue's, not a surface's: a pinch on one surface (noise
    // in a groove) breaks its band where the other keeps it.
    let bands = match (banded(&s.apical, th), banded(&s.basal, th)) {
        (Some(a), Some(b)) => Some(a.max(b)),
        (a, b) => a.or(b),
    };
    let apical = surface_label(&s.apical, th, side, bands);
    let basal = surface_label(&s.basal, th, -side, bands);
    let basal = Label {
        morphology: basal.morphology.mirror(),
        ..basal
    };
    if side > 0.0 || (side == 0.0 && apical.confidence >= basal.confidence) {
        apical
    } else {
        basal
    }
}

/// The label of the state if it protrudes on the side of the surface with
/// features `f`, `side` the margin of that side (negative: the other side
/// protrudes), named as on the apical side.
fn surface_label(f: &Features, th: &Thresholds, side: f64, bands: Option<f64>) -> Label {
    let mut margins = Vec::new();
    let morphology = decide(f, th, bands, &mut margins);
    if matches!(morphology, Morphology::Previlli | Morphology::Villi) {
        margins.push(side);
    }
    let smallest = margins.iter().fold(f64::INFINITY, |m, x| m.min(x.abs()));
    Label {
        morphology,
        confidence: 1.0 / (1.0 + (-smallest).exp()),
        rules_version: RULES_VERSION,
    }
}

/// The margin of a surface's folds running across the box in bands over
/// enough periods (`None` where its record predates the bands).
fn banded(f: &Features, th: &Thresholds) -> Option<f64> {
    Some(
        above(f.band_fraction?, th.band_fraction)
            .min(above(f.band_periods?, th.band_periods))
            .min(above(f.band_order?, th.band_order)),
    )
}

/// Walks the decision list, pushing the margin of every comparison that
/// decided; `bands` is the margin of folds across the box ([`banded`]).
fn decide(f: &Features, th: &Thresholds, bands: Option<f64>, margins: &mut Vec<f64>) -> Morphology {
    let flat = above(f.roughness, th.flat_roughness);
    margins.push(flat);
    if flat < 0.0 {
        return Morphology::Flat;
    }
    let villi =
        above(f.skewness, th.villi_skewness).min(-above(f.bump_spanning, th.ridge_spanning));
    margins.push(villi);
    if villi >= 0.0 {
        return Morphology::Villi;
    }
    let aligned = above(f.nematic_order, th.aligned_order);
    let across = if aligned >= 0.0 {
        Morphology::Longitudinal
    } else {
        Morphology::Herringbone
    };
    let mut inside = Vec::new();
    let morphology = within(f, th, &mut inside);
    // The bands decide only where they change the label: straight folds are
    // longitudinal in bands or not.
    let Some(bands) = bands else {
        margins.extend(inside);
        return morphology;
    };
    let decided = morphology != across;
    if bands >= 0.0 {
        margins.push(aligned);
    } else {
        margins.extend(inside);
    }
    if decided {
        margins.push(bands);
    }
    if bands >= 0.0 { across } else { morphology }
}

/// The decision list of a state whose folds do not run across the box in
/// bands: ridges, large crests or bumps.
fn within(f: &Features, th: &Thresholds, margins: &mut Vec<f64>) -> Morphology {
    let spanning = above(f.bump_spanning.min(f.pit_spanning), th.ridge_spanning);
    let elongation = f.bump_elongation.min(f.pit_elongation);
    let elongated = above(elongation, th.ridge_elongation);
    let straight =
        above(elongation, th.straight_elongation).min(above(f.nematic_order, th.straight_order));
    let ridges = spanning.max(elongated).max(straight);
    let large = above(
        f.bump_area.max(f64::MIN_POSITIVE).log10(),
        th.large_crest_area,
    );
    let folded = ridges.max(large);
    margins.push(folded);
    if folded < 0.0 {
        return Morphology::Previlli;
    }
    if ridges >= 0.0 {
        let zigzag = [
            above(f.zigzag_angle_deg, th.zigzag_angle_min),
            -above(f.zigzag_angle_deg, th.zigzag_angle_max),
            above(f.zigzag_order, th.zigzag_order),
            above(f.coherence, th.zigzag_coherence),
            spanning,
        ];
        let weakest = zigzag.iter().fold(f64::INFINITY, |m, &x| m.min(x));
        margins.push(weakest);
        if weakest >= 0.0 {
            return Morphology::Herringbone;
        }
    }
    let aligned = above(f.nematic_order, th.aligned_order);
    margins.push(aligned);
    match (ridges >= 0.0, aligned >= 0.0) {
        (true, true) => Morphology::Longitudinal,
        (false, true) => Morphology::Previlli,
        (_, false) => Morphology::Labyrinth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::Scene;
    use crate::field::synthetic::{dist2, points, triangle};
    use std::f64::consts::TAU;

    const L: f64 = 48.0;

    /// The label of a synthetic scene's features: its basal surface is a copy
    /// of the apical one.
    fn lab(f: &Features) -> Label {
        label(&Surfaces::parallel(*f))
    }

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
        let l = lab(&features(|x, _| 0.01 * (TAU * x / L).sin()));
        assert_eq!(l.morphology, Morphology::Flat);
        assert!(l.confidence > 0.9, "{l:?}");
    }

    #[test]
    fn parallel_folds_are_longitudinal() {
        let f = features(|x, _| (TAU * 4.0 * x / L).sin());
        let l = lab(&f);
        assert_eq!(l.morphology, Morphology::Longitudinal, "{f:?}");
        assert!(l.confidence > 0.8, "{l:?} {f:?}");
    }

    #[test]
    fn zigzag_folds_are_herringbone() {
        let tri = |y: f64| triangle(y, 24.0);
        let f = features(|x, y| (TAU * 4.0 * (x - 4.0 * tri(y)) / L).sin());
        assert_eq!(lab(&f).morphology, Morphology::Herringbone, "{f:?}");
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
        // The Gaussian field itself is bumps and pits alike: previlli or
        // precrypts as neither side protrudes, so uncertain; saturated about
        // its zero level it becomes a maze of ridges of one width.
        let f = features(g);
        assert_bumps_and_pits_alike(&f);
        let f = features(|x, y| (2.0 * g(x, y)).tanh());
        assert!(f.excess_kurtosis < -1.0, "{f:?}");
        assert_eq!(lab(&f).morphology, Morphology::Labyrinth, "{f:?}");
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
        assert_eq!(lab(&f).morphology, Morphology::Villi, "{f:?}");
        // An egg crate: as many pits as bumps, no skew.
        let q = TAU * 6.0 / L;
        let f = features(|x, y| (q * x).cos() * (q * y).cos());
        assert!(f.skewness.abs() < 0.2, "{f:?}");
        assert_bumps_and_pits_alike(&f);
        // Raised a little, the bumps protrude: previlli, surely.
        let f = features(|x, y| {
            let z = (q * x).cos() * (q * y).cos();
            z + 0.6 * z.max(0.0)
        });
        let l = lab(&f);
        assert_eq!(l.morphology, Morphology::Previlli, "{f:?}");
        assert!(!l.uncertain(), "{l:?} {f:?}");
    }

    /// Bumps and pits alike: previlli or precrypts, as the sign of a skewness
    /// near zero has it, and uncertain.
    fn assert_bumps_and_pits_alike(f: &Features) {
        let l = lab(f);
        let expected = if f.skewness > 0.0 {
            Morphology::Previlli
        } else {
            Morphology::Precrypts
        };
        assert_eq!(l.morphology, expected, "{f:?}");
        assert!(l.uncertain(), "{l:?} {f:?}");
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
        assert_eq!(lab(&f).morphology, Morphology::Villi, "{f:?}");
        f.skewness = 0.2;
        assert!(
            matches!(
                lab(&f).morphology,
                Morphology::Longitudinal | Morphology::Labyrinth | Morphology::Herringbone
            ),
            "{f:?}"
        );
    }

    /// Short stripes, staggered by half a period (so no crest meets the next
    /// row's: no bands): crests that neither span the box nor are elongated
    /// by perimeter. Large, they fold (a labyrinth where bent, previlli where
    /// aligned, as rows of large bumps); small, they are bumps.
    #[test]
    fn large_crests_fold_and_small_ones_are_bumps() {
        let staggered = |period: f64| {
            features(move |x, y| {
                let shift = if (y / period).rem_euclid(2.0) < 1.0 {
                    0.0
                } else {
                    0.5 * period
                };
                (TAU * (x + shift) / period).sin() * (TAU * y / (2.0 * period)).sin().abs().sqrt()
            })
        };
        let large = staggered(16.0);
        assert!(
            large.bump_area > 60.0 && large.bump_spanning == 0.0,
            "{large:?}"
        );
        assert!(
            large.bump_elongation < 2.0 && large.nematic_order > 0.9,
            "{large:?}"
        );
        assert_eq!(lab(&large).morphology, Morphology::Previlli, "{large:?}");
        let bent = Features {
            nematic_order: 0.3,
            ..large
        };
        assert_eq!(lab(&bent).morphology, Morphology::Labyrinth, "{bent:?}");
        let small = staggered(6.0);
        assert!(small.bump_area < 15.0, "{small:?}");
        for nematic_order in [0.3, small.nematic_order] {
            let f = Features {
                nematic_order,
                ..small
            };
            assert_bumps_and_pits_alike(&f);
        }
    }

    #[test]
    fn confidence_is_one_half_on_a_threshold_and_grows_away_from_it() {
        let mut f = features(|x, _| (TAU * 4.0 * x / L).sin());
        let th = Thresholds::DEFAULT;
        f.nematic_order = th.aligned_order.value;
        let on = lab(&f);
        assert!((on.confidence - 0.5).abs() < 1e-12, "{on:?}");
        f.nematic_order = th.aligned_order.value + 3.0 * th.aligned_order.scale;
        assert!(lab(&f).confidence > 0.9);
    }

    #[test]
    fn morphology_names_round_trip() {
        for m in Morphology::ALL {
            assert_eq!(m.name().parse::<Morphology>(), Ok(m));
        }
        assert!("villus".parse::<Morphology>().is_err());
    }
}
