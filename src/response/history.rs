//! A recorded time history of the model's outputs (SPEC §1 outputs, sampled at `t_k = t0 + k·dt`),
//! the names of its columns and its CSV writer. The steppers of [`crate::response::step`] fill
//! it; the comfort indices of [`crate::comfort::time_domain`] read it.
//!
//! For a flexible body (SPEC §9) the standard columns hold the bending part (accelerations
//! `z̈_c + x θ̈_c + φ(x/L) q̈_b`, secondary strokes with `−φ_c q_b`) and three extra columns
//! follow them ([`HISTORY_FLEX_COLUMNS`]: the body-end accelerations at x = ±L/2 and q_b); a
//! rigid history has exactly the 15 columns of [`HISTORY_COLUMNS`]. SPEC §10's suspension
//! elements add no column: the strokes stay the element deflections, the primary forces include
//! the branch forces of dampers on bushes.

use crate::model::Vehicle;

/// Names and units of the [`History`] columns, in order (for CSV headers and plots).
pub const HISTORY_COLUMNS: [&str; 15] = [
    "zc_m",
    "thc_rad",
    "acc_centre_m_s2",
    "acc_front_m_s2",
    "acc_rear_m_s2",
    "secondary_stroke_front_m",
    "secondary_stroke_rear_m",
    "primary_stroke_1_m",
    "primary_stroke_2_m",
    "primary_stroke_3_m",
    "primary_stroke_4_m",
    "primary_force_1_n",
    "primary_force_2_n",
    "primary_force_3_n",
    "primary_force_4_n",
];

/// Names and units of the extra columns of a flexible body's [`History`] (SPEC §9), after
/// [`HISTORY_COLUMNS`]: acceleration at the front end (x = +L/2) and rear end (x = −L/2), and
/// the bending coordinate q_b (deflection at the body centre).
pub const HISTORY_FLEX_COLUMNS: [&str; 3] = ["acc_front_end_m_s2", "acc_rear_end_m_s2", "qb_m"];

/// A recorded time history, sampled at `t_k = t0 + k·dt`.
#[derive(Debug, Clone, PartialEq)]
pub struct History {
    /// Time step [s].
    pub dt: f64,
    /// Time of sample 0 [s] (negative when a run-in precedes the evaluation window).
    pub t0: f64,
    /// First sample of the evaluation window (samples before it are run-in).
    pub eval_start: usize,
    /// Half bogie spacing l_c [m] (front and rear points at ±l_c).
    pub l_c: f64,
    /// Static wheel load Q₀ [N] of the vehicle (SPEC §3.4).
    pub static_wheel_load: f64,
    /// Body bounce z_c [m].
    pub zc: Vec<f64>,
    /// Body pitch θ_c [rad].
    pub thc: Vec<f64>,
    /// Body vertical acceleration at the centre, front (+l_c) and rear (−l_c) [m/s²].
    pub acc: [Vec<f64>; 3],
    /// Secondary strokes front, rear [m] (positive in compression).
    pub secondary_stroke: [Vec<f64>; 2],
    /// Primary strokes of wheelsets 1–4 [m] (positive in compression).
    pub primary_stroke: [Vec<f64>; 4],
    /// Primary element forces `k_1z d + c_1z ḋ` of wheelsets 1–4 [N] (dynamic wheel load,
    /// suspension part only); with damper end bushes (SPEC §10) `k_1z d + k_1s (d − y)`, y the
    /// damper's own deflection.
    pub primary_force: [Vec<f64>; 4],
    /// Body length L [m] of a flexible body (SPEC §9); `None` for a rigid body, whose
    /// [`History::acc_ends`] and [`History::qb`] stay empty.
    pub body_length_m: Option<f64>,
    /// Body vertical acceleration at the front end (+L/2) and rear end (−L/2) [m/s²]
    /// (flexible body only).
    pub acc_ends: [Vec<f64>; 2],
    /// Bending coordinate q_b [m] (flexible body only).
    pub qb: Vec<f64>,
}

impl History {
    /// An empty history of `vehicle` at step `dt` [s] with room for `cap` samples per column.
    pub(crate) fn with_capacity(vehicle: &Vehicle, dt: f64, cap: usize) -> History {
        let col = || Vec::with_capacity(cap);
        History {
            dt,
            t0: 0.0,
            eval_start: 0,
            l_c: vehicle.l_c,
            static_wheel_load: vehicle.static_wheel_load(),
            zc: col(),
            thc: col(),
            acc: [col(), col(), col()],
            secondary_stroke: [col(), col()],
            primary_stroke: [col(), col(), col(), col()],
            primary_force: [col(), col(), col(), col()],
            body_length_m: vehicle.flex.map(|f| f.length_m),
            acc_ends: [Vec::new(), Vec::new()],
            qb: Vec::new(),
        }
        .with_flex_capacity(cap)
    }

    fn with_flex_capacity(mut self, cap: usize) -> History {
        if self.body_length_m.is_some() {
            for c in self.extra_columns_mut() {
                c.reserve(cap);
            }
        }
        self
    }

    /// True for the history of a flexible body (the extra columns are recorded).
    pub fn is_flexible(&self) -> bool {
        self.body_length_m.is_some()
    }

    /// Names of the extra columns after [`HISTORY_COLUMNS`]: [`HISTORY_FLEX_COLUMNS`] for a
    /// flexible body, none for a rigid one.
    pub fn extra_column_names(&self) -> &'static [&'static str] {
        if self.is_flexible() {
            &HISTORY_FLEX_COLUMNS
        } else {
            &[]
        }
    }

    /// The extra columns in the order of [`History::extra_column_names`] (empty for a rigid
    /// body).
    pub fn extra_columns(&self) -> Vec<&[f64]> {
        if self.is_flexible() {
            vec![&self.acc_ends[0], &self.acc_ends[1], &self.qb]
        } else {
            Vec::new()
        }
    }

    /// The extra columns, to fill (all three, also for a rigid body, where they stay empty).
    pub(crate) fn extra_columns_mut(&mut self) -> [&mut Vec<f64>; 3] {
        let [e0, e1] = &mut self.acc_ends;
        [e0, e1, &mut self.qb]
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.zc.len()
    }

    /// True when no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.zc.is_empty()
    }

    /// Time of sample `k` [s].
    pub fn t(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.dt
    }

    /// The columns in the order of [`HISTORY_COLUMNS`].
    pub fn columns(&self) -> [&[f64]; 15] {
        [
            &self.zc,
            &self.thc,
            &self.acc[0],
            &self.acc[1],
            &self.acc[2],
            &self.secondary_stroke[0],
            &self.secondary_stroke[1],
            &self.primary_stroke[0],
            &self.primary_stroke[1],
            &self.primary_stroke[2],
            &self.primary_stroke[3],
            &self.primary_force[0],
            &self.primary_force[1],
            &self.primary_force[2],
            &self.primary_force[3],
        ]
    }

    /// The columns in the order of [`HISTORY_COLUMNS`], to fill.
    pub(crate) fn columns_mut(&mut self) -> [&mut Vec<f64>; 15] {
        let [a0, a1, a2] = &mut self.acc;
        let [s0, s1] = &mut self.secondary_stroke;
        let [p0, p1, p2, p3] = &mut self.primary_stroke;
        let [f0, f1, f2, f3] = &mut self.primary_force;
        [&mut self.zc, &mut self.thc, a0, a1, a2, s0, s1, p0, p1, p2, p3, f0, f1, f2, f3]
    }

    /// Writes the evaluation window as CSV (header `t_s,` + [`HISTORY_COLUMNS`], then
    /// [`HISTORY_FLEX_COLUMNS`] for a flexible body; `t` from the start of the window), every
    /// value with 17 significant digits' round-trip format.
    pub fn write_csv(&self, mut w: impl std::io::Write) -> std::io::Result<()> {
        write!(w, "t_s")?;
        for c in HISTORY_COLUMNS.iter().chain(self.extra_column_names()) {
            write!(w, ",{c}")?;
        }
        writeln!(w)?;
        let cols = self.columns();
        let extra = self.extra_columns();
        let mut line = String::with_capacity(400);
        for k in self.eval_start..self.len() {
            use std::fmt::Write as _;
            line.clear();
            let _ = write!(line, "{}", (k - self.eval_start) as f64 * self.dt);
            for c in cols.iter().chain(&extra) {
                let _ = write!(line, ",{:e}", c[k]);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}
