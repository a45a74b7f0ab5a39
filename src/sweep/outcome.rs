//! What the post-processing needs of one case ([`Outcome`]): computed from its evaluation by
//! the worker that formats its row, or read back from the row (a CSV line or a Parquet part).
//! Shared by the row formatting (`rows.rs`, `dataset.rs`) and the post-processing (`post.rs`),
//! which do not import each other; [`Outcome::columns`] names the output columns the reading
//! needs (kept whatever `--columns` says).

use super::layout::{point_indices, rank_value, Index, Kind};
use super::plan::{Method, Plan};
use crate::evaluate::Evaluation;
use crate::optimize::Aggregate;

/// Most ranking points a plan may list (centre, front, rear, max).
pub const MAX_RANK: usize = 4;

/// The outputs of a Saltelli plan's sensitivity indices, as `output` in sensitivity.csv:
/// W_z at the three body points, the larger rms secondary stroke and the largest 3σ wheel-load
/// ratio.
pub const SENSITIVITY_OUTPUTS: [&str; 5] = ["wz_centre", "wz_front", "wz_rear", "sec_stroke_max", "wheel_load_max"];

/// What the post-processing needs of one case: computed from its [`Evaluation`] by the worker
/// that formats its row, or read back from the row (the same bits: the floats round-trip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Case id.
    pub case_id: u64,
    /// Status `ok`.
    pub ok: bool,
    /// Objective at each ranking point of the plan (unused entries NaN).
    pub objective: [f64; MAX_RANK],
    /// Largest rms secondary stroke [m].
    pub stroke: f64,
    /// The [`SENSITIVITY_OUTPUTS`] (NaN unless the plan is a Saltelli plan or the case failed).
    pub sensitivity: [f64; 5],
}

/// The largest value, NaN when any is NaN ([`Aggregate::Max`], as every "max" of the rows).
fn largest(v: &[f64]) -> f64 {
    Aggregate::Max.combine(v)
}

/// The [`SENSITIVITY_OUTPUTS`] from the values of their columns (`at(kind)`).
fn sensitivity_of<E>(mut at: impl FnMut(Kind) -> Result<f64, E>) -> Result<[f64; 5], E> {
    let wz = |p| Kind::Index { point: p, index: Index::Wz };
    let sec = [at(Kind::SecondaryStroke(0))?, at(Kind::SecondaryStroke(1))?];
    let mut wheel = [0.0; 4];
    for (j, w) in wheel.iter_mut().enumerate() {
        *w = at(Kind::WheelLoad(j))?;
    }
    Ok([at(wz(0))?, at(wz(1))?, at(wz(2))?, largest(&sec), largest(&wheel)])
}

impl Outcome {
    /// The outcome of a case from the values of its output columns, `at(kind)` (an evaluation's
    /// or a row's): the plan's objective at each ranking point, the larger secondary stroke
    /// and, for a Saltelli plan, the sensitivity outputs. Reads only [`Outcome::columns`].
    pub fn read<E>(
        plan: &Plan,
        case_id: u64,
        ok: bool,
        mut at: impl FnMut(Kind) -> Result<f64, E>,
    ) -> Result<Outcome, E> {
        let mut objective = [f64::NAN; MAX_RANK];
        for (r, &rp) in plan.rank_points.iter().enumerate() {
            objective[r] = rank_value(rp, |p| at(Kind::Index { point: p, index: plan.objective }))?;
        }
        let stroke = largest(&[at(Kind::SecondaryStroke(0))?, at(Kind::SecondaryStroke(1))?]);
        let sensitivity = if plan.file.method == Method::Saltelli { sensitivity_of(&mut at)? } else { [f64::NAN; 5] };
        Ok(Outcome { case_id, ok, objective, stroke, sensitivity })
    }

    /// The outcome of an evaluated case (`ok` when every output is finite, as its status).
    pub fn of(plan: &Plan, case_id: u64, e: &Evaluation) -> Outcome {
        Outcome::of_evaluated(plan, case_id, e, e.is_finite())
    }

    /// [`Outcome::of`] with `finite` = `e.is_finite()` already known.
    pub fn of_evaluated(plan: &Plan, case_id: u64, e: &Evaluation, finite: bool) -> Outcome {
        let at = |k: Kind| Ok::<f64, ()>(super::layout::kind_value(k, e));
        Outcome::read(plan, case_id, finite, at).expect("an evaluation has every output")
    }

    /// The outcome of a failed case.
    pub fn failed(case_id: u64) -> Outcome {
        Outcome { case_id, ok: false, objective: [f64::NAN; MAX_RANK], stroke: f64::NAN, sensitivity: [f64::NAN; 5] }
    }

    /// The output columns [`Outcome::read`] needs of `plan`'s rows: the objective at the body
    /// points of every ranking point, both secondary strokes and, for a Saltelli plan, W_z at the
    /// three points and the four wheel loads.
    pub fn columns(plan: &Plan) -> Vec<Kind> {
        let mut kinds = Vec::new();
        let mut add = |k: Kind| {
            if !kinds.contains(&k) {
                kinds.push(k);
            }
        };
        for &rp in &plan.rank_points {
            for &p in point_indices(rp) {
                add(Kind::Index { point: p, index: plan.objective });
            }
        }
        (0..2).for_each(|i| add(Kind::SecondaryStroke(i)));
        if plan.file.method == Method::Saltelli {
            (0..3).for_each(|p| add(Kind::Index { point: p, index: Index::Wz }));
            (0..4).for_each(|j| add(Kind::WheelLoad(j)));
        }
        kinds
    }
}
