//! The analysis report of one design on one scenario (`rideopt analyze`): JSON value, readable
//! text and the spectra behind it as CSV. Writers take any `io::Write`; nothing here touches a
//! file.

use crate::comfort::acceleration_weights_squared;
use crate::comfort::iso::iso_comfort_label;
use crate::comfort::sperling::{ride_quality_grade, sperling_scale_label, SPERLING_BAND_HZ};
use crate::config::Train;
use crate::evaluate::{Evaluation, PointIndices, Scenario, POINT_NAMES};
use crate::model::modal::Modes;
use crate::model::{Suspension, Vehicle};
use crate::response::freq::{log_frequencies, track_harmonic};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::io::{self, Write};

/// The model's known limitations (SPEC §8), in one line.
pub const LIMITATIONS: &str = "Limitations: rigid track and wheelsets; vertical plane only (no lateral dynamics, \
so N_MV,z only); one (symmetric) car-body bending mode at most; linear suspension (no bump stops, no \
amplitude-dependent friction; damper end stiffness and the air spring's frequency dependence only when given: \
k1s, k2s, k2r, c2r). Without [body_flex] the car body is rigid: its first vertical \
bending mode (6-12 Hz in long light high-speed car bodies) often governs Wz at the centre, so rigid-body results \
there are a lower bound.";

/// The flexible body's data as reported (SPEC §9 "Outputs"): L, f_b, ζ_b, EI, φ_c, the modal
/// mass μ m_c and the coupled (damped) bending entry's |λ|/2π and ζ from `modes` (the modal
/// analysis of the design being reported); `null` for a rigid body.
pub fn body_flex_json(vehicle: &Vehicle, modes: &Modes) -> Value {
    let Some(f) = vehicle.flex else {
        return Value::Null;
    };
    let coupled = modes.damped_bending();
    json!({
        "length_m": f.length_m,
        "bending_hz": f.bending_hz,
        "damping_ratio": f.damping_ratio,
        "ei_nm2": f.ei(vehicle.m_c),
        "phi_pivot": f.phi_at(vehicle.l_c),
        "modal_mass_kg": f.modal_mass(vehicle.m_c),
        "coupled_freq_hz": coupled.map(|d| d.freq_hz),
        "coupled_damping_ratio": coupled.map(|d| d.damping_ratio),
    })
}

/// SPEC §10's suspension elements as reported: `{k1s, k2s, k2r, c2r}` [SI], `null` for each
/// element absent (ideal dashpots, no air-spring reservoir).
pub fn elements_json(vehicle: &Vehicle) -> Value {
    let e = &vehicle.elements;
    json!({ "k1s": e.k1s, "k2s": e.k2s, "k2r": e.k2r, "c2r": e.c2r })
}

/// [`body_text`] with the vehicle's own modal analysis (run only for a flexible body).
pub fn vehicle_body_text(vehicle: &Vehicle) -> String {
    if vehicle.flex.is_some() {
        body_text(vehicle, &crate::model::modal::modes(vehicle))
    } else {
        body_text(vehicle, &Modes::default())
    }
}

/// The car body in words for the scenario lines (SPEC §9): "rigid body", or "flexible body:"
/// with f_b, the coupled bending entry of `modes` (|λ|/2π and ζ), ζ_b, L and EI.
pub fn body_text(vehicle: &Vehicle, modes: &Modes) -> String {
    let Some(f) = vehicle.flex else {
        return "rigid body".into();
    };
    let coupled = match modes.damped_bending() {
        Some(d) => format!(" (coupled {:.2} Hz, zeta {:.3})", d.freq_hz, d.damping_ratio),
        None => String::new(),
    };
    format!(
        "flexible body: f_b {} Hz{coupled}, zeta_b {}, L {} m, EI {:.4e} N m^2, phi_c {:.5}",
        crate::util::round_sig(f.bending_hz, 6),
        crate::util::round_sig(f.damping_ratio, 6),
        crate::util::round_sig(f.length_m, 6),
        f.ei(vehicle.m_c),
        f.phi_at(vehicle.l_c)
    )
}

/// The scenario as reported in every output.
pub fn scenario_json(sc: &Scenario) -> Value {
    json!({
        "speed_kmh": crate::util::round_sig(sc.spec.speed * 3.6, 12),
        "track": sc.spec.spectrum.name(),
        "wavelength_m": [sc.spec.band.min_m, sc.spec.band.max_m],
        "excited_band_hz": [sc.excited_hz.0, sc.excited_hz.1],
        "psd_convention": "one-sided; spatial S in m^2/(rad/m); G_t(f) = (2 pi/v) S(2 pi f/v) in m^2/Hz; wheelsets delayed by d_j/v and summed coherently",
        "box": [sc.spec.box_lo, sc.spec.box_hi],
        "frequency_nodes": sc.node_count(),
    })
}

/// Modal table as JSON (SPEC §1).
pub fn modes_json(m: &Modes) -> Value {
    let mut v = json!({
        "undamped_hz": m.undamped.iter().map(|u| u.freq_hz).collect::<Vec<_>>(),
        "undamped": m.undamped.iter().map(|u| json!({"kind": u.kind, "freq_hz": u.freq_hz, "body_share": u.body_share})).collect::<Vec<_>>(),
        "damped": m.damped.iter().map(|d| {
            let mut e = json!({
                "kind": d.kind, "freq_hz": d.freq_hz, "damped_freq_hz": d.damped_freq_hz,
                "damping_ratio": d.damping_ratio, "overdamped": d.overdamped, "body_share": d.body_share,
            });
            // SPEC §10: a root whose energy sits mostly in a series branch names it.
            if let (Some(b), Value::Object(o)) = (d.branch, &mut e) {
                o.insert("branch".into(), json!(b));
            }
            e
        }).collect::<Vec<_>>(),
    });
    // SPEC §10: with suspension elements the undamped table uses the static stiffnesses.
    if let (Some(note), Value::Object(o)) = (m.undamped_note(), &mut v) {
        o.insert("undamped_note".into(), json!(note));
    }
    // SPEC §9: the coupled bending entry of a flexible body (absent for a rigid body).
    if let (Some(d), Value::Object(o)) = (m.damped_bending(), &mut v) {
        o.insert("coupled_bending".into(), json!({"freq_hz": d.freq_hz, "damping_ratio": d.damping_ratio}));
    }
    v
}

/// Suspension parameters as JSON [SI].
pub fn params_json(s: &Suspension) -> Value {
    match s.c2r {
        None => json!({ "k1z": s.k1z, "c1z": s.c1z, "k2z": s.k2z, "c2z": s.c2z }),
        Some(c2r) => json!({ "k1z": s.k1z, "c1z": s.c1z, "k2z": s.k2z, "c2z": s.c2z, "c2r": c2r }),
    }
}

/// Names of the body-end points of a flexible body (SPEC §9 "Outputs": x = +L/2, −L/2).
pub const END_POINT_NAMES: [&str; 2] = ["front_end", "rear_end"];

/// The reported points of an evaluation: centre, front, rear, then the body ends when
/// `Evaluation::ends` holds them.
pub fn named_points(e: &Evaluation) -> Vec<(&'static str, &PointIndices)> {
    let mut v: Vec<_> = POINT_NAMES.iter().copied().zip(e.points.iter()).collect();
    if let Some(ends) = &e.ends {
        v.extend(END_POINT_NAMES.iter().copied().zip(ends.iter()));
    }
    v
}

/// The evaluation as JSON, SI units (the shape of `analyze --json`).
pub fn evaluation_json(e: &Evaluation) -> Value {
    let mut points = serde_json::Map::new();
    for (name, pi) in named_points(e) {
        points.insert(
            name.to_string(),
            json!({
                "x_m": pi.x_m, "wz": pi.wz, "wz_seed": pi.wz_seed, "a_rms": pi.a_rms,
                "aw_sperling": pi.aw_sperling, "aw_wk": pi.aw_wk, "aw_wb": pi.aw_wb,
                "wz_scale": sperling_scale_label(pi.wz), "ride_quality": ride_quality_grade(pi.wz),
                "iso2631_comfort": iso_comfort_label(pi.aw_wk),
            }),
        );
    }
    json!({
        "points": points,
        "secondary_stroke_rms_m": e.secondary_stroke_rms,
        "secondary_stroke_3sigma_m": e.secondary_stroke_rms.map(|x| 3.0 * x),
        "primary_stroke_rms_m": e.primary_stroke_rms,
        "primary_stroke_3sigma_m": e.primary_stroke_rms.map(|x| 3.0 * x),
        "wheel_load_rms_n": e.wheel_load_rms,
        "wheel_load_ratio_3sigma": e.wheel_load_ratio_3sigma,
    })
}

/// Warnings a user must see about a scenario (FRA speed limits, missing wheelset mass).
pub fn scenario_warnings(sc: &Scenario) -> Vec<String> {
    let mut w = Vec::new();
    if let Some(max) = sc.spec.spectrum.max_speed_kmh() {
        let v = sc.spec.speed * 3.6;
        if v > max + 1e-9 {
            w.push(format!(
                "track {} is defined for speeds up to {max} km/h; {v:.0} km/h is outside its range",
                sc.spec.spectrum.name()
            ));
        }
    }
    if sc.vehicle.m_w.is_none() {
        w.push("no wheelset mass given: the dynamic wheel load is the suspension (primary force) part only".into());
    }
    if sc.excited_hz.1 < SPERLING_BAND_HZ.0 || sc.excited_hz.0 > SPERLING_BAND_HZ.1 {
        w.push(format!(
            "the excited band {:.3}-{:.3} Hz misses the Sperling band 0.5-30 Hz: wz is 0",
            sc.excited_hz.0, sc.excited_hz.1
        ));
    }
    w
}

/// The whole `analyze --json` object.
pub fn analysis_json(train: &Train, sc: &Scenario, design: &Suspension, e: &Evaluation, modes: &Modes) -> Value {
    let mut v = json!({
        "train": train.key,
        "train_name": train.name,
        "tool": format!("rideopt {}", env!("CARGO_PKG_VERSION")),
        "scenario": scenario_json(sc),
        "params": params_json(design),
        "modes": modes_json(modes),
        "body_flex": body_flex_json(&sc.vehicle, modes),
        "elements": elements_json(&sc.vehicle),
        // Per-element multipliers ([element_factors]; all 1 for a symmetric vehicle).
        "element_factors": sc.vehicle.factors,
        "wheelset_mass_kg": sc.vehicle.m_w,
        "static_wheel_load_n": sc.static_wheel_load(),
        "warnings": scenario_warnings(sc),
        "limitations": LIMITATIONS,
    });
    if let (Value::Object(m), Value::Object(ev)) = (&mut v, evaluation_json(e)) {
        m.extend(ev);
    }
    v
}

/// Modal table as text.
pub fn modes_text(m: &Modes) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "Undamped natural frequencies (K phi = w^2 M phi per block):");
    for u in &m.undamped {
        let _ = writeln!(s, "  {:<26} {:>8.4} Hz   body share {:>5.3}", u.kind, u.freq_hz, u.body_share);
    }
    if let Some(note) = m.undamped_note() {
        let _ = writeln!(s, "  ({note})");
    }
    let _ = writeln!(s, "Damped modes (eigenvalues of the first-order system):");
    let _ = writeln!(s, "  {:<26} {:>9} {:>11} {:>8}", "mode", "|l|/2pi Hz", "Im l/2pi Hz", "zeta");
    for d in &m.damped {
        let _ = writeln!(
            s,
            "  {:<26} {:>9.4} {:>11.4} {:>8.4}{}",
            d.kind,
            d.freq_hz,
            d.damped_freq_hz,
            d.damping_ratio,
            if d.overdamped { "  (real root, overdamped)" } else { "" },
        );
        if let Some(b) = d.branch {
            let _ = writeln!(s, "    (energy mostly in the {b})");
        }
    }
    if let Some(d) = m.damped_bending() {
        let _ =
            writeln!(s, "  coupled body bending (SPEC 9): {:.4} Hz (|l|/2pi), zeta {:.4}", d.freq_hz, d.damping_ratio);
    }
    s
}

/// Indices, strokes and wheel loads as text.
pub fn evaluation_text(e: &Evaluation) -> String {
    let mut s = String::new();
    // The point column fits "front_end" when the body ends are listed.
    let w = if e.ends.is_some() { 9 } else { 7 };
    let _ = writeln!(
        s,
        "  {:<w$} {:>7} {:>7} {:>9} {:>9} {:>9} {:>9}  Sperling scale / ride quality (GB 5599) / ISO 2631",
        "point", "Wz", "Wz-seed", "a_rms", "aw_Bv", "aw_Wk", "aw_Wb"
    );
    for (name, pi) in named_points(e) {
        let _ = writeln!(
            s,
            "  {:<w$} {:>7.4} {:>7.4} {:>9.5} {:>9.5} {:>9.5} {:>9.5}  {} / {} / {}",
            name,
            pi.wz,
            pi.wz_seed,
            pi.a_rms,
            pi.aw_sperling,
            pi.aw_wk,
            pi.aw_wb,
            sperling_scale_label(pi.wz),
            ride_quality_grade(pi.wz),
            iso_comfort_label(pi.aw_wk)
        );
    }
    let _ = writeln!(
        s,
        "  (accelerations in m/s^2, rms over the excited band; Wz = 4.42 aw_Bv^0.3, Wz-seed = 4.42 a_rms^0.3)"
    );
    let mm = |x: &[f64]| x.iter().map(|v| format!("{:.4}", v * 1e3)).collect::<Vec<_>>().join(", ");
    let _ = writeln!(s, "Strokes, rms [mm] (3 sigma = 3 x rms):");
    let _ = writeln!(s, "  secondary front, rear:       {}", mm(&e.secondary_stroke_rms));
    let _ = writeln!(s, "  primary wheelsets 1-4:       {}", mm(&e.primary_stroke_rms));
    let _ = writeln!(s, "Dynamic wheel load:");
    let _ = writeln!(
        s,
        "  rms [kN] wheelsets 1-4:      {}",
        e.wheel_load_rms.iter().map(|v| format!("{:.3}", v / 1e3)).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(
        s,
        "  3 sigma / Q0 wheelsets 1-4:  {}",
        e.wheel_load_ratio_3sigma.iter().map(|v| format!("{v:.5}")).collect::<Vec<_>>().join(", ")
    );
    s
}

/// The scenario in one line: speed, track, band, excited band, grid size and its box, and the car
/// body ([`body_text`], its coupled bending entry for the scenario's own suspension).
pub fn scenario_line(sc: &Scenario) -> String {
    scenario_line_body(sc, &vehicle_body_text(&sc.vehicle))
}

/// [`scenario_line`] with the car body given in words; the suspension elements follow it
/// ([`crate::model::ElementOptions::describe`]).
fn scenario_line_body(sc: &Scenario, body: &str) -> String {
    format!(
        "{:.1} km/h, track {}, wavelengths {}-{} m, excited band {:.3}-{:.2} Hz, {} frequency nodes (grid for box {:.3}x-{:.3}x), {body}, {}",
        sc.spec.speed * 3.6,
        sc.spec.spectrum.name(),
        sc.spec.band.min_m,
        sc.spec.band.max_m,
        sc.excited_hz.0,
        sc.excited_hz.1,
        sc.node_count(),
        sc.spec.box_lo,
        sc.spec.box_hi,
        sc.vehicle.elements.describe()
    )
}

/// The readable `analyze` report.
pub fn analysis_text(train: &Train, sc: &Scenario, design: &Suspension, e: &Evaluation, modes: &Modes) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "rideopt analyze: {} ({})", train.name, train.key);
    if let Some(n) = &train.note {
        let _ = writeln!(s, "  note: {n}");
    }
    let _ = writeln!(s, "Scenario: {}", scenario_line_body(sc, &body_text(&sc.vehicle, modes)));
    let _ = writeln!(
        s,
        "Suspension: k1z {:.4e} N/m, c1z {:.4e} N s/m, k2z {:.4e} N/m, c2z {:.4e} N s/m",
        design.k1z, design.c1z, design.k2z, design.c2z
    );
    s += &modes_text(modes);
    let _ = writeln!(s, "Comfort at the car body:");
    s += &evaluation_text(e);
    for w in scenario_warnings(sc) {
        let _ = writeln!(s, "warning: {w}");
    }
    let _ = writeln!(s, "{LIMITATIONS}");
    s
}

/// The list of `rideopt trains`: key figures of each train, one line each, with a header and a
/// closing note.
pub fn trains_text(trains: &[Train]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<11} {:<42} {:>8} {:>8} {:>6} {:>9} {:>9} {:>9} {:>9} {:>8} {:>9}",
        "key",
        "name",
        "m_c kg",
        "2l_c m",
        "2l_b m",
        "k1z N/m",
        "c1z Ns/m",
        "k2z N/m",
        "c2z Ns/m",
        "v km/h",
        "bounce Hz"
    );
    for t in trains {
        let v = &t.vehicle;
        let p = &v.suspension;
        let _ = writeln!(
            s,
            "{:<11} {:<42} {:>8.0} {:>8.2} {:>6.2} {:>9.3e} {:>9.3e} {:>9.3e} {:>9.3e} {:>8.0} {:>9.4}",
            t.key,
            t.name,
            v.m_c,
            2.0 * v.l_c,
            2.0 * v.l_b,
            p.k1z,
            p.c1z,
            p.k2z,
            p.c2z,
            t.service_speed_kmh(),
            crate::model::modal::modes(v).body_bounce_hz()
        );
    }
    let _ = writeln!(
        s,
        "(bounce Hz: undamped body bounce frequency; all trains are compiled in and usable with --train KEY or --train all)"
    );
    s
}

/// The header of the spectra CSV (README "Output columns": `QUANTITY[_WEIGHTING]_STATISTIC_
/// LOCATION_UNIT`, `frf` = |H| per unit track amplitude, `psd` = one-sided PSD).
/// The header of `psd.csv`; with `ends` (a flexible body) the body ends' columns follow the
/// rigid ones (so a rigid table's columns keep their places).
fn psd_csv_header(ends: bool) -> Vec<String> {
    let mut header = vec!["f_hz".to_string(), "track_psd_m2_per_hz".to_string()];
    for p in POINT_NAMES {
        header.push(format!("acc_frf_{p}_m_s2_per_m"));
    }
    header.extend(["front", "rear"].map(|e| format!("secondary_stroke_frf_{e}_m_per_m")));
    header.extend((1..=4).map(|j| format!("primary_stroke_frf_{j}_m_per_m")));
    header.extend((1..=4).map(|j| format!("primary_force_frf_{j}_n_per_m")));
    let psd = |header: &mut Vec<String>, p: &str| {
        for k in ["acc", "acc_bv", "acc_wk", "acc_wb"] {
            header.push(format!("{k}_psd_{p}_m2_s4_per_hz"));
        }
    };
    for p in POINT_NAMES {
        psd(&mut header, p);
    }
    if ends {
        for p in END_POINT_NAMES {
            header.push(format!("acc_frf_{p}_m_s2_per_m"));
        }
        for p in END_POINT_NAMES {
            psd(&mut header, p);
        }
    }
    header
}

/// Writes the spectra behind an analysis as CSV: for `n` log-spaced frequencies over the
/// excited band, the input PSD G_t, |H| of every output per unit track amplitude (with the
/// wheelbase delays) and the response PSDs of the body acceleration at each point, unweighted
/// and weighted (B_v, Wk, Wb; zero outside each weighting's band), and for a flexible body the
/// same at its ends (SPEC §9). One header line, no comments (`pd.read_csv` reads it as it is);
/// the scenario is in the analysis report. An end row of the band whose G_t comes out 0 (f =
/// v/λ computed back from the edge fell just outside it) takes G_t 1e-12 inside the band.
pub fn write_psd_csv(mut w: impl Write, vehicle: &Vehicle, sc: &Scenario, n: usize) -> io::Result<()> {
    let ends = vehicle.flex.is_some();
    let header = psd_csv_header(ends);
    writeln!(w, "{}", header.join(","))?;
    let (lo, hi) = sc.excited_hz;
    for f in log_frequencies(lo, hi, n) {
        let h = track_harmonic(vehicle, f, sc.spec.speed);
        let g = match sc.spec.spectrum.temporal_psd(f, sc.spec.speed, &sc.spec.band) {
            0.0 => {
                let inside = f.clamp(lo * (1.0 + 1e-12), hi * (1.0 - 1e-12));
                sc.spec.spectrum.temporal_psd(inside, sc.spec.speed, &sc.spec.band)
            }
            g => g,
        };
        let weights = acceleration_weights_squared(f);
        let mut row = vec![f, g];
        row.extend(h.accel.iter().map(|x| x.norm()));
        row.extend(h.secondary_stroke.iter().map(|x| x.norm()));
        row.extend(h.primary_stroke.iter().map(|x| x.norm()));
        row.extend(h.primary_force.iter().map(|x| x.norm()));
        let psd = |row: &mut Vec<f64>, a: &num_complex::Complex64| {
            let ga = a.norm_sqr() * g;
            row.extend(weights.map(|w| ga * w));
        };
        h.accel.iter().for_each(|a| psd(&mut row, a));
        if ends {
            row.extend(h.accel_ends.iter().map(|x| x.norm()));
            h.accel_ends.iter().for_each(|a| psd(&mut row, a));
        }
        writeln!(w, "{}", row.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(","))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    //! The flexible-body additions of SPEC §9 "Outputs": the `body_flex` object against closed
    //! forms and SPEC §9's reference values, the body-end points, the modal-table lines.
    use super::*;
    use crate::model::flex::{modal_mass_factor, BETA_L};
    use crate::model::modal::modes;
    use crate::model::BodyFlex;
    use std::f64::consts::PI;

    fn thalys() -> Vehicle {
        Train::builtin("thalys").unwrap().vehicle
    }

    /// SPEC §9 reference case: Thalys, L 25.5 m, f_b 10 Hz, ζ_b 0.02.
    fn thalys_flex() -> Vehicle {
        thalys().with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: 10.0, damping_ratio: 0.02 }))
    }

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    #[test]
    fn body_flex_object_meets_the_closed_forms_and_spec_9() {
        let v = thalys_flex();
        let j = body_flex_json(&v, &modes(&v));
        let get = |k: &str| j[k].as_f64().unwrap_or_else(|| panic!("{k} missing in {j}"));
        assert_eq!(get("length_m").to_bits(), 25.5f64.to_bits());
        assert_eq!(get("bending_hz").to_bits(), 10.0f64.to_bits());
        assert_eq!(get("damping_ratio").to_bits(), 0.02f64.to_bits());
        // EI = ω_b² m_c L³ / (βL)⁴ (SPEC §9), to round-off; SPEC §9 gives 3.4944e9 N m² (0.2 %).
        let ei = (2.0 * PI * 10.0f64).powi(2) * v.m_c * 25.5f64.powi(3) / BETA_L.powi(4);
        assert!(rel(get("ei_nm2"), ei) < 1e-12 && rel(get("ei_nm2"), 3.4944e9) < 2e-3, "{j}");
        // φ_c = φ(l_c/L) = −0.63528 (SPEC §9, 5 digits).
        assert!((get("phi_pivot") + 0.63528).abs() < 5e-6, "{j}");
        // μ m_c with μ = 0.676685 (SPEC §9, 6 digits) and the quadrature's μ to round-off.
        assert!(rel(get("modal_mass_kg"), 0.676685 * v.m_c) < 1e-5);
        assert!(rel(get("modal_mass_kg"), modal_mass_factor() * v.m_c) < 1e-12);
        // Coupled (damped) bending entry: 10.0765 Hz, ζ 0.0397 (SPEC §9, 0.2 %).
        assert!(rel(get("coupled_freq_hz"), 10.0765) < 2e-3, "{j}");
        assert!(rel(get("coupled_damping_ratio"), 0.0397) < 2e-3, "{j}");
        assert_eq!(j.as_object().unwrap().len(), 8);
        assert!(body_flex_json(&thalys(), &modes(&thalys())).is_null());
    }

    #[test]
    fn body_text_says_rigid_or_gives_the_bending_data() {
        assert_eq!(vehicle_body_text(&thalys()), "rigid body");
        let t = vehicle_body_text(&thalys_flex());
        // SPEC §9: coupled 10.0765 Hz, ζ 0.0397, EI 3.4944e9 N m², φ_c −0.63528 at the text's
        // precision.
        assert_eq!(
            t,
            "flexible body: f_b 10 Hz (coupled 10.08 Hz, zeta 0.040), zeta_b 0.02, L 25.5 m, EI 3.4944e9 N m^2, \
             phi_c -0.63528"
        );
    }

    #[test]
    fn modal_tables_list_seven_undamped_entries_and_the_coupled_bending_mode() {
        let m = modes(&thalys_flex());
        let j = modes_json(&m);
        assert_eq!(j["undamped"].as_array().unwrap().len(), 7);
        assert!(j["undamped"].as_array().unwrap().iter().any(|u| u["kind"] == "body bending"));
        assert!(rel(j["coupled_bending"]["freq_hz"].as_f64().unwrap(), 10.0765) < 2e-3);
        assert!(rel(j["coupled_bending"]["damping_ratio"].as_f64().unwrap(), 0.0397) < 2e-3);
        let t = modes_text(&m);
        assert_eq!(t.matches("body bending").count(), 3, "undamped, damped and the coupled line:\n{t}");
        assert!(t.contains("coupled body bending (SPEC 9): 10.07"), "{t}");
        let rigid = modes(&thalys());
        assert!(modes_json(&rigid).get("coupled_bending").is_none());
        assert!(!modes_text(&rigid).contains("bending"));
    }

    #[test]
    fn body_ends_are_reported_beside_the_standard_points() {
        // Evaluation built by hand (as the flexible evaluate fills it): x = ±L/2 at the ends.
        let mut e = Evaluation::default();
        for (p, x) in e.points.iter_mut().zip([0.0, 9.35, -9.35]) {
            p.x_m = x;
        }
        let rigid = evaluation_json(&e);
        assert_eq!(rigid["points"].as_object().unwrap().len(), 3);
        assert!(!evaluation_text(&e).contains("front_end"));
        let mut ends = [PointIndices::default(); 2];
        ends[0].x_m = 12.75;
        ends[0].wz = 4.0;
        ends[1].x_m = -12.75;
        ends[1].wz = 4.5;
        e.ends = Some(ends);
        let j = evaluation_json(&e);
        let pts = j["points"].as_object().unwrap();
        assert_eq!(pts.len(), 5);
        assert_eq!(pts["front_end"]["x_m"].as_f64(), Some(12.75));
        assert_eq!(pts["rear_end"]["x_m"].as_f64(), Some(-12.75));
        assert_eq!(pts["rear_end"]["wz"].as_f64(), Some(4.5));
        assert_eq!(pts["front"]["x_m"].as_f64(), Some(9.35));
        let t = evaluation_text(&e);
        assert!(t.lines().any(|l| l.trim_start().starts_with("front_end") && l.contains("4.0000")), "{t}");
        assert!(t.lines().any(|l| l.trim_start().starts_with("rear_end") && l.contains("4.5000")), "{t}");
    }

    #[test]
    fn limitations_say_the_rigid_body_is_a_lower_bound() {
        // SPEC §8's wording.
        assert!(LIMITATIONS.contains("Without [body_flex] the car body is rigid"));
        assert!(LIMITATIONS.contains("lower bound"));
        assert!(LIMITATIONS.contains("one (symmetric) car-body bending mode at most"));
    }
}
