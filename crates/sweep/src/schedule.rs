//! The order in which a sweep takes its runs, and what they are expected to
//! cost. Workers take the longest expected runs first, so that the sweep
//! ends on short runs instead of one long run finishing alone while the
//! other workers idle. A run's cost is judged by the pace of the most similar
//! run of the plan already done in the results folder: active tissues cost
//! many times the solid ones (their steps are cut short by the T1 window and
//! the rosette resolutions), which no a-priori count of steps knows.

use std::cell::RefCell;
use std::collections::HashMap;

use epimorph_classify::store::Folder;

use crate::expand::Run;

/// Measured cost of a step per network vertex (docs/performance-log.md): the
/// a-priori estimate, a lower bound under step control.
pub const NS_PER_VERTEX_STEP: f64 = 1200.0;

/// A done run's grid point and its pace.
#[derive(Clone, Debug, PartialEq)]
struct Sample {
    sigma: f64,
    beta_minus_alpha: f64,
    alpha_plus_beta: f64,
    strain_mode: String,
    /// Wall seconds per network vertex per unit of simulated time.
    seconds_per_vertex_time: f64,
}

/// A grid point as the pace tells them apart: σ, β−α, α+β (their bits) and
/// the strain mode.
type PointOf = (u64, u64, u64, String);

/// The paces of a results folder's done runs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pace {
    samples: Vec<Sample>,
    /// The pace found for each grid point asked about (replicas share it).
    found: RefCell<HashMap<PointOf, Option<f64>>>,
}

impl Pace {
    /// The paces of those of `runs` that are done in `out` (their `status.json`
    /// holds the wall time over all the sweeps that ran them). Unreadable statuses and
    /// failed runs (which stopped early) teach nothing and are left out.
    pub fn of_folder<'a>(folder: &Folder, runs: impl IntoIterator<Item = &'a Run>) -> Pace {
        let existing = folder.run_ids();
        let samples = runs
            .into_iter()
            .filter(|run| existing.contains(&run.id))
            .filter_map(|run| {
                let status = folder.run(&run.id).read_status().ok()??;
                let span = status.t - run.params.t_start;
                (status.is_done() && span > 0.0 && status.wall_s > 0.0).then(|| Sample {
                    sigma: run.params.sigma,
                    beta_minus_alpha: run.beta_minus_alpha,
                    alpha_plus_beta: run.alpha_plus_beta,
                    strain_mode: run.strain_mode.clone(),
                    seconds_per_vertex_time: status.wall_s / (run.vertices() as f64 * span),
                })
            })
            .collect();
        Pace {
            samples,
            found: RefCell::default(),
        }
    }

    /// How many done runs the pace comes from.
    pub fn runs(&self) -> usize {
        self.samples.len()
    }

    /// Expected wall seconds for `run` from time `from` to its end, at the pace
    /// of the done runs most like it: nearest in σ first (activity sets the
    /// step count), then in β−α, then in α+β, then of the same strain mode;
    /// the mean pace of those that tie. `None` without done runs.
    pub fn expected_s(&self, run: &Run, from: f64) -> Option<f64> {
        let point = (
            run.params.sigma.to_bits(),
            run.beta_minus_alpha.to_bits(),
            run.alpha_plus_beta.to_bits(),
            run.strain_mode.clone(),
        );
        let pace = *self
            .found
            .borrow_mut()
            .entry(point)
            .or_insert_with(|| self.pace_of(run));
        Some(pace? * run.vertices() as f64 * (run.t_end - from).max(0.0))
    }

    /// Wall seconds per vertex and unit of time of the done runs most like
    /// `run` (see [`Pace::expected_s`]).
    fn pace_of(&self, run: &Run) -> Option<f64> {
        let mut near: Vec<&Sample> = self.samples.iter().collect();
        let keys: [&dyn Fn(&Sample) -> f64; 4] = [
            &|s| (s.sigma - run.params.sigma).abs(),
            &|s| (s.beta_minus_alpha - run.beta_minus_alpha).abs(),
            &|s| (s.alpha_plus_beta - run.alpha_plus_beta).abs(),
            &|s| f64::from(u8::from(s.strain_mode != run.strain_mode)),
        ];
        for key in keys {
            let best = near.iter().map(|s| key(s)).fold(f64::INFINITY, f64::min);
            near.retain(|s| key(s) <= best);
        }
        if near.is_empty() {
            return None;
        }
        Some(near.iter().map(|s| s.seconds_per_vertex_time).sum::<f64>() / near.len() as f64)
    }
}

/// The a-priori cost of a run from time `from` to its end: its fixed steps
/// (every step dt_max long under step control) at the measured cost per
/// vertex and step.
pub fn lower_bound_s(run: &Run, from: f64) -> f64 {
    let whole = run.steps() as f64 * run.vertices() as f64 * NS_PER_VERTEX_STEP * 1e-9;
    let span = run.t_end - run.params.t_start;
    whole * ((run.t_end - from) / span).clamp(0.0, 1.0)
}

/// The order to take runs in: by `costs` (each run's expected cost still to
/// come), largest first; equal costs in plan order.
pub fn longest_first(costs: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[b].total_cmp(&costs[a]));
    order
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Plan;
    use std::path::Path;

    fn runs() -> Vec<Run> {
        let text = r#"
version = 1
name = "pace"
seed = 1
replicas = 2
[scene]
rows = 4
cols = 4
alpha_plus_beta = 2.0
dt = 0.01
duration = 10.0
[scene.strain]
mode = "uniaxial-x"
eps = 0.1
[grid]
sigma = [0.0, 0.2, 0.3]
beta_minus_alpha = [0.0, 0.8]
"#;
        let plan = Plan::parse(text, Path::new("pace.toml")).unwrap();
        crate::expand::expand(&plan).unwrap()
    }

    fn sample(run: &Run, seconds_per_vertex_time: f64) -> Sample {
        Sample {
            sigma: run.params.sigma,
            beta_minus_alpha: run.beta_minus_alpha,
            alpha_plus_beta: run.alpha_plus_beta,
            strain_mode: run.strain_mode.clone(),
            seconds_per_vertex_time,
        }
    }

    fn find(runs: &[Run], sigma: f64, beta_minus_alpha: f64, replica: u32) -> &Run {
        runs.iter()
            .find(|r| {
                r.params.sigma == sigma
                    && r.beta_minus_alpha == beta_minus_alpha
                    && r.replica == replica
            })
            .unwrap()
    }

    #[test]
    fn a_run_is_expected_at_the_pace_of_the_done_run_most_like_it() {
        let runs = runs();
        let pace = Pace {
            samples: vec![
                sample(find(&runs, 0.0, 0.0, 0), 1.0),
                sample(find(&runs, 0.2, 0.0, 0), 10.0),
                sample(find(&runs, 0.2, 0.8, 0), 20.0),
                sample(find(&runs, 0.2, 0.8, 1), 30.0),
            ],
            ..Pace::default()
        };
        let whole = |r: &Run| pace.expected_s(r, 0.0).unwrap() / (r.vertices() as f64 * 10.0);
        // The twin of a done run: its pace (the mean where both replicas are done).
        assert_eq!(whole(find(&runs, 0.0, 0.0, 1)), 1.0);
        assert_eq!(whole(find(&runs, 0.2, 0.8, 0)), 25.0);
        // σ first: σ = 0.3 goes by σ = 0.2 at the nearest β−α, not by σ = 0.
        assert_eq!(whole(find(&runs, 0.3, 0.0, 0)), 10.0);
        assert_eq!(whole(find(&runs, 0.3, 0.8, 1)), 25.0);
        assert_eq!(whole(find(&runs, 0.0, 0.8, 0)), 1.0);
        // From a checkpoint half way: half the cost; past the end: none.
        let r = find(&runs, 0.2, 0.0, 1);
        assert_eq!(
            pace.expected_s(r, 5.0).unwrap(),
            pace.expected_s(r, 0.0).unwrap() / 2.0
        );
        assert_eq!(pace.expected_s(r, 20.0), Some(0.0));
        assert_eq!(Pace::default().expected_s(r, 0.0), None);
    }

    #[test]
    fn the_longest_runs_go_first_and_ties_keep_plan_order() {
        assert_eq!(
            longest_first(&[1.0, 5.0, 1.0, 0.0, 5.0]),
            vec![1, 4, 0, 2, 3]
        );
        assert!(longest_first(&[]).is_empty());
    }

    #[test]
    fn the_pace_is_read_from_done_runs_only() {
        let runs = runs();
        let out = std::env::temp_dir().join(format!("epimorph-pace-{}", std::process::id()));
        let status = |run: &Run, status: &str, wall_s: f64| {
            let dir = out.join("runs").join(&run.id);
            std::fs::create_dir_all(&dir).unwrap();
            let (reason, dz) = match status {
                "done" => ("null", "0.1"),
                _ => (r#""blown up""#, "null"),
            };
            let text = format!(
                r#"{{"status": "{status}", "reason": {reason}, "failed_at": null, "wall_s": {wall_s},
                "steps": 1000, "t": 10.0, "delta_z_apical": {dz}, "energy": null,
                "max_volume_error": null, "mean_height": null, "t1_merged": 0,
                "t1_refused": 0, "features": null, "label": null}}"#
            );
            std::fs::write(dir.join("status.json"), text).unwrap();
        };
        status(find(&runs, 0.2, 0.0, 0), "done", 64.0);
        status(find(&runs, 0.0, 0.0, 0), "failed", 1.0);
        let pace = Pace::of_folder(&Folder::new(&out), &runs);
        std::fs::remove_dir_all(&out).unwrap();
        assert_eq!(pace.runs(), 1);
        let twin = find(&runs, 0.2, 0.0, 1);
        assert_eq!(pace.expected_s(twin, 0.0), Some(64.0));
        // The failed solid run teaches nothing: σ = 0 goes by the active one.
        assert_eq!(pace.expected_s(find(&runs, 0.0, 0.0, 1), 0.0), Some(64.0));
    }
}
