//! `rideopt sweep` and `rideopt merge`: the file side of sweeps. The plan,
//! the case enumeration, row formatting, the resume scan and the post-processing live in
//! `rideopt::sweep`, and so does the pipeline ([`rideopt::sweep::run`]: batches on a rayon pool
//! of `--jobs` threads while a writer thread hands the previous batch to a sink); this file
//! opens, locks and repairs the results folder, is the sink (append to cases.csv, flush and
//! `sync_data` per batch, so at most three batches are in memory), handles Ctrl-C (the
//! in-flight batch is finished and written, then the command says how to resume and returns
//! [`SweepOutcome::Interrupted`]), shows the progress bar and writes the post-processing files.

use super::{progress_bar, read_file, write_atomic};
use anyhow::{bail, Context};
use clap::Args;
use rideopt::config::Train;
use rideopt::excitation::spectrum::TrackSpectrum;
use rideopt::report::analysis::scenario_warnings;
use rideopt::report::sweep::{
    heatmap_name, heatmap_svg, pareto_svg, speed_heatmap_name, speed_heatmap_svg, write_best_csv, write_pareto_csv,
};
use rideopt::sweep::post::{Outcome, PostProcessor, ScenarioSummary};
use rideopt::sweep::rows::{BatchPart, Manifest, PreparedScenario, RowScan, RunStatus};
use rideopt::sweep::{Plan, Resolver, Shard};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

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
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run only shard I of N: the contiguous block of case ids [(I-1)T/N, IT/N) (e.g. one
    /// Slurm array task each; join the folders with `rideopt merge`).
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Rows per batch; each batch is written, flushed and synced as a unit.
    #[arg(long, value_name = "N", default_value_t = 10_000)]
    pub batch_rows: u64,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Arguments of `rideopt merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders of one sweep (any order), e.g. results/NAME/shard-*.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Folder for the merged cases.csv (default results/<name>); must not hold a sweep yet.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Resolves plan entries that are files, relative to the plan's folder.
fn load_plan(path: &Path) -> anyhow::Result<(Plan, String)> {
    let text = read_file(path)?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let locate = move |name: &str| -> PathBuf {
        let p = PathBuf::from(name);
        if p.is_absolute() || p.exists() {
            p
        } else {
            base.join(p)
        }
    };
    let locate2 = locate.clone();
    let read = |p: &Path| {
        std::fs::read_to_string(p).map_err(|e| rideopt::Error::Unsupported(format!("cannot read {}: {e}", p.display())))
    };
    let train = move |name: &str| -> rideopt::Result<Train> {
        let p = locate(name);
        Train::from_toml_str(&read(&p)?, &p.display().to_string())
    };
    let track = move |name: &str| -> rideopt::Result<TrackSpectrum> {
        let p = locate2(name);
        TrackSpectrum::from_csv_str(&read(&p)?, &p.display().to_string())
    };
    let plan = Plan::from_toml_str_with(&text, &path.display().to_string(), &Resolver { train: &train, track: &track })
        .with_context(|| format!("plan {}", path.display()))?;
    Ok((plan, text))
}

/// What the results folder holds before this run.
struct Opened {
    /// Rows already done (the first `done` ids of the shard).
    done: u64,
    /// The folder's lock, held while this process runs.
    _lock: File,
}

/// One run per folder: an advisory lock held until this process ends, so a requeued job whose
/// previous copy still runs is refused instead of interleaving rows (and the torn-line repair
/// never cuts a file another process is appending to).
fn lock_dir(dir: &Path) -> anyhow::Result<File> {
    let p = dir.join(".lock");
    let f = File::create(&p).with_context(|| format!("cannot create {}", p.display()))?;
    if f.try_lock().is_err() {
        bail!("another rideopt sweep is running in {} (its lock {} is held)", dir.display(), p.display());
    }
    Ok(f)
}

fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("manifest.json")
}

fn write_manifest(dir: &Path, m: &Manifest) -> anyhow::Result<()> {
    let mut text = serde_json::to_string_pretty(m)?;
    text.push('\n');
    write_atomic(&manifest_path(dir), text.as_bytes())
}

fn read_manifest(dir: &Path) -> anyhow::Result<Manifest> {
    let p = manifest_path(dir);
    let text = read_file(&p)?;
    serde_json::from_str(&text).with_context(|| format!("{} is not a rideopt sweep manifest", p.display()))
}

/// Scans `path` with `scan`, line by line (memory flat); `on_row` sees each accepted row
/// (without its line break).
fn scan_file(
    path: &Path,
    mut scan: RowScan,
    on_row: &mut dyn FnMut(&str) -> anyhow::Result<()>,
) -> anyhow::Result<RowScan> {
    let f = File::open(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut r = BufReader::with_capacity(1 << 20, f);
    let mut line = Vec::with_capacity(1024);
    loop {
        line.clear();
        let n = r.read_until(b'\n', &mut line).with_context(|| format!("cannot read {}", path.display()))?;
        if n == 0 {
            break;
        }
        let before = scan.rows;
        scan.feed(&line)?;
        if scan.rows > before {
            on_row(std::str::from_utf8(&line[..line.len() - 1]).context("cases.csv is not UTF-8")?)?;
        }
    }
    Ok(scan)
}

/// The post-processing of a whole sweep, fed in case order (rows read back from cases.csv or
/// outcomes from the workers); each scenario's heat map is written when its last case is seen.
struct Post<'a> {
    plan: &'a Plan,
    dir: PathBuf,
    pp: PostProcessor<'a>,
    summaries: Vec<ScenarioSummary>,
}

impl<'a> Post<'a> {
    fn new(plan: &'a Plan, dir: &Path) -> Self {
        Post { plan, dir: dir.to_path_buf(), pp: PostProcessor::new(plan), summaries: Vec::new() }
    }

    fn keep(&mut self, done: Option<ScenarioSummary>) -> anyhow::Result<()> {
        if let Some(mut s) = done {
            if let Some(h) = s.heat.take() {
                let svg = heatmap_svg(self.plan, &s, &h)?;
                write_atomic(&self.dir.join(heatmap_name(self.plan, s.scenario)), svg.as_bytes())?;
            }
            self.summaries.push(s);
        }
        Ok(())
    }

    fn row(&mut self, line: &str) -> anyhow::Result<()> {
        let done = self.pp.feed(line)?;
        self.keep(done)
    }

    fn add(&mut self, o: &Outcome) -> anyhow::Result<()> {
        let done = self.pp.add(o);
        self.keep(done)
    }

    /// Writes best.csv, pareto.csv and pareto.svg.
    fn finish(mut self) -> anyhow::Result<()> {
        let speed_heat = self.pp.take_speed_heat();
        let last = std::mem::replace(&mut self.pp, PostProcessor::new(self.plan)).finish();
        self.keep(last)?;
        let (plan, dir, summaries) = (self.plan, &self.dir, &self.summaries);
        if let Some(h) = &speed_heat {
            write_atomic(&dir.join(speed_heatmap_name(plan)), speed_heatmap_svg(plan, h)?.as_bytes())?;
        }
        let mut buf = Vec::new();
        write_best_csv(&mut buf, plan, summaries)?;
        write_atomic(&dir.join("best.csv"), &buf)?;
        buf.clear();
        write_pareto_csv(&mut buf, plan, summaries)?;
        write_atomic(&dir.join("pareto.csv"), &buf)?;
        write_atomic(&dir.join("pareto.svg"), pareto_svg(plan, summaries)?.as_bytes())?;
        let failed: u64 = summaries.iter().map(|s| s.failed).sum();
        if failed > 0 {
            eprintln!("warning: {failed} cases failed (see their status in cases.csv)");
        }
        eprintln!(
            "best.csv, pareto.csv, pareto.svg{} written to {}",
            if plan.is_two_variable_grid() {
                " and heat maps"
            } else if speed_heat.is_some() {
                " and the heat map over speed"
            } else {
                ""
            },
            dir.display()
        );
        Ok(())
    }
}

/// Creates the folder, or checks and repairs an existing one for resuming.
fn open_results(
    dir: &Path,
    plan: &Plan,
    shard: Shard,
    plan_text: &str,
    manifest: &Manifest,
    post: &mut Option<Post>,
) -> anyhow::Result<Opened> {
    let cases = dir.join("cases.csv");
    let hdr = plan.layout().header();
    if manifest_path(dir).exists() {
        let old = read_manifest(dir)?;
        let lock = lock_dir(dir)?;
        if let Some(why) = old.mismatch(manifest) {
            bail!(
                "{why}; refusing to mix results in {}. Use another --out, or restore the plan this folder was started with (saved as {})",
                dir.display(),
                dir.join("plan.toml").display()
            );
        }
        if !cases.exists() {
            File::create(&cases).with_context(|| format!("cannot create {}", cases.display()))?;
        }
        let range = shard.range(plan.total());
        let mut on_row = |line: &str| match post.as_mut() {
            Some(p) => p.row(line),
            None => Ok(()),
        };
        let res = scan_file(&cases, RowScan::new(&cases.display().to_string(), &hdr, range), &mut on_row)?.finish();
        let f =
            OpenOptions::new().write(true).open(&cases).with_context(|| format!("cannot open {}", cases.display()))?;
        if let Some(t) = &res.torn {
            eprintln!("note: {}: cut off {t}; those cases run again", cases.display());
        }
        if !res.header_ok {
            f.set_len(0)?;
            let mut f = f;
            f.write_all(format!("{hdr}\n").as_bytes())?;
            f.sync_data()?;
        } else if res.torn.is_some() {
            f.set_len(res.valid_bytes)?;
            f.sync_data()?;
        }
        return Ok(Opened { done: res.rows, _lock: lock });
    }
    if dir.exists() && std::fs::read_dir(dir).map(|mut d| d.next().is_some()).unwrap_or(false) {
        bail!("output folder {} exists, is not empty and holds no sweep manifest; choose another --out", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let lock = lock_dir(dir)?;
    write_atomic(&dir.join("plan.toml"), plan_text.as_bytes())?;
    write_manifest(dir, manifest)?;
    let mut f = File::create(&cases).with_context(|| format!("cannot create {}", cases.display()))?;
    f.write_all(format!("{hdr}\n").as_bytes())?;
    f.sync_data()?;
    Ok(Opened { done: 0, _lock: lock })
}

/// The resume command to print.
fn resume_hint(args: &SweepArgs, dir: &Path) -> String {
    let mut s = format!("rideopt sweep {} --out {}", args.plan.display(), dir.display());
    if let Some(sh) = &args.shard {
        s.push_str(&format!(" --shard {sh}"));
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

/// The sweep's sink: appends each batch to cases.csv, flushes and `sync_data`s it (a batch is
/// on disk before the next is written), then feeds its outcomes to the post-processing (in id
/// order, on the writer thread, off the workers' critical path).
struct CasesFile<'a> {
    file: File,
    path: PathBuf,
    post: Option<Post<'a>>,
}

impl rideopt::sweep::Sink for CasesFile<'_> {
    type Error = anyhow::Error;
    fn write(&mut self, batch: &[BatchPart]) -> anyhow::Result<()> {
        for part in batch {
            self.file
                .write_all(part.rows.as_bytes())
                .with_context(|| format!("cannot write {}", self.path.display()))?;
        }
        self.file.flush()?;
        self.file.sync_data().with_context(|| format!("cannot sync {}", self.path.display()))?;
        if let Some(p) = self.post.as_mut() {
            for o in batch.iter().flat_map(|part| &part.outcomes) {
                p.add(o)?;
            }
        }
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
                eprintln!("warning: scenario {s} could not be prepared ({e}); its cases are recorded as failed")
            }),
            Ok(sc) => {
                for w in scenario_warnings(sc).iter().filter(|w| !w.contains("wheelset mass")) {
                    self.pb.suspend(|| {
                        eprintln!(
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

/// Runs `rideopt sweep`.
pub fn run_sweep(args: &SweepArgs) -> anyhow::Result<SweepOutcome> {
    let (plan, text) = load_plan(&args.plan)?;
    for n in &plan.notes {
        eprintln!("{n}");
    }
    let shard = match &args.shard {
        Some(s) => Shard::parse(s)?,
        None => Shard::ALL,
    };
    if args.batch_rows == 0 {
        bail!("--batch-rows = 0 is not allowed: at least 1");
    }
    if args.jobs == Some(0) {
        bail!("--jobs = 0 is not allowed: at least 1 thread");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .context("cannot start the worker threads")?;
    let dir = match &args.out {
        Some(d) => d.clone(),
        None if shard == Shard::ALL => PathBuf::from("results").join(&plan.file.name),
        None => PathBuf::from("results").join(&plan.file.name).join(format!("shard-{}", shard.label())),
    };
    let mut manifest = Manifest::new(&plan, shard);
    // Shards are post-processed by `rideopt merge`.
    let mut post = (shard == Shard::ALL).then(|| Post::new(&plan, &dir));
    let opened = open_results(&dir, &plan, shard, &text, &manifest, &mut post)?;
    let range = shard.range(plan.total());
    let len = range.end - range.start;
    let start = range.start + opened.done;
    eprintln!(
        "sweep {}: {} cases ({} scenarios x {} designs, {}), {}{}; results in {}",
        plan.file.name,
        plan.total(),
        plan.scenarios.len(),
        plan.designs,
        manifest.method.name(),
        if shard == Shard::ALL {
            "whole plan".to_string()
        } else {
            format!("shard {}/{} = cases {}..{}", shard.index, shard.count, range.start, range.end)
        },
        if opened.done > 0 { format!(", resuming after {} finished cases", opened.done) } else { String::new() },
        dir.display()
    );

    if plan.file.method == rideopt::sweep::Method::Sobol && !plan.designs.is_power_of_two() {
        eprintln!("note: {} Sobol points is not a power of two; 2^k points are balanced best", plan.designs);
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        let presses = AtomicUsize::new(0);
        // A second Ctrl-C stops at once (the resume repairs a torn last line).
        let _ = ctrlc::set_handler(move || {
            if presses.fetch_add(1, Ordering::SeqCst) > 0 {
                eprintln!("\nstopped immediately; rerun the same command to resume");
                super::exit_interrupted();
            }
            stop.store(true, Ordering::SeqCst);
            eprintln!("\nCtrl-C: finishing the current batch (Ctrl-C again to stop at once)");
        });
    }

    let t0 = std::time::Instant::now();
    let pb = progress_bar(len, args.quiet, "sweep");
    pb.set_position(opened.done);
    let cases_path = dir.join("cases.csv");
    let file = OpenOptions::new()
        .append(true)
        .open(&cases_path)
        .with_context(|| format!("cannot open {}", cases_path.display()))?;
    let sink = CasesFile { file, path: cases_path.clone(), post };
    let progress = Bar { pb: &pb, plan: &plan };
    let run = rideopt::sweep::run(&plan, start..range.end, args.batch_rows, &pool, sink, &progress, &stop)?;
    let (next, interrupted, post) = (run.next, run.interrupted, run.sink.post);
    pb.finish_and_clear();
    let done = next - range.start;
    manifest.completed_cases = done;
    if interrupted {
        manifest.status = RunStatus::Interrupted;
        write_manifest(&dir, &manifest)?;
        eprintln!(
            "interrupted: {done} of {len} cases written to {}; to resume run:\n  {}",
            cases_path.display(),
            resume_hint(args, &dir)
        );
        return Ok(SweepOutcome::Interrupted);
    }
    manifest.status = RunStatus::Complete;
    write_manifest(&dir, &manifest)?;
    if opened.done == len {
        eprintln!(
            "nothing to do: all {len} cases were already in {} (post-processing rewritten)",
            cases_path.display()
        );
    }
    eprintln!(
        "{} cases computed and written in {:.2} s; all {len} in {}",
        done - opened.done,
        t0.elapsed().as_secs_f64(),
        cases_path.display()
    );
    if let Some(post) = post {
        post.finish()?;
    } else {
        eprintln!(
            "shard {}/{} done; when every shard is done: rideopt merge <all shard folders>",
            shard.index, shard.count
        );
    }
    Ok(SweepOutcome::Complete)
}

/// Runs `rideopt merge`.
pub fn run_merge(args: &MergeArgs) -> anyhow::Result<()> {
    let mut shards: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in &args.dirs {
        let m = read_manifest(d).with_context(|| format!("{} is not a sweep results folder", d.display()))?;
        shards.push((d.clone(), m));
    }
    let named: Vec<(String, Manifest)> = shards.iter().map(|(d, m)| (d.display().to_string(), m.clone())).collect();
    let order = rideopt::sweep::merge::shard_order(&named)?;
    let shards: Vec<(PathBuf, Manifest)> = order.into_iter().map(|i| shards[i].clone()).collect();
    let total = shards[0].1.total_cases;
    let (plan, text) = load_plan(&shards[0].0.join("plan.toml"))?;
    if plan.hash() != shards[0].1.plan_hash {
        bail!(
            "the plan saved in {} no longer resolves to the same plan hash (a train or track file it names changed)",
            shards[0].0.display()
        );
    }
    let dir = args.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&plan.file.name));
    if manifest_path(&dir).exists() || dir.join("cases.csv").exists() {
        bail!("{} already holds a sweep; choose another --out", dir.display());
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let hdr = plan.layout().header();
    let tmp = dir.join("cases.csv.partial");
    let mut post = Post::new(&plan, &dir);
    let result = (|| -> anyhow::Result<()> {
        let mut out = std::io::BufWriter::with_capacity(
            1 << 20,
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?,
        );
        out.write_all(format!("{hdr}\n").as_bytes())?;
        for (d, m) in &shards {
            let path = d.join("cases.csv");
            let scan = RowScan::new(&path.display().to_string(), &hdr, m.cases[0]..m.cases[1]);
            let mut on_row = |line: &str| -> anyhow::Result<()> {
                out.write_all(line.as_bytes())?;
                out.write_all(b"\n")?;
                post.row(line)
            };
            scan_file(&path, scan, &mut on_row)?.finish_complete()?;
        }
        let f = out.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        Ok(())
    })();
    if let Err(e) = result {
        std::fs::remove_file(&tmp).ok();
        return Err(e);
    }
    std::fs::rename(&tmp, dir.join("cases.csv"))?;
    if !dir.join("plan.toml").exists() {
        write_atomic(&dir.join("plan.toml"), text.as_bytes())?;
    }
    let mut manifest = Manifest::new(&plan, Shard::ALL);
    manifest.status = RunStatus::Complete;
    manifest.completed_cases = total;
    write_manifest(&dir, &manifest)?;
    eprintln!("{} folders merged: {total} cases, each once, in {}", shards.len(), dir.join("cases.csv").display());
    post.finish()
}
