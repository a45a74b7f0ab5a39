//! The results of an optimisation: one start's [`RunOutcome`], the constrained report rows,
//! the per-condition values and the [`OptimizeResult`], assembled by [`finish_result`] (the
//! winning start, the spread, the active bounds, the sensitivities).

use crate::model::Suspension;
use crate::optimize::problem::{sensitivities, Problem};
use crate::optimize::space::{active_bounds, Var};
use serde::Serialize;

/// The outcome of one Nelder–Mead start.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutcome {
    /// Log coordinates of the best point ever evaluated (inside the box).
    pub best_y: Vec<f64>,
    /// Its cost.
    pub best_cost: f64,
    /// Cost evaluations of this start (initial simplices, iterations, restarts).
    pub evaluations: usize,
    /// How many of them were +∞ (a design that could not be evaluated).
    pub infinite_costs: usize,
    /// Nelder–Mead iterations.
    pub iterations: usize,
    /// True when SPEC §6's termination was met; false when `max_iters` stopped the run.
    pub converged: bool,
    /// Best cost so far after each evaluation (length `evaluations`; of a constrained start
    /// that found no feasible design, the violation measure over its least-violating search
    /// only, see [`OptimizeResult::least_violating`]).
    pub history: Vec<f64>,
}

/// One constraint's row in a constrained report (filled by [`crate::optimize::constraints`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstraintRow {
    /// The constraint as written ("secondary-stroke-rms <= 1.0*baseline").
    pub name: String,
    /// The unit of its limit, values and margin (`m`, `Hz`, `-`; the text report's column,
    /// not written to JSON).
    #[serde(skip)]
    pub unit: &'static str,
    /// Its limit [unit of the constrained quantity].
    pub limit: f64,
    /// Value at the baseline design.
    pub baseline: f64,
    /// Value at the optimum.
    pub optimum: f64,
    /// Margin to the limit (positive = satisfied) [same unit].
    pub margin: f64,
    /// True when |margin| ≤ 1e-3·|limit| (SPEC §6).
    pub active: bool,
    /// Lagrange multiplier μ = −∂f*/∂limit of the original problem (active constraints only)
    /// [objective unit per constraint unit].
    pub multiplier: Option<f64>,
}

/// The constrained part of a result (SPEC §6), filled by [`crate::optimize::constraints`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConstrainedReport {
    /// Every constraint's value, limit and margin.
    pub constraints: Vec<ConstraintRow>,
    /// False when no design in the box meets every constraint (the optimum is then the
    /// least-violating design).
    pub feasible: bool,
    /// True when no start found a feasible design: each start's outcome (cost, history,
    /// `starts_spread`) is then its least-violating search, in SPEC §6's violation measure.
    pub least_violating: bool,
    /// The objective at each start's least-violating design (empty unless `least_violating`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub start_objectives: Vec<f64>,
    /// True when no start recorded a feasible point and the baseline itself, which meets
    /// every constraint, is the optimum (a box whose only feasible design is the baseline).
    pub only_baseline_feasible: bool,
    /// QP projection steps taken.
    pub qp_steps: usize,
    /// QP steps that fell back (solver status not solved).
    pub qp_fallbacks: usize,
    /// Candidates that violated a constraint.
    pub infeasible_candidates: usize,
    /// Names of constraints that conflict (when infeasible).
    pub conflicting: Vec<String>,
    /// Set when the optimum's undamped body-bounce frequency lies below v/λ_max (SPEC §6).
    pub low_bounce_flag: Option<String>,
    /// The two phases the starts ran in, with the limits each applied.
    pub phases: Phases,
}

/// The two phases of a constrained run (see [`crate::optimize::constraints`]): every start
/// explores with loose tolerances and few iterations, then the best distinct starts are
/// polished with the run's own tolerances. A start that was not polished reports
/// `converged: false` when exploring stopped at its iteration limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Phases {
    /// Exploration: iterations per start, at most the run's `max_iters`.
    pub explore_max_iters: usize,
    /// Exploration: simplex-spread tolerance [-] (at least the run's).
    pub explore_x_tol: f64,
    /// Exploration: relative objective-spread tolerance [-] (at least the run's).
    pub explore_f_tol: f64,
    /// Polish: iterations per polished start, at most the run's `max_iters`.
    pub polish_max_iters: usize,
    /// The starts that were polished, in the order chosen (best first).
    pub polished: Vec<usize>,
}

/// The objective at one operating condition, at the baseline and at the optimum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionValue {
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Track spectrum name.
    pub track: String,
    /// Objective at the baseline [objective unit].
    pub baseline: f64,
    /// Objective at the optimum [objective unit].
    pub optimum: f64,
}

/// The result of [`crate::optimize::optimize()`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizeResult {
    /// The train as built.
    pub baseline: Suspension,
    /// The best design found (inside the box).
    pub optimum: Suspension,
    /// Objective at the baseline (unclipped, even when the box excludes it).
    pub baseline_objective: f64,
    /// Objective at the optimum.
    pub optimum_objective: f64,
    /// 100 · (baseline − optimum) / baseline [%] (positive = better).
    pub improvement_pct: f64,
    /// Every start, in start order (start 0 = the clipped baseline).
    pub starts: Vec<RunOutcome>,
    /// max − min of the starts' best objectives [objective unit], over the starts that found a
    /// finite one (a constrained start may find no feasible point; +∞ if none did).
    pub starts_spread: f64,
    /// True when the box excludes the baseline (start 0 was clipped into it).
    pub baseline_clipped: bool,
    /// Cost evaluations over all starts.
    pub evaluations: usize,
    /// How many evaluations were +∞.
    pub infinite_costs: usize,
    /// Convergence of the winning start: (evaluation number from 1, best objective so far).
    pub convergence: Vec<(usize, f64)>,
    /// Index of the winning start.
    pub best_start: usize,
    /// Bounds the optimum sits on ("k2z:lower", …).
    pub active_bounds: Vec<String>,
    /// ∂ln f/∂ln x_i at the optimum per chosen variable.
    pub sensitivities: Vec<(Var, f64)>,
    /// The objective at every operating condition.
    pub per_condition: Vec<ConditionValue>,
    /// The constrained report (None for an unconstrained problem).
    pub constrained: Option<ConstrainedReport>,
    /// Wall time of the optimisation itself [s] (not of preparing scenarios or writing files).
    pub wall_s: f64,
}

impl OptimizeResult {
    /// True when a constrained run found no feasible design: the starts' costs and histories
    /// are then SPEC §6's violation measure Σ max(0, −margin/|limit|)² of their least-violating
    /// searches, and `starts_spread` is theirs.
    pub fn least_violating(&self) -> bool {
        self.constrained.as_ref().is_some_and(|c| c.least_violating)
    }
}

/// Assembles an [`OptimizeResult`] from finished starts (also used by the constrained variant):
/// picks the winner (lowest cost, lowest index on ties), and computes the spread, the active
/// bounds, the sensitivities and the per-condition values.
pub fn finish_result(
    problem: &Problem,
    runs: Vec<RunOutcome>,
    baseline_clipped: bool,
    constrained: Option<ConstrainedReport>,
    wall_s: f64,
) -> OptimizeResult {
    let mut best_start = 0;
    for (i, r) in runs.iter().enumerate() {
        if r.best_cost < runs[best_start].best_cost {
            best_start = i;
        }
    }
    let best = &runs[best_start];
    let optimum = problem.space.reported_design(&best.best_y);
    let baseline = problem.space.baseline;
    let baseline_objective = problem.objective_value(&baseline);
    let optimum_objective = problem.objective_value(&optimum);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    // Over the starts that found a point (a constrained start may find no feasible one).
    for r in runs.iter().filter(|r| r.best_cost.is_finite()) {
        lo = lo.min(r.best_cost);
        hi = hi.max(r.best_cost);
    }
    let starts_spread = if hi >= lo { hi - lo } else { f64::INFINITY };
    let bv = problem.condition_values(&baseline);
    let ov = problem.condition_values(&optimum);
    let per_condition = problem
        .scenarios
        .iter()
        .zip(bv.iter().zip(&ov))
        .map(|(sc, (b, o))| ConditionValue {
            speed_kmh: sc.spec.speed * 3.6,
            track: sc.spec.spectrum.name(),
            baseline: *b,
            optimum: *o,
        })
        .collect();
    OptimizeResult {
        baseline,
        optimum,
        baseline_objective,
        optimum_objective,
        improvement_pct: 100.0 * (baseline_objective - optimum_objective) / baseline_objective,
        starts_spread,
        baseline_clipped,
        evaluations: runs.iter().map(|r| r.evaluations).sum(),
        infinite_costs: runs.iter().map(|r| r.infinite_costs).sum(),
        convergence: best.history.iter().enumerate().map(|(i, c)| (i + 1, *c)).collect(),
        best_start,
        active_bounds: active_bounds(&problem.space, &best.best_y),
        sensitivities: sensitivities(problem, &optimum),
        per_condition,
        constrained,
        wall_s,
        starts: runs,
    }
}
