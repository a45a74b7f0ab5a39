//! A recorded time history of the model's outputs (SPEC §1 outputs, sampled at `t_k = t0 + k·dt`),
//! the names of its columns and its CSV writer. The steppers of [`crate::response::step`] fill
//! it; the comfort indices of [`crate::comfort::time_domain`] read it.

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
    /// suspension part only).
    pub primary_force: [Vec<f64>; 4],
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
        }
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

    /// Writes the evaluation window as CSV (header `t_s,` + [`HISTORY_COLUMNS`]; `t` from the
    /// start of the window), every value with 17 significant digits' round-trip format.
    pub fn write_csv(&self, mut w: impl std::io::Write) -> std::io::Result<()> {
        write!(w, "t_s")?;
        for c in HISTORY_COLUMNS {
            write!(w, ",{c}")?;
        }
        writeln!(w)?;
        let cols = self.columns();
        let mut line = String::with_capacity(400);
        for k in self.eval_start..self.len() {
            use std::fmt::Write as _;
            line.clear();
            let _ = write!(line, "{}", (k - self.eval_start) as f64 * self.dt);
            for c in &cols {
                let _ = write!(line, ",{:e}", c[k]);
            }
            line.push('\n');
            w.write_all(line.as_bytes())?;
        }
        Ok(())
    }
}
