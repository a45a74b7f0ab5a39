//! `rideopt sweep`: the file side of sweeps (`rideopt merge` is `merge.rs`). The plan,
//! the case enumeration, row formatting, the resume scan and the post-processing live in
//! `rideopt::sweep`, and so does the pipeline ([`rideopt::sweep::run`]: batches on a rayon pool
//! of `--jobs` threads while a writer thread hands the previous batch to a sink); this file
//! opens, locks and repairs the results folder, is the sink (append to cases.csv, flush and
//! `sync_data` per batch, so at most three batches are in memory; or one Parquet part per batch,
//! `sweep_parquet.rs`), handles Ctrl-C (the
//! in-flight batch is finished and written, then the command says how to resume and returns
//! [`SweepOutcome::Interrupted`]), shows the progress bar and writes the post-processing files.
//! `--dry-run` (and `rideopt check PLAN`) time the first cases (up to 1000) for the estimate ([`sample`]).

use super::budget::{self, BudgetArgs};
use super::output::{self, errln, out, outln, write_file};
use super::sweep_parquet::{self, PartsDir};
use super::{progress_bar, progress_bytes, read_file};
use anyhow::{bail, Context};
use clap::{Args, ValueEnum};
use indicatif::ProgressBar;
use rideopt::check::{self, FileKind, PlanCheck, Sample};
use rideopt::config::Train;
use rideopt::excitation::spectrum::TrackSpectrum;
use rideopt::report::analysis::scenario_warnings;
use rideopt::report::check::{file_line, plan_text, plan_warning_count};
use rideopt::report::sensitivity::{sensitivity_svg, write_sensitivity_csv};
use rideopt::report::sweep::{
    heatmap_name, heatmap_svg, pareto_svg, speed_heatmap_name, speed_heatmap_svg, write_best_csv, write_pareto_csv,
    writer_note, WriterTime,
};
use rideopt::sweep::dataset::PartEncoder;
use rideopt::sweep::post::{Heat, Outcome, PostProcessor, ScenarioSummary};
use rideopt::sweep::rows::{CasesFormat, Manifest, Mismatch, PreparedScenario, RowScan, RunStatus};
use rideopt::sweep::run::{Batch, Output};
use rideopt::sweep::{Layout, Method, Plan, Resolver, Shard};
use rideopt::util::cases_text;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Arguments of `rideopt sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The plan file (TOML; examples in configs/sweeps/).
    pub plan: PathBuf,
    /// Results folder (default results/<name>, or results/<name>/shard-I-of-N with --shard).
    /// Rerunning the same command on the same folder resumes.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads (default: all cores). The rows do not depend on it.
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    pub jobs: Option<usize>,
    /// Run only shard I of N: the contiguous block of case ids [(I-1)T/N, IT/N) (e.g. one
    /// Slurm array task each; join the folders with `rideopt merge`).
    #[arg(long, value_name = "I/N", allow_hyphen_values = true)]
    pub shard: Option<String>,
    /// Rows per batch; each batch is written, flushed and synced as a unit (one part file of
    /// the Parquet dataset).
    #[arg(long, value_name = "N", default_value_t = 10_000, allow_negative_numbers = true)]
    pub batch_rows: u64,
    /// How the cases are stored: csv (one cases.csv) or parquet (a dataset folder cases/ of
    /// part files, one per batch, typed columns; read with pandas, polars or DuckDB).
    #[arg(long, value_enum, default_value_t = FormatArg::Csv)]
    pub format: FormatArg,
    /// Keep only these output columns (comma separated, names as in cases.csv, e.g.
    /// wz_front,aw_wk_centre_m_s2). The id, scenario, variable and status columns are always
    /// kept, and so are the outputs best.csv, pareto.csv and the sensitivity indices read back
    /// on resume and merge (the objective, the secondary strokes; for saltelli also wz_front,
    /// wz_rear and the wheel loads).
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub columns: Option<Vec<String>>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub budget: BudgetArgs,
    /// Check the plan and print what the sweep would run (cases, scenarios, time and disk
    /// estimates from the first cases, up to 1000, plausibility warnings) without writing anything.
    #[arg(long)]
    pub dry_run: bool,
}

/// `--format`: how the cases are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FormatArg {
    /// One cases.csv.
    Csv,
    /// A Parquet dataset folder cases/.
    Parquet,
}

/// Cases timed for a plan's estimate (the first ones, all in its first scenario or more).
const TIMED_CASES: u64 = 1000;

/// Notes when the scenarios of the first batch are prepared (they are prepared together before
/// its cases: the clock for the cases starts there) and how many they are.
#[derive(Default)]
struct Clock(std::sync::Mutex<ClockState>);

#[derive(Default)]
struct ClockState {
    /// When the last scenario before the first case was prepared.
    prepared: Option<Instant>,
    /// How many scenarios were prepared before the first case.
    scenarios: usize,
    /// Set by the first finished cases.
    cases_started: bool,
}

impl rideopt::sweep::Progress for Clock {
    fn cases_done(&self, _n: u64) {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).cases_started = true;
    }
    fn scenario_prepared(&self, _s: usize, _p: &rideopt::sweep::rows::PreparedScenario) {
        let mut t = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if !t.cases_started {
            t.prepared = Some(Instant::now());
            t.scenarios += 1;
        }
    }
}

/// What the timed cases were written as: CSV rows (the bytes), or the bytes of each Parquet
/// part assembled in memory.
struct SampleSink<'a>(Option<&'a PartEncoder>, Vec<u8>);

impl rideopt::sweep::Sink for SampleSink<'_> {
    type Error = rideopt::Error;
    fn write(&mut self, batch: &Batch) -> Result<(), rideopt::Error> {
        match self.0 {
            None => batch.parts.iter().for_each(|p| self.1.extend_from_slice(p.rows.as_bytes())),
            Some(e) => {
                let part = e.write(Vec::new(), batch.encoded.as_ref().map_err(Clone::clone)?, &batch.ids)?;
                self.1.extend_from_slice(&part);
            }
        }
        Ok(())
    }
}

/// Times the first cases of `plan` on one thread, written as `output` writes them: the
/// preparation of the first batch's scenarios (their mean is the time per scenario), then up
/// to [`TIMED_CASES`] cases (a scenario prepared for a later batch counted with them, so the
/// estimate errs high); the bytes written give the bytes
/// per row and per file (cases.csv's header; for Parquet, the bytes of a part without rows:
/// footer, metadata and chunk headers).
pub fn sample(plan: &Plan, output: &Output) -> anyhow::Result<Sample> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().context("cannot start a worker thread")?;
    let stop = AtomicBool::new(false);
    let n = TIMED_CASES.min(plan.total()).max(1);
    let clock = Clock::default();
    let encoder = match output {
        Output::Csv(_) => None,
        Output::Parquet(e) => Some(e),
    };
    let file_bytes = match encoder {
        None => (output.layout().header().len() + 1) as f64,
        Some(e) => e.write(Vec::new(), &pool.install(|| e.encode(&[]))?, &(0..0))?.len() as f64,
    };
    let t0 = Instant::now();
    let run = rideopt::sweep::run(plan, output, 0..n, n, &pool, SampleSink(encoder, Vec::new()), &clock, &stop)?;
    let end = Instant::now();
    let state = clock.0.into_inner().unwrap_or_else(|e| e.into_inner());
    let prepared = state.prepared.unwrap_or(t0);
    let rows = match encoder {
        None => run.sink.1.len() as f64,
        Some(_) => (run.sink.1.len() as f64 - file_bytes).max(0.0),
    };
    Ok(Sample {
        prepare_s: (prepared - t0).as_secs_f64() / state.scenarios.max(1) as f64,
        case_s: (end - prepared).as_secs_f64() / n as f64,
        row_bytes: rows / n as f64,
        file_bytes,
    })
}

/// The threads of `--jobs` (default: all cores).
pub fn threads(jobs: Option<usize>) -> anyhow::Result<usize> {
    rideopt::limits::jobs(jobs)?;
    match jobs {
        Some(n) => Ok(n),
        None => Ok(std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
    }
}

/// The report of a plan (size, estimate, warnings, trains: its check `c`) and its warning
/// count; the estimate for the ids `cases` (a shard's, or all) written as `output` in batches
/// of `batch_rows` (`check`: every case to cases.csv with every column). `Err` when a train's
/// figures are not finite ([`PlanCheck::require_finite`]), for `check` and `sweep --dry-run`
/// alike: the report would print them as NaN or inf.
/// `max_memory`: the memory the timed sample may take ([`sweep_bound`]: the designs drawn for
/// it, a Latin hypercube's permutations of every point); a plan that needs more is reported
/// without the cost estimate.
#[allow(clippy::too_many_arguments)]
pub fn plan_report(
    name: &str,
    plan: &Plan,
    c: &PlanCheck,
    jobs: Option<usize>,
    output: &Output,
    batch_rows: u64,
    cases: std::ops::Range<u64>,
    max_memory: u64,
) -> anyhow::Result<String> {
    c.require_finite().with_context(|| format!("plan {name}"))?;
    let bound = sweep_bound(plan, output, &cases, batch_rows);
    if bound.memory > max_memory {
        // The flags a dry run needs to estimate it: the memory, and the disk when its files
        // exceed the default limit too.
        let disk_limit = budget::parse_size(budget::DEFAULT_MAX_DISK).expect("a valid size");
        let (flag, files) = if bound.disk > disk_limit {
            (
                format!(" --max-disk {}", budget::flag_size(bound.disk)),
                format!(" (its files: about {})", budget::human(bound.disk)),
            )
        } else {
            (String::new(), String::new())
        };
        return Ok(format!(
            "{}\n{}  note: no cost estimate: the sweep needs about {} of memory ({}), more than the {} allowed; \
             `rideopt sweep {name} --dry-run --max-memory {}{flag}` estimates it{files}\n",
            file_line(name, FileKind::Plan.name(), plan_warning_count(c)),
            plan_text(c, None),
            budget::human(bound.memory),
            bound.basis,
            budget::human(max_memory),
            budget::flag_size(bound.memory)
        ));
    }
    let s = sample(plan, output)?;
    let n = cases.end - cases.start;
    let parts = match output {
        Output::Csv(_) => None,
        Output::Parquet(_) => Some(n.div_ceil(batch_rows.max(1))),
    };
    // The scenarios the cases touch (ids run scenario by scenario).
    let scenarios = if n == 0 { 0 } else { plan.split_id(cases.end - 1).0 - plan.split_id(cases.start).0 + 1 };
    let e = check::estimate(&s, scenarios, n, parts, output.layout().len(), threads(jobs)?);
    Ok(format!("{}\n{}", file_line(name, FileKind::Plan.name(), plan_warning_count(c)), plan_text(c, Some(&e))))
}

/// Reads and validates a plan; entries that are files resolve relative to the plan's folder.
pub fn load_plan(path: &Path) -> anyhow::Result<(Plan, String)> {
    let text = read_file(path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok((parse_plan(&text, path, base)?, text))
}

/// Validates plan `text` (read from `path`); entries that are files resolve relative to `base`.
fn parse_plan(text: &str, path: &Path, base: PathBuf) -> anyhow::Result<Plan> {
    let locate = move |name: &str| -> PathBuf {
        let p = PathBuf::from(name);
        if p.is_absolute() || p.exists() {
            p
        } else {
            base.join(p)
        }
    };
    let locate2 = locate.clone();
    let read = |p: &Path| read_file(p).map_err(|e| rideopt::Error::Unsupported(format!("{e:#}")));
    let train = move |name: &str| -> rideopt::Result<Train> {
        let p = locate(name);
        Train::from_toml_str(&read(&p)?, &p.display().to_string())
    };
    let track = move |name: &str| -> rideopt::Result<TrackSpectrum> {
        let p = locate2(name);
        TrackSpectrum::from_csv_str(&read(&p)?, &p.display().to_string())
    };
    let name = path.display().to_string();
    Plan::from_toml_str_with(text, &name, &Resolver { train: &train, track: &track }).map_err(|e| {
        // A message that starts with the plan's own name says where already; one from a file
        // the plan names (a train, a track) gets the plan it came through.
        if e.to_string().starts_with(&name) {
            anyhow::Error::new(e)
        } else {
            anyhow::Error::new(e).context(format!("plan {name}"))
        }
    })
}

/// What the results folder holds before this run.
struct Opened {
    /// Rows already done (the first `done` ids of the shard).
    done: u64,
    /// The folder's lock, held while this process runs.
    _lock: File,
}

pub(super) fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("manifest.json")
}

pub(super) fn write_manifest(dir: &Path, m: &Manifest) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(m)?;
    text.push('\n');
    write_file(&manifest_path(dir), text.as_bytes())
}

pub(super) fn read_manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let p = manifest_path(dir);
    let text = read_file(&p)?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a rideopt sweep manifest", p.display()))
}

/// Scans `path` with `scan`, line by line (memory flat); `on_row` sees each accepted row
/// (without its line break); `pb` counts the bytes read.
pub(super) fn scan_file<'a>(
    path: &Path,
    mut scan: RowScan<'a>,
    on_row: &mut dyn FnMut(&str) -> anyhow::Result<()>,
    pb: &ProgressBar,
) -> anyhow::Result<RowScan<'a>> {
    let f = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut r = BufReader::with_capacity(1 << 20, f);
    let mut line = Vec::with_capacity(1024);
    // Bytes read since the bar last moved (it moves once per MiB).
    let mut unshown = 0u64;
    loop {
        line.clear();
        let n = r.read_until(b'\n', &mut line).with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        unshown += n as u64;
        if unshown >= 1 << 20 {
            pb.inc(std::mem::take(&mut unshown));
        }
        let before = scan.rows;
        scan.feed(&line)?;
        if scan.rows > before {
            on_row(std::str::from_utf8(&line[..line.len() - 1]).context("cases.csv is not UTF-8")?)?;
        }
    }
    pb.inc(unshown);
    Ok(scan)
}

/// The post-processing of a whole sweep, fed in case order (rows read back from cases.csv or
/// outcomes from the workers); each scenario's heat map is written when its last case is seen.
pub(super) struct Post<'a> {
    plan: &'a Plan,
    layout: &'a Layout,
    dir: PathBuf,
    pp: PostProcessor<'a>,
    summaries: Vec<ScenarioSummary>,
}

impl<'a> Post<'a> {
    pub(super) fn new(plan: &'a Plan, layout: &'a Layout, dir: &Path) -> Self {
        Post { plan, layout, dir: dir.to_path_buf(), pp: PostProcessor::new(plan, layout), summaries: Vec::new() }
    }

    fn keep(&mut self, done: Option<ScenarioSummary>) -> anyhow::Result<()> {
        if let Some(mut s) = done {
            if let Some(h) = s.heat.take() {
                write_heatmap(self.plan, &self.dir, &s, &h)?;
            }
            self.summaries.push(s);
        }
        Ok(())
    }

    pub(super) fn row(&mut self, line: &str) -> anyhow::Result<()> {
        let done = self.pp.feed(line)?;
        self.keep(done)
    }

    pub(super) fn add(&mut self, o: &Outcome) -> anyhow::Result<()> {
        let done = self.pp.add(o);
        self.keep(done)
    }

    /// Writes best.csv, pareto.csv, pareto.svg and, for a Saltelli plan, sensitivity.csv and
    /// sensitivity.svg.
    pub(super) fn finish(mut self) -> anyhow::Result<()> {
        let speed_heat = self.pp.take_speed_heat();
        let mut last = std::mem::replace(&mut self.pp, PostProcessor::new(self.plan, self.layout)).finish();
        // The last scenario's heat map is drawn beside the files below, which do not need it.
        let last_heat = last.as_mut().and_then(|s| s.heat.take().map(|h| (s.scenario, h)));
        self.keep(last)?;
        let this = &self;
        let (heat, rest) = rayon::join(
            || match &last_heat {
                Some((scenario, h)) => {
                    let s = this.summaries.iter().find(|s| s.scenario == *scenario).expect("kept above");
                    write_heatmap(this.plan, &this.dir, s, h)
                }
                None => Ok(()),
            },
            || this.write_summaries(speed_heat.as_ref()),
        );
        heat?;
        rest?;
        self.report(speed_heat.is_some());
        Ok(())
    }

    /// The files of [`Post::finish`] but the last heat map.
    fn write_summaries(&self, speed_heat: Option<&Heat>) -> anyhow::Result<()> {
        let (plan, dir, summaries) = (self.plan, &self.dir, &self.summaries);
        if let Some(h) = speed_heat {
            write_file(&dir.join(speed_heatmap_name(plan)), speed_heatmap_svg(plan, h)?.as_bytes())?;
        }
        let mut buf = Vec::new();
        write_best_csv(&mut buf, plan, summaries)?;
        write_file(&dir.join("best.csv"), &buf)?;
        buf.clear();
        write_pareto_csv(&mut buf, plan, summaries)?;
        write_file(&dir.join("pareto.csv"), &buf)?;
        let baselines = rideopt::sweep::baseline::baselines(plan);
        write_file(&dir.join("pareto.svg"), pareto_svg(plan, summaries, &baselines)?.as_bytes())?;
        let saltelli = plan.file.method == Method::Saltelli;
        if saltelli {
            buf.clear();
            write_sensitivity_csv(&mut buf, plan, summaries)?;
            write_file(&dir.join("sensitivity.csv"), &buf)?;
            write_file(&dir.join("sensitivity.svg"), sensitivity_svg(plan, summaries)?.as_bytes())?;
        }
        Ok(())
    }

    /// What [`Post::finish`] wrote, and how many cases failed.
    fn report(&self, speed_heat: bool) {
        let (plan, dir) = (self.plan, &self.dir);
        let failed: u64 = self.summaries.iter().map(|s| s.failed).sum();
        if failed > 0 {
            errln!("warning: {failed} cases failed (see their status in cases.csv)");
        }
        errln!(
            "best.csv, pareto.csv, pareto.svg{}{} written to {}",
            if plan.file.method == Method::Saltelli { ", sensitivity.csv, sensitivity.svg" } else { "" },
            if plan.is_two_variable_grid() {
                " and heat maps"
            } else if speed_heat {
                " and the heat map over speed"
            } else {
                ""
            },
            dir.display()
        );
    }
}

/// Draws and writes the heat map of scenario summary `s`.
fn write_heatmap(plan: &Plan, dir: &Path, s: &ScenarioSummary, h: &Heat) -> anyhow::Result<()> {
    let svg = heatmap_svg(plan, s, h)?;
    write_file(&dir.join(heatmap_name(plan, s.scenario)), svg.as_bytes())
}

/// The plan as given and where it came from, for the checks of an existing folder, and the
/// columns this run writes.
struct GivenPlan<'a> {
    plan: &'a Plan,
    text: &'a str,
    path: &'a Path,
    layout: &'a Layout,
}

/// Creates and locks the folder (`create_dir`, then the lock, then the checks: never
/// check-then-create), or checks and repairs an existing one for resuming. With `--out`
/// (`default = false`) a folder in use or holding something else is an error; a default folder
/// is then passed over (`None`, with a note) for the next name.
fn open_results(
    dir: &Path,
    given: &GivenPlan,
    shard: Shard,
    manifest: &Manifest,
    post: &mut Option<Post>,
    default: bool,
    quiet: bool,
) -> anyhow::Result<Option<Opened>> {
    output::make_dir(dir)?;
    let (lock, lock_existed) = match output::lock(dir) {
        Err(e) if default && output::is_busy(&e) => {
            errln!("note: {} is in use by another run; trying the next name", dir.display());
            return Ok(None);
        }
        r => r?,
    };
    if manifest_path(dir).exists() {
        if default && !read_manifest(dir).is_ok_and(|m| m.mismatch(manifest).is_none()) {
            errln!("note: {} holds another sweep; trying the next name", dir.display());
            return Ok(None);
        }
        // This process holds the lock: a temporary file here is one a killed run left.
        output::remove_temporaries(dir);
        let done = resume(dir, given, shard, manifest, post, quiet)?;
        return Ok(Some(Opened { done, _lock: lock }));
    }
    // Empty, or only the plan of a start that was killed before its manifest.
    let names = output::contents(dir)?;
    if !names.iter().all(|n| lock_existed && n == "plan.toml") {
        output::unlock_refused(dir, lock_existed);
        if default {
            errln!("note: {} holds other files; trying the next name", dir.display());
            return Ok(None);
        }
        bail!("output folder {} exists, is not empty and holds no sweep manifest; choose another --out", dir.display());
    }
    output::remove_temporaries(dir);
    write_file(&dir.join("plan.toml"), given.text.as_bytes())?;
    write_manifest(dir, manifest)?;
    match manifest.cases_format {
        CasesFormat::Csv => {
            let cases = dir.join("cases.csv");
            let mut f = File::create(&cases).with_context(|| format!("cannot create {}", cases.display()))?;
            let mut header = || -> std::io::Result<()> {
                f.write_all(format!("{}\n", given.layout.header()).as_bytes())?;
                f.sync_data()
            };
            header().with_context(|| format!("cannot write {}", cases.display()))?;
        }
        CasesFormat::Parquet => sweep_parquet::create(dir)?,
    }
    Ok(Some(Opened { done: 0, _lock: lock }))
}

/// Checks an existing sweep folder against the plan (the manifest's hash is the authority:
/// the plan given and the folder's own plan.toml must both resolve to it), repairs a torn last
/// line of cases.csv (or removes the temporary part a killed Parquet run left), feeds the rows
/// to the post-processing and returns how many are done.
fn resume(
    dir: &Path,
    given: &GivenPlan,
    shard: Shard,
    manifest: &Manifest,
    post: &mut Option<Post>,
    quiet: bool,
) -> anyhow::Result<u64> {
    let old = read_manifest(dir)?;
    let saved = dir.join("plan.toml");
    if let Some((kind, why)) = old.mismatch(manifest) {
        let remedy = match kind {
            // The same plan text: what changed is a train or track file the plan names.
            Mismatch::Plan if std::fs::read(&saved).is_ok_and(|t| t == given.text.as_bytes()) => {
                "The plan itself is unchanged, so a train or track file it names has changed since: use another --out, or restore that file as it was".to_string()
            }
            Mismatch::Plan => format!(
                "Use another --out, or restore the plan this folder was started with (saved as {})",
                saved.display()
            ),
            Mismatch::Layout => {
                let flags = old.continue_flags(given.plan);
                // A folder with every output: say so, as leaving --columns out is the remedy.
                let all = if flags.contains("--columns") { "" } else { " and without --columns" };
                format!("Use another --out, or continue it with {flags}{all}")
            }
            Mismatch::Tool | Mismatch::Shard => "Use another --out".to_string(),
        };
        bail!("{why}; refusing to mix results in {}. {remedy}", dir.display());
    }
    if !saved.exists() {
        bail!(
            "{} is missing: the folder's plan cannot be checked against its manifest; restore it (the plan given, {}, has the manifest's hash {})",
            saved.display(),
            given.path.display(),
            old.plan_hash
        );
    }
    let base = given.path.parent().map(Path::to_path_buf).unwrap_or_default();
    let hash = parse_plan(&read_file(&saved)?, &saved, base).map(|p| p.hash().to_string());
    if hash.as_deref().ok() != Some(old.plan_hash.as_str()) {
        let why = match hash {
            Ok(h) => format!("it resolves to plan hash {h}"),
            Err(e) => format!("it is not a valid plan ({e:#})"),
        };
        bail!(
            "{} was changed after the sweep started: {why}, the manifest says {}; restore it (the plan given, {}, has the manifest's hash)",
            saved.display(),
            old.plan_hash,
            given.path.display()
        );
    }
    // From here the folder's files may change (a torn line cut, rows appended, the
    // post-processing rewritten): a folder marked complete or interrupted is marked running
    // first, so that a kill or a full disk from now on does not leave it looking complete.
    if old.status != RunStatus::Running {
        write_manifest(dir, &Manifest { status: RunStatus::Running, ..old.clone() })?;
    }
    let range = shard.range(given.plan.total());
    // The rows done are read back (checked, and fed to the post-processing): a bar, since that
    // takes seconds per 10^6 rows of cases.csv.
    match manifest.cases_format {
        CasesFormat::Csv => {
            let size = std::fs::metadata(dir.join("cases.csv")).map_or(0, |m| m.len());
            let pb = progress_bytes(size, quiet, "reading back");
            let done = resume_csv(dir, given.plan, given.layout, range, post, &pb);
            pb.finish_and_clear();
            done
        }
        CasesFormat::Parquet => {
            let pb = progress_bar(0, quiet, "reading back");
            let mut add = post.as_mut().map(|p| move |o: &Outcome| p.add(o));
            let add = add.as_mut().map(|f| f as sweep_parquet::OnOutcome);
            let done = sweep_parquet::resume(dir, given.plan, given.layout, range, add, &pb);
            pb.finish_and_clear();
            done
        }
    }
}

/// Checks and repairs cases.csv for resuming (a torn last line cut off, a torn header
/// rewritten); its rows go to the post-processing. Returns the rows done.
fn resume_csv(
    dir: &Path,
    plan: &Plan,
    layout: &Layout,
    range: std::ops::Range<u64>,
    post: &mut Option<Post>,
    pb: &ProgressBar,
) -> anyhow::Result<u64> {
    let cases = dir.join("cases.csv");
    if !cases.exists() {
        File::create(&cases).with_context(|| format!("cannot create {}", cases.display()))?;
    }
    let hdr = layout.header();
    let mut on_row = |line: &str| match post.as_mut() {
        Some(p) => p.row(line),
        None => Ok(()),
    };
    let scan = RowScan::for_plan(&cases.display().to_string(), plan, layout, range);
    let res = scan_file(&cases, scan, &mut on_row, pb)?.finish();
    let mut f =
        OpenOptions::new().write(true).open(&cases).with_context(|| format!("cannot open {}", cases.display()))?;
    if let Some(t) = &res.torn {
        errln!("note: {}: cut off {t}; those cases run again", cases.display());
    }
    let mut repair = || -> std::io::Result<()> {
        if !res.header_ok {
            f.set_len(0)?;
            f.write_all(format!("{hdr}\n").as_bytes())?;
            f.sync_data()?;
        } else if res.torn.is_some() {
            f.set_len(res.valid_bytes)?;
            f.sync_data()?;
        }
        Ok(())
    };
    repair().with_context(|| format!("cannot repair {}", cases.display()))?;
    Ok(res.rows)
}

/// The candidates of the default folder: `results/<name>` (or its shard folder), then
/// `results/<name>-2`, `-3`, … ([`output::candidates`], the rule of every command); the first
/// that is new, empty or holds this same sweep (to resume) and is not in use is taken
/// ([`open_results`]), so a different plan of the same name, or a concurrent run, never meets
/// another's results.
fn default_dirs(plan: &Plan, shard: Shard) -> impl Iterator<Item = PathBuf> {
    let base = PathBuf::from("results").join(&plan.file.name);
    let leaf = move |c: PathBuf| if shard == Shard::ALL { c } else { c.join(format!("shard-{}", shard.label())) };
    output::candidates(&base).map(leaf).take(10_000)
}

/// The resume command to print.
fn resume_hint(args: &SweepArgs, dir: &Path) -> String {
    let mut s = format!("rideopt sweep {} --out {}", args.plan.display(), dir.display());
    if let Some(sh) = &args.shard {
        s.push_str(&format!(" --shard {sh}"));
    }
    if args.format == FormatArg::Parquet {
        s.push_str(" --format parquet");
    }
    if let Some(c) = &args.columns {
        s.push_str(&format!(" --columns {}", c.join(",")));
    }
    s
}

/// How `rideopt sweep` ended (errors aside); `cli/mod.rs` maps it to the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepOutcome {
    /// Every case of the folder's range is written and post-processed (exit code 0).
    Complete,
    /// Stopped by Ctrl-C after a whole batch; the resume command was printed (exit code 130).
    Interrupted,
}

/// Where the sweep's sink puts the rows.
enum Target<'a> {
    /// Appends to cases.csv.
    Csv { file: File, path: PathBuf },
    /// One part file per batch.
    Parquet(PartsDir<'a>),
}

/// The sweep's sink: appends each batch to cases.csv, flushes and `sync_data`s it (a batch is
/// on disk before the next is written), or writes it as one Parquet part; then feeds its
/// outcomes to the post-processing (in id order, on the writer thread, off the workers'
/// critical path).
struct CasesSink<'a> {
    target: Target<'a>,
    post: Option<Post<'a>>,
    /// The writer thread's CPU time in `write`, where the platform tells it (for the note when
    /// the writer held the workers up).
    cpu: Option<Duration>,
}

/// The signals the sweep's handler takes (SIGINT, SIGTERM, SIGHUP) that were ignored when the
/// process started.
#[cfg(target_os = "linux")]
fn ignored_signals() -> Vec<libc::c_int> {
    [libc::SIGINT, libc::SIGTERM, libc::SIGHUP]
        .into_iter()
        .filter(|&sig| {
            // SAFETY: a query (null new action) into a zeroed struct of the right type.
            let mut old: libc::sigaction = unsafe { std::mem::zeroed() };
            let ok = unsafe { libc::sigaction(sig, std::ptr::null(), &mut old) } == 0;
            ok && old.sa_sigaction == libc::SIG_IGN
        })
        .collect()
}

/// Sets `signals` back to ignored (after the handler was installed for them).
#[cfg(target_os = "linux")]
fn ignore_again(signals: &[libc::c_int]) {
    for &sig in signals {
        // SAFETY: SIG_IGN for a signal that was ignored at start; no handler state involved.
        unsafe { libc::signal(sig, libc::SIG_IGN) };
    }
}

#[cfg(not(target_os = "linux"))]
fn ignored_signals() -> Vec<i32> {
    Vec::new()
}

#[cfg(not(target_os = "linux"))]
fn ignore_again(_: &[i32]) {}

/// The CPU time of the calling thread (Linux).
#[cfg(target_os = "linux")]
fn thread_cpu() -> Option<Duration> {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime only writes the timespec it is given.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
    ok.then(|| Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
}

/// Not told on this platform.
#[cfg(not(target_os = "linux"))]
fn thread_cpu() -> Option<Duration> {
    None
}

impl rideopt::sweep::Sink for CasesSink<'_> {
    type Error = anyhow::Error;
    fn write(&mut self, batch: &Batch) -> anyhow::Result<()> {
        let cpu = thread_cpu();
        match &mut self.target {
            Target::Csv { file, path } => {
                for part in &batch.parts {
                    file.write_all(part.rows.as_bytes()).with_context(|| format!("cannot write {}", path.display()))?;
                }
                file.flush()?;
                file.sync_data().with_context(|| format!("cannot sync {}", path.display()))?;
            }
            Target::Parquet(parts) => parts.write(batch)?,
        }
        if let Some(p) = self.post.as_mut() {
            for o in batch.parts.iter().flat_map(|part| &part.outcomes) {
                p.add(o)?;
            }
        }
        self.cpu = match (self.cpu, cpu, thread_cpu()) {
            (Some(sum), Some(a), Some(b)) => Some(sum + b.saturating_sub(a)),
            _ => None,
        };
        Ok(())
    }
}

/// The sweep's progress: the bar, and a warning per scenario that could not be prepared or
/// has a note.
struct Bar<'a> {
    pb: &'a indicatif::ProgressBar,
    plan: &'a Plan,
}

impl rideopt::sweep::Progress for Bar<'_> {
    fn cases_done(&self, n: u64) {
        self.pb.inc(n);
    }

    fn scenario_prepared(&self, s: usize, p: &PreparedScenario) {
        let plan = self.plan;
        match &p.scenario {
            Err(e) => self.pb.suspend(|| {
                errln!("warning: scenario {s} could not be prepared ({e}); its cases are recorded as failed")
            }),
            Ok(sc) => {
                for w in scenario_warnings(sc).iter().filter(|w| !w.contains("wheelset mass")) {
                    self.pb.suspend(|| {
                        errln!(
                            "warning: scenario {s} ({} {} km/h {}): {w}",
                            plan.train_of(s).key,
                            plan.scenarios[s].speed_kmh,
                            plan.track_of(s)
                        )
                    });
                }
            }
        }
    }
}

/// The output of a sweep: its format and the columns `--columns` keeps.
fn output_of(plan: &Plan, args: &SweepArgs) -> anyhow::Result<Output> {
    let layout = match &args.columns {
        None => plan.layout().clone(),
        Some(names) => {
            let names: Vec<&str> = names.iter().map(|n| n.trim()).collect();
            if names.iter().any(|n| n.is_empty()) {
                bail!("--columns = '{}' has an empty entry: name each output once, comma separated (e.g. wz_front,aw_wk_centre_m_s2)", names.join(","));
            }
            super::refuse_repeats("--columns", &names)?;
            let (layout, added) = Layout::select(&plan.params(), &names, &Outcome::columns(plan))?;
            if !added.is_empty() {
                let sens = if plan.file.method == Method::Saltelli { ", sensitivity.csv" } else { "" };
                errln!(
                    "note: --columns: also keeping {} (best.csv, pareto.csv{sens} read them back on resume and merge)",
                    added.join(", ")
                );
            }
            layout
        }
    };
    Ok(match args.format {
        FormatArg::Csv => Output::Csv(layout),
        FormatArg::Parquet => Output::Parquet(PartEncoder::new(plan, &layout)?),
    })
}

/// The up-front bound on what the sweep of ids `range` writes and holds ([`rideopt::budget::sweep`]),
/// which the limits are checked against.
fn sweep_bound(
    plan: &Plan,
    output: &Output,
    range: &std::ops::Range<u64>,
    batch_rows: u64,
) -> rideopt::budget::Estimate {
    let parquet = matches!(output, Output::Parquet(_));
    rideopt::budget::sweep(plan, output.layout().len(), range.end - range.start, batch_rows, parquet)
}

/// Runs `rideopt sweep`.
pub fn run_sweep(args: &SweepArgs) -> anyhow::Result<SweepOutcome> {
    let (plan, text) = load_plan(&args.plan)?;
    for n in &plan.notes {
        errln!("{n}");
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    if shard.count > plan.total() {
        bail!(
            "--shard {}/{} is not allowed: the plan has {} cases, so at most {} shards (each holds at least one case)",
            shard.index,
            shard.count,
            plan.total(),
            plan.total()
        );
    }
    if args.batch_rows == 0 {
        bail!("--batch-rows = 0 is not allowed: at least 1");
    }
    threads(args.jobs)?;
    if args.dry_run {
        let dir = match &args.out {
            Some(d) => d.clone(),
            None => default_dirs(&plan, shard).next().unwrap_or_default(),
        };
        let output = output_of(&plan, args)?;
        let range = shard.range(plan.total());
        // The limits the run would be refused by refuse the dry run too.
        let bound = sweep_bound(&plan, &output, &range, args.batch_rows);
        args.budget.check(&bound, "this sweep")?;
        let c = check::plan(&plan)?;
        let name = args.plan.display().to_string();
        out!(
            "{}",
            plan_report(&name, &plan, &c, args.jobs, &output, args.batch_rows, range.clone(), args.budget.max_memory)?
        )?;
        outln!(
            "  limits: --max-disk and --max-memory are checked against an upper bound, {} of files and {} of memory ({})",
            budget::human(bound.disk),
            budget::human(bound.memory),
            bound.basis
        )?;
        outln!(
            "  dry run: {} would write {} to {}; nothing written",
            if shard == Shard::ALL { "the sweep".to_string() } else { format!("shard {}", shard.label()) },
            cases_text(&range),
            dir.display()
        )?;
        return Ok(SweepOutcome::Complete);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let range = shard.range(plan.total());
    let output = output_of(&plan, args)?;
    args.budget.check(&sweep_bound(&plan, &output, &range, args.batch_rows), "this sweep")?;
    plan.prepare_designs()?;
    let format = match output {
        Output::Csv(_) => CasesFormat::Csv,
        Output::Parquet(_) => CasesFormat::Parquet,
    };
    let layout = output.layout();
    let mut manifest = Manifest::new(&plan, shard, layout, format);
    let given = GivenPlan { plan: &plan, text: &text, path: &args.plan, layout };
    let candidates: Box<dyn Iterator<Item = PathBuf>> = match &args.out {
        Some(d) => Box::new(std::iter::once(d.clone())),
        None => Box::new(default_dirs(&plan, shard)),
    };
    // The handler is in place before the results folder is read back (a resume rescans every
    // row): a signal then stops the run before its first batch, with the resume hint.
    let stop = Arc::new(AtomicBool::new(false));
    let reading = Arc::new(AtomicBool::new(true));
    {
        let (stop, reading) = (stop.clone(), reading.clone());
        let presses = AtomicUsize::new(0);
        // Ctrl-C, SIGTERM (a cluster's preemption or time limit) and SIGHUP finish the batch;
        // a second signal stops at once (the resume repairs a torn last line).
        // A signal ignored when the run started stays ignored: `nohup` ignores SIGHUP, and a
        // non-interactive shell's background job SIGINT; the handler would undo that.
        let ignored = ignored_signals();
        let _ = ctrlc::set_handler(move || {
            if presses.fetch_add(1, Ordering::SeqCst) > 0 {
                errln!("\nstopped immediately; rerun the same command to resume");
                super::exit_interrupted();
            }
            stop.store(true, Ordering::SeqCst);
            let then = if reading.load(Ordering::SeqCst) {
                "stopping once the results folder is read back"
            } else {
                "finishing the current batch"
            };
            errln!("\ninterrupted (Ctrl-C, SIGTERM or SIGHUP): {then} (again to stop at once)");
        });
        ignore_again(&ignored);
    }
    let mut found = None;
    for dir in candidates {
        // Shards are post-processed by `rideopt merge`.
        let mut post = (shard == Shard::ALL).then(|| Post::new(&plan, layout, &dir));
        if let Some(opened) = open_results(&dir, &given, shard, &manifest, &mut post, args.out.is_none(), args.quiet)? {
            found = Some((dir, opened, post));
            break;
        }
    }
    let Some((dir, opened, post)) = found else {
        bail!("no free results folder results/{}-N; choose --out", plan.file.name)
    };
    let len = range.end - range.start;
    let start = range.start + opened.done;
    reading.store(false, Ordering::SeqCst);
    errln!(
        "sweep {}: {} ({} x {}, {}), {}{}; results in {}",
        plan.file.name,
        rideopt::report::check::count(plan.total(), "case"),
        rideopt::report::check::count(plan.scenarios.len() as u64, "scenario"),
        rideopt::report::check::count(plan.designs, "design"),
        manifest.method.name(),
        if shard == Shard::ALL {
            "whole plan".to_string()
        } else {
            format!("shard {}/{} = {}", shard.index, shard.count, cases_text(&range))
        },
        if opened.done > 0 { format!(", resuming after {} finished cases", opened.done) } else { String::new() },
        dir.display()
    );

    if plan.file.method == Method::Sobol && !plan.designs.is_power_of_two() {
        errln!("note: {} Sobol points is not a power of two; 2^k points are balanced best", plan.designs);
    }
    let t0 = std::time::Instant::now();
    let pb = progress_bar(len, args.quiet, "sweep");
    pb.set_position(opened.done);
    let (target, cases_path) = match &output {
        Output::Csv(_) => {
            let path = dir.join("cases.csv");
            let file = OpenOptions::new()
                .append(true)
                .open(&path)
                .with_context(|| format!("cannot open {}", path.display()))?;
            (Target::Csv { file, path: path.clone() }, path)
        }
        Output::Parquet(encoder) => {
            let parts = PartsDir::new(&dir, encoder);
            let path = parts.dir().to_path_buf();
            (Target::Parquet(parts), path)
        }
    };
    let sink = CasesSink { target, post, cpu: Some(Duration::ZERO) };
    let progress = Bar { pb: &pb, plan: &plan };
    let run = rideopt::sweep::run(&plan, &output, start..range.end, args.batch_rows, &pool, sink, &progress, &stop)?;
    let elapsed = t0.elapsed().as_secs_f64();
    let (next, interrupted, sink) = (run.next, run.interrupted, run.sink);
    let times = WriterTime {
        elapsed,
        waited: run.waited.as_secs_f64(),
        writing: run.writing.as_secs_f64(),
        cpu: sink.cpu.map(|c| c.as_secs_f64()),
    };
    let writer_note = writer_note(&times, (next - start).div_ceil(args.batch_rows), args.batch_rows);
    if let Target::Parquet(parts) = &sink.target {
        parts.sync()?;
    }
    let post = sink.post;
    pb.finish_and_clear();
    if let Some(n) = writer_note {
        errln!("{n}");
    }
    let done = next - range.start;
    manifest.completed_cases = done;
    if interrupted {
        manifest.status = RunStatus::Interrupted;
        write_manifest(&dir, &manifest)?;
        errln!(
            "interrupted: {done} of {len} cases written to {}; to resume run:\n  {}",
            cases_path.display(),
            resume_hint(args, &dir)
        );
        return Ok(SweepOutcome::Interrupted);
    }
    if opened.done == len {
        errln!("nothing to do: all {len} cases were already in {} (post-processing rewritten)", cases_path.display());
    } else {
        errln!(
            "{} computed and written in {:.2} s; all {len} in {}",
            rideopt::report::check::count(done - opened.done, "case"),
            t0.elapsed().as_secs_f64(),
            cases_path.display()
        );
    }
    // The manifest's "complete" is the folder's completion marker: written last.
    if let Some(post) = post {
        // On the run's pool: the baselines of the Pareto plots are evaluated in parallel.
        pool.install(|| post.finish())?;
        manifest.status = RunStatus::Complete;
        write_manifest(&dir, &manifest)?;
    } else {
        manifest.status = RunStatus::Complete;
        write_manifest(&dir, &manifest)?;
        errln!(
            "shard {}/{} done; when every shard is done: rideopt merge <all shard folders>",
            shard.index,
            shard.count
        );
    }
    Ok(SweepOutcome::Complete)
}
