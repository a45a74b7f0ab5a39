//! The frequency-domain figures of one or more designs on one scenario, as engineers draw
//! them: the body-acceleration PSD per body point on log–log axes with the objective's
//! weighting and the excited band (and a note when a design's largest value sits on a band
//! edge, where the spectrum cuts the response off); the frequency response |a/z| per point; the
//! mode shapes of the modal table (body and bogies as bars, one panel per mode); the
//! sensitivities ∂ln f/∂ln x at the optimum with the active bounds; the convergence of every
//! start. Titles name the train, the speed and the input (the track spectrum and its band).
//! SVG strings; no I/O.

use crate::comfort::acceleration_weights_squared;
use crate::comfort::iso::Weighting;
use crate::config::Train;
use crate::error::Result;
use crate::evaluate::Scenario;
use crate::model::flex::BodyFlex;
use crate::model::shapes::undamped_shapes;
use crate::model::{dof, Suspension, Vehicle};
use crate::optimize::{Aggregate, Objective, OptimizeResult};
use crate::report::svg::{render, render_figure, Chart, Figure, Mark, Marker, Panel, Scale, Style};
use crate::response::freq::{log_frequencies, track_harmonic};
use num_complex::Complex64;

/// One design of a figure: its legend name and its suspension.
#[derive(Debug, Clone, Copy)]
pub struct Design<'a> {
    /// Legend name ("baseline", "optimum").
    pub name: &'a str,
    /// The suspension.
    pub suspension: Suspension,
}

/// "Thalys (PBKA), 300 km/h, track german-low (λ 1–150 m)": what every frequency-domain title
/// names.
pub fn scenario_title(train: &Train, sc: &Scenario) -> String {
    let b = &sc.spec.band;
    format!(
        "{} [{}], {} km/h, track {} (λ {}–{} m)",
        train.name,
        train.key,
        crate::util::round_sig(sc.spec.speed * 3.6, 4),
        sc.spec.spectrum.name(),
        b.min_m,
        b.max_m
    )
}

/// ", condition 2 of 4" after a [`scenario_title`]: which of an optimisation's operating
/// conditions (speed × track, in the order of the summary's `scenarios`) a figure shows;
/// nothing for `None` (one condition).
fn condition_words(condition: Option<(usize, usize)>) -> String {
    condition.map_or(String::new(), |(k, n)| format!(", condition {k} of {n}"))
}

/// "Thalys (PBKA) [thalys], max over 4 conditions: 250, 300 km/h × tracks german-low,
/// german-high (λ 1–150 m)": the conditions an optimisation's aggregate combines, for the
/// figures of the objective as optimised (sensitivities, convergence); the one condition's
/// [`scenario_title`] when there is one.
pub fn conditions_title(train: &Train, scenarios: &[Scenario], aggregate: Aggregate) -> String {
    if let [sc] = scenarios {
        return scenario_title(train, sc);
    }
    fn distinct(items: impl Iterator<Item = String>) -> String {
        let mut seen: Vec<String> = Vec::new();
        for i in items {
            if !seen.contains(&i) {
                seen.push(i);
            }
        }
        seen.join(", ")
    }
    let speeds = distinct(scenarios.iter().map(|sc| crate::util::round_sig(sc.spec.speed * 3.6, 4).to_string()));
    let tracks = distinct(scenarios.iter().map(|sc| sc.spec.spectrum.name()));
    let bands = distinct(scenarios.iter().map(|sc| format!("λ {}–{} m", sc.spec.band.min_m, sc.spec.band.max_m)));
    let several_tracks = tracks.contains(", ");
    format!(
        "{} [{}], {} over {} conditions: {speeds} km/h × track{} {tracks} ({bands})",
        train.name,
        train.key,
        aggregate.name(),
        scenarios.len(),
        if several_tracks { "s" } else { "" }
    )
}

/// The body points of a vehicle's reports: name and the index into [`point_responses`].
fn points(v: &Vehicle) -> Vec<(String, usize)> {
    let lc = v.l_c;
    let mut p = vec![
        ("centre (x = 0)".to_string(), 0),
        (format!("front (x = +l_c = {} m)", crate::util::round_sig(lc, 4)), 1),
        (format!("rear (x = −l_c = −{} m)", crate::util::round_sig(lc, 4)), 2),
    ];
    if let Some(f) = v.flex {
        let h = crate::util::round_sig(f.length_m / 2.0, 4);
        p.push((format!("front end (x = +L/2 = {h} m)"), 3));
        p.push((format!("rear end (x = −L/2 = −{h} m)"), 4));
    }
    p
}

/// Body accelerations per unit track elevation (wheelset delays included) at centre, front,
/// rear, front end, rear end [(m/s²)/m] (the ends 0 for a rigid body).
fn point_responses(v: &Vehicle, f: f64, speed: f64) -> [Complex64; 5] {
    let h = track_harmonic(v, f, speed);
    [h.accel[0], h.accel[1], h.accel[2], h.accel_ends[0], h.accel_ends[1]]
}

/// The weighting of an objective: its index in [`acceleration_weights_squared`] and its name
/// (`None` for the unweighted indices).
fn weighting(o: &Objective) -> Option<(usize, &'static str)> {
    match o {
        Objective::Wz => Some((1, "B_v")),
        Objective::Iso2631(Weighting::Wk) => Some((2, "Wk")),
        Objective::Iso2631(Weighting::Wb) => Some((3, "Wb")),
        Objective::Iso2631(Weighting::Wd) | Objective::WzSeed | Objective::ARms => None,
    }
}

/// The frequency axis of the figures: the excited band and the weighting's band, with room.
fn axis_hz(sc: &Scenario, o: &Objective) -> (f64, f64) {
    let (wl, wh) = o.band_hz();
    let lo = sc.excited_hz.0.min(if wl > 0.0 { wl } else { sc.excited_hz.0 });
    let hi = sc.excited_hz.1.max(if wh.is_finite() { wh } else { sc.excited_hz.1 });
    (lo / 1.3, (hi * 1.3).min(400.0))
}

/// The shaded excited band with its meaning.
fn excited_span(sc: &Scenario) -> Mark {
    let (a, b) = sc.excited_hz;
    Mark::Span {
        x0: a,
        x1: b,
        label: format!(
            "excited band {}–{} Hz (λ {}–{} m)",
            crate::util::round_sig(a, 3),
            crate::util::round_sig(b, 3),
            sc.spec.band.min_m,
            sc.spec.band.max_m
        ),
        rgb: (120, 160, 220),
    }
}

/// Where a sampled curve is largest, when that is its first or last non-zero sample: the
/// sample and the frequency of that edge.
fn peak_at_edge(f: &[f64], g: &[f64]) -> Option<(usize, f64)> {
    let nz: Vec<usize> = (0..g.len()).filter(|&i| g[i] > 0.0 && g[i].is_finite()).collect();
    let (&first, &last) = (nz.first()?, nz.last()?);
    let top = nz.iter().copied().max_by(|&a, &b| g[a].total_cmp(&g[b]))?;
    (top == first || top == last).then_some((top, f[top]))
}

/// `psd.svg`: the body-acceleration PSD [(m/s²)²/Hz] of each design at every body point, on
/// log–log axes: weighted (solid, what the objective integrates) and unweighted (dashed; solid
/// for an unweighted objective); the
/// excited band shaded, the weighting's band limits dashed, a last panel with the weighting
/// |W(f)|; a panel's title notes a design whose largest value sits on a band edge. With
/// `condition = Some((k, n))` the title says which of an optimisation's `n` conditions it is.
pub fn psd_svg(
    train: &Train,
    sc: &Scenario,
    objective: &Objective,
    designs: &[Design],
    condition: Option<(usize, usize)>,
) -> Result<String> {
    let n = 500;
    let f: Vec<f64> = log_frequencies(sc.excited_hz.0, sc.excited_hz.1, n).collect();
    let w = weighting(objective);
    let pts = points(&sc.vehicle);
    // gs[design][point] = (weighted, unweighted)
    let mut gs: Vec<Vec<(Vec<f64>, Vec<f64>)>> = Vec::new();
    for d in designs {
        let v = sc.vehicle.with_suspension(d.suspension);
        let mut per = vec![(Vec::with_capacity(n), Vec::with_capacity(n)); pts.len()];
        for &fi in &f {
            let r = point_responses(&v, fi, sc.spec.speed);
            let gt = sc.spec.spectrum.temporal_psd(fi, sc.spec.speed, &sc.spec.band);
            let wsq = w.map_or(1.0, |(k, _)| acceleration_weights_squared(fi)[k]);
            for (k, (_, i)) in pts.iter().enumerate() {
                let g = r[*i].norm_sqr() * gt;
                per[k].0.push(g * wsq);
                per[k].1.push(g);
            }
        }
        gs.push(per);
    }
    let top =
        gs.iter().flatten().flat_map(|(a, b)| a.iter().chain(b)).copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let least = gs
        .iter()
        .flatten()
        .flat_map(|(a, b)| a.iter().chain(b))
        .copied()
        .filter(|x| *x > 0.0 && x.is_finite())
        .fold(f64::INFINITY, f64::min);
    let y_range = ((top * 1e-6).max(least * 0.5), top * 3.0);
    let x_range = axis_hz(sc, objective);
    let wname = w.map_or("unweighted", |(_, n)| n);
    let mut panels = Vec::new();
    let mut edge_notes = Vec::new();
    for (k, (name, _)) in pts.iter().enumerate() {
        let mut p = Panel::new(String::new(), "f [Hz]", "G_a [(m/s²)²/Hz]").log_log();
        p.x_range = Some(x_range);
        p.y_range = Some(y_range);
        p = p.mark(excited_span(sc));
        if let Some(band) = w.map(|_| objective.band_hz()) {
            for x in [band.0, band.1] {
                p = p.mark(Mark::VLine {
                    x,
                    label: format!("{wname} band {}–{} Hz", band.0, band.1),
                    rgb: (90, 90, 90),
                    dashed: true,
                });
            }
        }
        let mut at_edge = Vec::new();
        for (d, design) in designs.iter().enumerate() {
            let (gw, ga) = &gs[d][k];
            if w.is_some() {
                p = p.add(format!("{} {wname}-weighted", design.name), f.clone(), gw.clone(), Style::Line, d);
            }
            // Unweighted: dashed beside a weighted curve, solid when it is what the objective integrates.
            let style = if w.is_some() { Style::Dashed } else { Style::Line };
            p = p.add(format!("{} unweighted", design.name), f.clone(), ga.clone(), style, d);
            let g = if w.is_some() { gw } else { ga };
            if let Some((i, edge)) = peak_at_edge(&f, g) {
                at_edge.push(format!("{} at {} Hz", design.name, crate::util::round_sig(edge, 3)));
                p = p.mark(Mark::Point {
                    x: edge,
                    y: g[i],
                    marker: Marker::Triangle,
                    size: 7,
                    rgb: (0, 0, 0),
                    label: "largest value on a band edge (see the note)".into(),
                });
            }
        }
        p.title = if at_edge.is_empty() { name.clone() } else { format!("{name}, peak at a band edge") };
        if !at_edge.is_empty() {
            let short = name.split(" (").next().unwrap_or(name);
            edge_notes.push(format!("{short}: {}", at_edge.join(", ")));
        }
        panels.push(p);
    }
    if let Some((k, n)) = w {
        let fw: Vec<f64> = log_frequencies(x_range.0, x_range.1, 400).collect();
        let wv: Vec<f64> = fw.iter().map(|x| acceleration_weights_squared(*x)[k].sqrt()).collect();
        let mut p = Panel::new(format!("weighting {n} (zero outside its band)"), "f [Hz]", format!("|{n}(f)| [-]"))
            .log_log()
            .mark(excited_span(sc))
            .add(format!("weighting |{n}(f)|"), fw, wv, Style::Line, 7);
        p.x_range = Some(x_range);
        panels.push(p);
    }
    let title = format!("Body vertical acceleration PSD: {}{}", scenario_title(train, sc), condition_words(condition));
    let mut fig = Figure::grid(title, panels, 2);
    if !edge_notes.is_empty() {
        fig.notes.push(format!(
            "Note: the largest {} value sits on an edge of the band the objective integrates (the excited band {}, or the weighting's band), \
             where the spectrum cuts the response off: a resonance beyond it is not counted ({}).",
            if w.is_some() { "weighted" } else { "unweighted" },
            format_args!("{}–{} Hz", crate::util::round_sig(sc.excited_hz.0, 3), crate::util::round_sig(sc.excited_hz.1, 3)),
            edge_notes.join("; ")
        ));
    }
    render_figure(&fig)
}

/// `frf.svg`: |a/z|, the body acceleration per unit track elevation [(m/s²)/m] at every body
/// point with the four wheelsets' delays at the scenario's speed, each design, log–log;
/// `condition` as in [`psd_svg`].
pub fn frf_svg(
    train: &Train,
    sc: &Scenario,
    objective: &Objective,
    designs: &[Design],
    condition: Option<(usize, usize)>,
) -> Result<String> {
    let x_range = axis_hz(sc, objective);
    let f: Vec<f64> = log_frequencies(x_range.0, x_range.1, 800).collect();
    let pts = points(&sc.vehicle);
    let mut hs: Vec<Vec<Vec<f64>>> = Vec::new();
    for d in designs {
        let v = sc.vehicle.with_suspension(d.suspension);
        let mut per = vec![Vec::with_capacity(f.len()); pts.len()];
        for &fi in &f {
            let r = point_responses(&v, fi, sc.spec.speed);
            for (k, (_, i)) in pts.iter().enumerate() {
                per[k].push(r[*i].norm());
            }
        }
        hs.push(per);
    }
    let top = hs.iter().flatten().flatten().copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let mut panels = Vec::new();
    for (k, (name, _)) in pts.iter().enumerate() {
        let mut p = Panel::new(name.clone(), "f [Hz]", "|a/z| [(m/s²)/m]").log_log().mark(excited_span(sc));
        p.x_range = Some(x_range);
        p.y_range = Some((top * 1e-4, top * 3.0));
        for (d, design) in designs.iter().enumerate() {
            p = p.add(design.name, f.clone(), hs[d][k].clone(), Style::Line, d);
        }
        panels.push(p);
    }
    let title = format!(
        "Frequency response |a/z| of the body to the track (4 wheelsets, delays at the speed): {}{}",
        scenario_title(train, sc),
        condition_words(condition)
    );
    render_figure(&Figure::grid(title, panels, 2))
}

/// `modes.svg`: the undamped mode shapes of `vehicle` (static stiffnesses), one panel per mode:
/// the car body and the bogies as bars displaced from their rest lines (dashed), the
/// suspension as thin links, the wheelsets on the track (they follow it; fixed here).
/// Amplitudes are normalised per mode (the largest displacement drawn the same size). Each
/// title adds the damping ratio ζ and the damped frequency Im λ/2π of the damped modal
/// table's root of the same mode (`damped_of`) where the match is clear.
pub fn modes_svg(train: &Train, vehicle: &Vehicle, design: &str, compare: Option<&Vehicle>) -> Result<String> {
    let shapes = undamped_shapes(vehicle);
    let damped = crate::model::modal::modes(vehicle).damped;
    let matched = damped_of(&shapes, &damped);
    let other = compare.map(undamped_shapes);
    let (lc, lb) = (vehicle.l_c, vehicle.l_b);
    let length = vehicle.flex.map_or(BodyFlex::default_length(lc), |f| f.length_m);
    let half = length / 2.0;
    let (y_bogie, y_body, amp) = (1.0, 2.0, 0.42);
    // A rigid body is one straight segment (the SVG's whole-pixel coordinates would draw a
    // polyline of a pitched rigid body as steps that read as bending); a flexible one bends.
    let body_x: Vec<f64> = if vehicle.flex.is_some() {
        (0..=60).map(|i| -half + length * i as f64 / 60.0).collect()
    } else {
        vec![-half, half]
    };
    let mut panels = Vec::new();
    for (m, sh) in shapes.iter().enumerate() {
        let q = |i: usize| sh.q.get(i).copied().unwrap_or(0.0);
        let body = |x: f64| q(dof::ZC) + x * q(dof::THC) + vehicle.bending_phi(x) * q(dof::QB);
        let bogie = |b: usize, dx: f64| {
            let (z, th) = if b == 0 { (q(dof::ZB1), q(dof::THB1)) } else { (q(dof::ZB2), q(dof::THB2)) };
            z + dx * th
        };
        let big = body_x
            .iter()
            .map(|x| body(*x).abs())
            .chain([0, 1].iter().flat_map(|&b| [-lb, lb].map(|d| bogie(b, d).abs())))
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let s = amp / big;
        let mut title = match other.as_ref().and_then(|o| o.get(m)) {
            Some(o) => format!("{}: {} Hz {} (baseline {} Hz)", m + 1, fmt_hz(sh.freq_hz), sh.kind, fmt_hz(o.freq_hz)),
            None => format!("{}: {} Hz {}", m + 1, fmt_hz(sh.freq_hz), sh.kind),
        };
        match matched[m] {
            Damped::Root(d) => {
                title.push_str(&format!(", ζ {:.3}, damped {} Hz", d.damping_ratio, fmt_hz(d.damped_freq_hz)))
            }
            Damped::Overdamped => title.push_str(", overdamped (real roots)"),
            Damped::Unclear => {}
        }
        let mut p = Panel::new(title, "x [m] (front to the right)", "");
        p.y_names = Some(vec![(0.0, "track".into()), (y_bogie, "bogies".into()), (y_body, "body".into())]);
        p.y_range = Some((-0.35, 2.6));
        p.x_range = Some((-half - 0.8, half + 0.8));
        // Rest lines.
        p = p.add("at rest", vec![-half, half], vec![y_body; 2], Style::Dashed, 7);
        for xb in [lc, -lc] {
            p = p.add("at rest", vec![xb - lb - 0.5, xb + lb + 0.5], vec![y_bogie; 2], Style::Dashed, 7);
        }
        // Suspension links (drawn first, under the bars).
        for (b, xb) in [lc, -lc].into_iter().enumerate() {
            p = p.add(
                "suspension (secondary, primary)",
                vec![xb, xb],
                vec![y_bogie + s * bogie(b, 0.0), y_body + s * body(xb)],
                Style::Line,
                7,
            );
            for d in [lb, -lb] {
                p = p.add(
                    "suspension (secondary, primary)",
                    vec![xb + d, xb + d],
                    vec![0.0, y_bogie + s * bogie(b, d)],
                    Style::Line,
                    7,
                );
            }
        }
        let by: Vec<f64> = body_x.iter().map(|x| y_body + s * body(*x)).collect();
        p = p.add("car body", body_x.clone(), by, Style::Line, 0);
        for (b, xb) in [lc, -lc].into_iter().enumerate() {
            let xs = vec![xb - lb - 0.5, xb + lb + 0.5];
            let ys = xs.iter().map(|x| y_bogie + s * bogie(b, x - xb)).collect::<Vec<f64>>();
            p = p.add("bogies", xs, ys, Style::Line, 1);
        }
        p = p.add(
            "wheelsets (on the track)",
            vehicle.wheelset_x().to_vec(),
            vec![0.0; 4],
            Style::Markers(Marker::Circle),
            7,
        );
        for s in p.series.iter_mut().filter(|s| s.label == "car body" || s.label == "bogies") {
            s.width = 5;
        }
        panels.push(p);
    }
    let title = format!(
        "Undamped mode shapes of the {design}: {} [{}] (static stiffnesses; amplitudes normalised per mode)",
        train.name, train.key
    );
    // Three panels a row while every title fits a third of the width (about 68 characters),
    // else two wider ones (about 95 characters).
    let cols = if panels.iter().any(|p| p.title.chars().count() > 68) { 2 } else { 3 };
    let mut fig = Figure::grid(title, panels, cols);
    if cols == 2 {
        fig.size.0 = 2 * 640 + 240;
    }
    fig.size.1 = fig.size.1.min(60 + 290 * shapes.len().div_ceil(cols) as u32);
    render_figure(&fig)
}

/// What the damped modal table says of an undamped shape.
enum Damped<'d> {
    /// Its complex root.
    Root(&'d crate::model::modal::DampedMode),
    /// Every root of its label is real: the mode does not oscillate.
    Overdamped,
    /// No clear match (see [`damped_of`]).
    Unclear,
}

/// The damped modal table's root of each undamped shape, where the match is clear. The shapes
/// and the complex roots (series-branch relaxation roots left out) of one label are paired in
/// frequency order when there are as many of each and no real root shares the label. A label
/// whose roots are all real is overdamped when it holds both real roots of its mode, or when
/// every complex root of the table went to a shape (so none of its modes still oscillates).
/// Otherwise the match is ambiguous and left out: the damped table labels each root by its own
/// body share, so heavy damping can give two oscillating roots one label and none the other,
/// or mix a block's real and complex roots over its labels. CRH2's antisymmetric block (body
/// pitch, bogie anti-phase bounce) has real roots of each label and a complex pair labelled
/// body pitch: one of its two modes oscillates, and which one the labels do not say (body pitch
/// took the pair's ζ 0.749 and the anti-phase bounce was "overdamped"; now neither is named).
fn damped_of<'d>(
    shapes: &[crate::model::shapes::ModeShape],
    damped: &'d [crate::model::modal::DampedMode],
) -> Vec<Damped<'d>> {
    let roots_of = |kind: &str| -> Vec<&'d crate::model::modal::DampedMode> {
        damped.iter().filter(|d| d.kind == kind && d.branch.is_none()).collect()
    };
    let mut out: Vec<Damped<'d>> = shapes
        .iter()
        .enumerate()
        .map(|(m, sh)| {
            let same: Vec<usize> = (0..shapes.len()).filter(|&k| shapes[k].kind == sh.kind).collect();
            let roots = roots_of(sh.kind);
            let complex: Vec<&crate::model::modal::DampedMode> =
                roots.iter().copied().filter(|d| !d.overdamped).collect();
            if !roots.is_empty() && complex.is_empty() {
                Damped::Overdamped
            } else if same.len() == complex.len() && complex.len() == roots.len() {
                Damped::Root(complex[same.iter().position(|&k| k == m).expect("m is in same")])
            } else {
                Damped::Unclear
            }
        })
        .collect();
    let assigned = out.iter().filter(|d| matches!(d, Damped::Root(_))).count();
    let oscillating = damped.iter().filter(|d| d.branch.is_none() && !d.overdamped).count();
    if assigned < oscillating {
        for (m, d) in out.iter_mut().enumerate() {
            if matches!(d, Damped::Overdamped) && roots_of(shapes[m].kind).len() < 2 {
                *d = Damped::Unclear;
            }
        }
    }
    out
}

fn fmt_hz(f: f64) -> String {
    format!("{f:.3}")
}

/// `sensitivity.svg`: ∂ln f/∂ln x of the objective at the optimum per design variable as
/// bars; a variable on a bound is drawn in its bound's colour (a bound that stops the descent:
/// the sign says the objective would fall further beyond it). `f` is the objective as
/// optimised ([`OptimizeResult::sensitivities`]: over several conditions their aggregate);
/// `conditions` is what the title names ([`conditions_title`]).
pub fn sensitivity_svg(conditions: &str, objective: &Objective, r: &OptimizeResult) -> Result<String> {
    let n = r.sensitivities.len();
    let mut p = Panel::new(String::new(), "∂ln f/∂ln x at the optimum [-]", "");
    let mut names = Vec::new();
    let mut hi = 0.0f64;
    for (k, (v, d)) in r.sensitivities.iter().enumerate() {
        let y = (n - 1 - k) as f64;
        let bound = r.active_bounds.iter().find(|a| a.split(':').next() == Some(v.name()));
        let (rgb, label) = match bound.map(|b| b.ends_with("lower")) {
            Some(true) => ((214, 39, 40), "on its lower bound"),
            Some(false) => ((255, 127, 14), "on its upper bound"),
            None => ((31, 119, 180), "interior (no bound active)"),
        };
        p = p.mark(Mark::Rect { x0: 0.0, y0: y - 0.32, x1: *d, y1: y + 0.32, rgb, label: label.into() });
        // ∂ln f/∂ln x is dimensionless: the variable by its name alone.
        names.push((y, format!("{}: {d:+.3e}", v.name())));
        hi = hi.max(d.abs());
    }
    let hi = if hi > 0.0 && hi.is_finite() { hi } else { 1e-3 };
    p.x_range = Some((-1.25 * hi, 1.25 * hi));
    p.y_range = Some((-0.7, n as f64 - 0.3));
    p.y_names = Some(names);
    p = p.mark(Mark::VLine { x: 0.0, label: String::new(), rgb: (0, 0, 0), dashed: false });
    let title = format!(
        "Sensitivity of {} at the optimum ({} % better than the baseline): {}",
        objective.label(),
        crate::util::round_sig(r.improvement_pct, 3),
        conditions
    );
    let mut fig = Figure::grid(title, vec![p], 1);
    fig.size = (1000, 140 + 70 * n.max(2) as u32);
    render_figure(&fig)
}

/// `convergence.svg`: the best objective so far against the evaluation number for every start,
/// each in its own colour; start 0 is the baseline, the best start is named. Of a constrained
/// run with no feasible design, the least violation measure so far of each start's
/// least-violating search (log scale). The objective is
/// the one optimised (over several conditions their aggregate); `conditions` is what the title
/// names ([`conditions_title`]).
pub fn convergence_svg(conditions: &str, objective: &Objective, r: &OptimizeResult) -> Result<String> {
    let mut chart = if r.least_violating() {
        let mut c = Chart::new(
            format!("No feasible design: least-violating search of {} starts, {conditions}", r.starts.len()),
            "evaluation (log scale)",
            "least violation measure so far, sum of max(0, -margin/|limit|)^2 [-] (log scale)",
        );
        c.y_scale = Scale::Log;
        c
    } else {
        Chart::new(
            format!("Convergence of {} starts: {conditions}", r.starts.len()),
            "evaluation (log scale)",
            format!("best {} so far{}", objective.label(), unit_suffix(objective.unit())),
        )
    };
    for (i, s) in r.starts.iter().enumerate() {
        let x: Vec<f64> = (1..=s.history.len()).map(|k| k as f64).collect();
        let y: Vec<f64> = s.history.iter().map(|c| if c.is_finite() { *c } else { f64::NAN }).collect();
        let mut label = if i == 0 { "start 0 (the baseline)".to_string() } else { format!("start {i}") };
        if i == r.best_start {
            label.push_str(", best");
        }
        if !s.history.iter().any(|c| c.is_finite()) {
            label.push_str(", no feasible point");
        } else if !s.converged {
            label.push_str(", not converged");
        }
        chart = chart.add(label, x, y, Style::Line, i);
    }
    chart.x_scale = Scale::Log;
    render(&chart)
}

fn unit_suffix(u: &str) -> String {
    if u.is_empty() {
        " [-]".into()
    } else {
        format!(" [{}]", u.replace("^2", "²"))
    }
}
