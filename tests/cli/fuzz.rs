//! Fuzzing the text parsers (issue 11) with proptest, on a fixed budget inside `cargo test`:
//! vehicle TOML ([`Train::from_toml_str`], also with suspension elements), sweep plans
//! ([`Plan::from_toml_str`], also with a `[vehicle]` table and c2r as a variable), `--set`
//! settings, tabulated spectra ([`TrackSpectrum::from_csv_str`]) and measured profiles
//! ([`Profile::from_csv_str`]) get mutated valid files and arbitrary text. None may panic, and whatever they accept must
//! satisfy what validation promises (finite, positive, ordered, within the documented ranges).
//! The seed is fixed, so a run is reproducible and CI time is bounded.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rideopt::config::Train;
use rideopt::excitation::inputs::Profile;
use rideopt::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use rideopt::sweep::Plan;

/// Cases per parser and strategy.
const CASES: u32 = 2000;

fn config() -> Config {
    Config { cases: CASES, rng_seed: RngSeed::Fixed(11), failure_persistence: None, ..Config::default() }
}

const THALYS: &str = include_str!("../../configs/thalys.toml");

const PLAN: &str = r#"name = "f"
trains = ["thalys"]
method = "lhs"
points = 16
seed = 3
[vars.k2z]
min = 1.0e6
max = 4.0e6
scale = "linear"
[vars.c2z]
min = 10e3
max = 160e3
[scenario]
speeds_kmh = [250, 300]
tracks = ["german-low"]
wavelength_m = [1, 150]
points = ["centre", "max"]
"#;

/// A plan with suspension elements (SPEC §10) in its `[vehicle]` table and c2r as a variable.
const ELEMENT_PLAN: &str = r#"name = "e"
trains = ["thalys"]
method = "grid"
points = 3
[vehicle]
k2s = 5e6
k2r = 1.5e6
c2r = 60e3
[vars.c2r]
min = 30e3
max = 120e3
[vars.c2z]
min = 10e3
max = 160e3
"#;

const SPECTRUM: &str = "# omega_unit = rad/m\n# sided = one\n0.01,1e-3\n0.1,1e-5\n1,1e-7\n10,1e-9\n";

const PROFILE: &str = "distance_m,elevation_m\n0,0\n10,0.001\n20,-0.002\n30,0.0005\n";

/// Fragments that hit the parsers' edge cases: numbers of every kind, separators, brackets,
/// a byte-order mark, comments, keys.
const PIECES: &[&str] = &[
    "0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "5e-324",
    "inf",
    "-inf",
    "nan",
    "NaN",
    "4294967295",
    "18446744073709551615",
    "0.5",
    ",",
    ",,",
    "\n",
    "\r\n",
    "[",
    "]",
    "[1, 2, 3]",
    "=",
    " = ",
    "\"",
    "#",
    "\u{feff}",
    "[vars.k1z]",
    "[vars.c2r]",
    "[vehicle]",
    "k1s",
    "k2s",
    "k2r = 1.5e6",
    "c2r",
    "c2r = 60e3",
    "c2r = [1, 1e20]",
    "[element_factors]",
    "[bounds]",
    "[body_flex]",
    "[scenario]",
    "k1z",
    "points",
    "method",
    "grid",
    "sobol",
    "all",
    "bending_hz = 10",
    "x,y",
    "distance_m,elevation_m",
    "# sided = two",
    "# omega_unit = cycle/m",
];

/// A mutation of `base`: at each of a few positions (char boundaries) delete a span, insert a
/// piece, or both.
fn mutated(base: &'static str) -> impl Strategy<Value = String> {
    let edits =
        prop::collection::vec((any::<prop::sample::Index>(), 0usize..8, prop::option::of(0..PIECES.len())), 1..6);
    edits.prop_map(move |edits| {
        let mut s = base.to_string();
        for (at, del, piece) in edits {
            let bounds: Vec<usize> = s.char_indices().map(|(i, _)| i).chain([s.len()]).collect();
            let start = bounds[at.index(bounds.len())];
            let end = bounds.iter().copied().find(|&b| b >= start + del).unwrap_or(s.len());
            s.replace_range(start..end, piece.map_or("", |p| PIECES[p]));
        }
        s
    })
}

/// Arbitrary short text made of the pieces and any characters.
fn arbitrary_text() -> impl Strategy<Value = String> {
    let piece =
        prop_oneof![(0..PIECES.len()).prop_map(|i| PIECES[i].to_string()), any::<char>().prop_map(String::from)];
    prop::collection::vec(piece, 0..40).prop_map(|v| v.concat())
}

fn check_train(text: &str) {
    if let Ok(t) = Train::from_toml_str(text, "fuzz.toml") {
        check_valid(&t);
    }
}

/// What validation promises of a train: finite, positive, ordered, within the ranges.
fn check_valid(t: &Train) {
    {
        let v = &t.vehicle;
        for x in [v.m_c, v.i_c, v.m_b, v.i_b, v.l_c, v.l_b, t.service_speed] {
            assert!(x.is_finite() && x > 0.0, "{x}");
        }
        assert!(v.l_b < v.l_c);
        assert!(v.static_wheel_load().is_finite());
        let f = &v.factors;
        for x in f.k1z.iter().chain(&f.c1z).chain(&f.k2z).chain(&f.c2z) {
            assert!((1e-3..=1e3).contains(x), "{x}");
        }
        let e = &v.elements;
        for x in [e.k1s, e.k2s, e.k2r, e.c2r].into_iter().flatten() {
            assert!(x.is_finite() && x > 0.0, "{x}");
        }
        assert_eq!(e.k2r.is_some(), e.c2r.is_some());
    }
}

/// The train file with its elements (SPEC §10), the text the vehicle fuzz mutates.
fn thalys_with_elements() -> &'static str {
    static TEXT: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    TEXT.get_or_init(|| THALYS.replacen("[vehicle]\n", "[vehicle]\nk1s = 5e7\nk2s = 5e6\nk2r = 1.5e6\nc2r = 60e3\n", 1))
}

fn check_plan(text: &str) {
    if let Ok(p) = Plan::from_toml_str(text, "fuzz.toml") {
        assert!(p.total() <= rideopt::sweep::plan::MAX_CASES && p.designs >= 1);
        assert!(p.band.min_m < p.band.max_m);
        for s in &p.scenarios {
            assert!((0.1..=1000.0).contains(&s.speed_kmh), "{}", s.speed_kmh);
        }
        // Small plans: every design inside the variables' bounds.
        if p.designs <= 64 {
            let mut v = vec![0.0; p.vars.len()];
            for d in 0..p.designs {
                p.design_values(d, &mut v);
                for (x, var) in v.iter().zip(&p.vars) {
                    assert!(*x >= var.min && *x <= var.max, "{x} outside [{}, {}]", var.min, var.max);
                }
            }
        }
    }
}

fn check_spectrum(text: &str) {
    if let Ok(s) = TrackSpectrum::from_csv_str(text, "fuzz.csv") {
        let TrackSpectrum::Tabulated { omega, s: values, .. } = &s else { panic!("a table") };
        assert!(omega.len() >= 2 && omega.windows(2).all(|w| w[0] < w[1]));
        assert!(values.iter().all(|x| *x > 0.0));
        let band = WavelengthBand::default_band();
        if s.check_band(&band).is_ok() {
            assert!(!s.spatial_psd(1.0).is_nan());
        }
    }
}

fn check_profile(text: &str) {
    if let Ok(p) = Profile::from_csv_str(text, "fuzz.csv") {
        let (a, b) = p.range();
        assert!(p.points() >= 2 && a < b && a.is_finite() && b.is_finite());
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn mutated_train_files_never_panic(text in mutated(THALYS)) {
        check_train(&text);
    }

    #[test]
    fn mutated_train_files_with_elements_never_panic(text in mutated(thalys_with_elements())) {
        check_train(&text);
    }

    #[test]
    fn mutated_plans_never_panic(text in mutated(PLAN)) {
        check_plan(&text);
    }

    #[test]
    fn mutated_element_plans_never_panic(text in mutated(ELEMENT_PLAN)) {
        check_plan(&text);
    }

    #[test]
    fn settings_never_panic(text in arbitrary_text()) {
        if let Ok(s) = rideopt::settings::Setting::parse(&text) {
            if let Ok(t) = Train::builtin("thalys").unwrap().with_settings(&[s]) {
                check_valid(&t);
            }
        }
    }

    #[test]
    fn mutated_spectra_never_panic(text in mutated(SPECTRUM)) {
        check_spectrum(&text);
    }

    #[test]
    fn mutated_profiles_never_panic(text in mutated(PROFILE)) {
        check_profile(&text);
    }

    #[test]
    fn arbitrary_text_never_panics_any_parser(text in arbitrary_text()) {
        check_train(&text);
        check_plan(&text);
        check_spectrum(&text);
        check_profile(&text);
    }
}
