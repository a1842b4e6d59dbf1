//! Slurm job arrays: each array task runs one shard of the plan into the shared
//! results folder, and a job that depends on the array merges the shards'
//! work (`sweep merge DIR`).
//!
//! The scripts run the plan copy stored in the results folder (an edit of
//! the original plan after submission changes nothing), and pass the shard
//! explicitly as `TASK_ID/N` with N the array's task count when written, so
//! that a task resubmitted alone (`sbatch --array=K …`) runs the shard it had
//! in the original array. Logs are named by job and task (`%A_%a`), so a
//! resubmission keeps the first try's log.

use std::path::{Path, PathBuf};

use anyhow::Context;
use epimorph_classify::store::Folder;

/// What `sweep slurm` writes into the scripts.
pub struct ArraySpec<'a> {
    /// Array tasks (shards).
    pub tasks: u64,
    pub cpus_per_task: u64,
    pub partition: Option<&'a str>,
    /// Wall-time limit per task, as Slurm takes it.
    pub time: Option<&'a str>,
    /// Memory per task, as Slurm takes it (e.g. 4G).
    pub mem: Option<&'a str>,
    pub account: Option<&'a str>,
    /// Further `#SBATCH` options, each as given (e.g. `--qos=long`).
    pub extra: &'a [String],
}

/// The written scripts and the command line that submits them.
pub struct Scripts {
    pub array: PathBuf,
    pub merge: PathBuf,
    pub submit: String,
}

fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// A log path as an `#SBATCH --output=` value: in double quotes (sbatch
/// reads a quoted value whole, spaces and `#` included), with each `%`
/// doubled so that Slurm writes it as it is, not as a pattern. A path
/// holding a double quote, a backslash (which turns Slurm's patterns off) or
/// a line break cannot be said so, and is refused.
fn sbatch_path(p: &Path, pattern: &str) -> anyhow::Result<String> {
    let text = p.display().to_string();
    anyhow::ensure!(
        !text.contains(['"', '\\', '\n', '\r']),
        "{text}: a results folder whose path holds a double quote, a backslash or a line break cannot be named in an #SBATCH line; use another --out"
    );
    Ok(format!("\"{}/{pattern}\"", text.replace('%', "%%")))
}

/// Whether the scripts can name the results folder `folder`'s logs (before
/// anything is written for them): bad input where they cannot.
pub fn check_folder(folder: &Folder) -> anyhow::Result<()> {
    let root = std::path::absolute(folder.root())
        .with_context(|| format!("{}", folder.root().display()))?;
    sbatch_path(&Folder::new(root).slurm(), "x.log").map(drop)
}

/// Slurm's default `MaxArraySize`: array indices up to one less.
const DEFAULT_MAX_ARRAY_SIZE: u64 = 1001;

/// Checks an `#SBATCH` option: one line, an option (`-x…` or `--name…`).
fn sbatch_line(option: &str) -> anyhow::Result<String> {
    let option = option.trim();
    anyhow::ensure!(
        option.starts_with('-') && !option.contains('\n') && !option.contains('\r'),
        "--sbatch {option:?}: expected one sbatch option, e.g. --qos=long"
    );
    Ok(format!("#SBATCH {option}\n"))
}

impl ArraySpec<'_> {
    /// The scripts' common head, checking every option (bad input).
    pub fn head(&self) -> anyhow::Result<String> {
        anyhow::ensure!(self.tasks > 0, "--tasks must be at least 1");
        anyhow::ensure!(self.cpus_per_task > 0, "--cpus-per-task must be at least 1");
        let mut head = String::from("#!/bin/bash\n");
        let options = [
            ("partition", self.partition),
            ("time", self.time),
            ("mem", self.mem),
            ("account", self.account),
        ];
        for (name, value) in options {
            if let Some(v) = value {
                anyhow::ensure!(
                    !v.trim().is_empty() && !v.contains(char::is_whitespace),
                    "--{name} {v:?}: expected one word"
                );
                head.push_str(&sbatch_line(&format!("--{name}={v}"))?);
            }
        }
        for option in self.extra {
            head.push_str(&sbatch_line(option)?);
        }
        Ok(head)
    }
}

/// Writes `DIR/slurm/array.sbatch` and `DIR/slurm/merge.sbatch` for the plan
/// copy of the results folder `folder` (which the caller has written).
pub fn write_scripts(folder: &Folder, spec: &ArraySpec) -> anyhow::Result<Scripts> {
    let head = spec.head()?;
    let exe = std::env::current_exe().context("locating the sweep binary")?;
    let root = std::path::absolute(folder.root())
        .with_context(|| format!("{}", folder.root().display()))?;
    let folder = Folder::new(root);
    let dir = folder.slurm();
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let array = format!(
        "{head}#SBATCH --job-name=epimorph-sweep\n#SBATCH --array=0-{last}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --output={log}\nset -euo pipefail\nexec {exe} {plan} --out {out} --threads {cpus} --shard \"$SLURM_ARRAY_TASK_ID/{tasks}\"\n",
        last = spec.tasks - 1,
        tasks = spec.tasks,
        cpus = spec.cpus_per_task,
        log = sbatch_path(&dir, "task-%A_%a.log")?,
        exe = quote(&exe),
        plan = quote(&folder.plan()),
        out = quote(folder.root()),
    );
    let merge = format!(
        "{head}#SBATCH --job-name=epimorph-merge\n#SBATCH --output={log}\nset -euo pipefail\nexec {exe} merge {out}\n",
        log = sbatch_path(&dir, "merge-%j.log")?,
        exe = quote(&exe),
        out = quote(folder.root()),
    );
    let (array_path, merge_path) = (dir.join("array.sbatch"), dir.join("merge.sbatch"));
    epimorph_classify::store::write_text(&array_path, &array)?;
    epimorph_classify::store::write_text(&merge_path, &merge)?;
    let submit = format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
        quote(&array_path),
        quote(&merge_path)
    );
    if spec.tasks > DEFAULT_MAX_ARRAY_SIZE {
        epimorph_classify::errln!(
            "warning: --tasks {}: array indices up to {}, past Slurm's default MaxArraySize ({DEFAULT_MAX_ARRAY_SIZE}, indices up to {}); a cluster that keeps the default refuses the array (`scontrol show config | grep MaxArraySize` says the cluster's): ask for fewer tasks, each runs several runs",
            spec.tasks,
            spec.tasks - 1,
            DEFAULT_MAX_ARRAY_SIZE - 1
        );
    }
    Ok(Scripts {
        array: array_path,
        merge: merge_path,
        submit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_path_is_quoted_with_its_percent_signs_doubled_or_refused() {
        let line = sbatch_path(Path::new("/r/with space #1 100%/slurm"), "task-%A_%a.log");
        assert_eq!(
            line.unwrap(),
            "\"/r/with space #1 100%%/slurm/task-%A_%a.log\""
        );
        for bad in ["/r/a\"b", "/r/a\\b", "/r/a\nb"] {
            let e = sbatch_path(Path::new(bad), "x.log")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("cannot be named in an #SBATCH line"),
                "{bad}: {e}"
            );
        }
    }
}
