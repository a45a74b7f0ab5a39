//! Tables of optima (`rideopt table`): one optimisation per train × speed × track, as a library
//! pipeline without I/O. A [`TableSpec`] names the trains (each with its design space), the
//! speeds, the tracks, the objective and the optimiser settings; [`TableSpec::prepare`] builds
//! every case's [`Problem`] (scenario prepared for the box, constraints prepared once), in
//! parallel and in case order, so bad input is refused before anything is optimised;
//! [`PreparedTable::run`] optimises every case in parallel and collects the results in case
//! order (train outer, then speed, then track), so the table does not depend on the thread
//! count. [`table()`] does both.

use crate::config::Train;
use crate::error::Error;
use crate::evaluate::{Scenario, ScenarioSpec};
use crate::excitation::spectrum::{TrackSpectrum, WavelengthBand};
use crate::optimize::constrained::constraint::Constraint;
use crate::optimize::objective::{Aggregate, Objective, Point};
use crate::optimize::problem::Problem;
use crate::optimize::result::OptimizeResult;
use crate::optimize::run::optimize;
use crate::optimize::space::DesignSpace;
use crate::optimize::starts::OptimizeOptions;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What a table computes.
#[derive(Debug, Clone)]
pub struct TableSpec {
    /// The trains, each with the design space searched for it.
    pub trains: Vec<(Train, DesignSpace)>,
    /// The speeds [km/h].
    pub speeds_kmh: Vec<f64>,
    /// The tracks: the name as given (for reports) and the spectrum.
    pub tracks: Vec<(String, TrackSpectrum)>,
    /// The wavelength band of every scenario.
    pub band: WavelengthBand,
    /// The comfort index minimised.
    pub objective: Objective,
    /// Where on the body.
    pub point: Point,
    /// The constraints of every optimisation (empty: unconstrained).
    pub constraints: Vec<Constraint>,
    /// The optimiser settings of every optimisation.
    pub options: OptimizeOptions,
}

/// One case of a table: indices into [`TableSpec::trains`] and [`TableSpec::tracks`], and the
/// speed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableCase {
    /// Index of the train.
    pub train: usize,
    /// Speed [km/h].
    pub speed_kmh: f64,
    /// Index of the track.
    pub track: usize,
}

/// Which step of building a case failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableStage {
    /// Preparing the case's scenario.
    Scenario,
    /// Building the problem (objective against the scenario).
    Problem,
    /// Preparing the constraints.
    Constraints,
}

/// Bad input found while building a case: the case, the step and the library's error.
#[derive(Debug, Clone, PartialEq)]
pub struct TableError {
    /// The case that could not be built (the first in case order).
    pub case: TableCase,
    /// The step that failed.
    pub stage: TableStage,
    /// What was wrong.
    pub error: Error,
}

impl std::fmt::Display for TableError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.error)
    }
}

impl std::error::Error for TableError {}

/// Every case's problem, ready to optimise.
#[derive(Debug, Clone)]
pub struct PreparedTable {
    /// The cases, in case order.
    pub cases: Vec<TableCase>,
    /// Each case's problem (same order).
    pub problems: Vec<Problem>,
    /// The optimiser settings.
    pub options: OptimizeOptions,
}

/// One optimised case.
#[derive(Debug, Clone)]
pub struct TableEntry {
    /// The case.
    pub case: TableCase,
    /// Its problem.
    pub problem: Problem,
    /// Its optimum.
    pub result: OptimizeResult,
}

/// The table: every case, in case order.
#[derive(Debug, Clone)]
pub struct TableResult {
    /// One entry per case (train outer, then speed, then track).
    pub entries: Vec<TableEntry>,
}

impl TableSpec {
    /// The cases in their deterministic order: train outer, then speed, then track.
    pub fn cases(&self) -> Vec<TableCase> {
        let mut out = Vec::new();
        for train in 0..self.trains.len() {
            for &speed_kmh in &self.speeds_kmh {
                for track in 0..self.tracks.len() {
                    out.push(TableCase { train, speed_kmh, track });
                }
            }
        }
        out
    }

    /// The problem of one case: its scenario prepared for the train's box, the objective
    /// (aggregate max of the one condition) and the constraints, prepared once.
    pub fn problem(&self, case: &TableCase) -> Result<Problem, TableError> {
        let fail = |stage: TableStage| move |error: Error| TableError { case: *case, stage, error };
        let (train, space) = &self.trains[case.train];
        let (box_lo, box_hi) = space.box_factors();
        let spec = ScenarioSpec {
            speed: case.speed_kmh / 3.6,
            spectrum: self.tracks[case.track].1.clone(),
            band: self.band,
            box_lo,
            box_hi,
            param_box: None,
            bending_hz_range: None,
        };
        let sc = Scenario::prepare(&train.vehicle, &spec).map_err(fail(TableStage::Scenario))?;
        let p = Problem::new(space.clone(), self.objective, self.point, vec![sc], Aggregate::Max)
            .map_err(fail(TableStage::Problem))?;
        p.check_finite(&space.baseline, "baseline").map_err(fail(TableStage::Scenario))?;
        p.with_constraints(self.constraints.clone()).map_err(fail(TableStage::Constraints))
    }

    /// Builds every case's problem (in parallel on the current rayon pool); `Err` names the
    /// first case in case order that could not be built.
    pub fn prepare(&self) -> Result<PreparedTable, TableError> {
        let cases = self.cases();
        let built: Vec<Result<Problem, TableError>> = cases.par_iter().map(|c| self.problem(c)).collect();
        let problems = built.into_iter().collect::<Result<Vec<_>, _>>()?;
        Ok(PreparedTable { cases, problems, options: self.options })
    }
}

impl PreparedTable {
    /// Optimises every case (in parallel on the current rayon pool, collected in case order).
    /// `progress(done, total)` is called as cases finish (from worker threads, in any order).
    pub fn run(self, progress: &(dyn Fn(usize, usize) + Sync)) -> TableResult {
        let total = self.problems.len();
        let done = AtomicUsize::new(0);
        let options = self.options;
        let results: Vec<OptimizeResult> = self
            .problems
            .par_iter()
            .map(|p| {
                let r = optimize(p, &options, &|_, _| {});
                progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
                r
            })
            .collect();
        let entries = self
            .cases
            .into_iter()
            .zip(self.problems)
            .zip(results)
            .map(|((case, problem), result)| TableEntry { case, problem, result })
            .collect();
        TableResult { entries }
    }
}

/// The whole table: [`TableSpec::prepare`] then [`PreparedTable::run`].
pub fn table(spec: &TableSpec, progress: &(dyn Fn(usize, usize) + Sync)) -> Result<TableResult, TableError> {
    Ok(spec.prepare()?.run(progress))
}
