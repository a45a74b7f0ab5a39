//! Integration tests of `rideopt analyze` and `rideopt trains` through the real binary:
//! SPEC §7 reference values, every shipped config, and bad input (exit code 2, one clear
//! message, no panic).

use crate::util::{refused, rideopt, stderr};
use serde_json::Value;
use std::path::Path;

#[test]
fn analyze_json_matches_spec_section_7_for_thalys() {
    // SPEC §7 "Published reference values (Thalys, default scenario)", tolerance 0.2 %.
    let o = rideopt(&["analyze", "--train", "thalys", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["train"], "thalys");
    assert_eq!(v["scenario"]["speed_kmh"].as_f64().unwrap(), 300.0);
    assert_eq!(v["scenario"]["track"], "german-low");
    assert_eq!(v["scenario"]["wavelength_m"][0].as_f64().unwrap(), 1.0);
    assert_eq!(v["scenario"]["wavelength_m"][1].as_f64().unwrap(), 150.0);
    let close = |got: &Value, want: f64, what: &str| {
        let g = got.as_f64().unwrap_or_else(|| panic!("{what} missing"));
        assert!((g / want - 1.0).abs() < 2e-3, "{what}: {g} vs SPEC {want}");
    };
    let table = [
        ("centre", [2.5573, 2.9442, 0.25813, 0.16139, 0.17162, 0.14770]),
        ("front", [3.6373, 4.1269, 0.79554, 0.52224, 0.53276, 0.44340]),
        ("rear", [3.6749, 4.1971, 0.84155, 0.54044, 0.53772, 0.44893]),
    ];
    for (p, row) in table {
        for (k, key) in ["wz", "wz_seed", "a_rms", "aw_sperling", "aw_wk", "aw_wb"].iter().enumerate() {
            close(&v["points"][p][key], row[k], &format!("{p}.{key}"));
        }
    }
    for (j, want) in [2.3105e-3, 2.5382e-3].iter().enumerate() {
        close(&v["secondary_stroke_rms_m"][j], *want, "secondary stroke");
    }
    for (j, want) in [1.5250e-3, 1.6592e-3, 1.7340e-3, 1.8555e-3].iter().enumerate() {
        close(&v["primary_stroke_rms_m"][j], *want, "primary stroke");
    }
    for (j, want) in [0.13731, 0.15065, 0.15150, 0.16387].iter().enumerate() {
        close(&v["wheel_load_ratio_3sigma"][j], *want, "wheel load");
    }
    for (j, want) in [1.6819, 2.3515, 7.3018, 7.4435, 9.1108, 9.1108].iter().enumerate() {
        close(&v["modes"]["undamped_hz"][j], *want, "undamped frequency");
    }
    let bounce = v["modes"]["damped"].as_array().unwrap().iter().find(|m| m["kind"] == "body bounce").unwrap();
    close(&bounce["freq_hz"], 1.6821, "damped body bounce");
    close(&bounce["damping_ratio"], 0.0924, "damped body bounce zeta");
}

#[test]
fn analyze_text_report_and_psd_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("psd.csv");
    let o = rideopt(&["analyze", "--train", "ice3", "--psd-csv", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for needle in ["body bounce", "centre", "front", "rear", "secondary", "Limitations", "ride quality"] {
        assert!(text.contains(needle), "report lacks '{needle}'");
    }
    let table = std::fs::read_to_string(&csv).unwrap();
    // One header line and no comment lines, so `pd.read_csv` reads the file as it is.
    assert!(!table.contains('#'), "psd.csv holds a comment");
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(header.contains(&"track_psd_m2_per_hz") && header.contains(&"acc_bv_psd_front_m2_s4_per_hz"));
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 400);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
}

#[test]
fn every_train_in_configs_parses_validates_and_analyses() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        n += 1;
        let text = std::fs::read_to_string(&path).unwrap();
        rideopt::config::Train::from_toml_str(&text, &path.display().to_string()).unwrap();
        let o = rideopt(&["analyze", "--config", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}: {}", path.display(), stderr(&o));
        let v: Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(v["points"]["centre"]["wz"].as_f64().unwrap() > 0.0);
    }
    assert!(n >= 4, "expected the four shipped trains in configs/");
}

#[test]
fn trains_lists_every_compiled_in_train() {
    let o = rideopt(&["trains"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for k in ["thalys", "ice3", "crh2", "manchester"] {
        assert!(text.contains(k));
    }
}

#[test]
fn unknown_train_lists_the_known_ones() {
    refused(&["analyze", "--train", "tgv"], &["tgv", "thalys", "ice3", "crh2", "manchester"]);
}

#[test]
fn toml_errors_name_file_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let base = rideopt::config::BUILTIN[0].1;
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let unknown = write("unknown.toml", base.replace("m_b = 3261.0", "m_bogie = 3261.0"));
    refused(&["analyze", "--config", &unknown], &["unknown.toml", "m_bogie", "line"]);
    let missing = write("missing.toml", base.replace("c2z = 40e3", ""));
    refused(&["analyze", "--config", &missing], &["missing.toml", "c2z", "line"]);
    // A value refused after parsing names the line of its key (counted here from the text).
    let c2z_line =
        format!(", line {}: vehicle.c2z", base.lines().position(|l| l.starts_with("c2z = 40e3")).unwrap() + 1);
    for (bad, shown) in [("0.0", "0"), ("-40e3", "-40000"), ("nan", "NaN"), ("inf", "inf")] {
        let p = write("bad.toml", base.replace("c2z = 40e3", &format!("c2z = {bad}")));
        refused(&["analyze", "--config", &p], &["bad.toml", &c2z_line, "vehicle.c2z", shown, "> 0"]);
    }
    refused(&["analyze", "--config", "/nonexistent/train.toml"], &["/nonexistent/train.toml"]);
}

#[test]
fn scenario_flags_are_checked() {
    refused(&["analyze", "--train", "thalys", "--speed-kmh", "0"], &["--speed-kmh", "0", "> 0"]);
    refused(&["analyze", "--train", "thalys", "--speed-kmh=-10"], &["--speed-kmh", "-10"]);
    refused(&["analyze", "--train", "thalys", "--wavelength-m", "5,5"], &["wavelength", "5"]);
    refused(&["analyze", "--train", "thalys", "--wavelength-m", "150,1"], &["wavelength", "150"]);
    refused(&["analyze", "--train", "thalys", "--track", "german-medium"], &["german-medium", "german-low", "fra-6"]);
}

#[test]
fn psd_csv_errors_name_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let no_header = dir.path().join("noheader.csv");
    std::fs::write(&no_header, "0.01, 1e-3\n0.1, 1e-5\n1.0, 1e-8\n").unwrap();
    refused(
        &["analyze", "--train", "thalys", "--track", no_header.to_str().unwrap()],
        &["noheader.csv", "line", "omega_unit"],
    );
    let malformed = dir.path().join("malformed.csv");
    std::fs::write(&malformed, "# omega_unit = rad/m\n# sided = one\n0.01, 1e-3\n0.1, abc\n1.0, 1e-8\n").unwrap();
    refused(&["analyze", "--train", "thalys", "--track", malformed.to_str().unwrap()], &["malformed.csv", "line 4"]);
    let decreasing = dir.path().join("decreasing.csv");
    std::fs::write(&decreasing, "# omega_unit = rad/m\n# sided = one\n0.01, 1e-3\n0.001, 1e-5\n1.0, 1e-8\n").unwrap();
    refused(&["analyze", "--train", "thalys", "--track", decreasing.to_str().unwrap()], &["decreasing.csv", "line 4"]);
    refused(&["analyze", "--train", "thalys", "--track", "/nonexistent/track.csv"], &["/nonexistent/track.csv"]);
}

#[test]
fn tabulated_spectrum_reproduces_the_named_one() {
    // A CSV built from SPEC §2.2's german-low formula on a dense grid, wider than the band,
    // must give the same analysis as the named spectrum (log-log interpolation, 0.1 %).
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("gl.csv");
    let mut text = String::from("# omega_unit = rad/m\n# sided = one\n");
    let n = 4000;
    for i in 0..n {
        let om = 0.02 * (10.0f64 / 0.02).powf(i as f64 / (n - 1) as f64);
        let s = 4.032e-7 * 0.8246f64.powi(2) / ((om * om + 0.0206f64.powi(2)) * (om * om + 0.8246f64.powi(2)));
        text += &format!("{om:e}, {s:e}\n");
    }
    std::fs::write(&p, text).unwrap();
    let a: Value = serde_json::from_slice(&rideopt(&["analyze", "--train", "crh2", "--json"]).stdout).unwrap();
    let o = rideopt(&["analyze", "--train", "crh2", "--json", "--track", p.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let b: Value = serde_json::from_slice(&o.stdout).unwrap();
    for key in ["wz", "a_rms", "aw_wk"] {
        let (x, y) = (a["points"]["centre"][key].as_f64().unwrap(), b["points"]["centre"][key].as_f64().unwrap());
        assert!((x / y - 1.0).abs() < 1e-3, "{key}: {x} vs {y}");
    }
}

#[test]
fn the_psd_table_covers_the_band_edges_and_a_flexible_bodys_ends_and_replaces_only_itself() {
    let dir = crate::util::tempdir();
    let csv = dir.path().join("p.csv");
    let table = |args: &[&str]| {
        let mut a = vec!["analyze", "--psd-csv", csv.to_str().unwrap()];
        a.extend_from_slice(args);
        let o = rideopt(&a);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = std::fs::read_to_string(&csv).unwrap();
        let header: Vec<String> = text.lines().next().unwrap().split(',').map(str::to_string).collect();
        let rows: Vec<Vec<f64>> =
            text.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
        (header, rows)
    };
    // The rows at both ends of the excited band carry the track PSD (it was 0 at the upper
    // edge, f = v/λ_min falling just outside the band), no larger than the next row inside
    // (the spectra fall with frequency, SPEC §2.2).
    for train in ["thalys", "ice3", "crh2", "manchester"] {
        let (header, rows) = table(&["--train", train]);
        assert_eq!(header.len(), 27, "{train}");
        let (first, last) = (&rows[0], &rows[rows.len() - 1]);
        assert!(first[1] > 0.0 && last[1] > 0.0, "{train}: {} {}", first[1], last[1]);
        assert!(last[1] <= rows[rows.len() - 2][1], "{train}");
        assert!(last.iter().skip(2).any(|&x| x > 0.0), "{train}");
    }
    // A flexible body: the ends' |H| and PSDs after the rigid columns, which keep their places.
    let (rigid, _) = table(&["--train", "thalys"]);
    let (header, rows) = table(&["--train", "thalys", "--bending-hz", "10"]);
    assert_eq!(header[..27], rigid[..]);
    assert_eq!(header[27], "acc_frf_front_end_m_s2_per_m");
    assert_eq!(header[28], "acc_frf_rear_end_m_s2_per_m");
    assert_eq!(header[29], "acc_psd_front_end_m2_s4_per_hz");
    assert_eq!(header.len(), 37);
    assert!(rows.iter().all(|r| r.len() == 37));
    // At the body ends the bending mode adds to the rigid motion near f_b: |H| at the end above
    // |H| at the pivot somewhere in 9-11 Hz.
    let near = rows.iter().filter(|r| (9.0..11.0).contains(&r[0]));
    assert!(near.clone().count() > 0 && near.clone().any(|r| r[27] > r[3]), "front end against front");
    // Another file is not replaced.
    std::fs::write(&csv, "name = \"plan\"\n").unwrap();
    refused(
        &["analyze", "--train", "thalys", "--psd-csv", csv.to_str().unwrap()],
        &["--psd-csv", "not an earlier psd.csv"],
    );
    assert_eq!(std::fs::read_to_string(&csv).unwrap(), "name = \"plan\"\n");
}
