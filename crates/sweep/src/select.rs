//! Which of a plan's runs one invocation runs: the `--only` conditions and
//! the shard (`--shard I/N`, else Slurm's array task), each run once.

use std::collections::HashSet;

use epimorph_classify::store::Shard;

use crate::expand::{Only, Run, fnv1a, runs};
use crate::plan::Plan;

/// The shard to run: `--shard I/N` as given, else the Slurm array task's
/// (`SLURM_ARRAY_TASK_ID` of `SLURM_ARRAY_TASK_COUNT`), else none. `Err`
/// says what is wrong with the argument.
pub fn shard_of(arg: Option<&str>) -> Result<Option<Shard>, String> {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    let number = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|e| format!("--shard {arg:?}: {e}"))
    };
    let parsed = match arg {
        Some(s) => {
            let (i, n) = s
                .split_once('/')
                .ok_or("--shard takes I/N, e.g. 0/4".to_string())?;
            Some((number(i)?, number(n)?))
        }
        None => match (env("SLURM_ARRAY_TASK_ID"), env("SLURM_ARRAY_TASK_COUNT")) {
            (Some(i), Some(n)) => Some((i, n)),
            _ => None,
        },
    };
    match parsed {
        Some((i, n)) if !(n > 0 && i < n) => Err(format!("shard {i}/{n}: need 0 ≤ I < N")),
        _ => Ok(parsed),
    }
}

/// Whether `run` falls in `shard` (every run does without one).
pub fn in_shard(run: &Run, shard: Option<Shard>) -> bool {
    shard.is_none_or(|(i, n)| fnv1a(run.id.as_bytes()) % n == i)
}

/// Whether `run` meets every `--only` condition.
pub fn meets(run: &Run, only: &[Only]) -> bool {
    only.iter().all(|o| o.matches(run))
}

/// The runs an invocation runs, and how many of the plan's met `--only`
/// (across every shard).
pub struct Selection {
    pub runs: Vec<Run>,
    pub chosen: usize,
}

/// The runs of `plan` that meet `only` and fall in `shard`, in the plan's
/// order; equal runs (the same id) are one. `Err` is a run the plan cannot
/// make.
pub fn select(plan: &Plan, only: &[Only], shard: Option<Shard>) -> Result<Selection, String> {
    let mut chosen = 0;
    let mut seen = HashSet::new();
    let mut selected = Vec::new();
    for run in runs(plan) {
        let run = run?;
        if meets(&run, only) {
            chosen += 1;
            if in_shard(&run, shard) && seen.insert(run.id.clone()) {
                selected.push(run);
            }
        }
    }
    Ok(Selection {
        runs: selected,
        chosen,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shard_argument_reads_or_says_what_is_wrong() {
        assert_eq!(shard_of(Some("1/4")), Ok(Some((1, 4))));
        assert_eq!(shard_of(Some(" 0 / 2 ")), Ok(Some((0, 2))));
        assert!(shard_of(Some("4/4")).unwrap_err().contains("0 ≤ I < N"));
        assert!(shard_of(Some("1")).unwrap_err().contains("I/N"));
        assert!(shard_of(Some("a/2")).unwrap_err().contains("--shard"));
    }
}
