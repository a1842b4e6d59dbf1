//! The grammar of REPRODUCTION.md's tables, and the verdict that follows
//! from a row's numbers.
//!
//! A `paper` cell is `—` (the paper gives no number or label here), or one or
//! more conditions joined by ` and `, optionally followed by
//! ` (derived: …)` where the value is ours, not the paper's (Eq. 9
//! evaluated, a point read off a figure). A condition is
//! - `≈ X`: the paper's value; agrees when |ours − X| ≤ the row's tolerance
//!   (`± T (why)`, required);
//! - `< X`, `> X`, `≤ X`, `≥ X`: a bound on ours;
//! - `< @id` …: ours against row `id`'s value (the first number of its
//!   `ours` cell), for the paper's trends ("slightly shorter at larger β−α");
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

/// The half-width of a `± T (why)` cell; `—` is none. A tolerance without its
/// reason is an error.
pub fn parse_tolerance(cell: &str) -> Result<Option<f64>, String> {
    if cell == "—" {
        return Ok(None);
    }
    let rest = cell
        .strip_prefix("± ")
        .ok_or_else(|| format!("`{cell}`: `± T (why)` or `—` expected"))?;
    let (t, why) = rest
        .split_once(" (")
        .ok_or_else(|| format!("`{cell}`: the tolerance's reason, in parentheses, expected"))?;
    if !why.ends_with(')') || why.len() < 10 {
        return Err(format!("`{cell}`: the tolerance's reason is missing"));
    }
    t.parse()
        .map(Some)
        .map_err(|_| format!("`{cell}`: a number after ± expected"))
}

pub const AGREES: &str = "agrees";
pub const DIFFERS: &str = "differs";
pub const NO_NUMBER: &str = "no number in the paper";

/// The verdict of a row: `values` are its `ours` numbers, `others` every
/// row's first number by id.
pub fn verdict(
    paper: &Paper,
    tolerance: Option<f64>,
    values: &[f64],
    others: &HashMap<String, f64>,
) -> Result<&'static str, String> {
    if paper.conditions.is_empty() {
        return Ok(NO_NUMBER);
    }
    let ours = *values.first().ok_or("`ours` has no number")?;
    let mut agrees = true;
    for c in &paper.conditions {
        agrees &= match c {
            Condition::Value(x) => {
                let t = tolerance.ok_or("a value `≈ X` needs a tolerance `± T (why)`")?;
                (ours - x).abs() <= t
            }
            Condition::Bound(op, x) => op.holds(ours, *x),
            Condition::Row(op, id) => {
                op.holds(ours, *others.get(id).ok_or(format!("no row `{id}`"))?)
            }
            Condition::Second(op) => {
                op.holds(ours, *values.get(1).ok_or("`ours` has no second number")?)
            }
        };
    }
    Ok(if agrees { AGREES } else { DIFFERS })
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

    fn others() -> HashMap<String, f64> {
        HashMap::from([("base".to_string(), 569.0)])
    }

    fn judge(paper: &str, tolerance: &str, ours: &str) -> &'static str {
        verdict(
            &parse_paper(paper).unwrap(),
            parse_tolerance(tolerance).unwrap(),
            &numbers(ours),
            &others(),
        )
        .unwrap()
    }

    #[test]
    fn a_value_agrees_within_its_tolerance_only() {
        let t = "± 50 (a round number)";
        assert_eq!(judge("≈ 500", t, "549 ± 15 (10 runs)"), AGREES);
        assert_eq!(judge("≈ 500", t, "551 ± 15 (10 runs)"), DIFFERS);
        assert_eq!(judge("≈ 500", t, "449"), DIFFERS);
        assert!(verdict(&parse_paper("≈ 500").unwrap(), None, &[500.0], &others()).is_err());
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
        let t = "± 50 (a round number)";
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
        assert!(parse_tolerance("± 50").is_err(), "no reason");
        assert!(parse_tolerance("50 (why)").is_err());
        assert_eq!(parse_tolerance("—").unwrap(), None);
    }

    #[test]
    fn quoted_values_are_found_as_written_or_as_percent() {
        assert!(quoted(500.0, "Fig. 2b: \"buckling appears at t ≈ 500\""));
        assert!(quoted(0.25, "\"≈ 25 % at β−α = 0.8\""));
        assert!(quoted(0.10, "\"≈ 10 % of the equilibrium height\""));
        assert!(!quoted(0.129, "§2, Eq. 9: \"0.123 (α+β)^0.42\""));
    }
}
