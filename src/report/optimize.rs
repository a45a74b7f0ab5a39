//! The optimisation report (`rideopt --train T --objective O`): the summary as a JSON value (the
//! `--json` output and `summary.json`), the terminal table, `summary.md`, the comparison table of
//! `--train all`, `convergence.csv`, `resolved-config.toml` and the figures (PSDs, frequency responses, mode
//! shapes, sensitivities, convergence; drawn by [`crate::report::figures`]). Everything here
//! returns values or writes into any `io::Write`; nothing touches a file.

use crate::config::{BoundsFile, FactorsFile, Train, TrainFile, VehicleFile};
use crate::model::modal::{modes, Modes};
use crate::model::Suspension;
use crate::optimize::{Objective, OptimizeOptions, OptimizeResult, Problem};
use crate::report::analysis::{
    body_flex_json, elements_json, evaluation_json, evaluation_text, modes_json, params_json, scenario_json,
    scenario_line, scenario_warnings, LIMITATIONS,
};
use crate::report::figures::{self as fig, Design};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::io::{self, Write};

pub use crate::util::tool_version;

/// The hint printed when an unconstrained optimum sits on the box (SPEC §6: soft springs look
/// good while travel is free): the bounds it sits on, and whether the default `--constrained`
/// set would move it (it breaks a constraint: rerun with `--constrained`) or not (it meets them
/// all: only the box holds it, so widen `--bounds`).
pub fn bound_hint(p: &Problem, r: &OptimizeResult) -> String {
    let on = r.active_bounds.iter().map(|b| b.replacen(':', " ", 1)).collect::<Vec<_>>().join(", ");
    let band = p.scenarios.iter().map(crate::optimize::constraints::extended_max_m).fold(0.0, f64::max);
    match crate::optimize::constraints::default_set_broken(&p.scenarios, &r.baseline, &r.optimum) {
        Ok(broken) if broken.is_empty() => format!(
            "the optimum sits on the box ({on}) and already meets --constrained (strokes and wheel loads no \
worse than the baseline over wavelengths up to {band} m, body bounce at least 0.5 Hz), so --constrained gives the \
same design: widen --bounds to look beyond the box"
        ),
        Ok(broken) => format!(
            "the optimum sits on the box ({on}) and breaks --constrained's {} (strokes and wheel loads over \
wavelengths up to {band} m, SPEC 6): rerun with --constrained to hold them (or widen --bounds)",
            broken.join(", ")
        ),
        Err(_) => format!(
            "the optimum sits on the box ({on}): widen --bounds to look beyond it, or rerun with --constrained to \
keep strokes and wheel loads no worse than the baseline"
        ),
    }
}

/// One train's optimisation, as the report sees it.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// The train.
    pub train: &'a Train,
    /// The problem that was solved.
    pub problem: &'a Problem,
    /// Its result.
    pub result: &'a OptimizeResult,
    /// The options used.
    pub options: &'a OptimizeOptions,
}

fn objective_json(o: &Objective) -> Value {
    match o {
        Objective::Iso2631(w) => json!(w.name()),
        _ => Value::Null,
    }
}

fn design_json(run: &Run, s: &Suspension, objective: f64) -> Value {
    let p = run.problem;
    let evals = p.evaluations_of(s);
    // The vehicle of this design (its c2r, when a design variable, in its air spring).
    let v = p.scenarios[0].vehicle.with_suspension(*s);
    let m = modes(&v);
    let ratio: serde_json::Map<String, Value> = crate::optimize::Var::of(&p.space.baseline)
        .iter()
        .map(|v| (v.name().to_string(), json!(v.of_design(s) / v.of_design(&p.space.baseline))))
        .collect();
    json!({
        "params": params_json(s),
        "ratio_to_baseline": ratio,
        "objective": objective,
        "evaluation": evaluation_json(&evals[0]),
        "evaluations_per_condition": if evals.len() > 1 { Value::Array(evals.iter().map(evaluation_json).collect()) } else { Value::Null },
        "modes": modes_json(&m),
        "body_flex": body_flex_json(&v, &m),
        "elements": elements_json(&v),
        "body_bounce_hz": m.body_bounce_hz(),
    })
}

/// The box of each design variable, `{ "k1z": [lo, hi], … }` [SI].
fn bounds_json(p: &Problem) -> Value {
    let m: serde_json::Map<String, Value> = p
        .space
        .vars
        .iter()
        .enumerate()
        .map(|(i, v)| (v.name().to_string(), json!([p.space.lo[i], p.space.hi[i]])))
        .collect();
    Value::Object(m)
}

/// SPEC §6: any reported design whose undamped body bounce lies below v/λ_max is flagged.
fn low_bounce_flags(p: &Problem, r: &OptimizeResult) -> Vec<String> {
    [("baseline", &r.baseline), ("optimum", &r.optimum)]
        .iter()
        .filter_map(|(what, d)| crate::optimize::constraints::low_bounce_flag(p, d).map(|f| format!("{what}: {f}")))
        .collect()
}

/// The warnings about the run's inputs, each once: the train's (SPEC §9's implausible bending
/// frequency, SPEC §10's soft end bushes) and every scenario's (a track's speed range, no
/// wheelset mass, an excited band beside the Sperling band), without the "warning: " prefix.
fn input_warnings(run: &Run) -> Vec<String> {
    let mut warnings: Vec<String> = Vec::new();
    let train = run.train.notes.iter().filter_map(|n| n.strip_prefix("warning: ").map(str::to_string));
    for w in train.chain(run.problem.scenarios.iter().flat_map(scenario_warnings)) {
        if !warnings.contains(&w) {
            warnings.push(w);
        }
    }
    warnings
}

/// A sensitivity `d` for the tables: signed to four decimals, and a value that rounds to zero
/// as "0.0000" (no "-0.0000" for an interior optimum's −1e-9).
fn fmt_sensitivity(d: f64) -> String {
    if d.abs() < 5e-5 {
        "0.0000".into()
    } else {
        format!("{d:+.4}")
    }
}

/// The starts that ran with the run's own tolerances and iteration limit: every start, or in a
/// constrained run the polished ones (every start again when none found a feasible design:
/// each then ran a least-violating search).
fn final_starts(r: &OptimizeResult) -> Vec<usize> {
    match &r.constrained {
        Some(c) if !c.least_violating => c.phases.polished.clone(),
        _ => (0..r.starts.len()).collect(),
    }
}

/// The warning for starts that stopped at the iteration limit (of those that ran with the
/// run's tolerances), if any.
fn unconverged_warning(r: &OptimizeResult) -> Option<String> {
    let finals = final_starts(r);
    let unconverged = finals.iter().filter(|&&i| !r.starts[i].converged).count();
    (unconverged > 0).then(|| match &r.constrained {
        Some(_) if r.least_violating() => format!(
            "{unconverged} of {} least-violating searches stopped at the iteration limit without meeting the termination test",
            finals.len()
        ),
        Some(c) => format!(
            "{unconverged} of {} polished starts stopped at the iteration limit ({}) without meeting the termination test",
            finals.len(),
            c.phases.polish_max_iters
        ),
        None => format!(
            "{unconverged} of {} starts stopped at the iteration limit without meeting the termination test",
            finals.len()
        ),
    })
}

/// The `summary.json` object of one train (the shape issue 3 asks for, plus details).
pub fn summary_json(run: &Run) -> Value {
    let (p, r) = (run.problem, run.result);
    let bounds = bounds_json(p);
    let sens: serde_json::Map<String, Value> =
        r.sensitivities.iter().map(|(v, d)| (v.name().to_string(), json!(d))).collect();
    let mut warnings = input_warnings(run);
    if r.baseline_clipped {
        warnings.push("the box excludes the baseline: start 0 is the baseline clipped into the box".into());
    }
    warnings.extend(low_bounce_flags(p, r));
    if let Some(w) = unconverged_warning(r) {
        warnings.push(w);
    }
    json!({
        "train": run.train.key,
        "train_name": run.train.name,
        "tool": tool_version(),
        "objective": p.objective.name(),
        "weighting": objective_json(&p.objective),
        "objective_unit": p.objective.unit(),
        "domain": p.domain_description(),
        "point": p.point.name(),
        "aggregate": p.aggregate.name(),
        "scenario": scenario_json(&p.scenarios[0]),
        "body_flex": body_flex_json(&p.scenarios[0].vehicle, &modes(&p.scenarios[0].vehicle.with_suspension(r.optimum))),
        "elements": elements_json(&p.scenarios[0].vehicle),
        "scenarios": p.scenarios.iter().map(scenario_json).collect::<Vec<_>>(),
        "vars": p.space.vars.iter().map(|v| v.name()).collect::<Vec<_>>(),
        "bounds": bounds,
        "baseline": design_json(run, &r.baseline, r.baseline_objective),
        "optimum": design_json(run, &r.optimum, r.optimum_objective),
        "improvement_pct": r.improvement_pct,
        "active_bounds": r.active_bounds,
        "sensitivities": sens,
        "per_condition": r.per_condition,
        "starts_spread": r.starts_spread,
        "baseline_clipped": r.baseline_clipped,
        "best_start": r.best_start,
        "start_cost": if r.least_violating() { "violation" } else { "objective" },
        "starts": r.starts.iter().enumerate().map(|(i, s)| {
            let mut start = json!({
            "start": i,
            "best_objective": match &r.constrained {
                Some(c) if c.least_violating => c.start_objectives[i],
                _ => s.best_cost,
            },
            "params": params_json(&p.space.design(&s.best_y)),
            "evaluations": s.evaluations,
            "iterations": s.iterations,
            "converged": s.converged,
            "infinite_costs": s.infinite_costs,
            });
            if r.least_violating() {
                start["violation"] = json!(s.best_cost);
            }
            start
        }).collect::<Vec<_>>(),
        "evaluations": r.evaluations,
        "infinite_costs": r.infinite_costs,
        "constraints": r.constrained.as_ref().map(|c| json!(c.constraints)).unwrap_or_else(|| json!([])),
        "feasible": r.constrained.as_ref().map(|c| c.feasible).unwrap_or(true),
        "constrained": r.constrained,
        "options": run.options,
        "termination": "Nelder-Mead (argmin) in bounded log space: simplex spread <= x_tol (scaled log variables) and objective spread <= f_tol (relative), at most max_iters iterations per start; restarts from the best point while they gain more than f_tol",
        "warnings": warnings,
        "limitations": LIMITATIONS,
        "wall_s": r.wall_s,
    })
}

fn fmt_obj(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.5}")
    } else {
        "inf".into()
    }
}

fn objective_title(p: &Problem) -> String {
    let unit = if p.objective.unit().is_empty() { String::new() } else { format!(" [{}]", p.objective.unit()) };
    let agg = if p.scenarios.len() > 1 {
        format!(", {} over {} conditions", p.aggregate.name(), p.scenarios.len())
    } else {
        String::new()
    };
    let point = match p.point {
        crate::optimize::Point::Max => "the largest of the body centre, front and rear".to_string(),
        other => format!("the body {}", other.name()),
    };
    format!("{}{} at {point}{}", p.objective.label(), unit, agg)
}

fn modes_side_by_side(a: &Modes, b: &Modes) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "  {:<26} {:>10} {:>10}   (undamped natural frequencies [Hz])", "mode", "baseline", "optimum");
    for (i, u) in a.undamped.iter().enumerate() {
        let o = b.undamped.get(i).map_or(String::from("-"), |m| format!("{:.4}", m.freq_hz));
        let kind = if b.undamped.get(i).is_some_and(|m| m.kind != u.kind) {
            format!("{} / {}", u.kind, b.undamped[i].kind)
        } else {
            u.kind.to_string()
        };
        let _ = writeln!(s, "  {:<26} {:>10.4} {:>10}", kind, u.freq_hz, o);
    }
    if let Some(note) = a.undamped_note().or(b.undamped_note()) {
        let _ = writeln!(s, "  ({note})");
    }
    let _ = writeln!(s, "  damped modes (|l|/2pi Hz, zeta):");
    let n = a.damped.len().max(b.damped.len());
    // SPEC §10's relaxation roots (a damper on its bushes, the reservoir behind its orifice):
    // tagged a, b, … with the element named below the table, as `analyze` names it per root.
    let mut branches: Vec<&str> = Vec::new();
    for d in a.damped.iter().chain(&b.damped) {
        if let Some(br) = d.branch {
            if !branches.contains(&br) {
                branches.push(br);
            }
        }
    }
    let tag = |br: &str| (b'a' + branches.iter().position(|x| *x == br).unwrap_or(0) as u8) as char;
    let flag_w = if branches.is_empty() { 5 } else { 7 };
    let cell = |m: Option<&crate::model::modal::DampedMode>| {
        m.map_or(String::new(), |d| {
            let flag = match (d.overdamped, d.branch) {
                (true, Some(br)) => format!(" real {}", tag(br)),
                (true, None) => " real".to_string(),
                (false, _) => String::new(),
            };
            format!("{:<24} {:>7.4} {:>6.3}{flag:<flag_w$}", d.kind, d.freq_hz, d.damping_ratio)
        })
    };
    let w = 39 + flag_w;
    let _ = writeln!(s, "  {:<w$} | optimum", "baseline");
    for i in 0..n {
        let _ = writeln!(s, "  {:<w$} | {}", cell(a.damped.get(i)), cell(b.damped.get(i)));
    }
    for (k, br) in branches.iter().enumerate() {
        let _ = writeln!(
            s,
            "  {}: a series element's relaxation root, energy mostly in the {br}",
            (b'a' + k as u8) as char
        );
    }
    s
}

/// The terminal report of one train.
pub fn summary_text(run: &Run) -> String {
    let (p, r, t) = (run.problem, run.result, run.train);
    let mut s = String::new();
    let _ = writeln!(s, "rideopt optimize: {} ({})", t.name, t.key);
    if let Some(n) = &t.note {
        let _ = writeln!(s, "  note: {n}");
    }
    let _ = writeln!(s, "Objective: {} ({})", objective_title(p), p.domain_description());
    for sc in &p.scenarios {
        let _ = writeln!(s, "Scenario: {}", scenario_line(sc));
    }
    for w in input_warnings(run) {
        let _ = writeln!(s, "  warning: {w}");
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "  {:<5} {:<6} {:>12} {:>12} {:>8}   {:<27} {:>11}",
        "var", "unit", "baseline", "optimum", "ratio", "box", "dln f/dln x"
    );
    for &v in crate::optimize::Var::of(&p.space.baseline) {
        let (base_v, opt_v) = (v.of_design(&p.space.baseline), v.of_design(&r.optimum));
        let (boxs, sens) = match p.space.vars.iter().position(|w| *w == v) {
            Some(k) => {
                let flag = r.active_bounds.iter().find(|a| a.starts_with(v.name())).map_or("", |a| {
                    if a.ends_with("lower") {
                        " <lower"
                    } else {
                        " <upper"
                    }
                });
                (
                    format!("{:.4e}-{:.4e}{}", p.space.lo[k], p.space.hi[k], flag),
                    r.sensitivities.iter().find(|(w, _)| *w == v).map_or(String::new(), |(_, d)| fmt_sensitivity(*d)),
                )
            }
            None => ("(fixed at baseline)".to_string(), String::new()),
        };
        let _ = writeln!(
            s,
            "  {:<5} {:<6} {:>12.5e} {:>12.5e} {:>8.4}   {:<27} {:>11}",
            v.name(),
            v.unit(),
            base_v,
            opt_v,
            opt_v / base_v,
            boxs,
            sens
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Objective {}: baseline {} -> optimum {}   improvement {:.2} %",
        p.objective.label(),
        fmt_obj(r.baseline_objective),
        fmt_obj(r.optimum_objective),
        r.improvement_pct
    );
    if p.scenarios.len() > 1 {
        let _ = writeln!(
            s,
            "  {:>10} {:<14} {:>10} {:>10} {:>13}",
            "speed km/h", "track", "baseline", "optimum", "improvement %"
        );
        for c in &r.per_condition {
            let _ = writeln!(
                s,
                "  {:>10.1} {:<14} {:>10} {:>10} {:>13.2}",
                c.speed_kmh,
                c.track,
                fmt_obj(c.baseline),
                fmt_obj(c.optimum),
                100.0 * (c.baseline - c.optimum) / c.baseline
            );
        }
    }
    if r.active_bounds.is_empty() {
        let _ = writeln!(s, "Active bounds: none (interior optimum)");
    } else {
        let _ = writeln!(s, "Active bounds: {}", r.active_bounds.join(", "));
        if r.constrained.is_none() {
            let _ = writeln!(s, "  hint: {}", bound_hint(p, r));
        }
    }
    if let Some(c) = &r.constrained {
        let _ = writeln!(
            s,
            "Constraints ({}):",
            if c.feasible { "feasible" } else { "NO FEASIBLE DESIGN IN THE BOX: least-violating design" }
        );
        let _ = writeln!(
            s,
            "  {:<36} {:<4} {:>11} {:>11} {:>11} {:>11} {:>7} {:>11}",
            "constraint", "unit", "limit", "baseline", "optimum", "margin", "active", "multiplier"
        );
        for row in &c.constraints {
            let _ = writeln!(
                s,
                "  {:<36} {:<4} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.3e} {:>7} {:>11}",
                row.name,
                row.unit,
                row.limit,
                row.baseline,
                row.optimum,
                row.margin,
                if row.active { "yes" } else { "" },
                row.multiplier.map_or(String::new(), |m| format!("{m:.4e}"))
            );
        }
        if c.constraints.iter().any(|row| row.unit != "Hz") {
            let sc = &p.scenarios[0];
            let _ = writeln!(
                s,
                "  (strokes and wheel loads over wavelengths {}-{} m (SPEC 6), so a body mode below the comfort band \
counts; the tables below are on the scenario's band; multipliers in objective units per constraint unit)",
                sc.spec.band.min_m,
                crate::optimize::constraints::extended_max_m(sc)
            );
        }
        if let Some(f) = &c.low_bounce_flag {
            let _ = writeln!(s, "  warning: {f}");
        }
    }
    if r.constrained.is_none() {
        for f in low_bounce_flags(p, r) {
            let _ = writeln!(s, "warning: {f}");
        }
    }
    let eb = p.evaluations_of(&r.baseline);
    let eo = p.evaluations_of(&r.optimum);
    // A time-domain objective: the tables are the frequency-domain evaluation of both designs
    // on the scenario, which the objective did not see; say so.
    let cond = if p.time_domain.is_some() {
        "frequency domain on the scenario above, not the objective's time-domain input"
    } else {
        "first condition"
    };
    let _ = writeln!(s, "\nComfort indices, baseline ({cond}):");
    s += &evaluation_text(&eb[0]);
    let _ = writeln!(s, "Comfort indices, optimum ({cond}):");
    s += &evaluation_text(&eo[0]);
    let mb = modes(&p.scenarios[0].vehicle.with_suspension(r.baseline));
    let mo = modes(&p.scenarios[0].vehicle.with_suspension(r.optimum));
    let _ = writeln!(s, "Modes:");
    s += &modes_side_by_side(&mb, &mo);
    let best = format!("best: start {}{}", r.best_start, if r.best_start == 0 { " = the baseline" } else { "" });
    let finals = final_starts(r);
    let conv = finals.iter().filter(|&&i| r.starts[i].converged).count();
    match &r.constrained {
        None => {
            let _ = writeln!(
                s,
                "Starts: {} ({best}), converged {conv}/{}, spread of the starts' best objectives {:.3e}",
                r.starts.len(),
                r.starts.len(),
                r.starts_spread
            );
        }
        Some(c) => {
            let ph = &c.phases;
            let explored = format!(
                "Starts: {} explored (at most {} iterations, x_tol {:.0e}, f_tol {:.0e})",
                r.starts.len(),
                ph.explore_max_iters,
                ph.explore_x_tol,
                ph.explore_f_tol
            );
            let rest = if r.least_violating() {
                format!(
                    "none found a feasible design; each then searched the least-violating design (SPEC 6) with the \
run's tolerances, converged {conv}/{} ({best}), spread of the starts' least violation measures {:.3e}",
                    r.starts.len(),
                    r.starts_spread
                )
            } else if c.only_baseline_feasible {
                "none found a feasible point; the baseline itself meets every constraint and is the optimum".into()
            } else {
                format!(
                    "{} polished with the run's tolerances (at most {} iterations: start{} {}), converged {conv}/{} \
polished ({best}), spread of the starts' best objectives {:.3e}",
                    ph.polished.len(),
                    ph.polish_max_iters,
                    if ph.polished.len() == 1 { "" } else { "s" },
                    ph.polished.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(", "),
                    ph.polished.len(),
                    r.starts_spread
                )
            };
            let _ = writeln!(s, "{explored}, {rest}");
        }
    }
    if let Some(w) = unconverged_warning(r) {
        let _ = writeln!(s, "  warning: {w}");
    }
    if r.baseline_clipped {
        let _ = writeln!(s, "  note: the box excludes the baseline; start 0 is the baseline clipped into the box");
    }
    let _ = writeln!(
        s,
        "Evaluations: {} ({} could not be evaluated), wall time {:.1} ms ({:.0} evaluations/s)",
        r.evaluations,
        r.infinite_costs,
        r.wall_s * 1e3,
        r.evaluations as f64 / r.wall_s.max(1e-12)
    );
    s
}

/// The comparison table of several trains (`--train all`).
pub fn comparison_text(runs: &[Run]) -> String {
    let mut s = String::new();
    let active = |r: &OptimizeResult| {
        if r.active_bounds.is_empty() {
            "none".to_string()
        } else {
            r.active_bounds.join(",")
        }
    };
    // The active-bounds column as wide as its longest entry (four bounds need 40 characters).
    let bw = runs.iter().map(|run| active(run.result).len()).max().unwrap_or(0).max(36);
    let _ = writeln!(s, "Comparison ({}):", runs.first().map_or(String::new(), |r| objective_title(r.problem)));
    let _ = writeln!(
        s,
        "  {:<11} {:>10} {:>10} {:>8}  {:>7} {:>7} {:>7} {:>7}  {:<bw$} {:>7} {:>8}",
        "train",
        "baseline",
        "optimum",
        "impr. %",
        "k1z x",
        "c1z x",
        "k2z x",
        "c2z x",
        "active bounds",
        "evals",
        "wall ms"
    );
    for run in runs {
        let r = run.result;
        let ratio: Vec<f64> = r.optimum.to_array().iter().zip(r.baseline.to_array()).map(|(o, b)| o / b).collect();
        let _ = writeln!(
            s,
            "  {:<11} {:>10} {:>10} {:>8.2}  {:>7.3} {:>7.3} {:>7.3} {:>7.3}  {:<bw$} {:>7} {:>8.1}",
            if r.least_violating() { format!("{}*", run.train.key) } else { run.train.key.clone() },
            fmt_obj(r.baseline_objective),
            fmt_obj(r.optimum_objective),
            r.improvement_pct,
            ratio[0],
            ratio[1],
            ratio[2],
            ratio[3],
            active(r),
            r.evaluations,
            r.wall_s * 1e3
        );
    }
    if runs.iter().any(|run| run.result.least_violating()) {
        let _ = writeln!(
            s,
            "  * no design in the box meets the constraints: the least-violating design (SPEC 6), its optimum and improvement are not a feasible result"
        );
    }
    s
}

/// `summary.md` of one train (the terminal report in a code block, with a heading).
pub fn summary_md(run: &Run) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# rideopt optimisation: {} ({})\n", run.train.name, run.train.key);
    let _ = writeln!(
        s,
        "Objective: {} ({}). Tool: {}.\n",
        objective_title(run.problem),
        run.problem.domain_description(),
        tool_version()
    );
    let _ = writeln!(s, "```text\n{}```\n", summary_text(run));
    let _ = writeln!(
        s,
        "Files: `summary.json` (everything, SI units), `convergence.csv`, `resolved-config.toml`, `psd.svg` (body-acceleration PSDs per point), `frf.svg` (|a/z| per point), `modes.svg` (mode shapes), `sensitivity.svg` (∂ln f/∂ln x at the optimum), `convergence.svg`{}.\n",
        if run.problem.scenarios.len() > 1 { "; psd.svg and frf.svg show the first condition, `psd-<V>kmh-<TRACK>.svg` and `frf-<V>kmh-<TRACK>.svg` each further one" } else { "" }
    );
    let _ = writeln!(s, "{LIMITATIONS}");
    s
}

/// `summary.md` of several trains: the comparison table, then each train's report.
pub fn comparison_md(runs: &[Run]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# rideopt optimisation: {} trains\n", runs.len());
    let _ = writeln!(s, "```text\n{}```\n", comparison_text(runs));
    for run in runs {
        let _ = writeln!(s, "## {} ({})\n\n```text\n{}```\n", run.train.name, run.train.key, summary_text(run));
    }
    let _ = writeln!(s, "{LIMITATIONS}");
    s
}

/// The column of convergence.csv: the objective's index as cases.csv names it, `best`, the
/// point and the unit (`wz_best_centre`, `aw_wk_best_max_m_s2`), as table.csv's
/// `wz_optimal_centre`.
pub fn convergence_column(p: &Problem, r: &OptimizeResult) -> String {
    if r.least_violating() {
        return "violation_best".into();
    }
    let index = crate::sweep::Index::of_objective(p.objective);
    let name = index.map_or_else(|| p.objective.label().replace('-', "_"), |i| i.name().to_string());
    let unit = index.map_or(String::new(), |i| crate::sweep::layout::with_unit("", i.unit()));
    format!("{name}_best_{}{unit}", p.point.name())
}

/// `convergence.csv`: `start,evaluation,<objective>_best_<point>[_unit]` for every evaluation
/// of every start (start 0 = the baseline; evaluations counted from 1 within each start; the
/// best objective so far, aggregated over the operating conditions as optimised); of a
/// constrained run with no feasible design, `violation_best`: the least violation measure so
/// far of each start's least-violating search. A start has no rows before its first point (a
/// constrained start before its first feasible one, none if it found none).
pub fn write_convergence_csv(mut w: impl Write, p: &Problem, r: &OptimizeResult) -> io::Result<()> {
    writeln!(w, "start,evaluation,{}", convergence_column(p, r))?;
    for (i, s) in r.starts.iter().enumerate() {
        // No row before a start's first point (a constrained start's first feasible one).
        for (k, c) in s.history.iter().enumerate().filter(|(_, c)| c.is_finite()) {
            writeln!(w, "{i},{},{c:e}", k + 1)?;
        }
    }
    Ok(())
}

/// The file name of condition `sc`'s figure `what` (`psd`, `frf`) after the first condition:
/// `psd-250kmh-german-high.svg` (the track's name made file-safe: anything but ASCII letters,
/// digits, `-` and `.` becomes `_`).
pub fn condition_figure_name(what: &str, sc: &crate::evaluate::Scenario) -> String {
    let track = crate::util::file_safe(&sc.spec.spectrum.name());
    format!("{what}-{}kmh-{track}.svg", crate::util::round_sig(sc.spec.speed * 3.6, 6))
}

/// The figures of one train's optimisation as `(file name, SVG)` pairs: `psd.svg`, `frf.svg`
/// (the first operating condition), `modes.svg` (the optimum's modes, the baseline's
/// frequencies in the titles), `sensitivity.svg` and `convergence.svg` (the objective as
/// optimised: over several conditions their aggregate), and with several conditions
/// (`--speeds-kmh`, `--tracks`) `psd-<V>kmh-<TRACK>.svg` and `frf-<V>kmh-<TRACK>.svg` for
/// every further condition ([`condition_figure_name`]; the titles say "condition k of n"). See
/// [`crate::report::figures`].
pub fn figures(run: &Run) -> crate::Result<Vec<(String, String)>> {
    let (p, r, t) = (run.problem, run.result, run.train);
    let sc = &p.scenarios[0];
    let designs =
        [Design { name: "baseline", suspension: r.baseline }, Design { name: "optimum", suspension: r.optimum }];
    let n = p.scenarios.len();
    let of = |k: usize| (n > 1).then_some((k + 1, n));
    let conditions = fig::conditions_title(t, &p.scenarios, p.aggregate);
    let mut files = vec![
        ("psd.svg".to_string(), fig::psd_svg(t, sc, &p.objective, &designs, of(0))?),
        ("frf.svg".to_string(), fig::frf_svg(t, sc, &p.objective, &designs, of(0))?),
        (
            "modes.svg".to_string(),
            fig::modes_svg(
                t,
                &sc.vehicle.with_suspension(r.optimum),
                "optimum",
                Some(&sc.vehicle.with_suspension(r.baseline)),
            )?,
        ),
        ("sensitivity.svg".to_string(), fig::sensitivity_svg(&conditions, &p.objective, r)?),
        ("convergence.svg".to_string(), fig::convergence_svg(&conditions, &p.objective, r)?),
    ];
    for (k, sc) in p.scenarios.iter().enumerate().skip(1) {
        for (what, svg) in [
            ("psd", fig::psd_svg(t, sc, &p.objective, &designs, of(k))?),
            ("frf", fig::frf_svg(t, sc, &p.objective, &designs, of(k))?),
        ] {
            let mut name = condition_figure_name(what, sc);
            if files.iter().any(|(f, _)| *f == name) {
                // Two tracks whose names differ only in characters made file-safe.
                name = format!("{}-{}.svg", name.trim_end_matches(".svg"), k + 1);
            }
            files.push((name, svg));
        }
    }
    Ok(files)
}

/// Removes null members (absent optional keys, which TOML cannot write) from every object.
fn drop_nulls(v: &mut Value) {
    match v {
        Value::Object(m) => {
            m.retain(|_, x| !x.is_null());
            m.values_mut().for_each(drop_nulls);
        }
        Value::Array(a) => a.iter_mut().for_each(drop_nulls),
        _ => {}
    }
}

/// `resolved-config.toml`: the tool version, the train exactly as used (its `[train]` table is a
/// valid `--config` file on its own once the `train.` prefix is dropped), the resolved
/// scenario(s) and the optimisation options.
pub fn resolved_config_toml(run: &Run) -> crate::Result<String> {
    let t = run.train;
    let v = &t.vehicle;
    let s = v.suspension;
    let f = v.factors;
    let file = TrainFile {
        key: t.key.clone(),
        name: t.name.clone(),
        service_speed_kmh: t.service_speed_kmh(),
        note: t.note.clone(),
        vehicle: VehicleFile {
            m_c: v.m_c,
            i_c: v.i_c,
            bogie_spacing_m: 2.0 * v.l_c,
            m_b: v.m_b,
            i_b: v.i_b,
            wheelbase_m: 2.0 * v.l_b,
            k1z: s.k1z,
            c1z: s.c1z,
            k2z: s.k2z,
            c2z: s.c2z,
            m_w: v.m_w,
            k1s: v.elements.k1s,
            k2s: v.elements.k2s,
            k2r: v.elements.k2r,
            c2r: v.elements.c2r,
        },
        element_factors: if f.is_unity() {
            None
        } else {
            Some(FactorsFile { k1z: Some(f.k1z), c1z: Some(f.c1z), k2z: Some(f.k2z), c2z: Some(f.c2z) })
        },
        bounds: if t.bounds == BoundsFile::default() { None } else { Some(t.bounds) },
        body_flex: crate::config::BodyFlexFile::of(v.flex),
    };
    let p = run.problem;
    let scen: Vec<Value> = p
        .scenarios
        .iter()
        .map(|sc| {
            json!({
                "speed_kmh": sc.spec.speed * 3.6,
                "track": sc.spec.spectrum.name(),
                "wavelength_m": [sc.spec.band.min_m, sc.spec.band.max_m],
                "grid_box": [sc.spec.box_lo, sc.spec.box_hi],
                "frequency_nodes": sc.node_count(),
            })
        })
        .collect();
    let bounds = bounds_json(p);
    let opt = json!({
        "objective": p.objective.name(),
        "weighting": match p.objective { Objective::Iso2631(w) => w.name().to_string(), _ => "none".to_string() },
        "point": p.point.name(),
        "aggregate": p.aggregate.name(),
        "vars": p.space.vars.iter().map(|v| v.name()).collect::<Vec<_>>(),
        "bounds": bounds,
        "starts": run.options.starts,
        "seed": run.options.seed,
        "max_iters": run.options.max_iters,
        "x_tol": run.options.x_tol,
        "f_tol": run.options.f_tol,
        "constraints": p.constraints().iter().map(|c| c.name()).collect::<Vec<_>>(),
    });
    let mut doc = json!({ "tool": tool_version(), "train": file, "scenario": scen, "optimize": opt });
    drop_nulls(&mut doc);
    let mut out =
        String::from("# Resolved configuration of this rideopt run (SI units unless the key says otherwise).\n");
    out += &toml::to_string(&doc)
        .map_err(|e| crate::Error::Unsupported(format!("cannot write resolved-config.toml: {e}")))?;
    Ok(out)
}
