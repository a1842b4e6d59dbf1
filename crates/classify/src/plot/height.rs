//! Height maps of one state (Fig. 2a) and montages of many.

use super::*;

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
pub(super) fn heights_of(t: &Tissue) -> (Vec<f64>, f64) {
    let heights: Vec<f64> = apical_height_field(t).iter().map(|p| p.z).collect();
    let range = heights.iter().map(|z| z.abs()).fold(1e-9, f64::max);
    (heights, range)
}

/// Draws a tissue's apical height map into `area`: every cell's apical polygon
/// seen from above (lowest first, so steep overlapping sides look right),
/// coloured by its height relative to ±`range` about the mean, on axes of
/// `extent` (default: the tissue's box).
pub(super) fn draw_height_map<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    t: &Tissue,
    title: &str,
    caption_size: u32,
    range: Option<f64>,
    extent: Option<(f64, f64)>,
) -> Result<(), String> {
    let (lx, ly) = (t.bbox.lx, t.bbox.ly);
    let (ex, ey) = extent.unwrap_or((lx, ly));
    let (heights, own_range) = heights_of(t);
    let range = range.unwrap_or(own_range);
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, caption_size))
        .margin(8)
        .x_label_area_size(25)
        .y_label_area_size(35)
        .build_cartesian_2d(0.0..ex, 0.0..ey)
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
    if (ex, ey) != (lx, ly) {
        // Axes wider than the box (a movie's): blank the images beyond it
        // and draw its outline.
        let blank = WHITE.filled();
        plot.draw(&Rectangle::new([(lx, 0.0), (ex, ey)], blank))
            .and_then(|_| plot.draw(&Rectangle::new([(0.0, ly), (ex, ey)], blank)))
            .and_then(|_| {
                plot.draw(&PathElement::new(
                    vec![(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly), (0.0, 0.0)],
                    BLACK.mix(0.6),
                ))
            })
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// Draws a vertical colour bar of [`height_colour`] into `bar`, from `top` to
/// `bottom` (pixels), with `title` above it and `ticks` (u ∈ [0, 1] from the
/// bottom, text) beside it.
pub(super) fn draw_colour_bar<DB: DrawingBackend>(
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
pub(super) fn height_ticks(range: f64) -> [(f64, String); 3] {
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
    draw_height_map(&plot, t, title, 20, None, None).map_err(&err)?;
    let range = heights_of(t).1;
    draw_colour_bar(&bar, "z − ⟨z⟩", &height_ticks(range), 40, side as i32 - 20).map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}

/// The width of a movie frame's colour bar, in pixels.
const FRAME_BAR: u32 = 110;

/// The width of a movie frame `height` pixels high whose map spans
/// `extent`: the map's cells keep their shape.
pub fn frame_width(extent: (f64, f64), height: u32) -> u32 {
    // The map's own margins: caption, axis labels and the chart's margin.
    let map_height = height.saturating_sub(70) as f64;
    (map_height * extent.0 / extent.1.max(1e-9)).round() as u32 + 51 + FRAME_BAR
}

/// One frame of a movie: the apical height map of `t` on axes of `extent`
/// (the largest box of the movie, so that the tissue is seen to shrink) and
/// the colour scale ±`range` (the movie's), as RGB pixels of `width` ×
/// `height`.
pub fn height_frame(
    t: &Tissue,
    title: &str,
    range: f64,
    extent: (f64, f64),
    (width, height): (u32, u32),
) -> Result<Vec<u8>, String> {
    register_font();
    let mut rgb = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (plot, bar) = root.split_horizontally(width - FRAME_BAR);
        draw_height_map(&plot, t, title, 15, Some(range), Some(extent))?;
        draw_colour_bar(
            &bar,
            "z − ⟨z⟩",
            &height_ticks(range),
            40,
            height as i32 - 20,
        )?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(rgb)
}

/// The largest |z − ⟨z⟩| of a tissue's apical heights: a movie's colour
/// scale is the largest of its frames'.
pub fn height_range(t: &Tissue) -> f64 {
    heights_of(t).1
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
pub(super) fn wrap_path(s: &str, width: usize) -> Vec<String> {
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
        draw_height_map(area, p.tissue, &p.title, 15, Some(range), None).map_err(&err)?;
    }
    draw_colour_bar(&bar, "z − ⟨z⟩", &height_ticks(range), 60, h as i32 - 40).map_err(&err)?;
    root.present().map_err(|e| err(e.to_string()))
}
