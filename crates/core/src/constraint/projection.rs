//! The projections: the force made tangent to {V = 1} (F ← F − Jᵀλ), the
//! positions brought back after a step by chord corrections with one
//! Jacobian (r ← r + Jᵀμ), and the local projection around a T1, which moves
//! only the cells near it.

use super::jacobian::VolumeJacobian;
use super::{ConstraintError, ProjectionStats, VolumeConstraint, max_error};
use crate::energy::Gradient;
use crate::geometry::{CellPoints, cell_volume_grad, cell_volumes_into};
use crate::tissue::NONE;
use crate::{Tissue, V3};

/// Scratch memory of the projection, kept between steps to avoid reallocation.
#[derive(Clone, Debug, Default)]
pub struct Projector {
    /// The last Jacobian computed: a projection whose check computed it at
    /// its final positions leaves it for the next force projection, which
    /// recomputes only the cells that T1s have changed since.
    pub(super) jacobian: VolumeJacobian,
    /// The Jacobian is the unweighted one of this step's force projection, for
    /// the current rings: the projection after the move may reuse it.
    chord_ready: bool,
    volumes: Vec<f64>,
    mu: Vec<f64>,
    rhs: Vec<f64>,
    shift: Option<Gradient>,
    /// Scratch of [`Projector::project_near`]: each vertex's index among the
    /// vertices it moves (`NONE` elsewhere, and between calls).
    local_index: Vec<u32>,
}

/// Most cells [`Projector::project_near`] solves for with a dense system; a
/// larger neighbourhood (many T1s at once) goes to the global projection.
pub(super) const MAX_LOCAL_CELLS: usize = 400;

/// One ring entry of a cell in a local projection: the moved vertex it names
/// (its local index), the cell's local index and ∂V/∂(apical, basal).
#[derive(Clone, Copy)]
struct LocalEntry {
    vertex: u32,
    cell: u32,
    apical: V3,
    basal: V3,
}

/// Corrections with one Jacobian before the projection computes a fresh one.
const MAX_CHORD: usize = 4;

impl Projector {
    /// Moves the vertices along the volume gradients until every cell volume is
    /// within `settings.tolerance` of the target.
    pub fn project(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
    ) -> Result<ProjectionStats, ConstraintError> {
        self.project_weighted(t, settings, &[])
    }

    /// [`Projector::project`] in the metric of a per-vertex mobility m (empty: all
    /// 1): r ← r + M Jᵀμ with (J M Jᵀ) μ = 1 − V. Vertices of low mobility take
    /// little part in restoring the volumes; the simulation uses this to keep the
    /// projection from scrambling the 0.001-long edges that T1s have just made.
    pub fn project_weighted(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        mobility: &[f64],
    ) -> Result<ProjectionStats, ConstraintError> {
        self.chord_ready = false;
        self.correct(t, settings, mobility, true, None)
    }

    /// [`Projector::project`] right after a step whose force
    /// [`Projector::constrain_force`] made tangent: the corrections start from that
    /// force projection's Jacobian and its assembled J Jᵀ, so a step computes one
    /// Jacobian instead of two. Without it the first correction computes one.
    /// `guess` holds the last step's first correction μ and starts this one's
    /// solve (the O(dt²) volume error of a move changes slowly); it belongs to
    /// the run's state, so a resumed run solves from the same guess.
    /// `first_rate` holds the rate (error after over error before) of the last
    /// step's first correction, which forecasts this one's (it belongs to the run
    /// state for the same reason).
    pub fn project_after_step(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        guess: &mut Vec<f64>,
        first_rate: &mut Option<f64>,
    ) -> Result<ProjectionStats, ConstraintError> {
        let fresh = !std::mem::take(&mut self.chord_ready);
        self.correct(t, settings, &[], fresh, Some((guess, first_rate)))
    }

    /// Moves the vertices along the (weighted) volume gradients until every volume
    /// is within tolerance: Newton's method with the Jacobian held fixed (the
    /// chord method) and refreshed only after [`MAX_CHORD`] corrections. A step
    /// leaves a volume error of O(dt²) and a Jacobian from its start is O(dt) off,
    /// so each correction shrinks the error by O(dt) (5e-6 → 4e-9 → 3e-12 at
    /// dt = 0.005). A check evaluates the volumes only, unless the rate of the
    /// last correction says this one reached the tolerance: then it computes
    /// the whole Jacobian, which the next step's force projection reuses (the
    /// same bits as computing it there). A wrong forecast costs a Jacobian and
    /// turns the next correction into a Newton one.
    fn correct(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        mobility: &[f64],
        mut need_jacobian: bool,
        memory: Option<(&mut Vec<f64>, &mut Option<f64>)>,
    ) -> Result<ProjectionStats, ConstraintError> {
        let (mut guess, mut first_rate) = memory.unzip();
        let mut stats = ProjectionStats::default();
        let nv = t.n_vertices();
        let mut since_jacobian = 0;
        // The last two volume errors, and the chord's rate of convergence they give.
        let mut errors: [Option<f64>; 2] = [None, None];
        let rate_of = |errors: [Option<f64>; 2]| match errors {
            [Some(before), Some(after)] => Some(after / before),
            _ => None,
        };
        loop {
            // Where the last rate (this projection's, or for its first correction
            // the last step's) says this correction reached the tolerance with a
            // factor 2 to spare, its check computes the Jacobian rather than the
            // volumes alone: the next force projection, at these very positions,
            // then reuses it.
            let rate = rate_of(errors).or(first_rate.as_deref().copied().flatten());
            if let (Some(rate), Some(after)) = (rate, errors[1])
                && mobility.is_empty()
                && 2.0 * after * rate <= settings.tolerance
            {
                need_jacobian = true;
            }
            if need_jacobian {
                self.jacobian
                    .compute_weighted(t, settings.pinned_basal, mobility);
                self.volumes.clone_from(&self.jacobian.entries.volumes);
                since_jacobian = 0;
                need_jacobian = false;
            } else {
                cell_volumes_into(t, &mut self.volumes);
            }
            let (worst, err) = max_error(&self.volumes, settings.target)?;
            stats.max_error = err;
            errors = [errors[1], Some(err)];
            if let (1, Some(r)) = (stats.newton_iterations, first_rate.as_deref_mut()) {
                *r = rate_of(errors);
            }
            if err <= settings.tolerance {
                return Ok(stats);
            }
            if stats.newton_iterations == settings.max_newton {
                return Err(ConstraintError::NotConverged {
                    cell: worst,
                    error: err,
                    iterations: stats.newton_iterations,
                });
            }
            if since_jacobian == MAX_CHORD {
                need_jacobian = true;
                continue;
            }
            self.rhs.clear();
            self.rhs
                .extend(self.volumes.iter().map(|v| settings.target - v));
            let first = stats.newton_iterations == 0;
            let start = guess
                .as_deref()
                .filter(|g| first && g.len() == self.rhs.len());
            if let Some(g) = start {
                self.mu.clone_from(g);
            } else {
                self.mu.clear();
                self.mu.resize(self.rhs.len(), 0.0);
            }
            // The correction need only bring the error a decade below tolerance.
            let rel_tol = (0.1 * settings.tolerance / err).clamp(1e-6, 0.1);
            stats.cg_iterations +=
                self.jacobian
                    .solve(&self.rhs, &mut self.mu, rel_tol, settings.max_cg);
            if let Some(g) = guess.as_deref_mut().filter(|_| first) {
                g.clone_from(&self.mu);
            }
            let shift = self.shift.get_or_insert_with(|| Gradient::zeros(nv));
            // Sized here; `transpose_into` overwrites every entry.
            shift.resize(nv);
            self.jacobian.transpose_into(&self.mu, shift);
            if !mobility.is_empty() {
                for (v, &m) in mobility.iter().enumerate() {
                    let s = m.sqrt();
                    shift.apical[v] *= s;
                    shift.basal[v] *= s;
                }
            }
            for (p, d) in t.apical.iter_mut().zip(&shift.apical) {
                *p += d;
            }
            for (p, d) in t.basal.iter_mut().zip(&shift.basal) {
                *p += d;
            }
            t.wrap_positions();
            stats.newton_iterations += 1;
            since_jacobian += 1;
        }
    }

    /// Restores the volumes that topology changes at the vertices `touched`
    /// disturbed, moving only the vertices of the cells that contain them (the
    /// touched ones with mobility `touched_mobility`, the others with 1): Newton's
    /// method on the cells that contain any of those vertices, whose volumes
    /// are the only ones that can change, with their small J M Jᵀ solved densely.
    /// Every other vertex keeps its position to the bit, so the cost is that of
    /// the neighbourhood, not of the tissue. It falls back to
    /// [`Projector::project_weighted`] (every vertex mobile) for a neighbourhood
    /// of more than 400 cells or a singular system.
    pub fn project_near(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        touched: &[u32],
        touched_mobility: f64,
    ) -> Result<ProjectionStats, ConstraintError> {
        let nv = t.n_vertices();
        self.local_index.resize(nv, NONE);
        let mut touched = touched.to_vec();
        touched.sort_unstable();
        touched.dedup();
        let is_touched = |v: &u32| touched.binary_search(v).is_ok();
        // The moved vertices: every vertex of a cell that has a touched one.
        let mut moved: Vec<u32> = Vec::new();
        for ring in t.cells.iter().filter(|r| r.iter().any(is_touched)) {
            for &v in ring {
                if self.local_index[v as usize] == NONE {
                    self.local_index[v as usize] = moved.len() as u32;
                    moved.push(v);
                }
            }
        }
        let cells: Vec<usize> = (0..t.n_cells())
            .filter(|&c| {
                t.cells[c]
                    .iter()
                    .any(|&v| self.local_index[v as usize] != NONE)
            })
            .collect();
        let result = if cells.len() > MAX_LOCAL_CELLS {
            None
        } else {
            let mobility: Vec<f64> = moved
                .iter()
                .map(|v| if is_touched(v) { touched_mobility } else { 1.0 })
                .collect();
            self.newton_near(t, settings, &cells, &moved, &mobility)
        };
        for &v in &moved {
            self.local_index[v as usize] = NONE;
        }
        match result {
            Some(r) => r,
            None => {
                let mut mobility = vec![1.0; nv];
                for &v in &touched {
                    mobility[v as usize] = touched_mobility;
                }
                self.project_weighted(t, settings, &mobility)
            }
        }
    }

    /// The Newton iterations of [`Projector::project_near`] on `cells`, moving
    /// `moved` (indexed by `self.local_index`) with `mobility`; `None` if
    /// J M Jᵀ is singular.
    fn newton_near(
        &mut self,
        t: &mut Tissue,
        settings: &VolumeConstraint,
        cells: &[usize],
        moved: &[u32],
        mobility: &[f64],
    ) -> Option<Result<ProjectionStats, ConstraintError>> {
        self.chord_ready = false;
        let nr = cells.len();
        let mut stats = ProjectionStats::default();
        let mut pts = CellPoints::new();
        let (mut ga, mut gb) = (Vec::new(), Vec::new());
        let mut entries: Vec<LocalEntry> = Vec::new();
        let mut residual = nalgebra::DVector::zeros(nr);
        loop {
            entries.clear();
            let mut worst = (0, 0.0);
            for (i, &c) in cells.iter().enumerate() {
                pts.load(t, c);
                let n = pts.apical.len();
                ga.clear();
                ga.resize(n, V3::zeros());
                gb.clear();
                gb.resize(n, V3::zeros());
                let v = cell_volume_grad(&pts.apical, &pts.basal, &mut ga, &mut gb);
                if !v.is_finite() {
                    return Some(Err(ConstraintError::NonFinite { cell: c }));
                }
                residual[i] = settings.target - v;
                if residual[i].abs() > worst.1 {
                    worst = (c, residual[i].abs());
                }
                for (k, &vertex) in t.cells[c].iter().enumerate() {
                    let local = self.local_index[vertex as usize];
                    if local != NONE {
                        let mut basal = gb[k];
                        if settings.pinned_basal {
                            basal.z = 0.0;
                        }
                        entries.push(LocalEntry {
                            vertex: local,
                            cell: i as u32,
                            apical: ga[k],
                            basal,
                        });
                    }
                }
            }
            stats.max_error = worst.1;
            if worst.1 <= settings.tolerance {
                return Some(Ok(stats));
            }
            if stats.newton_iterations == settings.max_newton {
                return Some(Err(ConstraintError::NotConverged {
                    cell: worst.0,
                    error: worst.1,
                    iterations: stats.newton_iterations,
                }));
            }
            // J M Jᵀ: products of the entries that name the same vertex.
            entries.sort_by_key(|e| (e.vertex, e.cell));
            let mut a = nalgebra::DMatrix::<f64>::zeros(nr, nr);
            for group in entries.chunk_by(|x, y| x.vertex == y.vertex) {
                let m = mobility[group[0].vertex as usize];
                for x in group {
                    for y in group {
                        a[(x.cell as usize, y.cell as usize)] +=
                            m * (x.apical.dot(&y.apical) + x.basal.dot(&y.basal));
                    }
                }
            }
            let mu = a.cholesky()?.solve(&residual);
            // r ← r + M Jᵀ μ on the moved vertices.
            for group in entries.chunk_by(|x, y| x.vertex == y.vertex) {
                let local = group[0].vertex as usize;
                let m = mobility[local];
                let (mut da, mut db) = (V3::zeros(), V3::zeros());
                for x in group {
                    da += mu[x.cell as usize] * x.apical;
                    db += mu[x.cell as usize] * x.basal;
                }
                let v = moved[local] as usize;
                t.apical[v] += m * da;
                t.basal[v] += m * db;
                t.wrap_vertex(v);
            }
            stats.newton_iterations += 1;
        }
    }

    /// Replaces `force` by its component tangent to the constraint manifold,
    /// F − Jᵀλ with (J Jᵀ) λ = J F, solved to a relative residual `rel_tol`
    /// starting from the given `lambda` (the Lagrange multipliers, one per cell;
    /// −λ_c ∇V_c is cell c's pressure force). Returns the CG iterations.
    ///
    /// With `affine_rate` = a = (L̇_x/L_x, L̇_y/L_y) of a deforming box, the
    /// velocity a ∘ r that carries the vertices with the box is added to the force
    /// first, and the volume rate the box itself gives the cells that straddle its
    /// boundary joins J F, so that the total volume rate is zero.
    pub fn constrain_force(
        &mut self,
        t: &Tissue,
        force: &mut Gradient,
        pinned_basal: bool,
        lambda: &mut Vec<f64>,
        rel_tol: f64,
        affine_rate: Option<(f64, f64)>,
    ) -> usize {
        let nv = t.n_vertices();
        if let Some((ax, ay)) = affine_rate {
            for (f, p) in force.iter_mut().zip(t.apical.iter().chain(&t.basal)) {
                f.x += ax * p.x;
                f.y += ay * p.y;
            }
        }
        if pinned_basal {
            force.pin_basal_z();
        }
        self.jacobian.update(t, pinned_basal);
        self.chord_ready = true;
        let n = t.n_cells();
        lambda.resize(n, 0.0);
        self.rhs.clear();
        self.rhs.resize(n, 0.0);
        self.jacobian.apply(force, &mut self.rhs);
        if let Some(a) = affine_rate {
            self.jacobian.add_box_rate(t, a, &mut self.rhs);
        }
        let iterations = self.jacobian.solve(&self.rhs, lambda, rel_tol, 10_000);
        let shift = self.shift.get_or_insert_with(|| Gradient::zeros(nv));
        shift.resize(nv);
        self.jacobian.transpose_into(lambda, shift);
        for (f, d) in force.iter_mut().zip(shift.iter()) {
            *f -= d;
        }
        iterations
    }
}
