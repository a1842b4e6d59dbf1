//! Plan files: a named base scene, grid axes over it, replicas and a base seed.
//!
//! ```toml
//! version = 1
//! name = "quickstart"
//! seed = 1
//! replicas = 2
//!
//! [scene]
//! rows = 12
//! cols = 12
//! alpha_plus_beta = 2.0
//! beta_minus_alpha = 0.0
//! sigma = 0.0
//! duration = 200.0          # compression time T
//! strain = { mode = "uniaxial-x", eps = 0.2775 }
//!
//! [grid]
//! sigma = [0.0, 0.25]
//! strain = [{ mode = "uniaxial-x", eps = 0.2775 }, { mode = "isotropic", eps = 0.15 }]
//!
//! # Points off the grid (what `sweep refine` writes): the scene with these
//! # keys put in, with replicas of their own.
//! [[points]]
//! sigma = 0.125
//! strain = { mode = "uniaxial-x", eps = 0.2775 }
//! level = 1           # the refinement that added it (provenance only)
//!
//! [[points]]
//! sigma = 0.25        # a grid point's replicas 2 and 3
//! strain = { mode = "isotropic", eps = 0.15 }
//! first_replica = 2
//! replicas = 2
//! ```

use std::path::{Path, PathBuf};

mod check;
mod ids;
mod locate;
pub mod memory;
mod resolve;
mod schema;
mod written;

pub use check::{MAX_NAME_BYTES, MAX_RUNS, MAX_TICKS};
pub(crate) use schema::is_zero;
pub use schema::{
    Grid, MAX_TICK_HALVINGS, Plan, Point, PointSpec, SceneSpec, StrainMode, StrainSpec,
};

/// The newest plan format, which this build reads and new plans should name;
/// it reads version 1 too, with version 1's defaults (rosettes resolved
/// exactly under step control), so old plans and the plan copies in results
/// folders keep their runs and ids.
pub const PLAN_VERSION: u32 = 2;

/// A bad plan: the file, the line (when known), the key and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct PlanError {
    pub path: PathBuf,
    pub line: Option<usize>,
    /// The offending key (dotted, e.g. `scene.dt`), empty for syntax errors.
    pub key: String,
    pub message: String,
}

impl PlanError {
    /// A check's refusal of the value at `key` (the line its key is on).
    fn at(path: &Path, source: &locate::Source, (key, message): (String, String)) -> Self {
        PlanError {
            path: path.into(),
            line: source.line(&key),
            message: format!("`{key}`: {message}"),
            key,
        }
    }
}

impl Plan {
    /// Reads and checks a plan file.
    pub fn load(path: &Path) -> Result<Plan, PlanError> {
        let text = std::fs::read_to_string(path).map_err(|e| PlanError {
            path: path.into(),
            line: None,
            key: String::new(),
            message: format!("cannot read the plan: {e}"),
        })?;
        Plan::parse(&text, path)
    }

    /// Reads a plan to run on this machine: checked, and each run's memory
    /// estimate against this machine's memory (a plan merely read, merged or
    /// scripted for a cluster elsewhere is not held to it).
    pub fn load_to_run(path: &Path) -> Result<Plan, PlanError> {
        let plan = Plan::load(path)?;
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let source = locate::Source::new(&text);
        plan.check_size(memory::machine_bytes())
            .map_err(|refusal| PlanError::at(path, &source, refusal))?;
        Ok(plan)
    }

    /// Parses and checks plan text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Plan, PlanError> {
        let source = locate::Source::new(text);
        let plan: Plan = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|s| s.start);
            let key = at.and_then(|at| source.key_at(at)).unwrap_or_default();
            let message = e.message().trim();
            PlanError {
                path: path.into(),
                line: at.map(|at| source.line_at(at)),
                message: if key.is_empty() {
                    message.to_string()
                } else {
                    format!("`{key}`: {message}")
                },
                key,
            }
        })?;
        plan.check(&source)
            .map_err(|refusal| PlanError::at(path, &source, refusal))?;
        Ok(plan)
    }

    /// The resolved plan as TOML (what is stored beside the results).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a plan always serialises")
    }
}
