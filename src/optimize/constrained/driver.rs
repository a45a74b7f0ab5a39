//! The constrained optimiser of SPEC §6: [`optimize_constrained`] and [`run_prepared`] (the
//! exploration of every start with loose tolerances, the polish of the best two distinct
//! starts), the Lagrange multipliers of the original problem ([`multipliers`], by NNLS), the
//! least-violating design when nothing in the box is feasible, and the low-bounce flag.

use super::nnls::nnls;
use super::prepared::{violation_measure, PreparedConstraints};
use super::projector::{run_start, Counters, ProjectionSettings, Projector, StartResult};
use crate::model::Suspension;
use crate::optimize::nelder_mead::nelder_mead;
use crate::optimize::problem::{Problem, FD_STEP};
use crate::optimize::result::{finish_result, ConstrainedReport, ConstraintRow, OptimizeResult, Phases, RunOutcome};
use crate::optimize::space::{active_bounds, ACTIVE_BOUND_TOL};
use crate::optimize::starts::{start_points, OptimizeOptions};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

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

/// The constrained optimisation of SPEC §6 for the problem's constraints (see
/// [`Problem::with_constraints`]; what [`crate::optimize::optimize`] delegates to when there are
/// constraints; a problem without constraints runs the same machinery with none).
///
/// Starts (see [`start_points`]) run projected Nelder–Mead in parallel: a proposal that
/// violates a constraint is mapped by the projection QP (clarabel) onto the linearisation of
/// the feasible set at the proposal (Jacobian by forward differences, in parallel), re-linearised
/// at each iterate until the true constraints hold; Nelder–Mead sees the objective there plus
/// the squared scaled distance to the proposal. Only points that meet the true nonlinear
/// constraints are ever recorded, so infeasible points never win. The best feasible start is
/// then polished with the user's tolerances. With no feasible point in the box the result is
/// the least-violating design (`feasible: false`, the conflicting constraints named).
pub fn optimize_constrained(
    problem: &Problem,
    opts: &OptimizeOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> OptimizeResult {
    let t0 = std::time::Instant::now();
    match problem.prepared_constraints() {
        Some(prepared) => run_prepared(problem, prepared, opts, progress, &ProjectionSettings::default(), t0).0,
        None => {
            let none = PreparedConstraints::none(&problem.scenarios[0].vehicle);
            run_prepared(problem, &none, opts, progress, &ProjectionSettings::default(), t0).0
        }
    }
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
    let mut baseline_only = false;
    if results.iter().all(|r| r.best.is_none()) {
        // The baseline meets "no worse than the baseline" limits exactly, but the search
        // evaluates it rebuilt from its logarithms, which misses them by round-off (about
        // 1e-17), so a box whose only feasible design is the baseline recorded none. Start 0
        // (the baseline, when the box holds it) is then the optimum if the baseline itself
        // meets every constraint.
        let y0 = &starts[0];
        let d0 = space.reported_design(y0);
        if prepared.h(&prepared.values(&d0)).iter().all(|&v| v <= 0.0) {
            let f = problem.objective_value(&d0);
            let r = &mut results[0];
            r.best = Some((f, y0.clone()));
            r.run.best_cost = f;
            r.run.best_y = y0.clone();
            // Evaluated first, it was the best feasible point from the first evaluation on.
            r.run.history.iter_mut().for_each(|h| *h = h.min(f));
            baseline_only = true;
        }
    }
    let feasible = results.iter().any(|r| r.best.is_some());
    let mut runs: Vec<RunOutcome> = results.into_iter().map(|r| r.run).collect();
    let mut conflicting = Vec::new();
    let mut start_objectives = Vec::new();
    if !feasible {
        // Nothing feasible found: the least-violating design (SPEC §6).
        // Each start's outcome is then its least-violating search: its best point, the
        // violation measure as its cost and history (the feasible search's was +inf
        // throughout), its evaluations and iterations added to the feasible search's.
        let lv = least_violating(problem, prepared, &starts, opts);
        let mut win = 0;
        for (i, r) in lv.iter().enumerate() {
            if r.best_cost < lv[win].best_cost {
                win = i;
            }
        }
        for (run, l) in runs.iter_mut().zip(&lv) {
            run.best_y = l.best_y.clone();
            run.best_cost = l.best_cost;
            run.history = l.history.clone();
            run.evaluations += l.evaluations;
            run.infinite_costs += l.infinite_costs;
            run.iterations += l.iterations;
            run.converged = l.converged;
        }
        start_objectives = lv.iter().map(|l| problem.objective_value(&space.design(&l.best_y))).collect();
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
    let opt_values = prepared.values(&result.optimum);
    let margins = prepared.margins(&opt_values);
    let feasible_now = feasible && prepared.h(&opt_values).iter().all(|&v| v <= 0.0);
    let mus = if feasible_now { multipliers(problem, prepared, &y_opt) } else { vec![None; margins.len()] };
    let rows = prepared
        .constraints
        .iter()
        .enumerate()
        .map(|(i, c)| ConstraintRow {
            name: c.name(),
            unit: c.kind.unit(),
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
        least_violating: !feasible,
        start_objectives,
        only_baseline_feasible: baseline_only,
        qp_steps: counters.qp_steps,
        qp_fallbacks: counters.qp_fallbacks,
        infeasible_candidates: counters.infeasible,
        conflicting,
        low_bounce_flag: low_bounce_flag(problem, &result.optimum),
        phases: Phases {
            explore_max_iters: explore.max_iters,
            explore_x_tol: explore.x_tol,
            explore_f_tol: explore.f_tol,
            polish_max_iters: polish.max_iters,
            polished: chosen,
        },
    });
    result.wall_s = t0.elapsed().as_secs_f64();
    let stats = ConstrainedStats {
        clarabel_solves: counters.clarabel_solves,
        jacobians: counters.jacobians,
        constraint_evaluations: counters.constraint_evaluations,
    };
    (result, stats)
}
