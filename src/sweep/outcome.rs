//! What the post-processing needs of one case ([`Outcome`]): computed from its evaluation by
//! the worker that formats its row, or read back from the row. Shared by the row formatting
//! (`rows.rs`) and the post-processing (`post.rs`), which do not import each other.

use super::layout::evaluation_rank_value;
use super::plan::Plan;
use crate::evaluate::Evaluation;

/// Most ranking points a plan may list (centre, front, rear, max).
pub const MAX_RANK: usize = 4;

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
}

impl Outcome {
    /// The outcome of an evaluated case (`ok` when every output is finite, as its status).
    pub fn of(plan: &Plan, case_id: u64, e: &Evaluation) -> Outcome {
        let mut objective = [f64::NAN; MAX_RANK];
        for (r, &rp) in plan.rank_points.iter().enumerate() {
            objective[r] = evaluation_rank_value(rp, plan.objective, e);
        }
        Outcome { case_id, ok: e.is_finite(), objective, stroke: e.max_secondary_stroke_rms() }
    }

    /// The outcome of a failed case.
    pub fn failed(case_id: u64) -> Outcome {
        Outcome { case_id, ok: false, objective: [f64::NAN; MAX_RANK], stroke: f64::NAN }
    }
}
