//! The projection QP of SPEC §6, solved with clarabel: the point of the box closest (in the
//! scaled distance) to a proposal subject to the linearised constraints ([`ProjectionQp`]), its
//! status ([`QpStatus`], mapped from clarabel's, never an error), and the KKT certificate that
//! refines clarabel's interior-point answer to the exact solution on its active set (and lets
//! warm-started active sets skip clarabel altogether).

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Outcome of one QP solve, mapped from clarabel's `SolverStatus` (a status, never an error).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum QpStatus {
    /// Solved to the default accuracy.
    Solved,
    /// Solved to reduced accuracy (usable).
    AlmostSolved,
    /// The linearised constraints and the box have no common point (clarabel's
    /// `PrimalInfeasible` or `AlmostPrimalInfeasible`).
    PrimalInfeasible,
    /// Unbounded (clarabel's `DualInfeasible` / `AlmostDualInfeasible`; cannot happen for a
    /// projection, whose objective is strictly convex, but mapped for completeness).
    DualInfeasible,
    /// clarabel's iteration limit.
    MaxIterations,
    /// clarabel's time limit.
    MaxTime,
    /// clarabel stopped on a numerical error or for lack of progress.
    NumericalError,
    /// clarabel refused the problem data or did not run (setup error, unsolved, callback).
    NotSolved,
}

impl QpStatus {
    /// Maps clarabel's status.
    pub fn from_clarabel(s: SolverStatus) -> QpStatus {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            SolverStatus::MaxTime => QpStatus::MaxTime,
            SolverStatus::NumericalError | SolverStatus::InsufficientProgress => QpStatus::NumericalError,
            SolverStatus::Unsolved | SolverStatus::CallbackTerminated => QpStatus::NotSolved,
        }
    }

    /// True when the solution can be used (Solved or AlmostSolved).
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }

    /// A short description for reports.
    pub fn describe(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::AlmostSolved => "solved (reduced accuracy)",
            QpStatus::PrimalInfeasible => "infeasible: the linearised constraints and the bounds have no common point",
            QpStatus::DualInfeasible => "unbounded",
            QpStatus::MaxIterations => "iteration limit reached",
            QpStatus::MaxTime => "time limit reached",
            QpStatus::NumericalError => "numerical error",
            QpStatus::NotSolved => "not solved (problem data refused)",
        }
    }
}

/// The projection QP: the point of the box `lo ≤ x ≤ hi` closest to `target` in the scaled
/// distance ‖D (x − target)‖, D = diag(`scale`), subject to the linearised constraints
/// `g_at[i] + jac[i] · (x − at) ≤ −backoff[i]` (rows with an all-zero gradient are checked
/// directly: satisfied ones are dropped, a violated one makes the QP infeasible).
#[derive(Debug, Clone, Copy)]
pub struct ProjectionQp<'a> {
    /// The point to project.
    pub target: &'a [f64],
    /// D: the scaling of each coordinate (SPEC §6: 1 / log-bound width) [1/unit of x].
    pub scale: &'a [f64],
    /// Lower bounds of the box.
    pub lo: &'a [f64],
    /// Upper bounds of the box.
    pub hi: &'a [f64],
    /// The linearisation point.
    pub at: &'a [f64],
    /// Constraint values g(at) (satisfied when ≤ 0).
    pub g_at: &'a [f64],
    /// Constraint gradients at `at`, one row per constraint.
    pub jac: &'a [Vec<f64>],
    /// A non-negative safety margin per constraint (same units as g); empty = none.
    pub backoff: &'a [f64],
}

/// The result of a [`ProjectionQp`].
#[derive(Debug, Clone, PartialEq)]
pub struct QpOutcome {
    /// The projected point (the target clipped into the box when the QP failed).
    pub x: Vec<f64>,
    /// The status: clarabel's, mapped; `Solved` when a warm-started active set was certified
    /// optimal without calling clarabel.
    pub status: QpStatus,
    /// Lagrange multipliers of the linearised constraints for the objective ‖D (x − target)‖²
    /// (0 for dropped rows); empty when the QP failed.
    pub multipliers: Vec<f64>,
    /// clarabel's interior-point iterations (0 when clarabel was not called).
    pub iterations: u32,
    /// True when clarabel was called.
    pub clarabel: bool,
    /// The optimal active set (indices of the QP's rows: linearised constraints first, then
    /// the upper and the lower bounds), usable as the warm start of the next solve.
    pub active: Vec<usize>,
}

/// The QP in the scaled displacement u = D (x − target): minimise ‖u‖² subject to rows
/// a_r · u ≤ b_r (unit-length linearised constraints, then u_j ≤ D_j (hi_j − t_j), then
/// −u_j ≤ D_j (t_j − lo_j)).
struct ScaledQp {
    n: usize,
    rows: Vec<Vec<f64>>,
    b: Vec<f64>,
    /// Per linearised row: (constraint index, norm of jac_i D⁻¹).
    lin: Vec<(usize, f64)>,
}

/// Relative tolerance of the KKT certificate of an active set.
const KKT_TOL: f64 = 1e-10;

impl ScaledQp {
    /// The equality-constrained minimiser on the active set `w` (u = −A_wᵀ z / 2 with
    /// A_w A_wᵀ z = −2 b_w), when it satisfies every row and z ≥ 0 (the KKT conditions of this
    /// strictly convex QP, hence its unique solution); `None` otherwise.
    fn certified(&self, w: &[usize]) -> Option<(Vec<f64>, Vec<f64>)> {
        let k = w.len();
        if k > self.n {
            return None;
        }
        let mut u = vec![0.0; self.n];
        let mut z = vec![0.0; k];
        if k > 0 {
            let gram = nalgebra::DMatrix::from_fn(k, k, |i, j| {
                self.rows[w[i]].iter().zip(&self.rows[w[j]]).map(|(a, b)| a * b).sum::<f64>()
            });
            let rhs = nalgebra::DVector::from_iterator(k, w.iter().map(|&r| -2.0 * self.b[r]));
            let sol = gram.cholesky()?.solve(&rhs);
            for (i, &r) in w.iter().enumerate() {
                z[i] = sol[i];
                for j in 0..self.n {
                    u[j] -= 0.5 * sol[i] * self.rows[r][j];
                }
            }
        }
        let zmax = z.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        if z.iter().any(|&v| !v.is_finite() || v < -KKT_TOL * zmax) {
            return None;
        }
        let unorm = u.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (r, row) in self.rows.iter().enumerate() {
            let lhs: f64 = row.iter().zip(&u).map(|(a, b)| a * b).sum();
            if lhs.is_nan() || lhs > self.b[r] + KKT_TOL * (unorm + self.b[r].abs()) {
                return None;
            }
        }
        Some((u, z))
    }
}

impl ProjectionQp<'_> {
    /// Checks the data and builds the scaled QP; `Err` with the status when the data are
    /// refused (`NotSolved`) or a violated constraint has no gradient (`PrimalInfeasible`).
    fn scaled(&self) -> std::result::Result<ScaledQp, QpStatus> {
        let n = self.target.len();
        let dims_ok = self.scale.len() == n
            && self.lo.len() == n
            && self.hi.len() == n
            && self.at.len() == n
            && self.jac.len() == self.g_at.len()
            && self.jac.iter().all(|r| r.len() == n)
            && (self.backoff.is_empty() || self.backoff.len() == self.g_at.len());
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if !dims_ok
            || !finite(self.target)
            || !finite(self.at)
            || !finite(self.g_at)
            || !self.jac.iter().all(|r| finite(r))
            || !self.scale.iter().all(|s| s.is_finite() && *s > 0.0)
            || !finite(self.lo)
            || !finite(self.hi)
            || (0..n).any(|j| self.lo[j] > self.hi[j])
        {
            return Err(QpStatus::NotSolved);
        }
        let mut qp = ScaledQp { n, rows: Vec::new(), b: Vec::new(), lin: Vec::new() };
        for (i, grad) in self.jac.iter().enumerate() {
            let a: Vec<f64> = (0..n).map(|j| grad[j] / self.scale[j]).collect();
            let norm = a.iter().map(|v| v * v).sum::<f64>().sqrt();
            let backoff = self.backoff.get(i).copied().unwrap_or(0.0).max(0.0);
            // g_at + grad · (target − at) + grad · (x − target) ≤ −backoff
            let shift: f64 = (0..n).map(|j| grad[j] * (self.target[j] - self.at[j])).sum();
            let rhs = -backoff - self.g_at[i] - shift;
            if norm <= 1e-300 {
                if rhs < 0.0 {
                    return Err(QpStatus::PrimalInfeasible);
                }
                continue;
            }
            qp.rows.push(a.iter().map(|v| v / norm).collect());
            qp.b.push(rhs / norm);
            qp.lin.push((i, norm));
        }
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            qp.rows.push(e);
            qp.b.push(self.scale[j] * (self.hi[j] - self.target[j]));
        }
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = -1.0;
            qp.rows.push(e);
            qp.b.push(self.scale[j] * (self.target[j] - self.lo[j]));
        }
        Ok(qp)
    }

    fn outcome(
        &self,
        qp: &ScaledQp,
        u: &[f64],
        z_rows: &[f64],
        run: (QpStatus, u32, bool),
        active: Vec<usize>,
    ) -> QpOutcome {
        let (status, iterations, clarabel) = run;
        let n = self.target.len();
        // Back to x, clipped against round-off at the box faces.
        let x = (0..n).map(|j| (self.target[j] + u[j] / self.scale[j]).clamp(self.lo[j], self.hi[j])).collect();
        let mut multipliers = vec![0.0; self.g_at.len()];
        for (r, &(i, norm)) in qp.lin.iter().enumerate() {
            multipliers[i] = z_rows[r].max(0.0) / norm;
        }
        QpOutcome { x, status, multipliers, iterations, clarabel, active }
    }

    fn failed(&self, status: QpStatus, iterations: u32, clarabel: bool) -> QpOutcome {
        let n = self.target.len();
        let x = (0..n).map(|j| self.target[j].clamp(self.lo[j], self.hi[j])).collect();
        QpOutcome { x, status, multipliers: Vec::new(), iterations, clarabel, active: Vec::new() }
    }

    /// Solves the projection with clarabel (`verbose = false`; the status is always read),
    /// then refines clarabel's interior-point solution on the active set it identifies (rows
    /// with a positive multiplier): when that active set is certified by the KKT conditions,
    /// the exact minimiser on it is returned, so the result does not carry clarabel's
    /// termination tolerance (otherwise clarabel's point is returned as it is).
    pub fn solve(&self) -> QpOutcome {
        let qp = match self.scaled() {
            Ok(q) => q,
            Err(status) => return self.failed(status, 0, false),
        };
        let n = qp.n;
        let m = qp.rows.len();
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..n {
            for (r, row) in qp.rows.iter().enumerate() {
                if row[j].abs() > 0.0 {
                    rowval.push(r);
                    nzval.push(row[j]);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(m, n, colptr, rowval, nzval);
        let p = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![2.0; n]);
        let q = vec![0.0; n];
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let settings = DefaultSettings::<f64> { verbose: false, ..DefaultSettings::default() };
        let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &qp.b, &cones, settings) else {
            return self.failed(QpStatus::NotSolved, 0, true);
        };
        solver.solve();
        let status = QpStatus::from_clarabel(solver.solution.status);
        let iterations = solver.solution.iterations;
        let sol = &solver.solution;
        if !status.is_usable() || sol.x.iter().chain(&sol.z).any(|v| !v.is_finite()) {
            let status = if status.is_usable() { QpStatus::NumericalError } else { status };
            return self.failed(status, iterations, true);
        }
        // Active rows: multiplier larger than slack (the interior-point indicator), then, if
        // that set is not certified, rows with a vanishing slack.
        let by_ratio: Vec<usize> = (0..m).filter(|&r| sol.z[r] > sol.s[r]).collect();
        let by_slack: Vec<usize> = (0..m).filter(|&r| sol.s[r] <= 1e-7 * (1.0 + qp.b[r].abs())).collect();
        for w in [by_ratio, by_slack] {
            if let Some((u, z)) = qp.certified(&w) {
                let mut z_rows = vec![0.0; m];
                for (k, &r) in w.iter().enumerate() {
                    z_rows[r] = z[k];
                }
                return self.outcome(&qp, &u, &z_rows, (status, iterations, true), w);
            }
        }
        let w: Vec<usize> = (0..m).filter(|&r| sol.z[r] > sol.s[r]).collect();
        let u = sol.x.clone();
        let z = sol.z.clone();
        self.outcome(&qp, &u, &z, (status, iterations, true), w)
    }

    /// As [`Self::solve`], but first tries the empty active set and the `guesses` (e.g. recent
    /// solves' active sets, the violated rows): when one is certified optimal by the KKT
    /// conditions the exact solution is returned without calling clarabel (the same solution:
    /// the QP is strictly convex, so its KKT point is unique).
    pub fn solve_warm(&self, guesses: &[&[usize]]) -> QpOutcome {
        let qp = match self.scaled() {
            Ok(q) => q,
            Err(status) => return self.failed(status, 0, false),
        };
        let m = qp.rows.len();
        let empty: &[usize] = &[];
        for &w in std::iter::once(&empty).chain(guesses) {
            if w.iter().any(|&r| r >= m) {
                continue;
            }
            if let Some((u, z)) = qp.certified(w) {
                let mut z_rows = vec![0.0; m];
                for (k, &r) in w.iter().enumerate() {
                    z_rows[r] = z[k];
                }
                return self.outcome(&qp, &u, &z_rows, (QpStatus::Solved, 0, false), w.to_vec());
            }
        }
        self.solve()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qp<'a>(
        target: &'a [f64],
        scale: &'a [f64],
        lo: &'a [f64],
        hi: &'a [f64],
        at: &'a [f64],
        g: &'a [f64],
        jac: &'a [Vec<f64>],
    ) -> ProjectionQp<'a> {
        ProjectionQp { target, scale, lo, hi, at, g_at: g, jac, backoff: &[] }
    }

    #[test]
    fn projection_onto_a_half_plane_matches_the_closed_form() {
        // Hand-solved: the projection of t onto {x : a·x ≤ c} is t − (a·t − c)/‖a‖² a, and the
        // multiplier of min ‖x − t‖² is 2 (a·t − c)/‖a‖². Here a = (1, 2), c = 1, t = (1, 1):
        // a·t − c = 2, ‖a‖² = 5 → x = (0.6, 0.2), multiplier 0.8. Written as g(at) + a·(x − at)
        // with at = (0, 0), g(at) = −1. The box [−5, 5]² is not active.
        let jac = vec![vec![1.0, 2.0]];
        let out = qp(&[1.0, 1.0], &[1.0, 1.0], &[-5.0, -5.0], &[5.0, 5.0], &[0.0, 0.0], &[-1.0], &jac).solve();
        assert_eq!(out.status, QpStatus::Solved);
        assert!((out.x[0] - 0.6).abs() < 1e-7 && (out.x[1] - 0.2).abs() < 1e-7, "{:?}", out.x);
        assert!((out.multipliers[0] - 0.8).abs() < 1e-6, "{:?}", out.multipliers);
        // clarabel's solution is refined on its active set (row 0): exact to round-off; a warm
        // start from that set is certified without clarabel and gives the same point; a wrong
        // guess (the upper bound of x1) is not certified, so clarabel decides.
        assert_eq!(out.active, vec![0]);
        assert!((out.x[0] - 0.6).abs() < 1e-14 && (out.x[1] - 0.2).abs() < 1e-14);
        let warm = qp(&[1.0, 1.0], &[1.0, 1.0], &[-5.0, -5.0], &[5.0, 5.0], &[0.0, 0.0], &[-1.0], &jac)
            .solve_warm(&[&[1], &out.active]);
        assert!(!warm.clarabel && warm.x == out.x, "{warm:?}");
        let wrong =
            qp(&[1.0, 1.0], &[1.0, 1.0], &[-5.0, -5.0], &[5.0, 5.0], &[0.0, 0.0], &[-1.0], &jac).solve_warm(&[&[1]]);
        assert!(wrong.clarabel && (wrong.x[0] - 0.6).abs() < 1e-12);
    }

    #[test]
    fn scaled_projection_uses_the_metric_d() {
        // Hand-solved: min (x1/2)² + x2² (D = diag(1/2, 1), target 0) s.t. x1 + x2 ≥ 1.
        // Stationarity 2 w_j x_j = λ with w = D² = (1/4, 1) gives x = (2λ, λ/2); x1 + x2 = 1
        // gives λ = 0.4, x = (0.8, 0.2).
        let jac = vec![vec![-1.0, -1.0]];
        let out = qp(&[0.0, 0.0], &[0.5, 1.0], &[-5.0, -5.0], &[5.0, 5.0], &[0.0, 0.0], &[1.0], &jac).solve();
        assert!(out.status.is_usable());
        assert!((out.x[0] - 0.8).abs() < 1e-7 && (out.x[1] - 0.2).abs() < 1e-7, "{:?}", out.x);
    }

    #[test]
    fn projection_onto_a_box_corner_and_an_inactive_constraint() {
        // Hand-solved: the box [0, 1]² with the target (3, −2) projects onto the corner (1, 0);
        // the constraint x1 + x2 ≤ 10 stays inactive (multiplier 0).
        let jac = vec![vec![1.0, 1.0]];
        let out = qp(&[3.0, -2.0], &[1.0, 1.0], &[0.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[-10.0], &jac).solve();
        assert_eq!(out.status, QpStatus::Solved);
        assert!((out.x[0] - 1.0).abs() < 1e-7 && out.x[1].abs() < 1e-7, "{:?}", out.x);
        assert!(out.multipliers[0].abs() < 1e-6);
        // A half-plane through the corner region: x1 + x2 ≥ 1.5 in the box [0, 1]² from the
        // target (2, 0): the box alone gives (1, 0), the constraint then pushes along x2 to
        // (1, 0.5) (x1 is at its upper bound, so only x2 moves).
        let jac = vec![vec![-1.0, -1.0]];
        let out = qp(&[2.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[1.5], &jac).solve();
        assert!(out.status.is_usable());
        assert!((out.x[0] - 1.0).abs() < 1e-7 && (out.x[1] - 0.5).abs() < 1e-7, "{:?}", out.x);
    }

    #[test]
    fn backoff_moves_the_projection_inside() {
        // x ≤ 1 with a back-off of 0.1 from the target 2 (1-D): x = 0.9 (hand-solved).
        let jac = vec![vec![1.0]];
        let q = ProjectionQp {
            target: &[2.0],
            scale: &[1.0],
            lo: &[-5.0],
            hi: &[5.0],
            at: &[0.0],
            g_at: &[-1.0],
            jac: &jac,
            backoff: &[0.1],
        };
        let out = q.solve();
        assert!((out.x[0] - 0.9).abs() < 1e-7, "{:?}", out.x);
    }

    #[test]
    fn infeasible_projection_is_a_status() {
        // x1 + x2 ≥ 3 cannot hold in the box [0, 1]²: clarabel certifies primal infeasibility;
        // the outcome returns the clipped target and no multipliers.
        let jac = vec![vec![-1.0, -1.0]];
        let out = qp(&[0.5, 0.5], &[1.0, 1.0], &[0.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[3.0], &jac).solve();
        assert_eq!(out.status, QpStatus::PrimalInfeasible);
        assert!(!out.status.is_usable());
        assert!(out.multipliers.is_empty());
        assert_eq!(out.x, vec![0.5, 0.5]);
        assert!(out.status.describe().contains("infeasible"));
        // A violated constraint with no gradient is infeasible without calling clarabel.
        let jac = vec![vec![0.0, 0.0]];
        let out = qp(&[0.5, 0.5], &[1.0, 1.0], &[0.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[0.2], &jac).solve();
        assert_eq!(out.status, QpStatus::PrimalInfeasible);
        // Bad data (NaN) is refused as NotSolved, never a panic.
        let jac = vec![vec![f64::NAN, 0.0]];
        let out = qp(&[0.5, 0.5], &[1.0, 1.0], &[0.0, 0.0], &[1.0, 1.0], &[0.0, 0.0], &[0.2], &jac).solve();
        assert_eq!(out.status, QpStatus::NotSolved);
    }
}
