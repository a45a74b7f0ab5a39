//! Post-processing of a sweep, computed from the rows of `cases.csv` as a stream (memory per
//! scenario, not per case): per scenario and ranking point the best designs by the plan's
//! objective, the Pareto front of the objective against the largest rms secondary stroke
//! (both minimised), a thinned sample of all designs for the scatter plot, and for
//! two-variable grids the objective on the grid (above [`HEAT_MAX`] points per axis aggregated:
//! each cell the lowest value of its block of grid points) for the heat map; for a one-variable grid over several speeds (one train, one track)
//! the objective over (variable × speed) for the speed heat map; for a Saltelli plan the
//! sensitivity indices of each scenario (its N·(d+2) outputs are kept until its last case).
//! Failed cases are counted and left out.

use super::layout::Layout;
pub use super::outcome::{Outcome, MAX_RANK, SENSITIVITY_OUTPUTS};
use super::plan::{Method, Plan};
use super::saltelli::{self, Indices};
use crate::error::{Error, Result};

/// Largest heat-map resolution per axis.
pub const HEAT_MAX: u64 = 200;
/// Designs per scenario kept for the background of the scatter plot (about).
pub const SAMPLE_MAX: u64 = 2000;

/// One design as the post-processing sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// Case id.
    pub case_id: u64,
    /// Variable values [SI], plan order.
    pub values: Vec<f64>,
    /// Objective at the ranking point.
    pub objective: f64,
    /// Largest rms secondary stroke [m].
    pub stroke: f64,
}

/// The heat-map data of one scenario: the objective per cell, a cell being one grid point or,
/// on a grid of more than [`HEAT_MAX`] points per axis, the lowest value of a block of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Heat {
    /// Values of the first variable along the rows.
    pub x: Vec<f64>,
    /// Values of the second variable along the columns.
    pub y: Vec<f64>,
    /// Objective at (x[i], y[j]) as `z[i * y.len() + j]` (NaN where every case failed).
    pub z: Vec<f64>,
    /// Grid points per cell along x and y (1, 1 without aggregation).
    pub per_cell: [u64; 2],
}

/// The cell coordinates of a grid axis of `v` in blocks of `stride` points: the value at the
/// middle of each block (in the variable's own scale).
fn cell_axis(v: &super::plan::DesignVar, stride: u64) -> Vec<f64> {
    if stride <= 1 || v.points < 2 {
        return (0..v.points).map(|i| v.grid_value(i)).collect();
    }
    (0..v.points.div_ceil(stride))
        .map(|b| {
            let (first, last) = (b * stride, ((b + 1) * stride).min(v.points) - 1);
            v.at((first + last) as f64 / 2.0 / (v.points - 1) as f64)
        })
        .collect()
}

/// Keeps the lower of a cell's value and `obj` (NaN until a case is seen).
fn lower(z: &mut f64, obj: f64) {
    if z.is_nan() || obj < *z {
        *z = obj;
    }
}

/// What one scenario's rows give.
#[derive(Debug, Clone)]
pub struct ScenarioSummary {
    /// Scenario index.
    pub scenario: usize,
    /// Best designs per ranking point, best first.
    pub best: Vec<Vec<Candidate>>,
    /// Pareto front per ranking point, by ascending objective.
    pub front: Vec<Vec<Candidate>>,
    /// (objective at the first ranking point, stroke) of a thinned sample of all designs.
    pub sample: Vec<(f64, f64)>,
    /// Whether `sample` is thinned (false: it holds every design that has an objective).
    pub thinned: bool,
    /// Heat-map data (two-variable grids, first ranking point).
    pub heat: Option<Heat>,
    /// Saltelli plans: the indices of every [`SENSITIVITY_OUTPUTS`] output (outer) and variable
    /// (inner, plan order).
    pub sensitivity: Option<Vec<Vec<Indices>>>,
    /// Cases seen.
    pub cases: u64,
    /// Failed cases.
    pub failed: u64,
}

/// Inserts `c` into a 2-D Pareto front sorted by ascending objective (strokes then strictly
/// descending); a dominated or duplicate candidate is dropped, candidates it dominates removed.
pub fn pareto_insert(front: &mut Vec<Candidate>, c: Candidate) {
    if pareto_rejects(front, c.objective, c.stroke) {
        return;
    }
    let pos = front.partition_point(|q| q.objective < c.objective);
    let mut end = pos;
    while end < front.len() && front[end].stroke >= c.stroke {
        end += 1;
    }
    front.splice(pos..end, std::iter::once(c));
}

/// True when a point (objective, stroke) is dominated by (or equal to) a point of the front.
fn pareto_rejects(front: &[Candidate], objective: f64, stroke: f64) -> bool {
    let pos = front.partition_point(|q| q.objective < objective);
    (pos > 0 && front[pos - 1].stroke <= stroke)
        || (pos < front.len() && front[pos].objective <= objective && front[pos].stroke <= stroke)
}

/// True when `best_insert` would drop a candidate with this objective.
fn best_rejects(best: &[Candidate], objective: f64, k: usize) -> bool {
    best.len() == k && best[k - 1].objective <= objective
}

/// Keeps the `k` best (lowest objective; earlier case first on ties), best first. A design
/// already kept (a Saltelli plan evaluates its first Sobol point d + 2 times) is kept once, as
/// its first case.
fn best_insert(best: &mut Vec<Candidate>, c: Candidate, k: usize) {
    if best_rejects(best, c.objective, k) {
        return;
    }
    let pos = best.partition_point(|q| q.objective <= c.objective);
    let tie = best.partition_point(|q| q.objective < c.objective);
    if best[tie..pos].iter().any(|q| q.values == c.values) {
        return;
    }
    best.insert(pos, c);
    best.truncate(k);
}

/// Feeds rows (without line breaks, header excluded, in id order) and returns each scenario's
/// summary when its last row has been seen.
#[derive(Debug)]
pub struct PostProcessor<'a> {
    plan: &'a Plan,
    layout: &'a Layout,
    current: Option<ScenarioSummary>,
    heat_stride: [u64; 2],
    /// [`Plan::heat_axes`].
    heat_axes: Option<[super::plan::GridAxis; 2]>,
    thinning: Thinning,
    line: usize,
    /// The (variable × speed) map of a [`Plan::is_var_speed_grid`] plan, over all scenarios.
    speed_heat: Option<Heat>,
    speed_stride: u64,
    /// [`Plan::speed_axis`].
    speed_axis: Option<super::plan::GridAxis>,
    /// Saltelli plans: the current scenario's sensitivity outputs, `[design * 5 + output]`.
    sens_values: Vec<f64>,
}

/// Which designs of a scenario go into the scatter plot's thinned sample (about
/// [`SAMPLE_MAX`]).
#[derive(Debug, Clone, PartialEq)]
enum Thinning {
    /// Every `n`-th design (sampled plans: their designs follow no grid).
    Every(u64),
    /// A sub-grid of a grid of two or more variables: `(points, kept)` per variable in plan
    /// order, a design kept when each of its grid indices is one of `kept` indices spread
    /// evenly from the first to the last ([`spread_index`]), so that the sample spans every
    /// variable's whole range. (Every `n`-th design of a 1000 × 1000 grid, n = 500, held only
    /// two values of the last variable.)
    SubGrid(Vec<(u64, u64)>, Vec<Vec<bool>>),
}

/// The most points of a variable whose kept indices are tabulated (one byte each).
const KEPT_TABLE: u64 = 1 << 20;

/// Whether grid index `i` of `n` is one of the `m` (1 ≤ m ≤ n) indices round(k (n−1)/(m−1)),
/// k = 0 … m−1, spread evenly from 0 to n−1 (both ends kept; only 0 when m = 1).
fn spread_index(i: u64, n: u64, m: u64) -> bool {
    if m <= 1 || n <= 1 {
        return i == 0;
    }
    let (a, b) = ((n - 1) as u128, (m - 1) as u128);
    let at = |k: u128| ((2 * k * a + b) / (2 * b)) as u64;
    let k = i as u128 * b / a;
    at(k) == i || (k < b && at(k + 1) == i)
}

impl Thinning {
    fn of(plan: &Plan) -> Thinning {
        if plan.file.method != Method::Grid || plan.vars.len() < 2 {
            return Thinning::Every((plan.designs / SAMPLE_MAX).max(1));
        }
        let mut axes: Vec<(u64, u64)> = plan.vars.iter().map(|v| (v.points, v.points)).collect();
        let kept = |axes: &[(u64, u64)]| axes.iter().map(|&(_, m)| m).fold(1u64, u64::saturating_mul);
        while kept(&axes) > SAMPLE_MAX {
            // Thin the axis that keeps the most points (the first of equals) by one point, at
            // once down to the next axis's count or the room the others leave, if larger.
            let k = (0..axes.len()).max_by_key(|&k| (axes[k].1, std::cmp::Reverse(k))).expect("two or more variables");
            let next = (0..axes.len()).filter(|&j| j != k).map(|j| axes[j].1).max().unwrap_or(1);
            let room = SAMPLE_MAX / (kept(&axes) / axes[k].1);
            axes[k].1 = (axes[k].1 - 1).min(next.max(room)).max(1);
        }
        let tables = axes
            .iter()
            .map(|&(n, m)| if n <= KEPT_TABLE { (0..n).map(|i| spread_index(i, n, m)).collect() } else { Vec::new() })
            .collect();
        Thinning::SubGrid(axes, tables)
    }

    /// True when every design is kept.
    fn keeps_all(&self) -> bool {
        match self {
            Thinning::Every(n) => *n <= 1,
            Thinning::SubGrid(axes, _) => axes.iter().all(|&(n, m)| m >= n),
        }
    }

    fn keeps(&self, d: u64) -> bool {
        match self {
            Thinning::Every(n) => d.is_multiple_of(*n),
            Thinning::SubGrid(axes, tables) => {
                let mut rest = d;
                for (&(n, m), table) in axes.iter().zip(tables).rev() {
                    let i = rest % n;
                    if !table.get(i as usize).copied().unwrap_or_else(|| spread_index(i, n, m)) {
                        return false;
                    }
                    rest /= n;
                }
                true
            }
        }
    }
}

impl<'a> PostProcessor<'a> {
    /// A post-processor for `plan`'s rows in `layout` (the plan's, or one `--columns` chose,
    /// holding at least [`Outcome::columns`]).
    pub fn new(plan: &'a Plan, layout: &'a Layout) -> Self {
        let stride = |n: u64| n.div_ceil(HEAT_MAX).max(1);
        let heat_stride = match plan.heat_axes() {
            Some([a, b]) => [stride(plan.vars[a].points), stride(plan.vars[b].points)],
            None => [1, 1],
        };
        let speed_stride = plan.speed_axis().map_or(1, |a| stride(plan.vars[a].points));
        let speed_heat = plan.speed_axis().map(|a| {
            let v = &plan.vars[a];
            let x = cell_axis(v, speed_stride);
            let y: Vec<f64> = plan.scenarios.iter().map(|s| s.speed_kmh).collect();
            let z = vec![f64::NAN; x.len() * y.len()];
            Heat { x, y, z, per_cell: [speed_stride, 1] }
        });
        PostProcessor {
            plan,
            layout,
            current: None,
            heat_stride,
            heat_axes: plan.heat_axes().map(|[a, b]| [plan.grid_axis(a), plan.grid_axis(b)]),
            thinning: Thinning::of(plan),
            line: 1,
            speed_heat,
            speed_stride,
            speed_axis: plan.speed_axis().map(|a| plan.grid_axis(a)),
            sens_values: Vec::new(),
        }
    }

    fn start(&self, s: usize) -> ScenarioSummary {
        let n = self.plan.rank_points.len();
        let heat = self.plan.heat_axes().map(|[a, b]| {
            let (x, y) = (
                cell_axis(&self.plan.vars[a], self.heat_stride[0]),
                cell_axis(&self.plan.vars[b], self.heat_stride[1]),
            );
            let z = vec![f64::NAN; x.len() * y.len()];
            Heat { x, y, z, per_cell: self.heat_stride }
        });
        ScenarioSummary {
            scenario: s,
            best: vec![Vec::new(); n],
            front: vec![Vec::new(); n],
            sample: Vec::new(),
            thinned: !self.thinning.keeps_all(),
            heat,
            sensitivity: None,
            cases: 0,
            failed: 0,
        }
    }

    /// Ends the current scenario: its summary, with the sensitivity indices of a Saltelli plan.
    fn close(&mut self) -> Option<ScenarioSummary> {
        let mut done = self.current.take()?;
        if self.plan.file.method == Method::Saltelli {
            let k = SENSITIVITY_OUTPUTS.len();
            let d = self.plan.vars.len();
            done.sensitivity =
                Some(saltelli::estimate(&self.sens_values, d, k, self.plan.file.seed, saltelli::RESAMPLES));
        }
        Some(done)
    }

    /// Feeds one row of cases.csv (without its line break); returns the summary of the previous
    /// scenario when this row starts a new one.
    pub fn feed(&mut self, row: &str) -> Result<Option<ScenarioSummary>> {
        self.line += 1;
        let f: Vec<&str> = row.split(',').collect();
        let bad = |m: &str| Error::parse("cases.csv", self.line, m.to_string());
        if f.len() != self.layout.len() {
            return Err(bad("wrong number of fields"));
        }
        let id: u64 = f[0].parse().map_err(|_| bad("case id is not a number"))?;
        if f[self.layout.status()] != "ok" {
            return Ok(self.add(&Outcome::failed(id)));
        }
        let layout = self.layout;
        let o = Outcome::read(self.plan, id, true, |k| match layout.position(k) {
            Some(c) => f[c].parse::<f64>().map_err(|_| bad(&format!("{} is not a number", k.name()))),
            None => Err(bad(&format!("no {} column", k.name()))),
        })?;
        Ok(self.add(&o))
    }

    /// Adds one case (in id order); returns the summary of the previous scenario when this case
    /// starts a new one.
    pub fn add(&mut self, o: &Outcome) -> Option<ScenarioSummary> {
        let (s, d) = self.plan.split_id(o.case_id);
        let mut done = None;
        if self.current.as_ref().map(|c| c.scenario) != Some(s) {
            done = self.close();
            self.current = Some(self.start(s));
            if self.plan.file.method == Method::Saltelli {
                self.sens_values.clear();
                self.sens_values.resize(self.plan.designs as usize * SENSITIVITY_OUTPUTS.len(), f64::NAN);
            }
        }
        let plan = self.plan;
        let cur = self.current.as_mut().expect("set above");
        cur.cases += 1;
        if !o.ok {
            cur.failed += 1;
            return done;
        }
        if plan.file.method == Method::Saltelli {
            let k = SENSITIVITY_OUTPUTS.len();
            self.sens_values[d as usize * k..(d as usize + 1) * k].copy_from_slice(&o.sensitivity);
        }
        let mut values: Option<Vec<f64>> = None;
        for r in 0..plan.rank_points.len() {
            let obj = o.objective[r];
            if !obj.is_finite() {
                continue;
            }
            if r == 0 {
                if let Some(h) = &mut self.speed_heat {
                    let ny = h.y.len();
                    let i = self.speed_axis.map_or(d, |a| a.index(d));
                    lower(&mut h.z[(i / self.speed_stride) as usize * ny + s], obj);
                }
                if self.thinning.keeps(d) {
                    cur.sample.push((obj, o.stroke));
                }
                if let (Some(h), Some([a, b])) = (&mut cur.heat, self.heat_axes) {
                    let st = self.heat_stride;
                    let (i, j) = (a.index(d), b.index(d));
                    let ny = h.y.len();
                    lower(&mut h.z[(i / st[0]) as usize * ny + (j / st[1]) as usize], obj);
                }
            }
            if best_rejects(&cur.best[r], obj, plan.best) && pareto_rejects(&cur.front[r], obj, o.stroke) {
                continue;
            }
            let v = values
                .get_or_insert_with(|| {
                    let mut v = vec![0.0; plan.vars.len()];
                    plan.design_values(d, &mut v);
                    v
                })
                .clone();
            let c = Candidate { case_id: o.case_id, values: v, objective: obj, stroke: o.stroke };
            best_insert(&mut cur.best[r], c.clone(), plan.best);
            pareto_insert(&mut cur.front[r], c);
        }
        done
    }

    /// Takes the (variable × speed) map of a [`Plan::is_var_speed_grid`] plan (`None` for
    /// other plans, or when taken already).
    pub fn take_speed_heat(&mut self) -> Option<Heat> {
        self.speed_heat.take()
    }

    /// The last scenario's summary.
    pub fn finish(mut self) -> Option<ScenarioSummary> {
        self.close()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(id: u64, o: f64, s: f64) -> Candidate {
        Candidate { case_id: id, values: vec![id as f64], objective: o, stroke: s }
    }

    #[test]
    fn pareto_front_matches_brute_force() {
        // Brute force: a point is on the front when no other point is ≤ in both and < in one.
        let mut rng = crate::rng::SplitMix64::new(7);
        let pts: Vec<Candidate> = (0..400)
            .map(|i| {
                let a = (rng.next_u64() % 50) as f64;
                let b = (rng.next_u64() % 50) as f64;
                c(i, a, b)
            })
            .collect();
        let mut front = Vec::new();
        for p in &pts {
            pareto_insert(&mut front, p.clone());
        }
        let mut want: Vec<(f64, f64)> = pts
            .iter()
            .filter(|p| {
                !pts.iter().any(|q| {
                    q.objective <= p.objective
                        && q.stroke <= p.stroke
                        && (q.objective < p.objective || q.stroke < p.stroke)
                })
            })
            .map(|p| (p.objective, p.stroke))
            .collect();
        want.sort_by(|a, b| a.0.total_cmp(&b.0));
        want.dedup_by(|a, b| a.0.to_bits() == b.0.to_bits() && a.1.to_bits() == b.1.to_bits());
        let got: Vec<(f64, f64)> = front.iter().map(|p| (p.objective, p.stroke)).collect();
        assert_eq!(got, want);
    }

    #[test]
    fn outcomes_from_the_workers_and_rows_read_back_give_the_same_summaries() {
        // The sweep post-processes the workers' outcomes; resume and merge read rows back. The
        // floats round-trip, so both must agree bit for bit.
        use crate::sweep::rows::{format_batch_into, PreparedScenario, RowForm};
        let plan = crate::sweep::Plan::from_toml_str(
            "name='p'\ntrains=['crh2','ice3']\nmethod='grid'\npoints=9\nbest=3\n[scenario]\npoints=['max','centre']\n\
             [vars.k2z]\nmin=0.1e6\nmax=1e6\n[vars.c2z]\nmin=20e3\nmax=200e3\nscale='linear'\n",
            "p",
        )
        .unwrap();
        let prepared = (0..2).map(|s| (s, PreparedScenario::prepare(&plan, s))).collect();
        let mut parts = Vec::new();
        format_batch_into(&plan, plan.layout(), RowForm::Text, &prepared, 0..plan.total(), &mut parts, &|_| {});
        let (mut a, mut b) = (PostProcessor::new(&plan, plan.layout()), PostProcessor::new(&plan, plan.layout()));
        let (mut sa, mut sb) = (Vec::new(), Vec::new());
        for part in &parts {
            for o in &part.outcomes {
                sa.extend(a.add(o));
            }
            for row in part.rows.lines() {
                sb.extend(b.feed(row).unwrap());
            }
        }
        sa.extend(a.finish());
        sb.extend(b.finish());
        assert_eq!(sa.len(), 2);
        assert_eq!(format!("{sa:?}"), format!("{sb:?}"));
        assert_eq!(sa[0].best[0].len(), 3);
        assert!(sa[0].heat.as_ref().unwrap().z.iter().all(|z| z.is_finite()));
    }

    /// The distinct grid indices of each variable among the designs of the scatter sample of a
    /// one-scenario grid plan with `points` per variable (the objective carries the design).
    fn sampled_indices(points: &[u64]) -> (usize, Vec<std::collections::BTreeSet<u64>>) {
        let mut toml = format!("name='p'\ntrains=['thalys']\nmethod='grid'\npoints={}\n", points[0]);
        // In the plan's (canonical) order, within 0.001x-1000x of Thalys's baseline.
        for (k, (name, min, max)) in [("k1z", 1e6, 4e6), ("c1z", 1e4, 1e5), ("k2z", 1e6, 4e6), ("c2z", 1e4, 1e5)]
            .iter()
            .enumerate()
            .take(points.len())
        {
            toml += &format!("[vars.{name}]\nmin={min}\nmax={max}\npoints={}\n", points[k]);
        }
        let plan = crate::sweep::Plan::from_toml_str(&toml, "p").unwrap();
        let mut post = PostProcessor::new(&plan, plan.layout());
        let designs: u64 = points.iter().product();
        for d in 0..designs {
            let mut objective = [f64::NAN; MAX_RANK];
            objective[0] = d as f64;
            post.add(&Outcome { case_id: d, ok: true, objective, stroke: 1.0, sensitivity: [f64::NAN; 5] });
        }
        let sample = post.finish().unwrap().sample;
        let mut distinct = vec![std::collections::BTreeSet::new(); points.len()];
        for &(o, _) in &sample {
            let mut rest = o as u64;
            for k in (0..points.len()).rev() {
                distinct[k].insert(rest % points[k]);
                rest /= points[k];
            }
        }
        (sample.len(), distinct)
    }

    /// The number of distinct indices per variable, checking that both ends are among them.
    fn spans(points: &[u64], distinct: &[std::collections::BTreeSet<u64>]) -> Vec<usize> {
        for (k, set) in distinct.iter().enumerate() {
            assert!(set.contains(&0) && set.contains(&(points[k] - 1)), "variable {k}: {set:?}");
        }
        distinct.iter().map(|s| s.len()).collect()
    }

    #[test]
    fn spread_indices_keep_both_ends_evenly_spaced() {
        let kept = |n: u64, m: u64| (0..n).filter(|&i| spread_index(i, n, m)).collect::<Vec<_>>();
        // round(k · 13/6), k = 0 … 6.
        assert_eq!(kept(14, 7), vec![0, 2, 4, 7, 9, 11, 13]);
        assert_eq!(kept(14, 14), (0..14).collect::<Vec<_>>());
        assert_eq!(kept(14, 2), vec![0, 13]);
        assert_eq!(kept(14, 1), vec![0]);
        assert_eq!(kept(1, 1), vec![0]);
        for (n, m) in [(1000, 44), (1000, 999), (3, 2), (1_000_000, 2000), (7, 6)] {
            assert_eq!(kept(n, m).len() as u64, m, "n {n} m {m}");
        }
    }

    #[test]
    fn the_scatter_sample_of_a_grid_spans_every_variable() {
        // Every 500th design of a 1000 × 1000 grid held two values of the second variable, so
        // pareto.svg drew two lines of designs far from the front.
        // Each variable's first and last value are kept (a stride had dropped the last).
        for points in [&[1000, 1000][..], &[60, 3, 40], &[14, 14, 14, 14], &[230, 205], &[1000, 1]] {
            let (n, distinct) = sampled_indices(points);
            let k = spans(points, &distinct);
            assert!(
                (1000..=SAMPLE_MAX as usize).contains(&n) || n == points.iter().product::<u64>() as usize,
                "{points:?}: {n} designs sampled"
            );
            assert_eq!(n, k.iter().product::<usize>(), "{points:?}: a sub-grid");
            for (j, &p) in points.iter().enumerate() {
                assert!(k[j] as u64 == p || k[j] >= 6, "{points:?}: {k:?}");
            }
        }
        // Small grids keep every design.
        let (n, distinct) = sampled_indices(&[40, 50]);
        assert_eq!((n, spans(&[40, 50], &distinct)), (2000, vec![40, 50]));
    }

    #[test]
    fn best_keeps_the_lowest_with_earliest_ties() {
        let mut b = Vec::new();
        for (i, o) in [5.0, 3.0, 3.0, 9.0, 1.0, 3.0].iter().enumerate() {
            best_insert(&mut b, c(i as u64, *o, 0.0), 3);
        }
        assert_eq!(b.iter().map(|x| x.case_id).collect::<Vec<_>>(), vec![4, 1, 2]);
    }

    #[test]
    fn best_lists_a_repeated_design_once() {
        // A Saltelli plan evaluates its first Sobol point d + 2 times (A, B and every A_B^(i)
        // share it): best.csv listed the same design d + 2 times. Equal objectives of distinct
        // designs are all kept.
        let mut b = Vec::new();
        let with = |id: u64, o: f64, v: f64| Candidate { case_id: id, values: vec![v, 2.0], objective: o, stroke: 0.0 };
        for (id, o, v) in [(0, 1.0, 7.0), (5, 1.0, 7.0), (9, 1.0, 8.0), (12, 2.0, 7.5), (20, 1.0, 7.0), (31, 0.5, 1.0)]
        {
            best_insert(&mut b, with(id, o, v), 4);
        }
        assert_eq!(b.iter().map(|x| x.case_id).collect::<Vec<_>>(), vec![31, 0, 9, 12]);
    }

    #[test]
    fn a_grid_variable_of_one_point_is_held_and_the_heat_map_steps_through_the_others() {
        // A grid over c1z (3 points), k2z (1 point) and c2z (4 points) steps through two
        // variables: its heat map is c1z × c2z, each cell the design with those grid indices
        // (the one-point variable had made it a three-variable grid: no heat map; and a
        // two-variable grid with one point on a variable painted one column).
        let plan = crate::sweep::Plan::from_toml_str(
            "name='p'\ntrains=['thalys']\nmethod='grid'\npoints=3\n[vars.c1z]\nmin=1e4\nmax=1e5\n\
             [vars.k2z]\nmin=1e5\nmax=1e6\npoints=1\n[vars.c2z]\nmin=1e4\nmax=1e5\npoints=4\n",
            "p",
        )
        .unwrap();
        assert_eq!((plan.grid_axes(), plan.heat_axes(), plan.speed_axis()), (vec![0, 2], Some([0, 2]), None));
        assert!(plan.is_two_variable_grid());
        let mut post = PostProcessor::new(&plan, plan.layout());
        for d in 0..12 {
            let mut objective = [f64::NAN; MAX_RANK];
            objective[0] = d as f64;
            post.add(&Outcome { case_id: d, ok: true, objective, stroke: 1.0, sensitivity: [f64::NAN; 5] });
        }
        let heat = post.finish().unwrap().heat.unwrap();
        assert_eq!((heat.x.len(), heat.y.len()), (3, 4));
        // Design d = 4 i + j (k2z's one index is 0): cell (i, j) holds d.
        assert_eq!(heat.z, (0..12).map(|d| d as f64).collect::<Vec<_>>());
        for d in 0..12 {
            // Points 3, 1, 4: design d = 4 i + j.
            let want = [d / 4, 0, d % 4];
            for (k, &w) in want.iter().enumerate() {
                assert_eq!(plan.grid_axis(k).index(d), w, "design {d} variable {k}");
            }
        }
        let mut v = [0.0; 3];
        plan.design_values(6, &mut v);
        assert_eq!((v[0], v[2]), (heat.x[1], heat.y[2]));
        assert!((v[1] - (1e5_f64 * 1e6).sqrt()).abs() < 1e-6 * v[1], "k2z held at the middle of its log range");

        // A two-variable grid with one point on a variable is a one-variable grid: over several
        // speeds it gets the variable × speed map, and no two-variable heat map.
        let plan = crate::sweep::Plan::from_toml_str(
            "name='p'\ntrains=['thalys']\nmethod='grid'\npoints=5\n[vars.c1z]\nmin=1e4\nmax=1e5\npoints=1\n\
             [vars.c2z]\nmin=1e4\nmax=1e5\n[scenario]\nspeeds_kmh=[250,300]\n",
            "p",
        )
        .unwrap();
        assert_eq!((plan.heat_axes(), plan.speed_axis()), (None, Some(1)));
        let mut post = PostProcessor::new(&plan, plan.layout());
        for id in 0..10 {
            let mut objective = [f64::NAN; MAX_RANK];
            objective[0] = id as f64;
            let o = Outcome { case_id: id, ok: true, objective, stroke: 1.0, sensitivity: [f64::NAN; 5] };
            assert!(post.add(&o).is_none_or(|s| s.heat.is_none()));
        }
        let h = post.take_speed_heat().unwrap();
        assert!(post.finish().unwrap().heat.is_none());
        // Cell (design j, speed s) holds case 5 s + j.
        assert_eq!(h.z, vec![0.0, 5.0, 1.0, 6.0, 2.0, 7.0, 3.0, 8.0, 4.0, 9.0]);
    }
}
