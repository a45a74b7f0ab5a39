//! A plan file's validation into a [`Plan`]: every key checked once (ranges, names, the
//! Saltelli N and variables, trains and tracks through a [`Resolver`], the flexible body and
//! `[vehicle]` keys), each error placed at the line of its key; then the designs' generator and
//! the canonical plan the hash is taken of.

use super::*;

/// A Saltelli plan's N and variables: N a power of two in 2 … [`saltelli::MAX_POINTS`], at
/// least two variables, and N large enough that no variable's columns of A and B coincide
/// ([`saltelli::coinciding_column`]). Errors carry a text to locate the line by.
fn check_saltelli(points: u64, vars: &[DesignVar]) -> std::result::Result<(), (&'static str, Error)> {
    let bad_points = |allowed: String| Err(("points", Error::invalid("points", points, allowed)));
    if !points.is_power_of_two() || !(2..=saltelli::MAX_POINTS).contains(&points) {
        return bad_points(format!(
            "a power of two from 2 to 2^18 = {} for method = \"saltelli\" (e.g. 1024, 16384)",
            saltelli::MAX_POINTS
        ));
    }
    if vars.len() < 2 {
        let names: Vec<&str> = vars.iter().map(|v| v.name()).collect();
        return Err((
            "vars",
            Error::invalid("vars", names.join(", "), "at least two [vars.NAME] tables for method = \"saltelli\""),
        ));
    }
    if let Some(i) = saltelli::coinciding_column(vars.len(), points) {
        let mut enough = points * 2;
        while saltelli::coinciding_column(vars.len(), enough).is_some() {
            enough *= 2;
        }
        return bad_points(format!(
            "at least {enough} for method = \"saltelli\" with {} variables: with N = {points} the Sobol \
             columns of A and B for {} are the same points, so its indices would be 0 whatever the model",
            vars.len(),
            vars[i].name()
        ));
    }
    Ok(())
}

/// A variable's range in messages: "10 to 100 N s/m".
fn range_text(min: f64, max: f64, unit: &str) -> String {
    format!("{} to {} {unit}", crate::limits::num(min), crate::limits::num(max))
}

/// The 1-based line of `needle` in `text`: the key at that TOML path (`scenario.points`,
/// `trains[1]`, `vars.c2z.max`) or, when the text lacks it, at the nearest enclosing path
/// (`vars.c2z`); else the first line containing `needle`.
fn line_of(text: &str, needle: &str) -> Option<usize> {
    let mut path = needle;
    loop {
        if let Some(line) = crate::config::key_line(text, path) {
            return Some(line);
        }
        match path.rsplit_once('.') {
            Some((parent, _)) => path = parent,
            None => break,
        }
    }
    text.lines().position(|l| l.contains(needle)).map(|i| i + 1)
}

/// True when a name can go into a CSV field unquoted.
fn csv_safe(s: &str) -> bool {
    !s.is_empty() && !s.contains([',', '"', '\n', '\r'])
}

impl PlanFile {
    /// Parses the TOML text; `source_name` names the file in errors.
    pub fn parse(text: &str, source_name: &str) -> Result<PlanFile> {
        toml::from_str(text).map_err(|e| crate::util::toml_error(text, source_name, &e))
    }
}

/// How train and track names that are not built in are resolved (the command line reads
/// files; the library knows only the compiled-in trains and named spectra).
pub struct Resolver<'a> {
    /// A train entry other than a built-in key or `all`.
    pub train: &'a dyn Fn(&str) -> Result<Train>,
    /// A track entry other than a named spectrum.
    pub track: &'a dyn Fn(&str) -> Result<TrackSpectrum>,
}

impl Resolver<'static> {
    /// Built-in trains and named spectra only.
    pub fn builtin() -> Resolver<'static> {
        Resolver { train: &|k| Train::builtin(k), track: &|n| TrackSpectrum::named(n) }
    }
}

impl Plan {
    /// Parses and validates a plan with the built-in trains and spectra.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Plan> {
        Plan::from_toml_str_with(text, source_name, &Resolver::builtin())
    }

    /// Parses and validates a plan; names that are not built in go to `resolve`.
    pub fn from_toml_str_with(text: &str, source_name: &str, resolve: &Resolver) -> Result<Plan> {
        let file = PlanFile::parse(text, source_name)?;
        let at = |needle: &str, e: Error| -> Error {
            match (e, line_of(text, needle)) {
                (e @ Error::Parse { .. }, _) => e,
                (other, Some(line)) => Error::parse(source_name, line, other.to_string()),
                (other, None) => Error::Unsupported(format!("{source_name}: {other}")),
            }
        };
        Plan::from_file(file, resolve).map_err(|(needle, e)| at(&needle, e))
    }

    /// Validates a parsed plan. Errors carry a text to locate the line by.
    fn from_file(file: PlanFile, resolve: &Resolver) -> std::result::Result<Plan, (String, Error)> {
        let err = |needle: &str, e: Error| (needle.to_string(), e);
        if !csv_safe(&file.name) || file.name.contains(['/', '\\']) || file.name.starts_with('.') {
            return Err(err(
                "name",
                Error::invalid("name", &file.name, "a non-empty folder name without / \\ , \" or a leading dot"),
            ));
        }
        if file.points == 0 {
            return Err(err("points", Error::invalid("points", 0, "at least 1")));
        }
        // Trains.
        if file.trains.is_empty() {
            return Err(err("trains", Error::invalid("trains", "[]", "at least one train")));
        }
        let mut trains: Vec<Train> = Vec::new();
        for (i, t) in file.trains.iter().enumerate() {
            let here = format!("trains[{i}]");
            let t_at = |e: Error| err(&here, e);
            let got = if t == "all" {
                Train::all_builtin()
            } else if builtin_keys().contains(&t.as_str()) {
                vec![Train::builtin(t).map_err(t_at)?]
            } else if t.ends_with(".toml") {
                vec![(resolve.train)(t).map_err(t_at)?]
            } else {
                return Err(t_at(Train::builtin(t).expect_err("not a built-in key")));
            };
            for tr in got {
                if !csv_safe(&tr.key) {
                    return Err(t_at(Error::invalid("train key", &tr.key, "a key without , \" or line breaks")));
                }
                if trains.iter().any(|x| x.key == tr.key) {
                    return Err(t_at(Error::invalid("trains", &tr.key, "each train once")));
                }
                trains.push(tr);
            }
        }
        // `[vehicle]` settings (SPEC §10), applied to every train as `--set` does.
        let mut settings = Vec::new();
        for (key, value) in &file.vehicle {
            let s = Setting::new(&format!("vehicle.{key}"), *value, "the plan's [vehicle] table")
                .map_err(|e| err(&format!("vehicle.{key}"), e))?;
            settings.push(s);
        }
        for t in trains.iter_mut() {
            *t = t.with_settings(&settings).map_err(|e| {
                let msg = e.to_string();
                // The setting the message names (`vehicle.k2s = …`, `vehicle k1s/c1z = …`).
                let name = msg.split(" = ").next().unwrap_or("");
                let named =
                    |s: &&Setting| name.split(|c: char| !c.is_ascii_alphanumeric() && c != '_').any(|w| w == s.key);
                let key = settings
                    .iter()
                    .find(|s| msg.starts_with(&s.path()))
                    .or_else(|| settings.iter().find(named))
                    .map_or("[vehicle]".to_string(), |s| s.path());
                err(&key, e)
            })?;
        }
        // Variables.
        let mut vars: Vec<DesignVar> = Vec::new();
        for name in file.vars.keys() {
            if !Param::ALL.iter().any(|v| v.name() == name) {
                return Err(err(
                    &format!("vars.{name}"),
                    Error::UnknownName {
                        kind: "design variable".into(),
                        name: name.clone(),
                        known: Param::ALL.map(Param::name).join(", "),
                    },
                ));
            }
        }
        if file.vars.is_empty() {
            return Err(err(
                "vars",
                Error::invalid("vars", "none", "at least one [vars.NAME] table (k1z, c1z, k2z, c2z, bending_hz)"),
            ));
        }
        for var in Param::ALL {
            let name = var.name();
            let Some(v) = file.vars.get(name) else { continue };
            let here = format!("vars.{name}");
            if !(v.min.is_finite() && v.min > 0.0) {
                return Err(err(
                    &format!("{here}.min"),
                    Error::invalid(format!("vars.{name}.min"), v.min, "a finite value > 0 (SI)"),
                ));
            }
            if !(v.max.is_finite() && v.max > 0.0) {
                return Err(err(
                    &format!("{here}.max"),
                    Error::invalid(format!("vars.{name}.max"), v.max, "a finite value > 0 (SI)"),
                ));
            }
            if v.min >= v.max {
                return Err(err(
                    &here,
                    Error::invalid(format!("vars.{name}"), range_text(v.min, v.max, var.unit()), "min < max"),
                ));
            }
            let points = match (file.method, v.points) {
                (Method::Grid, Some(0)) => {
                    return Err(err(&here, Error::invalid(format!("vars.{name}.points"), 0, "at least 1")))
                }
                (Method::Grid, Some(p)) => p,
                (Method::Grid, None) => file.points,
                (_, Some(p)) => {
                    return Err(err(
                        &here,
                        Error::invalid(
                            format!("vars.{name}.points"),
                            p,
                            format!(
                                "a variable's own points only with method = \"grid\" (method = \"{}\" takes the plan's points)",
                                file.method.name()
                            ),
                        ),
                    ))
                }
                (_, None) => file.points,
            };
            vars.push(DesignVar { var, min: v.min, max: v.max, scale: v.scale, points });
        }
        // c2r only where every train has an air-spring reservoir.
        if let Some(v) = vars.iter().find(|v| v.var == Param::Suspension(crate::optimize::Var::C2r)) {
            if let Some(t) = trains.iter().find(|t| t.baseline().c2r.is_none()) {
                let range = range_text(v.min, v.max, v.var.unit());
                let why = format!(
                    "only with an air-spring reservoir: add k2r and c2r to a [vehicle] table of the plan (train {} has none)",
                    t.key
                );
                return Err(err("vars.c2r", Error::invalid("vars.c2r", range, why)));
            }
        }
        // Every suspension range inside the documented box around each train's baseline.
        for v in &vars {
            let Some(var) = v.var.suspension() else { continue };
            for t in &trains {
                let base = var.of_design(&t.baseline());
                if !crate::limits::box_ok(v.min / base, v.max / base) {
                    let (f0, f1) = crate::limits::BOX_FACTOR;
                    // A range given in kN (or kN/m) instead of SI units reads 1000 times low.
                    let kilo = if crate::limits::box_ok(1e3 * v.min / base, 1e3 * v.max / base) {
                        format!(
                            "; values are in SI units ({}): {} would be {}x-{}x",
                            v.var.unit(),
                            range_text(1e3 * v.min, 1e3 * v.max, v.var.unit()),
                            crate::util::round_sig(1e3 * v.min / base, 2),
                            crate::util::round_sig(1e3 * v.max / base, 2)
                        )
                    } else {
                        String::new()
                    };
                    return Err(err(
                        &format!("vars.{}", v.name()),
                        Error::invalid(
                            format!("vars.{}", v.name()),
                            range_text(v.min, v.max, v.var.unit()),
                            format!(
                                "a range within {}x-{}x the baseline of train {} ({} {}){kilo}",
                                crate::limits::num(f0),
                                crate::limits::num(f1),
                                t.key,
                                crate::limits::num(base),
                                v.var.unit()
                            ),
                        ),
                    ));
                }
            }
        }
        // The flexible body: the plan's table over every train's own, key by key (as `--set
        // body_flex.KEY`), the bending frequency as a variable.
        let bending = vars.iter().find(|v| v.var == Param::BendingHz).cloned();
        let mut notes = Vec::new();
        // Per train: whether its body has a frequency of its own (else the variable's stands in,
        // and there is no body as built).
        let mut own_frequency: Vec<bool> = trains.iter().map(|t| t.vehicle.flex.is_some()).collect();
        if let Some(plan_table) = &file.body_flex {
            for (t, own) in trains.iter_mut().zip(own_frequency.iter_mut()) {
                let b = plan_table.over(t.file.body_flex.as_ref());
                *own = b.bending_hz.is_some() || b.ei_nm2.is_some();
                let (flex, n) = b.resolve(&t.vehicle, bending.as_ref().map(|v| v.min)).map_err(|e| {
                    let needle = match &e {
                        Error::InvalidParameter { name, .. } => {
                            name.rsplit('.').next().unwrap_or("body_flex").to_string()
                        }
                        _ => "body_flex".to_string(),
                    };
                    (needle, e)
                })?;
                t.vehicle = t.vehicle.with_flex(flex).validated().map_err(|e| ("body_flex".to_string(), e))?;
                t.notes = n;
                t.notes.extend(element_notes(&t.vehicle));
            }
        }
        // A body without a frequency of its own takes the variable's: no body as built.
        let built_bodies: Vec<_> = trains
            .iter()
            .zip(&own_frequency)
            .map(|(t, own)| if bending.is_some() && !own { None } else { t.vehicle.flex })
            .collect();
        if let Some(b) = &bending {
            if let Some(t) = trains.iter().find(|t| t.vehicle.flex.is_none()) {
                return Err(err(
                    "vars.bending_hz",
                    Error::invalid(
                        "vars.bending_hz",
                        range_text(b.min, b.max, b.var.unit()),
                        format!(
                            "only for a flexible body: add a [body_flex] table to the plan (train {} is rigid)",
                            t.key
                        ),
                    ),
                ));
            }
            for hz in [b.min, b.max] {
                crate::limits::in_range("vars.bending_hz", hz, crate::limits::BENDING_HZ, "a bending frequency", "Hz")
                    .map_err(|e| err("vars.bending_hz", e))?;
            }
            // The body at the range's lower end, so the trains' canonical data do not depend on
            // the file's bending_hz (every case replaces it).
            for t in trains.iter_mut() {
                let f = t.vehicle.flex.expect("checked above");
                for hz in [b.max, b.min] {
                    let body = crate::model::flex::BodyFlex { bending_hz: hz, ..f };
                    t.vehicle = t.vehicle.with_flex(Some(body)).validated().map_err(|e| {
                        let e = Error::Unsupported(format!("vars.bending_hz at {} Hz: {e}", crate::limits::num(hz)));
                        err("vars.bending_hz", e)
                    })?;
                }
            }
            let probe = crate::model::flex::BodyFlex { bending_hz: b.min, length_m: 1.0, damping_ratio: 0.02 };
            let high = crate::model::flex::BodyFlex { bending_hz: b.max, ..probe };
            for w in [probe.warning(), high.warning()].into_iter().flatten() {
                notes.push(format!("warning: vars.bending_hz: {w}"));
            }
        }
        for t in &trains {
            for n in &t.notes {
                notes.push(format!("{n} [train {}]", t.key));
            }
        }
        // Designs per scenario.
        if file.method == Method::Saltelli {
            check_saltelli(file.points, &vars).map_err(|(needle, e)| err(needle, e))?;
        }
        let designs = match file.method {
            Method::Grid => vars.iter().try_fold(1u64, |acc, v| acc.checked_mul(v.points)),
            Method::Saltelli => Some(file.points * (vars.len() as u64 + 2)),
            _ => Some(file.points),
        };
        // The designs the points make (a grid's are the product of every variable's points).
        let made = match file.method {
            Method::Grid if vars.len() > 1 => {
                let product = vars.iter().map(|v| v.points as f64).product::<f64>();
                format!(" (here {product:.3e} designs per scenario)")
            }
            _ => String::new(),
        };
        let too_big = Error::invalid("points", file.points, format!("a plan of at most {MAX_CASES} cases{made}"));
        let designs = designs.filter(|&d| d <= MAX_CASES).ok_or_else(|| err("points", too_big.clone()))?;
        let sampler = match file.method {
            Method::Grid => Sampler::Grid(
                vars.iter()
                    .map(|v| {
                        if v.points <= GRID_TABLE {
                            (0..v.points).map(|i| v.grid_value(i)).collect()
                        } else {
                            Vec::new()
                        }
                    })
                    .collect(),
            ),
            Method::Lhs => {
                if designs > u64::from(u32::MAX) {
                    return Err(err("points", Error::invalid("points", designs, "at most 2^32 − 1 for lhs")));
                }
                Sampler::Lhs(std::sync::OnceLock::new())
            }
            Method::Sobol => {
                if designs > 1u64 << crate::sweep::sobol::BITS {
                    return Err(err("points", Error::invalid("points", designs, "at most 2^32 for sobol")));
                }
                Sampler::Sobol(Sobol::new(vars.len()))
            }
            Method::Saltelli => Sampler::Saltelli(Saltelli::new(vars.len())),
        };
        // Scenario.
        let sc = &file.scenario;
        let band = match sc.wavelength_m {
            Some([a, b]) => WavelengthBand::new(a, b).map_err(|e| err("scenario.wavelength_m", e))?,
            None => WavelengthBand::default_band(),
        };
        let track_names = sc.tracks.clone().unwrap_or_else(|| vec!["german-low".to_string()]);
        if track_names.is_empty() {
            return Err(err("scenario.tracks", Error::invalid("scenario.tracks", "[]", "at least one track")));
        }
        let mut tracks = Vec::new();
        for (i, t) in track_names.iter().enumerate() {
            let here = format!("scenario.tracks[{i}]");
            let err = |_: &str, e: Error| err(&here, e);
            if !csv_safe(t) {
                return Err(err(t, Error::invalid("scenario.tracks", t, "a name without , \" or line breaks")));
            }
            let s = if TrackSpectrum::KNOWN.contains(&t.as_str()) || !t.ends_with(".csv") {
                TrackSpectrum::named(t)
            } else {
                (resolve.track)(t)
            }
            .map_err(|e| err(t, e))?;
            s.check_band(&band).map_err(|e| err(t, e))?;
            if tracks.iter().any(|(n, _): &(String, TrackSpectrum)| n == t) {
                return Err(err(t, Error::invalid("scenario.tracks", t, "each track once")));
            }
            tracks.push((t.clone(), s));
        }
        if let Some(speeds) = &sc.speeds_kmh {
            if speeds.is_empty() {
                return Err(err(
                    "scenario.speeds_kmh",
                    Error::invalid("scenario.speeds_kmh", "[]", "at least one speed"),
                ));
            }
            for (i, &v) in speeds.iter().enumerate() {
                let here = format!("scenario.speeds_kmh[{i}]");
                let err = |_: &str, e: Error| err(&here, e);
                if !(v.is_finite() && v > 0.0) {
                    return Err(err("speeds_kmh", Error::invalid("scenario.speeds_kmh", v, "finite speeds > 0 km/h")));
                }
                crate::limits::speed_kmh("scenario.speeds_kmh", v).map_err(|e| err("speeds_kmh", e))?;
                if speeds[..i].iter().any(|w| w.to_bits() == v.to_bits()) {
                    return Err(err("speeds_kmh", Error::invalid("scenario.speeds_kmh", v, "each speed once")));
                }
            }
        }
        let rank_points = match &sc.points {
            None => vec![Point::Centre],
            Some(p) if p.is_empty() => {
                return Err(err("scenario.points", Error::invalid("scenario.points", "[]", "at least one point")))
            }
            Some(p) => p.clone(),
        };
        for (i, r) in rank_points.iter().enumerate() {
            if rank_points[..i].contains(r) {
                return Err(err(
                    &format!("scenario.points[{i}]"),
                    Error::invalid("scenario.points", r.name(), "each point once"),
                ));
            }
        }
        let objective = file.objective.unwrap_or(Index::Wz);
        let best = file.best.unwrap_or(10);
        if best == 0 {
            return Err(err("best", Error::invalid("best", 0, "at least 1")));
        }
        let mut scenarios = Vec::new();
        for (ti, t) in trains.iter().enumerate() {
            let speeds = sc.speeds_kmh.clone().unwrap_or_else(|| vec![round_sig(t.service_speed_kmh(), 12)]);
            for v in speeds {
                for tk in 0..tracks.len() {
                    scenarios.push(PlanScenario { train: ti, speed_kmh: v, track: tk });
                }
            }
        }
        let total = (scenarios.len() as u64).checked_mul(designs).filter(|&t| t <= MAX_CASES);
        if total.is_none() {
            return Err(err("points", too_big));
        }
        let vars_of: Vec<Param> = vars.iter().map(|v| v.var).collect();
        let mut plan = Plan {
            file,
            trains,
            tracks,
            band,
            vars,
            scenarios,
            designs,
            rank_points,
            objective,
            best,
            notes,
            built_bodies,
            sampler,
            layout: Layout::new(&vars_of),
            canonical: String::new(),
            hash: String::new(),
        };
        plan.canonical = plan.canonical_json();
        plan.hash = format!("sha256:{:x}", Sha256::digest(plan.canonical.as_bytes()));
        Ok(plan)
    }
}
