//! Claims on runs, so that two sweeps never run one run at once, whatever
//! their shard layouts (an unsharded sweep beside an array's shards, a task
//! resubmitted while its first try still runs, two hosts on one shared
//! filesystem).
//!
//! A claim is an OS lock (`flock`) on the run's `claim` file, which names its
//! holder (host and pid) for the message. The OS drops the lock of a process
//! that dies, so a claim left by a killed sweep on this host is taken over;
//! one that names another host is never taken over (a filesystem may not
//! carry locks between hosts, and this host cannot tell whether that sweep is
//! alive): the message says which file to remove once it is known dead.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Who holds a claim.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Holder {
    pub host: String,
    pub pid: u32,
}

impl Holder {
    /// This process on this host.
    pub fn this() -> Self {
        Self {
            host: this_host(),
            pid: std::process::id(),
        }
    }

    fn parse(text: &str) -> Option<Self> {
        let (host, pid) = text.trim().rsplit_once(' ')?;
        Some(Self {
            host: host.to_string(),
            pid: pid.parse().ok()?,
        })
    }
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "process {} on {}", self.pid, self.host)
    }
}

/// The host's name (`/proc/sys/kernel/hostname`, else `/etc/hostname`).
pub fn this_host() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .find_map(|p| std::fs::read_to_string(p).ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

#[derive(Debug, thiserror::Error)]
pub enum ClaimError {
    #[error("{path}: held by {holder}, a live sweep running this run")]
    Held { path: PathBuf, holder: String },
    #[error(
        "{path}: claimed by {holder}, which this host cannot check; if no sweep runs there any more, remove {path}"
    )]
    OtherHost { path: PathBuf, holder: Holder },
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

/// A held claim; released on drop (its file emptied and removed while still
/// locked: a sweep that opened it meanwhile finds it gone and tries again).
#[derive(Debug)]
pub struct Claim {
    file: File,
    path: PathBuf,
}

impl Claim {
    /// Takes the claim at `path` without waiting.
    pub fn take(path: &Path) -> Result<Claim, ClaimError> {
        let io = |source| ClaimError::Io {
            path: path.into(),
            source,
        };
        // A file removed by hand between our open and our lock is another
        // file than the one at the path: lock again, the path's.
        for _ in 0..8 {
            let mut file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(path)
                .map_err(io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => {
                    let mut text = String::new();
                    let _ = file.read_to_string(&mut text);
                    let holder = Holder::parse(&text)
                        .map_or_else(|| "another process".into(), |h| h.to_string());
                    return Err(ClaimError::Held {
                        path: path.into(),
                        holder,
                    });
                }
                Err(TryLockError::Error(e)) => return Err(io(e)),
            }
            let same = match (file.metadata(), std::fs::metadata(path)) {
                (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
                _ => false,
            };
            if !same {
                continue;
            }
            let mut text = String::new();
            file.read_to_string(&mut text).map_err(io)?;
            let this = Holder::this();
            if let Some(holder) = Holder::parse(&text)
                && holder.host != this.host
            {
                return Err(ClaimError::OtherHost {
                    path: path.into(),
                    holder,
                });
            }
            file.set_len(0).map_err(io)?;
            file.rewind().map_err(io)?;
            writeln!(file, "{} {}", this.host, this.pid).map_err(io)?;
            file.sync_all().map_err(io)?;
            return Ok(Claim {
                file,
                path: path.into(),
            });
        }
        Err(io(std::io::Error::other(
            "the claim file keeps being replaced",
        )))
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        let _ = self.file.set_len(0);
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("epimorph-claim-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join("claim")
    }

    #[test]
    fn a_claim_is_held_until_dropped_and_names_its_holder() {
        let path = scratch("held");
        let first = Claim::take(&path).unwrap();
        let e = Claim::take(&path).unwrap_err();
        assert!(
            matches!(&e, ClaimError::Held { holder, .. } if holder.contains(&std::process::id().to_string())),
            "{e}"
        );
        drop(first);
        assert!(!path.exists());
        Claim::take(&path).unwrap();
    }

    /// A killed sweep leaves its name in the file but no lock: on this host
    /// it is taken over; naming another host, it is refused with the file to
    /// remove.
    #[test]
    fn a_dead_claim_of_this_host_is_taken_over_one_of_another_host_is_not() {
        let path = scratch("stale");
        std::fs::write(&path, format!("{} 4194303\n", this_host())).unwrap();
        let claim = Claim::take(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(Holder::parse(&text), Some(Holder::this()));
        drop(claim);
        std::fs::write(&path, "node-b17.cluster 1234\n").unwrap();
        let e = Claim::take(&path).unwrap_err();
        assert!(
            matches!(&e, ClaimError::OtherHost { holder, .. } if holder.host == "node-b17.cluster"),
            "{e}"
        );
        assert!(e.to_string().contains("remove"), "{e}");
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "node-b17.cluster 1234\n"
        );
    }
}
