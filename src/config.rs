//! Vehicle configuration files (`configs/*.toml`): the serde types, the compiled-in trains and
//! `validate()` into a [`Train`] once at the boundary. Unknown keys are refused
//! (`deny_unknown_fields`) and no physical parameter has a default.
//!
//! Format (SI, units in comments; non-SI only with the unit in the key name):
//!
//! ```toml
//! key = "thalys"
//! name = "French Thalys (PBKA)"
//! service_speed_kmh = 300.0
//! note = "optional free text shown in reports"
//! [vehicle]
//! m_c = 26721.0            # [kg]
//! i_c = 1.15e6             # [kg m^2]
//! bogie_spacing_m = 18.7   # 2 l_c [m]
//! m_b = 3261.0             # [kg]
//! i_b = 2870.0             # [kg m^2]
//! wheelbase_m = 3.0        # 2 l_b [m]
//! k1z = 2.09e6             # [N/m] per wheelset
//! c1z = 40e3               # [N s/m] per wheelset
//! k2z = 2.45e6             # [N/m] per bogie
//! c2z = 40e3               # [N s/m] per bogie
//! # m_w = 1800.0           # optional wheelset mass [kg]
//! [element_factors]        # optional: per-element multipliers (breaks the symmetry)
//! k1z = [1.0, 1.0, 1.1, 1.1]
//! [bounds]                 # optional absolute optimisation bounds [SI]
//! c2z = [20e3, 80e3]
//! [body_flex]              # optional: the first vertical bending mode (SPEC §9)
//! length_m = 25.5          # L [m] (default 2 l_c + 6.8 m); must exceed 2 l_c
//! bending_hz = 10.0        # f_b of the body alone [Hz] (inf = rigid); or ei_nm2 [N m^2]
//! damping_ratio = 0.02     # zeta_b [-] (default 0.02), 0 < zeta_b <= 0.2
//! ```
//!
//! The flexible body can also come from the command line ([`FlexOverrides`], the flags
//! `--bending-hz`, `--bending-zeta`, `--body-length-m`), which add to or override the table.

use crate::error::{require_positive, Error, Result};
use crate::model::flex::{BodyFlex, DEFAULT_DAMPING_RATIO};
use crate::model::{ElementFactors, ElementOptions, Suspension, Vehicle};
use serde::{Deserialize, Serialize};

/// The shipped train files, compiled in so `--train KEY` works from any directory.
pub const BUILTIN: &[(&str, &str)] = &[
    ("thalys", include_str!("../configs/thalys.toml")),
    ("ice3", include_str!("../configs/ice3.toml")),
    ("crh2", include_str!("../configs/crh2.toml")),
    ("manchester", include_str!("../configs/manchester.toml")),
];

/// The `[vehicle]` table as written in the file.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct VehicleFile {
    /// Car-body mass [kg].
    pub m_c: f64,
    /// Car-body pitch inertia [kg m²].
    pub i_c: f64,
    /// Distance between bogie centres 2 l_c [m].
    pub bogie_spacing_m: f64,
    /// Bogie mass [kg].
    pub m_b: f64,
    /// Bogie pitch inertia [kg m²].
    pub i_b: f64,
    /// Bogie wheelbase 2 l_b [m].
    pub wheelbase_m: f64,
    /// Primary vertical stiffness per wheelset [N/m].
    pub k1z: f64,
    /// Primary vertical damping per wheelset [N s/m].
    pub c1z: f64,
    /// Secondary vertical stiffness per bogie [N/m].
    pub k2z: f64,
    /// Secondary vertical damping per bogie [N s/m].
    pub c2z: f64,
    /// Optional wheelset mass [kg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub m_w: Option<f64>,
    /// Optional series (end-bush) stiffness of each primary damper [N/m] (SPEC §10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k1s: Option<f64>,
    /// Optional series (end-bush) stiffness of each secondary damper [N/m] (SPEC §10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2s: Option<f64>,
    /// Optional air-spring reservoir stiffness per bogie [N/m], with `c2r` (SPEC §10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub k2r: Option<f64>,
    /// Optional air-spring orifice damping per bogie [N s/m], with `k2r` (SPEC §10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2r: Option<f64>,
}

/// Optional per-element multipliers.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct FactorsFile {
    /// Multipliers of k1z per wheelset.
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub k1z: Option<[f64; 4]>,
    /// Multipliers of c1z per wheelset.
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub c1z: Option<[f64; 4]>,
    /// Multipliers of k2z front, rear.
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub k2z: Option<[f64; 2]>,
    /// Multipliers of c2z front, rear.
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub c2z: Option<[f64; 2]>,
}

/// Optional absolute optimisation bounds [SI] per design variable.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoundsFile {
    /// [N/m]
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub k1z: Option<[f64; 2]>,
    /// [N s/m]
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub c1z: Option<[f64; 2]>,
    /// [N/m]
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub k2z: Option<[f64; 2]>,
    /// [N s/m]
    #[serde(default, deserialize_with = "crate::util::exact_array")]
    pub c2z: Option<[f64; 2]>,
    /// [N s/m] (air-spring orifice damping, SPEC §10)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2r: Option<[f64; 2]>,
}

impl BoundsFile {
    /// The bounds of variable `i` in (k1z, c1z, k2z, c2z, c2r) order.
    pub fn get(&self, i: usize) -> Option<[f64; 2]> {
        [self.k1z, self.c1z, self.k2z, self.c2z, self.c2r].get(i).copied().flatten()
    }
}

/// The optional `[body_flex]` table (SPEC §9), as written in a vehicle file or a sweep plan.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, Default, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BodyFlexFile {
    /// Body length L [m] (default 2 l_c + 6.8 m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// Free–free first bending frequency of the body alone [Hz]; `inf` = rigid.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bending_hz: Option<f64>,
    /// Bending stiffness EI [N·m²], the alternative to `bending_hz`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ei_nm2: Option<f64>,
    /// Modal damping ratio ζ_b [-] (default 0.02).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_ratio: Option<f64>,
}

/// A resolved bending mode: the body (or `None`, rigid) and the notes for the user (the default
/// length, the plausibility warning of [`BodyFlex::warning`]), each starting `note:` or
/// `warning:`.
pub type ResolvedFlex = (Option<BodyFlex>, Vec<String>);

impl BodyFlexFile {
    /// The table that resolves to `flex` (every key written; `None` for a rigid body).
    pub fn of(flex: Option<BodyFlex>) -> Option<BodyFlexFile> {
        flex.map(|f| BodyFlexFile {
            length_m: Some(f.length_m),
            bending_hz: Some(f.bending_hz),
            ei_nm2: None,
            damping_ratio: Some(f.damping_ratio),
        })
    }

    /// This table over `own` (a vehicle file's), key by key as `--set body_flex.KEY` does: each
    /// key given here wins; a frequency given here (`bending_hz` or `ei_nm2`) replaces both of
    /// `own`'s.
    pub fn over(&self, own: Option<&BodyFlexFile>) -> BodyFlexFile {
        let Some(own) = own else { return *self };
        let frequency = self.bending_hz.is_some() || self.ei_nm2.is_some();
        BodyFlexFile {
            length_m: self.length_m.or(own.length_m),
            bending_hz: if frequency { self.bending_hz } else { own.bending_hz },
            ei_nm2: if frequency { self.ei_nm2 } else { own.ei_nm2 },
            damping_ratio: self.damping_ratio.or(own.damping_ratio),
        }
    }

    /// Resolves the table for `vehicle` (its l_c and m_c): exactly one of `bending_hz`/`ei_nm2`
    /// (EI → f_b with [`BodyFlex::bending_hz_from_ei`]), `bending_hz = inf` a rigid body, the
    /// length and damping defaults, then [`BodyFlex::validated`]. `frequency` (a sweep's
    /// `[vars.bending_hz]`) stands in for a missing `bending_hz`/`ei_nm2`.
    pub fn resolve(&self, vehicle: &Vehicle, frequency: Option<f64>) -> Result<ResolvedFlex> {
        let mut notes = Vec::new();
        let length = match self.length_m {
            Some(l) => l,
            None => {
                let l = BodyFlex::default_length(vehicle.l_c);
                notes.push(format!(
                    "note: body length {} m (default 2 l_c + 6.8 m; body_flex.length_m to change)",
                    crate::util::round_sig(l, 10)
                ));
                l
            }
        };
        let bending_hz = match (self.bending_hz, self.ei_nm2, frequency) {
            (Some(_), Some(ei), _) => {
                return Err(Error::invalid("body_flex.ei_nm2", ei, "exactly one of bending_hz and ei_nm2, not both"))
            }
            (None, None, Some(f)) => f,
            (None, None, None) => {
                return Err(Error::invalid(
                    "body_flex.bending_hz",
                    "missing",
                    "exactly one of bending_hz [Hz] and ei_nm2 [N m^2] in [body_flex]",
                ))
            }
            (Some(f), None, _) if f == f64::INFINITY => {
                // A rigid body by its table: the table's other keys are still checked as for a
                // flexible one (a damping ratio of 0.9 or a 5 m body was taken without a word).
                BodyFlex::check_length(length, vehicle.l_c)?;
                BodyFlex::check_damping(self.damping_ratio.unwrap_or(DEFAULT_DAMPING_RATIO))?;
                return Ok((None, Vec::new()));
            }
            (Some(f), None, _) => f,
            (None, Some(ei), _) => {
                require_positive("body_flex.ei_nm2", ei)?;
                require_positive("body_flex.length_m", length)?;
                let f = BodyFlex::bending_hz_from_ei(ei, vehicle.m_c, length);
                ei_in_range("body_flex.ei_nm2", ei, f, length)?;
                f
            }
        };
        let flex = BodyFlex {
            length_m: length,
            bending_hz,
            damping_ratio: self.damping_ratio.unwrap_or(DEFAULT_DAMPING_RATIO),
        }
        .validated(vehicle.l_c)?;
        if frequency.is_none() {
            notes.extend(flex.warning().map(|w| format!("warning: {w}")));
        }
        Ok((Some(flex), notes))
    }
}

/// The bending-mode flags of the command line (`--bending-hz`, `--bending-zeta`,
/// `--body-length-m`), applied to every train of a run: they add a `[body_flex]` or override
/// the keys of the train's own.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FlexOverrides {
    /// `--bending-hz` [Hz] (`inf`: rigid).
    pub bending_hz: Option<f64>,
    /// `--bending-zeta` [-].
    pub damping_ratio: Option<f64>,
    /// `--body-length-m` [m].
    pub length_m: Option<f64>,
}

impl FlexOverrides {
    /// True when no flag is given.
    pub fn is_empty(&self) -> bool {
        *self == FlexOverrides::default()
    }

    /// The train with the flags applied, its [`Train::notes`] updated. Errors name the flag:
    /// `--bending-zeta`/`--body-length-m` without a frequency (neither `--bending-hz` nor a
    /// `[body_flex]` of the train), and values [`BodyFlex::validated`] refuses.
    pub fn apply(&self, train: &Train) -> Result<Train> {
        if self.is_empty() {
            return Ok(train.clone());
        }
        let own = train.vehicle.flex;
        let flag = |name: &str| match name {
            "body_flex.bending_hz" => "--bending-hz".to_string(),
            "body_flex.damping_ratio" => "--bending-zeta".to_string(),
            "body_flex.length_m" => "--body-length-m".to_string(),
            other => other.to_string(),
        };
        // A body the flags made, refused under the flags' names.
        let flagged = |e: Error| match e {
            Error::InvalidParameter { name, value, allowed } => {
                Error::InvalidParameter { name: flag(&name), value, allowed }
            }
            other => other,
        };
        if let Some(f) = self.bending_hz {
            if f.is_nan() || f <= 0.0 {
                return Err(Error::invalid("--bending-hz", f, "a frequency > 0 Hz (inf: a rigid body)"));
            }
        }
        if self.bending_hz.is_none() && own.is_none() {
            let (name, value) = match (self.damping_ratio, self.length_m) {
                (Some(z), _) => ("--bending-zeta", z),
                (None, Some(l)) => ("--body-length-m", l),
                (None, None) => unreachable!("not empty"),
            };
            return Err(Error::invalid(
                name,
                value,
                format!(
                    "only with a bending frequency: add --bending-hz F (or a [body_flex] table to the vehicle file of {})",
                    train.key
                ),
            ));
        }
        let mut out = train.clone();
        if self.bending_hz == Some(f64::INFINITY) {
            // Rigid: the other flags are still checked as for a flexible body.
            let length = self.length_m.or(own.map(|f| f.length_m));
            BodyFlex::check_length(
                length.unwrap_or_else(|| BodyFlex::default_length(train.vehicle.l_c)),
                train.vehicle.l_c,
            )
            .map_err(flagged)?;
            BodyFlex::check_damping(
                self.damping_ratio.or(own.map(|f| f.damping_ratio)).unwrap_or(DEFAULT_DAMPING_RATIO),
            )
            .map_err(flagged)?;
            out.vehicle.flex = None;
            out.notes = element_notes(&out.vehicle);
            return Ok(out);
        }
        let mut notes: Vec<String> = Vec::new();
        let length = match (self.length_m, own) {
            (Some(l), _) => l,
            (None, Some(f)) if self.bending_hz.is_none() => f.length_m,
            (None, Some(f)) => {
                notes.extend(train.notes.iter().filter(|n| n.starts_with("note: body length")).cloned());
                f.length_m
            }
            (None, None) => {
                let l = BodyFlex::default_length(train.vehicle.l_c);
                notes.push(format!(
                    "note: {} body length {} m (default 2 l_c + 6.8 m; --body-length-m to change)",
                    train.key,
                    crate::util::round_sig(l, 10)
                ));
                l
            }
        };
        // A body the file gives by its bending stiffness keeps that EI at another length (its
        // f_b follows, as with `--set body_flex.length_m`); one given by f_b keeps f_b.
        let from_ei = match (self.bending_hz, self.length_m, train.file.body_flex.as_ref().and_then(|b| b.ei_nm2)) {
            (None, Some(l), Some(ei)) => {
                let f = BodyFlex::bending_hz_from_ei(ei, train.vehicle.m_c, l);
                // The length moved the frequency of the file's EI: the flag is named.
                ei_in_range("--body-length-m", l, f, l)?;
                Some(f)
            }
            _ => None,
        };
        let flex = BodyFlex {
            length_m: length,
            bending_hz: self.bending_hz.or(from_ei).or(own.map(|f| f.bending_hz)).expect("checked above"),
            damping_ratio: self.damping_ratio.or(own.map(|f| f.damping_ratio)).unwrap_or(DEFAULT_DAMPING_RATIO),
        }
        .validated(train.vehicle.l_c)
        .map_err(flagged)?;
        notes.extend(flex.warning().map(|w| format!("warning: {w}")));
        out.vehicle = out.vehicle.with_flex(Some(flex)).validated()?;
        notes.extend(element_notes(&out.vehicle));
        out.notes = notes;
        Ok(out)
    }
}

/// `Ok` when the bending frequency `f_hz` that an EI gives at length `length_m` lies in
/// [`crate::limits::BENDING_HZ`]; else the error names `name` (the key or flag the user gave,
/// `body_flex.ei_nm2` or `--body-length-m`, not a `bending_hz` they never wrote) with `value`.
fn ei_in_range(name: &str, value: f64, f_hz: f64, length_m: f64) -> Result<()> {
    let (lo, hi) = crate::limits::BENDING_HZ;
    if f_hz >= lo && f_hz <= hi {
        return Ok(());
    }
    Err(Error::invalid(
        name,
        crate::limits::num(value),
        format!(
            "an EI and length whose bending frequency lies {} (here {} Hz at L = {} m)",
            crate::limits::range_words(crate::limits::BENDING_HZ, "Hz"),
            if (1e-3..1e7).contains(&f_hz) {
                crate::limits::num(crate::util::round_sig(f_hz, 6))
            } else {
                format!("{f_hz:.5e}")
            },
            crate::limits::num(crate::util::round_sig(length_m, 6))
        ),
    ))
}

/// The warnings of SPEC §10's elements for `vehicle` (a soft end bush), as train notes.
pub fn element_notes(vehicle: &Vehicle) -> Vec<String> {
    let s = &vehicle.suspension;
    vehicle.elements.warnings(s.k1z, s.k2z).into_iter().map(|w| format!("warning: {w}")).collect()
}

/// A train file as written.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrainFile {
    /// Short key used on the command line.
    pub key: String,
    /// Full name.
    pub name: String,
    /// Service speed [km/h].
    pub service_speed_kmh: f64,
    /// Free-text note shown in reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
    /// Inertia, geometry, suspension.
    pub vehicle: VehicleFile,
    /// Optional per-element multipliers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub element_factors: Option<FactorsFile>,
    /// Optional absolute optimisation bounds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<BoundsFile>,
    /// Optional first vertical bending mode of the body (SPEC §9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_flex: Option<BodyFlexFile>,
}

/// A validated train.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Train {
    /// Short key.
    pub key: String,
    /// Full name.
    pub name: String,
    /// Service speed [m/s].
    pub service_speed: f64,
    /// Note for reports.
    pub note: Option<String>,
    /// The validated vehicle with its baseline suspension.
    pub vehicle: Vehicle,
    /// Absolute optimisation bounds from the file, if any.
    pub bounds: BoundsFile,
    /// Notes and warnings for the user about the input (`note: …`, `warning: …`; e.g. a
    /// defaulted body length, an implausible bending frequency); the command line prints them
    /// on stderr. Not part of the train's data.
    #[serde(skip)]
    pub notes: Vec<String>,
    /// The file as written (for [`Train::with_settings`]).
    #[serde(skip)]
    pub file: TrainFile,
}

impl Train {
    /// Service speed [km/h].
    pub fn service_speed_kmh(&self) -> f64 {
        self.service_speed * 3.6
    }

    /// The baseline suspension.
    pub fn baseline(&self) -> Suspension {
        self.vehicle.suspension
    }

    /// Parses and validates a train file; `source_name` names the file in errors.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Train> {
        let file: TrainFile = toml::from_str(text).map_err(|e| crate::util::toml_error(text, source_name, &e))?;
        file.validate().and_then(|t| file.bounds_in_range().map(|()| t)).map_err(|e| match e {
            Error::InvalidParameter { name, value, allowed } => {
                // The key's line, or its table's when the key is missing.
                let line = key_line(text, &name).or_else(|| key_line(text, name.rsplit_once('.')?.0));
                let name = match line {
                    Some(line) => format!("{source_name}, line {line}: {name}"),
                    None => format!("{source_name}: {name}"),
                };
                Error::InvalidParameter { name, value, allowed }
            }
            other => other,
        })
    }

    /// A compiled-in train by key.
    pub fn builtin(key: &str) -> Result<Train> {
        let (k, text) = BUILTIN.iter().find(|(k, _)| *k == key).ok_or_else(|| Error::UnknownName {
            kind: "train".into(),
            name: key.into(),
            known: format!("{}, all (or --config FILE)", builtin_keys().join(", ")),
        })?;
        Train::from_toml_str(text, &format!("configs/{k}.toml (compiled in)"))
    }

    /// Every compiled-in train, in the order of [`BUILTIN`].
    pub fn all_builtin() -> Vec<Train> {
        BUILTIN.iter().map(|(k, _)| Train::builtin(k).expect("shipped configs are valid (tested)")).collect()
    }
}

/// The 1-based line of the key at `path` in a TOML text — `vehicle.c2z`, or an element of an
/// array, `bounds.c2z[1]` (the element's line) — from the spans `toml::de::DeTable` keeps;
/// `None` when the text has no such key.
pub(crate) fn key_line(text: &str, path: &str) -> Option<usize> {
    use toml::de::{DeTable, DeValue};
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut parts = path.split('.').peekable();
    while let Some(part) = parts.next() {
        let (key, index) = match part.split_once('[') {
            Some((k, i)) => (k, Some(i.strip_suffix(']')?.parse::<usize>().ok()?)),
            None => (part, None),
        };
        let (k, value) = table.iter().find(|(k, _)| k.get_ref() == key)?;
        if parts.peek().is_some() {
            match value.get_ref() {
                DeValue::Table(t) => table = t,
                _ => return None,
            }
            continue;
        }
        let span = match (index, value.get_ref()) {
            (None, _) => k.span(),
            (Some(i), DeValue::Array(a)) => a.get(i)?.span(),
            (Some(_), _) => return None,
        };
        return Some(crate::util::line_at(text, span.start));
    }
    None
}

/// Keys of the compiled-in trains.
pub fn builtin_keys() -> Vec<&'static str> {
    BUILTIN.iter().map(|(k, _)| *k).collect()
}

impl TrainFile {
    /// The file's `[bounds]` within the documented 1e-3x-1e3x of the file's own baseline, checked
    /// with the file (it was checked only when an optimisation used the variable, without the
    /// file's name and line). Not in [`TrainFile::validate`], which runs again with `--set` and a
    /// plan's `[vehicle]`: a baseline moved there is checked where an optimisation uses the box
    /// ([`crate::optimize::DesignSpace`]), and an air spring added there makes `[bounds] c2r`
    /// usable, so c2r's bounds are checked only against a c2r of the file.
    pub fn bounds_in_range(&self) -> Result<()> {
        let (v, bounds) = (&self.vehicle, self.bounds.unwrap_or_default());
        let base = [Some(v.k1z), Some(v.c1z), Some(v.k2z), Some(v.c2z), v.c2r];
        for (i, name) in ["k1z", "c1z", "k2z", "c2z", "c2r"].iter().enumerate() {
            if let (Some([lo, hi]), Some(base)) = (bounds.get(i), base[i]) {
                if !crate::limits::box_ok(lo / base, hi / base) {
                    let (f0, f1) = crate::limits::BOX_FACTOR;
                    return Err(Error::invalid(
                        format!("bounds.{name}"),
                        format!("[{}, {}]", crate::limits::num(lo), crate::limits::num(hi)),
                        format!(
                            "bounds within {}x-{}x the baseline vehicle.{name} = {}",
                            crate::limits::num(f0),
                            crate::limits::num(f1),
                            crate::limits::num(base)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Validates into a [`Train`]: every physical parameter finite and > 0.
    pub fn validate(&self) -> Result<Train> {
        let v = &self.vehicle;
        let speed_kmh = crate::limits::speed_kmh("service_speed_kmh", self.service_speed_kmh)?;
        let spacing = require_positive("vehicle.bogie_spacing_m", v.bogie_spacing_m)?;
        let wheelbase = require_positive("vehicle.wheelbase_m", v.wheelbase_m)?;
        for (name, x) in [
            ("vehicle.m_c", v.m_c),
            ("vehicle.i_c", v.i_c),
            ("vehicle.m_b", v.m_b),
            ("vehicle.i_b", v.i_b),
            ("vehicle.k1z", v.k1z),
            ("vehicle.c1z", v.c1z),
            ("vehicle.k2z", v.k2z),
            ("vehicle.c2z", v.c2z),
        ] {
            require_positive(name, x)?;
        }
        if let Some(mw) = v.m_w {
            require_positive("vehicle.m_w", mw)?;
        }
        // Upper limits (src/limits.rs), so that no mass, inertia, length, stiffness or damping
        // reaches the model beyond its numerical range (1e300 kg passed and every figure came
        // out NaN; k2z = 1e100 N/m passed and every W_z came out 4.43).
        for (name, x) in
            [("vehicle.m_c", v.m_c), ("vehicle.m_b", v.m_b)].into_iter().chain(v.m_w.map(|m| ("vehicle.m_w", m)))
        {
            crate::limits::mass_kg(name, x)?;
        }
        crate::limits::inertia_kg_m2("vehicle.i_c", v.i_c)?;
        crate::limits::inertia_kg_m2("vehicle.i_b", v.i_b)?;
        for (name, x) in [("vehicle.k1z", v.k1z), ("vehicle.k2z", v.k2z)] {
            crate::limits::stiffness_n_m(name, x)?;
        }
        for (name, x) in [("vehicle.c1z", v.c1z), ("vehicle.c2z", v.c2z)] {
            crate::limits::damping_n_s_m(name, x)?;
        }
        crate::limits::length_m("vehicle.bogie_spacing_m", spacing)?;
        crate::limits::length_m("vehicle.wheelbase_m", wheelbase)?;
        if wheelbase >= spacing {
            return Err(Error::invalid(
                "vehicle.wheelbase_m",
                wheelbase,
                format!("less than bogie_spacing_m = {spacing} m (the bogies would overlap)"),
            ));
        }
        let mut factors = ElementFactors::default();
        if let Some(f) = &self.element_factors {
            let lists: [(&str, &[f64]); 4] = [
                ("k1z", f.k1z.as_ref().map_or(&[][..], |x| &x[..])),
                ("c1z", f.c1z.as_ref().map_or(&[][..], |x| &x[..])),
                ("k2z", f.k2z.as_ref().map_or(&[][..], |x| &x[..])),
                ("c2z", f.c2z.as_ref().map_or(&[][..], |x| &x[..])),
            ];
            for (name, xs) in lists {
                for (i, x) in xs.iter().enumerate() {
                    crate::limits::element_factor(&format!("element_factors.{name}[{i}]"), *x)?;
                }
            }
            if let Some(x) = f.k1z {
                factors.k1z = x;
            }
            if let Some(x) = f.c1z {
                factors.c1z = x;
            }
            if let Some(x) = f.k2z {
                factors.k2z = x;
            }
            if let Some(x) = f.c2z {
                factors.c2z = x;
            }
        }
        let bounds = self.bounds.unwrap_or_default();
        for (i, name) in ["k1z", "c1z", "k2z", "c2z", "c2r"].iter().enumerate() {
            if let Some([lo, hi]) = bounds.get(i) {
                require_positive(&format!("bounds.{name}[0]"), lo)?;
                require_positive(&format!("bounds.{name}[1]"), hi)?;
                if lo >= hi {
                    return Err(Error::invalid(format!("bounds.{name}"), format!("[{lo}, {hi}]"), "lower < upper"));
                }
            }
        }
        let vehicle = Vehicle {
            m_c: v.m_c,
            i_c: v.i_c,
            l_c: spacing / 2.0,
            m_b: v.m_b,
            i_b: v.i_b,
            l_b: wheelbase / 2.0,
            m_w: v.m_w,
            suspension: Suspension { k1z: v.k1z, c1z: v.c1z, k2z: v.k2z, c2z: v.c2z, c2r: v.c2r },
            factors,
            flex: None,
            elements: ElementOptions { k1s: v.k1s, k2s: v.k2s, k2r: v.k2r, c2r: v.c2r }.validated().map_err(
                |e| match e {
                    Error::InvalidParameter { name, value, allowed } => {
                        Error::InvalidParameter { name: format!("vehicle.{name}"), value, allowed }
                    }
                    other => other,
                },
            )?,
        }
        .validated()?;
        let (flex, mut notes) = match &self.body_flex {
            Some(b) => b.resolve(&vehicle, None)?,
            None => (None, Vec::new()),
        };
        notes.extend(element_notes(&vehicle));
        let vehicle = if flex.is_some() { vehicle.with_flex(flex).validated()? } else { vehicle };
        if self.key.is_empty() || !self.key.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return Err(Error::invalid("key", &self.key, "a non-empty name of letters, digits, '-' or '_'"));
        }
        // The name heads every report: one line, not empty (a line break split summary.md's
        // heading; an empty name printed "rideopt analyze:  (thalys)").
        if self.name.trim().is_empty() || self.name.chars().any(char::is_control) {
            return Err(Error::invalid(
                "name",
                format!("{:?}", self.name),
                "a non-empty name on one line (no line breaks, tabs or other control characters)",
            ));
        }
        Ok(Train {
            key: self.key.clone(),
            name: self.name.clone(),
            service_speed: speed_kmh / 3.6,
            note: self.note.clone(),
            vehicle,
            bounds,
            notes,
            file: self.clone(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_config_parses_and_matches_spec_table() {
        // SPEC §1.1 Table (seed Table 3) and the foundation issue's Manchester values.
        let t = Train::builtin("thalys").unwrap();
        assert_eq!(t.vehicle.suspension, Suspension { k1z: 2.09e6, c1z: 40e3, k2z: 2.45e6, c2z: 40e3, c2r: None });
        assert!((t.vehicle.l_c - 9.35).abs() < 1e-12 && (t.vehicle.l_b - 1.5).abs() < 1e-12);
        assert!((t.service_speed_kmh() - 300.0).abs() < 1e-9);
        let c = Train::builtin("crh2").unwrap();
        assert!((c.service_speed_kmh() - 250.0).abs() < 1e-9);
        assert!((c.vehicle.suspension.k2z - 0.1931e6).abs() < 1e-6);
        assert_eq!(Train::all_builtin().len(), 4);
        for (k, _) in BUILTIN {
            assert_eq!(Train::builtin(k).unwrap().key, *k);
        }
    }

    #[test]
    fn unknown_key_names_the_key_and_line() {
        let text = BUILTIN[0].1.replace("m_b = 3261.0", "m_bogie = 3261.0");
        let e = Train::from_toml_str(&text, "x.toml").unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("x.toml") && msg.contains("m_bogie"), "{msg}");
        match e {
            Error::Parse { line, .. } => assert!(line > 1),
            other => panic!("expected parse error, got {other:?}"),
        }
    }

    #[test]
    fn non_positive_parameter_is_named() {
        let text = BUILTIN[0].1.replace("c2z = 40e3", "c2z = -1.0");
        let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
        assert!(msg.contains("vehicle.c2z") && msg.contains("-1") && msg.contains("> 0"), "{msg}");
    }

    /// The 1-based line of the first line of `text` that starts with `prefix`, found here
    /// by counting lines (independently of the spans `key_line` uses).
    fn line_of(text: &str, prefix: &str) -> usize {
        text.lines().position(|l| l.trim_start().starts_with(prefix)).expect("prefix in the text") + 1
    }

    #[test]
    fn validation_errors_name_the_line_of_the_key() {
        let text = BUILTIN[0].1.replace("c2z = 40e3", "c2z = -1.0");
        let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
        let want = format!("x.toml, line {}: vehicle.c2z = -1 is not allowed", line_of(&text, "c2z = -1.0"));
        assert!(msg.starts_with(&want), "{msg}\nwant {want}");
        // An array element: its own line, also when the array spans several lines.
        let text = format!("{}\n[bounds]\nc2z = [\n  20e3,\n  -5.0,\n]\n", BUILTIN[0].1);
        let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
        let want = format!("x.toml, line {}: bounds.c2z[1] = -5 is not allowed", line_of(&text, "-5.0"));
        assert!(msg.starts_with(&want), "{msg}\nwant {want}");
        // A top-level key, and an element factor (refused here, before the vehicle is built).
        let text = BUILTIN[0].1.replace("service_speed_kmh = 300.0", "service_speed_kmh = 0.0");
        let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
        assert!(
            msg.starts_with(&format!("x.toml, line {}: service_speed_kmh = 0", line_of(&text, "service_speed_kmh"))),
            "{msg}"
        );
        let text = format!("{}\n[element_factors]\nk1z = [1.0, 1.0, 0.0, 1.0]\n", BUILTIN[0].1);
        let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
        assert!(
            msg.starts_with(&format!("x.toml, line {}: element_factors.k1z[2] = 0", line_of(&text, "k1z = [1.0"))),
            "{msg}"
        );
    }

    #[test]
    fn bounds_names_and_tables_are_checked_with_the_file() {
        let refused = |extra: &str, from: &str, to: &str, want: &[&str]| {
            let text = format!("{}\n{extra}", BUILTIN[0].1.replace(from, to));
            let msg = Train::from_toml_str(&text, "x.toml").unwrap_err().to_string();
            for w in want {
                assert!(msg.contains(w), "{w}: {msg}");
            }
        };
        // [bounds] beyond 1e-3x-1e3x the file's baseline (checked only when optimised, with no
        // file or line), and c2r bounds without an air spring (never usable).
        let line = |extra: &str, key: &str| {
            let text = format!("{}\n{extra}", BUILTIN[0].1);
            format!("x.toml, line {}:", line_of(&text, key))
        };
        let wide = "[bounds]\nc2z = [1.0, 1e12]\n";
        refused(
            wide,
            "",
            "",
            &[
                &line(wide, "c2z = [1.0"),
                "bounds.c2z = [1, 1000000000000]",
                "0.001x-1000x the baseline vehicle.c2z = 40000",
            ],
        );
        // c2r's bounds against the file's c2r; without an air spring in the file they wait for one
        // from `--set` (checked where the box is used).
        let c2r = "[bounds]\nc2r = [1.0, 1e9]\n";
        let with_air = BUILTIN[0].1.replace("c2z = 40e3", "c2z = 40e3\nk2r = 1.5e6\nc2r = 60e3");
        let msg = Train::from_toml_str(&format!("{with_air}\n{c2r}"), "x.toml").unwrap_err().to_string();
        assert!(msg.contains("bounds.c2r = [1, 1000000000]") && msg.contains("vehicle.c2r = 60000"), "{msg}");
        assert!(Train::from_toml_str(&format!("{}\n{c2r}", BUILTIN[0].1), "x.toml").is_ok());
        // The name heads every report: one line, not empty.
        let name = BUILTIN[0].1.lines().find(|l| l.starts_with("name = ")).unwrap();
        refused("", name, "name = \"Line one\\nLine two\"", &["name = \"Line one\\nLine two\"", "one line"]);
        refused("", name, "name = \"\"", &["name = \"\"", "a non-empty name"]);
        // A table given twice is named; a date-time is said to be one.
        refused("[vehicle]\nm_w = 1800.0\n", "", "", &["table [vehicle] given twice"]);
        let m_c = BUILTIN[0].1.lines().find(|l| l.starts_with("m_c = ")).unwrap();
        refused(
            "",
            m_c,
            "m_c = 1979-05-27T07:32:00Z",
            &["vehicle.m_c: invalid type: the date-time 1979-05-27T07:32:00Z"],
        );
    }

    #[test]
    fn key_line_is_none_for_a_missing_key() {
        assert_eq!(key_line("a = 1\n[b]\nc = [1]\n", "b.d"), None);
        assert_eq!(key_line("a = 1\n[b]\nc = [1]\n", "b.c[3]"), None);
        assert_eq!(key_line("a = 1\n[b]\nc = [1]\n", "b.c[0]"), Some(3));
    }

    #[test]
    fn body_flex_table_resolves_with_its_defaults_and_ei() {
        let t = Train::builtin("thalys").unwrap();
        let file = BodyFlexFile { bending_hz: Some(10.0), ..Default::default() };
        let (f, notes) = file.resolve(&t.vehicle, None).unwrap();
        let f = f.unwrap();
        // SPEC §9 defaults: L = 2 l_c + 6.8 m = 25.5 m for Thalys (2 l_c = 18.7 m), ζ_b = 0.02.
        assert!((f.length_m - 25.5).abs() < 1e-12);
        // Copied values, exactly.
        assert_eq!((f.damping_ratio, f.bending_hz), (DEFAULT_DAMPING_RATIO, 10.0));
        assert_eq!(notes.len(), 1, "{notes:?}");
        // EI → f_b (closed form ω_b² = EI (βL)⁴ / (m_c L³)); SPEC §9 prints EI 3.4944e9 N m² for
        // f_b = 10 Hz (5 digits: 1e-4 relative on EI, 5e-5 on f_b).
        let file = BodyFlexFile { ei_nm2: Some(3.4944e9), length_m: Some(25.5), ..Default::default() };
        let (f, notes) = file.resolve(&t.vehicle, None).unwrap();
        assert!((f.unwrap().bending_hz / 10.0 - 1.0).abs() < 5e-5 && notes.is_empty());
        // inf = rigid.
        let file = BodyFlexFile { bending_hz: Some(f64::INFINITY), ..Default::default() };
        assert_eq!(file.resolve(&t.vehicle, None).unwrap().0, None);
    }

    #[test]
    fn flags_override_the_table_key_by_key() {
        let text = format!("{}\n[body_flex]\nlength_m = 26.0\nbending_hz = 9.0\ndamping_ratio = 0.05\n", BUILTIN[0].1);
        let t = Train::from_toml_str(&text, "x.toml").unwrap();
        let o = FlexOverrides { bending_hz: Some(12.0), ..Default::default() };
        let f = o.apply(&t).unwrap().vehicle.flex.unwrap();
        assert_eq!((f.length_m, f.bending_hz, f.damping_ratio), (26.0, 12.0, 0.05));
        let o = FlexOverrides { damping_ratio: Some(0.03), length_m: Some(27.0), ..Default::default() };
        let f = o.apply(&t).unwrap().vehicle.flex.unwrap();
        assert_eq!((f.length_m, f.bending_hz, f.damping_ratio), (27.0, 9.0, 0.03));
        // A rigid train: the frequency flag is needed; the errors name the flags.
        let rigid = Train::builtin("thalys").unwrap();
        let e = FlexOverrides { damping_ratio: Some(0.03), ..Default::default() }.apply(&rigid).unwrap_err();
        assert!(e.to_string().starts_with("--bending-zeta = 0.03 is not allowed"), "{e}");
        let e = FlexOverrides { bending_hz: Some(10.0), length_m: Some(18.0), ..Default::default() }
            .apply(&rigid)
            .unwrap_err();
        assert!(e.to_string().starts_with("--body-length-m = 18 is not allowed"), "{e}");
        assert_eq!(FlexOverrides::default().apply(&rigid).unwrap(), rigid);
    }

    #[test]
    fn unknown_builtin_lists_known() {
        let msg = Train::builtin("tgv").unwrap_err().to_string();
        assert!(msg.contains("thalys") && msg.contains("manchester"), "{msg}");
    }
}
