//! The rows of `cases.csv` (columns in `layout.rs`): row formatting (in rayon workers, collected in
//! case order, so the bytes do not depend on the thread count), the scan behind resume and
//! merge (header check, consecutive ids, a torn or damaged last line found and cut off), and
//! the manifest stored next to the results.
//!
//! Floats are written in shortest round-trip form: the shortest decimal that reads back to the
//! same bits (as Ryū and zmij write it, see [`push_f64`] and [`float_text`]; a failed output is
//! `NaN` or `inf`); speeds as written in the plan. Units: design variables in SI (N/m, N·s/m),
//! speed in km/h, accelerations in m/s², strokes in m, wheel-load ratios dimensionless.
//! `status` is `ok` or `failed: <reason>`; a failed case keeps its row (its index columns empty
//! when the scenario itself could not be prepared) and the sweep goes on.

use super::columns::ColumnPart;
use super::float_text;
use super::layout::{output_values, Kind, Layout, FORMAT_VERSION};
use super::outcome::Outcome;
use super::plan::{Method, Plan, Shard};
use crate::error::{Error, Result};
use crate::evaluate::{evaluate_reusing, evaluate_vehicle, Evaluation, PrimaryTerms, Scenario};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::borrow::Borrow;
use std::collections::HashMap;
use std::ops::Range;

/// A scenario of the plan, prepared (or the reason it could not be), with its row prefix.
#[derive(Debug)]
pub struct PreparedScenario {
    /// The prepared scenario, or why preparing it failed.
    pub scenario: std::result::Result<Scenario, String>,
    /// `train,speed_kmh,track` of its rows.
    prefix: String,
}

impl PreparedScenario {
    /// Prepares scenario `s` of `plan` (the one expensive step per scenario).
    pub fn prepare(plan: &Plan, s: usize) -> PreparedScenario {
        let train = plan.train_of(s);
        let scenario = Scenario::prepare(&train.vehicle, &plan.scenario_spec(s)).map_err(|e| e.to_string());
        let prefix = format!("{},{},{}", train.key, plan.scenarios[s].speed_kmh, plan.track_of(s));
        PreparedScenario { scenario, prefix }
    }
}

/// Makes a failure reason safe for an unquoted CSV field.
fn sanitize(reason: &str) -> String {
    reason.replace([',', '"', '\n', '\r'], " ")
}

/// Appends `,` and `v` in shortest round-trip form: the shortest decimal that reads back to the
/// same bits, in the layout of Ryū and of serde_json (whose formatter, the `zmij` crate, this
/// calls directly): `300.0`, `0.0012`, `1.5e-7`; `NaN`, `inf`, `-inf` for non-finite values.
/// A row's floats go through [`float_text::push_each_around`], which writes the same bytes.
pub fn push_f64(out: &mut String, v: f64) {
    float_text::push_one(out, v);
}

/// What evaluating one case gave: its evaluation, or the status of a case without outputs.
pub type CaseResult = std::result::Result<Evaluation, String>;

/// Evaluates case `case_id` (its variable values go to `values`): the evaluation, or the
/// status of a case whose scenario could not be prepared or whose evaluation panicked.
/// `terms` carries the primary-only terms from one case to the next (cases evaluated in turn
/// on one thread; see [`evaluate_reusing`]).
pub fn evaluate_case(
    plan: &Plan,
    case_id: u64,
    prepared: &PreparedScenario,
    values: &mut [f64],
    terms: &mut PrimaryTerms,
) -> CaseResult {
    let unguarded = || evaluate_case_unguarded(plan, case_id, prepared, values, terms);
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(unguarded)).unwrap_or_else(|panic| {
        let msg = panic
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown".into());
        Err(format!("failed: evaluation panicked: {}", sanitize(&msg)))
    })
}

/// [`evaluate_case`] without its guard against a panic (the caller catches it).
fn evaluate_case_unguarded(
    plan: &Plan,
    case_id: u64,
    prepared: &PreparedScenario,
    values: &mut [f64],
    terms: &mut PrimaryTerms,
) -> CaseResult {
    let sc = scenario_of_case(plan, case_id, prepared, values)?;
    Ok(evaluate_design(plan, plan.split_id(case_id).0, values, sc, terms))
}

/// The variable values of case `case_id` into `values`, and its prepared scenario (or the
/// status of a case whose scenario could not be prepared).
fn scenario_of_case<'p>(
    plan: &Plan,
    case_id: u64,
    prepared: &'p PreparedScenario,
    values: &mut [f64],
) -> std::result::Result<&'p Scenario, String> {
    plan.design_values(plan.split_id(case_id).1, values);
    prepared.scenario.as_ref().map_err(|reason| format!("failed: scenario not prepared: {}", sanitize(reason)))
}

/// The evaluation of the design `values` of scenario `s` on its prepared scenario `sc`.
fn evaluate_design(plan: &Plan, s: usize, values: &[f64], sc: &Scenario, terms: &mut PrimaryTerms) -> Evaluation {
    if plan.train_of(s).vehicle.flex.is_some() {
        evaluate_vehicle(&plan.vehicle(s, values), sc)
    } else {
        evaluate_reusing(&plan.design(s, values), sc, terms)
    }
}

/// The status of an evaluated case: `ok`, or `failed: non-finite output`.
fn evaluated_status(e: &Evaluation) -> &'static str {
    if e.is_finite() {
        "ok"
    } else {
        NON_FINITE_STATUS
    }
}

/// Appends the CSV row (with its line break) of case `case_id` of scenario `prepared`: id,
/// train, speed, track, variables, then `layout`'s outputs around the status (empty fields for
/// a case without outputs).
pub fn push_csv_row(
    out: &mut String,
    layout: &Layout,
    case_id: u64,
    prepared: &PreparedScenario,
    values: &[f64],
    r: &CaseResult,
) {
    out.push_str(itoa::Buffer::new().format(case_id));
    out.push(',');
    out.push_str(&prepared.prefix);
    match r {
        Ok(e) => {
            // The variables and outputs in one pass, the status among them.
            let v = output_values(e);
            let (mut stack, mut heap) = ([0.0; 64], Vec::new());
            let total = values.len() + layout.output_slots().len();
            let floats = if total <= stack.len() {
                &mut stack[..total]
            } else {
                heap.resize(total, 0.0);
                &mut heap[..]
            };
            floats[..values.len()].copy_from_slice(values);
            for (f, &s) in floats[values.len()..].iter_mut().zip(layout.output_slots()) {
                *f = v[s];
            }
            let status_at = values.len() + layout.failed_before_status();
            float_text::push_each_around(out, floats, status_at, evaluated_status(e));
        }
        Err(status) => {
            float_text::push_each(out, values);
            (0..layout.failed_before_status()).for_each(|_| out.push(','));
            out.push(',');
            out.push_str(status);
            (0..layout.failed_after_status()).for_each(|_| out.push(','));
        }
    }
    out.push('\n');
}

/// The outcome of an evaluated (or failed) case.
fn outcome_of(plan: &Plan, case_id: u64, r: &CaseResult) -> Outcome {
    match r {
        Ok(e) => Outcome::of(plan, case_id, e),
        Err(_) => Outcome::failed(case_id),
    }
}

/// Evaluates one case, appends its CSV row in `layout` (with the line break) to `out` and
/// returns what the post-processing needs of it.
pub fn format_row(
    out: &mut String,
    plan: &Plan,
    layout: &Layout,
    case_id: u64,
    prepared: &PreparedScenario,
    values: &mut [f64],
) -> Outcome {
    let r = evaluate_case(plan, case_id, prepared, values, &mut PrimaryTerms::default());
    push_csv_row(out, layout, case_id, prepared, values, &r);
    outcome_of(plan, case_id, &r)
}

/// Cases per rayon task when formatting a batch, at most (see [`chunk_len`]).
pub const CHUNK: u64 = 256;

/// Cases per rayon task for a batch of `len` cases on `threads` workers: [`CHUNK`], or fewer so
/// that each worker gets at least four tasks (a 10⁴-case batch holds 40 chunks of 256, so on 64
/// threads 24 would wait for every batch), but at least 16. The rows do not depend on it: the
/// parts are concatenated in order, and a Parquet part has one page per column whatever its
/// chunks.
pub fn chunk_len(len: u64, threads: usize) -> u64 {
    (len / (4 * threads.max(1) as u64)).clamp(16, CHUNK)
}

/// The rows of one rayon task and their outcomes; reused from batch to batch (the buffers keep
/// their capacity, so memory is allocated once and not faulted in again for every batch).
#[derive(Debug, Default, Clone)]
pub struct BatchPart {
    /// CSV rows with their line breaks, in id order (empty for a columnar batch).
    pub rows: String,
    /// The rows as typed columns (empty for a CSV batch).
    pub cols: ColumnPart,
    /// One outcome per row.
    pub outcomes: Vec<Outcome>,
}

/// How the workers record the rows of a batch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowForm {
    /// CSV text ([`BatchPart::rows`]).
    Text,
    /// Typed columns ([`BatchPart::cols`]).
    Columns,
}

/// Evaluates the cases `ids` in parallel (in the current rayon pool) into `parts` (resized to
/// one part per [`chunk_len`] cases, each cleared first; concatenated in order they are the rows in
/// id order) in `layout`, as text or columns. `prepared` must hold every scenario the ids
/// touch; `progress` is called with the number of cases finished by each task.
pub fn format_batch_into<P: Borrow<PreparedScenario> + Sync>(
    plan: &Plan,
    layout: &Layout,
    form: RowForm,
    prepared: &HashMap<usize, P>,
    ids: Range<u64>,
    parts: &mut Vec<BatchPart>,
    progress: &(dyn Fn(u64) + Sync),
) {
    let chunk = chunk_len(ids.end - ids.start, rayon::current_num_threads());
    let n = (ids.end - ids.start).div_ceil(chunk) as usize;
    parts.resize_with(n, BatchPart::default);
    // One rayon task per chunk (`with_max_len(1)`): rayon otherwise groups several chunks into
    // one leaf that cannot be split once it runs, and at the end of a batch one worker waited
    // for the other's leaf (up to 4 ms of 14 per batch on two threads).
    parts.par_iter_mut().with_max_len(1).enumerate().for_each(|(k, part)| {
        let a = ids.start + k as u64 * chunk;
        fill_part(plan, layout, form, prepared, a..(a + chunk).min(ids.end), part);
        progress(part.outcomes.len() as u64);
    });
}

/// Evaluates the cases `ids` (one after the other, on this thread) into `part` (cleared
/// first) in `layout`, as text or columns: one chunk of [`format_batch_into`]. `prepared` must
/// hold every scenario the ids touch.
pub fn fill_part<P: Borrow<PreparedScenario>>(
    plan: &Plan,
    layout: &Layout,
    form: RowForm,
    prepared: &HashMap<usize, P>,
    ids: Range<u64>,
    part: &mut BatchPart,
) {
    // One guard for the whole chunk (a guard per case cost a copy of every evaluation). If a
    // case panics, the chunk is evaluated again case by case, each under its own guard, so that
    // only the cases that panic are marked failed (a panic hook that asks
    // `panic_will_be_retried` prints each message once, from the second pass).
    fill_part_using(plan, layout, form, prepared, ids, part, [evaluate_case_unguarded, evaluate_case]);
}

thread_local! {
    /// Set while this thread evaluates a chunk under its one guard (see [`fill_part`]).
    static FIRST_PASS: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether a panic on this thread now comes from a chunk's first pass, which [`fill_part`]
/// evaluates again case by case (so the same panic comes again, where it is caught and
/// recorded in the case's status). A panic hook can skip printing such a panic, so that its
/// message is printed once.
pub fn panic_will_be_retried() -> bool {
    FIRST_PASS.with(|f| f.get())
}

/// How [`fill_part`] evaluates a case: [`evaluate_case`] or its unguarded form.
type CaseEvaluator = fn(&Plan, u64, &PreparedScenario, &mut [f64], &mut PrimaryTerms) -> CaseResult;

/// [`fill_part`] with its evaluators: `[unguarded, guarded]`.
fn fill_part_using<P: Borrow<PreparedScenario>>(
    plan: &Plan,
    layout: &Layout,
    form: RowForm,
    prepared: &HashMap<usize, P>,
    ids: Range<u64>,
    part: &mut BatchPart,
    [unguarded, guarded]: [CaseEvaluator; 2],
) {
    FIRST_PASS.with(|f| f.set(true));
    let whole = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        fill_cases(plan, layout, form, prepared, ids.clone(), part, unguarded)
    }));
    FIRST_PASS.with(|f| f.set(false));
    if whole.is_err() {
        fill_cases(plan, layout, form, prepared, ids, part, guarded);
    }
}

/// The loop of [`fill_part`], each case evaluated by `eval`.
fn fill_cases<P: Borrow<PreparedScenario>>(
    plan: &Plan,
    layout: &Layout,
    form: RowForm,
    prepared: &HashMap<usize, P>,
    ids: Range<u64>,
    part: &mut BatchPart,
    eval: CaseEvaluator,
) {
    part.rows.clear();
    part.cols.clear(layout);
    part.outcomes.clear();
    let mut values = vec![0.0; plan.vars.len()];
    let mut terms = PrimaryTerms::default();
    // The scenario of the previous case (consecutive ids share theirs but at scenario ends).
    let mut last: Option<(usize, &PreparedScenario)> = None;
    for id in ids {
        let s = plan.split_id(id).0;
        let p: &PreparedScenario = match last {
            Some((ls, p)) if ls == s => p,
            _ => prepared[&s].borrow(),
        };
        last = Some((s, p));
        let r = eval(plan, id, p, &mut values, &mut terms);
        let finite = matches!(&r, Ok(e) if e.is_finite());
        match form {
            RowForm::Text => push_csv_row(&mut part.rows, layout, id, p, &values, &r),
            RowForm::Columns => {
                let status = match &r {
                    Ok(_) if finite => None,
                    Ok(_) => Some(NON_FINITE_STATUS.to_string()),
                    Err(st) => Some(st.clone()),
                };
                part.cols.push(layout, id, s, &values, r.as_ref().ok(), status);
            }
        }
        part.outcomes.push(match &r {
            Ok(e) => Outcome::of_evaluated(plan, id, e, finite),
            Err(_) => Outcome::failed(id),
        });
    }
    part.cols.finish();
}

/// [`format_batch_into`] returning the CSV rows (all outputs) as one buffer.
pub fn format_batch(
    plan: &Plan,
    prepared: &HashMap<usize, PreparedScenario>,
    ids: Range<u64>,
    progress: &(dyn Fn(u64) + Sync),
) -> Vec<u8> {
    let mut parts = Vec::new();
    format_batch_into(plan, plan.layout(), RowForm::Text, prepared, ids, &mut parts, progress);
    let mut bytes = Vec::with_capacity(parts.iter().map(|p| p.rows.len()).sum());
    for p in parts {
        bytes.extend_from_slice(p.rows.as_bytes());
    }
    bytes
}

/// The scenarios the case ids `ids` touch.
pub fn scenarios_of(plan: &Plan, ids: &Range<u64>) -> Range<usize> {
    if ids.is_empty() {
        return 0..0;
    }
    plan.split_id(ids.start).0..plan.split_id(ids.end - 1).0 + 1
}

/// Streaming check of an existing cases.csv: header, then rows whose ids are exactly the
/// consecutive ids of the shard's range from its start and, made by [`RowScan::for_plan`],
/// whose fields are those of the plan's cases (see [`FieldCheck`]). A last line without its
/// line break (a write cut by `kill -9` or a crash) or a damaged last line is "torn": the scan
/// reports where the valid part ends, and a resume cuts the file there. Damage before the last
/// line is an error.
#[derive(Debug, Clone)]
pub struct RowScan<'a> {
    fields_of: Option<FieldCheck<'a>>,
    source: String,
    header: String,
    fields: usize,
    range: Range<u64>,
    line: usize,
    header_seen: bool,
    /// Rows accepted so far.
    pub rows: u64,
    /// Bytes of the file that are valid (header and accepted rows).
    pub valid_bytes: u64,
    bytes: u64,
    pending: Option<(usize, String)>,
    torn: Option<String>,
}

/// The outcome of a [`RowScan`].
#[derive(Debug, Clone, PartialEq)]
pub struct ScanResult {
    /// Rows accepted (the first `rows` ids of the range are done).
    pub rows: u64,
    /// Length the file must be cut to (equal to its length when nothing is torn).
    pub valid_bytes: u64,
    /// Whether the header line was found complete (if not, the file must be rewritten).
    pub header_ok: bool,
    /// What was cut off, if anything.
    pub torn: Option<String>,
}

/// The fields a row of a plan's cases.csv must hold beyond its id, as the sweep writes them:
/// its scenario's train, speed and track; its design's variable values, reading back to the
/// bits the plan gives; a status `ok` or `failed: <reason>`; outputs that read as numbers
/// (finite in an `ok` row, empty where a failed case has none). A row edited by hand, or
/// copied from another plan's file, is then refused by resume and merge instead of going
/// into best.csv and the merged file.
#[derive(Debug, Clone)]
pub struct FieldCheck<'a> {
    plan: &'a Plan,
    layout: &'a Layout,
    /// Train, speed and track of each scenario, as written.
    scenarios: Vec<[String; 3]>,
}

impl<'a> FieldCheck<'a> {
    /// The checks of the rows of `plan` in `layout`.
    pub fn new(plan: &'a Plan, layout: &'a Layout) -> Self {
        let scenarios = (0..plan.scenarios.len())
            .map(|s| {
                [plan.train_of(s).key.clone(), plan.scenarios[s].speed_kmh.to_string(), plan.track_of(s).to_string()]
            })
            .collect();
        FieldCheck { plan, layout, scenarios }
    }

    /// Checks the fields of a row of case `id` (its field count checked already).
    fn check(&self, fields: &[&str], id: u64) -> std::result::Result<(), String> {
        let (s, d) = self.plan.split_id(id);
        let mut values = vec![0.0; self.plan.vars.len()];
        self.plan.design_values(d, &mut values);
        let status = fields[self.layout.status()];
        if status != "ok" && !status.starts_with("failed: ") {
            return Err(format!("status '{status}' of case {id} is neither ok nor failed: <reason>"));
        }
        // An evaluated case keeps its outputs (finite when ok); one that could not be
        // evaluated has none.
        let evaluated = status == "ok" || status == NON_FINITE_STATUS;
        for (c, col) in self.layout.columns().iter().enumerate() {
            let f = fields[c];
            let name = &col.name;
            let want = match col.kind {
                Kind::CaseId | Kind::Status => continue,
                Kind::Train => &self.scenarios[s][0],
                Kind::Speed => &self.scenarios[s][1],
                Kind::Track => &self.scenarios[s][2],
                Kind::Var { k, .. } => {
                    if f.parse::<f64>().map(f64::to_bits) == Ok(values[k].to_bits()) {
                        continue;
                    }
                    let mut v = String::new();
                    push_f64(&mut v, values[k]);
                    return Err(format!("{name} of case {id} is '{f}', the plan gives {}", &v[1..]));
                }
                _ if !evaluated => {
                    if f.is_empty() {
                        continue;
                    }
                    return Err(format!("{name} of case {id} is '{f}', empty for a case that was not evaluated"));
                }
                _ if is_decimal(f) || (status != "ok" && matches!(f, "NaN" | "inf" | "-inf")) => continue,
                _ if status == "ok" => {
                    return Err(format!("{name} of case {id} is '{f}', not a finite number (status ok)"))
                }
                _ => return Err(format!("{name} of case {id} is '{f}', not a number")),
            };
            if f != want {
                return Err(format!("{name} of case {id} is '{f}', the plan gives '{want}'"));
            }
        }
        Ok(())
    }
}

/// Per-byte flags (0x80) of the bytes of `w` that are zero, exact (no borrow between bytes).
fn zero_bytes(w: u64) -> u64 {
    const LOW7: u64 = 0x7F7F_7F7F_7F7F_7F7F;
    !(((w & LOW7).wrapping_add(LOW7)) | w | LOW7)
}

/// Splits `text` at its commas into `fields`; false if it holds a NUL byte.
fn split_fields<'t>(text: &'t str, fields: &mut Vec<&'t str>) -> bool {
    const COMMAS: u64 = 0x2C2C_2C2C_2C2C_2C2C;
    let b = text.as_bytes();
    let mut start = 0;
    let mut i = 0;
    while i + 8 <= b.len() {
        let w = u64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        if zero_bytes(w) != 0 {
            return false;
        }
        let mut m = zero_bytes(w ^ COMMAS);
        while m != 0 {
            let at = i + (m.trailing_zeros() / 8) as usize;
            fields.push(&text[start..at]);
            start = at + 1;
            m &= m - 1;
        }
        i += 8;
    }
    for (k, &c) in b[i..].iter().enumerate() {
        match c {
            0 => return false,
            b',' => {
                fields.push(&text[start..i + k]);
                start = i + k + 1;
            }
            _ => {}
        }
    }
    fields.push(&text[start..]);
    true
}

/// The length of the run of ASCII digits that starts `b` (8 bytes at a time).
fn digit_run(b: &[u8]) -> usize {
    const HIGH: u64 = 0xF0F0_F0F0_F0F0_F0F0;
    const ZEROS: u64 = 0x3030_3030_3030_3030;
    let mut i = 0;
    while i + 8 <= b.len() {
        let w = u64::from_le_bytes(b[i..i + 8].try_into().expect("8 bytes"));
        // Every byte 0x30..=0x39: high nibble 3, and still 3 after adding 6 to the low one.
        if w & HIGH != ZEROS || w.wrapping_add(0x0606_0606_0606_0606) & HIGH != ZEROS {
            break;
        }
        i += 8;
    }
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    i
}

/// Whether `f` is a finite decimal number as [`push_f64`] writes it (and `f64` parsing reads
/// it): an optional `-`, digits with at most one `.` and at least one digit, then optionally
/// `e`, an optional sign and exponent digits. A scan of the bytes (8 digits at a time), not a
/// parse: resume and merge check every output of every row.
fn is_decimal(f: &str) -> bool {
    let b = f.as_bytes();
    let mut i = usize::from(b.first() == Some(&b'-'));
    let whole = digit_run(&b[i..]);
    i += whole;
    let mut fraction = 0;
    if b.get(i) == Some(&b'.') {
        fraction = digit_run(&b[i + 1..]);
        i += 1 + fraction;
    }
    if whole + fraction == 0 {
        return false;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        i += usize::from(matches!(b.get(i), Some(b'-' | b'+')));
        let exponent = digit_run(&b[i..]);
        if exponent == 0 {
            return false;
        }
        i += exponent;
    }
    i == b.len()
}

/// The status of an evaluated case whose outputs are not all finite.
const NON_FINITE_STATUS: &str = "failed: non-finite output";

impl<'a> RowScan<'a> {
    /// A scan of the rows of `plan` in `layout` with the ids of `range`: the header, the ids
    /// and every field ([`FieldCheck`]); `source` names the file in errors.
    pub fn for_plan(source: &str, plan: &'a Plan, layout: &'a Layout, range: Range<u64>) -> RowScan<'a> {
        RowScan { fields_of: Some(FieldCheck::new(plan, layout)), ..RowScan::new(source, &layout.header(), range) }
    }

    /// A scan expecting `header` and the ids of `range` (ids and field counts checked, not the
    /// fields); `source` names the file in errors.
    pub fn new(source: &str, header: &str, range: Range<u64>) -> RowScan<'a> {
        RowScan {
            fields_of: None,
            source: source.to_string(),
            header: header.to_string(),
            fields: header.split(',').count(),
            range,
            line: 0,
            header_seen: false,
            rows: 0,
            valid_bytes: 0,
            bytes: 0,
            pending: None,
            torn: None,
        }
    }

    fn check_row(&self, text: &str) -> std::result::Result<(), String> {
        // One pass over the row for its fields and NUL bytes (8 bytes at a time; `split`
        // starts a search per field).
        let mut fields = Vec::with_capacity(self.fields);
        if !split_fields(text, &mut fields) {
            return Err("contains NUL bytes".into());
        }
        let n = fields.len();
        if n != self.fields {
            return Err(format!("{n} fields, expected {}", self.fields));
        }
        let id = fields[0];
        let want = self.range.start + self.rows;
        match id.parse::<u64>() {
            Ok(i) if i == want && i < self.range.end => match &self.fields_of {
                Some(check) => check.check(&fields, i),
                None => Ok(()),
            },
            Ok(i) if i >= self.range.end || i < self.range.start => {
                Err(format!("case {i} is outside this folder's {}", crate::util::cases_text(&self.range)))
            }
            Ok(i) if i < want => Err(format!("case {i} appears twice (or out of order)")),
            Ok(i) => Err(format!("{} missing before case {i}", crate::util::cases_text(&(want..i)))),
            Err(_) => Err(format!("case id '{id}' is not a number")),
        }
    }

    /// Feeds one line as read, including its line break if it has one.
    pub fn feed(&mut self, raw: &[u8]) -> Result<()> {
        self.line += 1;
        let len = raw.len() as u64;
        self.bytes += len;
        if let Some((line, why)) = &self.pending {
            return Err(Error::parse(
                &self.source,
                *line,
                format!("damaged row ({why}) followed by more rows; not a torn last line"),
            ));
        }
        if self.torn.is_some() {
            return Err(Error::parse(&self.source, self.line, "data after a line without a line break"));
        }
        let complete = raw.last() == Some(&b'\n');
        let bytes = if complete { &raw[..raw.len() - 1] } else { raw };
        // Valid UTF-8 (every row the sweep writes) is checked by the fast validator; only a
        // damaged line takes the lossy one.
        let text = match std::str::from_utf8(bytes) {
            Ok(t) => std::borrow::Cow::Borrowed(t),
            Err(_) => String::from_utf8_lossy(bytes),
        };
        if !self.header_seen {
            if complete && text == self.header {
                self.header_seen = true;
                self.valid_bytes = len;
                return Ok(());
            }
            if !complete && self.header.starts_with(text.as_ref()) {
                self.torn = Some("a torn header line".into());
                return Ok(());
            }
            return Err(Error::parse(
                &self.source,
                1,
                "the header does not match this plan's columns (a different plan or tool version wrote this file)",
            ));
        }
        if !complete {
            self.torn = Some(format!("a torn last line ({len} bytes, line {})", self.line));
            return Ok(());
        }
        match self.check_row(&text) {
            Ok(()) => {
                self.rows += 1;
                self.valid_bytes += len;
            }
            Err(why) => self.pending = Some((self.line, why)),
        }
        Ok(())
    }

    /// Ends the scan.
    pub fn finish(self) -> ScanResult {
        let torn = match (self.torn, self.pending) {
            (t @ Some(_), _) => t,
            (None, Some((line, why))) => Some(format!("a damaged last line (line {line}: {why})")),
            (None, None) => None,
        };
        ScanResult { rows: self.rows, valid_bytes: self.valid_bytes, header_ok: self.header_seen, torn }
    }

    /// Ends the scan for a merge: nothing may be torn and every id of the range present.
    pub fn finish_complete(self) -> Result<u64> {
        let source = self.source.clone();
        let range = self.range.clone();
        let r = self.finish();
        if let Some(t) = r.torn {
            return Err(Error::parse(
                &source,
                0,
                format!("{t}; resume this shard first (rerun its sweep command) to repair it"),
            ));
        }
        let want = range.end - range.start;
        if r.rows != want {
            return Err(Error::parse(
                &source,
                0,
                format!(
                    "holds {} of its {want} cases ({} missing); resume this shard first",
                    r.rows,
                    crate::util::cases_text(&(range.start + r.rows..range.end))
                ),
            ));
        }
        Ok(r.rows)
    }
}

/// The state of a results folder, as its manifest records it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// A run is (or was, if it was killed) writing rows.
    Running,
    /// Stopped by Ctrl-C after a whole batch.
    Interrupted,
    /// Every case of the folder's range is written.
    Complete,
}

/// What differs between a results folder and a run ([`Manifest::mismatch`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mismatch {
    /// The plan hash.
    Plan,
    /// The tool version or the manifest format.
    Tool,
    /// The cases' format (`--format`) or columns (`--columns`).
    Layout,
    /// The shard.
    Shard,
}

/// How the cases of a results folder are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum CasesFormat {
    /// One `cases.csv` (the default).
    #[default]
    Csv,
    /// A Parquet dataset folder `cases/` (`dataset.rs`).
    Parquet,
}

impl CasesFormat {
    /// The value of `--format` that writes it.
    pub fn flag(self) -> &'static str {
        match self {
            CasesFormat::Csv => "csv",
            CasesFormat::Parquet => "parquet",
        }
    }

    /// What the folder holds, in words.
    pub fn describe(self) -> &'static str {
        match self {
            CasesFormat::Csv => "cases.csv",
            CasesFormat::Parquet => "a Parquet dataset cases/",
        }
    }

    fn is_csv(&self) -> bool {
        *self == CasesFormat::Csv
    }
}

/// The manifest next to the results (`manifest.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// `rideopt <version>`.
    pub tool: String,
    /// cases.csv layout version.
    pub format: u32,
    /// The frequency-grid rule the cases were computed with ([`crate::evaluate::GRID_RULE`]; 1
    /// for a folder whose manifest does not record it).
    #[serde(default = "legacy_grid_rule")]
    pub grid_rule: u32,
    /// Plan name.
    pub plan_name: String,
    /// `sha256:<hex>` of the canonical plan.
    pub plan_hash: String,
    /// The canonical plan the hash is taken of (trains resolved).
    pub plan: serde_json::Value,
    /// grid | lhs | sobol | saltelli.
    pub method: Method,
    /// The design generator and its constants.
    pub generator: String,
    /// Cases in the whole plan.
    pub total_cases: u64,
    /// Designs per scenario.
    pub designs_per_scenario: u64,
    /// Scenarios in enumeration order.
    pub scenarios: Vec<serde_json::Value>,
    /// This folder's shard.
    pub shard: Shard,
    /// How shards split the plan.
    pub shard_rule: String,
    /// Case ids in this folder: `[first, end)`.
    pub cases: [u64; 2],
    /// Column names.
    pub columns: Vec<String>,
    /// `parquet` for a dataset folder (absent for cases.csv).
    #[serde(default, skip_serializing_if = "CasesFormat::is_csv")]
    pub cases_format: CasesFormat,
    /// Column meanings and units.
    pub units: serde_json::Value,
    /// How floats are written.
    pub float_format: String,
    /// running | interrupted | complete.
    pub status: RunStatus,
    /// Rows written when the status was last recorded.
    pub completed_cases: u64,
}

/// The values that differ between two canonical plans, as `key there → now` (`vars.c1z.max
/// 80000.0 → 90000.0`, `speeds_kmh [200.0,300.0] → [200.0,301.0]`; a key only one has:
/// `absent`), at most six and then how many more; a variable by its name and a train by its
/// key (`trains.thalys.vehicle.m_c …`).
pub fn plan_changes(there: &serde_json::Value, now: &serde_json::Value) -> Vec<String> {
    use serde_json::Value;
    fn walk(path: &str, a: Option<&Value>, b: Option<&Value>, out: &mut Vec<String>) {
        let join = |k: &str| if path.is_empty() { k.to_string() } else { format!("{path}.{k}") };
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    walk(&join(k), x.get(k), y.get(k), out);
                }
            }
            // Lists of tables (the resolved trains, tracks): element by element.
            (Some(Value::Array(x)), Some(Value::Array(y)))
                if x.len() == y.len() && x.iter().chain(y).all(Value::is_object) =>
            {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    // A train by its key, a variable or a track by its name, anything else by
                    // position.
                    let label = ["key", "name"].iter().find_map(|k| match (u.get(*k), v.get(*k)) {
                        (Some(Value::String(p)), Some(Value::String(q))) if p == q => Some(p.clone()),
                        _ => None,
                    });
                    let at = label.map_or(format!("{path}[{i}]"), |l| join(&l));
                    walk(&at, Some(u), Some(v), out);
                }
            }
            // Lists of numbers (a tabulated spectrum, a vehicle's arrays): each changed value
            // by its position; lists of another length by their lengths when long.
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => {
                for (i, (u, v)) in x.iter().zip(y).enumerate() {
                    walk(&format!("{path}[{i}]"), Some(u), Some(v), out);
                }
            }
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len().max(y.len()) > 8 => {
                out.push(format!("{path}: {} values → {} values", x.len(), y.len()));
            }
            (a, b) if a != b => {
                let text = |v: Option<&Value>| v.map_or("absent".to_string(), |v| v.to_string());
                out.push(format!("{path} {} → {}", text(a), text(b)));
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", Some(there), Some(now), &mut out);
    const SHOWN: usize = 6;
    if out.len() > SHOWN {
        let more = out.len() - SHOWN;
        out.truncate(SHOWN);
        out.push(format!("and {more} more"));
    }
    out
}

/// Why cases of frequency-grid rule `there` (a folder's) and `here` (this run's or another
/// folder's) do not belong together.
pub fn grid_rule_difference(there: u32, here: u32) -> String {
    format!(
        "this folder's cases were computed on frequency grids of rule {there}, this run's would be of rule {here} {}",
        grid_rules_differ()
    )
}

/// The end of every message about two grid rules: what changed and what it does to the outputs.
pub fn grid_rules_differ() -> String {
    format!("({}): the outputs of two rules differ, typically in the 5th digit", crate::evaluate::GRID_RULE_CHANGE)
}

/// The grid rule of a manifest written before the rule was recorded.
fn legacy_grid_rule() -> u32 {
    1
}

/// The rule shards follow, in words.
pub const SHARD_RULE: &str =
    "shard I/N holds the contiguous case ids [floor((I-1)*T/N), floor(I*T/N)) of a plan of T cases";

impl Manifest {
    /// The manifest of `plan` for `shard`, its cases in `layout` stored as `format`, status
    /// `running`.
    pub fn new(plan: &Plan, shard: Shard, layout: &Layout, format: CasesFormat) -> Manifest {
        let r = shard.range(plan.total());
        let scenarios = plan
            .scenarios
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let first = i as u64 * plan.designs;
                serde_json::json!({
                    "index": i, "train": plan.trains[s.train].key, "speed_kmh": s.speed_kmh,
                    "track": plan.tracks[s.track].0, "cases": [first, first + plan.designs],
                })
            })
            .collect();
        Manifest {
            tool: tool_version(),
            format: FORMAT_VERSION,
            grid_rule: crate::evaluate::GRID_RULE,
            plan_name: plan.file.name.clone(),
            plan_hash: plan.hash().to_string(),
            plan: serde_json::from_str(plan.canonical()).expect("canonical plan is JSON"),
            method: plan.file.method,
            generator: plan.generator(),
            total_cases: plan.total(),
            designs_per_scenario: plan.designs,
            scenarios,
            shard,
            shard_rule: SHARD_RULE.into(),
            cases: [r.start, r.end],
            columns: layout.names(),
            cases_format: format,
            units: Layout::units_json(&plan.params()),
            float_format: match format {
                CasesFormat::Csv => "shortest round-trip decimal (Ryu via serde_json: 300.0, 0.0012, 1.5e-7; NaN/inf for failed outputs), SI units",
                CasesFormat::Parquet => "IEEE 754 binary64 (Parquet DOUBLE, BYTE_STREAM_SPLIT, zstd); NaN/inf for failed outputs, null where cases.csv has an empty field; SI units",
            }
            .into(),
            status: RunStatus::Running,
            completed_cases: 0,
        }
    }

    /// What in an existing folder's manifest does not fit this run, and why in words (None: it
    /// fits).
    pub fn mismatch(&self, other: &Manifest) -> Option<(Mismatch, String)> {
        if self.plan_hash != other.plan_hash {
            let changed = plan_changes(&self.plan, &other.plan);
            let what = if changed.is_empty() { String::new() } else { format!(": {}", changed.join(", ")) };
            let why = format!(
                "the plan has changed since this folder was started (with the train and track files it names){what} (plan hash {} there, {} now)",
                self.plan_hash, other.plan_hash
            );
            return Some((Mismatch::Plan, why));
        }
        if self.tool != other.tool || self.format != other.format {
            let why = format!(
                "this folder was written by {} (format {}), this is {} (format {})",
                self.tool, self.format, other.tool, other.format
            );
            return Some((Mismatch::Tool, why));
        }
        if self.grid_rule != other.grid_rule {
            return Some((Mismatch::Tool, grid_rule_difference(self.grid_rule, other.grid_rule)));
        }
        if self.cases_format != other.cases_format || self.columns != other.columns {
            let differ = self.layout_difference(("this folder", "holds"), other, ("this run", "would write"));
            return Some((
                Mismatch::Layout,
                format!("{differ} (--format and --columns must stay as the folder was started)"),
            ));
        }
        if self.shard != other.shard {
            let why = format!(
                "this folder holds shard {}/{}, not {}/{}",
                self.shard.index, self.shard.count, other.shard.index, other.shard.count
            );
            return Some((Mismatch::Shard, why));
        }
        None
    }

    /// How this folder's cases and `other`'s differ in format or columns, each named by a
    /// subject and a verb (`("this folder", "holds")`): the format and column count of each, then
    /// the columns only one of them has.
    pub fn layout_difference(&self, this: (&str, &str), other: &Manifest, that: (&str, &str)) -> String {
        let holds = |m: &Manifest, (who, verb): (&str, &str)| {
            format!("{who} {verb} {} with {} columns", m.cases_format.describe(), m.columns.len())
        };
        let mut why = format!("{}, {}", holds(self, this), holds(other, that));
        let only = |a: &Manifest, b: &Manifest| -> String {
            let names: Vec<&str> = a.columns.iter().filter(|n| !b.columns.contains(n)).map(String::as_str).collect();
            let more = names.len().saturating_sub(6);
            let shown = names[..names.len().min(6)].join(", ");
            if more > 0 {
                format!("{shown} and {more} more")
            } else {
                shown
            }
        };
        for (a, b, who) in [(self, other, this.0), (other, self, that.0)] {
            let names = only(a, b);
            if !names.is_empty() {
                why += &format!("; only {who} has {names}");
            }
        }
        why
    }

    /// The `--format` and `--columns` flags that write this folder's columns (`--columns`
    /// left out when it keeps every output).
    pub fn continue_flags(&self, plan: &Plan) -> String {
        let full = plan.layout();
        let all: Vec<&str> = full.output_columns().map(|c| full.columns()[c].name.as_str()).collect();
        let kept: Vec<&str> = self.columns.iter().map(String::as_str).filter(|n| all.contains(n)).collect();
        let columns = if kept.len() == all.len() { String::new() } else { format!(" --columns {}", kept.join(",")) };
        format!("--format {}{columns}", self.cases_format.flag())
    }
}

pub use crate::util::tool_version;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::evaluate;
    use crate::sweep::layout::Index;

    #[test]
    fn plan_changes_name_each_changed_value_and_stop_after_six() {
        let a = serde_json::json!({"seed": 1, "vars": [{"name": "c1z", "max": 1.0}], "trains": [{"key": "ice3", "m_c": 2.0}]});
        let b = serde_json::json!({"seed": 1, "vars": [{"name": "c1z", "max": 3.0}], "trains": [{"key": "ice3", "m_c": 2.0}], "best": 5});
        assert_eq!(plan_changes(&a, &b), ["best absent → 5", "vars.c1z.max 1.0 → 3.0"]);
        // A train by its key (not its long name); a list of numbers value by value, or by its
        // length when it has another length and is long.
        let t = |m_c: f64, s: Vec<f64>| serde_json::json!({"trains": [{"key": "ice3", "name": "ICE 3", "m_c": m_c}], "tracks": [{"name": "t.csv", "s": s}]});
        let s: Vec<f64> = (0..60).map(|i| i as f64).collect();
        let mut s2 = s.clone();
        s2[9] = 1.5;
        assert_eq!(
            plan_changes(&t(2.0, s.clone()), &t(3.0, s2)),
            ["tracks.t.csv.s[9] 9.0 → 1.5", "trains.ice3.m_c 2.0 → 3.0"]
        );
        assert_eq!(
            plan_changes(&t(2.0, s.clone()), &t(2.0, s[..59].to_vec())),
            ["tracks.t.csv.s: 60 values → 59 values"]
        );
        assert!(plan_changes(&a, &a).is_empty());
        let many: serde_json::Map<String, serde_json::Value> = (0..9).map(|i| (format!("k{i}"), i.into())).collect();
        let c = plan_changes(&serde_json::json!({}), &serde_json::Value::Object(many));
        assert_eq!(c.len(), 7);
        assert_eq!(c[6], "and 3 more");
    }

    fn plan() -> Plan {
        Plan::from_toml_str(
            "name='t'\ntrains=['thalys']\nmethod='grid'\npoints=3\n[vars.c2z]\nmin=20e3\nmax=80e3\n",
            "t",
        )
        .unwrap()
    }

    #[test]
    fn rows_have_the_header_field_count_and_round_trip_floats() {
        let p = plan();
        let prep = PreparedScenario::prepare(&p, 0);
        let mut s = String::new();
        let mut v = [0.0];
        format_row(&mut s, &p, p.layout(), 2, &prep, &mut v);
        let fields: Vec<&str> = s.trim_end().split(',').collect();
        assert_eq!(fields.len(), p.layout().len());
        assert_eq!(fields[0], "2");
        assert_eq!(fields[p.layout().status()], "ok");
        let l = p.layout();
        assert_eq!(fields[l.var(0)], "80000.0");
        // The wz column reads back to exactly the evaluated value.
        let sc = prep.scenario.as_ref().unwrap();
        let e = evaluate(&p.design(0, &[80e3]), sc);
        let at = |c: Option<usize>| fields[c.unwrap()].parse::<f64>().unwrap().to_bits();
        assert_eq!(at(l.index(0, Index::Wz)), e.points[0].wz.to_bits());
        assert_eq!(at(l.index(2, Index::AwWb)), e.points[2].aw_wb.to_bits());
        assert_eq!(at(l.secondary(1)), e.secondary_stroke_rms[1].to_bits());
    }

    #[test]
    fn a_chunk_with_a_panicking_case_is_evaluated_again_case_by_case() {
        fn panics_at_2(plan: &Plan, id: u64, p: &PreparedScenario, v: &mut [f64], t: &mut PrimaryTerms) -> CaseResult {
            // The first pass is marked (a panic hook then leaves its message to the second).
            assert!(panic_will_be_retried());
            assert_ne!(id, 2, "case 2");
            evaluate_case_unguarded(plan, id, p, v, t)
        }
        fn guarded(plan: &Plan, id: u64, p: &PreparedScenario, v: &mut [f64], t: &mut PrimaryTerms) -> CaseResult {
            assert!(!panic_will_be_retried(), "the second pass's panics are printed");
            match id {
                // As evaluate_case reports a panic: the case's values set, no outputs.
                2 => Err(scenario_of_case(plan, id, p, v).map(|_| "failed: evaluation panicked: case 2".to_string())?),
                _ => evaluate_case(plan, id, p, v, t),
            }
        }
        // Three designs on each of two speeds: cases 0-3 touch both scenarios.
        let p = Plan::from_toml_str(
            "name='t'\ntrains=['thalys']\nmethod='grid'\npoints=3\n[vars.c2z]\nmin=20e3\nmax=80e3\n[scenario]\nspeeds_kmh=[200,300]\n",
            "t",
        )
        .unwrap();
        let prepared: HashMap<usize, PreparedScenario> =
            scenarios_of(&p, &(0..4)).map(|s| (s, PreparedScenario::prepare(&p, s))).collect();
        assert_eq!(prepared.len(), 2);
        for form in [RowForm::Text, RowForm::Columns] {
            let (mut whole, mut again) = (BatchPart::default(), BatchPart::default());
            let evals: [CaseEvaluator; 2] = [evaluate_case_unguarded, guarded];
            fill_part_using(&p, p.layout(), form, &prepared, 0..4, &mut whole, evals);
            fill_part_using(&p, p.layout(), form, &prepared, 0..4, &mut again, [panics_at_2, guarded]);
            assert!(!panic_will_be_retried());
            // Four cases each, not the two of the interrupted pass before them.
            assert_eq!(again.outcomes.len(), 4);
            let ok: Vec<bool> = again.outcomes.iter().map(|o| o.ok).collect();
            assert_eq!(ok, [true, true, false, true]);
            match form {
                RowForm::Text => {
                    let (a, w): (Vec<&str>, Vec<&str>) = (again.rows.lines().collect(), whole.rows.lines().collect());
                    assert_eq!(a.len(), 4);
                    assert!(a[2].starts_with("2,thalys,200,german-low,80000.0,,failed: evaluation panicked: case 2,"));
                    assert_eq!([a[0], a[1], a[3]], [w[0], w[1], w[3]]);
                }
                RowForm::Columns => {
                    assert_eq!(again.cols.ids, [0, 1, 2, 3]);
                    assert_eq!(again.cols.vars, whole.cols.vars);
                    assert_eq!(again.cols.defined, [1, 1, 0, 1]);
                    assert_eq!(again.cols.status[2].as_deref(), Some("failed: evaluation panicked: case 2"));
                    // The outputs of the three other cases, as without the panic.
                    let skip2 = |c: &Vec<f64>| [c[0], c[1], c[3]];
                    assert_eq!(
                        again.cols.outputs,
                        whole.cols.outputs.iter().map(skip2).map(Vec::from).collect::<Vec<_>>()
                    );
                }
            }
        }
    }

    #[test]
    fn failed_scenario_rows_keep_their_place() {
        let p = plan();
        let prep = PreparedScenario { scenario: Err("bad, very".into()), prefix: "thalys,300,german-low".into() };
        let mut s = String::new();
        format_row(&mut s, &p, p.layout(), 1, &prep, &mut [0.0]);
        let fields: Vec<&str> = s.trim_end().split(',').collect();
        assert_eq!(fields.len(), p.layout().len());
        assert!(fields[p.layout().status()].starts_with("failed: scenario not prepared: bad  very"));
        // Format 1 by hand: id, scenario, c2z (design 1 of 3 on 20e3..80e3 log: sqrt(20e3 · 80e3)
        // = 40e3 up to rounding), an empty wz, the status, then 27 empty outputs (18 indices,
        // 2 + 4 strokes, 4 wheel loads).
        let c2z = fields[4];
        assert!((c2z.parse::<f64>().unwrap() / 40e3 - 1.0).abs() < 1e-14, "{c2z}");
        let want =
            format!("1,thalys,300,german-low,{c2z},,failed: scenario not prepared: bad  very{}\n", ",".repeat(27));
        assert_eq!(s, want);
    }

    #[test]
    fn rows_split_at_every_comma_and_nul_bytes_are_found() {
        let mut v = Vec::new();
        for text in ["", ",", "a", "0,thalys,300,-1.5e-7,,x", "1234567,1234567,", ",,,,,,,,,,,,,,,,,", "a,b-c,-d,,-"] {
            v.clear();
            assert!(split_fields(text, &mut v), "{text}");
            assert_eq!(v, text.split(',').collect::<Vec<_>>(), "{text}");
        }
        for text in ["\0", "0,1234567\0,x", "01234567890123\0", "a,b,c,d,e,f,g,h\0"] {
            assert!(!split_fields(text, &mut v), "{text:?}");
        }
        assert_eq!((digit_run(b"0123456789012345678x"), digit_run(b"12345678"), digit_run(b"x1")), (19, 8, 0));
        assert_eq!((digit_run(b"1234567:"), digit_run(b"/1234567")), (7, 0));
    }

    #[test]
    fn every_worker_gets_four_chunks_of_a_batch_within_16_to_256_cases() {
        // Two threads and the default batch: 256 (40 chunks); 64 threads: 10⁴ / 256 = 39 cases
        // (257 chunks, at least 4 per thread); tiny batches and huge pools stop at 16.
        assert_eq!(chunk_len(10_000, 2), 256);
        assert_eq!(chunk_len(10_000, 64), 39);
        assert!(10_000u64.div_ceil(chunk_len(10_000, 64)) >= 4 * 64);
        assert_eq!((chunk_len(100, 2), chunk_len(10_000, 1024), chunk_len(0, 0)), (16, 16, 16));
        assert_eq!(chunk_len(1 << 20, 1), 256);
    }

    #[test]
    fn decimals_are_what_f64_parsing_reads_as_finite() {
        for f in
            ["0", "300.0", "-1.5e-7", "2.557302549409596", "1e300", "5.", ".5", "1E5", "1e+5", "0.0048416494726001924"]
        {
            assert!(is_decimal(f) && f.parse::<f64>().is_ok_and(f64::is_finite), "{f}");
        }
        // Every finite value as the sweep writes it (random bit patterns).
        let mut x = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..20_000 {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let v = f64::from_bits(x);
            let mut t = String::new();
            push_f64(&mut t, v);
            assert_eq!(is_decimal(&t[1..]), v.is_finite(), "{t}");
        }
        for f in ["", "-", ".", "abc", "1e", "1.2.3", "1e5x", "NaN", "inf", "-inf", "1,5", " 1", "e5", "--1"] {
            assert!(!is_decimal(f), "{f}");
        }
    }

    #[test]
    fn the_field_check_takes_every_kind_of_row_the_sweep_writes() {
        let p = plan();
        let (good, bad) = (
            PreparedScenario::prepare(&p, 0),
            PreparedScenario { scenario: Err("bad".into()), ..PreparedScenario::prepare(&p, 0) },
        );
        let mut text = format!("{}\n", p.layout().header());
        let mut values = [0.0];
        // Case 0 ok, case 1 of a scenario that could not be prepared (no outputs), case 2
        // evaluated with a non-finite output.
        let r0 = evaluate_case(&p, 0, &good, &mut values, &mut PrimaryTerms::default());
        push_csv_row(&mut text, p.layout(), 0, &good, &values, &r0);
        let r1 = evaluate_case(&p, 1, &bad, &mut values, &mut PrimaryTerms::default());
        push_csv_row(&mut text, p.layout(), 1, &bad, &values, &r1);
        let mut e = evaluate_case(&p, 2, &good, &mut values, &mut PrimaryTerms::default()).unwrap();
        e.secondary_stroke_rms[1] = f64::INFINITY;
        push_csv_row(&mut text, p.layout(), 2, &good, &values, &Ok(e));
        assert!(text.contains(",failed: scenario not prepared: bad,") && text.contains(",failed: non-finite output,"));
        let feed = |text: &str| -> Result<ScanResult> {
            let mut s = RowScan::for_plan("cases.csv", &p, p.layout(), 0..3);
            for line in text.split_inclusive('\n') {
                s.feed(line.as_bytes())?;
            }
            Ok(s.finish())
        };
        let r = feed(&text).unwrap();
        assert_eq!((r.rows, r.torn), (3, None));
        // The unprepared case with an output, and the ok case with an infinite one, are not.
        let lines: Vec<&str> = text.lines().collect();
        let one = lines[2].replacen(",,", ",1.0,", 1);
        let zero = lines[1].replacen(lines[1].split(',').nth(5).unwrap(), "inf", 1);
        for (row, at, says) in [(2, one, "empty for a case that was not evaluated"), (1, zero, "not a finite number")] {
            let mut l = lines.clone();
            l[row] = &at;
            let e = feed(&(l.join("\n") + "\n")).unwrap_err().to_string();
            assert!(e.contains(&format!("line {}: damaged row", row + 1)) && e.contains(says), "{at}: {e}");
        }
    }

    fn scan(text: &str, range: Range<u64>) -> Result<ScanResult> {
        let mut s = RowScan::new("cases.csv", "case_id,a", range);
        for line in text.split_inclusive('\n') {
            s.feed(line.as_bytes())?;
        }
        Ok(s.finish())
    }

    #[test]
    fn scan_finds_torn_and_damaged_last_lines() {
        let r = scan("case_id,a\n0,x\n1,y\n2,", 0..5).unwrap();
        assert_eq!((r.rows, r.valid_bytes, r.header_ok), (2, 18, true));
        assert!(r.torn.unwrap().contains("torn last line"));
        let r = scan("case_id,a\n0,x\n1\n", 0..5).unwrap();
        assert_eq!((r.rows, r.valid_bytes), (1, 14));
        assert!(r.torn.unwrap().contains("damaged last line"));
        let r = scan("case_i", 0..5).unwrap();
        assert!(!r.header_ok && r.valid_bytes == 0);
        let r = scan("case_id,a\n3,x\n4,y\n", 3..5).unwrap();
        assert_eq!((r.rows, r.torn), (2, None));
        assert!(scan("case_id,a\n0,x\n0,x\n1,y\n", 0..5).unwrap_err().to_string().contains("twice"));
        assert!(scan("case_id,a\n0,x\n2,x\n3,y\n", 0..5).unwrap_err().to_string().contains("missing"));
        assert!(scan("case_id,b\n", 0..5).unwrap_err().to_string().contains("header"));
    }
}
