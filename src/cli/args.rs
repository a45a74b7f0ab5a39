//! The command line's shared vocabulary: the closed sets as `clap::ValueEnum`s (objective,
//! weighting, point, aggregate, design variable, time-domain input of the optimiser), the
//! `LO,HI` pairs and the numeric lists. Every command uses these, so one grammar holds
//! everywhere: pairs as `LO,HI`, lists as `A,B,..`, negative numbers, `-inf` and `-nan` read as
//! values of every float option (`allow_hyphen_values`; refused by the checks that name the
//! flag), names matched without regard to case; a renamed flag keeps its old name as a hidden
//! alias (`--seed`). The names are the library's own: each enum is turned into the library type
//! through the library's parser, so the two never disagree.

use anyhow::bail;
use clap::ValueEnum;
use rideopt::optimize::{Aggregate, Objective, Point, Var};

/// The name clap shows and accepts for a value of a `ValueEnum`.
fn name_of<T: ValueEnum>(v: &T) -> String {
    v.to_possible_value().map(|p| p.get_name().to_string()).unwrap_or_default()
}

/// `--objective`: the comfort index minimised (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Sperling W_z, PSD form (SPEC §3.1).
    Wz,
    /// Seed form 4.42 a_rms^0.3.
    WzSeed,
    /// ISO 2631-1 weighted rms (Wk; Wb with --weighting wb).
    Iso2631,
    /// Unweighted rms body acceleration.
    ARms,
}

/// `--weighting` of `--objective iso2631`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WeightingArg {
    /// ISO 2631-1 Wk.
    Wk,
    /// EN 12299 Wb.
    Wb,
}

/// The objective of the flags (the library checks that `--weighting` goes with iso2631 only).
pub fn objective(o: ObjectiveArg, w: Option<WeightingArg>) -> anyhow::Result<Objective> {
    Ok(Objective::parse(&name_of(&o), w.map(|w| name_of(&w)).as_deref())?)
}

/// `--point`: where the objective is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PointArg {
    /// Body centre.
    #[value(alias = "center")]
    Centre,
    /// Above the front bogie (x = +l_c).
    Front,
    /// Above the rear bogie (x = -l_c).
    Rear,
    /// The largest of the three.
    Max,
}

impl PointArg {
    /// The library's point.
    pub fn point(self) -> Point {
        Point::parse(&name_of(&self)).expect("the names are the library's")
    }
}

/// `--aggregate`: how several operating conditions combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum AggregateArg {
    /// The worst condition.
    Max,
    /// The mean over the conditions.
    Mean,
}

impl AggregateArg {
    /// The library's aggregate.
    pub fn aggregate(self) -> Aggregate {
        Aggregate::parse(&name_of(&self)).expect("the names are the library's")
    }
}

/// `--vars`: a design variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VarArg {
    /// Primary vertical stiffness [N/m].
    K1z,
    /// Primary vertical damping [N s/m].
    C1z,
    /// Secondary vertical stiffness [N/m].
    K2z,
    /// Secondary vertical damping [N s/m].
    C2z,
    /// Air-spring orifice damping [N s/m] (SPEC §10; needs k2r and c2r in the vehicle).
    C2r,
}

/// The design variables of `--vars` (each at most once, in the order given).
pub fn vars(list: &[VarArg]) -> anyhow::Result<Vec<Var>> {
    Ok(Var::parse_list(&list.iter().map(name_of).collect::<Vec<_>>().join(","))?)
}

/// `--input` of the optimiser: the time-domain run the objective comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeInputArg {
    /// The seed paper's 1 Hz sine on wheelsets 1 and 2.
    Sine,
    /// The seed paper's held random input on wheelsets 1 and 2.
    Random,
    /// A synthetic profile of --track at the speed, after a run-in.
    Track,
}

/// A `LO,HI` pair of `flag` (clap hands over the values split at the commas).
pub fn pair(flag: &str, values: &[f64]) -> anyhow::Result<(f64, f64)> {
    match values {
        [lo, hi] => Ok((*lo, *hi)),
        _ => bail!(
            "{flag} takes two numbers LO,HI, not {}",
            values.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",")
        ),
    }
}
