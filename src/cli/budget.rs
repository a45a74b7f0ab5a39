//! The resource limits of a run (`--max-memory`, `--max-disk`): the library estimates what a run
//! needs from its inputs ([`rideopt::budget`]); this file compares the estimate with the limits
//! before any work or folder and refuses, with the estimate and the flag to raise, a run beyond
//! them.

use anyhow::bail;
use clap::Args;
use rideopt::budget::Estimate;

/// Default `--max-memory`.
pub const DEFAULT_MAX_MEMORY: &str = "4G";
/// Default `--max-disk`.
pub const DEFAULT_MAX_DISK: &str = "64G";

/// The limits shared by the commands that compute (optimize, simulate, table, sweep).
#[derive(Debug, Clone, Args)]
pub struct BudgetArgs {
    /// Largest memory a run may need by its up-front estimate (e.g. 512M, 16G); a larger run is
    /// refused before it starts.
    #[arg(long, value_name = "SIZE", default_value = DEFAULT_MAX_MEMORY, value_parser = parse_size, allow_hyphen_values = true)]
    pub max_memory: u64,
    /// Largest size of the files a run may write by its up-front estimate (e.g. 100G).
    #[arg(long, value_name = "SIZE", default_value = DEFAULT_MAX_DISK, value_parser = parse_size, allow_hyphen_values = true)]
    pub max_disk: u64,
}

/// A size: a number of bytes with an optional binary suffix K, M, G or T (`512M`, `1.5G`,
/// `4GiB`).
pub fn parse_size(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let t = t.strip_suffix("iB").or_else(|| t.strip_suffix('B')).unwrap_or(t);
    let (digits, scale) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let p = match c.to_ascii_uppercase() {
                'K' => 1,
                'M' => 2,
                'G' => 3,
                'T' => 4,
                _ => return Err(format!("'{s}': a size such as 512M, 4G or 1T")),
            };
            (&t[..i], 1024f64.powi(p))
        }
        _ => (t, 1.0),
    };
    match digits.trim().parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok((x * scale).min(u64::MAX as f64) as u64),
        _ => Err(format!("'{s}': a size > 0 such as 512M, 4G or 1T")),
    }
}

/// `1.5 GiB`, `340 MiB`, `12 KiB`, `800 B`.
pub fn human(bytes: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut x = bytes as f64;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < units.len() {
        x /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{x:.1} {}", units[u])
    }
}

/// A size for the flag that would admit `bytes` (rounded up to a whole unit).
pub fn flag_size(bytes: u64) -> String {
    let units = [("T", 4), ("G", 3), ("M", 2), ("K", 1)];
    for (s, p) in units {
        let unit = 1024f64.powi(p);
        if bytes as f64 >= unit {
            return format!("{}{s}", (bytes as f64 / unit).ceil());
        }
    }
    bytes.to_string()
}

impl BudgetArgs {
    /// Refuses `what` (e.g. "this simulation") when its estimate exceeds a limit.
    pub fn check(&self, e: &Estimate, what: &str) -> anyhow::Result<()> {
        let limits = [
            (e.memory, self.max_memory, "--max-memory", "need", "of memory"),
            (e.disk, self.max_disk, "--max-disk", "write", "of files"),
        ];
        for (need, limit, flag, verb, noun) in limits {
            if need > limit {
                bail!(
                    "{what} would {verb} about {} {noun} ({}), more than the limit of {}: make it smaller, or raise the limit with {flag} {}",
                    human(need),
                    e.basis,
                    human(limit),
                    flag_size(need)
                );
            }
        }
        Ok(())
    }
}
