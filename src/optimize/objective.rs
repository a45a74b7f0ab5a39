//! The objective (SPEC §3, §6): which comfort index ([`Objective`]) at which body point
//! ([`Point`]), combined over operating conditions by [`Aggregate`]. [`Point::value_at`] is the
//! one mapping from the per-point indices to the objective's value, used by the frequency
//! domain ([`crate::evaluate::Evaluation`]) and the time domain ([`time_points`]) alike.

use crate::comfort::iso::{Weighting, ISO_BAND_HZ};
use crate::comfort::sperling::SPERLING_BAND_HZ;
use crate::error::{Error, Result};
use crate::evaluate::{Evaluation, PointIndices, Scenario};
use crate::excitation::spectrum::WavelengthBand;
use serde::{Deserialize, Serialize};

/// The objective: which comfort index of SPEC §3 is minimised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Objective {
    /// Sperling W_z, PSD form (SPEC §3.1, the default) [-].
    Wz,
    /// Seed form 4.42 · a_rms^0.3 with the unweighted rms (SPEC §3.1) [-].
    WzSeed,
    /// ISO 2631-1 weighted rms a_w with Wk (default) or the EN 12299 Wb set (SPEC §3.2) [m/s²].
    Iso2631(Weighting),
    /// Unweighted rms body acceleration over the excited band (SPEC §3.4) [m/s²].
    ARms,
}

impl Objective {
    /// The accepted objective names.
    pub const KNOWN: &'static str = "wz, wz-seed, iso2631, a-rms";

    /// Parses `wz`, `wz-seed`, `iso2631` or `a-rms`; `weighting` (`wk` or `wb`) is only
    /// accepted with `iso2631` (default Wk).
    pub fn parse(name: &str, weighting: Option<&str>) -> Result<Objective> {
        let n = name.trim().to_ascii_lowercase();
        let o = match n.as_str() {
            "wz" => Objective::Wz,
            "wz-seed" => Objective::WzSeed,
            "a-rms" => Objective::ARms,
            "iso2631" => {
                let w = match weighting.map(|w| w.trim().to_ascii_lowercase()) {
                    None => Weighting::Wk,
                    Some(w) if w == "wk" => Weighting::Wk,
                    Some(w) if w == "wb" => Weighting::Wb,
                    Some(w) => {
                        return Err(Error::UnknownName {
                            kind: "vertical weighting".into(),
                            name: w,
                            known: "wk (ISO 2631-1), wb (EN 12299)".into(),
                        })
                    }
                };
                return Ok(Objective::Iso2631(w));
            }
            _ => {
                return Err(Error::UnknownName {
                    kind: "objective".into(),
                    name: name.trim().into(),
                    known: Self::KNOWN.into(),
                })
            }
        };
        if let Some(w) = weighting {
            return Err(Error::invalid(
                "--weighting",
                w,
                format!("only with --objective iso2631 (objective {} has its own weighting)", o.name()),
            ));
        }
        Ok(o)
    }

    /// Name as on the command line: "wz", "wz-seed", "iso2631", "a-rms".
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Wz => "wz",
            Objective::WzSeed => "wz-seed",
            Objective::Iso2631(_) => "iso2631",
            Objective::ARms => "a-rms",
        }
    }

    /// Name with the weighting, for reports and folder names: "wz", "iso2631-wk", …
    pub fn label(&self) -> String {
        match self {
            Objective::Iso2631(w) => format!("iso2631-{}", w.name().to_ascii_lowercase()),
            o => o.name().to_string(),
        }
    }

    /// Unit of the objective value: "" (W_z) or "m/s^2".
    pub fn unit(&self) -> &'static str {
        match self {
            Objective::Wz | Objective::WzSeed => "",
            Objective::Iso2631(_) | Objective::ARms => "m/s^2",
        }
    }

    /// The index's own frequency band [Hz]: 0.5–30 for `wz`, 0.4–100 for `iso2631`, the whole
    /// axis (0, ∞) for the unweighted `wz-seed` and `a-rms` (they use the excited band).
    pub fn band_hz(&self) -> (f64, f64) {
        match self {
            Objective::Wz => SPERLING_BAND_HZ,
            Objective::Iso2631(_) => ISO_BAND_HZ,
            Objective::WzSeed | Objective::ARms => (0.0, f64::INFINITY),
        }
    }

    /// The value at one body point (NaN for the horizontal Wd weighting, which this vertical
    /// model does not compute; [`Objective::parse`] never returns it).
    pub fn value(&self, p: &PointIndices) -> f64 {
        match self {
            Objective::Wz => p.wz,
            Objective::WzSeed => p.wz_seed,
            Objective::Iso2631(Weighting::Wk) => p.aw_wk,
            Objective::Iso2631(Weighting::Wb) => p.aw_wb,
            Objective::Iso2631(Weighting::Wd) => f64::NAN,
            Objective::ARms => p.a_rms,
        }
    }

    /// Refuses a scenario whose excited band misses the index's band (the objective would be 0
    /// for every design), e.g. `--speed-kmh 1`.
    pub fn check_scenario(&self, sc: &Scenario) -> Result<()> {
        self.check_excited(sc.spec.speed, &sc.spec.band)
    }

    /// The same check before a scenario is prepared: speed [m/s] and wavelength band.
    pub fn check_excited(&self, speed: f64, band: &WavelengthBand) -> Result<()> {
        let (f0, f1) = band.freq_range_hz(speed);
        let (b0, b1) = self.band_hz();
        if f1 > b0 && f0 < b1 {
            return Ok(());
        }
        Err(Error::invalid(
            "scenario",
            format!("{:.4} km/h with wavelengths {}-{} m (excited band {:.4}-{:.4} Hz)", speed * 3.6, band.min_m, band.max_m, f0, f1),
            format!(
                "an excited band that overlaps the {}-{} Hz band of objective {} (raise --speed-kmh or widen --wavelength-m)",
                b0,
                b1,
                self.label()
            ),
        ))
    }
}

/// Where on the car body the objective is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Point {
    /// Body centre, x = 0.
    #[serde(alias = "center")]
    Centre,
    /// Above the front bogie, x = +l_c.
    Front,
    /// Above the rear bogie, x = −l_c.
    Rear,
    /// The largest value over the three points.
    Max,
}

impl Point {
    /// Parses "centre" (also "center"), "front", "rear" or "max".
    pub fn parse(name: &str) -> Result<Point> {
        match name.trim().to_ascii_lowercase().as_str() {
            "centre" | "center" => Ok(Point::Centre),
            "front" => Ok(Point::Front),
            "rear" => Ok(Point::Rear),
            "max" => Ok(Point::Max),
            _ => Err(Error::UnknownName {
                kind: "point".into(),
                name: name.trim().into(),
                known: "centre, front, rear, max".into(),
            }),
        }
    }

    /// Name: "centre", "front", "rear", "max".
    pub fn name(self) -> &'static str {
        match self {
            Point::Centre => "centre",
            Point::Front => "front",
            Point::Rear => "rear",
            Point::Max => "max",
        }
    }

    /// The objective's value at this point of a frequency-domain evaluation (see
    /// [`Point::value_at`]).
    pub fn value(self, objective: &Objective, e: &Evaluation) -> f64 {
        self.value_at(objective, &e.points)
    }

    /// The objective's value at this point, from the indices at the three standard points
    /// (centre, front, rear): the max over the points for `Max` (NaN propagates). The one
    /// mapping used by the frequency and the time domain.
    pub fn value_at(self, objective: &Objective, points: &[PointIndices; 3]) -> f64 {
        match self {
            Point::Centre => objective.value(&points[0]),
            Point::Front => objective.value(&points[1]),
            Point::Rear => objective.value(&points[2]),
            Point::Max => {
                let v = points.map(|p| objective.value(&p));
                if v.iter().any(|x| x.is_nan()) {
                    f64::NAN
                } else {
                    v.into_iter().fold(f64::NEG_INFINITY, f64::max)
                }
            }
        }
    }
}

/// The per-point indices of a time-domain evaluation at centre, front and rear, in the form
/// [`Point::value_at`] reads: W_z, the seed form, a_rms and a_w (Wk) as computed; the indices
/// the time domain does not compute (the B_v-weighted rms, a_w with Wb) are NaN, and so is the
/// position (not part of the evaluation).
pub fn time_points(e: &crate::evaluate::time::TimeEvaluation) -> [PointIndices; 3] {
    std::array::from_fn(|p| PointIndices {
        x_m: f64::NAN,
        wz: e.wz[p],
        wz_seed: e.wz_seed[p],
        a_rms: e.a_rms[p],
        aw_sperling: f64::NAN,
        aw_wk: e.aw_wk[p],
        aw_wb: f64::NAN,
    })
}

/// How the objective is combined over several operating conditions (scenarios).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Aggregate {
    /// The worst condition (default).
    Max,
    /// The arithmetic mean over the conditions.
    Mean,
}

impl Aggregate {
    /// Parses "max" or "mean".
    pub fn parse(name: &str) -> Result<Aggregate> {
        match name.trim().to_ascii_lowercase().as_str() {
            "max" => Ok(Aggregate::Max),
            "mean" => Ok(Aggregate::Mean),
            _ => Err(Error::UnknownName {
                kind: "aggregate".into(),
                name: name.trim().into(),
                known: "max, mean".into(),
            }),
        }
    }

    /// Name: "max" or "mean".
    pub fn name(self) -> &'static str {
        match self {
            Aggregate::Max => "max",
            Aggregate::Mean => "mean",
        }
    }

    /// Combines per-condition values (NaN or an empty slice give NaN).
    pub fn combine(self, values: &[f64]) -> f64 {
        if values.is_empty() || values.iter().any(|v| v.is_nan()) {
            return f64::NAN;
        }
        match self {
            Aggregate::Max => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Aggregate::Mean => values.iter().sum::<f64>() / values.len() as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parsing_refuses_unknown_names() {
        assert!(matches!(Objective::parse("comfort", None), Err(Error::UnknownName { .. })));
        assert!(Objective::parse("wz", Some("wb")).is_err());
        assert_eq!(Objective::parse("iso2631", Some("wb")).unwrap(), Objective::Iso2631(Weighting::Wb));
        assert_eq!(Objective::parse(" WZ-Seed ", None).unwrap(), Objective::WzSeed);
        assert_eq!(Point::parse("Center").unwrap(), Point::Centre);
        assert!(matches!(Point::parse("roof"), Err(Error::UnknownName { .. })));
        assert_eq!(Aggregate::parse("MEAN").unwrap(), Aggregate::Mean);
        assert!(Aggregate::parse("median").is_err());
        // serde reads the names the parsers accept.
        let p: Point = serde_json::from_str("\"center\"").unwrap();
        assert_eq!(p, Point::Centre);
        let a: Aggregate = serde_json::from_str("\"mean\"").unwrap();
        assert_eq!(a, Aggregate::Mean);
    }

    #[test]
    fn time_points_feed_the_same_mapping() {
        // The time-domain indices through `time_points` and `Point::value_at` must be the
        // fields of the time evaluation itself (read here directly): wz, wz-seed, a-rms and
        // a_w Wk at centre, front, rear, their largest for `max`, and NaN for Wb, which the
        // time domain does not compute.
        use crate::evaluate::time::{time_evaluate, TimeInput, TimeScenario};
        let t = crate::config::Train::builtin("crh2").unwrap();
        let ts = TimeScenario::prepare(&t.vehicle, TimeInput::Sine, 5.0, 0.001, 0).unwrap();
        let e = time_evaluate(&t.baseline(), &ts);
        let pts = time_points(&e);
        let fields: [(Objective, [f64; 3]); 4] = [
            (Objective::Wz, e.wz),
            (Objective::WzSeed, e.wz_seed),
            (Objective::ARms, e.a_rms),
            (Objective::Iso2631(Weighting::Wk), e.aw_wk),
        ];
        for (o, v) in fields {
            assert!(v.iter().all(|x| x.is_finite() && *x > 0.0), "{o:?} {v:?}");
            assert_eq!(Point::Centre.value_at(&o, &pts).to_bits(), v[0].to_bits());
            assert_eq!(Point::Front.value_at(&o, &pts).to_bits(), v[1].to_bits());
            assert_eq!(Point::Rear.value_at(&o, &pts).to_bits(), v[2].to_bits());
            assert_eq!(Point::Max.value_at(&o, &pts).to_bits(), v[0].max(v[1]).max(v[2]).to_bits());
        }
        assert!(Point::Centre.value_at(&Objective::Iso2631(Weighting::Wb), &pts).is_nan());
        assert!(Point::Max.value_at(&Objective::Iso2631(Weighting::Wb), &pts).is_nan());
    }
}
