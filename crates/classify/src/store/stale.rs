//! Temporary files of writers that died. [`write_atomic`](super::write_atomic)
//! writes `.NAME.PID.tmp` beside NAME and renames it (the plots draw into
//! `.NAME.PID.tmp.png`); a writer killed between the two leaves the file,
//! which nothing else ever removes.
//!
//! A file is taken for a dead writer's only where this host can tell: its
//! PID is not a live process here (`/proc/PID`), it is not this process's,
//! and it is older than [`STALE_AFTER`]. The age keeps the files of live
//! writers that this host cannot see: sweeps on other hosts of a shared
//! filesystem, or in another PID namespace, whose PIDs mean nothing here.

use std::path::Path;
use std::time::{Duration, SystemTime};

/// How old a temporary file must be to be a dead writer's: a write lasts
/// well under a second (a 4096-cell state saves in 82 ms, `fsync`
/// included), so a file this old is no write in progress, even on a slow
/// filesystem.
pub const STALE_AFTER: Duration = Duration::from_secs(15 * 60);

/// The writer's PID in a temporary file's name, `.NAME.PID.tmp` or
/// `.NAME.PID.tmp.png`; `None` for any other name.
pub fn writer_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let rest = rest
        .strip_suffix(".tmp")
        .or_else(|| rest.strip_suffix(".tmp.png"))?;
    let (stem, pid) = rest.rsplit_once('.')?;
    if stem.is_empty() || pid.is_empty() || !pid.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    pid.parse().ok()
}

/// Whether process `pid` lives, as the process table mounted at `proc`
/// says; `None` where there is none to ask (`proc/self` absent).
fn is_alive(proc: &Path, pid: u32) -> Option<bool> {
    proc.join("self")
        .exists()
        .then(|| proc.join(pid.to_string()).exists())
}

/// Removes the temporary files directly in `dir` whose writers are dead
/// (see the module), asking the process table at `proc`, the age taken at
/// `now`; returns how many it removed. A folder or file that cannot be read
/// or removed is left as it is: removing is tidying, never a reason to fail.
pub(super) fn remove_in(dir: &Path, proc: &Path, now: SystemTime) -> usize {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(pid) = name.to_str().and_then(writer_pid) else {
            continue;
        };
        if pid == std::process::id() || is_alive(proc, pid) != Some(false) {
            continue;
        }
        let old = entry.metadata().ok().filter(|m| m.is_file()).and_then(|m| {
            let age = now.duration_since(m.modified().ok()?).ok()?;
            Some(age >= STALE_AFTER)
        });
        if old == Some(true) && std::fs::remove_file(entry.path()).is_ok() {
            removed += 1;
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_give_their_writers_pid() {
        assert_eq!(writer_pid(".summary.csv.123.tmp"), Some(123));
        assert_eq!(writer_pid(".final.state.json.4.tmp"), Some(4));
        assert_eq!(writer_pid(".diagram.png.77.tmp.png"), Some(77));
        for other in [
            "summary.csv",
            "summary.csv.12.tmp",
            ".x.tmp",
            "..5.tmp",
            ".a.b.tmp",
            ".a.-3.tmp",
            ".a.12.tmp.bak",
            ".a.99999999999.tmp",
        ] {
            assert_eq!(writer_pid(other), None, "{other}");
        }
    }

    fn touch(path: &Path, age: Duration) {
        let f = std::fs::File::create(path).unwrap();
        f.set_modified(SystemTime::now() - age).unwrap();
    }

    /// Of a results folder's temporary files, those of dead PIDs (beyond any
    /// pid_max, 2²²) old enough go, in the folder, runs/ and a run folder;
    /// a live child's, this process's, a recent one, other names and folders
    /// stay.
    #[test]
    fn a_folder_loses_the_old_temporary_files_of_dead_writers_only() {
        let root = std::env::temp_dir().join(format!("epimorph-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let folder = super::super::Folder::new(&root);
        let (a, b) = (folder.run("a"), folder.run("b"));
        std::fs::create_dir_all(a.dir()).unwrap();
        std::fs::create_dir_all(b.dir()).unwrap();
        let mut child = std::process::Command::new("sleep")
            .arg("60")
            .spawn()
            .unwrap();
        let (live, me) = (child.id(), std::process::id());
        let old = 2 * STALE_AFTER;
        let gone = [
            root.join(".summary.csv.4194305.tmp"),
            folder.runs().join(".stray.4194306.tmp"),
            a.dir().join(".final.state.json.4194307.tmp"),
            a.dir().join(".height.png.4194308.tmp.png"),
        ];
        let kept = [
            b.dir().join(format!(".timeseries.csv.{live}.tmp")),
            root.join(format!(".plan.toml.{me}.tmp")),
            a.dir().join(".cells.csv.4194309.tmp"),
            a.dir().join("notes.4194310.tmp"),
            a.dir().join(".x.tmp"),
        ];
        for path in gone.iter().chain(&kept[..2]).chain(&kept[3..]) {
            touch(path, old);
        }
        touch(&kept[2], Duration::from_secs(60));
        let folder_named_so = a.dir().join(".paraview.4194311.tmp");
        std::fs::create_dir(&folder_named_so).unwrap();
        assert_eq!(folder.remove_stale_temp_files(), gone.len());
        for path in &gone {
            assert!(!path.exists(), "{} kept", path.display());
        }
        for path in kept.iter().chain([&folder_named_so]) {
            assert!(path.exists(), "{} removed", path.display());
        }
        assert_eq!(folder.remove_stale_temp_files(), 0);
        child.kill().unwrap();
        child.wait().unwrap();
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// Without a process table no writer can be told dead: nothing goes.
    #[test]
    fn without_a_process_table_every_file_is_kept() {
        let dir = std::env::temp_dir().join(format!("epimorph-noproc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join(".summary.csv.4194305.tmp");
        std::fs::write(&file, b"").unwrap();
        let later = SystemTime::now() + 2 * STALE_AFTER;
        assert_eq!(remove_in(&dir, &dir.join("no-proc"), later), 0);
        assert!(file.exists());
        assert_eq!(remove_in(&dir, Path::new("/proc"), later), 1);
        assert!(!file.exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
