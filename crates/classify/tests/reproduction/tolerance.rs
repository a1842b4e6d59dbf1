//! The tolerance of a row whose paper cell is a value (`≈ X`): one rule per
//! kind of uncertainty, and the half-width written the sum of the parts the
//! row names, at the precision written (`± T (part + part …)`):
//! - `rounding to U: why`: the paper's value as it is rounded, to U (a
//!   number read to the nearest hundred, 100): half of U; required for every
//!   value the paper prints, since each is rounded (a value derived from its
//!   words, "no preferred orientation" as 0, has none);
//! - `our interval`: two standard errors of ours where it is a spread over
//!   runs (`M ± SD (N runs)`: 2 SD/√N), or, where it is a 95 % interval
//!   (`M [low, high]`), the interval's side toward the paper's value; one
//!   run, or a mean curve, has none; required where ours has a spread;
//! - `finite-size shift @a → @b`: the shift between the same measurement on
//!   two patch sizes (rows a and b, each `M [low, high]`) with its own
//!   interval: |M_b − M_a| plus the two half-widths in quadrature, for a
//!   measurement whose patch is smaller than the paper's;
//! - `chance of N features over R runs`: two standard deviations of the mean
//!   order S_x that N randomly oriented features give over R runs, 2/√(2NR)
//!   (each feature's cos 2θ has variance ½); a mean order's own spread is
//!   this band's, so it stands for `our interval`.

use std::collections::HashMap;

use crate::claims::{Measured, numbers};

#[derive(Clone, Debug, PartialEq)]
pub enum Part {
    Rounding(f64),
    Ours,
    FiniteSize(String, String),
    Chance(f64, f64),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Tolerance {
    pub half_width: f64,
    written: String,
    pub parts: Vec<Part>,
}

/// The tolerance of a `± T (part + part …)` cell; `—` is none.
pub fn parse(cell: &str) -> Result<Option<Tolerance>, String> {
    if cell == "—" {
        return Ok(None);
    }
    let rest = cell
        .strip_prefix("± ")
        .ok_or_else(|| format!("`{cell}`: `± T (parts)` or `—` expected"))?;
    let (written, parts) = rest
        .split_once(" (")
        .and_then(|(t, p)| Some((t, p.strip_suffix(')')?)))
        .ok_or_else(|| format!("`{cell}`: the tolerance's parts, in parentheses, expected"))?;
    let half_width = written
        .parse()
        .map_err(|_| format!("`{cell}`: a number after ± expected"))?;
    let parts = parts
        .split(" + ")
        .map(part)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("`{cell}`: {e}"))?;
    Ok(Some(Tolerance {
        half_width,
        written: written.to_string(),
        parts,
    }))
}

fn part(text: &str) -> Result<Part, String> {
    let (kind, why) = text.split_once(": ").unwrap_or((text, ""));
    if let Some(u) = kind.strip_prefix("rounding to ") {
        if why.len() < 10 {
            return Err(format!("`{text}`: why the paper's value is read to {u}"));
        }
        return u
            .parse()
            .map(Part::Rounding)
            .map_err(|_| format!("`{text}`: a number after `rounding to`"));
    }
    if kind == "our interval" {
        return Ok(Part::Ours);
    }
    if let Some(rows) = kind.strip_prefix("finite-size shift ") {
        let ids = rows
            .split_once(" → ")
            .and_then(|(a, b)| Some((a.strip_prefix('@')?, b.strip_prefix('@')?)));
        return ids
            .map(|(a, b)| Part::FiniteSize(a.to_string(), b.to_string()))
            .ok_or_else(|| format!("`{text}`: `finite-size shift @a → @b` expected"));
    }
    if kind.starts_with("chance of ") {
        return match numbers(kind)[..] {
            [n, r] if kind.contains(" features over ") => Ok(Part::Chance(n, r)),
            _ => Err(format!(
                "`{text}`: `chance of N features over R runs` expected"
            )),
        };
    }
    Err(format!(
        "`{text}`: a part is `rounding to U: why`, `our interval`, `finite-size shift @a → @b` or `chance of N features over R runs`"
    ))
}

impl Tolerance {
    /// The half-width the parts give for the paper's value `paper` and ours.
    pub fn sum(
        &self,
        paper: f64,
        ours: &Measured,
        others: &HashMap<String, Measured>,
    ) -> Result<f64, String> {
        let mut sum = 0.0;
        for p in &self.parts {
            sum += match p {
                Part::Rounding(u) => u / 2.0,
                Part::Ours => match (ours.se, ours.interval) {
                    (Some(se), _) => 2.0 * se,
                    (None, Some((_, high))) if paper >= ours.value => high - ours.value,
                    (None, Some((low, _))) => ours.value - low,
                    (None, None) => 0.0,
                },
                Part::FiniteSize(a, b) => {
                    let row = |id: &String| {
                        let m = others.get(id).ok_or(format!("no row `{id}`"))?;
                        let (low, high) =
                            m.interval.ok_or(format!("row `{id}` gives no interval"))?;
                        Ok::<_, String>((m.value, (high - low) / 2.0))
                    };
                    let ((va, ha), (vb, hb)) = (row(a)?, row(b)?);
                    (vb - va).abs() + ha.hypot(hb)
                }
                Part::Chance(n, r) => 2.0 / (2.0 * n * r).sqrt(),
            };
        }
        Ok(sum)
    }

    /// That the half-width written is what its parts give, rounded to the
    /// digits written, and that it names the parts its row needs: the
    /// paper's rounding where the value is the paper's (not `derived` from
    /// its words), our interval (or the chance band) where ours has a spread.
    pub fn check(
        &self,
        (paper, derived): (f64, bool),
        ours: &Measured,
        others: &HashMap<String, Measured>,
    ) -> Result<(), String> {
        if !derived && !self.parts.iter().any(|p| matches!(p, Part::Rounding(_))) {
            return Err("the tolerance must name the paper's rounding".into());
        }
        let spread = ours.se.is_some() || ours.interval.is_some();
        let covered = self
            .parts
            .iter()
            .any(|p| matches!(p, Part::Ours | Part::Chance(..)));
        if spread && !covered {
            return Err("ours has a spread: the tolerance must name our interval".into());
        }
        let sum = self.sum(paper, ours, others)?;
        let decimals = self.written.split_once('.').map_or(0, |(_, d)| d.len());
        let expected = format!("{:.decimals$}", sum * (1.0 + 1e-12));
        if expected != self.written {
            return Err(format!(
                "± {} is written where its parts give {sum:.6} (± {expected})",
                self.written
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::claims::measured;

    fn others() -> HashMap<String, Measured> {
        HashMap::from([
            ("small".into(), measured("0.165 [0.157, 0.170]").unwrap()),
            ("large".into(), measured("0.158 [0.145, 0.163]").unwrap()),
        ])
    }

    fn check(cell: &str, paper: f64, ours: &str) -> Result<(), String> {
        parse(cell)?
            .unwrap()
            .check((paper, false), &measured(ours).unwrap(), &others())
    }

    #[test]
    fn each_part_follows_its_rule_and_the_sum_is_written() {
        let round = "rounding to 100: to the hundred";
        // 50 + 2 · 15/√10 = 59.49.
        assert!(
            check(
                &format!("± 59 ({round} + our interval)"),
                500.0,
                "569 ± 15 (10 runs)"
            )
            .is_ok()
        );
        assert!(
            check(
                &format!("± 60 ({round} + our interval)"),
                500.0,
                "569 ± 15 (10 runs)"
            )
            .is_err()
        );
        assert!(
            check(
                &format!("± 50 ({round} + our interval)"),
                500.0,
                "574 (1 run)"
            )
            .is_ok()
        );
        // The interval's side toward the paper: 0.429 − 0.385, or 0.385 − 0.368.
        let cell = "± 0.049 (rounding to 0.01: two digits + our interval)";
        assert!(check(cell, 0.42, "0.385 [0.368, 0.429]").is_ok());
        let cell = "± 0.022 (rounding to 0.01: two digits + our interval)";
        assert!(check(cell, 0.30, "0.385 [0.368, 0.429]").is_ok());
        // |0.158 − 0.165| + √(0.0065² + 0.009²) = 0.0181, and 0.0005 rounding.
        let cell = "± 0.019 (rounding to 0.001: three digits + finite-size shift @small → @large)";
        assert!(check(cell, 0.165, "0.165").is_ok());
        let chance = parse("± 0.50 (chance of 2 features over 4 runs)")
            .unwrap()
            .unwrap();
        let ours = measured("0.1 (SE 0.4, 4 runs)").unwrap();
        assert!(chance.check((0.0, true), &ours, &others()).is_ok());
        assert!(
            chance.check((0.0, false), &ours, &others()).is_err(),
            "a printed value is rounded"
        );
    }

    #[test]
    fn a_tolerance_must_name_the_rounding_and_our_spread() {
        assert!(check("± 9 (our interval)", 500.0, "569 ± 15 (10 runs)").is_err());
        assert!(
            check(
                "± 50 (rounding to 100: to the hundred)",
                500.0,
                "569 ± 15 (10 runs)"
            )
            .is_err()
        );
        assert!(check("± 50 (rounding to 100: to the hundred)", 500.0, "569").is_ok());
    }

    #[test]
    fn bad_cells_are_refused() {
        assert_eq!(parse("—").unwrap(), None);
        for bad in [
            "± 50",
            "50 (rounding to 100: to the hundred)",
            "± 50 (a round number)",
            "± 50 (rounding to 100)",
            "± 50 (rounding to a hundred: to the hundred)",
            "± 0.1 (finite-size shift small → large)",
            "± 0.1 (chance of some features)",
        ] {
            assert!(parse(bad).is_err(), "{bad}");
        }
    }
}
