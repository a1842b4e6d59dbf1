//! Wall time per stage of a step, for the benchmark's breakdown; off (and
//! free) in runs.

/// Cumulative wall time of each stage of a step, in seconds: what the
/// benchmark's stage breakdown reports. A stage a scene does not need (active
/// forces and tension updates at σ = 0, the box update without strain, MSD
/// without tracking) stays at zero.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    pub steps: u64,
    /// Passive energy gradient.
    pub forces: f64,
    /// Active line forces of the junction tensions.
    pub active: f64,
    /// Force made tangent to the fixed-volume manifold (from the gradient).
    pub constrain: f64,
    /// The step length under step control (the T1-window pass).
    pub step_control: f64,
    /// Euler move, wrap or box rescale, finiteness check.
    pub move_and_box: f64,
    /// Newton volume projection after the move.
    pub project: f64,
    /// T1 detection and execution, with its extra projection.
    pub t1: f64,
    /// Ornstein–Uhlenbeck tension update.
    pub ou: f64,
    /// MSD tracking at its cadence.
    pub observables: f64,
}

impl StageTimings {
    /// (name, seconds) of every stage, in step order.
    pub fn stages(&self) -> [(&'static str, f64); 9] {
        [
            ("forces", self.forces),
            ("active", self.active),
            ("constrain", self.constrain),
            ("step_control", self.step_control),
            ("move_and_box", self.move_and_box),
            ("project", self.project),
            ("t1", self.t1),
            ("ou", self.ou),
            ("observables", self.observables),
        ]
    }
}

/// Adds the time since `*mark` to `slot` (if timing) and resets the mark.
pub(crate) fn lap(
    timings: &mut Option<StageTimings>,
    mark: &mut Option<std::time::Instant>,
    slot: fn(&mut StageTimings) -> &mut f64,
) {
    if let (Some(t), Some(m)) = (timings.as_mut(), mark.as_mut()) {
        let now = std::time::Instant::now();
        *slot(t) += (now - *m).as_secs_f64();
        *m = now;
    }
}
