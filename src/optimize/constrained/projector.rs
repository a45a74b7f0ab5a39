//! The projected cost of the constrained Nelder–Mead (SPEC §6): a proposal that violates the
//! constraints is projected onto their linearisation at the proposal ([`super::qp`], Jacobian
//! by forward differences evaluated in parallel, re-linearised at each iterate until the true
//! constraints hold: a chord iteration); Nelder–Mead sees the objective there plus the squared
//! scaled distance. Only points that meet the true constraints are recorded, so infeasible
//! points never win. Also the tuning ([`ProjectionSettings`]) and one start's run.

use super::prepared::PreparedConstraints;
use super::qp::ProjectionQp;
use crate::optimize::nelder_mead::nelder_mead;
use crate::optimize::problem::Problem;
use crate::optimize::result::RunOutcome;
use crate::optimize::starts::OptimizeOptions;
use rayon::prelude::*;
use std::sync::Mutex;

/// Tuning of the projected Nelder–Mead (defaults used by [`super::optimize_constrained`]).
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
pub(super) struct Counters {
    pub(super) qp_steps: usize,
    pub(super) clarabel_solves: usize,
    pub(super) qp_fallbacks: usize,
    pub(super) infeasible: usize,
    pub(super) jacobians: usize,
    pub(super) constraint_evaluations: usize,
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
pub(super) struct Projector<'a> {
    pub(super) problem: &'a Problem,
    pub(super) prepared: &'a PreparedConstraints,
    pub(super) settings: ProjectionSettings,
    pub(super) llo: Vec<f64>,
    pub(super) lhi: Vec<f64>,
    pub(super) scale: Vec<f64>,
    pub(super) f_scale: f64,
    pub(super) backoff: Vec<f64>,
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
pub(super) struct StartResult {
    pub(super) run: RunOutcome,
    pub(super) best: Option<(f64, Vec<f64>)>,
    pub(super) counters: Counters,
}

/// One projected Nelder–Mead start from `y0`.
pub(super) fn run_start(proj: &Projector<'_>, y0: &[f64], opts: &OptimizeOptions) -> StartResult {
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
