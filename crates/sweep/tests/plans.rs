//! The plan corpus under `tests/plans/`: every good plan expands, every bad
//! plan fails with exit code 2, the error it declares in its first line, the
//! file's name, and nothing written.

use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus(kind: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/plans")
        .join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no plans in {}", dir.display());
    files
}

#[test]
fn good_plans_expand() {
    for plan in corpus("good") {
        let out = Command::new(env!("CARGO_BIN_EXE_sweep"))
            .arg(&plan)
            .arg("--dry-run")
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            plan.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("estimated total"), "{text}");
    }
}

/// Every plan shipped under `sweeps/` and its folders (`paper/`,
/// `sigma_star_fine/`, `fidelity/` …) is valid and expands to at least one run.
#[test]
fn shipped_plans_expand() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps");
    let mut plans = Vec::new();
    let mut dirs = vec![root];
    while let Some(dir) = dirs.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push(p);
            } else if p.extension().is_some_and(|e| e == "toml") {
                plans.push(p);
            }
        }
    }
    assert!(plans.len() >= 15, "{plans:?}");
    for p in plans {
        let plan = epimorph_sweep::plan::Plan::load(&p).unwrap_or_else(|e| panic!("{e}"));
        let runs = epimorph_sweep::expand::expand(&plan).unwrap();
        assert!(!runs.is_empty(), "{}", p.display());
    }
}

#[test]
fn bad_plans_fail_with_their_declared_error() {
    let scratch = std::env::temp_dir().join(format!("epimorph-bad-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).unwrap();
    for plan in corpus("bad") {
        let text = std::fs::read_to_string(&plan).unwrap();
        let expected = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("# error: "))
            .unwrap_or_else(|| panic!("{}: first line must be `# error: …`", plan.display()));
        let out_dir = scratch.join("results");
        let out = Command::new(env!("CARGO_BIN_EXE_sweep"))
            .arg(&plan)
            .arg("--out")
            .arg(&out_dir)
            .current_dir(&scratch)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let name = plan.file_name().unwrap().to_string_lossy();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{name}: exit code; stderr: {err}"
        );
        assert!(
            err.contains(expected),
            "{name}: expected `{expected}` in: {err}"
        );
        assert!(
            err.contains(name.as_ref()),
            "{name}: the file is not named in: {err}"
        );
        assert!(!out_dir.exists(), "{name}: something was written");
    }
    std::fs::remove_dir_all(&scratch).unwrap();
}

/// A plan name is the results folder `results/NAME`: a name of 255 bytes is
/// one the filesystem holds, one byte more, a `/`, a NUL, `.` or `..` is
/// refused naming the key, on the name's line.
#[test]
fn names_the_filesystem_cannot_hold_are_refused() {
    use epimorph_sweep::plan::{MAX_NAME_BYTES, Plan};
    let plan = |name: &str| {
        let text = format!(
            "version = 2\nname = {}\n[scene]\nrows = 4\ncols = 4\nalpha_plus_beta = 2.0\nt_end = 1.0\n",
            toml::Value::String(name.into())
        );
        Plan::parse(&text, Path::new("names.toml"))
    };
    let longest = "n".repeat(MAX_NAME_BYTES);
    assert_eq!(plan(&longest).unwrap().name, longest);
    for bad in [&format!("{longest}n"), "a/b", "a\0b", ".", "..", ""] {
        let e = plan(bad).unwrap_err();
        assert_eq!((e.key.as_str(), e.line), ("name", Some(2)), "{bad:?}: {e}");
    }
    let e = plan(&format!("{longest}n")).unwrap_err();
    assert!(e.message.contains("256 bytes"), "{e}");
}
