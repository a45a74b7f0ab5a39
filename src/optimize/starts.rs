//! The multi-start settings ([`OptimizeOptions`]: starts, seed and SPEC §6's termination) and
//! the start points: the baseline clipped into the box plus seeded points uniform in the log
//! box.

use crate::error::{Error, Result};
use crate::optimize::space::DesignSpace;
use serde::Serialize;

/// Optimiser settings (defaults: SPEC §6 termination, 8 starts, seed 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimizeOptions {
    /// Number of starts: the baseline plus `starts − 1` seeded points (default 8).
    pub starts: usize,
    /// Seed of the start points (same seed → same result, whatever the thread count).
    pub seed: u64,
    /// Largest number of Nelder–Mead iterations per start (default 2000).
    pub max_iters: usize,
    /// Simplex spread at convergence, in the scaled log variables [-] (default 1e-6).
    pub x_tol: f64,
    /// Objective spread over the simplex at convergence, relative to |best| [-] (default 1e-10).
    pub f_tol: f64,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions { starts: 8, seed: 0, max_iters: 2000, x_tol: 1e-6, f_tol: 1e-10 }
    }
}

impl OptimizeOptions {
    /// Checks starts ≥ 1, max_iters ≥ 1 and finite tolerances > 0.
    pub fn validated(self) -> Result<Self> {
        if self.starts < 1 {
            return Err(Error::invalid("--starts", self.starts, "at least 1"));
        }
        if self.max_iters < 1 {
            return Err(Error::invalid("max_iters", self.max_iters, "at least 1"));
        }
        crate::error::require_positive("x_tol", self.x_tol)?;
        crate::error::require_positive("f_tol", self.f_tol)?;
        Ok(self)
    }
}

/// The start points in log coordinates: the baseline clipped into the box, then
/// `opts.starts − 1` points uniform in the log box from `opts.seed`. The flag is true when the
/// box excludes the baseline (it was clipped).
pub fn start_points(space: &DesignSpace, opts: &OptimizeOptions) -> (Vec<Vec<f64>>, bool) {
    let yb = space.to_log(&space.baseline);
    let yc = space.clip_log(&yb);
    let clipped = yb.iter().zip(&yc).any(|(a, b)| (a - b).abs() > 0.0);
    let (llo, lhi) = space.log_bounds();
    let mut rng = crate::rng::SplitMix64::new(opts.seed ^ 0x7269_6465_6F70_7431);
    let mut out = vec![yc];
    for _ in 1..opts.starts.max(1) {
        out.push((0..space.dim()).map(|i| llo[i] + (lhi[i] - llo[i]) * rng.next_f64()).collect());
    }
    (out, clipped)
}
/// The optimiser flags shared by `optimize` and `table` (`--bounds LO,HI`, `--starts`,
/// `--seed`, `--jobs`, `--constrain`, `--constrained`), checked once: the options and the
/// constraints (empty when unconstrained).
pub fn optimizer_settings(
    bounds: Option<&[f64]>,
    starts: usize,
    seed: u64,
    jobs: Option<usize>,
    constrain: &[String],
    constrained: bool,
) -> Result<(OptimizeOptions, Vec<crate::optimize::constrained::constraint::Constraint>)> {
    if let Some(b) = bounds {
        if b.len() != 2 {
            return Err(Error::Unsupported(format!(
                "--bounds needs two numbers LO,HI (multiples of the baseline), got {}",
                b.len()
            )));
        }
        let (lo, hi) = (b[0], b[1]);
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
            return Err(Error::invalid("--bounds", format!("{lo},{hi}"), "0 < LO < HI (multiples of the baseline)"));
        }
        crate::limits::box_factors("--bounds", lo, hi)?;
    }
    if starts < 1 {
        return Err(Error::invalid("--starts", 0, "at least 1"));
    }
    crate::limits::jobs(jobs)?;
    let options = OptimizeOptions { starts, seed, ..OptimizeOptions::default() }.validated()?;
    let constraints = if constrain.is_empty() && !constrained {
        Vec::new()
    } else {
        crate::optimize::constrained::constraint::parse_constraints(constrain, constrained)?
    };
    Ok((options, constraints))
}
