//! The sweep pipeline: [`run`] evaluates a range of case ids batch by batch on a rayon pool,
//! formats their rows (in case order, so the bytes do not depend on the thread count or the
//! batch size) as CSV text or, for a Parquet dataset, as typed columns that the same pool then
//! encodes column by column ([`Output`]), and hands each batch to a [`Sink`] on a writer thread
//! while the workers fill the next one. Three sets of batch buffers circulate: the workers fill one while the writer
//! thread hands another to the sink and gives it back (memory flat, buffers reused); the third
//! absorbs the latency of a slow sink (e.g. a `sync_data`). Scenarios are prepared once, when
//! the first batch that touches them starts, and dropped when no batch needs them any more.
//! Progress goes to a [`Progress`] callback; a `stop` flag (set by the caller, e.g. on Ctrl-C)
//! is checked between batches, so a stopped run has written a whole number of batches.
//! Nothing here touches a file: the sink decides where the rows go.

use super::dataset::{EncodedColumn, PartEncoder};
use super::layout::Layout;
use super::plan::Plan;
use super::rows::{format_batch_into, scenarios_of, BatchPart, PreparedScenario, RowForm};
use rayon::prelude::*;
use std::collections::HashMap;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the rows are written as.
#[derive(Debug)]
pub enum Output {
    /// CSV text in a layout.
    Csv(Layout),
    /// Parquet parts: typed columns, encoded by the workers.
    Parquet(PartEncoder),
}

impl Output {
    /// The columns written.
    pub fn layout(&self) -> &Layout {
        match self {
            Output::Csv(l) => l,
            Output::Parquet(e) => e.layout(),
        }
    }

    fn form(&self) -> RowForm {
        match self {
            Output::Csv(_) => RowForm::Text,
            Output::Parquet(_) => RowForm::Columns,
        }
    }
}

/// One batch of consecutive case ids, as the sink gets it.
#[derive(Debug)]
pub struct Batch {
    /// The case ids.
    pub ids: Range<u64>,
    /// The parts (one per rayon task) in id order: CSV rows (with their line breaks)
    /// concatenated in order, or typed columns; each part with the outcomes of its rows.
    pub parts: Vec<BatchPart>,
    /// For [`Output::Parquet`]: the encoded column chunks of the part file (or why encoding
    /// failed); empty for CSV.
    pub encoded: crate::Result<Vec<EncodedColumn>>,
}

impl Default for Batch {
    fn default() -> Self {
        Batch { ids: 0..0, parts: Vec::new(), encoded: Ok(Vec::new()) }
    }
}

/// Where the batches go, in id order, on the writer thread.
pub trait Sink: Send {
    /// The sink's error; it ends the run.
    type Error: Send;
    /// Takes one batch.
    fn write(&mut self, batch: &Batch) -> Result<(), Self::Error>;
}

/// Collects the CSV rows in memory.
impl Sink for Vec<u8> {
    type Error = std::convert::Infallible;
    fn write(&mut self, batch: &Batch) -> Result<(), Self::Error> {
        for part in &batch.parts {
            self.extend_from_slice(part.rows.as_bytes());
        }
        Ok(())
    }
}

/// What a run reports while it goes.
pub trait Progress: Sync {
    /// `n` more cases have been evaluated and formatted (called from the workers).
    fn cases_done(&self, n: u64);
    /// Scenario `s` has been prepared (or failed to: its cases are recorded as failed).
    fn scenario_prepared(&self, _s: usize, _prepared: &PreparedScenario) {}
}

/// No progress reports.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn cases_done(&self, _n: u64) {}
}

/// How a run ended (errors of the sink aside).
#[derive(Debug)]
pub struct RunSummary<S> {
    /// The first case id not handed to the sink (`ids.end` when every case ran).
    pub next: u64,
    /// Whether `stop` ended the run before `ids.end`.
    pub interrupted: bool,
    /// The sink, given back.
    pub sink: S,
    /// How long the workers stood idle waiting for a free set of batch buffers, i.e. for the
    /// writer thread to give one back (zero when the sink keeps up).
    pub waited: Duration,
    /// How long the writer thread spent in the sink's `write`.
    pub writing: Duration,
}

/// Runs the cases `ids` of `plan` on `pool`, `batch_rows` cases per batch (at least 1), writing
/// the rows as `output` says and handing every batch to `sink` in id order. `stop` is checked before each batch. Returns the sink's
/// first error, if any (the batches before it were handed over; none after it). A panic of
/// the sink is resumed on the calling thread.
#[allow(clippy::too_many_arguments)]
pub fn run<S: Sink>(
    plan: &Plan,
    output: &Output,
    ids: Range<u64>,
    batch_rows: u64,
    pool: &rayon::ThreadPool,
    sink: S,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<RunSummary<S>, S::Error> {
    let batch_rows = batch_rows.max(1);
    let (tx, rx) = std::sync::mpsc::channel::<Batch>();
    let (back_tx, back_rx) = std::sync::mpsc::channel::<Batch>();
    for _ in 0..3 {
        back_tx.send(Batch::default()).expect("receiver alive");
    }
    std::thread::scope(|scope| {
        let writer = scope.spawn(move || -> Result<(S, Duration), S::Error> {
            let mut sink = sink;
            let mut writing = Duration::ZERO;
            for set in rx {
                let t = Instant::now();
                sink.write(&set)?;
                writing += t.elapsed();
                if back_tx.send(set).is_err() {
                    break;
                }
            }
            Ok((sink, writing))
        });
        let mut prepared: HashMap<usize, PreparedScenario> = HashMap::new();
        let mut next = ids.start;
        let mut interrupted = false;
        let mut waited = Duration::ZERO;
        while next < ids.end {
            if stop.load(Ordering::SeqCst) {
                interrupted = true;
                break;
            }
            let batch = next..(next + batch_rows).min(ids.end);
            let need = scenarios_of(plan, &batch);
            prepared.retain(|s, _| need.contains(s));
            let missing: Vec<usize> = need.clone().filter(|s| !prepared.contains_key(s)).collect();
            if !missing.is_empty() {
                let got: Vec<(usize, PreparedScenario)> =
                    pool.install(|| missing.par_iter().map(|&s| (s, PreparedScenario::prepare(plan, s))).collect());
                for (s, p) in got {
                    progress.scenario_prepared(s, &p);
                    prepared.insert(s, p);
                }
            }
            // The pool has nothing to do until a set is free (it works only inside `install`).
            let t = Instant::now();
            let Ok(mut set) = back_rx.recv() else {
                break; // the writer stopped: its error is returned below
            };
            waited += t.elapsed();
            let done = |n: u64| progress.cases_done(n);
            set.ids = batch.clone();
            pool.install(|| {
                let (layout, form) = (output.layout(), output.form());
                format_batch_into(plan, layout, form, &prepared, batch.clone(), &mut set.parts, &done);
                set.encoded = match output {
                    Output::Csv(_) => Ok(Vec::new()),
                    Output::Parquet(e) => e.encode(&set.parts),
                };
            });
            if tx.send(set).is_err() {
                break;
            }
            next = batch.end;
        }
        drop(tx);
        let (sink, writing) = match writer.join() {
            Ok(r) => r?,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        Ok(RunSummary { next, interrupted, sink, waited, writing })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::rows::format_batch;

    const PLAN: &str = "name='r'\ntrains=['thalys','crh2']\nmethod='sobol'\npoints=64\n[scenario]\n\
        speeds_kmh=[200,300]\n[vars.k2z]\nmin=0.2e6\nmax=2e6\n[vars.c2z]\nmin=10e3\nmax=150e3\n";

    fn pool(n: usize) -> rayon::ThreadPool {
        rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap()
    }

    #[test]
    fn rows_do_not_depend_on_threads_batches_or_a_stop_and_resume() {
        // The reference: every case formatted in one call on one thread.
        let plan = crate::sweep::Plan::from_toml_str(PLAN, "r").unwrap();
        let all = 0..plan.total();
        let prepared: HashMap<usize, PreparedScenario> =
            (0..plan.scenarios.len()).map(|s| (s, PreparedScenario::prepare(&plan, s))).collect();
        let want = pool(1).install(|| format_batch(&plan, &prepared, all.clone(), &|_| {}));
        let go = AtomicBool::new(false);
        let csv = Output::Csv(plan.layout().clone());
        for (threads, batch) in [(1, 1000), (2, 7), (2, 64), (3, 1)] {
            let r = run(&plan, &csv, all.clone(), batch, &pool(threads), Vec::new(), &NoProgress, &go).unwrap();
            assert_eq!((r.next, r.interrupted), (plan.total(), false));
            assert!(r.sink == want, "{threads} threads, batches of {batch}");
        }
        // Stopped before the first batch, then resumed from where it stopped: the same bytes.
        let stop = AtomicBool::new(true);
        let r = run(&plan, &csv, all.clone(), 50, &pool(2), Vec::new(), &NoProgress, &stop).unwrap();
        assert_eq!((r.next, r.interrupted, r.sink.len()), (0, true, 0));
        let first = run(&plan, &csv, 0..100, 33, &pool(2), Vec::new(), &NoProgress, &go).unwrap();
        let rest = run(&plan, &csv, 100..plan.total(), 41, &pool(1), first.sink, &NoProgress, &go).unwrap();
        assert!(rest.sink == want);
    }

    /// Counts the cases it takes and raises `stop` at the first batch (or fails if `fail`).
    #[derive(Debug)]
    struct Counting<'a> {
        stop: &'a AtomicBool,
        cases: u64,
        fail: bool,
    }

    impl Sink for Counting<'_> {
        type Error = String;
        fn write(&mut self, batch: &Batch) -> Result<(), String> {
            if self.fail {
                return Err("disk full".into());
            }
            assert_eq!(
                batch.parts.iter().map(|p| p.outcomes.len() as u64).sum::<u64>(),
                batch.ids.end - batch.ids.start
            );
            self.cases += batch.ids.end - batch.ids.start;
            self.stop.store(true, Ordering::SeqCst);
            Ok(())
        }
    }

    /// Takes `pause` per batch, as a slow disk would.
    #[derive(Debug)]
    struct Slow {
        pause: Duration,
    }

    impl Sink for Slow {
        type Error = String;
        fn write(&mut self, _batch: &Batch) -> Result<(), String> {
            std::thread::sleep(self.pause);
            Ok(())
        }
    }

    #[test]
    fn the_time_the_workers_wait_for_a_slow_sink_is_reported() {
        let plan = crate::sweep::Plan::from_toml_str(PLAN, "r").unwrap();
        let go = AtomicBool::new(false);
        let csv = Output::Csv(plan.layout().clone());
        let pause = Duration::from_millis(30);
        // Ten batches of two cases: the workers need microseconds a batch, the sink 30 ms. Three
        // buffer sets go out at once; every later batch waits for the sink to give one back, so
        // the batches from the fourth on start at least 30 ms apart (seven of them: 210 ms).
        let r = run(&plan, &csv, 0..20, 2, &pool(1), Slow { pause }, &NoProgress, &go).unwrap();
        assert_eq!(r.next, 20);
        assert!(r.writing >= 10 * pause, "{:?}", r.writing);
        assert!(r.waited >= 5 * pause && r.waited <= r.writing, "{:?} of {:?}", r.waited, r.writing);
    }

    #[test]
    fn stop_ends_on_a_batch_boundary_and_sink_errors_are_returned() {
        let plan = crate::sweep::Plan::from_toml_str(PLAN, "r").unwrap();
        let stop = AtomicBool::new(false);
        let sink = Counting { stop: &stop, cases: 0, fail: false };
        let csv = Output::Csv(plan.layout().clone());
        let r = run(&plan, &csv, 0..plan.total(), 20, &pool(1), sink, &NoProgress, &stop).unwrap();
        // Up to three buffer sets are out when the writer raises the flag, and the loop may be
        // waiting for one (past its check): at most four whole batches of 20, every one written.
        assert!(r.interrupted && r.next % 20 == 0 && (20..=80).contains(&r.next), "{}", r.next);
        assert_eq!(r.sink.cases, r.next);
        let go = AtomicBool::new(false);
        let sink = Counting { stop: &go, cases: 0, fail: true };
        let e = run(&plan, &csv, 0..plan.total(), 41, &pool(1), sink, &NoProgress, &go);
        assert_eq!(e.unwrap_err(), "disk full");
    }
}
