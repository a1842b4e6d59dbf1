//! Slurm job arrays: each array task runs one shard of the plan into the shared
//! results folder (`sweep PLAN --out DIR`, the shard taken from
//! `SLURM_ARRAY_TASK_ID`/`SLURM_ARRAY_TASK_COUNT`), and a job that depends on the
//! array merges the summary (`sweep merge DIR`).

use std::path::{Path, PathBuf};

use anyhow::Context;

/// The written scripts and the command line that submits them.
pub struct Scripts {
    pub array: PathBuf,
    pub merge: PathBuf,
    pub submit: String,
}

fn quote(p: &Path) -> String {
    format!("'{}'", p.display().to_string().replace('\'', "'\\''"))
}

/// Writes `DIR/slurm/array.sbatch` and `DIR/slurm/merge.sbatch`.
pub fn write_scripts(
    plan: &Path,
    out: &Path,
    tasks: u64,
    cpus_per_task: u64,
    partition: Option<&str>,
    time: Option<&str>,
) -> anyhow::Result<Scripts> {
    let abs = |p: &Path| -> anyhow::Result<PathBuf> {
        Ok(if p.is_absolute() {
            p.to_path_buf()
        } else {
            std::env::current_dir()?.join(p)
        })
    };
    let exe = std::env::current_exe().context("locating the sweep binary")?;
    let (plan, out) = (abs(plan)?, abs(out)?);
    let dir = out.join("slurm");
    std::fs::create_dir_all(&dir).with_context(|| format!("{}", dir.display()))?;
    let mut head = String::from("#!/bin/bash\n");
    if let Some(p) = partition {
        head.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = time {
        head.push_str(&format!("#SBATCH --time={t}\n"));
    }
    let array = format!(
        "{head}#SBATCH --job-name=epimorph-sweep\n#SBATCH --array=0-{last}\n#SBATCH --cpus-per-task={cpus_per_task}\n#SBATCH --output={log}/task-%a.log\nset -euo pipefail\nexport SLURM_ARRAY_TASK_COUNT=${{SLURM_ARRAY_TASK_COUNT:-{tasks}}}\nexec {exe} {plan} --out {out} --threads {cpus_per_task}\n",
        last = tasks - 1,
        log = dir.display(),
        exe = quote(&exe),
        plan = quote(&plan),
        out = quote(&out),
    );
    let merge = format!(
        "{head}#SBATCH --job-name=epimorph-merge\n#SBATCH --output={log}/merge.log\nset -euo pipefail\nexec {exe} merge {out}\n",
        log = dir.display(),
        exe = quote(&exe),
        out = quote(&out),
    );
    let (array_path, merge_path) = (dir.join("array.sbatch"), dir.join("merge.sbatch"));
    std::fs::write(&array_path, array).with_context(|| format!("{}", array_path.display()))?;
    std::fs::write(&merge_path, merge).with_context(|| format!("{}", merge_path.display()))?;
    let submit = format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
        quote(&array_path),
        quote(&merge_path)
    );
    Ok(Scripts {
        array: array_path,
        merge: merge_path,
        submit,
    })
}
