//! The grammar of REPRODUCTION.md's tables, and the verdict that follows
//! from a row's numbers.
//!
//! A `paper` cell is `—` (the paper gives no number or label here), or one or
//! more conditions joined by ` and `, optionally followed by
//! ` (derived: …)` where the value is ours, not the paper's (Eq. 9
//! evaluated, a point read off a figure). A condition is
//! - `≈ X`: the paper's value; agrees when |ours − X| ≤ the row's tolerance
//!   (`± T (parts)`, required; `tolerance.rs` gives its rule);
//! - `< X`, `> X`, `≤ X`, `≥ X`: a bound on ours;
//! - `< @id` …: ours against row `id`'s value (the first number of its
//!   `ours` cell), for the paper's trends ("slightly shorter at larger β−α"),
//!   decided against the two rows' combined standard error where both give
//!   a spread over their runs (`M ± SD (N runs …)`: SE = √(SD₁²/N₁ + SD₂²/N₂)):
//!   the trend agrees beyond two standard errors, differs beyond two the
//!   other way, and is `within noise` between; where either row is one run,
//!   or the spread is zero, the plain comparison decides;
//! - `< second` …: the row's first number against its second ("an excess of
//!   pentagons at the tip": top against bottom).

use std::collections::HashMap;

/// A markdown table: its header cells and its body rows by header.
pub struct Table {
    pub rows: Vec<HashMap<String, String>>,
}

/// The table whose header line starts with `header`.
pub fn table(text: &str, header: &str) -> Table {
    let mut lines = text.lines().skip_while(|l| !l.starts_with(header));
    let head = cells(
        lines
            .next()
            .unwrap_or_else(|| panic!("no table `{header}`")),
    );
    let rows = lines
        .skip(1)
        .take_while(|l| l.starts_with('|'))
        .map(|l| {
            let c = cells(l);
            assert_eq!(c.len(), head.len(), "row `{l}` has {} cells", c.len());
            head.iter().cloned().zip(c).collect()
        })
        .collect();
    Table { rows }
}

fn cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

/// The numbers of a cell, in order (`569 ± 15 (10 runs, 24 × 24)` gives 569,
/// 15, 10, 24, 24; a typographic minus is a minus).
pub fn numbers(cell: &str) -> Vec<f64> {
    tokens(cell).into_iter().map(|t| t.value).collect()
}

/// The numbers of a cell as written, for their precision (`0.170` stays
/// `0.170`; a typographic minus as `-`, as Rust prints it).
pub fn written(cell: &str) -> Vec<String> {
    tokens(cell).into_iter().map(|t| t.text).collect()
}

/// A number of a text: its value, as written, and the text after it.
struct Token {
    value: f64,
    text: String,
    after: String,
}

fn tokens(text: &str) -> Vec<Token> {
    let text = text.replace('−', "-");
    let mut out = Vec::new();
    let mut rest = text.as_str();
    while !rest.is_empty() {
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-'))
            .unwrap_or(rest.len());
        let (token, after) = rest.split_at(end);
        let token = token.trim_end_matches('.');
        if let Ok(value) = token.parse() {
            out.push(Token {
                value,
                text: token.to_string(),
                after: after.to_string(),
            });
        }
        let skip = after.chars().next().map_or(0, char::len_utf8);
        rest = &after[skip..];
    }
    out
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    Less,
    Greater,
    AtMost,
    AtLeast,
}

impl Op {
    fn parse(s: &str) -> Option<Op> {
        Some(match s {
            "<" => Op::Less,
            ">" => Op::Greater,
            "≤" => Op::AtMost,
            "≥" => Op::AtLeast,
            _ => return None,
        })
    }

    fn holds(self, a: f64, b: f64) -> bool {
        match self {
            Op::Less => a < b,
            Op::Greater => a > b,
            Op::AtMost => a <= b,
            Op::AtLeast => a >= b,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Condition {
    Value(f64),
    Bound(Op, f64),
    Row(Op, String),
    Second(Op),
}

/// A parsed `paper` cell.
#[derive(Clone, Debug, PartialEq)]
pub struct Paper {
    pub conditions: Vec<Condition>,
    pub derived: bool,
}

pub fn parse_paper(cell: &str) -> Result<Paper, String> {
    let (body, derived) = match cell.split_once(" (derived: ") {
        Some((body, why)) if why.ends_with(')') && why.len() > 1 => (body, true),
        Some(_) => return Err(format!("`{cell}`: `(derived: why)` expected")),
        None => (cell, false),
    };
    if body == "—" {
        return Ok(Paper {
            conditions: vec![],
            derived,
        });
    }
    let conditions = body
        .split(" and ")
        .map(|c| {
            let (op, arg) = c
                .split_once(' ')
                .ok_or_else(|| format!("`{c}`: `OP VALUE` expected"))?;
            if op == "≈" {
                return arg
                    .parse()
                    .map(Condition::Value)
                    .map_err(|_| format!("`{c}`: a number after ≈ expected"));
            }
            let op = Op::parse(op).ok_or_else(|| format!("`{c}`: one of ≈ < > ≤ ≥ expected"))?;
            Ok(if arg == "second" {
                Condition::Second(op)
            } else if let Some(id) = arg.strip_prefix('@') {
                Condition::Row(op, id.to_string())
            } else {
                Condition::Bound(
                    op,
                    arg.parse()
                        .map_err(|_| format!("`{c}`: a number, `@id` or `second` expected"))?,
                )
            })
        })
        .collect::<Result<_, String>>()?;
    Ok(Paper {
        conditions,
        derived,
    })
}

pub const AGREES: &str = "agrees";
pub const DIFFERS: &str = "differs";
pub const NO_NUMBER: &str = "no number in the paper";
pub const WITHIN_NOISE: &str = "within noise";

/// A row's measured value: its `ours` cell's first number and, where the
/// cell gives a spread over runs (`M ± SD (N runs …)`), its standard error,
/// or, where it gives a 95 % interval (`M [low, high]`), the interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    pub value: f64,
    pub se: Option<f64>,
    pub interval: Option<(f64, f64)>,
}

/// The measured value of an `ours` cell (`None` where it has no number).
pub fn measured(cell: &str) -> Option<Measured> {
    let n = numbers(cell);
    let value = *n.first()?;
    let se = cell.contains(" ± ").then(|| {
        let runs = cell.split_once(" (")?.1;
        let (count, rest) = runs.split_once(' ')?;
        rest.starts_with("run")
            .then(|| count.parse::<f64>().ok())
            .flatten()
            .map(|k| n.get(1).copied().unwrap_or(f64::NAN) / k.sqrt())
    });
    let interval = match (cell.contains(" ["), n.get(1), n.get(2)) {
        (true, Some(&low), Some(&high)) => Some((low, high)),
        _ => None,
    };
    Some(Measured {
        value,
        se: se.flatten().filter(|s| s.is_finite()),
        interval,
    })
}

/// The trend `ours OP other` against the rows' combined standard error.
fn trend(op: Op, ours: Measured, other: Measured) -> &'static str {
    let se = match (ours.se, other.se) {
        (Some(a), Some(b)) if a.hypot(b) > 0.0 => a.hypot(b),
        _ => {
            return if op.holds(ours.value, other.value) {
                AGREES
            } else {
                DIFFERS
            };
        }
    };
    let d = ours.value - other.value;
    let wanted = match op {
        Op::Less | Op::AtMost => -d,
        Op::Greater | Op::AtLeast => d,
    };
    if wanted > 2.0 * se {
        AGREES
    } else if wanted < -2.0 * se {
        DIFFERS
    } else {
        WITHIN_NOISE
    }
}

/// The verdict of a row whose `ours` cell is `cell`; `others` is every
/// row's measured value by id. A condition that differs decides; else one
/// within noise does.
pub fn verdict(
    paper: &Paper,
    tolerance: Option<f64>,
    cell: &str,
    others: &HashMap<String, Measured>,
) -> Result<&'static str, String> {
    if paper.conditions.is_empty() {
        return Ok(NO_NUMBER);
    }
    let values = numbers(cell);
    let measured = measured(cell).ok_or("`ours` has no number")?;
    let ours = measured.value;
    let mut outcome = AGREES;
    for c in &paper.conditions {
        let judged = match c {
            Condition::Value(x) => {
                let t = tolerance.ok_or("a value `≈ X` needs a tolerance `± T (why)`")?;
                if (ours - x).abs() <= t {
                    AGREES
                } else {
                    DIFFERS
                }
            }
            Condition::Bound(op, x) => {
                if op.holds(ours, *x) {
                    AGREES
                } else {
                    DIFFERS
                }
            }
            Condition::Row(op, id) => trend(
                *op,
                measured,
                *others.get(id).ok_or(format!("no row `{id}`"))?,
            ),
            Condition::Second(op) => {
                let second = *values.get(1).ok_or("`ours` has no second number")?;
                if op.holds(ours, second) {
                    AGREES
                } else {
                    DIFFERS
                }
            }
        };
        outcome = match (outcome, judged) {
            (_, DIFFERS) | (DIFFERS, _) => DIFFERS,
            (_, WITHIN_NOISE) | (WITHIN_NOISE, _) => WITHIN_NOISE,
            _ => AGREES,
        };
    }
    Ok(outcome)
}

/// Whether a value the paper states, `x`, is in the row's quote as the paper
/// writes it (`500` in "t ≈ 500", 0.25 as "25 %").
pub fn quoted(x: f64, quote: &str) -> bool {
    tokens(quote).iter().any(|t| {
        let q = if t.after.trim_start().starts_with('%') {
            t.value / 100.0
        } else {
            t.value
        };
        (q - x).abs() <= 1e-9 * x.abs().max(1.0)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn others() -> HashMap<String, Measured> {
        HashMap::from([
            ("base".to_string(), measured("569").unwrap()),
            (
                "spread".to_string(),
                measured("5.50 ± 1.00 (4 runs)").unwrap(),
            ),
        ])
    }

    fn judge(paper: &str, tolerance: &str, ours: &str) -> &'static str {
        verdict(
            &parse_paper(paper).unwrap(),
            crate::tolerance::parse(tolerance)
                .unwrap()
                .map(|t| t.half_width),
            ours,
            &others(),
        )
        .unwrap()
    }

    #[test]
    fn a_trend_is_judged_against_the_rows_combined_standard_error() {
        // SE = √(1²/4 + 1²/4) ≈ 0.71: a trend holds beyond 1.41; widened
        // past the difference, the same trend is noise; one run, or no
        // spread, is compared plainly.
        for (paper, ours, expected) in [
            ("> @spread", "5.75 ± 1.00 (4 runs)", WITHIN_NOISE),
            ("> @spread", "7.00 ± 1.00 (4 runs)", AGREES),
            ("> @spread", "4.00 ± 1.00 (4 runs)", DIFFERS),
            ("< @spread", "5.25 ± 1.00 (4 runs)", WITHIN_NOISE),
            ("> @spread", "7.00 ± 4.00 (4 runs)", WITHIN_NOISE),
            ("> @spread", "5.75 (1 run)", AGREES),
            ("> @base", "570 ± 0.00 (4 runs)", AGREES),
        ] {
            assert_eq!(judge(paper, "—", ours), expected, "{paper} against {ours}");
        }
        assert_eq!(
            measured("2.0 ± 0.5 (4 runs, 24 × 24)").unwrap().se,
            Some(0.25)
        );
    }

    #[test]
    fn a_value_agrees_within_its_tolerance_only() {
        let t = "± 50 (rounding to 100: a round number)";
        assert_eq!(judge("≈ 500", t, "549 ± 15 (10 runs)"), AGREES);
        assert_eq!(judge("≈ 500", t, "551 ± 15 (10 runs)"), DIFFERS);
        assert_eq!(judge("≈ 500", t, "449"), DIFFERS);
        assert!(verdict(&parse_paper("≈ 500").unwrap(), None, "500", &others()).is_err());
    }

    #[test]
    fn bounds_relations_and_second_numbers() {
        assert_eq!(judge("< 500", "—", "499"), AGREES);
        assert_eq!(judge("< 500", "—", "500"), DIFFERS);
        assert_eq!(judge("≤ 500", "—", "500"), AGREES);
        assert_eq!(judge("< @base", "—", "528 ± 13"), AGREES);
        assert_eq!(judge("> @base", "—", "528 ± 13"), DIFFERS);
        assert_eq!(judge("> second", "—", "0.50 / 0.16 (1 run)"), AGREES);
        assert_eq!(judge("< second", "—", "0.50 / 0.16 (1 run)"), DIFFERS);
    }

    #[test]
    fn every_condition_must_hold_and_a_dash_has_no_number() {
        let t = "± 50 (rounding to 100: a round number)";
        assert_eq!(judge("≈ 500 and < @base", t, "528"), AGREES);
        assert_eq!(judge("≈ 500 and < @base", t, "570"), DIFFERS);
        assert_eq!(judge("—", "—", "3"), NO_NUMBER);
    }

    #[test]
    fn derived_values_are_marked_and_bad_cells_refused() {
        let p = parse_paper("≈ 0.129 (derived: Eq. 9 at α+β = 1)").unwrap();
        assert!(p.derived);
        assert_eq!(p.conditions, vec![Condition::Value(0.129)]);
        assert!(parse_paper("about 500").is_err());
        assert!(parse_paper("≈ five hundred").is_err());
        assert!(parse_paper("≈").is_err());
    }

    #[test]
    fn quoted_values_are_found_as_written_or_as_percent() {
        assert!(quoted(500.0, "Fig. 2b: \"buckling appears at t ≈ 500\""));
        assert!(quoted(0.25, "\"≈ 25 % at β−α = 0.8\""));
        assert!(quoted(0.10, "\"≈ 10 % of the equilibrium height\""));
        assert!(!quoted(0.129, "§2, Eq. 9: \"0.123 (α+β)^0.42\""));
    }
}
