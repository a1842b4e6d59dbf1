//! Where a state diagram's labels change: between neighbouring points of a
//! line (every key column fixed but one axis) whose majority label or
//! majority phase differ. The boundary lies between them; its estimate is
//! their midpoint, uncertain by half their spacing. `sweep refine` runs the
//! midpoints, and each level halves the uncertainty.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use crate::diagram::{DiagramPoint, KEY_COLUMNS};
use crate::labels::Morphology;
use crate::phase::Phase;

/// The axes a diagram's boundaries are looked for along.
pub const DIAGRAM_AXES: [&str; 2] = ["sigma", "beta_minus_alpha"];

/// A point's side of a crossing: its majority label and phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Side {
    pub label: Morphology,
    pub phase: Option<Phase>,
}

/// Two neighbours on a line whose label or phase differ.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossing {
    /// The key column that varies along the line.
    pub axis: &'static str,
    /// Index in the diagram's points of the neighbour with the smaller and
    /// the larger value of `axis`.
    pub lower: usize,
    pub upper: usize,
    /// Their values of `axis`.
    pub lo: f64,
    pub hi: f64,
    pub below: Side,
    pub above: Side,
}

impl Crossing {
    /// The boundary's estimate: the midpoint.
    pub fn estimate(&self) -> f64 {
        0.5 * (self.lo + self.hi)
    }

    /// Its uncertainty: half the spacing of the neighbours.
    pub fn half_width(&self) -> f64 {
        0.5 * (self.hi - self.lo)
    }

    /// How many of its two neighbours have an uncertain label: a boundary
    /// drawn against one of them may move when it is decided.
    pub fn uncertain_points(&self, points: &[DiagramPoint]) -> usize {
        [self.lower, self.upper]
            .iter()
            .filter(|&&i| points[i].uncertain())
            .count()
    }

    pub fn label_changes(&self) -> bool {
        self.below.label != self.above.label
    }

    pub fn phase_changes(&self) -> bool {
        self.below.phase != self.above.phase
    }

    /// What the crossing separates: the two labels in [`Morphology::ALL`]
    /// order (`longitudinal|villi`), or `solid|fluid` where only the phase
    /// changes.
    pub fn kind(&self) -> String {
        if self.label_changes() {
            let (a, b) = (self.below.label, self.above.label);
            let (a, b) = if (a as usize) <= (b as usize) {
                (a, b)
            } else {
                (b, a)
            };
            format!("{}|{}", a.name(), b.name())
        } else {
            "solid|fluid".into()
        }
    }
}

fn side(p: &DiagramPoint) -> Option<Side> {
    p.majority.map(|label| Side {
        label,
        phase: p.phase(),
    })
}

/// The crossings along `axis` (a numeric key column): the points with a
/// majority label are grouped into lines (every other key column equal),
/// sorted along the axis, and each pair of consecutive points whose label
/// or phase differ is one crossing. Points without a done run are passed
/// over: the neighbours either side of them are neighbours.
pub fn crossings(points: &[DiagramPoint], axis: &'static str) -> Vec<Crossing> {
    let Some(a) = KEY_COLUMNS.iter().position(|c| *c == axis) else {
        return Vec::new();
    };
    let mut lines: BTreeMap<Vec<String>, Vec<(f64, usize)>> = BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        let (Some(x), Some(_)) = (p.number(axis), p.majority) else {
            continue;
        };
        let mut line = p.key.clone();
        line[a].clear();
        lines.entry(line).or_default().push((x, i));
    }
    let mut out = Vec::new();
    for (_, mut members) in lines {
        members.sort_by(|x, y| x.0.total_cmp(&y.0));
        for pair in members.windows(2) {
            let ((lo, lower), (hi, upper)) = (pair[0], pair[1]);
            let (Some(below), Some(above)) = (side(&points[lower]), side(&points[upper])) else {
                continue;
            };
            if below != above && hi > lo {
                out.push(Crossing {
                    axis,
                    lower,
                    upper,
                    lo,
                    hi,
                    below,
                    above,
                });
            }
        }
    }
    out
}

/// The crossings of a diagram along both of its axes (σ, β−α).
pub fn diagram_crossings(points: &[DiagramPoint]) -> Vec<Crossing> {
    DIAGRAM_AXES
        .iter()
        .flat_map(|axis| crossings(points, axis))
        .collect()
}

/// `boundaries.csv`: one row per crossing. The key columns are the line's,
/// the axis column holding the estimate; `lo` and `hi` are the neighbours.
pub fn boundaries_csv(points: &[DiagramPoint], crossings: &[Crossing]) -> String {
    let mut out = String::from("axis,boundary,");
    out.push_str(&KEY_COLUMNS.join(","));
    out.push_str(
        ",estimate,half_width,lo,hi,label_below,label_above,phase_below,phase_above,uncertain_points\n",
    );
    for c in crossings {
        let a = KEY_COLUMNS.iter().position(|k| *k == c.axis);
        let mut key = points[c.lower].key.clone();
        if let Some(a) = a {
            key[a] = round(c.estimate()).to_string();
        }
        let phase = |s: &Side| s.phase.map(Phase::name).unwrap_or("");
        writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            c.axis,
            c.kind(),
            key.join(","),
            round(c.estimate()),
            round(c.half_width()),
            c.lo,
            c.hi,
            c.below.label.name(),
            c.above.label.name(),
            phase(&c.below),
            phase(&c.above),
            c.uncertain_points(points)
        )
        .unwrap();
    }
    out
}

/// The crossings in words, one line each, grouped by line.
pub fn boundaries_text(points: &[DiagramPoint], crossings: &[Crossing]) -> String {
    let mut out = String::new();
    if crossings.is_empty() {
        return out;
    }
    out.push_str("Boundaries (midpoint of differing neighbours ± half their spacing):\n");
    for c in crossings {
        let p = &points[c.lower];
        let other = DIAGRAM_AXES
            .iter()
            .filter(|a| **a != c.axis)
            .map(|a| format!("{} = {}", symbol(a), p.text(a).unwrap_or("")))
            .collect::<Vec<_>>()
            .join(", ");
        writeln!(
            out,
            "  {}, {other}: {} at {} = {} ± {}",
            p.text("strain_mode").unwrap_or(""),
            c.kind(),
            symbol(c.axis),
            round(c.estimate()),
            round(c.half_width())
        )
        .unwrap();
    }
    out
}

/// The paper's symbol of a key column.
pub fn symbol(axis: &str) -> &str {
    match axis {
        "sigma" => "σ",
        "beta_minus_alpha" => "β−α",
        "alpha_plus_beta" => "α+β",
        "duration" => "T",
        other => other,
    }
}

/// A value as a short decimal (12 significant digits: a midpoint's binary
/// noise away).
pub fn round(x: f64) -> f64 {
    format!("{x:.11e}").parse().unwrap_or(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::store::summary::{RowStatus, SummaryRow};
    use std::path::Path;

    fn row(sigma: f64, db: f64, label: Morphology, phase: Phase) -> SummaryRow {
        let mut r = SummaryRow::default();
        r.run.strain_mode = "uniaxial-x".into();
        (r.run.sigma, r.run.beta_minus_alpha) = (sigma, db);
        r.outcome.status = RowStatus::Done;
        r.label.label = Some(label);
        r.label.confidence = Some(0.9);
        r.label.phase = Some(phase);
        r
    }

    #[test]
    fn neighbours_that_differ_in_label_or_phase_cross_and_others_do_not() {
        use Morphology::{Longitudinal, Previlli, Villi};
        use Phase::{Fluid, Solid};
        let rows = vec![
            row(0.0, 0.0, Longitudinal, Solid),
            row(0.2, 0.0, Previlli, Fluid),
            row(0.1, 0.0, Longitudinal, Solid),
            row(0.3, 0.0, Previlli, Fluid),
            row(0.0, 1.0, Longitudinal, Solid),
            row(0.1, 1.0, Longitudinal, Fluid),
            row(0.2, 1.0, Villi, Fluid),
            row(0.3, 1.0, Villi, Fluid),
        ];
        let points = crate::diagram::aggregate(Path::new("s.csv"), &rows).unwrap();
        let along_sigma = crossings(&points, "sigma");
        let found: Vec<(String, f64, f64)> = along_sigma
            .iter()
            .map(|c| (c.kind(), c.estimate(), c.half_width()))
            .collect();
        // The rows are out of order along σ: sorted first. The phase changes
        // at β−α = 1 before the label does.
        assert_eq!(
            found,
            vec![
                ("longitudinal|previlli".into(), 0.15000000000000002, 0.05),
                ("solid|fluid".into(), 0.05, 0.05),
                ("longitudinal|villi".into(), 0.15000000000000002, 0.05),
            ]
        );
        let along_db = crossings(&points, "beta_minus_alpha");
        let kinds: Vec<(f64, String)> = along_db
            .iter()
            .map(|c| (points[c.lower].number("sigma").unwrap(), c.kind()))
            .collect();
        assert_eq!(
            kinds,
            vec![
                (0.1, "solid|fluid".into()),
                (0.2, "previlli|villi".into()),
                (0.3, "previlli|villi".into()),
            ]
        );
        let csv = boundaries_csv(&points, &diagram_crossings(&points));
        assert_eq!(csv.lines().count(), 1 + 6);
        assert!(
            csv.lines().any(
                |l| l.starts_with("sigma,longitudinal|previlli,uniaxial-x,0,0,0.15,")
                    && l.contains(",0.15,0.05,0.1,0.2,longitudinal,previlli,solid,fluid")
            ),
            "{csv}"
        );
        let text = boundaries_text(&points, &along_sigma);
        assert!(
            text.contains("β−α = 0: longitudinal|previlli at σ = 0.15 ± 0.05"),
            "{text}"
        );
    }

    #[test]
    fn a_point_without_a_done_run_is_passed_over() {
        use Morphology::{Longitudinal, Villi};
        let mut rows = vec![
            row(0.0, 0.0, Longitudinal, Phase::Solid),
            row(0.1, 0.0, Longitudinal, Phase::Solid),
            row(0.2, 0.0, Villi, Phase::Fluid),
        ];
        rows[1].outcome.status = RowStatus::Failed;
        rows[1].label.label = None;
        let points = crate::diagram::aggregate(Path::new("s.csv"), &rows).unwrap();
        let c = crossings(&points, "sigma");
        assert_eq!(c.len(), 1);
        assert_eq!((c[0].lo, c[0].hi), (0.0, 0.2));
        assert!(crossings(&points, "no_such_column").is_empty());
    }
}
