//! The folder's table made to say what its run folders hold: `summary.csv`
//! rewritten from the runs' records ([`super::Record`]), never the other way
//! round. A table that does not read is kept beside the new one
//! (`summary.csv.damaged`); a row that called a run finished whose folder no
//! longer holds its record turns pending and is named.

use std::collections::HashMap;
use std::path::PathBuf;

use super::summary::{self, RowStatus, RunColumns, SummaryRow};
use super::{Folder, Record, StoreError, io};

/// A run the old table called finished whose folder does not hold its
/// record: what the folder lacks (`status.json` where it has no status).
#[derive(Clone, Debug, PartialEq)]
pub struct Missing {
    pub run_id: String,
    pub lacks: Vec<&'static str>,
}

/// What [`Folder::replace_summary`] found of the table it replaced.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Replaced {
    /// Where the old table, which did not read, is kept.
    pub damaged: Option<PathBuf>,
    /// Why it did not read.
    pub damage: Option<String>,
    /// The runs the old table called finished that are not.
    pub missing: Vec<Missing>,
    /// The finished runs the old table did not call finished.
    pub lagged: Vec<String>,
    /// Where the old table is kept, where it called runs finished that are
    /// not.
    pub superseded: Option<PathBuf>,
}

impl Replaced {
    /// Warnings for the user, one a line; empty where the old table was
    /// true.
    pub fn warnings(&self, summary: &std::path::Path) -> Vec<String> {
        let mut lines = Vec::new();
        if let (Some(kept), Some(why)) = (&self.damaged, &self.damage) {
            lines.push(format!(
                "warning: {} did not read ({why}); rebuilt it from the run folders, the damaged copy kept as {}",
                summary.display(),
                kept.display()
            ));
        }
        if !self.missing.is_empty() {
            lines.push(format!(
                "warning: {} called {} runs finished whose folders do not hold their records; they are pending now: {}{}",
                summary.display(),
                self.missing.len(),
                name_runs(&self.missing),
                self.superseded
                    .as_ref()
                    .map(|k| format!(" (the old table kept as {})", k.display()))
                    .unwrap_or_default()
            ));
        }
        if !self.lagged.is_empty() {
            let named: Vec<&str> = self.lagged.iter().take(8).map(String::as_str).collect();
            lines.push(format!(
                "warning: {} did not say of {} finished runs what their folders hold ({}{}); rewritten from the run folders",
                summary.display(),
                self.lagged.len(),
                named.join(", "),
                if self.lagged.len() > named.len() { ", …" } else { "" }
            ));
        }
        lines
    }
}

/// A free name beside `path` for a copy of it: `NAME.WHY`, else
/// `NAME.WHY.2`, `NAME.WHY.3`, …, so that no kept copy replaces another.
fn beside(path: &std::path::Path, why: &str) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    (1..)
        .map(|k| match k {
            1 => path.with_file_name(format!("{name}.{why}")),
            k => path.with_file_name(format!("{name}.{why}.{k}")),
        })
        .find(|p| !p.exists())
        .expect("a free name")
}

/// The runs named, the first eight with what their folders lack.
pub fn name_runs(missing: &[Missing]) -> String {
    let named: Vec<String> = missing
        .iter()
        .take(8)
        .map(|m| format!("{} (lacks {})", m.run_id, m.lacks.join(", ")))
        .collect();
    let more = missing.len().saturating_sub(named.len());
    match more {
        0 => named.join("; "),
        _ => format!("{}; and {more} more", named.join("; ")),
    }
}

/// The warning for the long tables' runs whose records are not whole.
pub fn incomplete_warning(incomplete: &[Missing]) -> Option<String> {
    (!incomplete.is_empty()).then(|| {
        format!(
            "warning: {} run folders hold a status without their whole record; they stand pending: {}",
            incomplete.len(),
            name_runs(incomplete)
        )
    })
}

/// The rows of the folder's run folders alone, and whether they are every
/// run of the plan (the manifests' count).
#[derive(Clone, Debug, PartialEq)]
pub struct FolderRows {
    pub rows: Vec<SummaryRow>,
    pub complete: bool,
}

impl Folder {
    /// The run's row as its folder says: finished as its whole record says,
    /// else pending.
    pub fn row_of(
        &self,
        records: &super::Records,
        columns: RunColumns,
    ) -> Result<SummaryRow, StoreError> {
        let record = records.of(&columns.run_id)?;
        Ok(SummaryRow::of(columns, record.finished()))
    }

    /// Writes `rows` as `summary.csv`, first reading the table it replaces:
    /// one that does not read is kept as `summary.csv.damaged`; the runs it
    /// called finished that `rows` do not are named (with what their folders
    /// lack).
    pub fn replace_summary(&self, rows: &[SummaryRow]) -> Result<Replaced, StoreError> {
        let path = self.summary();
        let mut replaced = Replaced::default();
        if path.is_file() {
            match summary::read(&path) {
                Ok(old) => {
                    let now: HashMap<&str, RowStatus> = rows
                        .iter()
                        .map(|r| (r.run.run_id.as_str(), r.outcome.status))
                        .collect();
                    let then: HashMap<&str, RowStatus> = old
                        .iter()
                        .map(|r| (r.run.run_id.as_str(), r.outcome.status))
                        .collect();
                    replaced.lagged = rows
                        .iter()
                        .filter(|r| {
                            r.is_finished()
                                && then.get(r.run.run_id.as_str()) != Some(&r.outcome.status)
                        })
                        .map(|r| r.run.run_id.clone())
                        .collect();
                    let records = self.records()?;
                    for row in old.iter().filter(|r| r.is_finished()) {
                        let id = row.run.run_id.as_str();
                        if now.get(id).is_some_and(|s| *s != RowStatus::Pending) {
                            continue;
                        }
                        let lacks = match records.of(id)? {
                            Record::Incomplete { lacks, .. } => lacks,
                            // A run of the folder the new table leaves out
                            // (a plan replaced by `--force`) is not missing.
                            Record::Finished(_) => continue,
                            _ if !self.run(id).dir().is_dir() => vec!["its folder"],
                            Record::Unfinished => vec!["status.json"],
                        };
                        replaced.missing.push(Missing {
                            run_id: id.to_string(),
                            lacks,
                        });
                    }
                    // The rows it drops are kept beside, never lost.
                    if !replaced.missing.is_empty() {
                        let kept = beside(&path, "superseded");
                        std::fs::copy(&path, &kept).map_err(io(&path))?;
                        replaced.superseded = Some(kept);
                    }
                }
                Err(e @ (StoreError::Csv { .. } | StoreError::Corrupt { .. })) => {
                    let kept = beside(&path, "damaged");
                    std::fs::rename(&path, &kept).map_err(io(&path))?;
                    replaced.damage = Some(crate::error_text(&e));
                    replaced.damaged = Some(kept);
                }
                Err(e) => return Err(e),
            }
        }
        summary::write(&path, rows)?;
        Ok(replaced)
    }

    /// The table of the run folders alone: a row for each run folder with
    /// its parameters, finished as its record says, else pending; complete
    /// where the folders hold every run of the plan.
    pub fn rows_of_run_folders(&self) -> Result<FolderRows, StoreError> {
        let records = self.records()?;
        let mut rows = Vec::new();
        for run in self.run_folders()? {
            if let Some(columns) = run.read_columns()? {
                rows.push(self.row_of(&records, columns)?);
            }
        }
        let complete = self.plan_runs() == Some(rows.len());
        Ok(FolderRows { rows, complete })
    }

    /// `summary.csv` made true of the run folders, where the folder alone
    /// can tell every run: the old table's rows with each run's status taken
    /// from its record (a run whose record is gone turns pending), and the
    /// finished runs it lacked added; where the old table does not read (it
    /// is kept as `summary.csv.damaged`), rebuilt from the run folders if
    /// they hold every run of the plan. Where neither tells every run of the
    /// plan, [`StoreError::Inconsistent`] names the table and the command
    /// that rebuilds it from the plan, and nothing is written. A folder with
    /// a table and no `runs/` (results kept before runs had records) keeps
    /// its table unchanged.
    pub fn reconcile_summary(&self) -> Result<(Vec<SummaryRow>, Replaced), StoreError> {
        let path = self.summary();
        // Results kept as a table alone, before runs had records: the table
        // is all the folder holds of its runs, so it stands as it is.
        if path.is_file() && !self.runs().exists() {
            return Ok((summary::read(&path)?, Replaced::default()));
        }
        let old = match path.is_file() {
            true => match summary::read(&path) {
                Ok(rows) => Ok(rows),
                Err(e @ (StoreError::Csv { .. } | StoreError::Corrupt { .. })) => {
                    Err(format!("does not read ({})", crate::error_text(&e)))
                }
                Err(e) => return Err(e),
            },
            false => Err("is missing".to_string()),
        };
        let folders = self.rows_of_run_folders()?;
        let plan_runs = self.plan_runs();
        let rebuild = |why: String| StoreError::Inconsistent {
            path: path.clone(),
            problem: format!(
                "{why}, and the run folders hold {} of the plan's {} runs: `sweep merge {}` rebuilds it from the plan",
                folders.rows.len(),
                plan_runs.map_or_else(|| "unknown number of".into(), |n| n.to_string()),
                self.root().display()
            ),
        };
        let rows = match old {
            Ok(old) => {
                let records = self.records()?;
                let mut listed = std::collections::HashSet::new();
                let mut rows = Vec::with_capacity(old.len());
                for row in old {
                    if listed.insert(row.run.run_id.clone()) {
                        // The run's parameters as its folder has them.
                        let columns = self.run(&row.run.run_id).read_columns()?;
                        rows.push(self.row_of(&records, columns.unwrap_or(row.run))?);
                    }
                }
                // A folder continued under another plan (`--force`) holds
                // runs of neither table: the plan's count says which to add.
                let extra = |rows: &mut Vec<SummaryRow>| {
                    rows.extend(
                        folders
                            .rows
                            .iter()
                            .filter(|r| r.is_finished() && !listed.contains(&r.run.run_id))
                            .cloned(),
                    )
                };
                match plan_runs {
                    Some(n) if rows.len() == n => rows,
                    Some(_) if folders.complete => folders.rows,
                    Some(n) => {
                        extra(&mut rows);
                        if rows.len() != n {
                            return Err(rebuild(format!("lists {} runs", rows.len())));
                        }
                        rows
                    }
                    None => {
                        extra(&mut rows);
                        rows
                    }
                }
            }
            Err(_) if folders.complete => folders.rows,
            Err(why) => return Err(rebuild(why)),
        };
        let replaced = self.replace_summary(&rows)?;
        Ok((rows, replaced))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every committed run with a status holds its whole record: the runs
    /// committed without their states are listed in `states-not-kept.txt`,
    /// and their parameters and series are there. A results folder
    /// committed without that list would read as all pending in a clone.
    #[test]
    fn every_committed_run_with_a_status_is_finished_in_a_clone() {
        let results = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../results");
        let mut n = 0;
        for sweep in std::fs::read_dir(results).unwrap() {
            let folder = Folder::new(sweep.unwrap().path());
            if !folder.runs().is_dir() {
                continue;
            }
            let records = folder.records().unwrap();
            for run in folder.run_folders().unwrap() {
                if !run.status().exists() {
                    continue;
                }
                match records.of(&run.id()).unwrap() {
                    Record::Finished(_) => n += 1,
                    other => panic!("{}: {other:?}", run.dir().display()),
                }
            }
        }
        assert!(n > 800, "{n} finished runs");
    }

    /// A folder of a table alone (a committed sweep kept before runs had
    /// records) is made true of nothing: its finished rows stay finished,
    /// the file byte for byte, and nothing is written beside it.
    #[test]
    fn a_table_without_run_folders_stands_as_it_is() {
        let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../results/calibration/summary.csv");
        let dir = std::env::temp_dir().join(format!("epimorph-table-alone-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let folder = Folder::new(&dir);
        std::fs::copy(&committed, folder.summary()).unwrap();
        let before = std::fs::read(folder.summary()).unwrap();
        let (rows, replaced) = folder.reconcile_summary().unwrap();
        assert!(rows.len() >= 8 && rows.iter().all(SummaryRow::is_finished));
        assert_eq!(replaced, Replaced::default());
        assert_eq!(std::fs::read(folder.summary()).unwrap(), before);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
