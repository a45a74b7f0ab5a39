//! `--set KEY=VALUE` (SPEC §10): any `[vehicle]` or `[body_flex]` key of a train file set from
//! the command line, or from a sweep plan's `[vehicle]` table, for every train of a run. A
//! setting replaces the key in the train's file as written, and the file is validated again, so
//! a set value is checked exactly as one written in the file.

use crate::config::{BodyFlexFile, Train, TrainFile, VehicleFile};
use crate::error::{Error, Result};

/// The keys of `[vehicle]` that may be set [SI, as in the file].
pub const VEHICLE_KEYS: [&str; 15] = [
    "m_c",
    "i_c",
    "bogie_spacing_m",
    "m_b",
    "i_b",
    "wheelbase_m",
    "k1z",
    "c1z",
    "k2z",
    "c2z",
    "m_w",
    "k1s",
    "k2s",
    "k2r",
    "c2r",
];

/// The keys of `[body_flex]` that may be set.
pub const BODY_FLEX_KEYS: [&str; 4] = ["length_m", "bending_hz", "ei_nm2", "damping_ratio"];

/// One setting: `table.key = value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// `vehicle` or `body_flex`.
    pub table: &'static str,
    /// The key in that table.
    pub key: String,
    /// The value [SI, as in the file].
    pub value: f64,
    /// The setting as given (for messages).
    pub given: String,
}

fn known_keys() -> String {
    let v = VEHICLE_KEYS.iter().map(|k| format!("vehicle.{k}"));
    let b = BODY_FLEX_KEYS.iter().map(|k| format!("body_flex.{k}"));
    v.chain(b).collect::<Vec<_>>().join(", ")
}

impl Setting {
    /// A setting for `key` (bare, `vehicle.KEY` or `body_flex.KEY`) and `value`; `given` names it
    /// in messages.
    pub fn new(key: &str, value: f64, given: &str) -> Result<Setting> {
        let key = key.trim();
        let (table, bare) = match key.split_once('.') {
            Some(("vehicle", k)) if VEHICLE_KEYS.contains(&k) => ("vehicle", k),
            Some(("body_flex", k)) if BODY_FLEX_KEYS.contains(&k) => ("body_flex", k),
            None if VEHICLE_KEYS.contains(&key) => ("vehicle", key),
            None if BODY_FLEX_KEYS.contains(&key) => ("body_flex", key),
            _ => {
                return Err(Error::UnknownName { kind: "key for --set".into(), name: key.into(), known: known_keys() })
            }
        };
        Ok(Setting { table, key: bare.to_string(), value, given: given.to_string() })
    }

    /// Parses `KEY=VALUE` (VALUE a number; `inf` allowed where the file allows it).
    pub fn parse(text: &str) -> Result<Setting> {
        let malformed = || Error::invalid("--set", text, "KEY=VALUE with a known key and a number, e.g. --set k2s=5e6");
        let (key, value) = text.split_once('=').ok_or_else(malformed)?;
        if key.trim().is_empty() {
            return Err(malformed());
        }
        let value: f64 = value.trim().parse().map_err(|_| malformed())?;
        Setting::new(key, value, text)
    }

    /// The full key, `vehicle.k2s`.
    pub fn path(&self) -> String {
        format!("{}.{}", self.table, self.key)
    }

    fn apply(&self, file: &mut TrainFile) {
        let x = self.value;
        if self.table == "body_flex" {
            let b = file.body_flex.get_or_insert_with(BodyFlexFile::default);
            match self.key.as_str() {
                "length_m" => b.length_m = Some(x),
                "bending_hz" => b.bending_hz = Some(x),
                "ei_nm2" => b.ei_nm2 = Some(x),
                _ => b.damping_ratio = Some(x),
            }
            return;
        }
        let v: &mut VehicleFile = &mut file.vehicle;
        let slot: &mut f64 = match self.key.as_str() {
            "m_c" => &mut v.m_c,
            "i_c" => &mut v.i_c,
            "bogie_spacing_m" => &mut v.bogie_spacing_m,
            "m_b" => &mut v.m_b,
            "i_b" => &mut v.i_b,
            "wheelbase_m" => &mut v.wheelbase_m,
            "k1z" => &mut v.k1z,
            "c1z" => &mut v.c1z,
            "k2z" => &mut v.k2z,
            "c2z" => &mut v.c2z,
            "m_w" => v.m_w.insert(x),
            "k1s" => v.k1s.insert(x),
            "k2s" => v.k2s.insert(x),
            "k2r" => v.k2r.insert(x),
            _ => v.c2r.insert(x),
        };
        *slot = x;
    }
}

/// Parses every `--set` argument; a key given twice is refused.
pub fn parse_all(args: &[String]) -> Result<Vec<Setting>> {
    let mut out: Vec<Setting> = Vec::new();
    for a in args {
        let s = Setting::parse(a)?;
        if out.iter().any(|o| o.path() == s.path()) {
            return Err(Error::invalid("--set", a, format!("each key once ({} is set twice)", s.path())));
        }
        out.push(s);
    }
    Ok(out)
}

impl Train {
    /// The train with `settings` applied to its file and validated again; an invalid value is
    /// reported under the setting's name (`--set vehicle.k2s`, or the plan's key).
    pub fn with_settings(&self, settings: &[Setting]) -> Result<Train> {
        if settings.is_empty() {
            return Ok(self.clone());
        }
        let mut file = self.file.clone();
        for s in settings {
            s.apply(&mut file);
        }
        file.validate().map_err(|e| match e {
            Error::InvalidParameter { name, value, allowed } => {
                let name = match settings.iter().find(|s| name == s.path() || name.ends_with(&format!(".{}", s.key))) {
                    Some(s) => format!("{} (from {})", name, s.given),
                    None => format!(
                        "{name} (with {})",
                        settings.iter().map(|s| s.given.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                };
                Error::InvalidParameter { name, value, allowed }
            }
            other => other,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_and_apply_like_the_file() {
        let t = Train::builtin("thalys").unwrap();
        let sets = parse_all(&["k2s=5e6".into(), "vehicle.k2r = 1.5e6".into(), "c2r=60e3".into()]).unwrap();
        let u = t.with_settings(&sets).unwrap();
        let e = u.vehicle.elements;
        assert_eq!((e.k1s, e.k2s, e.k2r, e.c2r), (None, Some(5e6), Some(1.5e6), Some(60e3)));
        // k2s = 5e6 < 10 × k2z = 2.45e7: warned (SPEC §10).
        assert!(u.notes.iter().any(|n| n.starts_with("warning: k2s")), "{:?}", u.notes);
        // A [body_flex] key adds the table.
        let f = t.with_settings(&parse_all(&["bending_hz=10".into()]).unwrap()).unwrap();
        assert_eq!(f.vehicle.flex.unwrap().bending_hz.to_bits(), 10f64.to_bits());
        // A design value, checked as in the file.
        let c = t.with_settings(&parse_all(&["c2z=55e3".into()]).unwrap()).unwrap();
        assert_eq!(c.vehicle.suspension.c2z.to_bits(), 55e3f64.to_bits());
    }

    #[test]
    fn bad_settings_name_the_key_and_value() {
        let t = Train::builtin("thalys").unwrap();
        let unknown = Setting::parse("k3s=1").unwrap_err().to_string();
        assert!(
            unknown.contains("k3s") && unknown.contains("vehicle.k2s") && unknown.contains("body_flex.bending_hz"),
            "{unknown}"
        );
        for bad in ["k2s", "=5", "k2s=abc", "k2s="] {
            let e = Setting::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--set = {bad} is not allowed")), "{e}");
        }
        let twice = parse_all(&["k2s=1e7".into(), "vehicle.k2s=2e7".into()]).unwrap_err().to_string();
        assert!(twice.contains("set twice"), "{twice}");
        for (set, key) in [("k2s=-1", "vehicle.k2s"), ("k1s=inf", "vehicle.k1s"), ("k2r=1e6", "vehicle.k2r")] {
            let e = t.with_settings(&parse_all(&[set.into()]).unwrap()).unwrap_err().to_string();
            assert!(e.starts_with(key) && e.contains(set), "{set}: {e}");
        }
        let e = t.with_settings(&parse_all(&["c2r=6e4".into()]).unwrap()).unwrap_err().to_string();
        assert!(e.starts_with("vehicle.c2r") && e.contains("together with k2r"), "{e}");
    }
}
