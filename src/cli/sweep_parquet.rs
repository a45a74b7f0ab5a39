//! The file side of a Parquet sweep (`rideopt sweep --format parquet`): the dataset folder
//! `cases/` of part files (one per batch, written under a hidden temporary name, `sync_data`ed,
//! then renamed, so a kill leaves only whole parts), its resume (temporary files removed, every
//! complete part's footer checked, their rows fed to the post-processing; the run goes on after
//! the last complete part) and `rideopt merge` of Parquet shards (each part checked and linked
//! or copied into the merged folder). The parts' bytes are made by `rideopt::sweep::dataset`.

use super::output::errln;
use anyhow::{bail, Context};
use indicatif::ProgressBar;
use rideopt::sweep::dataset::{
    outcome_columns, outcomes, part_name, read_part, scan_listing, temp_name, Listing, Part, PartEncoder, DATASET_DIR,
};
use rideopt::sweep::post::Outcome;
use rideopt::sweep::rows::Manifest;
use rideopt::sweep::run::Batch;
use rideopt::sweep::{Layout, Plan};
use rideopt::util::cases_text;
use std::fs::File;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Where the rows read back go: the post-processing's `add`.
pub type OnOutcome<'a> = &'a mut dyn FnMut(&Outcome) -> anyhow::Result<()>;

/// Creates the empty dataset folder of a new results folder.
pub fn create(dir: &Path) -> anyhow::Result<()> {
    let cases = dir.join(DATASET_DIR);
    std::fs::create_dir_all(&cases).with_context(|| format!("cannot create {}", cases.display()))
}

/// The file names in a folder.
fn names(dir: &Path) -> anyhow::Result<Vec<String>> {
    let mut v = Vec::new();
    for e in std::fs::read_dir(dir).with_context(|| format!("cannot read {}", dir.display()))? {
        let e = e.with_context(|| format!("cannot read {}", dir.display()))?;
        v.push(e.file_name().to_string_lossy().into_owned());
    }
    Ok(v)
}

/// Reads part `name` of `cases` (its footer, and the columns `read`) and checks that it holds
/// the ids its name says, of this plan, in these columns.
fn checked_part(
    cases: &Path,
    name: &str,
    ids: &Range<u64>,
    plan: &Plan,
    layout: &Layout,
    read: &[String],
) -> anyhow::Result<Part> {
    let path = cases.join(name);
    let f = File::open(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let part = read_part(f, Some(read), &path.display().to_string())?;
    let whose = format!("{} (written by {})", path.display(), part.tool);
    if part.plan_hash != plan.hash() {
        bail!("{whose} holds rows of another plan (plan hash {}, this plan {})", part.plan_hash, plan.hash());
    }
    if part.columns != layout.names() {
        bail!("{whose} has the columns {}, not {}", part.columns.join(","), layout.header());
    }
    if part.cases != *ids {
        bail!("{whose} holds {} but is named for {}", cases_text(&part.cases), cases_text(ids));
    }
    Ok(part)
}

/// The complete parts of `cases` for the ids `range` (temporary files listed, not removed).
fn listing(cases: &Path, range: &Range<u64>) -> anyhow::Result<Listing> {
    Ok(scan_listing(&names(cases)?, range, &cases.display().to_string())?)
}

/// The columns to read of each part: those the post-processing needs, or none.
fn to_read(plan: &Plan, layout: &Layout, post: bool) -> Vec<String> {
    if post {
        outcome_columns(plan, layout)
    } else {
        Vec::new()
    }
}

/// Checks and repairs the dataset folder of `dir` for resuming the ids `range`: removes the
/// temporary files a killed run left, checks every complete part and feeds its rows to the
/// post-processing. Returns the cases done (the complete parts cover `range.start ..
/// range.start + done`).
pub fn resume(
    dir: &Path,
    plan: &Plan,
    layout: &Layout,
    range: Range<u64>,
    mut post: Option<OnOutcome>,
    pb: &ProgressBar,
) -> anyhow::Result<u64> {
    let cases = dir.join(DATASET_DIR);
    create(dir)?;
    let l = listing(&cases, &range)?;
    for t in &l.temporary {
        let p = cases.join(t);
        std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
        errln!("note: {}: removed {t}, a part cut off before it was complete; its cases run again", cases.display());
    }
    let read = to_read(plan, layout, post.is_some());
    pb.set_length(l.done - range.start);
    for (name, ids) in &l.parts {
        let part = checked_part(&cases, name, ids, plan, layout, &read)?;
        if let Some(p) = post.as_mut() {
            for o in outcomes(plan, &part, name)? {
                p(&o)?;
            }
        }
        pb.inc(ids.end - ids.start);
    }
    Ok(l.done - range.start)
}

/// The sweep's Parquet target: one part file per batch in the dataset folder.
pub struct PartsDir<'a> {
    dir: PathBuf,
    encoder: &'a PartEncoder,
}

impl<'a> PartsDir<'a> {
    /// The dataset folder of results folder `dir`.
    pub fn new(dir: &Path, encoder: &'a PartEncoder) -> Self {
        PartsDir { dir: dir.join(DATASET_DIR), encoder }
    }

    /// The dataset folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Writes one batch as a part: under its temporary name, synced, then renamed.
    pub fn write(&mut self, batch: &Batch) -> anyhow::Result<()> {
        let columns = batch.encoded.as_ref().map_err(Clone::clone)?;
        let (tmp, done) = (self.dir.join(temp_name(&batch.ids)), self.dir.join(part_name(&batch.ids)));
        let f = File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        // Unbuffered: the column chunks go from their buffers to the file.
        let f =
            self.encoder.write(f, columns, &batch.ids).with_context(|| format!("cannot write {}", tmp.display()))?;
        f.sync_data().with_context(|| format!("cannot sync {}", tmp.display()))?;
        std::fs::rename(&tmp, &done).with_context(|| format!("cannot rename {} to {}", tmp.display(), done.display()))
    }

    /// Makes the renames durable (one `fsync` of the folder at the end of a run).
    pub fn sync(&self) -> anyhow::Result<()> {
        File::open(&self.dir).and_then(|d| d.sync_all()).with_context(|| format!("cannot sync {}", self.dir.display()))
    }
}

/// The folder a Parquet merge links the parts into, renamed to `cases/` when every part is in
/// (a killed merge leaves it; the next merge into the folder removes it and starts again).
pub const MERGE_PARTIAL: &str = ".cases.partial";

/// Joins the dataset folders of `shards` (each checked complete, each part checked) into
/// `dir`/cases (hard links where the file system allows, copies otherwise), feeding the rows
/// to the post-processing; returns the merged folder.
pub fn merge(
    shards: &[(PathBuf, Manifest)],
    plan: &Plan,
    layout: &Layout,
    dir: &Path,
    post: OnOutcome,
    pb: &ProgressBar,
) -> anyhow::Result<PathBuf> {
    let tmp = dir.join(MERGE_PARTIAL);
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).with_context(|| format!("cannot remove {}", tmp.display()))?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    let read = to_read(plan, layout, true);
    let result = (|| -> anyhow::Result<()> {
        for (d, m) in shards {
            let cases = d.join(DATASET_DIR);
            let range = m.cases[0]..m.cases[1];
            let l = listing(&cases, &range)?;
            if l.done != range.end {
                bail!(
                    "{} holds {} of its {} cases ({} missing); resume this shard first (rerun its sweep command)",
                    cases.display(),
                    l.done - range.start,
                    range.end - range.start,
                    cases_text(&(l.done..range.end))
                );
            }
            for (name, ids) in &l.parts {
                let part = checked_part(&cases, name, ids, plan, layout, &read)?;
                for o in outcomes(plan, &part, name)? {
                    post(&o)?;
                }
                pb.inc(ids.end - ids.start);
                let (from, to) = (cases.join(name), tmp.join(name));
                if std::fs::hard_link(&from, &to).is_err() {
                    std::fs::copy(&from, &to)
                        .with_context(|| format!("cannot copy {} to {}", from.display(), to.display()))?;
                }
            }
        }
        Ok(())
    })();
    if let Err(e) = result {
        std::fs::remove_dir_all(&tmp).ok();
        return Err(e);
    }
    let done = dir.join(DATASET_DIR);
    if done.exists() {
        // A merge killed after its rename, before its manifest (the caller holds the lock).
        std::fs::remove_dir_all(&done).with_context(|| format!("cannot remove {}", done.display()))?;
    }
    std::fs::rename(&tmp, &done).with_context(|| format!("cannot rename {} to {}", tmp.display(), done.display()))?;
    Ok(done)
}
