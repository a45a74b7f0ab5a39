//! The constraints of SPEC §6 as values: the constrained quantities ([`ConstraintKind`]), the
//! sense and limit of a constraint, the parser of `--constrain EXPR` with its `Display`, and the
//! default set of `--constrained`.
//!
//! Conventions. A constraint is `value ≤ limit` or `value ≥ limit`; g = value − limit (≤) or
//! limit − value (≥), so g ≤ 0 is satisfied; the margin is −g (positive = satisfied, in the
//! quantity's unit). "The secondary stroke" (primary stroke, wheel load) is the largest element.
//!
//! Names follow the README's output-column scheme: a constraint is named as the column of its
//! quantity and statistic without location and unit (`secondary_stroke_rms` for cases.csv's
//! `secondary_stroke_rms_front_m`, `wheel_load_ratio_3sigma`), the body bounce as
//! `body_bounce_hz` (as in summary.json). The names before issue 12 (`sec-stroke`,
//! `sec-stroke-3s`, `pri-stroke`, `pri-stroke-3s`, `wheel-load`, `bounce-hz`) still parse.

use crate::error::{Error, Result};

/// The constrained quantity (SPEC §3.4, §6). Stroke and wheel-load quantities are evaluated on
/// the extended wavelength band; the body bounce frequency is a property of the design alone.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
pub enum ConstraintKind {
    /// Largest rms secondary stroke [m] (`secondary_stroke_rms`).
    SecStroke,
    /// Largest 3σ secondary stroke [m] (`secondary_stroke_3sigma`).
    SecStroke3s,
    /// Largest rms primary stroke [m] (`primary_stroke_rms`).
    PriStroke,
    /// Largest 3σ primary stroke [m] (`primary_stroke_3sigma`).
    PriStroke3s,
    /// Largest 3σ dynamic wheel load as a ratio to the static wheel load Q₀ [-]
    /// (`wheel_load_ratio_3sigma`).
    WheelLoad,
    /// Undamped body-bounce frequency [Hz] (`body_bounce_hz`).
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
    /// The names accepted by the parser (and written in reports), in the order of
    /// [`ConstraintKind::ALL`].
    pub const KNOWN: [&'static str; 6] = [
        "secondary_stroke_rms",
        "secondary_stroke_3sigma",
        "primary_stroke_rms",
        "primary_stroke_3sigma",
        "wheel_load_ratio_3sigma",
        "body_bounce_hz",
    ];
    /// The names before issue 12, still accepted, in the order of [`ConstraintKind::ALL`].
    const OLD: [&'static str; 6] =
        ["sec-stroke", "sec-stroke-3s", "pri-stroke", "pri-stroke-3s", "wheel-load", "bounce-hz"];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        Self::KNOWN[self as usize]
    }

    /// The kind of a name (case-insensitive; the names before issue 12 too).
    pub fn from_name(name: &str) -> Option<ConstraintKind> {
        let lower = name.trim().to_ascii_lowercase();
        (0..Self::ALL.len()).find(|&i| Self::KNOWN[i] == lower || Self::OLD[i] == lower).map(|i| Self::ALL[i])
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
const EXPR_HELP: &str = "QUANTITY<=LIMIT or QUANTITY>=LIMIT with QUANTITY one of \
    secondary_stroke_rms, secondary_stroke_3sigma, primary_stroke_rms, primary_stroke_3sigma (m), \
    wheel_load_ratio_3sigma (ratio), body_bounce_hz (Hz) and LIMIT a number > 0, `baseline` or \
    `baseline*F` (F > 0), e.g. secondary_stroke_rms<=0.004, wheel_load_ratio_3sigma<=baseline*1.1, \
    body_bounce_hz>=0.8";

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

    /// The expression as the parser reads it, e.g. `secondary_stroke_rms<=baseline*1.1`.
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
                    "a finite number > 0 (SI units: m for strokes, Hz for body_bounce_hz, a ratio \
                     for wheel_load_ratio_3sigma), `baseline` or `baseline*F` with F > 0",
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
/// `--constrained --constrain secondary_stroke_rms<=baseline*1.2` relaxes the stroke limit); identical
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parser_reads_every_form() {
        let c = Constraint::parse("sec-stroke<=0.004").unwrap();
        assert_eq!(c, Constraint::at_most(ConstraintKind::SecStroke, 0.004));
        let c = Constraint::parse(" wheel-load <= baseline * 1.1 ").unwrap();
        assert_eq!(c, Constraint::at_most_baseline(ConstraintKind::WheelLoad, 1.1));
        assert_eq!(c.name(), "wheel_load_ratio_3sigma<=baseline*1.1");
        assert_eq!(Constraint::parse("pri-stroke<=baseline").unwrap().name(), "primary_stroke_rms<=baseline");
        assert_eq!(Constraint::parse("Secondary_Stroke_3sigma<=0.01").unwrap().kind, ConstraintKind::SecStroke3s);
        assert_eq!(
            Constraint::parse("body_bounce_hz>=0.5").unwrap(),
            Constraint::at_least(ConstraintKind::BounceHz, 0.5)
        );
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
                assert!(known.contains("secondary_stroke_rms") && known.contains("body_bounce_hz"));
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
        assert_eq!(
            names,
            [
                "secondary_stroke_rms<=baseline",
                "primary_stroke_rms<=baseline",
                "wheel_load_ratio_3sigma<=baseline",
                "body_bounce_hz>=0.5"
            ]
        );
        let d = parse_constraints(&["sec-stroke<=baseline*1.2".into(), "bounce-hz<=1.2".into()], true).unwrap();
        let names: Vec<String> = d.iter().map(|c| c.name()).collect();
        assert_eq!(
            names,
            [
                "primary_stroke_rms<=baseline",
                "wheel_load_ratio_3sigma<=baseline",
                "body_bounce_hz>=0.5",
                "secondary_stroke_rms<=baseline*1.2",
                "body_bounce_hz<=1.2"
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
