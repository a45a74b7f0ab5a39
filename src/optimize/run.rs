//! The unconstrained multi-start driver [`optimize`]: every start with Nelder–Mead in parallel,
//! collected in start order; problems with constraints are handed to the constrained driver.

use crate::optimize::constrained::driver::optimize_constrained;
use crate::optimize::nelder_mead::nelder_mead;
use crate::optimize::problem::Problem;
use crate::optimize::result::{finish_result, OptimizeResult, RunOutcome};
use crate::optimize::starts::{start_points, OptimizeOptions};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Optimises a problem: every start (see [`start_points`]) with [`nelder_mead`] in parallel
/// (rayon, current thread pool; results collected in start order so the thread count never
/// changes the result), the best start wins (the lowest index on ties). `progress(done, total)`
/// is called as starts finish (from worker threads, in any order). Problems with constraints are
/// handed to [`optimize_constrained`].
pub fn optimize(problem: &Problem, opts: &OptimizeOptions, progress: &(dyn Fn(usize, usize) + Sync)) -> OptimizeResult {
    if problem.prepared_constraints().is_some() {
        return optimize_constrained(problem, opts, progress);
    }
    let t0 = std::time::Instant::now();
    let (starts_y, baseline_clipped) = start_points(&problem.space, opts);
    let total = starts_y.len();
    let done = AtomicUsize::new(0);
    let cost = |y: &[f64]| problem.log_cost(y);
    let runs: Vec<RunOutcome> = starts_y
        .par_iter()
        .map(|y0| {
            let r = nelder_mead(&cost, y0, &problem.space, opts);
            progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
            r
        })
        .collect();
    finish_result(problem, runs, baseline_clipped, None, t0.elapsed().as_secs_f64())
}
