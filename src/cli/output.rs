//! One output discipline for every command: how files and results folders are written, and
//! how stdout and stderr fail.
//!
//! * **Files** ([`write_file`]): a regular file (or a name that does not exist yet) is written
//!   to a temporary file of its own in the same folder (`.rideopt-tmp-PID-N-NAME`, unique per
//!   process and write) and renamed over the name, so a reader never sees half a file and two
//!   writers never share a temporary. A symbolic link is followed and its target replaced (the
//!   link stays); stdout and stderr (`/dev/stdout`, `/dev/fd/1`, …) go through the process's own
//!   streams; devices, FIFOs and sockets are written directly, never replaced by a regular file.
//!   Every error names the file.
//! * **Results folders** ([`OutDir`]): created with `create_dir` (never check-then-create), then
//!   locked ([`LOCK`], an advisory lock held until the process ends), so of two runs into one
//!   folder exactly one writes and the other is refused. A run writes [`COMPLETE`] after its
//!   last file; a folder with a lock file but no marker is an incomplete earlier run (killed,
//!   crashed, disk full) and a rerun writes into it again, with a note. Default folder names
//!   take the first free of `BASE`, `BASE-2`, `BASE-3`, … ([`candidates`]), each claimed by
//!   `create_dir`, so concurrent runs get distinct folders.
//! * **stdout and stderr** ([`outln!`], [`errln!`]): a broken pipe ends the program quietly with
//!   status 141 (128 + SIGPIPE, what a shell reports for `yes | head`); any other failure (a
//!   full disk) ends it with status 2 and a message when stderr still works. Never a panic.
//!   A stdout closed at start (`rideopt trains >&-`) is such a failure at the first write
//!   (`cannot write to stdout: Bad file descriptor`): Rust's runtime puts /dev/null on a
//!   closed descriptor 0-2 before `main`, which would swallow the results silently, so
//!   [`started`] records the descriptor's state before that (Linux).

use anyhow::{bail, Context};
use std::fs::{File, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// The lock file of a results folder, held while a run writes the folder (and left behind).
pub const LOCK: &str = ".lock";

/// The completion marker of a results folder, written after the run's last file.
pub const COMPLETE: &str = ".complete";

/// Prefix of temporary files; an incomplete folder's leftovers are removed on a rerun.
const TMP_PREFIX: &str = ".rideopt-tmp-";

/// Exit status after a broken pipe on stdout or stderr (128 + SIGPIPE).
pub const EXIT_BROKEN_PIPE: u8 = 141;

/// Numbers the temporary files of this process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// A failed write to stdout or stderr; [`exit_code`] maps it to the exit status.
#[derive(Debug)]
pub struct StreamError {
    /// "stdout" or "stderr".
    pub stream: &'static str,
    /// What the operating system said.
    pub error: io::Error,
}

impl std::fmt::Display for StreamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "cannot write to {}: {}", self.stream, self.error)
    }
}

impl std::error::Error for StreamError {}

/// Whether stdout was open when the process started, recorded before `main` (and before Rust's
/// runtime reopens a closed descriptor 0-2 on /dev/null, so that no file the program opens
/// takes its number: after that a closed stdout is indistinguishable from `> /dev/null`).
#[cfg(target_os = "linux")]
mod started {
    use std::sync::atomic::{AtomicBool, Ordering};

    static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

    extern "C" fn record() {
        // SAFETY: F_GETFD only reads the descriptor's flags; -1 (EBADF) when it is not open.
        let closed = unsafe { libc::fcntl(1, libc::F_GETFD) } == -1;
        STDOUT_CLOSED.store(closed, Ordering::Relaxed);
    }

    /// Run by the C runtime before `main` (an ELF constructor).
    #[used]
    #[link_section = ".init_array"]
    static RECORD: extern "C" fn() = record;

    /// True when descriptor 1 was closed at start.
    pub fn stdout_closed() -> bool {
        STDOUT_CLOSED.load(Ordering::Relaxed)
    }
}

#[cfg(not(target_os = "linux"))]
mod started {
    /// Not known on this platform (a closed stdout reads as /dev/null).
    pub fn stdout_closed() -> bool {
        false
    }
}

/// Ignores SIGXFSZ, so that a write past a file-size limit (`ulimit -f`) fails with EFBIG and
/// is reported like a full disk (the file named, exit code 2) instead of killing the process
/// with its temporary files left behind.
pub fn ignore_file_size_signal() {
    #[cfg(unix)]
    // SAFETY: sets the disposition of one signal to SIG_IGN; no handler runs.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
}

/// A [`StreamError`] (EBADF) when stdout was closed at start.
pub fn check_stdout() -> anyhow::Result<()> {
    if started::stdout_closed() {
        // EBADF is 9 on every Unix.
        return Err(StreamError { stream: "stdout", error: io::Error::from_raw_os_error(9) }.into());
    }
    Ok(())
}

/// The process's stdout, or a [`StreamError`] (EBADF) when it was closed at start.
fn stdout() -> anyhow::Result<io::StdoutLock<'static>> {
    check_stdout()?;
    Ok(io::stdout().lock())
}

/// Prints clap's `--help` or `--version` text (`e` with `!e.use_stderr()`) like any report: a
/// closed, full or broken stdout is a [`StreamError`] (clap itself ignores a failed write).
pub fn print_clap(e: &clap::Error) -> anyhow::Result<()> {
    check_stdout()?;
    e.print().map_err(|error| anyhow::Error::from(StreamError { stream: "stdout", error }))?;
    flush_stdout()
}

/// Writes to stdout; a failure is a [`StreamError`].
pub fn write_stdout(args: std::fmt::Arguments) -> anyhow::Result<()> {
    stdout()?.write_fmt(args).map_err(|error| StreamError { stream: "stdout", error }.into())
}

/// Writes raw bytes to stdout; a failure is a [`StreamError`].
pub fn out_bytes(bytes: &[u8]) -> anyhow::Result<()> {
    stdout()?.write_all(bytes).map_err(|error| StreamError { stream: "stdout", error }.into())
}

/// Flushes stdout (the last buffered line of a report); a failure is a [`StreamError`].
pub fn flush_stdout() -> anyhow::Result<()> {
    if started::stdout_closed() {
        // Nothing was written (the first write failed), so nothing to flush.
        return Ok(());
    }
    io::stdout().lock().flush().map_err(|error| StreamError { stream: "stdout", error }.into())
}

/// Writes to stderr (notes, warnings, errors). When stderr itself fails there is nowhere left
/// to report: the process ends at once, status 141 for a broken pipe and 2 otherwise.
pub fn write_stderr(args: std::fmt::Arguments) {
    if let Err(e) = io::stderr().lock().write_fmt(args) {
        std::process::exit(if e.kind() == io::ErrorKind::BrokenPipe { EXIT_BROKEN_PIPE.into() } else { 2 });
    }
}

/// `println!` to stdout through [`write_stdout`]: evaluates to `anyhow::Result<()>`.
macro_rules! outln {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(format_args!("{}\n", format_args!($($t)*))) };
}

/// `print!` to stdout through [`write_stdout`]: evaluates to `anyhow::Result<()>`.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::output::write_stdout(format_args!($($t)*)) };
}

/// `eprintln!` through [`write_stderr`] (never panics).
macro_rules! errln {
    ($($t:tt)*) => { $crate::cli::output::write_stderr(format_args!("{}\n", format_args!($($t)*))) };
}

pub(crate) use {errln, out, outln};

/// The exit status of a failed command: quietly 141 after a broken pipe on stdout, otherwise 2
/// with the error (one `error:` chain) on stderr.
pub fn exit_code(e: &anyhow::Error) -> std::process::ExitCode {
    if let Some(s) = e.chain().find_map(|c| c.downcast_ref::<StreamError>()) {
        if s.error.kind() == io::ErrorKind::BrokenPipe {
            return std::process::ExitCode::from(EXIT_BROKEN_PIPE);
        }
        errln!("error: {s}");
    } else {
        errln!("error: {e:#}");
    }
    std::process::ExitCode::from(2)
}

/// Which of the process's own streams a path names, if any.
fn std_stream(path: &Path) -> Option<&'static str> {
    match path.to_str()? {
        "/dev/stdout" | "/dev/fd/1" | "/proc/self/fd/1" => Some("stdout"),
        "/dev/stderr" | "/dev/fd/2" | "/proc/self/fd/2" => Some("stderr"),
        _ => None,
    }
}

/// Writes `bytes` to `path` as described in the module docs (replace a regular file through a
/// temporary of its own; follow links; write streams, devices and FIFOs directly).
pub fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    match std_stream(path) {
        Some("stdout") => return out_bytes(bytes),
        Some(_) => {
            return io::stderr().lock().write_all(bytes).with_context(|| format!("cannot write {}", path.display()))
        }
        None => {}
    }
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => bail!("cannot write {}: it is a folder", path.display()),
        Ok(m) if !m.is_file() => {
            let direct = || -> io::Result<()> {
                let mut f = OpenOptions::new().write(true).open(path)?;
                f.write_all(bytes)?;
                f.flush()
            };
            direct().with_context(|| format!("cannot write {}", path.display()))
        }
        Ok(_) => replace(&resolve_links(path)?, bytes, path),
        Err(e) if e.kind() == io::ErrorKind::NotFound => replace(&resolve_links(path)?, bytes, path),
        Err(e) => Err(e).with_context(|| format!("cannot write {}", path.display())),
    }
}

/// The file a chain of symbolic links ends at (the path itself when it is no link; a dangling
/// link's missing target).
fn resolve_links(path: &Path) -> anyhow::Result<PathBuf> {
    let mut p = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let target = std::fs::read_link(&p).with_context(|| format!("cannot write {}", path.display()))?;
                p = match p.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(p),
        }
    }
    bail!("cannot write {}: too many levels of symbolic links", path.display())
}

/// A temporary name of its own for writing `real` (same folder, unique per process and call);
/// `None` when `real` has no file name.
pub fn temp_path(real: &Path) -> Option<PathBuf> {
    let name = real.file_name()?;
    let dir = real.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    Some(dir.join(format!("{TMP_PREFIX}{}-{n}-{}", std::process::id(), name.to_string_lossy())))
}

/// Writes `real` through a temporary file of its own in the same folder, renamed over it;
/// `shown` is the name the user gave (for errors).
fn replace(real: &Path, bytes: &[u8], shown: &Path) -> anyhow::Result<()> {
    let tmp = temp_path(real).with_context(|| format!("cannot write {}: not a file name", shown.display()))?;
    let write = || -> io::Result<()> {
        let mut f = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_data()?;
        if let Ok(m) = std::fs::metadata(real) {
            f.set_permissions(m.permissions())?;
        }
        std::fs::rename(&tmp, real)
    };
    write().map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        anyhow::Error::new(e).context(format!("cannot write {}", shown.display()))
    })
}

/// Names of a default results folder: `base`, then `base-2`, `base-3`, …
pub fn candidates(base: &Path) -> impl Iterator<Item = PathBuf> {
    let stem = base.display().to_string();
    std::iter::once(base.to_path_buf()).chain((2..).map(move |i| PathBuf::from(format!("{stem}-{i}"))))
}

/// Creates `dir` (its parents as needed): true when this call created it, false when it
/// already was a folder.
pub fn make_dir(dir: &Path) -> anyhow::Result<bool> {
    let fail = || format!("cannot create output folder {}", dir.display());
    if let Some(parent) = dir.parent().filter(|p| !p.as_os_str().is_empty()) {
        // A file on the way (`--out afile/sub`) is named, not reported as "File exists".
        if let Some(file) = parent.ancestors().find(|a| !a.as_os_str().is_empty() && a.exists() && !a.is_dir()) {
            bail!("{}: {} is a file, not a folder; choose another --out", fail(), file.display());
        }
        std::fs::create_dir_all(parent).with_context(fail)?;
    }
    match std::fs::create_dir(dir) {
        Ok(()) => Ok(true),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(false),
        Err(e) if e.kind() == io::ErrorKind::AlreadyExists => {
            bail!("output folder {} exists and is not a folder; choose another --out", dir.display())
        }
        Err(e) => Err(e).with_context(fail),
    }
}

/// The lock of a results folder is held by another process: that run is writing it.
#[derive(Debug)]
pub struct Busy {
    /// The folder.
    pub dir: PathBuf,
}

impl std::fmt::Display for Busy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "another rideopt run is writing to {} (its lock {} is held); choose another --out",
            self.dir.display(),
            self.dir.join(LOCK).display()
        )
    }
}

impl std::error::Error for Busy {}

/// True when `e` is a [`Busy`] folder (a default folder then moves on to the next name).
pub fn is_busy(e: &anyhow::Error) -> bool {
    e.downcast_ref::<Busy>().is_some()
}

/// Takes the lock of folder `dir`; also says whether the lock file was there before (a folder
/// some rideopt run has written). Refused with [`Busy`] while another process holds it.
pub fn lock(dir: &Path) -> anyhow::Result<(File, bool)> {
    let p = dir.join(LOCK);
    let existed = p.exists();
    let f = OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&p)
        .with_context(|| format!("output folder {} is not writable", dir.display()))?;
    match f.try_lock() {
        Ok(()) => Ok((f, existed)),
        Err(std::fs::TryLockError::WouldBlock) => Err(Busy { dir: dir.to_path_buf() }.into()),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(anyhow::Error::new(e).context(format!("cannot lock output folder {}", dir.display())))
        }
    }
}

/// Before refusing a folder: removes the lock file this run created in it (`existed` false), so
/// a refused folder is left exactly as it was; an earlier run's lock stays.
pub fn unlock_refused(dir: &Path, existed: bool) {
    if !existed {
        let _ = std::fs::remove_file(dir.join(LOCK));
    }
}

/// The manifest that marks a folder as a sweep's or a merge's (`rideopt sweep`, `merge`).
pub const SWEEP_MANIFEST: &str = "manifest.json";

/// At most four of `names`, comma-separated, "…" after them when there are more.
pub fn list_some(names: &[String]) -> String {
    let mut sorted = names.to_vec();
    sorted.sort();
    let mut s = sorted.iter().take(4).cloned().collect::<Vec<_>>().join(", ");
    if sorted.len() > 4 {
        s.push_str(", …");
    }
    s
}

/// The entries of `dir` other than its lock file and temporaries.
pub fn contents(dir: &Path) -> anyhow::Result<Vec<String>> {
    let rd = std::fs::read_dir(dir).with_context(|| format!("cannot read output folder {}", dir.display()))?;
    let mut names = Vec::new();
    for e in rd {
        let name = e.with_context(|| format!("cannot read output folder {}", dir.display()))?.file_name();
        let name = name.to_string_lossy().into_owned();
        if name != LOCK && !name.starts_with(TMP_PREFIX) {
            names.push(name);
        }
    }
    Ok(names)
}

/// Removes the temporaries a killed run left in `dir` (the caller holds its lock).
pub fn remove_temporaries(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(TMP_PREFIX) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// A file a run writes into a results folder (figures, tables, reports: svg, csv, json, md; the
/// resolved configuration), or a folder of only such files (`optimize --train all` writes one per train).
fn earlier_output(p: &Path) -> bool {
    let written = |p: &Path| {
        let toml = p.file_name().is_some_and(|n| n == "resolved-config.toml");
        p.is_file() && (toml || matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "csv" | "json" | "md")))
    };
    if p.is_dir() {
        return std::fs::read_dir(p).is_ok_and(|rd| {
            rd.flatten().all(|e| e.file_name().to_string_lossy().starts_with(TMP_PREFIX) || written(&e.path()))
        });
    }
    written(p)
}

/// A results folder this process holds the lock of (see the module docs).
#[derive(Debug)]
pub struct OutDir {
    path: PathBuf,
    _lock: File,
}

impl OutDir {
    /// The folder of `--out DIR`: created, or an existing one that is empty or holds an
    /// incomplete earlier run (rerun into, with a note); refused when it holds a complete run,
    /// foreign files, or another run is writing it.
    pub fn given(dir: &Path) -> anyhow::Result<OutDir> {
        let created = make_dir(dir)?;
        let (lock, existed) = lock(dir)?;
        if !created {
            let names = contents(dir)?;
            let refuse = |why: &str| {
                unlock_refused(dir, existed);
                anyhow::anyhow!("output folder {} exists and is not empty{why}; choose another --out", dir.display())
            };
            if names.iter().any(|n| n == COMPLETE) {
                return Err(refuse(" (it holds a complete earlier run)"));
            }
            if names.iter().any(|n| n == SWEEP_MANIFEST) {
                return Err(refuse(" (it holds a sweep: manifest.json)"));
            }
            if !names.is_empty() && !existed {
                return Err(refuse(""));
            }
            if existed {
                // What the killed run wrote goes, so the folder this run marks complete holds
                // only its own files; anything a run does not write is refused, never removed.
                remove_temporaries(dir);
                let foreign: Vec<String> = names.iter().filter(|n| !earlier_output(&dir.join(n))).cloned().collect();
                if !foreign.is_empty() {
                    return Err(refuse(&format!(
                        " (besides an incomplete earlier run it holds files no run writes: {})",
                        list_some(&foreign)
                    )));
                }
                for n in &names {
                    let p = dir.join(n);
                    let removed = if p.is_dir() { std::fs::remove_dir_all(&p) } else { std::fs::remove_file(&p) };
                    removed.with_context(|| format!("cannot remove {}", p.display()))?;
                }
                errln!(
                    "note: {} holds an incomplete earlier run (no {COMPLETE} marker); removed the {} it left, writing into it again",
                    dir.display(),
                    rideopt::report::check::count(names.len() as u64, "file")
                );
            }
        }
        Ok(OutDir { path: dir.to_path_buf(), _lock: lock })
    }

    /// A new default folder: the first of [`candidates`] of `base` this call creates.
    pub fn fresh(base: &Path) -> anyhow::Result<OutDir> {
        for p in candidates(base).take(100_000) {
            if make_dir(&p)? {
                let (lock, _) = lock(&p)?;
                return Ok(OutDir { path: p, _lock: lock });
            }
        }
        bail!("no free folder name {}-N; choose --out", base.display())
    }

    /// `given` when `dir` is named, else [`OutDir::fresh`] of `default()`.
    pub fn open(dir: Option<&Path>, default: impl FnOnce() -> PathBuf) -> anyhow::Result<OutDir> {
        match dir {
            Some(d) => OutDir::given(d),
            None => OutDir::fresh(&default()),
        }
    }

    /// A folder whose files each run replaces (`rideopt reproduce`, `analyze --plots`): created,
    /// or reused when it holds nothing but files of the command's own (`own(name)`) and the
    /// completion marker, which is removed until this run finishes; refused (`flag` named) when
    /// it holds anything else, so another run's results are never replaced.
    pub fn reuse(dir: &Path, flag: &str, own: impl Fn(&str) -> bool) -> anyhow::Result<OutDir> {
        if dir.exists() && !dir.is_dir() {
            bail!("{flag} {} exists and is not a folder; choose another {flag}", dir.display());
        }
        let created = make_dir(dir)?;
        let (lock, existed) = lock(dir)?;
        if !created {
            let foreign: Vec<String> = contents(dir)?.into_iter().filter(|n| n != COMPLETE && !own(n)).collect();
            if !foreign.is_empty() {
                unlock_refused(dir, existed);
                bail!(
                    "{} holds files this command does not write ({}): it replaces only its own; choose another {flag}",
                    dir.display(),
                    list_some(&foreign)
                );
            }
        }
        remove_temporaries(dir);
        let marker = dir.join(COMPLETE);
        if marker.exists() {
            std::fs::remove_file(&marker).with_context(|| format!("cannot remove {}", marker.display()))?;
        }
        Ok(OutDir { path: dir.to_path_buf(), _lock: lock })
    }

    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes file `name` (a relative path; its subfolders are created) with [`write_file`].
    pub fn write(&self, name: impl AsRef<Path>, bytes: &[u8]) -> anyhow::Result<()> {
        let p = self.path.join(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).with_context(|| format!("cannot create {}", parent.display()))?;
        }
        write_file(&p, bytes)
    }

    /// Marks the folder complete (after its last file).
    pub fn finish(self) -> anyhow::Result<()> {
        self.write(COMPLETE, format!("{}\n", rideopt::util::tool_version()).as_bytes())
    }

    /// After a failed run: removes the folder when nothing but its lock is in it (so bad input
    /// leaves no empty folder behind); otherwise it stays, recognisably incomplete.
    pub fn abandon(self) {
        if contents(&self.path).is_ok_and(|n| n.is_empty()) {
            remove_temporaries(&self.path);
            let _ = std::fs::remove_file(self.path.join(LOCK));
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}
