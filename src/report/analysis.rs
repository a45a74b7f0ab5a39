//! The analysis report of one design on one scenario (`rideopt analyze`): JSON value, readable
//! text and the spectra behind it as CSV. Writers take any `io::Write`; nothing here touches a
//! file.

use crate::comfort::acceleration_weights_squared;
use crate::comfort::iso::iso_comfort_label;
use crate::comfort::sperling::{ride_quality_grade, sperling_scale_label, SPERLING_BAND_HZ};
use crate::config::Train;
use crate::evaluate::{Evaluation, Scenario, POINT_NAMES};
use crate::model::modal::Modes;
use crate::model::{Suspension, Vehicle};
use crate::response::freq::{log_frequencies, track_harmonic};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::io::{self, Write};

/// The model's known limitations (SPEC §8), in one line.
pub const LIMITATIONS: &str = "Limitations: rigid car body (no first vertical bending mode, 8-12 Hz in long \
high-speed car bodies, which often governs Wz); rigid track and wheelsets; vertical plane only (no lateral \
dynamics, so N_MV,z only); linear suspension (no damper end stiffness, air-spring frequency dependence or \
bump stops).";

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
    json!({
        "undamped_hz": m.undamped.iter().map(|u| u.freq_hz).collect::<Vec<_>>(),
        "undamped": m.undamped.iter().map(|u| json!({"kind": u.kind, "freq_hz": u.freq_hz, "body_share": u.body_share})).collect::<Vec<_>>(),
        "damped": m.damped.iter().map(|d| json!({
            "kind": d.kind, "freq_hz": d.freq_hz, "damped_freq_hz": d.damped_freq_hz,
            "damping_ratio": d.damping_ratio, "overdamped": d.overdamped, "body_share": d.body_share,
        })).collect::<Vec<_>>(),
    })
}

/// Suspension parameters as JSON [SI].
pub fn params_json(s: &Suspension) -> Value {
    json!({ "k1z": s.k1z, "c1z": s.c1z, "k2z": s.k2z, "c2z": s.c2z })
}

/// The evaluation as JSON, SI units (the shape of `analyze --json`).
pub fn evaluation_json(e: &Evaluation) -> Value {
    let mut points = serde_json::Map::new();
    for (p, name) in POINT_NAMES.iter().enumerate() {
        let pi = &e.points[p];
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
            if d.overdamped { "  (real root, overdamped)" } else { "" }
        );
    }
    s
}

/// Indices, strokes and wheel loads as text.
pub fn evaluation_text(e: &Evaluation) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "  {:<7} {:>7} {:>7} {:>9} {:>9} {:>9} {:>9}  Sperling scale / ride quality (GB 5599) / ISO 2631",
        "point", "Wz", "Wz-seed", "a_rms", "aw_Bv", "aw_Wk", "aw_Wb"
    );
    for (p, name) in POINT_NAMES.iter().enumerate() {
        let pi = &e.points[p];
        let _ = writeln!(
            s,
            "  {:<7} {:>7.4} {:>7.4} {:>9.5} {:>9.5} {:>9.5} {:>9.5}  {} / {} / {}",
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

/// The scenario in one line: speed, track, band, excited band, grid size and its box.
pub fn scenario_line(sc: &Scenario) -> String {
    format!(
        "{:.1} km/h, track {}, wavelengths {}-{} m, excited band {:.3}-{:.2} Hz, {} frequency nodes (grid for box {:.3}x-{:.3}x)",
        sc.spec.speed * 3.6,
        sc.spec.spectrum.name(),
        sc.spec.band.min_m,
        sc.spec.band.max_m,
        sc.excited_hz.0,
        sc.excited_hz.1,
        sc.node_count(),
        sc.spec.box_lo,
        sc.spec.box_hi
    )
}

/// The readable `analyze` report.
pub fn analysis_text(train: &Train, sc: &Scenario, design: &Suspension, e: &Evaluation, modes: &Modes) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "rideopt analyze: {} ({})", train.name, train.key);
    if let Some(n) = &train.note {
        let _ = writeln!(s, "  note: {n}");
    }
    let _ = writeln!(s, "Scenario: {}", scenario_line(sc));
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

/// Writes the spectra behind an analysis as CSV: for `n` log-spaced frequencies over the
/// excited band, the input PSD G_t, |H| of every output per unit track amplitude (with the
/// wheelbase delays) and the response PSDs of the body acceleration at each point, unweighted
/// and weighted (B_v, Wk, Wb; zero outside each weighting's band).
pub fn write_psd_csv(mut w: impl Write, vehicle: &Vehicle, sc: &Scenario, n: usize) -> io::Result<()> {
    writeln!(
        w,
        "# rideopt {} spectra; track {}, {:.3} km/h, wavelengths {}-{} m; one-sided PSDs; |H| per unit track amplitude including the wheelbase delays",
        env!("CARGO_PKG_VERSION"),
        sc.spec.spectrum.name(),
        sc.spec.speed * 3.6,
        sc.spec.band.min_m,
        sc.spec.band.max_m
    )?;
    let mut header = vec!["f_hz".to_string(), "g_t_m2_per_hz".to_string()];
    for p in POINT_NAMES {
        header.push(format!("h_acc_{p}_m_s2_per_m"));
    }
    header.extend(["h_sec_stroke_front", "h_sec_stroke_rear"].map(String::from));
    header.extend((1..=4).map(|j| format!("h_pri_stroke_{j}")));
    header.extend((1..=4).map(|j| format!("h_wheel_load_{j}_n_per_m")));
    for p in POINT_NAMES {
        for k in ["unweighted", "bv", "wk", "wb"] {
            header.push(format!("g_acc_{p}_{k}_m2_s4_per_hz"));
        }
    }
    writeln!(w, "{}", header.join(","))?;
    for f in log_frequencies(sc.excited_hz.0, sc.excited_hz.1, n) {
        let h = track_harmonic(vehicle, f, sc.spec.speed);
        let g = sc.spec.spectrum.temporal_psd(f, sc.spec.speed, &sc.spec.band);
        let weights = acceleration_weights_squared(f);
        let mut row = vec![f, g];
        row.extend(h.accel.iter().map(|x| x.norm()));
        row.extend(h.secondary_stroke.iter().map(|x| x.norm()));
        row.extend(h.primary_stroke.iter().map(|x| x.norm()));
        row.extend(h.primary_force.iter().map(|x| x.norm()));
        for a in &h.accel {
            let ga = a.norm_sqr() * g;
            row.extend(weights.map(|w| ga * w));
        }
        writeln!(w, "{}", row.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(","))?;
    }
    Ok(())
}
