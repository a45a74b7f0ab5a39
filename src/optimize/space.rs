//! The design space (SPEC §6): the design variables ([`Var`], any subset of k1z, c1z, k2z, c2z),
//! their box in SI ([`DesignSpace`]), the log coordinates the optimiser works in, "scaled"
//! distances (each log coordinate divided by its log-bound width) and the active bounds of a
//! point.

use crate::error::{Error, Result};
use crate::model::Suspension;
use serde::{Deserialize, Serialize};

/// A design variable: one of the four nominal suspension parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Var {
    /// Primary vertical stiffness per wheelset k1z [N/m].
    K1z,
    /// Primary vertical damping per wheelset c1z [N·s/m].
    C1z,
    /// Secondary vertical stiffness per bogie k2z [N/m].
    K2z,
    /// Secondary vertical damping per bogie c2z [N·s/m].
    C2z,
    /// Air-spring orifice damping per bogie c2r [N·s/m] (SPEC §10; only with an air-spring
    /// reservoir).
    C2r,
}

impl Var {
    /// The four of every vehicle, in the order (k1z, c1z, k2z, c2z) of [`Suspension::to_array`].
    pub const ALL: [Var; 4] = [Var::K1z, Var::C1z, Var::K2z, Var::C2z];

    /// The four and c2r (SPEC §10), in [`Suspension::value`] order.
    pub const EVERY: [Var; 5] = [Var::K1z, Var::C1z, Var::K2z, Var::C2z, Var::C2r];

    /// The variables of a design: the four, and c2r when it has an air-spring reservoir.
    pub fn of(s: &Suspension) -> &'static [Var] {
        if s.c2r.is_some() {
            &Var::EVERY
        } else {
            &Var::ALL
        }
    }

    /// Parses "k1z", "c1z", "k2z", "c2z" or "c2r" (case-insensitive, surrounding blanks ignored).
    pub fn parse(name: &str) -> Result<Var> {
        let n = name.trim().to_ascii_lowercase();
        Var::EVERY.into_iter().find(|v| v.name() == n).ok_or_else(|| Error::UnknownName {
            kind: "design variable".into(),
            name: name.trim().into(),
            known: "k1z, c1z, k2z, c2z (c2r with an air spring)".into(),
        })
    }

    /// Parses a comma-separated list ("c1z,c2z"); refuses an empty list and repeats.
    pub fn parse_list(list: &str) -> Result<Vec<Var>> {
        let mut out = Vec::new();
        for part in list.split(',') {
            let v = Var::parse(part)?;
            if out.contains(&v) {
                return Err(Error::invalid("--vars", list, "each of k1z, c1z, k2z, c2z, c2r at most once"));
            }
            out.push(v);
        }
        Ok(out)
    }

    /// Position in (k1z, c1z, k2z, c2z, c2r) ([`Suspension::value`]).
    pub fn index(self) -> usize {
        match self {
            Var::K1z => 0,
            Var::C1z => 1,
            Var::K2z => 2,
            Var::C2z => 3,
            Var::C2r => 4,
        }
    }

    /// Lower-case name: "k1z", "c1z", "k2z", "c2z", "c2r".
    pub fn name(self) -> &'static str {
        ["k1z", "c1z", "k2z", "c2z", "c2r"][self.index()]
    }

    /// SI unit of the variable: "N/m" or "N s/m".
    pub fn unit(self) -> &'static str {
        match self {
            Var::K1z | Var::K2z => "N/m",
            Var::C1z | Var::C2z | Var::C2r => "N s/m",
        }
    }

    /// The value of this variable in design `s` (c2r: NaN when absent).
    pub fn of_design(self, s: &Suspension) -> f64 {
        s.value(self.index())
    }

    /// Refuses c2r for a design without an air-spring reservoir (SPEC §10).
    pub fn check_for(self, s: &Suspension) -> Result<Var> {
        if self == Var::C2r && s.c2r.is_none() {
            return Err(Error::invalid(
                "design variable c2r",
                "requested",
                "only for a vehicle with an air-spring reservoir: give k2r and c2r in [vehicle] (or --set k2r=... --set c2r=...)",
            ));
        }
        Ok(self)
    }
}

/// The searched design space: named variables with their box [SI]; the variables not chosen
/// stay at the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DesignSpace {
    /// The chosen variables, in the order of the optimiser's coordinates.
    pub vars: Vec<Var>,
    /// Lower bound of each chosen variable [SI: N/m or N·s/m].
    pub lo: Vec<f64>,
    /// Upper bound of each chosen variable [SI].
    pub hi: Vec<f64>,
    /// The baseline design (the train as built).
    pub baseline: Suspension,
}

impl DesignSpace {
    /// A space with absolute bounds [SI]; checks each variable once, `lo`/`hi` the same length,
    /// and 0 < LO < HI, finite.
    pub fn new(baseline: Suspension, vars: Vec<Var>, lo: Vec<f64>, hi: Vec<f64>) -> Result<Self> {
        if vars.is_empty() {
            return Err(Error::invalid("--vars", "(none)", "at least one of k1z, c1z, k2z, c2z"));
        }
        for (i, v) in vars.iter().enumerate() {
            v.check_for(&baseline)?;
            if vars[..i].contains(v) {
                return Err(Error::invalid("--vars", v.name(), "each of k1z, c1z, k2z, c2z, c2r at most once"));
            }
        }
        if lo.len() != vars.len() || hi.len() != vars.len() {
            return Err(Error::invalid(
                "bounds",
                format!("{} lower, {} upper", lo.len(), hi.len()),
                format!("one pair per variable ({})", vars.len()),
            ));
        }
        for (i, v) in vars.iter().enumerate() {
            let (l, h) = (lo[i], hi[i]);
            if !(l.is_finite() && h.is_finite() && l > 0.0 && l < h) {
                return Err(Error::invalid(
                    format!("bounds of {}", v.name()),
                    format!("[{l}, {h}] {}", v.unit()),
                    "finite bounds with 0 < LO < HI",
                ));
            }
        }
        crate::error::require_positive("baseline k1z", baseline.k1z)?;
        crate::error::require_positive("baseline c1z", baseline.c1z)?;
        crate::error::require_positive("baseline k2z", baseline.k2z)?;
        crate::error::require_positive("baseline c2z", baseline.c2z)?;
        for (i, v) in vars.iter().enumerate() {
            let base = v.of_design(&baseline);
            if !crate::limits::box_ok(lo[i] / base, hi[i] / base) {
                let (f0, f1) = crate::limits::BOX_FACTOR;
                return Err(Error::invalid(
                    format!("bounds of {}", v.name()),
                    format!("[{}, {}] {}", crate::limits::num(lo[i]), crate::limits::num(hi[i]), v.unit()),
                    format!(
                        "bounds within {}x-{}x the baseline {} {}",
                        crate::limits::num(f0),
                        crate::limits::num(f1),
                        crate::limits::num(base),
                        v.unit()
                    ),
                ));
            }
        }
        Ok(DesignSpace { vars, lo, hi, baseline })
    }

    /// The design space of a train: `factors` (`--bounds LO,HI`, multiples of the baseline) for
    /// every variable when given; otherwise the train file's absolute `[bounds]` where it has
    /// them and 0.5x–2x the baseline elsewhere.
    pub fn for_train(train: &crate::config::Train, vars: &[Var], factors: Option<(f64, f64)>) -> Result<Self> {
        let base = train.baseline();
        if let Some((lo, hi)) = factors {
            return Self::relative(base, vars.to_vec(), lo, hi);
        }
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        for v in vars {
            let x = v.of_design(&base);
            let [l, h] = train.bounds.get(v.index()).unwrap_or([0.5 * x, 2.0 * x]);
            lo.push(l);
            hi.push(h);
        }
        Self::new(base, vars.to_vec(), lo, hi)
    }

    /// A space with bounds as multiples of the baseline, `lo_factor`·x₀ … `hi_factor`·x₀
    /// (`--bounds LO,HI`, default 0.5,2); checks 0 < LO < HI.
    pub fn relative(baseline: Suspension, vars: Vec<Var>, lo_factor: f64, hi_factor: f64) -> Result<Self> {
        if !(lo_factor.is_finite() && hi_factor.is_finite() && lo_factor > 0.0 && lo_factor < hi_factor) {
            return Err(Error::invalid(
                "--bounds",
                format!("{lo_factor},{hi_factor}"),
                "0 < LO < HI (multiples of the baseline)",
            ));
        }
        crate::limits::box_factors("--bounds", lo_factor, hi_factor)?;
        let lo = vars.iter().map(|v| v.of_design(&baseline) * lo_factor).collect();
        let hi = vars.iter().map(|v| v.of_design(&baseline) * hi_factor).collect();
        Self::new(baseline, vars, lo, hi)
    }

    /// Number of optimiser coordinates.
    pub fn dim(&self) -> usize {
        self.vars.len()
    }

    /// The log coordinates (ln of each chosen variable in SI) of a design.
    pub fn to_log(&self, s: &Suspension) -> Vec<f64> {
        self.vars.iter().map(|v| v.of_design(s).ln()).collect()
    }

    /// The design at `y` as reported: the baseline itself when `y` is exactly the baseline's
    /// log coordinates (exp(ln x) is not always x: CRH2's c1z comes back as
    /// 19600.000000000295 N s/m), else [`DesignSpace::design`].
    pub fn reported_design(&self, y: &[f64]) -> Suspension {
        if y == self.to_log(&self.baseline).as_slice() {
            self.baseline
        } else {
            self.design(y)
        }
    }

    /// The design at log coordinates `y`, clipped into the box; unchosen variables at baseline.
    pub fn design(&self, y: &[f64]) -> Suspension {
        let (llo, lhi) = self.log_bounds();
        let yc: Vec<f64> = y.iter().enumerate().map(|(i, &v)| clip(v, llo[i], lhi[i])).collect();
        self.design_unclipped(&yc)
    }

    /// The design at log coordinates `y` without clipping (for finite differences at a bound).
    pub fn design_unclipped(&self, y: &[f64]) -> Suspension {
        let mut s = self.baseline;
        for (v, &yi) in self.vars.iter().zip(y) {
            s = s.with_value(v.index(), yi.exp());
        }
        s
    }

    /// (ln LO, ln HI) of each chosen variable.
    pub fn log_bounds(&self) -> (Vec<f64>, Vec<f64>) {
        (self.lo.iter().map(|x| x.ln()).collect(), self.hi.iter().map(|x| x.ln()).collect())
    }

    /// Width ln HI − ln LO of each log coordinate.
    pub fn log_widths(&self) -> Vec<f64> {
        self.lo.iter().zip(&self.hi).map(|(l, h)| (h / l).ln()).collect()
    }

    /// `y` projected (clipped) onto the log box.
    pub fn clip_log(&self, y: &[f64]) -> Vec<f64> {
        let (llo, lhi) = self.log_bounds();
        y.iter().enumerate().map(|(i, &v)| clip(v, llo[i], lhi[i])).collect()
    }

    /// Scaled distance of SPEC §6: the Euclidean norm of the log-coordinate differences, each
    /// divided by its log-bound width [-] (1 = across the box in one coordinate).
    pub fn scaled_distance(&self, a: &[f64], b: &[f64]) -> f64 {
        self.log_widths().iter().zip(a.iter().zip(b)).map(|(w, (x, y))| ((x - y) / w).powi(2)).sum::<f64>().sqrt()
    }

    /// The box as multiples of the baseline for [`crate::evaluate::ScenarioSpec`]: the smallest
    /// lower and the largest upper factor over the chosen variables, widened to include 1.
    pub fn box_factors(&self) -> (f64, f64) {
        let mut lo = 1.0f64;
        let mut hi = 1.0f64;
        for (i, v) in self.vars.iter().enumerate() {
            lo = lo.min(self.lo[i] / v.of_design(&self.baseline));
            hi = hi.max(self.hi[i] / v.of_design(&self.baseline));
        }
        (lo, hi)
    }
}

fn clip(v: f64, lo: f64, hi: f64) -> f64 {
    if v.is_nan() {
        lo
    } else {
        v.max(lo).min(hi)
    }
}

/// Tolerance in log space for a bound to count as active (SPEC §6).
pub const ACTIVE_BOUND_TOL: f64 = 1e-6;

/// The bounds `y` sits on (within [`ACTIVE_BOUND_TOL`] in log space), as "k2z:lower",
/// "c1z:upper", in the order of the space's variables.
pub fn active_bounds(space: &DesignSpace, y: &[f64]) -> Vec<String> {
    let (llo, lhi) = space.log_bounds();
    let mut out = Vec::new();
    for (i, v) in space.vars.iter().enumerate() {
        if (y[i] - llo[i]).abs() <= ACTIVE_BOUND_TOL {
            out.push(format!("{}:lower", v.name()));
        } else if (lhi[i] - y[i]).abs() <= ACTIVE_BOUND_TOL {
            out.push(format!("{}:upper", v.name()));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsing_and_bounds_refuse_bad_input() {
        assert!(matches!(Var::parse("k3z"), Err(Error::UnknownName { .. })));
        assert_eq!(Var::parse_list(" C1Z,c2z").unwrap(), vec![Var::C1z, Var::C2z]);
        assert!(Var::parse_list("c1z,c1z").is_err());
        let one = Suspension { k1z: 1.0, c1z: 1.0, k2z: 1.0, c2z: 1.0, c2r: None };
        assert!(DesignSpace::relative(one, vec![Var::K1z], 2.0, 2.0).is_err());
        assert!(DesignSpace::relative(one, vec![Var::K1z], 0.0, 2.0).is_err());
    }
}
