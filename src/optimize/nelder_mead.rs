//! Nelder–Mead in bounded log space (SPEC §6), as an argmin [`Solver`] that owns its simplex.
//!
//! Nelder–Mead has no bounds, so it works in unconstrained coordinates u with the log
//! coordinate y = ln LO + (ln HI − ln LO)(1 − cos u)/2 (the transformation of D'Errico's
//! `fminsearchbnd`): every proposal maps into the box, the map is smooth, and an optimum on a
//! bound becomes an ordinary smooth minimum at u = 0 or π, which the simplex reaches to
//! round-off. (Clipping with a penalty was tried first: the simplex then crawls along the bound
//! faces and the starts disagree by several per cent.)
//!
//! [`BoundedNelderMead`] is the method of argmin 0.11's `NelderMead` step for step — the same
//! coefficients (reflection 1, expansion 2, contraction 0.5, shrink 0.5), the same order of
//! operations and evaluations, the same elementwise arithmetic and the same stable sort — so its
//! iterates are bit for bit argmin's; it keeps the simplex itself, so SPEC §6's termination can
//! be measured on it: simplex spread ≤ `x_tol` in the scaled log variables **and** objective
//! spread ≤ `f_tol` relative. It runs through argmin's `Executor` (iteration budget, state). A
//! converged run is restarted from its best point with a fresh simplex until a restart gains no
//! more than `f_tol` (the usual remedy for a simplex that collapses early), within the same
//! iteration budget. The best point ever evaluated is returned. A design that cannot be
//! evaluated costs +∞, never NaN (STYLE.md habit 7), and is counted.

use crate::optimize::result::RunOutcome;
use crate::optimize::space::DesignSpace;
use crate::optimize::starts::OptimizeOptions;
use argmin::core::{
    CostFunction, Executor, IterState, Problem as ArgminProblem, Solver, State, TerminationReason, TerminationStatus,
    KV,
};
use std::cell::RefCell;

/// The cost the solver sees: the user's cost at the box point `map(u)` of the unconstrained
/// coordinates `u` (see [`nelder_mead`]); records the best point, the history and the +∞ count.
struct BoxedCost<'a> {
    cost: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    llo: Vec<f64>,
    width: Vec<f64>,
    rec: RefCell<Record>,
}

#[derive(Default)]
struct Record {
    best_y: Vec<f64>,
    best: f64,
    history: Vec<f64>,
    infinite: usize,
}

impl BoxedCost<'_> {
    fn eval(&self, u: &[f64]) -> f64 {
        // y = ln LO + w (1 − cos u)/2; on the stack for up to four variables (every valid
        // design space), since this runs once per evaluation.
        let map = |i: usize, v: f64| self.llo[i] + self.width[i] * 0.5 * (1.0 - v.cos());
        let mut buf = [0.0f64; 4];
        let heap: Vec<f64>;
        let y: &[f64] = if u.len() <= 4 {
            for (i, v) in u.iter().enumerate() {
                buf[i] = map(i, *v);
            }
            &buf[..u.len()]
        } else {
            heap = u.iter().enumerate().map(|(i, v)| map(i, *v)).collect();
            &heap
        };
        let raw = (self.cost)(y);
        let c = if raw.is_nan() { f64::INFINITY } else { raw };
        let mut r = self.rec.borrow_mut();
        if c == f64::INFINITY {
            r.infinite += 1;
        }
        if r.history.is_empty() || c < r.best {
            r.best = c;
            r.best_y.clear();
            r.best_y.extend_from_slice(y);
        }
        let best = r.best;
        r.history.push(best);
        c
    }
}

impl CostFunction for BoxedCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        Ok(self.eval(u))
    }
}

type NmState = IterState<Vec<f64>, (), (), (), (), f64>;

/// Reflection coefficient (argmin's default α).
const ALPHA: f64 = 1.0;
/// Expansion coefficient (argmin's default γ).
const GAMMA: f64 = 2.0;
/// Contraction coefficient (argmin's default ρ).
const RHO: f64 = 0.5;
/// Shrink coefficient (argmin's default σ).
const SIGMA: f64 = 0.5;

/// Nelder–Mead on the unconstrained coordinates u with SPEC §6's termination; the simplex
/// (vertices with their costs, sorted best first) is its own state.
pub struct BoundedNelderMead {
    /// The vertices and their costs (NaN until `init` evaluates them), best first after `init`.
    simplex: Vec<(Vec<f64>, f64)>,
    /// Scratch: the centroid of all vertices but the worst.
    centroid: Vec<f64>,
    /// Scratch: the reflected point.
    reflected: Vec<f64>,
    /// Scratch: the expanded or contracted point.
    trial: Vec<f64>,
    x_tol: f64,
    f_tol: f64,
    converged: bool,
}

/// `out[j] = a[j] + (b[j] − c[j]) · f`, elementwise in argmin-math's order of operations
/// (`a.add(&b.sub(c).mul(&f))`).
fn affine(out: &mut [f64], a: &[f64], b: &[f64], c: &[f64], f: f64) {
    for (j, o) in out.iter_mut().enumerate() {
        *o = a[j] + (b[j] - c[j]) * f;
    }
}

impl BoundedNelderMead {
    /// A solver from the initial simplex (n + 1 vertices of n coordinates) with SPEC §6's
    /// tolerances: simplex spread `x_tol` in the scaled log variables, relative objective
    /// spread `f_tol`.
    pub fn new(vertices: Vec<Vec<f64>>, x_tol: f64, f_tol: f64) -> Self {
        let n = vertices.first().map_or(0, Vec::len);
        BoundedNelderMead {
            simplex: vertices.into_iter().map(|v| (v, f64::NAN)).collect(),
            centroid: vec![0.0; n],
            reflected: vec![0.0; n],
            trial: vec![0.0; n],
            x_tol,
            f_tol,
            converged: false,
        }
    }

    /// True once SPEC §6's termination was met.
    pub fn converged(&self) -> bool {
        self.converged
    }

    /// The vertices and their costs, best first.
    pub fn simplex(&self) -> &[(Vec<f64>, f64)] {
        &self.simplex
    }

    fn sort(&mut self) {
        // argmin's `sort_param_vecs`: stable, NaN compares equal (costs are never NaN here).
        self.simplex.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal));
    }

    /// The centroid of every vertex but the worst: the running sum from the best vertex, then
    /// times 1/n (argmin's `calculate_centroid`).
    fn update_centroid(&mut self) {
        let m = self.simplex.len() - 1;
        self.centroid.copy_from_slice(&self.simplex[0].0);
        for (v, _) in &self.simplex[1..m] {
            for (c, x) in self.centroid.iter_mut().zip(v) {
                *c += *x;
            }
        }
        let scale = 1.0 / (m as f64);
        for c in &mut self.centroid {
            *c *= scale;
        }
    }

    /// Replaces the worst vertex by the scratch point `which` (true: the reflected one).
    fn replace_worst(&mut self, reflected: bool, cost: f64) {
        let last = self.simplex.len() - 1;
        let src = if reflected { &mut self.reflected } else { &mut self.trial };
        std::mem::swap(&mut self.simplex[last].0, src);
        self.simplex[last].1 = cost;
    }

    /// Shrinks every vertex but the best towards it, evaluating each in order.
    fn shrink<O: CostFunction<Param = Vec<f64>, Output = f64>>(
        &mut self,
        problem: &mut ArgminProblem<O>,
    ) -> std::result::Result<(), argmin::core::Error> {
        let (best, rest) = self.simplex.split_first_mut().expect("a simplex has vertices");
        for (p, c) in rest {
            for (j, x) in p.iter_mut().enumerate() {
                *x = best.0[j] + (*x - best.0[j]) * SIGMA;
            }
            *c = problem.cost(p)?;
        }
        Ok(())
    }

    /// SPEC §6's test on the simplex: objective spread first (cheap), then the simplex spread
    /// in the scaled log variables.
    fn spread_ok(&self) -> bool {
        let best_c = self.simplex[0].1;
        let fmax = self.simplex.iter().map(|v| v.1).fold(f64::NEG_INFINITY, f64::max);
        if !(best_c.is_finite() && fmax.is_finite()) || fmax - best_c > self.f_tol * best_c.abs().max(f64::MIN_POSITIVE)
        {
            return false;
        }
        // Scaled log coordinate (y − ln LO)/w = (1 − cos u)/2.
        let to_scaled = |u: &[f64]| -> Vec<f64> { u.iter().map(|v| 0.5 * (1.0 - v.cos())).collect() };
        let best = to_scaled(&self.simplex[0].0);
        self.simplex.iter().skip(1).all(|(u, _)| {
            to_scaled(u).iter().zip(&best).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt() <= self.x_tol
        })
    }
}

impl<O: CostFunction<Param = Vec<f64>, Output = f64>> Solver<O, NmState> for BoundedNelderMead {
    fn name(&self) -> &str {
        "Nelder-Mead in bounded log space"
    }

    fn init(
        &mut self,
        problem: &mut ArgminProblem<O>,
        state: NmState,
    ) -> std::result::Result<(NmState, Option<KV>), argmin::core::Error> {
        for (p, c) in &mut self.simplex {
            *c = problem.cost(p)?;
        }
        self.sort();
        Ok((state.param(self.simplex[0].0.clone()).cost(self.simplex[0].1), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut ArgminProblem<O>,
        state: NmState,
    ) -> std::result::Result<(NmState, Option<KV>), argmin::core::Error> {
        let n = self.simplex.len();
        self.update_centroid();
        let best = self.simplex[0].1;
        let worst = self.simplex[n - 1].1;
        let second_worst = self.simplex[n - 2].1;
        affine(&mut self.reflected, &self.centroid, &self.centroid, &self.simplex[n - 1].0, ALPHA);
        let xr = problem.cost(&self.reflected)?;
        if xr < second_worst && xr >= best {
            self.replace_worst(true, xr);
        } else if xr < best {
            // Expansion: the expanded point only when strictly better than the reflected one.
            affine(&mut self.trial, &self.centroid, &self.reflected, &self.centroid, GAMMA);
            let xe = problem.cost(&self.trial)?;
            if xe < xr {
                self.replace_worst(false, xe);
            } else {
                self.replace_worst(true, xr);
            }
        } else if xr >= second_worst {
            if xr < worst {
                // Outside contraction.
                affine(&mut self.trial, &self.centroid, &self.reflected, &self.centroid, RHO);
                let xc = problem.cost(&self.trial)?;
                if xc <= xr {
                    self.replace_worst(false, xc);
                } else {
                    self.shrink(problem)?;
                }
            } else {
                // Inside contraction.
                affine(&mut self.trial, &self.centroid, &self.simplex[n - 1].0, &self.centroid, RHO);
                let xc = problem.cost(&self.trial)?;
                if xc < worst {
                    self.replace_worst(false, xc);
                } else {
                    self.shrink(problem)?;
                }
            }
        } else {
            // Only reachable with NaN costs, which the cost never returns.
            return Err(argmin::core::Error::msg("Nelder-Mead: a NaN cost in the simplex"));
        }
        self.sort();
        Ok((state.param(self.simplex[0].0.clone()).cost(self.simplex[0].1), None))
    }

    fn terminate(&mut self, _state: &NmState) -> TerminationStatus {
        if self.spread_ok() {
            self.converged = true;
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

/// Initial step of the simplex along each unconstrained coordinate u [rad]: 0.25 rad moves a
/// mid-box point by 12 % of the log width.
const INITIAL_STEP: f64 = 0.25;

/// Largest number of Nelder–Mead runs per start (the first plus restarts).
const MAX_RESTARTS: usize = 5;

/// Nelder–Mead on `cost` over the log box of `space`, from `y0` (clipped into the box).
///
/// `cost` takes log coordinates (always inside the box; NaN is counted and treated as +∞). The
/// search runs in the unconstrained coordinates u of the module docs; the initial simplex is
/// u₀ plus a step of 0.25 rad along each coordinate (towards the middle of the box).
/// Termination: SPEC §6 (`opts.x_tol`, `opts.f_tol` in the scaled log variables, at most
/// `opts.max_iters` iterations in all), with restarts from the best point while they gain more
/// than `f_tol`. Returns the best point ever evaluated, which lies in the box.
pub fn nelder_mead(
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
    y0: &[f64],
    space: &DesignSpace,
    opts: &OptimizeOptions,
) -> RunOutcome {
    let (llo, _) = space.log_bounds();
    let width = space.log_widths();
    let y0 = space.clip_log(y0);
    let n = y0.len();
    let mut boxed = BoxedCost { cost, llo: llo.clone(), width: width.clone(), rec: RefCell::new(Record::default()) };
    // u of a box point: the inverse of the map on [0, π].
    let to_u = |y: &[f64]| -> Vec<f64> {
        y.iter().enumerate().map(|(i, &v)| (1.0 - 2.0 * (v - llo[i]) / width[i]).clamp(-1.0, 1.0).acos()).collect()
    };
    let mut start = to_u(&y0);
    let mut iterations = 0usize;
    let mut converged = false;
    let mut previous = f64::INFINITY;
    for restart in 0..MAX_RESTARTS {
        let mut simplex = vec![start.clone()];
        for i in 0..n {
            let mut v = start.clone();
            v[i] += if v[i] <= std::f64::consts::FRAC_PI_2 { INITIAL_STEP } else { -INITIAL_STEP };
            simplex.push(v);
        }
        let solver = BoundedNelderMead::new(simplex, opts.x_tol, opts.f_tol);
        let budget = (opts.max_iters - iterations) as u64;
        let run = Executor::new(boxed, solver).configure(|s| s.max_iters(budget)).timer(false).run();
        let r = match run {
            Ok(r) => r,
            // Not reachable: the cost never fails and never returns NaN. Reported as a
            // non-converged start with nothing evaluated.
            Err(_) => {
                return RunOutcome {
                    best_y: y0,
                    best_cost: f64::INFINITY,
                    evaluations: 0,
                    infinite_costs: 0,
                    iterations,
                    converged: false,
                    history: Vec::new(),
                }
            }
        };
        iterations += r.state.get_iter() as usize;
        converged = r.solver.converged();
        boxed = r.problem.problem.expect("argmin returns the problem");
        let best = {
            let rec = boxed.rec.borrow();
            start = to_u(&rec.best_y);
            rec.best
        };
        let improved = restart == 0 || previous - best > opts.f_tol * best.abs();
        previous = best;
        if !converged || !improved || iterations >= opts.max_iters || !best.is_finite() {
            break;
        }
    }
    let r = boxed.rec.into_inner();
    RunOutcome {
        best_y: r.best_y,
        best_cost: r.best,
        evaluations: r.history.len(),
        infinite_costs: r.infinite,
        iterations,
        converged,
        history: r.history,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Suspension;
    use crate::optimize::space::{active_bounds, Var};
    use argmin::solver::neldermead::NelderMead;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;

    fn space2() -> DesignSpace {
        let b = Suspension { k1z: 1.0, c1z: 2.0, k2z: 3.0, c2z: 4.0, c2r: None };
        DesignSpace::relative(b, vec![Var::C1z, Var::C2z], 0.5, 2.0).unwrap()
    }

    /// A cost that records every point it is asked for, bit for bit.
    struct Recorded<F: Fn(&[f64]) -> f64> {
        f: F,
        log: Mutex<Vec<(Vec<u64>, u64)>>,
    }

    impl<F: Fn(&[f64]) -> f64> CostFunction for Recorded<F> {
        type Param = Vec<f64>;
        type Output = f64;
        fn cost(&self, p: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
            let c = (self.f)(p);
            self.log.lock().unwrap().push((p.iter().map(|v| v.to_bits()).collect(), c.to_bits()));
            Ok(c)
        }
    }

    /// Every point evaluated by argmin 0.11's own `NelderMead` and by [`BoundedNelderMead`]
    /// from the same simplex for `iters` iterations (neither may stop early: argmin's
    /// standard-deviation tolerance 0 is never undercut, and a negative objective-spread
    /// tolerance is never met).
    fn both(f: fn(&[f64]) -> f64, simplex: Vec<Vec<f64>>, iters: u64) -> [Vec<(Vec<u64>, u64)>; 2] {
        let theirs = Recorded { f, log: Mutex::new(Vec::new()) };
        let nm = NelderMead::new(simplex.clone()).with_sd_tolerance(0.0).unwrap();
        let r = Executor::new(theirs, nm).configure(|s| s.max_iters(iters)).run().unwrap();
        let theirs = r.problem.problem.unwrap().log.into_inner().unwrap();
        let ours = Recorded { f, log: Mutex::new(Vec::new()) };
        let r = Executor::new(ours, BoundedNelderMead::new(simplex, 0.0, -1.0))
            .configure(|s| s.max_iters(iters))
            .run()
            .unwrap();
        assert_eq!(r.state.get_iter(), iters);
        let ours = r.problem.problem.unwrap().log.into_inner().unwrap();
        [theirs, ours]
    }

    #[test]
    fn iterates_are_argmins_nelder_mead_bit_for_bit() {
        // Reference: argmin 0.11's NelderMead itself (the implementation this solver
        // reproduces), on costs that exercise every step: a rotated quadratic valley
        // (reflections, expansions, contractions), Rosenbrock's function, and a non-smooth
        // cost with plateaus (ties, inside contractions and shrinks).
        let quad: fn(&[f64]) -> f64 =
            |x| (x[0] - 0.3).powi(2) + 10.0 * (x[0] + x[1] - 1.0).powi(2) + 0.5 * x[2].powi(2);
        let rosen: fn(&[f64]) -> f64 = |x| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let rough: fn(&[f64]) -> f64 = |x| (x[0].abs() * 4.0).floor() + (x[1] - 0.2).abs() + x[2].abs().sqrt();
        let s3 = vec![vec![1.0, 2.0, -1.0], vec![1.25, 2.0, -1.0], vec![1.0, 2.25, -1.0], vec![1.0, 2.0, -0.75]];
        let s2 = vec![vec![-1.2, 1.0], vec![-0.95, 1.0], vec![-1.2, 1.25]];
        for (f, s) in [(quad, s3.clone()), (rosen, s2), (rough, s3)] {
            let [theirs, ours] = both(f, s, 300);
            assert!(theirs.len() > 300, "{} evaluations", theirs.len());
            assert_eq!(theirs, ours);
        }
    }

    #[test]
    fn nelder_mead_finds_interior_and_bound_minima_of_a_quadratic() {
        // Closed form: min of (y0 − a)² + (y1 − b)² over a box is the projection of (a, b).
        let s = space2();
        let (llo, lhi) = s.log_bounds();
        let target = [(2.0f64 * 1.2).ln(), (4.0f64 * 3.0).ln()]; // c2z target outside (above 2x)
        let calls = AtomicUsize::new(0);
        let cost = |y: &[f64]| {
            calls.fetch_add(1, Ordering::SeqCst);
            (y[0] - target[0]).powi(2) + (y[1] - target[1]).powi(2) + 1.0
        };
        let r = nelder_mead(&cost, &s.to_log(&s.baseline), &s, &OptimizeOptions::default());
        assert!(r.converged);
        assert!((r.best_y[0] - target[0]).abs() < 1e-5, "{:?}", r.best_y);
        assert!(r.best_y[1] <= lhi[1] && r.best_y[1] >= llo[1]);
        assert_eq!(active_bounds(&s, &r.best_y), vec!["c2z:upper".to_string()]);
        // The evaluations reported are the calls the cost saw (counted here).
        assert_eq!(r.evaluations, calls.load(Ordering::SeqCst));
        assert_eq!(r.history.len(), r.evaluations);
        assert_eq!(r.infinite_costs, 0);
    }

    #[test]
    fn infinite_costs_are_counted_not_nan() {
        // A cost that is NaN on half the box: the optimiser must still end at a finite point,
        // and every NaN call (counted here) is reported as a +∞ cost.
        let s = space2();
        let nans = AtomicUsize::new(0);
        let cost = |y: &[f64]| {
            if y[0] > 2.0f64.ln() {
                nans.fetch_add(1, Ordering::SeqCst);
                f64::NAN
            } else {
                (y[0] - 0.5).powi(2) + (y[1] - 1.5).powi(2)
            }
        };
        let r = nelder_mead(&cost, &s.to_log(&s.baseline), &s, &OptimizeOptions::default());
        assert!(r.best_cost.is_finite());
        assert!(r.infinite_costs > 0);
        assert_eq!(r.infinite_costs, nans.load(Ordering::SeqCst));
    }
}
