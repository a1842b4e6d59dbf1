//! Every value a plan writes, checked on its own and named by its own key:
//! a scene value that a grid axis or a listed point replaces is in no run,
//! but it is still a mistake (a scene σ = −1 under a σ axis), and a grid
//! value is blamed on its own place (`grid.sigma[2]`), not on the first run
//! that takes it. Relations between values (dt_max ≥ dt, |β−α| ≤ α+β, a
//! strain's need of T) are the runs' checks, where the values meet.

use epimorph_core::{Strain, StrainStage};

use super::{Grid, Plan, PointSpec, SceneSpec, StrainMode, StrainSpec};

/// What a number of a plan must be on its own.
#[derive(Clone, Copy)]
enum Rule {
    /// Finite (β−α, whose bound is α+β's).
    Finite,
    /// Finite and ≥ 0 (σ).
    NonNegative,
    /// Finite and > 0 (α+β, times and steps).
    Positive,
}

impl Rule {
    fn check(self, v: f64) -> Result<(), String> {
        let (ok, what) = match self {
            Rule::Finite => (v.is_finite(), "finite"),
            Rule::NonNegative => (v.is_finite() && v >= 0.0, "≥ 0"),
            Rule::Positive => (v.is_finite() && v > 0.0, "positive"),
        };
        if ok {
            Ok(())
        } else {
            Err(format!("must be {what}, got {v}"))
        }
    }
}

/// A number a grid axis, a listed point and the scene share: its key, its
/// rule and where each writes it.
struct Number {
    name: &'static str,
    rule: Rule,
    scene: fn(&SceneSpec) -> Option<f64>,
    axis: fn(&Grid) -> Option<&Vec<f64>>,
    point: fn(&PointSpec) -> Option<f64>,
}

const NUMBERS: [Number; 6] = [
    Number {
        name: "sigma",
        rule: Rule::NonNegative,
        scene: |s| Some(s.sigma),
        axis: |g| g.sigma.as_ref(),
        point: |p| p.sigma,
    },
    Number {
        name: "beta_minus_alpha",
        rule: Rule::Finite,
        scene: |s| Some(s.beta_minus_alpha),
        axis: |g| g.beta_minus_alpha.as_ref(),
        point: |p| p.beta_minus_alpha,
    },
    Number {
        name: "alpha_plus_beta",
        rule: Rule::Positive,
        scene: |s| Some(s.alpha_plus_beta),
        axis: |g| g.alpha_plus_beta.as_ref(),
        point: |p| p.alpha_plus_beta,
    },
    Number {
        name: "duration",
        rule: Rule::Positive,
        scene: |s| s.duration,
        axis: |g| g.duration.as_ref(),
        point: |p| p.duration,
    },
    Number {
        name: "dt",
        rule: Rule::Positive,
        scene: |s| Some(s.dt),
        axis: |g| g.dt.as_ref(),
        point: |p| p.dt,
    },
    Number {
        name: "dt_max",
        rule: Rule::Positive,
        scene: |s| s.dt_max,
        axis: |g| g.dt_max.as_ref(),
        point: |p| p.dt_max,
    },
];

impl Plan {
    /// The values as written, scene, axes and listed points in turn; the
    /// first one refused, as (key, message).
    pub(super) fn check_written(&self) -> Result<(), (String, String)> {
        let (s, g) = (&self.scene, &self.grid);
        let refuse = |key: String| move |m: String| (key, m);
        for n in &NUMBERS {
            if let Some(v) = (n.scene)(s) {
                n.rule
                    .check(v)
                    .map_err(refuse(format!("scene.{}", n.name)))?;
            }
        }
        check_strain(&s.strain, "scene.strain")?;
        for n in &NUMBERS {
            for (i, &v) in (n.axis)(g).into_iter().flatten().enumerate() {
                n.rule
                    .check(v)
                    .map_err(refuse(format!("grid.{}[{i}]", n.name)))?;
            }
        }
        for (i, &eps) in g.eps.iter().flatten().enumerate() {
            check_eps(eps).map_err(refuse(format!("grid.eps[{i}]")))?;
        }
        for (i, spec) in g.strain.iter().flatten().enumerate() {
            check_strain(spec, &format!("grid.strain[{i}]"))?;
        }
        for (j, p) in self.points.iter().enumerate() {
            for n in &NUMBERS {
                if let Some(v) = (n.point)(p) {
                    n.rule
                        .check(v)
                        .map_err(refuse(format!("points[{j}].{}", n.name)))?;
                }
            }
            if let Some(spec) = &p.strain {
                check_strain(spec, &format!("points[{j}].strain"))?;
            }
        }
        Ok(())
    }
}

/// A compression ε on its own: the model's bounds on a strain's total,
/// (−1, 1), as a one-stage strain.
fn check_eps(eps: f64) -> Result<(), String> {
    Strain::Sequential {
        stages: vec![StrainStage {
            eps_x: eps,
            eps_y: 0.0,
            duration: 1.0,
        }],
    }
    .validate()
}

/// A strain table on its own: its ε where it writes one, its stages where it
/// writes them (a sequential strain has no meaning without).
fn check_strain(spec: &StrainSpec, key: &str) -> Result<(), (String, String)> {
    if let Some(eps) = spec.eps {
        check_eps(eps).map_err(|m| (format!("{key}.eps"), m))?;
    }
    if spec.mode == StrainMode::Sequential && spec.stages.is_empty() {
        return Err((
            key.to_string(),
            "strain mode `sequential` needs `stages`".into(),
        ));
    }
    if !spec.stages.is_empty() {
        Strain::Sequential {
            stages: spec.stages.clone(),
        }
        .validate()
        .map_err(|m| (format!("{key}.stages"), m))?;
    }
    Ok(())
}
