//! `sweep PLAN --dry-run`: the runs an invocation would run, their cost, and
//! where each stands in the results folder, written one at a time.

use std::io::Write;

use epimorph_classify::store::Folder;

use crate::executor::{Standing, SweepError, expected_s, standing_of};
use crate::expand::{Run, runs};
use crate::plan::Plan;
use crate::schedule::{Pace, lower_bound_s};

/// Writes the dry-run table to `out`: the runs `chosen` of the plan with
/// their a-priori cost and, where `folder` holds results of the plan, where
/// each stands (done, failed, at its checkpoint's time, pending), the cost
/// still to come, and what that comes to at the pace of the plan's done runs
/// there. The runs are made, looked up and written one at a time, so that a
/// plan of 10⁶ runs lists in seconds in the memory of its grid points. A
/// reader that closes the pipe early (`sweep PLAN --dry-run | head`) ends it
/// quietly. Returns the number of runs listed.
pub fn write_dry_run(
    plan: &Plan,
    chosen: impl Fn(&Run) -> bool,
    folder: &Folder,
    out: impl Write,
) -> Result<usize, SweepError> {
    let existing = folder.run_ids();
    let records = folder.records()?;
    // A record that does not read ends the listing with its own error.
    let mut unread = None;
    let present: Vec<Run> = runs(plan)
        .filter_map(Result::ok)
        .filter(|r| existing.contains(&r.id))
        .collect();
    let pace = Pace::of_folder(folder, &present);
    drop(present);
    let mut out = std::io::BufWriter::new(out);
    let listed = (|| -> std::io::Result<usize> {
        writeln!(out, "plan {}", plan.name)?;
        if plan.points().iter().any(|p| p.dt_max.is_some()) {
            writeln!(
                out,
                "(step control: steps and cost are lower bounds, every step dt_max long)"
            )?;
        }
        writeln!(
            out,
            "run_id\treplica\tseed\talpha_plus_beta\tbeta_minus_alpha\tsigma\tstrain\tT\tt_end\tsteps\test_cpu_s\texpected_left_s\tstatus"
        )?;
        let (mut n, mut total, mut remaining, mut paced_s) = (0, 0.0, 0.0, 0.0);
        for run in runs(plan) {
            let r = run.map_err(std::io::Error::other)?;
            if !chosen(&r) {
                continue;
            }
            let standing = standing_of(&records, &r, &existing).map_err(|e| {
                let text = e.to_string();
                unread = Some(e);
                std::io::Error::other(text)
            })?;
            let expected = expected_s(std::slice::from_ref(&r), &[standing], &pace)[0];
            let cost = lower_bound_s(&r, r.params.t_start);
            let (status, left) = match standing {
                Standing::Done => ("done".to_string(), 0.0),
                Standing::Failed => ("failed".to_string(), 0.0),
                Standing::At(t) => (format!("at t = {t}"), lower_bound_s(&r, t)),
                Standing::Pending => ("pending".to_string(), cost),
            };
            n += 1;
            total += cost;
            remaining += left;
            paced_s += expected;
            writeln!(
                out,
                "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.0}\t{expected:.0}\t{status}",
                r.id,
                r.replica,
                r.seed,
                r.alpha_plus_beta,
                r.beta_minus_alpha,
                r.params.sigma,
                r.strain_mode,
                r.duration.map(|d| d.to_string()).unwrap_or_default(),
                r.t_end,
                r.steps(),
                cost
            )?;
        }
        writeln!(
            out,
            "{n} runs: estimated total {:.0} CPU s ({:.1} CPU h); still to run in {}: {:.0} CPU s ({:.1} CPU h)",
            total,
            total / 3600.0,
            folder.root().display(),
            remaining,
            remaining / 3600.0
        )?;
        if pace.runs() > 0 {
            writeln!(
                out,
                "at the pace of its {} done runs there: {paced_s:.0} s ({:.1} h) on one worker",
                pace.runs(),
                paced_s / 3600.0
            )?;
        }
        out.flush()?;
        Ok(n)
    })();
    if let Some(e) = unread {
        return Err(e.into());
    }
    match listed {
        Ok(n) => Ok(n),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(0),
        Err(source) => Err(SweepError::Io {
            path: "standard output".into(),
            source,
        }),
    }
}
