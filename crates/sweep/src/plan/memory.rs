//! How much memory a run needs, from its size, and how much the machine has:
//! a plan whose runs cannot fit is refused at its check, not by an abort in
//! its first run (a 10⁶ × 10⁶ patch passed the check and then asked the
//! allocator for terabytes).

use super::Plan;

/// The most cells a run's patch may have, whatever the machine. The model
/// numbers its vertices (2 a cell), junctions (3 a cell), the volume
/// constraint's J Jᵀ entries (7 a cell) and cell-vertex incidences (12 a
/// cell) in 32 bits; 10⁸ cells keeps the largest, 1.2 × 10⁹, inside them
/// with room, and every estimate below inside a u64. (The largest shipped
/// run is 64 × 64 = 4096 cells.)
pub const MAX_CELLS: u64 = 100_000_000;

/// Peak memory of one run, per cell of its patch: above [`RUN_BYTES`], a
/// run holds about this many bytes a cell at its peak.
///
/// Measured as the peak resident set ("Maximum resident set size" of
/// `/usr/bin/time -v`) of the release `sweep` running a plan of one run,
/// `--threads 1`, rows = cols = 8, 16, 32, 64, 128, 256 (64 … 65 536 cells;
/// σ = 0.25, uniaxial compression, step control, t_end = 2, 0.5 at 256):
/// 9.0, 9.6, 10.8, 16.7, 48.8, 177.5 MiB. A least-squares line gives
/// 2708 bytes a cell + 7.8 MiB, the slope between the three largest
/// 2.68 KiB; the estimate takes 2.75 KiB a cell and 10 MiB, a line above
/// every measurement (by 5–25 %). A run ten times longer (32 × 32 to
/// t = 20) peaked 0.2 MiB higher: the time series are small beside the
/// tissue.
pub const RUN_BYTES_PER_CELL: u64 = 2816;

/// Peak memory of a run beside its cells: the process (binary, thread
/// pool, the plan), the outputs' buffers, the diagram drawn at the end
/// ([`RUN_BYTES_PER_CELL`] says how it was measured).
pub const RUN_BYTES: u64 = 10 << 20;

/// The cells of a `rows × cols` patch; None where the product does not fit
/// in 64 bits.
pub fn cells(rows: usize, cols: usize) -> Option<u64> {
    u64::try_from(rows)
        .ok()?
        .checked_mul(u64::try_from(cols).ok()?)
}

/// The estimated peak memory of a run of `cells` cells, in bytes
/// (saturating: a size beyond [`MAX_CELLS`] is refused before it is run).
pub fn run_bytes(cells: u64) -> u64 {
    RUN_BYTES.saturating_add(RUN_BYTES_PER_CELL.saturating_mul(cells))
}

/// This machine's memory, `MemTotal` of `/proc/meminfo`, in bytes; None
/// where it cannot be read (another OS, a sandbox), and then plans are not
/// held to it.
pub fn machine_bytes() -> Option<u64> {
    meminfo_total(&std::fs::read_to_string("/proc/meminfo").ok()?)
}

/// `MemTotal` of a `/proc/meminfo` text, in bytes.
fn meminfo_total(text: &str) -> Option<u64> {
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let mut words = line["MemTotal:".len()..].split_whitespace();
    let n: u64 = words.next()?.parse().ok()?;
    match words.next() {
        Some("kB") => n.checked_mul(1024),
        None => Some(n),
        Some(_) => None,
    }
}

/// Bytes for a message, in binary units (`1.5 GiB`).
pub fn human(bytes: f64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = bytes;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < units.len() {
        v /= 1024.0;
        unit += 1;
    }
    if unit == 0 {
        format!("{v:.0} {}", units[0])
    } else {
        format!("{v:.1} {}", units[unit])
    }
}

impl Plan {
    /// The runs' patch must be one the model can number and, where the
    /// machine's memory is known (`machine`), one whose estimated peak fits
    /// in it; the refusal names the size, the estimate and the memory.
    pub(super) fn check_size(&self, machine: Option<u64>) -> Result<(), (String, String)> {
        let (rows, cols) = (self.scene.rows, self.scene.cols);
        let on_machine = machine
            .map(|m| format!("; this machine has {}", human(m as f64)))
            .unwrap_or_default();
        let Some(n) = cells(rows, cols).filter(|&n| n <= MAX_CELLS) else {
            let n = rows as f64 * cols as f64;
            return Err((
                "scene.rows".into(),
                format!(
                    "{rows} × {cols} is {n:.3e} cells, more than a run can hold (at most {MAX_CELLS:.0e}, the model's 32-bit numbering): a run would need about {}{on_machine}",
                    human(RUN_BYTES as f64 + RUN_BYTES_PER_CELL as f64 * n)
                ),
            ));
        };
        let need = run_bytes(n);
        if let Some(m) = machine
            && need > m
        {
            return Err((
                "scene.rows".into(),
                format!(
                    "a run of {rows} × {cols} cells needs about {} (estimated from its size), more than this machine's memory, {}",
                    human(need as f64),
                    human(m as f64)
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_machine_memory_reads_from_meminfo() {
        let text = "MemTotal:       24576000 kB\nMemFree:         1000 kB\n";
        assert_eq!(meminfo_total(text), Some(24_576_000 * 1024));
        assert_eq!(meminfo_total("MemFree: 1 kB\n"), None);
        assert_eq!(meminfo_total("MemTotal: lots\n"), None);
        // This machine's, where it has one, is a sane size.
        if let Some(m) = machine_bytes() {
            assert!(m > 1 << 26, "{m}");
        }
    }

    #[test]
    fn estimates_grow_with_the_cells_and_saturate() {
        assert_eq!(cells(1_000_000, 1_000_000), Some(1_000_000_000_000));
        assert_eq!(cells(usize::MAX, 2), None);
        assert_eq!(run_bytes(0), RUN_BYTES);
        assert_eq!(run_bytes(4096), RUN_BYTES + 4096 * RUN_BYTES_PER_CELL);
        assert_eq!(run_bytes(u64::MAX), u64::MAX);
        // The measured peaks lie under the estimate (cells, MiB).
        for (n, mib) in [(64, 9.0), (4096, 16.7), (65_536, 177.5)] {
            assert!(run_bytes(n) as f64 > mib * 1048576.0, "{n}");
        }
        assert_eq!(human(512.0), "512 B");
        assert_eq!(human(1.5 * 1073741824.0), "1.5 GiB");
    }

    fn plan(rows: usize, cols: usize) -> Plan {
        let text = format!(
            "version = 2\nname = \"m\"\n[scene]\nrows = {rows}\ncols = {cols}\nalpha_plus_beta = 2.0\nt_end = 1.0\n"
        );
        toml::from_str(&text).unwrap()
    }

    /// A run that fits the machine passes, one beyond its memory is refused
    /// with the estimate and the memory, and without a known memory only
    /// the hard bound holds.
    #[test]
    fn a_run_beyond_the_memory_is_refused() {
        let gib = 1u64 << 30;
        assert!(plan(64, 64).check_size(Some(gib)).is_ok());
        let (key, message) = plan(1000, 1000).check_size(Some(gib)).unwrap_err();
        assert_eq!(key, "scene.rows");
        assert!(message.contains("needs about 2.6 GiB"), "{message}");
        assert!(message.contains("memory, 1.0 GiB"), "{message}");
        assert!(plan(1000, 1000).check_size(None).is_ok());
        assert!(plan(10_000, 10_000).check_size(None).is_ok());
        let (_, message) = plan(10_000, 10_002).check_size(None).unwrap_err();
        assert!(message.contains("at most 1e8"), "{message}");
        let (_, message) = plan(1_000_000, 1_000_000)
            .check_size(Some(gib))
            .unwrap_err();
        assert!(
            message.contains("1.000e12 cells") && message.contains("2.5 PiB"),
            "{message}"
        );
        assert!(message.contains("this machine has 1.0 GiB"), "{message}");
        let (_, message) = plan(usize::MAX, usize::MAX).check_size(None).unwrap_err();
        assert!(message.contains("more than a run can hold"), "{message}");
    }
}
