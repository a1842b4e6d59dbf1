//! Fixed cell volumes as a hard constraint.
//!
//! Method, per step: (1) the force is made tangent to the constraint manifold
//! {V_i = 1}, F ← F − Jᵀλ with (J Jᵀ) λ = J F, where J = ∂V/∂r is the sparse volume
//! Jacobian and λ are the Lagrange multipliers (cell pressures) — this is the
//! constrained gradient flow ṙ = F − Jᵀλ; (2) after the explicit step, which leaves
//! a volume error of O(dt²), the positions are projected back onto the manifold
//! along the constraint normals, r ← r + Jᵀμ with (J Jᵀ) μ = 1 − V, reusing the J of
//! (1) (the chord method: one Jacobian a step, mostly computed by the check of
//! the last correction and reused by the next step's (1), which recomputes only
//! the cells that T1s changed in between). J Jᵀ is symmetric positive definite
//! and couples only cells that share a vertex (about 7 per row); it is assembled
//! once per Jacobian as a sparse cell-by-cell matrix on a sparsity pattern that is
//! updated, row by row, only where T1s change the rings, and both systems are solved by
//! Jacobi-preconditioned conjugate gradients on it (a matrix-free product J(Jᵀx)
//! costs about ten times more per iteration).
//!
//! Projection alone (without (1)) is also first-order consistent, but it lets every
//! step shrink each cell by dt·λ|∇V|² (≈ 1 % at dt = 0.005) and then re-inflates
//! it: those O(dt) normal excursions are non-uniform on the scale of a fresh T1
//! junction (0.001 long) and were seen to invert it. With (1) the excursion is
//! O(dt²).

mod cg;
mod jacobian;
mod matrix;
mod pattern;
mod projection;
#[cfg(test)]
pub(crate) mod tests;

pub use jacobian::VolumeJacobian;
pub use projection::Projector;

/// Settings of the volume projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VolumeConstraint {
    /// Target volume of every cell (1 in reduced units).
    pub target: f64,
    /// Newton stops once max |V − target| is below this.
    pub tolerance: f64,
    pub max_newton: usize,
    pub max_cg: usize,
    /// Basal vertices keep their z (the pinned basal plane).
    pub pinned_basal: bool,
}

impl Default for VolumeConstraint {
    fn default() -> Self {
        Self {
            target: 1.0,
            tolerance: 1e-10,
            max_newton: 30,
            max_cg: 1000,
            pinned_basal: false,
        }
    }
}

/// The projection could not restore the volumes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConstraintError {
    #[error(
        "volume projection did not converge: cell {cell} has |V − 1| = {error:e} after {iterations} Newton iterations"
    )]
    NotConverged {
        cell: usize,
        error: f64,
        iterations: usize,
    },
    #[error("cell {cell} has a non-finite volume")]
    NonFinite { cell: usize },
}

/// What one projection did (and, from a step, its force projection).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ProjectionStats {
    pub newton_iterations: usize,
    pub cg_iterations: usize,
    /// CG iterations of the step's force projection(s), F ← F − Jᵀλ (set by
    /// the step; a projection alone leaves 0).
    pub force_cg_iterations: usize,
    /// max |V − target| after the projection.
    pub max_error: f64,
}

/// The worst cell and its |V − target|.
fn max_error(volumes: &[f64], target: f64) -> Result<(usize, f64), ConstraintError> {
    let mut worst = (0, 0.0);
    for (c, v) in volumes.iter().enumerate() {
        if !v.is_finite() {
            return Err(ConstraintError::NonFinite { cell: c });
        }
        let e = (v - target).abs();
        if e > worst.1 {
            worst = (c, e);
        }
    }
    Ok(worst)
}
