//! Joining the folders of a sharded sweep (`rideopt merge`): which folders belong together
//! (one plan hash, one tool and row format) and in which order their `cases.csv` files are
//! concatenated so that every case id of the plan appears exactly once. Works on the folders'
//! manifests only; the command line reads and writes the files.

use crate::error::{Error, Result};
use crate::sweep::rows::Manifest;
use crate::util::cases_text;

/// The order (indices into `shards`) in which the folders' rows are joined, after checking that
/// they hold one plan, were written by one tool and row format, and cover every case id of the
/// plan exactly once. `shards` pairs each folder's name (for messages) with its manifest.
pub fn shard_order(shards: &[(String, Manifest)]) -> Result<Vec<usize>> {
    let Some((name0, m0)) = shards.first() else {
        return Err(Error::Unsupported("no folders to merge".into()));
    };
    for (name, m) in &shards[1..] {
        if m.plan_hash != m0.plan_hash {
            return Err(Error::Unsupported(format!(
                "{name0} and {name} hold different plans (plan hash {} and {})",
                m0.plan_hash, m.plan_hash
            )));
        }
        if m.tool != m0.tool || m.format != m0.format {
            return Err(Error::Unsupported(format!("{name0} was written by {}, {name} by {}", m0.tool, m.tool)));
        }
        if m.grid_rule != m0.grid_rule {
            return Err(Error::Unsupported(format!(
                "{name0} and {name} were computed on frequency grids of rules {} and {} {}; rerun the older shards",
                m0.grid_rule,
                m.grid_rule,
                crate::sweep::rows::grid_rules_differ()
            )));
        }
        if m.cases_format != m0.cases_format || m.columns != m0.columns {
            let differ = m0.layout_difference((name0, "holds"), m, (name, "holds"));
            return Err(Error::Unsupported(format!(
                "{differ} (the shards of one sweep have one --format and --columns)"
            )));
        }
    }
    let mut order: Vec<usize> = (0..shards.len()).collect();
    order.sort_by_key(|&i| shards[i].1.cases);
    let total = shards[order[0]].1.total_cases;
    let missing = |a: u64, b: u64| {
        Error::Unsupported(format!("{} missing from every folder (add the missing shard folders)", cases_text(&(a..b))))
    };
    let mut expected = 0u64;
    let mut prev: Option<&str> = None;
    for &i in &order {
        let (name, m) = &shards[i];
        let [a, b] = m.cases;
        if a > expected {
            return Err(missing(expected, a));
        }
        if a < expected {
            return Err(Error::Unsupported(format!(
                "{} present twice ({} and {name})",
                cases_text(&(a..expected.min(b))),
                prev.unwrap_or_default()
            )));
        }
        expected = b;
        prev = Some(name);
    }
    if expected != total {
        return Err(missing(expected, total));
    }
    Ok(order)
}
