//! Line plots: D_eff(σ) and its map over (σ, α+β) (Fig. 1b), curves on
//! linear or log axes, and a run's morphology series.

use super::height::draw_colour_bar;
use super::*;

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
pub(super) fn padded(low: f64, high: f64, from_zero: bool) -> std::ops::Range<f64> {
    let low = if from_zero { 0.0 } else { low.min(high) };
    let pad = 0.1 * (high - low).max(1e-9);
    (if from_zero { 0.0 } else { low - pad })..high + pad
}

/// The range from `low` to `high` widened by a factor 1.5 each way (log axes).
pub(super) fn widened(low: f64, high: f64) -> std::ops::Range<f64> {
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
pub(super) fn tick(v: f64) -> String {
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
pub(super) fn draw_curves<'a, DB, X, Y>(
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
    // An empty map has no range to draw over (plotters would not end).
    if sigmas.is_empty() {
        return Err(err("no D_eff to draw".into()));
    }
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
        ("zig-zag angle / 45°", |q| q.zigzag_angle_deg / 45.0),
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
