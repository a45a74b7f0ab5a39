//! One optimisation problem ([`Problem`]): the design space, the objective at a body point on
//! one or more prepared scenarios (one design across operating conditions) aggregated by max or
//! mean, or on a deterministic time-domain run, plus its constraints, prepared once when they
//! are attached ([`Problem::with_constraints`]). Every value comes from
//! [`crate::evaluate::evaluate`] (or the time-domain `time_evaluate`) through the one mapping
//! [`Point::value_at`]. Also the sensitivities ∂ln f/∂ln x_i of SPEC §6.

use crate::comfort::iso::Weighting;
use crate::error::{Error, Result};
use crate::evaluate::{evaluate, Evaluation, Scenario};
use crate::model::Suspension;
use crate::optimize::constrained::constraint::Constraint;
use crate::optimize::constrained::prepared::PreparedConstraints;
use crate::optimize::objective::{time_points, Aggregate, Objective, Point};
use crate::optimize::space::{DesignSpace, Var};

/// One optimisation problem: the space, the objective at a point, the prepared scenarios (one
/// per operating condition) and how they are aggregated, plus any constraints.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The design space.
    pub space: DesignSpace,
    /// The comfort index minimised.
    pub objective: Objective,
    /// Where on the body.
    pub point: Point,
    /// One prepared scenario per operating condition (speed × track), prepared for the box.
    pub scenarios: Vec<Scenario>,
    /// How the per-condition values are combined.
    pub aggregate: Aggregate,
    /// The constraints, prepared for `scenarios` and the baseline (None: unconstrained); set
    /// by [`Problem::with_constraints`] only.
    constraints: Option<PreparedConstraints>,
    /// When set, the objective is taken from a deterministic time-domain run (fixed input and
    /// seed) instead of the frequency domain; `scenarios` then holds the one matching
    /// frequency-domain scenario, used for the reports' spectra and for constraints.
    pub time_domain: Option<crate::evaluate::time::TimeScenario>,
}

impl Problem {
    /// Builds an unconstrained problem, checking that there is at least one scenario and that
    /// every scenario's excited band reaches the objective's band.
    pub fn new(
        space: DesignSpace,
        objective: Objective,
        point: Point,
        scenarios: Vec<Scenario>,
        aggregate: Aggregate,
    ) -> Result<Problem> {
        if scenarios.is_empty() {
            return Err(Error::invalid("scenarios", "(none)", "at least one operating condition"));
        }
        for sc in &scenarios {
            objective.check_scenario(sc)?;
        }
        Ok(Problem { space, objective, point, scenarios, aggregate, constraints: None, time_domain: None })
    }

    /// The objective of one design: [`evaluate`] on every scenario, the index at the point,
    /// aggregated; +∞ when the result is not finite (never NaN).
    pub fn objective_value(&self, s: &Suspension) -> f64 {
        let v = if let Some(ts) = &self.time_domain {
            self.time_value(s, ts)
        } else if self.scenarios.len() == 1 {
            self.point.value(&self.objective, &evaluate(s, &self.scenarios[0]))
        } else {
            let vals: Vec<f64> =
                self.scenarios.iter().map(|sc| self.point.value(&self.objective, &evaluate(s, sc))).collect();
            self.aggregate.combine(&vals)
        };
        if v.is_finite() {
            v
        } else {
            f64::INFINITY
        }
    }

    /// Uses a time-domain run for the objective (one operating condition only; `wz`,
    /// `wz-seed`, `a-rms` or `iso2631` with Wk).
    pub fn with_time_domain(mut self, ts: crate::evaluate::time::TimeScenario) -> Result<Problem> {
        if self.scenarios.len() != 1 {
            return Err(Error::invalid(
                "operating conditions",
                self.scenarios.len(),
                "exactly one speed and track for a time-domain objective",
            ));
        }
        if matches!(self.objective, Objective::Iso2631(Weighting::Wb) | Objective::Iso2631(Weighting::Wd)) {
            return Err(Error::invalid(
                "objective",
                self.objective.label(),
                "wz, wz-seed, a-rms or iso2631 with Wk in the time domain",
            ));
        }
        self.time_domain = Some(ts);
        Ok(self)
    }

    /// Attaches constraints (SPEC §6), prepared here once for the problem's scenarios and
    /// baseline: the extended-band scenarios of the stroke and wheel-load constraints, the
    /// resolved limits. An empty list leaves the problem unconstrained. `Err` when they cannot
    /// be prepared (a tabulated spectrum that does not cover the extended band, a relative
    /// limit whose baseline value cannot be evaluated); never a silent fallback.
    pub fn with_constraints(mut self, constraints: Vec<Constraint>) -> Result<Problem> {
        self.constraints = if constraints.is_empty() {
            None
        } else {
            Some(PreparedConstraints::new(&self.scenarios, &self.space.baseline, &constraints)?)
        };
        Ok(self)
    }

    /// The constraints (empty for an unconstrained problem), in the order given.
    pub fn constraints(&self) -> &[Constraint] {
        self.constraints.as_ref().map_or(&[], |p| p.constraints.as_slice())
    }

    /// The prepared constraints (None for an unconstrained problem).
    pub fn prepared_constraints(&self) -> Option<&PreparedConstraints> {
        self.constraints.as_ref()
    }

    /// Which domain the objective is computed in, in words (for reports).
    pub fn domain_description(&self) -> String {
        match &self.time_domain {
            Some(ts) => ts.describe(),
            None => "frequency domain: one-sided response PSDs integrated over the excited band".to_string(),
        }
    }

    fn time_value(&self, s: &Suspension, ts: &crate::evaluate::time::TimeScenario) -> f64 {
        let e = crate::evaluate::time::time_evaluate(s, ts);
        self.point.value_at(&self.objective, &time_points(&e))
    }

    /// The objective per condition (same order as `scenarios`), +∞ where not finite.
    pub fn condition_values(&self, s: &Suspension) -> Vec<f64> {
        if self.time_domain.is_some() {
            return vec![self.objective_value(s)];
        }
        self.scenarios
            .iter()
            .map(|sc| {
                let v = self.point.value(&self.objective, &evaluate(s, sc));
                if v.is_finite() {
                    v
                } else {
                    f64::INFINITY
                }
            })
            .collect()
    }

    /// The full evaluation of a design on every scenario (same order as `scenarios`).
    pub fn evaluations_of(&self, s: &Suspension) -> Vec<Evaluation> {
        self.scenarios.iter().map(|sc| evaluate(s, sc)).collect()
    }

    /// Bad input that shows only in the numbers: `Err` when an output of design `s` (the
    /// `what`: "baseline", "optimum") is not finite on some condition, or its objective is not
    /// — a parameter or a spectrum beyond the model's numerical range. The message names the
    /// output, its value and the condition, so no report presents inf or NaN as a result.
    pub fn check_finite(&self, s: &Suspension, what: &str) -> Result<()> {
        let beyond = "an input (vehicle parameter, speed or track spectrum) lies beyond the model's numerical range";
        for (sc, e) in self.scenarios.iter().zip(self.evaluations_of(s)) {
            if let Some((name, x)) = e.first_non_finite() {
                return Err(Error::Unsupported(format!(
                    "the {what}'s {name} is {x} at {} km/h on {}: not finite; {beyond}",
                    crate::util::round_sig(sc.spec.speed * 3.6, 12),
                    sc.spec.spectrum.name()
                )));
            }
        }
        if !self.objective_value(s).is_finite() {
            return Err(Error::Unsupported(format!(
                "the {what}'s objective {} is not finite; {beyond}",
                self.objective.label()
            )));
        }
        Ok(())
    }

    /// The objective as a function of the log coordinates (clipped into the box).
    pub fn log_cost(&self, y: &[f64]) -> f64 {
        self.objective_value(&self.space.design(y))
    }
}

/// Log step of the central differences (SPEC §6).
pub const FD_STEP: f64 = 1e-4;

/// Sensitivities ∂ln f/∂ln x_i of the problem's objective at `s`, for each chosen variable, by
/// central differences with step [`FD_STEP`] in the log variables (SPEC §6); the differences
/// may step just outside the box (the model is valid there). NaN when f is not finite and > 0.
pub fn sensitivities(problem: &Problem, s: &Suspension) -> Vec<(Var, f64)> {
    let y = problem.space.to_log(s);
    problem
        .space
        .vars
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let mut yp = y.clone();
            let mut ym = y.clone();
            yp[i] += FD_STEP;
            ym[i] -= FD_STEP;
            let fp = problem.objective_value(&problem.space.design_unclipped(&yp));
            let fm = problem.objective_value(&problem.space.design_unclipped(&ym));
            let d = if fp.is_finite() && fm.is_finite() && fp > 0.0 && fm > 0.0 {
                (fp.ln() - fm.ln()) / (2.0 * FD_STEP)
            } else {
                f64::NAN
            };
            (v, d)
        })
        .collect()
}
