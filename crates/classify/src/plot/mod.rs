//! Pictures: the state diagram (paper Fig. 5a), the apical height map of one
//! state (Fig. 2a) and D_eff(σ, α+β) of the σ* protocol (Fig. 1b), as PNG.
//!
//! Text is drawn with the bundled DejaVu Sans (`assets/`, Bitstream Vera
//! licence), so no system font or library is needed.

use std::path::Path;
use std::sync::Once;

use epimorph_core::Tissue;
use epimorph_core::geometry::CellPoints;
use epimorph_core::observe::apical_height_field;
use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::diagram::DiagramPoint;
use crate::figures::{MorphologySeries, SeriesPoint};
use crate::labels::Morphology;

mod curves;
mod diagram;
mod height;

pub use curves::{Axes, Curve, DeffCurve, curves_png, deff_map_png, deff_png, series_png};
pub use diagram::diagram_png;
pub use height::{
    Panel, frame_width, height_colour, height_frame, height_png, height_range, montage_png,
};

#[derive(Debug, thiserror::Error)]
#[error("{path}: drawing failed: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the bundled font is a valid TTF"));
    });
}

fn fail(path: &Path) -> impl Fn(String) -> PlotError + '_ {
    move |message| PlotError {
        path: path.display().to_string(),
        message,
    }
}

/// Colour of each morphology (the paper's palette is not given; these are
/// distinguishable in print and for common colour blindness).
pub fn colour(m: Morphology) -> RGBColor {
    match m {
        Morphology::Flat => RGBColor(170, 170, 170),
        Morphology::Longitudinal => RGBColor(0, 114, 178),
        Morphology::Herringbone => RGBColor(86, 180, 233),
        Morphology::Labyrinth => RGBColor(0, 158, 115),
        Morphology::Previlli => RGBColor(230, 159, 0),
        Morphology::Villi => RGBColor(213, 94, 0),
        Morphology::Precrypts => RGBColor(204, 121, 167),
        Morphology::Crypts => RGBColor(117, 45, 140),
    }
}

/// The σ* line of a diagram and where its value comes from (shown in the legend).
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaStarLine {
    pub value: f64,
    pub source: String,
}

impl SigmaStarLine {
    /// σ*(2) of a `fit.json` that `classify sigma-star` wrote; `Err` names the
    /// file and what it lacks.
    pub fn from_fit(fit: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(fit).map_err(|e| format!("{}: {e}", fit.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| format!("{}: not JSON: {e}", fit.display()))?;
        match v["law"]["sigma_star_at_2"].as_f64() {
            Some(value) => Ok(Self {
                value,
                source: fit.display().to_string(),
            }),
            None => Err(format!(
                "{}: key `law.sigma_star_at_2` missing; expected a fit.json of `classify sigma-star`",
                fit.display()
            )),
        }
    }

    pub fn paper() -> Self {
        Self {
            value: crate::paper::SIGMA_STAR_AT_2,
            source: "paper".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::curves::tick;
    use super::height::wrap_path;
    use super::*;
    use epimorph_core::honeycomb;

    fn png_size(path: &Path) -> (u32, u32) {
        let b = std::fs::read(path).unwrap();
        assert!(b.starts_with(b"\x89PNG\r\n\x1a\n"));
        let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        (be(16), be(20))
    }

    #[test]
    fn a_long_path_wraps_after_its_slashes() {
        assert_eq!(
            wrap_path("from results/sigma_star/fit.json", 24),
            ["from results/sigma_star/", "fit.json"]
        );
        assert_eq!(wrap_path("from paper", 24), ["from paper"]);
        assert_eq!(
            wrap_path("a_very_long_name_without_slashes", 8),
            ["a_very_long_name_without_slashes"]
        );
    }

    #[test]
    fn tick_labels_have_three_significant_digits_and_no_float_noise() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(0.30000000000000004), "0.3");
        assert_eq!(tick(0.0345), "0.0345");
        assert_eq!(tick(100.0), "100");
        assert_eq!(tick(2.5), "2.5");
        assert_eq!(tick(1.5e-5), "1.5e-5");
    }

    #[test]
    fn line_plots_on_linear_and_log_axes_are_pngs() {
        let dir = std::env::temp_dir().join(format!("epimorph-curves-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let curves = [Curve {
            label: "a".into(),
            points: vec![(1.0, 0.5, 0.1), (10.0, 0.05, 0.0), (100.0, 0.0, 0.0)],
            marks: vec![(5.0, 0.0)],
        }];
        for log in [false, true] {
            let axes = Axes {
                title: "t",
                x: "x",
                y: "y",
                x_from_zero: false,
                y_from_zero: true,
                log,
            };
            let path = dir.join(format!("curves-{log}.png"));
            curves_png(&axes, &curves, &path).unwrap();
            assert_eq!(png_size(&path), (820, 560));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn height_maps_and_montages_are_pngs_of_the_expected_size() {
        let dir = std::env::temp_dir().join(format!("epimorph-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut t = honeycomb(6, 6, 2.0).unwrap();
        t.apical[0].z += 0.3;
        let one = dir.join("height.png");
        height_png(&t, "test", &one).unwrap();
        let (w, h) = png_size(&one);
        assert!(w > 300 && h == 700, "{w} × {h}");
        let panels: Vec<Panel> = [(0, 0), (1, 1), (0, 1)]
            .iter()
            .map(|&(row, column)| Panel {
                row,
                column,
                title: format!("panel {row}, {column}"),
                tissue: &t,
            })
            .collect();
        let m = dir.join("montage.png");
        montage_png(&panels, 2, 3, &m).unwrap();
        // Three columns and two rows of 360-pixel panels, plus the colour bar.
        assert_eq!(png_size(&m), (3 * 360 + 120, 2 * 360));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
