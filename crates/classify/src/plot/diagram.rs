//! The state diagram (paper Fig. 5a): one marker per grid point, coloured by
//! its majority label, with σ* and the paper's villi boundary.

use std::collections::BTreeMap;

use plotters::coord::types::RangedCoordf64;

use super::height::wrap_path;
use super::*;
use crate::boundary::Crossing;

/// The colour of a grid point whose runs all failed.
pub(super) const FAILED_GREY: RGBColor = RGBColor(150, 150, 150);

/// Draws the marker of a strain mode at `at` (circle uniaxial, triangle
/// isotropic, cross sequential, square none) on any drawing area, filled or
/// (`hollow`) outlined.
pub(super) fn draw_marker<DB: DrawingBackend, C: CoordTranslate>(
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

/// The mark beside a point whose label the rules are unsure of
/// ([`DiagramPoint::uncertain`]): a bold `?` at its upper right.
fn uncertain_mark() -> Text<'static, (i32, i32), String> {
    Text::new(
        "?".to_string(),
        (6, -20),
        (FONT, 17).into_font().color(&BLACK),
    )
}

/// The bars of the boundaries' brackets.
const BOUNDARY_GREY: RGBColor = RGBColor(120, 120, 120);
/// The solid|fluid boundary's line.
const PHASE_PURPLE: RGBColor = RGBColor(120, 0, 120);

/// A place in the diagram's plane: (σ, β−α).
type At = (f64, f64);

/// One boundary line: its protocol, axis and kind.
type LineKey<'a> = (Vec<&'a str>, &'a str, String);

/// A crossing's estimate and its bracket in the diagram's plane: the line's
/// other coordinate fixed.
fn plane(p: &DiagramPoint, c: &Crossing, dx: f64) -> Option<(At, [At; 2])> {
    let (s, db) = (p.number("sigma")?, p.number("beta_minus_alpha")?);
    Some(match c.axis {
        "sigma" => ((c.estimate() + dx, db), [(c.lo + dx, db), (c.hi + dx, db)]),
        "beta_minus_alpha" => ((s + dx, c.estimate()), [(s + dx, c.lo), (s + dx, c.hi)]),
        _ => return None,
    })
}

fn draw_boundaries<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &[DiagramPoint],
    crossings: &[Crossing],
    offset: &dyn Fn(&DiagramPoint) -> f64,
    reach: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let tick = 0.012 * reach;
    // The lines: one per strain mode, α+β, axis and kind, along the other axis.
    let mut lines: BTreeMap<LineKey, Vec<At>> = BTreeMap::new();
    for c in crossings {
        let p = &points[c.lower];
        let Some((at, bar)) = plane(p, c, offset(p)) else {
            continue;
        };
        chart
            .draw_series([PathElement::new(
                bar,
                BOUNDARY_GREY.mix(0.45).stroke_width(6),
            )])
            .map_err(e)?;
        let mark = match c.axis {
            "sigma" => [(at.0, at.1 - tick), (at.0, at.1 + tick)],
            _ => [(at.0 - 0.4 * tick, at.1), (at.0 + 0.4 * tick, at.1)],
        };
        chart
            .draw_series([PathElement::new(mark, BLACK.stroke_width(2))])
            .map_err(e)?;
        lines
            .entry((p.protocol(), c.axis, c.kind()))
            .or_default()
            .push(at);
    }
    for ((_, axis, kind), mut at) in lines {
        if axis == "sigma" {
            at.sort_by(|a, b| a.1.total_cmp(&b.1));
        } else {
            at.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        if kind == "solid|fluid" {
            chart
                .draw_series(DashedLineSeries::new(
                    at,
                    6,
                    4,
                    PHASE_PURPLE.mix(0.8).stroke_width(2),
                ))
                .map_err(e)?;
            continue;
        }
        let blend = kind
            .split('|')
            .filter_map(|name| name.parse::<Morphology>().ok())
            .map(colour)
            .fold((0u32, 0u32, 0u32, 0u32), |(r, g, b, n), c| {
                (r + c.0 as u32, g + c.1 as u32, b + c.2 as u32, n + 1)
            });
        let n = blend.3.max(1);
        let c = RGBColor(
            (blend.0 / n) as u8,
            (blend.1 / n) as u8,
            (blend.2 / n) as u8,
        );
        chart
            .draw_series(LineSeries::new(at, c.stroke_width(3)))
            .map_err(e)?;
    }
    Ok(())
}

/// Writes the state diagram: σ across, β−α up, colour = majority label,
/// filled = fluid and hollow = solid (the majority phase, measured apart from
/// the label; filled where unmeasured), marker = strain mode (circle uniaxial,
/// triangle isotropic, cross sequential, square none), ringed where the
/// point's replicas disagree on the label, a `?` beside it where its label is
/// uncertain ([`DiagramPoint::uncertain`]); `sigma_star` is drawn as a dashed
/// vertical line, the paper's villi boundary as a dotted line. Each crossing
/// (two neighbours that differ, [`crate::boundary`]) is drawn as a grey bar
/// between them with a tick at its midpoint, the estimate; the estimates of
/// one kind of boundary (`longitudinal|villi`, …) found along one axis are
/// joined into a line in the blend of the two labels' colours (solid|fluid
/// crossings: dashed purple).
pub fn diagram_png(
    points: &[DiagramPoint],
    crossings: &[Crossing],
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
    // Negative β−α (crypts) extends the axis down as far as the points go.
    let ymin = match dbetas.iter().cloned().fold(0.0, f64::min) {
        lowest if lowest < 0.0 => lowest * 1.08,
        _ => -0.05 * ymax,
    };
    let mut chart = ChartBuilder::on(&plot)
        .caption("State diagram", (FONT, 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.02 * xmax..xmax, ymin..ymax)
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
            crate::paper::VILLI_BOUNDARY.iter().cloned(),
            4,
            4,
            BLACK.mix(0.6).stroke_width(2),
        ))
        .map_err(|e| err(e.to_string()))?;
    // Its mirror, the crypts' boundary (§4: a crypt at −β−α is a villus at
    // +β−α), where the diagram reaches negative β−α.
    if ymin < 0.0 {
        chart
            .draw_series(DashedLineSeries::new(
                crate::paper::VILLI_BOUNDARY
                    .iter()
                    .map(|&(s, db)| (s, -db))
                    .filter(|&(_, db)| db >= ymin),
                4,
                4,
                BLACK.mix(0.6).stroke_width(2),
            ))
            .map_err(|e| err(e.to_string()))?;
    }
    if let Some(s) = sigma_star.map(|l| l.value) {
        chart
            .draw_series(DashedLineSeries::new(
                [(s, ymin), (s, ymax)],
                10,
                6,
                RGBColor(120, 0, 120).stroke_width(2),
            ))
            .map_err(|e| err(e.to_string()))?;
    }
    // Protocols side by side at a grid point.
    let protocols: Vec<Vec<&str>> = crate::diagram::protocols(points)
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    let shift = 0.012 * xmax;
    let offset = |p: &DiagramPoint| {
        let k = protocols
            .iter()
            .position(|x| *x == p.protocol())
            .unwrap_or(0) as f64;
        shift * (k - (protocols.len() as f64 - 1.0) / 2.0)
    };
    draw_boundaries(&mut chart, points, crossings, &offset, ymax.max(-ymin)).map_err(&err)?;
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
        let x = s + offset(p);
        let solid = p.phase() == Some(crate::phase::Phase::Solid);
        draw_marker(chart.plotting_area(), mode, (x, db), c, solid).map_err(&err)?;
        if p.split() {
            chart
                .plotting_area()
                .draw(&Circle::new((x, db), 10, BLACK.stroke_width(2)))
                .map_err(|e| err(e.to_string()))?;
        }
        if p.uncertain() {
            chart
                .plotting_area()
                .draw(&(EmptyElement::at((x, db)) + uncertain_mark()))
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
    if points.iter().any(DiagramPoint::all_failed) {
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
    if points.iter().any(DiagramPoint::split) {
        legend
            .draw(&Circle::new((20, y), 10, BLACK.stroke_width(2)))
            .and_then(|_| legend.draw(&text("replicas disagree", (38, y - 9))))
            .map_err(|e| err(e.to_string()))?;
        y += 28;
    }
    if points.iter().any(DiagramPoint::uncertain) {
        legend
            .draw(&(EmptyElement::at((20, y)) + uncertain_mark()))
            .and_then(|_| legend.draw(&text("label uncertain", (38, y - 9))))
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
        let drawn = points
            .iter()
            .any(|p| p.text("strain_mode").is_some_and(|m| m.starts_with(name)));
        if !drawn {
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
    if !crossings.is_empty() {
        legend
            .draw(&PathElement::new(
                [(10, y + 6), (40, y + 6)],
                BOUNDARY_GREY.stroke_width(6),
            ))
            .and_then(|_| legend.draw(&text("boundary: bar between", (45, y - 2))))
            .and_then(|_| legend.draw(&text("neighbours, tick at", (45, y + 16))))
            .and_then(|_| legend.draw(&text("the midpoint", (45, y + 34))))
            .map_err(|e| err(e.to_string()))?;
        y += 62;
    }
    legend
        .draw(&text("paper villi", (10, y)))
        .and_then(|_| legend.draw(&text("boundary: dotted", (10, y + 18))))
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}
