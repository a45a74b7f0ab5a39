//! The column table of `cases.csv`: every column's name, unit and kind in one place, from
//! which the header, the column positions the post-processing and the resume scan read, the
//! unit notes of the manifest and the empty fields of a failed row are all generated. Also the
//! comfort indices a row holds at each body point ([`Index`], the plan's `objective`
//! vocabulary) and how a ranking [`Point`] reads them.
//!
//! Column order (format 2): `case_id, train, speed_kmh, track`, the design variables
//! (canonical order k1z, c1z, k2z, c2z, bending_hz, only those the plan varies), `wz_centre`,
//! `status`, then every other index at every point (points centre, front, rear; indices in
//! [`Index::ALL`] order; `wz` at the centre already placed), the two rms secondary strokes, the
//! four rms primary strokes and the four 3σ wheel-load ratios.
//!
//! Names follow the project's one scheme (README "Output columns"),
//! `QUANTITY[_STATISTIC][_LOCATION][_UNIT]`: `k1z_n_per_m`, `wz_centre`, `aw_wk_front_m_s2`,
//! `secondary_stroke_rms_front_m`, `primary_stroke_rms_1_m`, `wheel_load_ratio_3sigma_1` (the
//! same quantities as history.csv's `secondary_stroke_front_m`, `primary_stroke_1_m` and the
//! constraints `secondary_stroke_rms`, `wheel_load_ratio_3sigma`). Format 1 (until issue 12)
//! wrote `k1z`, `wz`, `sec_stroke_rms_front`, `prim_stroke_rms_1`, `wheel_load_3sigma_ratio_1`.

use crate::error::{Error, Result};
use crate::evaluate::{Evaluation, PointIndices, POINT_NAMES};
use crate::optimize::{Aggregate, Point, Var};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A quantity a sweep varies: a suspension design variable or the body's bending frequency
/// (SPEC §9, `[vars.bending_hz]`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    /// k1z, c1z, k2z or c2z.
    Suspension(Var),
    /// The free–free first bending frequency of the body alone f_b [Hz].
    BendingHz,
}

impl Param {
    /// Every parameter in canonical order: k1z, c1z, k2z, c2z, bending_hz, c2r.
    pub const ALL: [Param; 6] = [
        Param::Suspension(Var::K1z),
        Param::Suspension(Var::C1z),
        Param::Suspension(Var::K2z),
        Param::Suspension(Var::C2z),
        Param::BendingHz,
        Param::Suspension(Var::C2r),
    ];

    /// Name as in plans and cases.csv.
    pub fn name(self) -> &'static str {
        match self {
            Param::Suspension(v) => v.name(),
            Param::BendingHz => "bending_hz",
        }
    }

    /// SI unit.
    pub fn unit(self) -> &'static str {
        match self {
            Param::Suspension(v) => v.unit(),
            Param::BendingHz => "Hz",
        }
    }

    /// Position in [`Param::ALL`] (k1z … c2z their own index, 4 for bending_hz, 5 for c2r).
    pub fn slot(self) -> usize {
        match self {
            Param::Suspension(Var::C2r) => 5,
            Param::Suspension(v) => v.index(),
            Param::BendingHz => 4,
        }
    }

    /// The suspension variable, if this is one.
    pub fn suspension(self) -> Option<Var> {
        match self {
            Param::Suspension(v) => Some(v),
            Param::BendingHz => None,
        }
    }
}

/// Serialized as its name (`k1z` … `c2z` as [`Var`] writes them, `bending_hz`).
impl Serialize for Param {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Param::Suspension(v) => v.serialize(s),
            Param::BendingHz => s.serialize_str("bending_hz"),
        }
    }
}

/// Version of the cases.csv layout (part of the manifest; a folder of another format is not
/// resumed or merged). 2: the column names of issue 12's naming scheme.
pub const FORMAT_VERSION: u32 = 2;

/// The unit of an SI unit string as a column-name suffix (`N s/m` → `n_s_per_m`, `m^2/Hz` →
/// `m2_per_hz`, `m/s^2` → `m_s2`, `Hz` → `hz`; "" for none): lower case, factors joined by
/// `_`, powers appended, `per` for `/` — except per second(s), written `_s…` as history.csv's
/// accelerations (`m_s2`).
pub fn unit_suffix(unit: &str) -> String {
    let part =
        |p: &str| p.replace('^', "").split(' ').filter(|x| !x.is_empty()).collect::<Vec<_>>().join("_").to_lowercase();
    match unit.split_once('/') {
        None => part(unit),
        Some((num, den)) if den.starts_with('s') => format!("{}_{}", part(num), part(den)),
        Some((num, den)) => format!("{}_per_{}", part(num), part(den)),
    }
}

/// `name` with the suffix of `unit` (`name_unit`, or `name` alone for no unit).
pub fn with_unit(name: &str, unit: &str) -> String {
    match unit_suffix(unit) {
        u if u.is_empty() => name.to_string(),
        u => format!("{name}_{u}"),
    }
}

/// A comfort index of one body point, as a cases.csv column and as a plan's `objective`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Index {
    /// Sperling W_z, PSD form (SPEC §3.1) [-].
    Wz,
    /// Seed form 4.42 · a_rms^0.3 [-].
    WzSeed,
    /// Unweighted rms acceleration [m/s²].
    ARms,
    /// B_v-weighted rms [m/s²].
    AwSperling,
    /// ISO 2631-1 Wk-weighted rms [m/s²].
    AwWk,
    /// EN 12299 Wb-weighted rms [m/s²].
    AwWb,
}

impl Index {
    /// All six, in column order.
    pub const ALL: [Index; 6] = [Index::Wz, Index::WzSeed, Index::ARms, Index::AwSperling, Index::AwWk, Index::AwWb];

    /// The column of this index of an objective (`wz`, `wz_seed`, `aw_wk`, `aw_wb`, `a_rms`;
    /// `None` for the horizontal Wd weighting, which this vertical model does not compute).
    pub fn of_objective(o: crate::optimize::Objective) -> Option<Index> {
        use crate::comfort::iso::Weighting;
        use crate::optimize::Objective;
        match o {
            Objective::Wz => Some(Index::Wz),
            Objective::WzSeed => Some(Index::WzSeed),
            Objective::Iso2631(Weighting::Wk) => Some(Index::AwWk),
            Objective::Iso2631(Weighting::Wb) => Some(Index::AwWb),
            Objective::Iso2631(Weighting::Wd) => None,
            Objective::ARms => Some(Index::ARms),
        }
    }

    /// SI unit of the index: "" (W_z forms) or "m/s^2".
    pub fn unit(self) -> &'static str {
        match self {
            Index::Wz | Index::WzSeed => "",
            _ => "m/s^2",
        }
    }

    /// Name in plans and column names: wz, wz_seed, a_rms, aw_sperling, aw_wk, aw_wb.
    pub fn name(self) -> &'static str {
        match self {
            Index::Wz => "wz",
            Index::WzSeed => "wz_seed",
            Index::ARms => "a_rms",
            Index::AwSperling => "aw_sperling",
            Index::AwWk => "aw_wk",
            Index::AwWb => "aw_wb",
        }
    }

    /// Parses a name of [`Index::name`] (exactly as written).
    pub fn parse(s: &str) -> Result<Index> {
        Index::ALL.into_iter().find(|i| i.name() == s).ok_or_else(|| Error::UnknownName {
            kind: "objective".into(),
            name: s.into(),
            known: Index::ALL.map(Index::name).join(", "),
        })
    }

    /// The value of this index at one point (the mapping of
    /// [`crate::optimize::Objective::value`], with the B_v rms as a sixth index).
    pub fn value(self, p: &PointIndices) -> f64 {
        match self {
            Index::Wz => p.wz,
            Index::WzSeed => p.wz_seed,
            Index::ARms => p.a_rms,
            Index::AwSperling => p.aw_sperling,
            Index::AwWk => p.aw_wk,
            Index::AwWb => p.aw_wb,
        }
    }
}

impl Serialize for Index {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for Index {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Index, D::Error> {
        let s = String::deserialize(d)?;
        Index::parse(&s).map_err(serde::de::Error::custom)
    }
}

/// The body points (into [`POINT_NAMES`]) a ranking point covers. (A candidate for a method
/// `Point::indices` in `crate::optimize`.)
pub fn point_indices(p: Point) -> &'static [usize] {
    match p {
        Point::Centre => &[0],
        Point::Front => &[1],
        Point::Rear => &[2],
        Point::Max => &[0, 1, 2],
    }
}

/// The ranking value at `point` from the values at the body points (`at(i)` for i in
/// [`point_indices`]): the value itself, or for `max` the largest, NaN when any is NaN — the
/// behaviour of [`Point::value`] and [`Aggregate::Max`], so a sweep row and an optimum never
/// disagree on NaN.
pub fn rank_value<E>(
    point: Point,
    mut at: impl FnMut(usize) -> std::result::Result<f64, E>,
) -> std::result::Result<f64, E> {
    let mut v = [0.0; 3];
    let ix = point_indices(point);
    for (k, &p) in ix.iter().enumerate() {
        v[k] = at(p)?;
    }
    Ok(Aggregate::Max.combine(&v[..ix.len()]))
}

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// The case id.
    CaseId,
    /// The train key.
    Train,
    /// The speed [km/h] as written in the plan.
    Speed,
    /// The track name.
    Track,
    /// Design variable number `k` of the plan (a value of `var`).
    Var {
        /// Position among the plan's variables.
        k: usize,
        /// The variable.
        var: Param,
    },
    /// `index` at body point `point` (into [`POINT_NAMES`]).
    Index {
        /// Body point.
        point: usize,
        /// Comfort index.
        index: Index,
    },
    /// `ok` or `failed: <reason>`.
    Status,
    /// rms secondary stroke, 0 front, 1 rear [m].
    SecondaryStroke(usize),
    /// rms primary stroke of wheelset 1–4 (0-based) [m].
    PrimaryStroke(usize),
    /// 3σ dynamic wheel load / static wheel load of wheelset 1–4 (0-based) [-].
    WheelLoad(usize),
}

/// The manifest's note on the body-point suffixes.
const POINT_NOTE: (&str, &str) =
    ("*_centre, *_front, *_rear", "body centre, above the front bogie (x = +l_c), above the rear bogie (x = -l_c)");

impl Kind {
    /// The manifest notes (key, meaning with units) that describe this column.
    fn notes(self) -> Vec<(&'static str, &'static str)> {
        match self {
            Kind::CaseId => vec![("case_id", "stable id: scenario_index * designs_per_scenario + design_index")],
            Kind::Train | Kind::Track => vec![],
            Kind::Speed => vec![("speed_kmh", "km/h")],
            Kind::Var { var: Param::Suspension(Var::K1z | Var::K2z), .. } => vec![("k1z_n_per_m, k2z_n_per_m", "N/m")],
            Kind::Var { var: Param::Suspension(Var::C1z | Var::C2z), .. } => {
                vec![("c1z_n_s_per_m, c2z_n_s_per_m", "N s/m")]
            }
            Kind::Var { var: Param::Suspension(Var::C2r), .. } => {
                vec![("c2r_n_s_per_m", "N s/m, air-spring orifice damping (SPEC 10)")]
            }
            Kind::Var { var: Param::BendingHz, .. } => {
                vec![("bending_hz", "Hz, free-free first bending frequency of the car body alone (SPEC 9)")]
            }
            Kind::Index { index: Index::Wz, .. } => vec![("wz_*", "Sperling Wz, PSD form (SPEC 3.1)"), POINT_NOTE],
            Kind::Index { index: Index::WzSeed, .. } => vec![("wz_seed_*", "4.42 a_rms^0.3 (seed form)"), POINT_NOTE],
            Kind::Index { .. } => vec![
                (
                    "a_rms_*_m_s2, aw_sperling_*_m_s2, aw_wk_*_m_s2, aw_wb_*_m_s2",
                    "m/s^2 (unweighted, B_v, ISO 2631-1 Wk, EN 12299 Wb)",
                ),
                POINT_NOTE,
            ],
            Kind::Status => vec![("status", "ok | failed: <reason>")],
            Kind::SecondaryStroke(_) | Kind::PrimaryStroke(_) => {
                vec![("secondary_stroke_rms_*_m, primary_stroke_rms_*_m", "m (rms over the excited band)")]
            }
            Kind::WheelLoad(_) => vec![(
                "wheel_load_ratio_3sigma_*",
                "3 sigma dynamic wheel load / static wheel load Q0 (suspension part unless m_w is given)",
            )],
        }
    }

    /// SI unit of the column's values ("" for names, ids and dimensionless values).
    pub fn unit(self) -> &'static str {
        match self {
            Kind::Speed => "km/h",
            Kind::Var { var, .. } => var.unit(),
            Kind::Index { index, .. } => index.unit(),
            Kind::SecondaryStroke(_) | Kind::PrimaryStroke(_) => "m",
            _ => "",
        }
    }

    /// The column name.
    pub fn name(self) -> String {
        match self {
            Kind::CaseId => "case_id".into(),
            Kind::Train => "train".into(),
            Kind::Speed => "speed_kmh".into(),
            Kind::Track => "track".into(),
            // bending_hz carries its unit in the plan's own name.
            Kind::Var { var: Param::BendingHz, .. } => "bending_hz".into(),
            Kind::Var { var, .. } => with_unit(var.name(), var.unit()),
            Kind::Index { point, index } => {
                with_unit(&format!("{}_{}", index.name(), POINT_NAMES[point]), index.unit())
            }
            Kind::Status => "status".into(),
            Kind::SecondaryStroke(i) => format!("secondary_stroke_rms_{}_m", ["front", "rear"][i]),
            Kind::PrimaryStroke(j) => format!("primary_stroke_rms_{}_m", j + 1),
            Kind::WheelLoad(j) => format!("wheel_load_ratio_3sigma_{}", j + 1),
        }
    }
}

/// One column of cases.csv.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Header name.
    pub name: String,
    /// SI unit of its values ("" when none).
    pub unit: &'static str,
    /// What it holds.
    pub kind: Kind,
}

/// Output columns a format can hold: 18 indices (3 points × 6), 2 secondary strokes, 4 primary
/// strokes, 4 wheel loads.
pub const OUTPUT_SLOTS: usize = 28;

/// Every output of an evaluation by output slot (`Kind::output_slot`: index `i` at point `p`
/// in slot 6p + i, then the secondary strokes, the primary strokes, the wheel loads), so a row
/// reads its columns from one array.
pub fn output_values(e: &Evaluation) -> [f64; OUTPUT_SLOTS] {
    let mut v = [0.0; OUTPUT_SLOTS];
    for (p, q) in e.points.iter().enumerate() {
        for i in Index::ALL {
            v[p * 6 + i as usize] = i.value(q);
        }
    }
    v[18..20].copy_from_slice(&e.secondary_stroke_rms);
    v[20..24].copy_from_slice(&e.primary_stroke_rms);
    v[24..28].copy_from_slice(&e.wheel_load_ratio_3sigma);
    v
}

impl Kind {
    /// The output slot (0 … 27) of an output column, `None` for the id, scenario, variable and
    /// status columns.
    fn output_slot(self) -> Option<usize> {
        match self {
            Kind::Index { point, index } => Some(point * 6 + index as usize),
            Kind::SecondaryStroke(i) => Some(18 + i),
            Kind::PrimaryStroke(j) => Some(20 + j),
            Kind::WheelLoad(j) => Some(24 + j),
            _ => None,
        }
    }

    /// Every output column of the format, in column order (`wz` at the centre first).
    fn outputs() -> Vec<Kind> {
        let mut kinds = vec![Kind::Index { point: 0, index: Index::Wz }];
        for point in 0..POINT_NAMES.len() {
            for index in Index::ALL {
                if (point, index) != (0, Index::Wz) {
                    kinds.push(Kind::Index { point, index });
                }
            }
        }
        kinds.extend((0..2).map(Kind::SecondaryStroke));
        kinds.extend((0..4).map(Kind::PrimaryStroke));
        kinds.extend((0..4).map(Kind::WheelLoad));
        kinds
    }
}

/// The column table of a plan's cases.csv (all outputs, or those `--columns` keeps) and the
/// positions read from it.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    columns: Vec<Column>,
    nvars: usize,
    status: usize,
    outputs: [Option<usize>; OUTPUT_SLOTS],
    slots: Vec<usize>,
    /// `slots` is 0, 1, …, n − 1 (every output kept, or the first n).
    leading: bool,
}

impl Layout {
    /// The layout of a plan varying `vars` (canonical order), every output kept.
    pub fn new(vars: &[Param]) -> Layout {
        Layout::with_outputs(vars, |_| true)
    }

    /// The layout of a plan varying `vars` keeping the output columns `keep` accepts (in the
    /// format's order; the id, scenario, variable and status columns are always there).
    pub fn with_outputs(vars: &[Param], keep: impl Fn(Kind) -> bool) -> Layout {
        let mut kinds = vec![Kind::CaseId, Kind::Train, Kind::Speed, Kind::Track];
        kinds.extend(vars.iter().enumerate().map(|(k, &var)| Kind::Var { k, var }));
        let outputs: Vec<Kind> = Kind::outputs().into_iter().filter(|&k| keep(k)).collect();
        let wz = outputs.first() == Some(&Kind::Index { point: 0, index: Index::Wz });
        kinds.extend(&outputs[..usize::from(wz)]);
        kinds.push(Kind::Status);
        kinds.extend(&outputs[usize::from(wz)..]);
        let columns: Vec<Column> =
            kinds.iter().map(|&kind| Column { name: kind.name(), unit: kind.unit(), kind }).collect();
        let mut positions = [None; OUTPUT_SLOTS];
        let mut slots = Vec::new();
        for (c, col) in columns.iter().enumerate() {
            if let Some(s) = col.kind.output_slot() {
                positions[s] = Some(c);
                slots.push(s);
            }
        }
        let leading = slots.iter().copied().eq(0..slots.len());
        Layout {
            nvars: vars.len(),
            status: 4 + vars.len() + usize::from(wz),
            columns,
            outputs: positions,
            slots,
            leading,
        }
    }

    /// The layout keeping the outputs named in `names` (the id, scenario, variable and status
    /// columns may be named too and are always kept) and those in `required`. Returns the
    /// layout and the names of the required columns `names` left out (added back).
    pub fn select(vars: &[Param], names: &[&str], required: &[Kind]) -> Result<(Layout, Vec<String>)> {
        let all = Layout::new(vars);
        let mut keep = Vec::new();
        for &n in names {
            match all.columns.iter().find(|c| c.name == n) {
                Some(c) => keep.push(c.kind),
                None => {
                    let known: Vec<&str> = all
                        .columns
                        .iter()
                        .filter(|c| c.kind.output_slot().is_some())
                        .map(|c| c.name.as_str())
                        .collect();
                    return Err(Error::UnknownName {
                        kind: "--columns output".into(),
                        name: n.into(),
                        known: known.join(", "),
                    });
                }
            }
        }
        let added: Vec<String> = required.iter().filter(|k| !keep.contains(k)).map(|k| k.name()).collect();
        let layout = Layout::with_outputs(vars, |k| keep.contains(&k) || required.contains(&k));
        Ok((layout, added))
    }

    /// The columns, in order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The column names, in order.
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.name.clone()).collect()
    }

    /// The header line (without the line break).
    pub fn header(&self) -> String {
        self.names().join(",")
    }

    /// Number of design variables.
    pub fn nvars(&self) -> usize {
        self.nvars
    }

    /// Column of design variable `k` (plan order).
    pub fn var(&self, k: usize) -> usize {
        4 + k
    }

    /// The `status` column.
    pub fn status(&self) -> usize {
        self.status
    }

    /// Column of an output, if this layout keeps it (`None` for the other kinds).
    pub fn position(&self, kind: Kind) -> Option<usize> {
        self.outputs[kind.output_slot()?]
    }

    /// Column of `index` at body point `point` (into [`POINT_NAMES`]), if kept.
    pub fn index(&self, point: usize, index: Index) -> Option<usize> {
        self.position(Kind::Index { point, index })
    }

    /// Column of the rms secondary stroke, `i` = 0 front, 1 rear, if kept.
    pub fn secondary(&self, i: usize) -> Option<usize> {
        self.position(Kind::SecondaryStroke(i))
    }

    /// Number of columns.
    pub fn len(&self) -> usize {
        self.columns.len()
    }

    /// False: a row always has the id, scenario and status columns.
    pub fn is_empty(&self) -> bool {
        self.columns.is_empty()
    }

    /// The output columns between the variables and `status`.
    pub fn outputs_before_status(&self) -> std::ops::Range<usize> {
        4 + self.nvars..self.status
    }

    /// The output columns after `status`.
    pub fn outputs_after_status(&self) -> std::ops::Range<usize> {
        self.status + 1..self.columns.len()
    }

    /// Every output column, in order (those before `status`, then those after).
    pub fn output_columns(&self) -> impl Iterator<Item = usize> {
        self.outputs_before_status().chain(self.outputs_after_status())
    }

    /// The output slot ([`output_values`]) of every output column, in column order; the first
    /// [`Layout::failed_before_status`] come before `status`.
    pub fn output_slots(&self) -> &[usize] {
        &self.slots
    }

    /// True when the output slots are the first ones in order (0, 1, …: every output kept, as
    /// by default), so that a case's output columns are the leading [`output_values`].
    pub fn output_slots_are_leading(&self) -> bool {
        self.leading
    }

    /// Empty output fields of a failed row between its variables and its status (`,` each).
    pub fn failed_before_status(&self) -> usize {
        self.outputs_before_status().len()
    }

    /// Empty output fields of a failed row after its status (`,` each).
    pub fn failed_after_status(&self) -> usize {
        self.outputs_after_status().len()
    }

    /// The value of output column `c` (an index, stroke or wheel-load column) of an evaluation.
    pub fn output_value(&self, c: usize, e: &Evaluation) -> f64 {
        kind_value(self.columns[c].kind, e)
    }

    /// The manifest's `units`: what each column means, with units. It covers every column of
    /// the format (all four suspension variables, and `bending_hz` and `c2r` when the plan's
    /// variables `vars` include them), whichever variables a plan varies.
    pub fn units_json(vars: &[Param]) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        let noted: Vec<Param> = Param::ALL.into_iter().filter(|p| p.slot() < 4 || vars.contains(p)).collect();
        for c in Layout::new(&noted).columns {
            for (k, v) in c.kind.notes() {
                m.insert(k.into(), v.into());
            }
        }
        serde_json::Value::Object(m)
    }
}

/// The value of an output column of an evaluation (panics for the id, scenario, variable and
/// status columns, which are not outputs).
pub fn kind_value(kind: Kind, e: &Evaluation) -> f64 {
    match kind {
        Kind::Index { point, index } => index.value(&e.points[point]),
        Kind::SecondaryStroke(i) => e.secondary_stroke_rms[i],
        Kind::PrimaryStroke(j) => e.primary_stroke_rms[j],
        Kind::WheelLoad(j) => e.wheel_load_ratio_3sigma[j],
        other => panic!("{other:?} is not an output column"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_gives_the_format_2_header_and_positions() {
        // The format-2 header as documented in the module docs and the README's "Output
        // columns", written out by hand for a plan varying c1z and c2z.
        let l = Layout::new(&[Param::Suspension(Var::C1z), Param::Suspension(Var::C2z)]);
        let mut want = vec!["case_id,train,speed_kmh,track,c1z_n_s_per_m,c2z_n_s_per_m,wz_centre,status".to_string()];
        for p in ["centre", "front", "rear"] {
            for (i, unit) in [
                ("wz", ""),
                ("wz_seed", ""),
                ("a_rms", "_m_s2"),
                ("aw_sperling", "_m_s2"),
                ("aw_wk", "_m_s2"),
                ("aw_wb", "_m_s2"),
            ] {
                if (p, i) != ("centre", "wz") {
                    want.push(format!("{i}_{p}{unit}"));
                }
            }
        }
        want.push("secondary_stroke_rms_front_m,secondary_stroke_rms_rear_m".into());
        want.push("primary_stroke_rms_1_m,primary_stroke_rms_2_m,primary_stroke_rms_3_m,primary_stroke_rms_4_m".into());
        want.push(
            "wheel_load_ratio_3sigma_1,wheel_load_ratio_3sigma_2,wheel_load_ratio_3sigma_3,wheel_load_ratio_3sigma_4"
                .into(),
        );
        assert_eq!(l.header(), want.join(","));
        // Positions agree with the names (format 1 put them at 4+k, 4+nv, 5+nv, 23+nv).
        let names = l.names();
        assert_eq!((l.var(1), l.index(0, Index::Wz), l.status(), l.secondary(0)), (5, Some(6), 7, Some(25)));
        assert_eq!(names[l.index(2, Index::AwWb).unwrap()], "aw_wb_rear_m_s2");
        assert_eq!(names[l.index(1, Index::Wz).unwrap()], "wz_front");
        assert_eq!((l.len(), l.failed_before_status(), l.failed_after_status()), (35, 1, 27));
        assert_eq!(l.columns()[l.var(0)].unit, "N s/m");
        let k = Layout::new(&[Param::Suspension(Var::K2z), Param::BendingHz]);
        assert_eq!(&k.names()[4..6], ["k2z_n_per_m", "bending_hz"]);
    }

    #[test]
    fn unit_suffixes_are_lower_case_si() {
        for (u, want) in [
            ("N/m", "n_per_m"),
            ("N s/m", "n_s_per_m"),
            ("m/s^2", "m_s2"),
            ("m^2/Hz", "m2_per_hz"),
            ("Hz", "hz"),
            ("m", "m"),
            ("", ""),
        ] {
            assert_eq!(unit_suffix(u), want, "{u}");
        }
        assert_eq!(with_unit("k1z", "N/m"), "k1z_n_per_m");
        assert_eq!(with_unit("wz", ""), "wz");
    }

    #[test]
    fn selected_columns_keep_ids_variables_status_and_the_required_outputs() {
        let vars = [Param::Suspension(Var::C2z)];
        let (l, added) =
            Layout::select(&vars, &["case_id", "aw_wk_front_m_s2", "c2z_n_s_per_m"], &[Kind::SecondaryStroke(1)])
                .unwrap();
        assert_eq!(
            l.header(),
            "case_id,train,speed_kmh,track,c2z_n_s_per_m,status,aw_wk_front_m_s2,secondary_stroke_rms_rear_m"
        );
        assert_eq!(added, ["secondary_stroke_rms_rear_m"]);
        assert_eq!(
            (l.status(), l.index(1, Index::AwWk), l.index(0, Index::Wz), l.secondary(1)),
            (5, Some(6), None, Some(7))
        );
        assert_eq!((l.failed_before_status(), l.failed_after_status()), (0, 2));
        // Slots 10 (front, Wk) and 19 (rear stroke): not the leading ones. Every output, or the
        // first two: leading.
        assert_eq!(l.output_slots(), [10, 19]);
        assert!(!l.output_slots_are_leading());
        assert!(Layout::new(&vars).output_slots_are_leading() && Layout::new(&vars).output_slots().len() == 28);
        let (l, _) = Layout::select(&vars, &["wz_seed_centre", "wz_centre"], &[]).unwrap();
        assert!(l.output_slots() == [0, 1] && l.output_slots_are_leading());
        // wz stays before status; the user's order does not matter.
        let (l, added) = Layout::select(&vars, &["wheel_load_ratio_3sigma_2", "wz_centre"], &[]).unwrap();
        assert_eq!(
            l.header(),
            "case_id,train,speed_kmh,track,c2z_n_s_per_m,wz_centre,status,wheel_load_ratio_3sigma_2"
        );
        assert!(added.is_empty());
        let e = Layout::select(&vars, &["wz_centre", "wz_roof"], &[]).unwrap_err().to_string();
        assert!(
            e.contains("unknown --columns output 'wz_roof'")
                && e.contains("wz_centre, wz_seed_centre")
                && !e.contains("case_id"),
            "{e}"
        );
    }

    #[test]
    fn the_unit_notes_name_c2r_and_bending_hz_only_when_varied() {
        let keys =
            |vars: &[Param]| -> Vec<String> { Layout::units_json(vars).as_object().unwrap().keys().cloned().collect() };
        let four = keys(&[Param::Suspension(Var::C1z)]);
        assert!(four.contains(&"k1z_n_per_m, k2z_n_per_m".to_string()), "{four:?}");
        assert!(!four.iter().any(|k| k == "c2r_n_s_per_m" || k == "bending_hz"), "{four:?}");
        let both = keys(&[Param::BendingHz, Param::Suspension(Var::C2r)]);
        assert!(both.contains(&"c2r_n_s_per_m".to_string()) && both.contains(&"bending_hz".to_string()), "{both:?}");
        assert_eq!(both.len(), four.len() + 2);
    }

    #[test]
    fn objective_names_parse_exactly() {
        for i in Index::ALL {
            assert_eq!(Index::parse(i.name()).unwrap(), i);
        }
        let e = Index::parse("Wz").unwrap_err().to_string();
        assert!(e.contains("'Wz'") && e.contains("wz, wz_seed, a_rms, aw_sperling, aw_wk, aw_wb"), "{e}");
    }

    #[test]
    fn max_is_nan_when_any_point_is_nan() {
        let v = [1.0, f64::NAN, 3.0];
        assert!(rank_value(Point::Max, |p| Ok::<f64, ()>(v[p])).unwrap().is_nan());
        assert_eq!(rank_value(Point::Rear, |p| Ok::<f64, ()>(v[p])).unwrap().to_bits(), 3f64.to_bits());
        let w = [1.0, 5.0, 3.0];
        assert_eq!(rank_value(Point::Max, |p| Ok::<f64, ()>(w[p])).unwrap().to_bits(), 5f64.to_bits());
    }
}
