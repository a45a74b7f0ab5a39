//! Constraint evaluation (SPEC §6): the extended wavelength band the stroke and wheel-load
//! constraints are evaluated on, [`PreparedConstraints`] (the extended scenarios, resolved limits
//! and baseline values, prepared once per problem), the normalised violations and the
//! least-violating measure.

use super::constraint::{Constraint, ConstraintKind};
use crate::error::{Error, Result};
use crate::evaluate::Scenario;
use crate::excitation::spectrum::WavelengthBand;
use crate::model::Suspension;

/// Shortest λ_max of the band the stroke and wheel-load constraints are evaluated on [m]
/// (SPEC §6: λ ∈ [λ_min, max(λ_max, 300 m)]).
pub const EXTENDED_LAMBDA_MAX_M: f64 = 300.0;

/// The longest wavelength of the extended band of `sc` [m]: max(λ_max, 300 m) (SPEC §6).
pub fn extended_max_m(sc: &Scenario) -> f64 {
    sc.spec.band.max_m.max(EXTENDED_LAMBDA_MAX_M)
}

/// The extended scenario of SPEC §6 for one problem scenario: the same spectrum, speed and
/// box over λ ∈ [λ_min, max(λ_max, 300 m)], prepared once. Fails only when a tabulated spectrum
/// does not cover the extended band.
pub fn extended_scenario(sc: &Scenario) -> Result<Scenario> {
    let max_m = extended_max_m(sc);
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
    /// The extended scenario of each operating condition (empty when only `body_bounce_hz` is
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
    /// Prepares `constraints` for a problem's scenarios (one per operating condition) and its
    /// baseline design (the train as built, even when the box excludes it). `Err` when there is
    /// no scenario, when a tabulated spectrum does not cover the extended band, or when a
    /// relative limit's baseline value cannot be evaluated.
    pub fn new(
        scenarios: &[Scenario],
        baseline: &Suspension,
        constraints: &[Constraint],
    ) -> Result<PreparedConstraints> {
        let Some(first) = scenarios.first() else {
            return Err(Error::invalid("scenarios", "(none)", "at least one operating condition"));
        };
        let extended = if constraints.iter().any(|c| c.kind.uses_response()) {
            scenarios.iter().map(extended_scenario).collect::<Result<Vec<_>>>()?
        } else {
            Vec::new()
        };
        let mut p = PreparedConstraints {
            constraints: constraints.to_vec(),
            extended,
            vehicle: first.vehicle.clone(),
            limits: Vec::new(),
            baseline_values: Vec::new(),
        };
        p.baseline_values = p.values(baseline);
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

    /// No constraints on `vehicle` (what an unconstrained problem handed to the constrained
    /// optimiser uses).
    pub fn none(vehicle: &crate::model::Vehicle) -> PreparedConstraints {
        PreparedConstraints {
            constraints: Vec::new(),
            extended: Vec::new(),
            vehicle: vehicle.clone(),
            limits: Vec::new(),
            baseline_values: Vec::new(),
        }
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
        // 0 − g, not −g: a margin of exactly zero reads 0, not −0.
        self.g(values).iter().map(|g| 0.0 - g).collect()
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

/// The constraints of the default `--constrained` set (SPEC §6, [`super::default_constraints`])
/// that design `s` breaks, by name, for a problem's `scenarios` and its `baseline` train (strokes
/// and wheel loads on the extended band): what an unconstrained optimum on the box would lose
/// under `--constrained`. A constraint within the active tolerance counts as met. `Err` when the
/// extended band cannot be prepared or a value cannot be evaluated.
pub fn default_set_broken(scenarios: &[Scenario], baseline: &Suspension, s: &Suspension) -> Result<Vec<String>> {
    let p = PreparedConstraints::new(scenarios, baseline, &super::default_constraints())?;
    let margins = p.margins(&p.values(s));
    if let Some(i) = margins.iter().position(|m| !m.is_finite()) {
        return Err(Error::invalid(p.constraints[i].name(), margins[i], "a finite value at the design"));
    }
    Ok(p.constraints
        .iter()
        .zip(&margins)
        .enumerate()
        .filter(|&(i, (_, &m))| m < 0.0 && !p.is_active(i, m))
        .map(|(_, (c, _))| c.name())
        .collect())
}
