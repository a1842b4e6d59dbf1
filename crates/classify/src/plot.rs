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

use crate::diagram::Point;
use crate::figures::{MorphologySeries, SeriesPoint};
use crate::labels::Morphology;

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
            include_bytes!("../assets/DejaVuSans.ttf"),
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
    }
}

/// The paper's villi boundary in the (σ, β−α) plane, read from §3's text: at
/// β−α ≈ 1 just above σ* ≈ 0.17, down to ≈ 0.4 quickly, ≈ 0.2 by σ = 0.3.
pub const PAPER_VILLI_BOUNDARY: [(f64, f64); 4] =
    [(0.17, 1.0), (0.2, 0.4), (0.25, 0.3), (0.3, 0.2)];

/// The paper's σ* at α+β = 2 (§2).
pub const PAPER_SIGMA_STAR: f64 = 0.165;

/// The σ* line of a diagram and where its value comes from (shown in the legend).
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaStarLine {
    pub value: f64,
    pub source: String,
}

impl SigmaStarLine {
    pub fn paper() -> Self {
        Self {
            value: PAPER_SIGMA_STAR,
            source: "paper".into(),
        }
    }
}

/// The colour of a grid point whose runs all failed.
const FAILED_GREY: RGBColor = RGBColor(150, 150, 150);

/// Draws the marker of a strain mode at `at` (circle uniaxial, triangle
/// isotropic, cross sequential, square none) on any drawing area, filled or
/// (`hollow`) outlined.
fn draw_marker<DB: DrawingBackend, C: CoordTranslate>(
    area: &DrawingArea<DB, C>,
    mode: &str,
    at: C::From,
    c: RGBColor,
    hollow: bool,
) -> Result<(), String>
where
    C::From: Clone,
{
    // Hollow: the marker in its colour with a white one of about half its
    // size inside (a stroked triangle is filled by plotters all the same).
    let mut r = Ok(());
    for (scale, colour) in [(1.0, c), (0.5, WHITE)]
        .into_iter()
        .take(1 + hollow as usize)
    {
        let size = |s: f64| (s * scale).round() as i32;
        r = r.and(match mode {
            "uniaxial-x" | "uniaxial-y" => {
                area.draw(&Circle::new(at.clone(), size(7.0), colour.filled()))
            }
            "isotropic" => area.draw(&TriangleMarker::new(at.clone(), size(9.0), colour.filled())),
            "sequential" => area.draw(&Cross::new(at.clone(), size(7.0), colour.stroke_width(3))),
            _ => {
                let h = size(6.0);
                area.draw(
                    &(EmptyElement::at(at.clone())
                        + Rectangle::new([(-h, -h), (h, h)], colour.filled())),
                )
            }
        });
    }
    r.map_err(|e| e.to_string())
}

/// Writes the state diagram: σ across, β−α up, colour = majority label,
/// filled = fluid and hollow = solid (the majority phase, measured apart from
/// the label; filled where unmeasured), marker = strain mode (circle uniaxial,
/// triangle isotropic, cross sequential, square none), ringed where the
/// point's replicas disagree on the label; `sigma_star` is drawn as a dashed
/// vertical line, the paper's villi boundary as a dotted line.
pub fn diagram_png(
    points: &[Point],
    sigma_star: Option<&SigmaStarLine>,
    path: &Path,
) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let root = BitMapBackend::new(path, (900, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (plot, legend) = root.split_horizontally(700);
    let sigmas: Vec<f64> = points.iter().filter_map(|p| p.number("sigma")).collect();
    let dbetas: Vec<f64> = points
        .iter()
        .filter_map(|p| p.number("beta_minus_alpha"))
        .collect();
    let xmax = sigmas.iter().cloned().fold(0.3, f64::max) * 1.08;
    let ymax = dbetas.iter().cloned().fold(1.0, f64::max) * 1.08;
    let mut chart = ChartBuilder::on(&plot)
        .caption("State diagram", (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.02 * xmax..xmax, -0.05 * ymax..ymax)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("σ (tension fluctuations)")
        .y_desc("β − α (differential tension)")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 17))
        .light_line_style(WHITE)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(DashedLineSeries::new(
            PAPER_VILLI_BOUNDARY.iter().cloned(),
            4,
            4,
            BLACK.mix(0.6).stroke_width(2),
        ))
        .map_err(|e| err(e.to_string()))?;
    if let Some(s) = sigma_star.map(|l| l.value) {
        chart
            .draw_series(DashedLineSeries::new(
                [(s, -0.05 * ymax), (s, ymax)],
                10,
                6,
                RGBColor(120, 0, 120).stroke_width(2),
            ))
            .map_err(|e| err(e.to_string()))?;
    }
    // Modes side by side at a grid point.
    let mut modes: Vec<&str> = points
        .iter()
        .filter_map(|p| p.text("strain_mode"))
        .collect();
    modes.sort();
    modes.dedup();
    let shift = 0.012 * xmax;
    for p in points {
        let (Some(s), Some(db)) = (p.number("sigma"), p.number("beta_minus_alpha")) else {
            continue;
        };
        // A point whose runs all failed is drawn grey; one with nothing
        // finished yet is left out.
        let c = match p.majority {
            Some(m) => colour(m),
            None if p.all_failed() => FAILED_GREY,
            None => continue,
        };
        let mode = p.text("strain_mode").unwrap_or("");
        let k = modes.iter().position(|x| *x == mode).unwrap_or(0) as f64;
        let x = s + shift * (k - (modes.len() as f64 - 1.0) / 2.0);
        let solid = p.phase() == Some(crate::phase::Phase::Solid);
        draw_marker(chart.plotting_area(), mode, (x, db), c, solid).map_err(&err)?;
        if p.split() {
            chart
                .plotting_area()
                .draw(&Circle::new((x, db), 10, BLACK.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    let text = |s: &str, at: (i32, i32)| Text::new(s.to_string(), at, (FONT, 15).into_font());
    let mut y = 60;
    for m in Morphology::ALL {
        legend
            .draw(&Circle::new((20, y), 7, colour(m).filled()))
            .and_then(|_| legend.draw(&text(m.name(), (35, y - 9))))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    if points.iter().any(Point::all_failed) {
        legend
            .draw(&Circle::new((20, y), 7, FAILED_GREY.filled()))
            .and_then(|_| legend.draw(&text("failed, none done", (35, y - 9))))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    for (name, hollow) in [("fluid: filled", false), ("solid: hollow", true)] {
        draw_marker(&legend, "uniaxial-x", (20, y), BLACK, hollow).map_err(&err)?;
        legend
            .draw(&text(name, (35, y - 9)))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    if points.iter().any(Point::split) {
        legend
            .draw(&Circle::new((20, y), 10, BLACK.stroke_width(2)))
            .and_then(|_| legend.draw(&text("replicas disagree", (38, y - 9))))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    y += 20;
    for (name, mode) in [
        ("uniaxial", "uniaxial-x"),
        ("isotropic", "isotropic"),
        ("sequential", "sequential"),
        ("none", "none"),
    ] {
        if !modes.contains(&mode) {
            continue;
        }
        draw_marker(&legend, mode, (20, y), BLACK, false).map_err(&err)?;
        legend
            .draw(&text(name, (35, y - 9)))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    y += 20;
    if let Some(l) = sigma_star {
        legend
            .draw(&text(&format!("σ* = {:.3} (dashed)", l.value), (10, y)))
            .map_err(|e| err(e.to_string()))?;
        for line in wrap_path(&format!("from {}", l.source), 24) {
            y += 18;
            legend
                .draw(&text(&line, (10, y)))
                .map_err(|e| err(e.to_string()))?;
        }
        y += 26;
    }
    legend
        .draw(&text("paper villi", (10, y)))
        .and_then(|_| legend.draw(&text("boundary: dotted", (10, y + 18))))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}

/// A colour map from dark blue (low) through white to dark red (high), like
/// the paper's height maps.
pub fn height_colour(u: f64) -> RGBColor {
    let stops = [
        (0.0, (20.0, 40.0, 120.0)),
        (0.5, (245.0, 245.0, 245.0)),
        (1.0, (140.0, 20.0, 20.0)),
    ];
    let u = u.clamp(0.0, 1.0);
    let (a, b) = if u <= 0.5 {
        (stops[0], stops[1])
    } else {
        (stops[1], stops[2])
    };
    let t = (u - a.0) / (b.0 - a.0);
    let mix = |x: f64, y: f64| (x + t * (y - x)).round() as u8;
    RGBColor(mix(a.1.0, b.1.0), mix(a.1.1, b.1.1), mix(a.1.2, b.1.2))
}

/// Apical heights of a tissue's cells about their mean
/// ([`apical_height_field`]), and the largest |z − ⟨z⟩|.
fn heights_of(t: &Tissue) -> (Vec<f64>, f64) {
    let heights: Vec<f64> = apical_height_field(t).iter().map(|p| p.z).collect();
    let range = heights.iter().map(|z| z.abs()).fold(1e-9, f64::max);
    (heights, range)
}

/// Draws a tissue's apical height map into `area`: every cell's apical polygon
/// seen from above (lowest first, so steep overlapping sides look right),
/// coloured by its height relative to ±`range` about the mean.
fn draw_height_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    t: &Tissue,
    title: &str,
    caption_size: u32,
    range: Option<f64>,
) -> Result<(), String> {
    let (lx, ly) = (t.bbox.lx, t.bbox.ly);
    let (heights, own_range) = heights_of(t);
    let range = range.unwrap_or(own_range);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, caption_size))
        .margin(8)
        .x_label_area_size(25)
        .y_label_area_size(35)
        .build_cartesian_2d(0.0..lx, 0.0..ly)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style((FONT, 12))
        .draw()
        .map_err(|e| e.to_string())?;
    let mut pts = CellPoints::new();
    let mut order: Vec<usize> = (0..heights.len()).collect();
    order.sort_by(|&a, &b| heights[a].total_cmp(&heights[b]));
    let plot = chart.plotting_area();
    for c in order {
        pts.load(t, c);
        let fill = height_colour(0.5 + 0.5 * heights[c] / range);
        let o = pts.origin;
        let ring: Vec<(f64, f64)> = pts.apical.iter().map(|p| (o.x + p.x, o.y + p.y)).collect();
        let centre = ring.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
        let (cx, cy) = (centre.0 / ring.len() as f64, centre.1 / ring.len() as f64);
        // Wrap the cell into the box; draw its images across the edges it crosses.
        let (ox, oy) = ((cx.rem_euclid(lx)) - cx, (cy.rem_euclid(ly)) - cy);
        for sx in [-lx, 0.0, lx] {
            for sy in [-ly, 0.0, ly] {
                let shifted: Vec<(f64, f64)> = ring
                    .iter()
                    .map(|p| (p.0 + ox + sx, p.1 + oy + sy))
                    .collect();
                if shifted
                    .iter()
                    .all(|p| p.0 < 0.0 || p.0 > lx || p.1 < 0.0 || p.1 > ly)
                {
                    continue;
                }
                let mut closed = shifted.clone();
                closed.push(shifted[0]);
                plot.draw(&Polygon::new(shifted, fill.filled()))
                    .and_then(|_| plot.draw(&PathElement::new(closed, BLACK.mix(0.35))))
                    .map_err(|e| e.to_string())?;
            }
        }
    }
    Ok(())
}

/// Draws a vertical colour bar of [`height_colour`] into `bar`, from `top` to
/// `bottom` (pixels), with `title` above it and `ticks` (u ∈ [0, 1] from the
/// bottom, text) beside it.
fn draw_colour_bar<DB: DrawingBackend>(
    bar: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    ticks: &[(f64, String)],
    top: i32,
    bottom: i32,
) -> Result<(), String> {
    for k in top..bottom {
        let u = 1.0 - (k - top) as f64 / (bottom - top) as f64;
        bar.draw(&Rectangle::new(
            [(20, k), (45, k + 1)],
            height_colour(u).filled(),
        ))
        .map_err(|e| e.to_string())?;
    }
    for (u, text) in ticks {
        let k = top + ((1.0 - u) * (bottom - top) as f64) as i32;
        bar.draw(&Text::new(
            text.clone(),
            (52, k - 8),
            (FONT, 14).into_font(),
        ))
        .map_err(|e| e.to_string())?;
    }
    bar.draw(&Text::new(title, (10, top - 28), (FONT, 15).into_font()))
        .map_err(|e| e.to_string())
}

/// The ticks of a height colour bar spanning ±`range`.
fn height_ticks(range: f64) -> [(f64, String); 3] {
    [
        (1.0, format!("{range:+.2}")),
        (0.5, "+0.00".into()),
        (0.0, format!("{:+.2}", -range)),
    ]
}

/// Writes the apical height map of a tissue (paper Fig. 2a style), with a
/// colour bar.
pub fn height_png(t: &Tissue, title: &str, path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let (lx, ly) = (t.bbox.lx, t.bbox.ly);
    let side = 640u32;
    let w = (side as f64 * (lx / ly).clamp(0.5, 2.0)) as u32 + 140;
    let root = BitMapBackend::new(path, (w, side + 60)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (plot, bar) = root.split_horizontally(w - 120);
    draw_height_map(&plot, t, title, 20, None).map_err(&err)?;
    let range = heights_of(t).1;
    draw_colour_bar(&bar, "z − ⟨z⟩", &height_ticks(range), 40, side as i32 - 20).map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// One height map of a montage, at (row, column) of its grid.
pub struct Panel<'a> {
    pub row: usize,
    pub column: usize,
    pub title: String,
    pub tissue: &'a Tissue,
}

/// `s` in lines of at most `width` characters, broken after a `/` where it
/// can be (a path in a narrow legend); a longer piece stays whole.
fn wrap_path(s: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for piece in s.split_inclusive('/') {
        let last = lines.last_mut().expect("one line at least");
        if !last.is_empty() && last.chars().count() + piece.chars().count() > width {
            lines.push(piece.to_string());
        } else {
            last.push_str(piece);
        }
    }
    lines
}

/// Writes a montage of height maps on a grid of `rows` × `columns` (paper
/// Fig. 2a: σ across, β−α down), each panel at its own place (a grid point
/// without one stays blank), all on one colour scale (the largest
/// |z − ⟨z⟩| of them all), each with its title.
pub fn montage_png(
    panels: &[Panel],
    rows: usize,
    columns: usize,
    path: &Path,
) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let (rows, columns) = (rows.max(1), columns.max(1));
    let cell = 360u32;
    let (w, h) = (cell * columns as u32 + 120, cell * rows as u32);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (grid, bar) = root.split_horizontally(w - 120);
    let range = panels
        .iter()
        .map(|p| heights_of(p.tissue).1)
        .fold(1e-9, f64::max);
    let areas = grid.split_evenly((rows, columns));
    for p in panels.iter().filter(|p| p.row < rows && p.column < columns) {
        let area = &areas[p.row * columns + p.column];
        draw_height_map(area, p.tissue, &p.title, 15, Some(range)).map_err(&err)?;
    }
    draw_colour_bar(&bar, "z − ⟨z⟩", &height_ticks(range), 60, h as i32 - 40).map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// One curve of D_eff(σ) at a tissue tension: (σ, mean, standard error).
pub struct DeffCurve {
    pub alpha_plus_beta: f64,
    pub points: Vec<(f64, f64, f64)>,
    pub sigma_star: Option<f64>,
}

/// Writes D_eff against σ, one curve per α+β with error bars, σ* marked.
pub fn deff_png(curves: &[DeffCurve], path: &Path) -> Result<(), PlotError> {
    let curves: Vec<Curve> = curves
        .iter()
        .map(|c| Curve {
            label: format!("α+β = {}", c.alpha_plus_beta),
            points: c.points.clone(),
            marks: c.sigma_star.iter().map(|&s| (s, 0.0)).collect(),
        })
        .collect();
    let axes = Axes {
        title: "Effective diffusion coefficient (σ* protocol)",
        x: "σ",
        y: "D_eff = MSD / 4t",
        x_from_zero: true,
        y_from_zero: true,
        log: false,
    };
    curves_png(&axes, &curves, path)
}

/// One curve of a line plot: (x, mean, error-bar half-length) points and
/// points to mark with a triangle.
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64, f64)>,
    pub marks: Vec<(f64, f64)>,
}

/// Title and axis names of a line plot; each axis starts at 0 if asked to,
/// else just below the lowest point; `log` makes both axes logarithmic (points
/// with a coordinate ≤ 0 are left out).
pub struct Axes<'a> {
    pub title: &'a str,
    pub x: &'a str,
    pub y: &'a str,
    pub x_from_zero: bool,
    pub y_from_zero: bool,
    pub log: bool,
}

/// The plotted range of values from `low` to `high`, padded by a tenth.
fn padded(low: f64, high: f64, from_zero: bool) -> std::ops::Range<f64> {
    let low = if from_zero { 0.0 } else { low.min(high) };
    let pad = 0.1 * (high - low).max(1e-9);
    (if from_zero { 0.0 } else { low - pad })..high + pad
}

/// The range from `low` to `high` widened by a factor 1.5 each way (log axes).
fn widened(low: f64, high: f64) -> std::ops::Range<f64> {
    let low = low.min(high).max(1e-300);
    low / 1.5..high.max(low) * 1.5
}

/// Writes curves with error bars (bars only where a point's error is > 0).
pub fn curves_png(axes: &Axes, curves: &[Curve], path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let root = BitMapBackend::new(path, (820, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(axes.title, (FONT, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80);
    if axes.log {
        let kept: Vec<Curve> = curves
            .iter()
            .map(|c| Curve {
                label: c.label.clone(),
                points: c
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0 > 0.0 && p.1 > 0.0)
                    .map(|p| (p.0, p.1, 0.0))
                    .collect(),
                marks: Vec::new(),
            })
            .collect();
        let all = || kept.iter().flat_map(|c| c.points.iter());
        let min = |f: fn(&(f64, f64, f64)) -> f64| all().map(f).fold(f64::MAX, f64::min);
        let max = |f: fn(&(f64, f64, f64)) -> f64| all().map(f).fold(f64::MIN, f64::max);
        let chart = builder
            .build_cartesian_2d(
                widened(min(|p| p.0), max(|p| p.0)).log_scale(),
                widened(min(|p| p.1), max(|p| p.1)).log_scale(),
            )
            .map_err(|e| err(e.to_string()))?;
        draw_curves(chart, axes, &kept).map_err(&err)?;
    } else {
        let all = || curves.iter().flat_map(|c| c.points.iter());
        let xrange = padded(
            all().map(|p| p.0).fold(f64::MAX, f64::min),
            all().map(|p| p.0).fold(f64::MIN, f64::max),
            axes.x_from_zero,
        );
        let yrange = padded(
            all().map(|p| p.1 - p.2).fold(f64::MAX, f64::min),
            all().map(|p| p.1 + p.2).fold(f64::MIN, f64::max),
            axes.y_from_zero,
        );
        let chart = builder
            .build_cartesian_2d(xrange, yrange)
            .map_err(|e| err(e.to_string()))?;
        draw_curves(chart, axes, curves).map_err(&err)?;
    }
    root.present().map_err(|e| err(e.to_string()))
}

/// A tick label: three significant digits, without float noise.
fn tick(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&v.abs()) {
        return format!("{v:.1e}");
    }
    let digits = (2 - v.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Draws the mesh, the curves, their error bars and marks, and the legend.
fn draw_curves<'a, DB, X, Y>(
    mut chart: ChartContext<'a, DB, Cartesian2d<X, Y>>,
    axes: &Axes,
    curves: &[Curve],
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    chart
        .configure_mesh()
        .x_desc(axes.x)
        .y_desc(axes.y)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(e)?;
    for (k, c) in curves.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|p| (p.0, p.1)),
                colour.stroke_width(2),
            ))
            .map_err(e)?
            .label(c.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(
                c.points
                    .iter()
                    .map(|p| Circle::new((p.0, p.1), 3, colour.filled())),
            )
            .map_err(e)?;
        chart
            .draw_series(c.points.iter().filter(|p| p.2 > 0.0).map(|p| {
                let low = if axes.y_from_zero {
                    (p.1 - p.2).max(0.0)
                } else {
                    p.1 - p.2
                };
                ErrorBar::new_vertical(p.0, low, p.1, p.1 + p.2, colour.filled(), 6)
            }))
            .map_err(e)?;
        chart
            .draw_series(
                c.marks
                    .iter()
                    .map(|&m| TriangleMarker::new(m, 8, colour.filled())),
            )
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(e)
}

/// Writes D_eff over (σ, α+β) as a colour map of log₁₀ D_eff (paper Fig. 1b),
/// each grid point a tile, with σ* of each α+β as white points and the fitted
/// law σ* = A (α+β)^b as a white line.
pub fn deff_map_png(
    curves: &[DeffCurve],
    law: Option<(f64, f64)>,
    path: &Path,
) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let root = BitMapBackend::new(path, (820, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (plot, bar) = root.split_horizontally(700);
    let sigmas: Vec<f64> = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.0))
        .collect();
    let apbs: Vec<f64> = curves.iter().map(|c| c.alpha_plus_beta).collect();
    let step = |v: &[f64]| {
        let mut u = v.to_vec();
        u.sort_by(f64::total_cmp);
        u.dedup();
        u.windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min)
    };
    let (ds, da) = (step(&sigmas).min(0.05), step(&apbs).min(0.5));
    let (ds, da) = (
        if ds.is_finite() { ds } else { 0.05 },
        if da.is_finite() { da } else { 0.5 },
    );
    let (smin, smax) = (
        sigmas.iter().cloned().fold(f64::INFINITY, f64::min) - ds / 2.0,
        sigmas.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + ds / 2.0,
    );
    let (amin, amax) = (
        apbs.iter().cloned().fold(f64::INFINITY, f64::min) - da / 2.0,
        apbs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + da / 2.0,
    );
    let mut chart = ChartBuilder::on(&plot)
        .caption("D_eff(σ, α+β), log scale", (FONT, 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(smin..smax, amin..amax)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("σ")
        .y_desc("α + β")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let (lo, hi) = (-7.0, -2.0);
    let shade = |d: f64| height_colour((d.max(1e-12).log10() - lo) / (hi - lo));
    let area = chart.plotting_area();
    // Each point's cell reaches halfway to its neighbours in σ (rows may mix a
    // coarse grid with refinements), so the map has no blank gaps.
    for c in curves {
        let a = c.alpha_plus_beta;
        let n = c.points.len();
        for (k, &(s, d, _)) in c.points.iter().enumerate() {
            let left = if k == 0 {
                s - ds / 2.0
            } else {
                0.5 * (c.points[k - 1].0 + s)
            };
            let right = if k + 1 == n {
                s + ds / 2.0
            } else {
                0.5 * (s + c.points[k + 1].0)
            };
            area.draw(&Rectangle::new(
                [(left, a - da / 2.0), (right, a + da / 2.0)],
                shade(d).filled(),
            ))
            .map_err(|e| err(e.to_string()))?;
        }
    }
    if let Some((pre, exp)) = law {
        let line: Vec<(f64, f64)> = (0..=100)
            .map(|k| amin + (amax - amin) * k as f64 / 100.0)
            .map(|a| (pre * a.powf(exp), a))
            .filter(|p| p.0 >= smin && p.0 <= smax)
            .collect();
        area.draw(&PathElement::new(line, WHITE.stroke_width(3)))
            .map_err(|e| err(e.to_string()))?;
    }
    for c in curves {
        if let Some(s) = c.sigma_star {
            area.draw(&Circle::new((s, c.alpha_plus_beta), 6, WHITE.filled()))
                .and_then(|_| area.draw(&Circle::new((s, c.alpha_plus_beta), 6, BLACK)))
                .map_err(|e| err(e.to_string()))?;
        }
    }
    let ticks: Vec<(f64, String)> = [lo, (lo + hi) / 2.0, hi]
        .iter()
        .map(|v| ((v - lo) / (hi - lo), format!("1e{v:.1}")))
        .collect();
    draw_colour_bar(&bar, "D_eff", &ticks, 60, 480).map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// Writes a run's morphology series: the orientation and excursion features
/// the fold labels rest on against time, with the label of each observation
/// as a coloured band along the bottom.
pub fn series_png(series: &MorphologySeries, path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = fail(path);
    let p = &series.points;
    if p.is_empty() {
        return Err(err("no observations".into()));
    }
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| err(x.to_string()))?;
    let (t0, t1) = (p[0].t, p[p.len() - 1].t);
    let half = if p.len() > 1 {
        0.5 * (t1 - t0) / (p.len() - 1) as f64
    } else {
        0.5
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!("Morphology along the run: {}", series.title),
            (FONT, 18),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(t0 - half..t1 + half, -0.15..1.05)
        .map_err(|x| err(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("t")
        .y_desc("order, coherence, spanning, angle / 45°")
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(|x| err(x.to_string()))?;
    type Feature = fn(&SeriesPoint) -> f64;
    let curves: [(&str, Feature); 5] = [
        ("nematic order", |q| q.nematic_order),
        ("zig-zag order", |q| q.zigzag_order),
        ("zig-zag angle / 45°", |q| q.zigzag_angle / 45.0),
        ("coherence", |q| q.coherence),
        ("crest spanning", |q| q.bump_spanning),
    ];
    for (k, (name, f)) in curves.iter().enumerate() {
        let colour = Palette99::pick(k).to_rgba();
        chart
            .draw_series(LineSeries::new(
                p.iter().map(|q| (q.t, f(q))),
                colour.stroke_width(2),
            ))
            .map_err(|x| err(x.to_string()))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    let mut shown = Vec::new();
    for q in p {
        let c = colour(q.label);
        let band = Rectangle::new([(q.t - half, -0.13), (q.t + half, -0.05)], c.filled());
        let series = chart
            .draw_series(std::iter::once(band))
            .map_err(|x| err(x.to_string()))?;
        if !shown.contains(&q.label) {
            shown.push(q.label);
            series
                .label(format!("label: {}", q.label))
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.filled()));
        }
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|x| err(x.to_string()))?;
    root.present().map_err(|x| err(x.to_string()))
}

#[cfg(test)]
mod tests {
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
