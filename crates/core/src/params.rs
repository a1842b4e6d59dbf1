//! The model's parameters: everything that defines a run besides its initial
//! tissue and seed, with the paper's defaults and their one validation.

use serde::{Deserialize, Serialize};

use crate::constraint::VolumeConstraint;
use crate::energy::{AreaPenalty, Energy};
use crate::topology::T1Params;
use crate::{Layer, Strain};

/// How the initial displacement of a vertex is drawn, at standard deviation s.
/// The paper displaces "each vertex … in a random direction such that the
/// displacements are normally distributed around zero with a standard
/// deviation of 0.03" (§2), which reads two ways.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NoiseMode {
    /// Each Cartesian component from N(0, s²): an isotropic Gaussian vector,
    /// of r.m.s. length √3 s.
    #[default]
    Components,
    /// A uniformly random direction times a length from N(0, s²): r.m.s.
    /// length s, each component of standard deviation s/√3.
    RandomDirection,
}

impl NoiseMode {
    pub fn is_components(&self) -> bool {
        *self == NoiseMode::Components
    }

    /// The mode's name as a plan writes it.
    pub fn name(self) -> &'static str {
        match self {
            NoiseMode::Components => "components",
            NoiseMode::RandomDirection => "random-direction",
        }
    }
}

/// A parameter the model cannot run with: which field, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct ParamError {
    /// The field of [`SimParams`] (`t1` and `strain` for their parts).
    pub field: &'static str,
    pub message: String,
}

/// How a step advances the constrained overdamped flow ṙ = P(r) F(r).
///
/// Both schemes have the same real stability interval (dt λ ∈ [−2, 0] for a
/// relaxation mode of rate λ), so the stiffest mode (a short junction's lateral
/// quad, see [`SimParams::new`]) limits both alike; Heun's gain is accuracy,
/// O(dt²) against O(dt), at twice the force evaluations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// r ← r + dt F(r).
    #[default]
    Euler,
    /// Explicit trapezoid (Heun): r* = r + dt F(r), r ← r + ½ dt [F(r) + F(r*)],
    /// with the box's affine velocity in F (see `Simulation::heun_step`);
    /// junction tensions held over the step.
    Heun,
}

impl Integrator {
    pub fn is_euler(&self) -> bool {
        *self == Integrator::Euler
    }
}

/// Everything that defines a run besides its initial tissue and seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    /// Reduced apical surface tension α.
    pub alpha: f64,
    /// Reduced basal surface tension β.
    pub beta: f64,
    /// Time step; with step control, the shortest step and the clock's tick.
    pub dt: f64,
    /// Step control (see [`crate::stepcontrol`]): steps are whole multiples of
    /// `dt` up to this long, shortened so that no junction passes through the
    /// T1 window unseen. Absent: every step is `dt`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dt_max: Option<f64>,
    /// Time integrator (explicit Euler unless stated; absent from older states).
    #[serde(default, skip_serializing_if = "Integrator::is_euler")]
    pub integrator: Integrator,
    /// Standard deviation of the initial Gaussian displacement of every vertex.
    pub initial_noise: f64,
    /// How that displacement is drawn (absent from older states: components).
    #[serde(default, skip_serializing_if = "NoiseMode::is_components")]
    pub initial_noise_mode: NoiseMode,
    pub strain: Strain,
    /// Keep basal vertices in the plane z = 0 (the σ* protocol).
    pub pinned_basal: bool,
    /// Add the basal-area penalty with the paper's k_b and A0.
    pub basal_penalty: bool,
    /// Add its mirror image, the same penalty on the apical areas (the
    /// spikes of crypts, β−α < 0; absent from older states: off).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub apical_penalty: bool,
    /// Cell volumes are projected back to 1 within this tolerance every step.
    pub volume_tolerance: f64,
    /// Time at step 0 (negative for an unmeasured warm-up; strain starts at t = 0).
    pub t_start: f64,
    /// Stationary standard deviation σ of the junction tensions (0: no activity).
    pub sigma: f64,
    /// Myosin turnover time τ_m of the tension fluctuations.
    pub tau_m: f64,
    pub t1: T1Params,
}

impl SimParams {
    /// The paper's defaults for given α+β and β−α: no strain, initial noise 0.03.
    ///
    /// dt = 0.005: explicit Euler is stable while dt is below 2/k for the stiffest
    /// vertex mode; a lateral quad of height h ≈ 1.3 around a junction near the T1
    /// threshold (length ≈ l0 = 0.01) has transverse stiffness k ≈ h / l0 ≈ 130,
    /// so dt must stay below ≈ 0.015, and 0.005 keeps a factor of three in hand
    /// and resolves the rosette hold of 0.02 with four steps.
    pub fn new(alpha_plus_beta: f64, beta_minus_alpha: f64) -> Self {
        Self {
            alpha: 0.5 * (alpha_plus_beta - beta_minus_alpha),
            beta: 0.5 * (alpha_plus_beta + beta_minus_alpha),
            dt: 0.005,
            dt_max: None,
            integrator: Integrator::Euler,
            initial_noise: 0.03,
            initial_noise_mode: NoiseMode::Components,
            strain: Strain::None,
            pinned_basal: false,
            basal_penalty: false,
            apical_penalty: false,
            volume_tolerance: 1e-10,
            t_start: 0.0,
            sigma: 0.0,
            tau_m: 1.0,
            t1: T1Params::default(),
        }
    }

    pub fn alpha_plus_beta(&self) -> f64 {
        self.alpha + self.beta
    }

    /// Checks the parameters for values the model cannot run with; the error
    /// names the field. The one check of the model's parameters: a plan's
    /// check calls it on every run it would make.
    pub fn validate(&self) -> Result<(), ParamError> {
        let fail = |field: &'static str, message: String| Err(ParamError { field, message });
        let finite = [
            ("alpha", self.alpha),
            ("beta", self.beta),
            ("t_start", self.t_start),
            ("tau_m", self.tau_m),
        ];
        if let Some((k, v)) = finite.iter().find(|(_, v)| !v.is_finite()) {
            return fail(k, format!("must be finite, got {v}"));
        }
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return fail("dt", format!("must be positive, got {}", self.dt));
        }
        if let Some(m) = self.dt_max
            && !(m.is_finite() && m >= self.dt)
        {
            return fail(
                "dt_max",
                format!("must be finite and ≥ dt = {}, got {m}", self.dt),
            );
        }
        if self.alpha_plus_beta() <= 0.0 {
            return fail(
                "alpha_plus_beta",
                format!("must be positive, got {}", self.alpha_plus_beta()),
            );
        }
        if !(self.sigma >= 0.0 && self.sigma.is_finite()) {
            return fail("sigma", format!("must be ≥ 0, got {}", self.sigma));
        }
        if self.tau_m <= 0.0 {
            return fail("tau_m", format!("must be positive, got {}", self.tau_m));
        }
        self.t1.validate().map_err(|message| ParamError {
            field: "t1",
            message,
        })?;
        if !(self.initial_noise >= 0.0 && self.initial_noise.is_finite()) {
            return fail(
                "initial_noise",
                format!("must be ≥ 0, got {}", self.initial_noise),
            );
        }
        if !(self.volume_tolerance > 0.0 && self.volume_tolerance <= 1e-6) {
            return fail(
                "volume_tolerance",
                format!("must be in (0, 1e-6], got {}", self.volume_tolerance),
            );
        }
        self.strain.validate().map_err(|message| ParamError {
            field: "strain",
            message,
        })
    }

    /// The energy these parameters define.
    pub fn energy(&self) -> Energy {
        let on = [
            (self.basal_penalty, Layer::Basal),
            (self.apical_penalty, Layer::Apical),
        ];
        let penalties = on
            .into_iter()
            .filter(|(on, _)| *on)
            .map(|(_, face)| AreaPenalty::paper(face, self.alpha_plus_beta()));
        Energy::new(self.alpha, self.beta, penalties)
    }

    /// The face whose area shrinks to spikes in strong activity: the basal
    /// one where β ≥ α (villi), the apical one where β < α (crypts, the
    /// mirror image). A rescue from a failure switches its penalty on.
    pub fn spiking_face(&self) -> Layer {
        if self.beta >= self.alpha {
            Layer::Basal
        } else {
            Layer::Apical
        }
    }

    /// Whether the area penalty of `face` is on.
    pub fn penalises(&self, face: Layer) -> bool {
        match face {
            Layer::Basal => self.basal_penalty,
            Layer::Apical => self.apical_penalty,
        }
    }

    /// Switches the area penalty of `face` on.
    pub fn penalise(&mut self, face: Layer) {
        match face {
            Layer::Basal => self.basal_penalty = true,
            Layer::Apical => self.apical_penalty = true,
        }
    }

    pub(crate) fn constraint(&self) -> VolumeConstraint {
        VolumeConstraint {
            tolerance: self.volume_tolerance,
            pinned_basal: self.pinned_basal,
            ..VolumeConstraint::default()
        }
    }
}
