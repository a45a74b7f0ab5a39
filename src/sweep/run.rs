//! The sweep pipeline: [`run`] evaluates a range of case ids batch by batch on a rayon pool,
//! formats their rows (in case order, so the bytes do not depend on the thread count or the
//! batch size) as CSV text or, for a Parquet dataset, as typed columns that the same pool then
//! encodes column by column ([`Output`]), and hands each batch to a [`Sink`] on a writer thread
//! while the workers fill the next ones. [`SETS`] sets of batch buffers circulate (memory flat,
//! buffers reused): on several threads the workers fill up to two while the writer thread hands
//! another to the sink, a batch's last chunk encoding it as soon as it is done (no barrier
//! between batches); on one thread one batch is filled while the others absorb the latency of a
//! slow sink (e.g. a `sync_data`). Scenarios are prepared once, when the first batch that touches
//! them starts, and dropped when no batch needs them any more. Progress goes to a [`Progress`]
//! callback; a `stop` flag (set by the caller, e.g. on Ctrl-C) is checked between batches, so a
//! stopped run has written a whole number of batches. Nothing here touches a file: the sink
//! decides where the rows go.

use super::dataset::{EncodedColumn, PartEncoder};
use super::layout::Layout;
use super::plan::Plan;
use super::rows::{chunk_len, fill_part, format_batch_into, scenarios_of, BatchPart, PreparedScenario, RowForm};
use rayon::prelude::*;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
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
    /// How long the pool stood idle for want of a free set of batch buffers: no batch left
    /// to evaluate, every set with the writer thread (zero when the sink keeps up).
    pub waited: Duration,
    /// How long the writer thread spent in the sink's `write`.
    pub writing: Duration,
}

/// Sets of batch buffers in circulation: at most this many batches are being evaluated,
/// waiting for the writer thread or being written at once.
pub const SETS: usize = 3;

/// Runs the cases `ids` of `plan` on `pool`, `batch_rows` cases per batch (at least 1), writing
/// the rows as `output` says and handing every batch to `sink` in id order. `stop` is checked
/// before each batch. Returns the sink's first error, if any (the batches before it were handed
/// over; none after it). A panic of the sink is resumed on the calling thread.
///
/// On one thread the batches are evaluated in turn. On several, every chunk of a batch is its
/// own task on the pool and the batch's last chunk to finish encodes it and sends it to the
/// writer thread, while the next batch's chunks are already queued (as far as the [`SETS`]
/// allow): no worker waits at the end of a batch for another's last chunk, nor, on a virtual
/// machine, for a core the host has taken away for a while. The rows are the same either way.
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
    let (tx, rx) = std::sync::mpsc::channel::<Batch>();
    let (back_tx, back_rx) = std::sync::mpsc::channel::<Batch>();
    for _ in 0..SETS {
        back_tx.send(Batch::default()).expect("receiver alive");
    }
    let first = ids.start;
    std::thread::scope(|scope| {
        let writer = scope.spawn(move || -> Result<(S, Duration), S::Error> {
            let mut sink = sink;
            let mut writing = Duration::ZERO;
            // On several threads batches may be finished out of order; the sink takes them in
            // id order.
            let mut early: BTreeMap<u64, Batch> = BTreeMap::new();
            let mut expect = first;
            for set in rx {
                early.insert(set.ids.start, set);
                while let Some(set) = early.remove(&expect) {
                    let t = Instant::now();
                    sink.write(&set)?;
                    writing += t.elapsed();
                    expect = set.ids.end;
                    // Refused once the evaluating side is done; the batches sent are written.
                    let _ = back_tx.send(set);
                }
            }
            Ok((sink, writing))
        });
        let feed = Feed { plan, output, pool, progress, back_rx, tx, prepared: HashMap::new() };
        let (next, interrupted, waited) = if pool.current_num_threads() > 1 {
            feed.overlapped(ids, batch_rows.max(1), stop)
        } else {
            feed.in_turn(ids, batch_rows.max(1), stop)
        };
        let (sink, writing) = match writer.join() {
            Ok(r) => r?,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        Ok(RunSummary { next, interrupted, sink, waited, writing })
    })
}

/// The evaluating side of [`run`]: takes free buffer sets from the writer thread and sends it
/// the filled ones (dropped at the end, which ends the writer's loop).
struct Feed<'a> {
    plan: &'a Plan,
    output: &'a Output,
    pool: &'a rayon::ThreadPool,
    progress: &'a dyn Progress,
    back_rx: Receiver<Batch>,
    tx: Sender<Batch>,
    /// The scenarios of the current batches, prepared once.
    prepared: HashMap<usize, Arc<PreparedScenario>>,
}

/// A batch being evaluated on several threads: its buffers, and its chunks still to do.
struct Flight {
    set: Mutex<Batch>,
    left: AtomicUsize,
}

/// How many batches are being evaluated, and since when none has been (for
/// [`RunSummary::waited`]).
struct Busy {
    in_flight: usize,
    since: Instant,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The encoded columns of a filled batch (none for CSV).
fn encode(output: &Output, set: &mut Batch) {
    set.encoded = match output {
        Output::Csv(_) => Ok(Vec::new()),
        Output::Parquet(e) => e.encode(&set.parts),
    };
}

impl Feed<'_> {
    /// Prepares the scenarios the ids `batch` touch that are not prepared yet (and drops the
    /// others); returns those it touches.
    fn prepare(&mut self, batch: &Range<u64>) -> HashMap<usize, Arc<PreparedScenario>> {
        let (plan, need) = (self.plan, scenarios_of(self.plan, batch));
        self.prepared.retain(|s, _| need.contains(s));
        let missing: Vec<usize> = need.clone().filter(|s| !self.prepared.contains_key(s)).collect();
        if !missing.is_empty() {
            let got: Vec<(usize, PreparedScenario)> =
                self.pool.install(|| missing.par_iter().map(|&s| (s, PreparedScenario::prepare(plan, s))).collect());
            for (s, p) in got {
                self.progress.scenario_prepared(s, &p);
                self.prepared.insert(s, Arc::new(p));
            }
        }
        need.map(|s| (s, self.prepared[&s].clone())).collect()
    }

    /// One batch after the other, each on the whole pool. Returns the first id not sent,
    /// whether `stop` ended the run, and the time the pool stood idle for want of a free set.
    fn in_turn(mut self, ids: Range<u64>, batch_rows: u64, stop: &AtomicBool) -> (u64, bool, Duration) {
        let (mut next, mut waited) = (ids.start, Duration::ZERO);
        let (layout, form) = (self.output.layout(), self.output.form());
        while next < ids.end {
            if stop.load(Ordering::SeqCst) {
                return (next, true, waited);
            }
            let batch = next..(next + batch_rows).min(ids.end);
            let prepared = self.prepare(&batch);
            // The pool has nothing to do until a set is free (it works only inside `install`).
            let t = Instant::now();
            let Ok(mut set) = self.back_rx.recv() else {
                break; // the writer stopped: its error is returned by `run`
            };
            waited += t.elapsed();
            let done = |n: u64| self.progress.cases_done(n);
            set.ids = batch.clone();
            self.pool.install(|| {
                format_batch_into(self.plan, layout, form, &prepared, batch.clone(), &mut set.parts, &done);
                encode(self.output, &mut set);
            });
            if self.tx.send(set).is_err() {
                break;
            }
            next = batch.end;
        }
        (next, false, waited)
    }

    /// The batches' chunks queued on the pool while sets are free, each batch sent by its last
    /// chunk. Returns as [`Feed::in_turn`] does; idle is counted while no batch is in flight.
    fn overlapped(mut self, ids: Range<u64>, batch_rows: u64, stop: &AtomicBool) -> (u64, bool, Duration) {
        let (mut next, mut waited, mut interrupted) = (ids.start, Duration::ZERO, false);
        let (plan, output, progress) = (self.plan, self.output, self.progress);
        let (layout, form, threads) = (output.layout(), output.form(), self.pool.current_num_threads());
        let busy = Mutex::new(Busy { in_flight: 0, since: Instant::now() });
        let busy = &busy;
        // The tasks' sender (the loop borrows `self` mutably to prepare scenarios).
        let tx = self.tx.clone();
        let tx = &tx;
        self.pool.in_place_scope(|s| {
            while next < ids.end {
                if stop.load(Ordering::SeqCst) {
                    interrupted = true;
                    break;
                }
                let batch = next..(next + batch_rows).min(ids.end);
                let mine = Arc::new(self.prepare(&batch));
                let t = Instant::now();
                let Ok(mut set) = self.back_rx.recv() else {
                    break; // the writer stopped: its error is returned by `run`
                };
                {
                    let mut b = lock(busy);
                    if b.in_flight == 0 {
                        // Idle from the later of the wait's start and the last batch's end.
                        waited += t.elapsed().saturating_sub(b.since.saturating_duration_since(t));
                    }
                    b.in_flight += 1;
                }
                let chunk = chunk_len(batch.end - batch.start, threads);
                let n = (batch.end - batch.start).div_ceil(chunk) as usize;
                set.ids = batch.clone();
                set.parts.resize_with(n, BatchPart::default);
                let flight = Arc::new(Flight { set: Mutex::new(set), left: AtomicUsize::new(n) });
                for k in 0..n {
                    let (flight, mine) = (flight.clone(), mine.clone());
                    let a = batch.start + k as u64 * chunk;
                    let cases = a..(a + chunk).min(batch.end);
                    s.spawn(move |_| {
                        let mut part = std::mem::take(&mut lock(&flight.set).parts[k]);
                        fill_part(plan, layout, form, &mine, cases.clone(), &mut part);
                        progress.cases_done(cases.end - cases.start);
                        lock(&flight.set).parts[k] = part;
                        if flight.left.fetch_sub(1, Ordering::AcqRel) == 1 {
                            // The batch's last chunk: encode the batch and hand it over.
                            let mut set = std::mem::take(&mut *lock(&flight.set));
                            encode(output, &mut set);
                            {
                                let mut b = lock(busy);
                                b.in_flight -= 1;
                                b.since = Instant::now();
                            }
                            // A closed channel: the writer stopped, its error is returned by `run`.
                            let _ = tx.send(set);
                        }
                    });
                }
                next = batch.end;
            }
        });
        (next, interrupted, waited)
    }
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

    /// Takes `pause` per batch, as a slow disk would, and records the ids it was given.
    #[derive(Debug)]
    struct Slow {
        pause: Duration,
        ids: Vec<Range<u64>>,
    }

    impl Sink for Slow {
        type Error = String;
        fn write(&mut self, batch: &Batch) -> Result<(), String> {
            std::thread::sleep(self.pause);
            self.ids.push(batch.ids.clone());
            Ok(())
        }
    }

    #[test]
    fn a_slow_sink_gets_every_batch_in_order_and_the_wait_for_it_is_reported() {
        let plan = crate::sweep::Plan::from_toml_str(PLAN, "r").unwrap();
        let go = AtomicBool::new(false);
        let csv = Output::Csv(plan.layout().clone());
        let pause = Duration::from_millis(30);
        let want: Vec<Range<u64>> = (0..10).map(|b| 2 * b..2 * b + 2).collect();
        for threads in [1, 2] {
            // Ten batches of two cases: the workers need microseconds a batch, the sink 30 ms.
            // Three buffer sets go out at once; every later batch waits for the sink to give one
            // back, so the batches from the fourth on start at least 30 ms apart (seven of them:
            // 210 ms with nothing to evaluate).
            let sink = Slow { pause, ids: Vec::new() };
            let r = run(&plan, &csv, 0..20, 2, &pool(threads), sink, &NoProgress, &go).unwrap();
            assert_eq!((r.next, &r.sink.ids), (20, &want), "{threads} threads");
            assert!(r.writing >= 10 * pause, "{threads} threads: {:?}", r.writing);
            assert!(
                r.waited >= 5 * pause && r.waited <= r.writing,
                "{threads} threads: {:?} of {:?}",
                r.waited,
                r.writing
            );
        }
    }

    #[test]
    fn stop_ends_on_a_batch_boundary_and_sink_errors_are_returned() {
        let plan = crate::sweep::Plan::from_toml_str(PLAN, "r").unwrap();
        let csv = Output::Csv(plan.layout().clone());
        for threads in [1, 2] {
            let stop = AtomicBool::new(false);
            let sink = Counting { stop: &stop, cases: 0, fail: false };
            let r = run(&plan, &csv, 0..plan.total(), 20, &pool(threads), sink, &NoProgress, &stop).unwrap();
            // Up to three buffer sets are out when the writer raises the flag, and the loop may
            // be waiting for one (past its check): at most four whole batches of 20, every one
            // written.
            assert!(r.interrupted && r.next % 20 == 0 && (20..=80).contains(&r.next), "{threads}: {}", r.next);
            assert_eq!(r.sink.cases, r.next);
            let go = AtomicBool::new(false);
            let sink = Counting { stop: &go, cases: 0, fail: true };
            let e = run(&plan, &csv, 0..plan.total(), 41, &pool(threads), sink, &NoProgress, &go);
            assert_eq!(e.unwrap_err(), "disk full");
        }
    }
}
