//! The rows of a sweep as typed columns ([`ColumnPart`]), the form a Parquet part is encoded
//! from (`dataset.rs`): filled by the rayon workers case by case, in id order, one part per
//! task, next to the text rows of `rows.rs`. Holds the same values as a CSV row: the id, the
//! scenario (as its index, resolved to train, speed and track names when encoded), the
//! variables, the layout's output columns and the status.

use super::layout::{output_values, Layout};
use crate::evaluate::Evaluation;

/// Cases whose outputs [`ColumnPart::push`] stages before it moves them into the columns (half a
/// kilobyte per column: small beside the columns, long enough for contiguous stores).
pub const STAGED_ROWS: usize = 64;

/// The columns of consecutive cases. The outputs of a case are all present or all absent (a
/// case whose scenario could not be prepared, or whose evaluation panicked: empty fields in
/// cases.csv, nulls in Parquet); a non-finite output is present (NaN or ±inf).
#[derive(Debug, Default, Clone)]
pub struct ColumnPart {
    /// Case ids.
    pub ids: Vec<i64>,
    /// Scenario index of each case.
    pub scenarios: Vec<u32>,
    /// `vars[k]`: design variable k of each case [SI].
    pub vars: Vec<Vec<f64>>,
    /// Per case 1 when its outputs are present, 0 when not (Parquet definition levels).
    pub defined: Vec<i16>,
    /// `outputs[m]`: output column m of the layout ([`Layout::output_columns`] order) of each
    /// case whose outputs are present.
    pub outputs: Vec<Vec<f64>>,
    /// The status of each case: `None` for `ok`, else the status text.
    pub status: Vec<Option<String>>,
    /// The outputs of the cases pushed since the last [`ColumnPart::finish`], row by row (one
    /// contiguous store per case; `finish` moves them into `outputs` column by column, a run
    /// of up to [`STAGED_ROWS`] values each).
    staged: Vec<f64>,
}

impl ColumnPart {
    /// Empties the part for `layout`'s columns (keeping the buffers' capacity).
    pub fn clear(&mut self, layout: &Layout) {
        self.ids.clear();
        self.scenarios.clear();
        self.vars.resize_with(layout.nvars(), Vec::new);
        self.vars.iter_mut().for_each(Vec::clear);
        self.defined.clear();
        self.outputs.resize_with(layout.output_slots().len(), Vec::new);
        self.outputs.iter_mut().for_each(Vec::clear);
        self.status.clear();
        self.staged.clear();
    }

    /// Appends one case: its outputs from `e` (or none), its status (`None` = `ok`).
    pub fn push(
        &mut self,
        layout: &Layout,
        case_id: u64,
        scenario: usize,
        values: &[f64],
        e: Option<&Evaluation>,
        status: Option<String>,
    ) {
        self.ids.push(case_id as i64);
        self.scenarios.push(scenario as u32);
        for (col, &v) in self.vars.iter_mut().zip(values) {
            col.push(v);
        }
        self.defined.push(i16::from(e.is_some()));
        if let Some(e) = e {
            let v = output_values(e);
            let slots = layout.output_slots();
            if layout.output_slots_are_leading() {
                self.staged.extend_from_slice(&v[..slots.len()]);
            } else {
                self.staged.extend(slots.iter().map(|&s| v[s]));
            }
            if self.staged.len() >= STAGED_ROWS * self.outputs.len() {
                self.finish();
            }
        }
        self.status.push(status);
    }

    /// Moves the outputs pushed since the last call into `outputs` (column by column, from the
    /// row-major stage: while it is in cache). [`ColumnPart::push`] calls it every
    /// [`STAGED_ROWS`] cases; call it before the part is read.
    pub fn finish(&mut self) {
        let n = self.outputs.len();
        if n > 0 {
            for (m, col) in self.outputs.iter_mut().enumerate() {
                col.extend(self.staged.chunks_exact(n).map(|row| row[m]));
            }
        }
        self.staged.clear();
    }

    /// True when every pushed output is in `outputs` ([`ColumnPart::finish`]).
    pub fn is_finished(&self) -> bool {
        self.staged.is_empty()
    }

    /// Number of cases.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when the part holds no case.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }
}
