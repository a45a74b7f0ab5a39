//! `rideopt merge`: joins the results folders of a sharded sweep (any order, each checked
//! complete and of the same plan, [`rideopt::sweep::merge::shard_order`]) into one folder, in
//! either format: cases.csv rows concatenated under a temporary name and renamed, or the Parquet
//! parts linked ([`super::sweep_parquet::merge`]); the post-processing is fed the rows as a sweep
//! feeds it, and the manifest, written last, marks the folder complete.

use super::output::{self, errln, write_file};
use super::sweep::{load_plan, manifest_path, read_manifest, scan_file, write_manifest, Post};
use super::sweep_parquet;
use super::{progress_bar, progress_bytes};
use anyhow::{bail, Context};
use clap::Args;
use indicatif::ProgressBar;
use rideopt::sweep::rows::{CasesFormat, Manifest, RowScan, RunStatus};
use rideopt::sweep::{Layout, Plan, Shard};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `rideopt merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders of one sweep (any order), e.g. results/NAME/shard-*.
    #[arg(required = true, value_name = "DIR")]
    pub dirs: Vec<PathBuf>,
    /// Folder for the merged sweep (default results/<name>); must not hold a sweep yet.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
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
    let (plan, text) = load_plan(&shards[0].0.join("plan.toml"))?;
    if plan.hash() != shards[0].1.plan_hash {
        bail!(
            "the plan saved in {} no longer resolves to the same plan hash (a train or track file it names changed)",
            shards[0].0.display()
        );
    }
    // The default folder is the first of results/<name>, results/<name>-2, … that holds no
    // sweep and is not in use (the rule of every command).
    let candidates: Box<dyn Iterator<Item = PathBuf>> = match &args.out {
        Some(d) => Box::new(std::iter::once(d.clone())),
        None => Box::new(output::candidates(&PathBuf::from("results").join(&plan.file.name)).take(10_000)),
    };
    let mut found = None;
    for d in candidates {
        if args.out.is_none() && holds_sweep(&d) {
            continue;
        }
        let created = output::make_dir(&d)?;
        match output::lock(&d) {
            Err(e) if args.out.is_none() && output::is_busy(&e) => {
                errln!("note: {} is in use by another run; trying the next name", d.display());
            }
            Err(e) => return Err(e),
            Ok(_) if args.out.is_none() && holds_sweep(&d) => {}
            Ok((lock, existed)) => {
                found = Some((d, lock, existed, created));
                break;
            }
        }
    }
    let Some((dir, _lock, existed, created)) = found else {
        bail!("no free results folder results/{}-N; choose --out", plan.file.name)
    };
    let merged = merge_into(&dir, existed, &shards, &plan, &text, args.quiet);
    // A folder this merge made and left empty (a shard refused) is removed again; one it wrote
    // into (a full disk) keeps its lock file, which marks an incomplete merge that the same
    // command, rerun, writes again (without it the rerun refused the merge's own files).
    if merged.is_err() && created && output::contents(&dir).is_ok_and(|n| n.is_empty()) {
        let _ = std::fs::remove_file(dir.join(output::LOCK));
        let _ = std::fs::remove_dir(&dir);
    }
    merged
}

/// Merges `shards` into `dir` (locked by the caller; `existed`: its lock was there before).
fn merge_into(
    dir: &Path,
    existed: bool,
    shards: &[(PathBuf, Manifest)],
    plan: &Plan,
    text: &str,
    quiet: bool,
) -> anyhow::Result<()> {
    let total = shards[0].1.total_cases;
    if holds_sweep(dir) {
        bail!("{} already holds a sweep; choose another --out", dir.display());
    }
    // Anything but what a merge writes (a killed merge leaves its lock and some of these) and
    // the shard folders a sharded sweep puts beside them (results/<name>/shard-I-of-N) is
    // another run's or the user's: refused, never replaced.
    let names = output::contents(dir)?;
    let merge_writes = |n: &str| {
        matches!(n, "cases.csv" | "cases" | "plan.toml" | "best.csv" | "pareto.csv" | "sensitivity.csv")
            || n == sweep_parquet::MERGE_PARTIAL
            || n.ends_with(".svg")
    };
    let shard_dir = |n: &str| n.starts_with("shard-") && dir.join(n).is_dir();
    let foreign: Vec<String> = names.iter().filter(|n| !merge_writes(n) && !shard_dir(n)).cloned().collect();
    let files: Vec<String> = names.iter().filter(|n| !shard_dir(n)).cloned().collect();
    if !foreign.is_empty() || (!existed && !files.is_empty()) {
        output::unlock_refused(dir, existed);
        let what = if foreign.is_empty() { files } else { foreign };
        bail!(
            "output folder {} exists and holds files that are not an earlier merge's ({}); choose another --out",
            dir.display(),
            output::list_some(&what)
        );
    }
    if existed {
        errln!("note: {} holds an incomplete earlier merge (no manifest); writing into it again", dir.display());
    }
    output::remove_temporaries(dir);
    let layout = manifest_layout(&shards[0].1, plan)?;
    let format = shards[0].1.cases_format;
    let mut post = Post::new(plan, &layout, dir);
    let merged = match format {
        CasesFormat::Csv => {
            let size = shards.iter().map(|(d, _)| std::fs::metadata(d.join("cases.csv")).map_or(0, |m| m.len())).sum();
            let pb = progress_bytes(size, quiet, "merge");
            let merged = merge_csv(shards, plan, &layout, dir, &mut post, &pb)?;
            pb.finish_and_clear();
            merged
        }
        CasesFormat::Parquet => {
            let pb = progress_bar(total, quiet, "merge");
            let merged = sweep_parquet::merge(shards, plan, &layout, dir, &mut |o| post.add(o), &pb)?;
            pb.finish_and_clear();
            merged
        }
    };
    if !dir.join("plan.toml").exists() {
        write_file(&dir.join("plan.toml"), text.as_bytes())?;
    }
    errln!(
        "{} merged: {}, each once, in {}",
        rideopt::report::check::count(shards.len() as u64, "folder"),
        rideopt::report::check::count(total, "case"),
        merged.display()
    );
    post.finish()?;
    // The manifest, written last, marks the merged folder complete.
    let mut manifest = Manifest::new(plan, Shard::ALL, &layout, format);
    manifest.status = RunStatus::Complete;
    manifest.completed_cases = total;
    write_manifest(dir, &manifest)
}

/// A manifest marks a sweep (running, or done); cases.csv alone is a merge that was killed.
fn holds_sweep(d: &Path) -> bool {
    manifest_path(d).exists()
}

/// The layout of a manifest's columns (checked against the plan).
fn manifest_layout(manifest: &Manifest, plan: &Plan) -> anyhow::Result<Layout> {
    let names: Vec<&str> = manifest.columns.iter().map(String::as_str).collect();
    let (layout, _) = Layout::select(&plan.params(), &names, &[])?;
    if layout.names() != manifest.columns {
        bail!("the manifest's columns {} are not those of this plan", manifest.columns.join(","));
    }
    Ok(layout)
}

/// Joins the shards' cases.csv files (each checked complete) into `dir`/cases.csv (written
/// under a temporary name, renamed when complete), feeding the rows to the post-processing;
/// returns the file's path.
fn merge_csv(
    shards: &[(PathBuf, Manifest)],
    plan: &Plan,
    layout: &Layout,
    dir: &Path,
    post: &mut Post,
    pb: &ProgressBar,
) -> anyhow::Result<PathBuf> {
    let hdr = layout.header();
    let cases = dir.join("cases.csv");
    let tmp = output::temp_path(&cases).expect("a file name");
    let result = (|| -> anyhow::Result<()> {
        let io = |e: std::io::Error| anyhow::Error::new(e).context(format!("cannot write {}", cases.display()));
        let mut out = std::io::BufWriter::with_capacity(
            1 << 20,
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?,
        );
        out.write_all(format!("{hdr}\n").as_bytes()).map_err(io)?;
        for (d, m) in shards {
            let path = d.join("cases.csv");
            let scan = RowScan::for_plan(&path.display().to_string(), plan, layout, m.cases[0]..m.cases[1]);
            let mut on_row = |line: &str| -> anyhow::Result<()> {
                out.write_all(line.as_bytes()).map_err(io)?;
                out.write_all(b"\n").map_err(io)?;
                post.row(line)
            };
            scan_file(&path, scan, &mut on_row, pb)?.finish_complete()?;
        }
        let f = out.into_inner().map_err(|e| io(e.into_error()))?;
        f.sync_all().map_err(io)?;
        std::fs::rename(&tmp, &cases).map_err(io)
    })();
    if let Err(e) = result {
        std::fs::remove_file(&tmp).ok();
        return Err(e);
    }
    Ok(cases)
}
