//! Constraints and the clarabel-solved projection step (SPEC §6).
//!
//! This module owns the constrained variant of the optimisation: the constraint types and
//! their parser (`--constrain EXPR`, `--constrained`), their evaluation on the extended
//! wavelength band of SPEC §6, the small quadratic programme that projects a Nelder–Mead
//! proposal onto the local linearisation of the feasible set (the design's "LQ sub-problem",
//! solved with clarabel), the Lagrange multipliers of the original problem (a small
//! Lawson–Hanson NNLS), the least-violating design when nothing in the box is feasible, and
//! [`optimize_constrained`], which ties them to the unconstrained machinery of
//! [`crate::optimize`].
//!
//! The method. Nelder–Mead (the unconstrained optimiser's [`nelder_mead`]) proposes points in
//! log space. A proposal that violates a constraint is projected: minimise the scaled distance
//! ‖D (x − y)‖ (D = diag(1/log-bound width), SPEC §6) subject to the constraints linearised
//! at the proposal (Jacobian by forward differences, the perturbed designs evaluated in
//! parallel) and the box, solved with clarabel ([`ProjectionQp`]); the true constraints are
//! evaluated at the result and the linearisation's values refreshed there until they hold (a
//! chord iteration). Nelder–Mead sees the objective at the projection plus the squared scaled
//! distance; only points that meet the true nonlinear constraints are recorded as candidates,
//! so infeasible points never win. Two details make this fast and convergent: (1) clarabel's
//! interior-point solution is refined to the exact solution on the active set it identifies
//! (KKT-certified), and later projections first try recent active sets, certified by the same
//! KKT test, so clarabel runs only when the active set changes and every projection is exact
//! (a projection carrying clarabel's 1e-8 tolerance makes the cost noisy and Nelder–Mead
//! never meets SPEC §6's 1e-10 objective spread); (2) the starts explore with loose
//! tolerances and a Jacobian reused within a small scaled distance, then the best two distinct
//! starts are polished with the user's tolerances and a Jacobian at every proposal (a cost that
//! does not depend on the order of evaluations).
//!
//! Conventions. A constraint is `value ≤ limit` or `value ≥ limit`; g = value − limit (≤) or
//! limit − value (≥), so g ≤ 0 is satisfied; the margin is −g (positive = satisfied, in the
//! quantity's unit); the normalised violation is h = g / |limit| (dimensionless), which is
//! what the QP and the least-violating objective use. With several operating conditions a
//! constraint holds at every condition: its value is the worst one (largest for ≤, smallest
//! for ≥). "The secondary stroke" (primary stroke, wheel load) is the largest element.

use super::{
    active_bounds, finish_result, nelder_mead, start_points, ConstrainedReport, ConstraintRow, OptimizeOptions,
    OptimizeResult, Problem, RunOutcome, ACTIVE_BOUND_TOL, FD_STEP,
};
use crate::error::{Error, Result};
use crate::evaluate::Scenario;
use crate::excitation::spectrum::WavelengthBand;
use crate::model::Suspension;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

// ---------------------------------------------------------------------------------------------
// Constraint types and parser
// ---------------------------------------------------------------------------------------------

/// The constrained quantity (SPEC §3.4, §6). Stroke and wheel-load quantities are evaluated on
/// the extended wavelength band; the body bounce frequency is a property of the design alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ConstraintKind {
    /// Largest rms secondary stroke [m] (`sec-stroke`).
    SecStroke,
    /// Largest 3σ secondary stroke [m] (`sec-stroke-3s`).
    SecStroke3s,
    /// Largest rms primary stroke [m] (`pri-stroke`).
    PriStroke,
    /// Largest 3σ primary stroke [m] (`pri-stroke-3s`).
    PriStroke3s,
    /// Largest 3σ dynamic wheel load as a ratio to the static wheel load Q₀ [-] (`wheel-load`).
    WheelLoad,
    /// Undamped body-bounce frequency [Hz] (`bounce-hz`).
    BounceHz,
}

impl ConstraintKind {
    /// Every kind, in the order of [`ConstraintKind::KNOWN`].
    pub const ALL: [ConstraintKind; 6] = [
        ConstraintKind::SecStroke,
        ConstraintKind::SecStroke3s,
        ConstraintKind::PriStroke,
        ConstraintKind::PriStroke3s,
        ConstraintKind::WheelLoad,
        ConstraintKind::BounceHz,
    ];
    /// The names accepted by the parser.
    pub const KNOWN: [&'static str; 6] =
        ["sec-stroke", "sec-stroke-3s", "pri-stroke", "pri-stroke-3s", "wheel-load", "bounce-hz"];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            ConstraintKind::SecStroke => "sec-stroke",
            ConstraintKind::SecStroke3s => "sec-stroke-3s",
            ConstraintKind::PriStroke => "pri-stroke",
            ConstraintKind::PriStroke3s => "pri-stroke-3s",
            ConstraintKind::WheelLoad => "wheel-load",
            ConstraintKind::BounceHz => "bounce-hz",
        }
    }

    /// The kind of a name (exact, case-insensitive).
    pub fn from_name(name: &str) -> Option<ConstraintKind> {
        let lower = name.trim().to_ascii_lowercase();
        Self::ALL.into_iter().find(|k| k.name() == lower)
    }

    /// The SI unit of the quantity, for reports.
    pub fn unit(self) -> &'static str {
        match self {
            ConstraintKind::SecStroke
            | ConstraintKind::SecStroke3s
            | ConstraintKind::PriStroke
            | ConstraintKind::PriStroke3s => "m",
            ConstraintKind::WheelLoad => "-",
            ConstraintKind::BounceHz => "Hz",
        }
    }

    /// True when the quantity comes from the response spectrum (evaluated on the extended
    /// band); false for the body bounce frequency (a modal property).
    pub fn uses_response(self) -> bool {
        !matches!(self, ConstraintKind::BounceHz)
    }

    /// The quantity of one evaluation (on the extended band) [unit of [`Self::unit`]]; for
    /// [`ConstraintKind::BounceHz`] the given bounce frequency is returned.
    pub fn value_of(self, e: &crate::evaluate::Evaluation, bounce_hz: f64) -> f64 {
        match self {
            ConstraintKind::SecStroke => e.max_secondary_stroke_rms(),
            ConstraintKind::SecStroke3s => 3.0 * e.max_secondary_stroke_rms(),
            ConstraintKind::PriStroke => e.max_primary_stroke_rms(),
            ConstraintKind::PriStroke3s => 3.0 * e.max_primary_stroke_rms(),
            ConstraintKind::WheelLoad => e.max_wheel_load_ratio(),
            ConstraintKind::BounceHz => bounce_hz,
        }
    }
}

/// The direction of a constraint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum Sense {
    /// value ≤ limit (`<=`).
    AtMost,
    /// value ≥ limit (`>=`).
    AtLeast,
}

impl Sense {
    /// `<=` or `>=`.
    pub fn symbol(self) -> &'static str {
        match self {
            Sense::AtMost => "<=",
            Sense::AtLeast => ">=",
        }
    }
}

/// A limit: absolute, or relative to the baseline train's value of the same quantity.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum Limit {
    /// An absolute value in the quantity's unit.
    Absolute(f64),
    /// `factor ×` the baseline train's value (`baseline`, `baseline*1.1`) [-].
    Baseline(f64),
}

/// One constraint: `kind sense limit`, e.g. `sec-stroke<=0.004` or `wheel-load<=baseline`.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Constraint {
    /// The constrained quantity.
    pub kind: ConstraintKind,
    /// ≤ or ≥.
    pub sense: Sense,
    /// The limit.
    pub limit: Limit,
}

/// What `--constrain` accepts, for error messages.
const EXPR_HELP: &str = "QUANTITY<=LIMIT or QUANTITY>=LIMIT with QUANTITY one of sec-stroke, \
    sec-stroke-3s, pri-stroke, pri-stroke-3s (m), wheel-load (3-sigma ratio), bounce-hz (Hz) and \
    LIMIT a number > 0, `baseline` or `baseline*F` (F > 0), e.g. sec-stroke<=0.004, \
    wheel-load<=baseline*1.1, bounce-hz>=0.8";

impl Constraint {
    /// `kind ≤ limit` with an absolute limit.
    pub fn at_most(kind: ConstraintKind, limit: f64) -> Constraint {
        Constraint { kind, sense: Sense::AtMost, limit: Limit::Absolute(limit) }
    }

    /// `kind ≥ limit` with an absolute limit.
    pub fn at_least(kind: ConstraintKind, limit: f64) -> Constraint {
        Constraint { kind, sense: Sense::AtLeast, limit: Limit::Absolute(limit) }
    }

    /// `kind ≤ factor × baseline`.
    pub fn at_most_baseline(kind: ConstraintKind, factor: f64) -> Constraint {
        Constraint { kind, sense: Sense::AtMost, limit: Limit::Baseline(factor) }
    }

    /// The expression as the parser reads it, e.g. `sec-stroke<=baseline*1.1`.
    pub fn name(&self) -> String {
        let limit = match self.limit {
            Limit::Absolute(v) => format!("{v}"),
            Limit::Baseline(f) if (f - 1.0).abs() < 1e-12 => "baseline".to_string(),
            Limit::Baseline(f) => format!("baseline*{f}"),
        };
        format!("{}{}{}", self.kind.name(), self.sense.symbol(), limit)
    }

    /// The limit in the quantity's unit, given the baseline train's (worst-condition) value.
    pub fn resolve_limit(&self, baseline_value: f64) -> f64 {
        match self.limit {
            Limit::Absolute(v) => v,
            Limit::Baseline(f) => f * baseline_value,
        }
    }

    /// g = value − limit (≤) or limit − value (≥): satisfied when g ≤ 0.
    pub fn g(&self, value: f64, limit: f64) -> f64 {
        match self.sense {
            Sense::AtMost => value - limit,
            Sense::AtLeast => limit - value,
        }
    }

    /// The worse of two values of this constraint's quantity (larger for ≤, smaller for ≥);
    /// a NaN wins, so an unevaluable condition is never hidden.
    pub fn worse(&self, a: f64, b: f64) -> f64 {
        if a.is_nan() || b.is_nan() {
            return f64::NAN;
        }
        match self.sense {
            Sense::AtMost => a.max(b),
            Sense::AtLeast => a.min(b),
        }
    }

    /// Parses one expression `QUANTITY<=LIMIT` / `QUANTITY>=LIMIT` (also `≤`, `≥`; spaces
    /// allowed; LIMIT a number > 0, `baseline` or `baseline*F`).
    pub fn parse(expr: &str) -> Result<Constraint> {
        let bad = |allowed: &str| Error::invalid("--constrain", format!("'{expr}'"), allowed);
        let ops: [(&str, Sense); 4] =
            [("<=", Sense::AtMost), (">=", Sense::AtLeast), ("≤", Sense::AtMost), ("≥", Sense::AtLeast)];
        let found = ops.iter().find_map(|(op, sense)| expr.find(op).map(|i| (i, op.len(), *sense)));
        let Some((at, len, sense)) = found else {
            let hint = if expr.contains('<') || expr.contains('>') || expr.contains('=') {
                format!("an operator <= or >= (strict < > and = are not accepted); {EXPR_HELP}")
            } else {
                EXPR_HELP.to_string()
            };
            return Err(bad(&hint));
        };
        let (lhs, rhs) = (expr[..at].trim(), expr[at + len..].trim());
        if lhs.is_empty() || rhs.is_empty() || rhs.contains(['<', '>', '=']) {
            return Err(bad(EXPR_HELP));
        }
        let kind = ConstraintKind::from_name(lhs).ok_or_else(|| Error::UnknownName {
            kind: "constraint quantity".into(),
            name: lhs.to_string(),
            known: ConstraintKind::KNOWN.join(", "),
        })?;
        let positive = |s: &str, what: &str| -> Result<f64> {
            match s.trim().parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
                _ => Err(Error::invalid(
                    format!("--constrain {what}"),
                    format!("'{}' in '{expr}'", s.trim()),
                    "a finite number > 0 (SI units: m for strokes, Hz for bounce-hz, a ratio for \
                     wheel-load), `baseline` or `baseline*F` with F > 0",
                )),
            }
        };
        let lower = rhs.to_ascii_lowercase();
        let limit = if lower == "baseline" {
            Limit::Baseline(1.0)
        } else if let Some(f) = lower.strip_prefix("baseline") {
            let f = f.trim_start();
            match f.strip_prefix('*') {
                Some(f) => Limit::Baseline(positive(f, "factor")?),
                None => return Err(bad(EXPR_HELP)),
            }
        } else if let Some(f) = lower.strip_suffix("baseline") {
            match f.trim_end().strip_suffix('*') {
                Some(f) => Limit::Baseline(positive(f, "factor")?),
                None => return Err(bad(EXPR_HELP)),
            }
        } else {
            Limit::Absolute(positive(&lower, "limit")?)
        };
        Ok(Constraint { kind, sense, limit })
    }
}

impl std::fmt::Display for Constraint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// The default set of `--constrained` (SPEC §6): secondary stroke, primary stroke and wheel-load
/// ratio no worse than the baseline train (rms strokes, 3σ wheel load), and the undamped body
/// bounce frequency at least 0.5 Hz (the top of ISO 2631-1's motion-sickness band).
pub fn default_constraints() -> Vec<Constraint> {
    vec![
        Constraint::at_most_baseline(ConstraintKind::SecStroke, 1.0),
        Constraint::at_most_baseline(ConstraintKind::PriStroke, 1.0),
        Constraint::at_most_baseline(ConstraintKind::WheelLoad, 1.0),
        Constraint::at_least(ConstraintKind::BounceHz, 0.5),
    ]
}

/// Parses `--constrain EXPR` (repeatable) and `--constrained` (`default_set`). With the default
/// set, an explicit expression on the same quantity and sense replaces the default one (so
/// `--constrained --constrain sec-stroke<=baseline*1.2` relaxes the stroke limit); identical
/// expressions are kept once. The order is the default set, then the explicit expressions.
pub fn parse_constraints(exprs: &[String], default_set: bool) -> Result<Vec<Constraint>> {
    let explicit = exprs.iter().map(|e| Constraint::parse(e)).collect::<Result<Vec<_>>>()?;
    let mut out: Vec<Constraint> = if default_set {
        default_constraints()
            .into_iter()
            .filter(|d| !explicit.iter().any(|e| e.kind == d.kind && e.sense == d.sense))
            .collect()
    } else {
        Vec::new()
    };
    for c in explicit {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// The projection QP (clarabel)
// ---------------------------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------------------------
// Non-negative least squares (Lawson–Hanson)
// ---------------------------------------------------------------------------------------------

/// min ‖A μ − b‖ over μ ≥ 0 (Lawson & Hanson, "Solving Least Squares Problems", 1974, ch. 23),
/// for the small systems of the multipliers (A given by its columns, each of length m).
/// Returns μ (zeros for an empty or non-finite system).
pub fn nnls(columns: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let k = columns.len();
    let m = b.len();
    let mut x = vec![0.0; k];
    if k == 0
        || m == 0
        || columns.iter().any(|c| c.len() != m || c.iter().any(|v| !v.is_finite()))
        || b.iter().any(|v| !v.is_finite())
    {
        return x;
    }
    let scale = b.iter().chain(columns.iter().flatten()).fold(0.0f64, |s, v| s.max(v.abs())).max(1e-300);
    let tol = 1e-12 * scale * scale * (m * k) as f64;
    let residual =
        |x: &[f64]| -> Vec<f64> { (0..m).map(|r| b[r] - (0..k).map(|j| columns[j][r] * x[j]).sum::<f64>()).collect() };
    let gradient = |x: &[f64]| -> Vec<f64> {
        let res = residual(x);
        (0..k).map(|j| (0..m).map(|r| columns[j][r] * res[r]).sum()).collect()
    };
    // Least squares on the passive set (SVD-based, minimum norm when rank deficient).
    let ls = |passive: &[bool]| -> Vec<f64> {
        let idx: Vec<usize> = (0..k).filter(|&j| passive[j]).collect();
        let mut s = vec![0.0; k];
        if idx.is_empty() {
            return s;
        }
        let a = nalgebra::DMatrix::from_fn(m, idx.len(), |r, c| columns[idx[c]][r]);
        let rhs = nalgebra::DVector::from_column_slice(b);
        let svd = a.svd(true, true);
        if let Ok(sol) = svd.solve(&rhs, 1e-12 * scale) {
            for (c, &j) in idx.iter().enumerate() {
                s[j] = sol[c];
            }
        }
        s
    };
    let mut passive = vec![false; k];
    let mut w = gradient(&x);
    for _outer in 0..3 * k + 3 {
        let candidate = (0..k).filter(|&j| !passive[j]).max_by(|&a, &b| w[a].total_cmp(&w[b]));
        let Some(j) = candidate else { break };
        if w[j] <= tol {
            break;
        }
        passive[j] = true;
        for _inner in 0..3 * k + 3 {
            let s = ls(&passive);
            if (0..k).filter(|&i| passive[i]).all(|i| s[i] > 0.0) {
                x = s;
                break;
            }
            let mut alpha = f64::INFINITY;
            for i in (0..k).filter(|&i| passive[i] && s[i] <= 0.0) {
                let d = x[i] - s[i];
                if d > 0.0 {
                    alpha = alpha.min(x[i] / d);
                }
            }
            if !alpha.is_finite() {
                alpha = 0.0;
            }
            for i in 0..k {
                x[i] += alpha * (s[i] - x[i]);
                if passive[i] && x[i] <= 1e-15 * scale {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
            if !passive.iter().any(|&p| p) {
                break;
            }
        }
        w = gradient(&x);
    }
    x.iter().map(|v| v.max(0.0)).collect()
}

// ---------------------------------------------------------------------------------------------
// Constraint evaluation on the extended band
// ---------------------------------------------------------------------------------------------

/// Shortest λ_max of the band the stroke and wheel-load constraints are evaluated on [m]
/// (SPEC §6: λ ∈ [λ_min, max(λ_max, 300 m)]).
pub const EXTENDED_LAMBDA_MAX_M: f64 = 300.0;

/// The extended scenario of SPEC §6 for one problem scenario: the same spectrum, speed and
/// box over λ ∈ [λ_min, max(λ_max, 300 m)], prepared once. Fails only when a tabulated spectrum
/// does not cover the extended band.
pub fn extended_scenario(sc: &Scenario) -> Result<Scenario> {
    let max_m = sc.spec.band.max_m.max(EXTENDED_LAMBDA_MAX_M);
    if max_m <= sc.spec.band.max_m {
        return Ok(sc.clone());
    }
    let mut spec = sc.spec.clone();
    spec.band = WavelengthBand::new(sc.spec.band.min_m, max_m)?;
    Scenario::prepare(&sc.vehicle, &spec).map_err(|e| match e {
        Error::InvalidParameter { name, value, allowed } => Error::InvalidParameter {
            name: format!("{name} (stroke and wheel-load constraints use λ up to {max_m} m, SPEC §6)"),
            value,
            allowed,
        },
        other => other,
    })
}

/// The constraints of a problem, prepared once: the extended scenarios (one per operating
/// condition, when a stroke or wheel-load constraint needs them), the resolved limits and the
/// baseline train's values.
#[derive(Debug, Clone)]
pub struct PreparedConstraints {
    /// The constraints, in the problem's order.
    pub constraints: Vec<Constraint>,
    /// The extended scenario of each operating condition (empty when only `bounce-hz` is
    /// constrained).
    pub extended: Vec<Scenario>,
    /// The vehicle whose body bounce frequency is constrained (inertia and geometry).
    pub vehicle: crate::model::Vehicle,
    /// Each constraint's limit in its quantity's unit (relative limits resolved).
    pub limits: Vec<f64>,
    /// Each constraint's value at the baseline train (worst condition).
    pub baseline_values: Vec<f64>,
}

impl PreparedConstraints {
    /// Prepares `constraints` for the problem's scenarios and baseline (the train as built, even
    /// when the box excludes it).
    pub fn new(problem: &Problem, constraints: &[Constraint]) -> Result<PreparedConstraints> {
        if problem.scenarios.is_empty() {
            return Err(Error::invalid("scenarios", "(none)", "at least one operating condition"));
        }
        let extended = if constraints.iter().any(|c| c.kind.uses_response()) {
            problem.scenarios.iter().map(extended_scenario).collect::<Result<Vec<_>>>()?
        } else {
            Vec::new()
        };
        let mut p = PreparedConstraints {
            constraints: constraints.to_vec(),
            extended,
            vehicle: problem.scenarios[0].vehicle.clone(),
            limits: Vec::new(),
            baseline_values: Vec::new(),
        };
        p.baseline_values = p.values(&problem.space.baseline);
        p.limits = constraints.iter().zip(&p.baseline_values).map(|(c, &b)| c.resolve_limit(b)).collect();
        for (c, l) in constraints.iter().zip(&p.limits) {
            if !(l.is_finite() && *l > 0.0) {
                return Err(Error::invalid(
                    format!("limit of {}", c.name()),
                    l,
                    "a finite limit > 0 (the baseline value of a relative limit could not be evaluated)",
                ));
            }
        }
        Ok(p)
    }

    /// The fallback of [`optimize_constrained`] when the extended band cannot be prepared:
    /// the constraints on the problem's own scenarios (limits from the baseline there).
    fn on_own_scenarios(problem: &Problem, constraints: &[Constraint]) -> PreparedConstraints {
        let mut p = PreparedConstraints {
            constraints: constraints.to_vec(),
            extended: problem.scenarios.clone(),
            vehicle: problem.scenarios[0].vehicle.clone(),
            limits: Vec::new(),
            baseline_values: Vec::new(),
        };
        p.baseline_values = p.values(&problem.space.baseline);
        p.limits = constraints.iter().zip(&p.baseline_values).map(|(c, &b)| c.resolve_limit(b)).collect();
        p
    }

    /// Each constraint's quantity at a design, the worst over the operating conditions (NaN
    /// when a condition cannot be evaluated).
    pub fn values(&self, s: &Suspension) -> Vec<f64> {
        let bounce = if self.constraints.iter().any(|c| c.kind == ConstraintKind::BounceHz) {
            crate::model::modal::body_bounce_hz(&self.vehicle.with_suspension(*s))
        } else {
            f64::NAN
        };
        let evals: Vec<_> = if self.constraints.iter().any(|c| c.kind.uses_response()) {
            self.extended.iter().map(|sc| crate::evaluate::evaluate_travel(s, sc)).collect()
        } else {
            Vec::new()
        };
        self.constraints
            .iter()
            .map(|c| {
                if c.kind.uses_response() {
                    evals.iter().map(|e| c.kind.value_of(e, bounce)).reduce(|a, b| c.worse(a, b)).unwrap_or(f64::NAN)
                } else {
                    bounce
                }
            })
            .collect()
    }

    /// g_i = value − limit (≤) or limit − value (≥) [quantity unit]: satisfied when ≤ 0.
    pub fn g(&self, values: &[f64]) -> Vec<f64> {
        self.constraints.iter().zip(values.iter().zip(&self.limits)).map(|(c, (&v, &l))| c.g(v, l)).collect()
    }

    /// Normalised h_i = g_i / |limit_i| [-] (+∞ for a value that is not finite).
    pub fn h(&self, values: &[f64]) -> Vec<f64> {
        self.g(values)
            .iter()
            .zip(&self.limits)
            .map(|(g, l)| if g.is_finite() { g / l.abs() } else { f64::INFINITY })
            .collect()
    }

    /// Margins −g_i (positive = satisfied) [quantity unit].
    pub fn margins(&self, values: &[f64]) -> Vec<f64> {
        self.g(values).iter().map(|g| -g).collect()
    }

    /// True when |margin| ≤ 1e-3 · |limit| (SPEC §6).
    pub fn is_active(&self, i: usize, margin: f64) -> bool {
        margin.abs() <= ACTIVE_CONSTRAINT_TOL * self.limits[i].abs()
    }
}

/// A constraint is active when |margin| ≤ this × |limit| (SPEC §6).
pub const ACTIVE_CONSTRAINT_TOL: f64 = 1e-3;

/// The least-violating measure of SPEC §6: Σ_i max(0, −margin_i / |limit_i|)² = Σ max(0, h_i)²
/// (+∞ when a value is not finite).
pub fn violation_measure(h: &[f64]) -> f64 {
    h.iter().map(|&v| if v.is_nan() { f64::INFINITY } else { v.max(0.0).powi(2) }).sum()
}

/// The flag of SPEC §6: set when the design's undamped body-bounce frequency lies below v/λ_max
/// of any operating condition (the body mode is then below the excited band, where the
/// objective does not see it).
pub fn low_bounce_flag(problem: &Problem, s: &Suspension) -> Option<String> {
    let sc0 = problem.scenarios.first()?;
    let fb = crate::model::modal::body_bounce_hz(&sc0.vehicle.with_suspension(*s));
    let below: Vec<String> = problem
        .scenarios
        .iter()
        .filter(|sc| fb < sc.excited_hz.0)
        .map(|sc| format!("{:.4} Hz at {} km/h, λ_max {} m", sc.excited_hz.0, sc.spec.speed * 3.6, sc.spec.band.max_m))
        .collect();
    if below.is_empty() {
        None
    } else {
        Some(format!(
            "undamped body bounce {fb:.4} Hz lies below the excited band's lower edge v/λ_max ({}): the objective does not see the body mode",
            below.join("; ")
        ))
    }
}

// ---------------------------------------------------------------------------------------------
// The constrained optimiser
// ---------------------------------------------------------------------------------------------

/// Tuning of the projected Nelder–Mead (defaults used by [`optimize_constrained`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionSettings {
    /// Exploration phase: the constraint Jacobian is re-computed when a proposal lies farther
    /// than this scaled distance (SPEC §6) from the point of the cached one [-] (0: at every
    /// proposal). The polish phase always uses 0.
    pub refresh_distance: f64,
    /// Forward-difference step of the constraint Jacobian in the log variables [-].
    pub jacobian_step: f64,
    /// Largest number of QP steps per projection (each re-evaluates the true constraints at
    /// the current iterate and re-linearises them with the proposal's Jacobian: a chord
    /// iteration).
    pub max_qp_steps: usize,
    /// Safety margin of the projection, relative to |limit| [-]: projected points land this far
    /// inside the limit, so round-off never makes them infeasible (far below SPEC §6's 1e-3
    /// activity tolerance).
    pub backoff: f64,
    /// Weight of the squared scaled distance between a proposal and its projection, relative
    /// to |baseline objective| (keeps the simplex near the feasible set; zero at feasible points).
    pub distance_weight: f64,
    /// Weight of the exact penalty Σ max(0, h_i) of a candidate that could not be projected,
    /// relative to |baseline objective|.
    pub penalty_weight: f64,
    /// Exploration phase (every start): simplex-spread tolerance, at least the user's [-].
    pub explore_x_tol: f64,
    /// Exploration phase: relative objective-spread tolerance, at least the user's [-].
    pub explore_f_tol: f64,
    /// Exploration phase: iterations per start, at most the user's.
    pub explore_max_iters: usize,
    /// Polish phase (from the best feasible points, with the user's tolerances): iterations,
    /// at most the user's.
    pub polish_max_iters: usize,
    /// Polish phase: how many of the best distinct starts are polished.
    pub polish_starts: usize,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        ProjectionSettings {
            refresh_distance: 0.02,
            jacobian_step: 1e-5,
            max_qp_steps: 10,
            backoff: 1e-6,
            distance_weight: 1.0,
            penalty_weight: 1e3,
            explore_x_tol: 1e-3,
            explore_f_tol: 1e-6,
            explore_max_iters: 100,
            polish_max_iters: 300,
            polish_starts: 2,
        }
    }
}

/// Counters of one start.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Counters {
    qp_steps: usize,
    clarabel_solves: usize,
    qp_fallbacks: usize,
    infeasible: usize,
    jacobians: usize,
    constraint_evaluations: usize,
}

/// Mutable state of one start (one Nelder–Mead run evaluates sequentially; the mutex only
/// satisfies `Sync`). The warm-start active set changes only the cost of a projection, never
/// its value (a certified active set gives the QP's unique solution).
#[derive(Debug, Default)]
struct StartState {
    lin: Option<(Vec<f64>, Vec<Vec<f64>>)>,
    recent_active: Vec<Vec<usize>>,
    best: Option<(f64, Vec<f64>)>,
    history: Vec<f64>,
    counters: Counters,
}

/// Number of distinct recent active sets tried as warm starts of the projection QP.
const RECENT_ACTIVE_SETS: usize = 6;

/// The projected cost of one start.
#[derive(Clone)]
struct Projector<'a> {
    problem: &'a Problem,
    prepared: &'a PreparedConstraints,
    settings: ProjectionSettings,
    llo: Vec<f64>,
    lhi: Vec<f64>,
    scale: Vec<f64>,
    f_scale: f64,
    backoff: Vec<f64>,
}

impl Projector<'_> {
    fn h_at(&self, y: &[f64], state: &mut StartState) -> Vec<f64> {
        state.counters.constraint_evaluations += 1;
        self.prepared.h(&self.prepared.values(&self.problem.space.design_unclipped(y)))
    }

    /// The Jacobian of h at `y` (`h0` = h(y)) by forward differences stepping into the box
    /// (where the scenario's grid is accurate), the perturbed designs evaluated in parallel.
    fn jacobian(&self, y: &[f64], h0: &[f64], state: &mut StartState) -> Vec<Vec<f64>> {
        let n = y.len();
        let step = self.settings.jacobian_step;
        let cols: Vec<(f64, Vec<f64>)> = (0..n)
            .into_par_iter()
            .map(|j| {
                let mut yp = y.to_vec();
                let dy = if yp[j] + step <= self.lhi[j] { step } else { -step };
                yp[j] += dy;
                (dy, self.prepared.h(&self.prepared.values(&self.problem.space.design_unclipped(&yp))))
            })
            .collect();
        state.counters.jacobians += 1;
        state.counters.constraint_evaluations += n;
        (0..h0.len())
            .map(|i| {
                (0..n)
                    .map(|j| {
                        let d = (cols[j].1[i] - h0[i]) / cols[j].0;
                        if d.is_finite() {
                            d
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect()
    }

    /// Indices of the violated constraints (a guess of the projection's active set: QP rows
    /// of the constraints come first).
    fn violated_rows(&self, h: &[f64]) -> Vec<usize> {
        (0..h.len()).filter(|&i| h[i] > -self.backoff[i]).collect()
    }

    fn record(&self, state: &mut StartState, f: f64, x: &[f64]) {
        if f.is_finite() && state.best.as_ref().is_none_or(|(b, _)| f < *b) {
            state.best = Some((f, x.to_vec()));
        }
    }

    /// The cost Nelder–Mead sees at `y`: the objective when `y` is feasible; the objective at
    /// the projection plus a distance term when it is not; an exact penalty when the
    /// projection fails. Records the best feasible point. Never NaN.
    fn cost(&self, y: &[f64], state: &mut StartState) -> f64 {
        let c = self.cost_inner(y, state);
        let best = state.best.as_ref().map_or(f64::INFINITY, |b| b.0);
        state.history.push(best);
        if c.is_nan() {
            f64::INFINITY
        } else {
            c
        }
    }

    fn cost_inner(&self, y0: &[f64], state: &mut StartState) -> f64 {
        let y: Vec<f64> = (0..y0.len()).map(|j| y0[j].clamp(self.llo[j], self.lhi[j])).collect();
        let h0 = self.h_at(&y, state);
        if h0.iter().any(|v| !v.is_finite()) {
            return f64::INFINITY;
        }
        if h0.iter().all(|&v| v <= 0.0) {
            let f = self.problem.objective_value(&self.problem.space.design_unclipped(&y));
            self.record(state, f, &y);
            return f;
        }
        // The proposal's own Jacobian: the projection is then a smooth, deterministic function
        // of the proposal (a Jacobian cached from earlier proposals would make the cost depend
        // on the evaluation order, and Nelder–Mead would not converge).
        let fresh = match &state.lin {
            Some((at, _)) => self.problem.space.scaled_distance(at, &y) > self.settings.refresh_distance,
            None => true,
        };
        if fresh {
            let jac = self.jacobian(&y, &h0, state);
            state.lin = Some((y.clone(), jac));
        }
        let jac = state.lin.as_ref().map(|l| l.1.clone()).unwrap_or_default();
        let mut x = y.clone();
        let mut hx = h0.clone();
        for _ in 0..self.settings.max_qp_steps {
            let violated = self.violated_rows(&hx);
            let guesses: Vec<&[usize]> =
                state.recent_active.iter().map(Vec::as_slice).chain(std::iter::once(violated.as_slice())).collect();
            let qp = ProjectionQp {
                target: &y,
                scale: &self.scale,
                lo: &self.llo,
                hi: &self.lhi,
                at: &x,
                g_at: &hx,
                jac: &jac,
                backoff: &self.backoff,
            }
            .solve_warm(&guesses);
            drop(guesses);
            state.counters.qp_steps += 1;
            if qp.clarabel {
                state.counters.clarabel_solves += 1;
            }
            if !qp.status.is_usable() {
                state.counters.qp_fallbacks += 1;
                break;
            }
            if !state.recent_active.contains(&qp.active) {
                if state.recent_active.len() >= RECENT_ACTIVE_SETS {
                    state.recent_active.remove(0);
                }
                state.recent_active.push(qp.active.clone());
            }
            x = qp.x;
            hx = self.h_at(&x, state);
            if hx.iter().any(|v| !v.is_finite()) {
                break;
            }
            if hx.iter().all(|&v| v <= 0.0) {
                let f = self.problem.objective_value(&self.problem.space.design_unclipped(&x));
                self.record(state, f, &x);
                let d = self.problem.space.scaled_distance(&x, &y);
                return f + self.settings.distance_weight * self.f_scale * d * d;
            }
        }
        // Not projected: an exact penalty on the proposal's own violation.
        state.counters.infeasible += 1;
        let f = self.problem.objective_value(&self.problem.space.design_unclipped(&y));
        let viol: f64 = h0.iter().map(|v| v.max(0.0)).sum();
        f + self.settings.penalty_weight * self.f_scale * (viol + viol * viol)
    }
}

/// One finished constrained start.
struct StartResult {
    run: RunOutcome,
    best: Option<(f64, Vec<f64>)>,
    counters: Counters,
}

fn run_start(proj: &Projector<'_>, y0: &[f64], opts: &OptimizeOptions) -> StartResult {
    let state = Mutex::new(StartState::default());
    let cost = |y: &[f64]| {
        let mut st = state.lock().unwrap_or_else(|e| e.into_inner());
        proj.cost(y, &mut st)
    };
    let nm = nelder_mead(&cost, y0, &proj.problem.space, opts);
    let st = state.into_inner().unwrap_or_else(|e| e.into_inner());
    let (best_cost, best_y) = match &st.best {
        Some((f, y)) => (*f, y.clone()),
        None => (f64::INFINITY, nm.best_y.clone()),
    };
    let run = RunOutcome {
        best_y,
        best_cost,
        evaluations: nm.evaluations,
        infinite_costs: nm.infinite_costs,
        iterations: nm.iterations,
        converged: nm.converged,
        history: st.history.clone(),
    };
    StartResult { run, best: st.best, counters: st.counters }
}

/// The least-violating design (SPEC §6) from the given starts: Nelder–Mead on
/// Σ max(0, h_i)² (parallel starts; the lowest value wins, the lowest index on ties).
fn least_violating(
    problem: &Problem,
    prepared: &PreparedConstraints,
    starts: &[Vec<f64>],
    opts: &OptimizeOptions,
) -> Vec<RunOutcome> {
    let cost = |y: &[f64]| violation_measure(&prepared.h(&prepared.values(&problem.space.design(y))));
    starts.par_iter().map(|y0| nelder_mead(&cost, y0, &problem.space, opts)).collect()
}

/// Lagrange multipliers of the original problem at `y` (SPEC §6): NNLS over μ ≥ 0 of
/// ‖P(∇f + Σ μ_i ∇g_i)‖ for the active constraints, central differences with step
/// [`FD_STEP`] in the log variables, P keeping the coordinates not at an active bound. Returns
/// one entry per constraint (`None` for inactive ones) [objective unit per constraint unit].
pub fn multipliers(problem: &Problem, prepared: &PreparedConstraints, y: &[f64]) -> Vec<Option<f64>> {
    let values = prepared.values(&problem.space.design_unclipped(y));
    let margins = prepared.margins(&values);
    let active: Vec<usize> = (0..values.len()).filter(|&i| prepared.is_active(i, margins[i])).collect();
    let mut out = vec![None; values.len()];
    if active.is_empty() {
        return out;
    }
    let (llo, lhi) = problem.space.log_bounds();
    let free: Vec<usize> = (0..y.len())
        .filter(|&j| (y[j] - llo[j]).abs() > ACTIVE_BOUND_TOL && (lhi[j] - y[j]).abs() > ACTIVE_BOUND_TOL)
        .collect();
    // Central differences of f and every g along each free coordinate (in parallel).
    let diffs: Vec<(f64, Vec<f64>)> = free
        .par_iter()
        .map(|&j| {
            let mut yp = y.to_vec();
            let mut ym = y.to_vec();
            yp[j] += FD_STEP;
            ym[j] -= FD_STEP;
            let (sp, sm) = (problem.space.design_unclipped(&yp), problem.space.design_unclipped(&ym));
            let df = (problem.objective_value(&sp) - problem.objective_value(&sm)) / (2.0 * FD_STEP);
            let gp = prepared.g(&prepared.values(&sp));
            let gm = prepared.g(&prepared.values(&sm));
            (df, gp.iter().zip(&gm).map(|(a, b)| (a - b) / (2.0 * FD_STEP)).collect())
        })
        .collect();
    let b: Vec<f64> = diffs.iter().map(|d| -d.0).collect();
    let columns: Vec<Vec<f64>> = active.iter().map(|&i| diffs.iter().map(|d| d.1[i]).collect()).collect();
    let mu = if free.is_empty() { vec![0.0; active.len()] } else { nnls(&columns, &b) };
    for (k, &i) in active.iter().enumerate() {
        out[i] = Some(mu[k]);
    }
    out
}

/// The constrained optimisation of SPEC §6 for `problem.constraints` (what
/// [`crate::optimize::optimize`] delegates to when there are constraints).
///
/// Starts (see [`start_points`]) run projected Nelder–Mead in parallel: a proposal that
/// violates a constraint is mapped by the projection QP (clarabel) onto the linearisation of
/// the feasible set at the proposal (Jacobian by forward differences, in parallel), re-linearised
/// at each iterate until the true constraints hold; Nelder–Mead sees the objective there plus
/// the squared scaled distance to the proposal. Only points that meet the true nonlinear
/// constraints are ever recorded, so infeasible points never win. The best feasible start is
/// then polished with the user's tolerances. With no feasible point in the box the result is
/// the least-violating design (`feasible: false`, the conflicting constraints named).
///
/// The constraints are prepared here (the extended scenarios take a few ms). When they cannot
/// be prepared (a tabulated spectrum that does not reach λ = 300 m; callers should check with
/// [`PreparedConstraints::new`] first and report that as bad input), they are evaluated on the
/// problem's own scenarios instead.
pub fn optimize_constrained(
    problem: &Problem,
    opts: &OptimizeOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> OptimizeResult {
    let t0 = std::time::Instant::now();
    let prepared = PreparedConstraints::new(problem, &problem.constraints)
        .unwrap_or_else(|_| PreparedConstraints::on_own_scenarios(problem, &problem.constraints));
    run_prepared(problem, &prepared, opts, progress, &ProjectionSettings::default(), t0).0
}

/// The constrained optimisation of SPEC §6 with explicit constraints (see
/// [`optimize_constrained`]); `Err` only when the constraints cannot be prepared (a tabulated
/// spectrum that does not cover the extended band, or a relative limit whose baseline value
/// cannot be evaluated).
pub fn optimize_with_constraints(
    problem: &Problem,
    constraints: &[Constraint],
    opts: &OptimizeOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<OptimizeResult> {
    let t0 = std::time::Instant::now();
    let prepared = PreparedConstraints::new(problem, constraints)?;
    Ok(run_prepared(problem, &prepared, opts, progress, &ProjectionSettings::default(), t0).0)
}

/// Work counters of a constrained run beyond those of [`ConstrainedReport`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct ConstrainedStats {
    /// Projection QPs that called clarabel (the others were certified from the warm-started
    /// active set).
    pub clarabel_solves: usize,
    /// Constraint Jacobians computed (one per visited linearisation cell and start).
    pub jacobians: usize,
    /// Evaluations of the constraints (each: the extended scenarios and the modal analysis),
    /// Jacobians included.
    pub constraint_evaluations: usize,
}

/// The optimiser on prepared constraints with explicit settings; `t0` is when the run
/// started (for `wall_s`).
pub fn run_prepared(
    problem: &Problem,
    prepared: &PreparedConstraints,
    opts: &OptimizeOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    settings: &ProjectionSettings,
    t0: std::time::Instant,
) -> (OptimizeResult, ConstrainedStats) {
    let space = &problem.space;
    let (llo, lhi) = space.log_bounds();
    let scale: Vec<f64> = space.log_widths().iter().map(|w| 1.0 / w).collect();
    let f_base = problem.objective_value(&space.baseline);
    let f_scale = if f_base.is_finite() && f_base.abs() > 0.0 { f_base.abs() } else { 1.0 };
    let proj = Projector {
        problem,
        prepared,
        settings: *settings,
        llo: llo.clone(),
        lhi: lhi.clone(),
        scale,
        f_scale,
        backoff: vec![settings.backoff; prepared.constraints.len()],
    };
    // The polish re-linearises at every proposal (a smooth, order-independent cost).
    let polisher = Projector { settings: ProjectionSettings { refresh_distance: 0.0, ..*settings }, ..proj.clone() };
    let (starts, baseline_clipped) = start_points(space, opts);
    let total = starts.len();
    let done = AtomicUsize::new(0);
    // Exploration: every start with loose tolerances (the projected cost has a kink on the
    // active constraints, where Nelder–Mead needs many iterations to meet SPEC §6's tight
    // objective spread), in parallel, collected in start order.
    let explore = OptimizeOptions {
        x_tol: opts.x_tol.max(settings.explore_x_tol),
        f_tol: opts.f_tol.max(settings.explore_f_tol),
        max_iters: opts.max_iters.min(settings.explore_max_iters),
        ..*opts
    };
    let mut results: Vec<StartResult> = starts
        .par_iter()
        .map(|y0| {
            let r = run_start(&proj, y0, &explore);
            progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
            r
        })
        .collect();
    // Polish: the best feasible starts (up to `polish_starts`, distinct points) again from
    // their best points with the user's tolerances, in parallel.
    let mut order: Vec<usize> = (0..results.len()).filter(|&i| results[i].best.is_some()).collect();
    order.sort_by(|&a, &b| results[a].run.best_cost.total_cmp(&results[b].run.best_cost).then(a.cmp(&b)));
    let mut chosen: Vec<usize> = Vec::new();
    for i in order {
        if chosen.len() >= settings.polish_starts {
            break;
        }
        if chosen.iter().all(|&c| space.scaled_distance(&results[c].run.best_y, &results[i].run.best_y) > 1e-3) {
            chosen.push(i);
        }
    }
    let polish = OptimizeOptions { max_iters: opts.max_iters.min(settings.polish_max_iters), ..*opts };
    let polished: Vec<StartResult> =
        chosen.par_iter().map(|&w| run_start(&polisher, &results[w].run.best_y.clone(), &polish)).collect();
    for (&w, p) in chosen.iter().zip(polished) {
        let r = &mut results[w];
        let before = r.run.best_cost;
        r.run.history.extend(p.run.history.iter().map(|&h| h.min(before)));
        r.run.evaluations += p.run.evaluations;
        r.run.infinite_costs += p.run.infinite_costs;
        r.run.iterations += p.run.iterations;
        r.run.converged = p.run.converged;
        if p.run.best_cost < before {
            r.run.best_cost = p.run.best_cost;
            r.run.best_y = p.run.best_y.clone();
            r.best = p.best.clone();
        }
        let c = p.counters;
        r.counters.qp_steps += c.qp_steps;
        r.counters.qp_fallbacks += c.qp_fallbacks;
        r.counters.clarabel_solves += c.clarabel_solves;
        r.counters.jacobians += c.jacobians;
        r.counters.constraint_evaluations += c.constraint_evaluations;
        r.counters.infeasible += c.infeasible;
    }
    let mut counters = Counters::default();
    for r in &results {
        counters.qp_steps += r.counters.qp_steps;
        counters.qp_fallbacks += r.counters.qp_fallbacks;
        counters.clarabel_solves += r.counters.clarabel_solves;
        counters.jacobians += r.counters.jacobians;
        counters.constraint_evaluations += r.counters.constraint_evaluations;
        counters.infeasible += r.counters.infeasible;
    }
    let feasible = results.iter().any(|r| r.best.is_some());
    let mut runs: Vec<RunOutcome> = results.into_iter().map(|r| r.run).collect();
    let mut conflicting = Vec::new();
    if !feasible {
        // Nothing feasible found: the least-violating design (SPEC §6).
        let lv = least_violating(problem, prepared, &starts, opts);
        let mut win = 0;
        for (i, r) in lv.iter().enumerate() {
            if r.best_cost < lv[win].best_cost {
                win = i;
            }
        }
        for (i, (run, l)) in runs.iter_mut().zip(&lv).enumerate() {
            run.best_y = l.best_y.clone();
            run.best_cost = if i == win { problem.objective_value(&space.design(&l.best_y)) } else { f64::INFINITY };
        }
        let y = &lv[win].best_y;
        let values = prepared.values(&space.design(y));
        let margins = prepared.margins(&values);
        for (i, c) in prepared.constraints.iter().enumerate() {
            if margins[i] < 0.0 || prepared.is_active(i, margins[i]) {
                conflicting.push(c.name());
            }
        }
        for b in active_bounds(space, y) {
            conflicting.push(format!("bound {b}"));
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let mut result = finish_result(problem, runs, baseline_clipped, None, wall);
    let y_opt = result.starts[result.best_start].best_y.clone();
    let opt_values = prepared.values(&space.design(&y_opt));
    let margins = prepared.margins(&opt_values);
    let feasible_now = feasible && margins.iter().all(|&m| m >= 0.0);
    let mus = if feasible_now { multipliers(problem, prepared, &y_opt) } else { vec![None; margins.len()] };
    let rows = prepared
        .constraints
        .iter()
        .enumerate()
        .map(|(i, c)| ConstraintRow {
            name: c.name(),
            limit: prepared.limits[i],
            baseline: prepared.baseline_values[i],
            optimum: opt_values[i],
            margin: margins[i],
            active: prepared.is_active(i, margins[i]),
            multiplier: mus[i],
        })
        .collect();
    result.constrained = Some(ConstrainedReport {
        constraints: rows,
        feasible: feasible_now,
        qp_steps: counters.qp_steps,
        qp_fallbacks: counters.qp_fallbacks,
        infeasible_candidates: counters.infeasible,
        conflicting,
        low_bounce_flag: low_bounce_flag(problem, &result.optimum),
    });
    result.wall_s = t0.elapsed().as_secs_f64();
    let stats = ConstrainedStats {
        clarabel_solves: counters.clarabel_solves,
        jacobians: counters.jacobians,
        constraint_evaluations: counters.constraint_evaluations,
    };
    (result, stats)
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

    #[test]
    fn nnls_matches_hand_solved_cases() {
        // A = I, b = (1, −2): μ = (1, 0) (the negative component is clamped; hand-solved).
        let mu = nnls(&[vec![1.0, 0.0], vec![0.0, 1.0]], &[1.0, -2.0]);
        assert!((mu[0] - 1.0).abs() < 1e-12 && mu[1].abs() < 1e-12, "{mu:?}");
        // One column a = (1, 1), b = (1, 3): μ = a·b/‖a‖² = 2.
        let mu = nnls(&[vec![1.0, 1.0]], &[1.0, 3.0]);
        assert!((mu[0] - 2.0).abs() < 1e-12);
        // Columns (1, 0), (1, 1), b = (0, 1): the unconstrained LS solution (−1, 1) is infeasible;
        // NNLS: μ1 = 0, μ2 = argmin ‖μ (1, 1) − (0, 1)‖ = 0.5, residual 1/√2; the other
        // one-column option (μ1 ≥ 0 alone) gives residual 1 (hand-solved by enumeration).
        let mu = nnls(&[vec![1.0, 0.0], vec![1.0, 1.0]], &[0.0, 1.0]);
        assert!(mu[0].abs() < 1e-12 && (mu[1] - 0.5).abs() < 1e-12, "{mu:?}");
        // Exact positive solution of a square system: A = [[2, 1], [1, 3]], b = A (1, 2).
        let mu = nnls(&[vec![2.0, 1.0], vec![1.0, 3.0]], &[4.0, 7.0]);
        assert!((mu[0] - 1.0).abs() < 1e-10 && (mu[1] - 2.0).abs() < 1e-10, "{mu:?}");
    }

    #[test]
    fn parser_reads_every_form() {
        let c = Constraint::parse("sec-stroke<=0.004").unwrap();
        assert_eq!(c, Constraint::at_most(ConstraintKind::SecStroke, 0.004));
        let c = Constraint::parse(" wheel-load <= baseline * 1.1 ").unwrap();
        assert_eq!(c, Constraint::at_most_baseline(ConstraintKind::WheelLoad, 1.1));
        assert_eq!(c.name(), "wheel-load<=baseline*1.1");
        assert_eq!(Constraint::parse("pri-stroke<=baseline").unwrap().name(), "pri-stroke<=baseline");
        assert_eq!(Constraint::parse("bounce-hz>=0.8").unwrap(), Constraint::at_least(ConstraintKind::BounceHz, 0.8));
        assert_eq!(Constraint::parse("bounce-hz≤1.2").unwrap().sense, Sense::AtMost);
        assert_eq!(Constraint::parse("SEC-STROKE-3S<=0.012").unwrap().kind, ConstraintKind::SecStroke3s);
        assert_eq!(Constraint::parse("pri-stroke-3s<=1.1*baseline").unwrap().limit, Limit::Baseline(1.1));
        for k in ConstraintKind::ALL {
            let c = Constraint { kind: k, sense: Sense::AtMost, limit: Limit::Absolute(0.5) };
            assert_eq!(Constraint::parse(&c.name()).unwrap(), c);
        }
    }

    #[test]
    fn parser_errors_say_what_is_allowed() {
        match Constraint::parse("stroke<=0.004") {
            Err(Error::UnknownName { kind, name, known }) => {
                assert_eq!(kind, "constraint quantity");
                assert_eq!(name, "stroke");
                assert!(known.contains("sec-stroke") && known.contains("bounce-hz"));
            }
            other => panic!("unexpected {other:?}"),
        }
        for bad in ["sec-stroke<0.004", "sec-stroke=0.004", "sec-stroke", "sec-stroke<=", "<=0.1", "sec-stroke<=<=1"] {
            let e = Constraint::parse(bad).unwrap_err();
            assert!(e.to_string().contains("<="), "{bad}: {e}");
        }
        for bad in [
            "sec-stroke<=-1",
            "sec-stroke<=0",
            "sec-stroke<=abc",
            "sec-stroke<=baseline*0",
            "sec-stroke<=baseline*x",
            "sec-stroke<=inf",
        ] {
            let e = Constraint::parse(bad).unwrap_err();
            assert!(matches!(e, Error::InvalidParameter { .. }), "{bad}: {e}");
            assert!(e.to_string().contains("> 0") || e.to_string().contains("baseline"), "{bad}: {e}");
        }
    }

    #[test]
    fn default_set_is_spec_section_6_and_explicit_overrides() {
        let d = parse_constraints(&[], true).unwrap();
        let names: Vec<String> = d.iter().map(|c| c.name()).collect();
        assert_eq!(names, ["sec-stroke<=baseline", "pri-stroke<=baseline", "wheel-load<=baseline", "bounce-hz>=0.5"]);
        let d = parse_constraints(&["sec-stroke<=baseline*1.2".into(), "bounce-hz<=1.2".into()], true).unwrap();
        let names: Vec<String> = d.iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [
                "pri-stroke<=baseline",
                "wheel-load<=baseline",
                "bounce-hz>=0.5",
                "sec-stroke<=baseline*1.2",
                "bounce-hz<=1.2"
            ]
        );
        assert!(parse_constraints(&[], false).unwrap().is_empty());
        assert_eq!(
            parse_constraints(&["sec-stroke<=0.004".into(), "sec-stroke<=0.004".into()], false).unwrap().len(),
            1
        );
        assert!(parse_constraints(&["x<=1".into()], true).is_err());
    }
}
