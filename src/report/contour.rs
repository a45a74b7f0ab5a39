//! Contour lines of a gridded field by marching squares: the segments where a bilinear
//! interpolant of `z` crosses a level, in the grid's own coordinates (log or linear as the
//! caller transformed them), and the same joined into polylines (one SVG path per line instead
//! of one per cell). Cells with a non-finite corner are skipped.

/// A line segment `((x0, y0), (x1, y1))`.
pub type Segment = ((f64, f64), (f64, f64));

/// The segments of level `level` of `z` on the grid `xs` × `ys`, `z[i * ys.len() + j]` the
/// value at (`xs[i]`, `ys[j]`).
pub fn segments(xs: &[f64], ys: &[f64], z: &[f64], level: f64) -> Vec<Segment> {
    let (nx, ny) = (xs.len(), ys.len());
    let at = |i: usize, j: usize| z[i * ny + j];
    let mut out = Vec::new();
    for i in 0..nx.saturating_sub(1) {
        for j in 0..ny.saturating_sub(1) {
            // Corners counter-clockwise from (i, j).
            let c = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
            let v = c.map(|(a, b)| at(a, b));
            let above = v.map(|x| x >= level);
            // Most cells lie wholly on one side of the level (a NaN compares as below).
            if above == [above[0]; 4] || v.iter().any(|x| !x.is_finite()) {
                continue;
            }
            let p = c.map(|(a, b)| (xs[a], ys[b]));
            // Crossing point on edge k (corner k to corner k+1).
            // Interpolated from the corner of lower index, so the cells on both sides of an
            // edge compute the same point bit for bit.
            let cross = |k: usize| {
                let (a, b) = if c[k] < c[(k + 1) % 4] { (k, (k + 1) % 4) } else { ((k + 1) % 4, k) };
                let t = (level - v[a]) / (v[b] - v[a]);
                (p[a].0 + t * (p[b].0 - p[a].0), p[a].1 + t * (p[b].1 - p[a].1))
            };
            let mut edges = [0; 4];
            let mut n = 0;
            for k in (0..4).filter(|&k| above[k] != above[(k + 1) % 4]) {
                edges[n] = k;
                n += 1;
            }
            match n {
                2 => out.push((cross(edges[0]), cross(edges[1]))),
                4 => {
                    // A saddle: the centre value decides which corners connect.
                    let centre = v.iter().sum::<f64>() / 4.0;
                    if (centre >= level) == above[0] {
                        out.push((cross(0), cross(1)));
                        out.push((cross(2), cross(3)));
                    } else {
                        out.push((cross(3), cross(0)));
                        out.push((cross(1), cross(2)));
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// The polylines of level `level` of `z` (the [`segments`] joined end to end; a closed line
/// ends where it starts).
pub fn lines(xs: &[f64], ys: &[f64], z: &[f64], level: f64) -> Vec<Vec<(f64, f64)>> {
    use std::collections::HashMap;
    let segs = segments(xs, ys, z, level);
    // Both cells of an edge compute its crossing bit for bit alike (see `segments`).
    let key = |p: (f64, f64)| (p.0.to_bits(), p.1.to_bits());
    let mut at: HashMap<(u64, u64), Vec<usize>> = HashMap::new();
    for (k, (a, b)) in segs.iter().enumerate() {
        at.entry(key(*a)).or_default().push(k);
        at.entry(key(*b)).or_default().push(k);
    }
    let mut used = vec![false; segs.len()];
    // The unused segment touching `p` and its other end.
    let mut next = |p: (f64, f64), used: &mut Vec<bool>| -> Option<(f64, f64)> {
        let list = at.get_mut(&key(p))?;
        let pos = list.iter().position(|&k| !used[k])?;
        let k = list.swap_remove(pos);
        used[k] = true;
        let (a, b) = segs[k];
        Some(if key(a) == key(p) { b } else { a })
    };
    let mut out = Vec::new();
    for k in 0..segs.len() {
        if used[k] {
            continue;
        }
        used[k] = true;
        let (a, b) = segs[k];
        let mut fwd = vec![a, b];
        while let Some(p) = next(*fwd.last().expect("two points"), &mut used) {
            fwd.push(p);
        }
        let mut back = Vec::new();
        while let Some(p) = next(*back.last().unwrap_or(&a), &mut used) {
            back.push(p);
        }
        back.reverse();
        back.extend(fwd);
        out.push(back);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_gives_the_straight_line_of_its_level() {
        // z = x + 2y on [0, 3] x [0, 2]: the level 3 is the line x = 3 - 2y.
        let xs = [0.0, 1.0, 2.0, 3.0];
        let ys = [0.0, 1.0, 2.0];
        let z: Vec<f64> = xs.iter().flat_map(|x| ys.iter().map(move |y| x + 2.0 * y)).collect();
        let s = segments(&xs, &ys, &z, 3.0);
        assert!(!s.is_empty());
        for ((x0, y0), (x1, y1)) in s {
            assert!((x0 + 2.0 * y0 - 3.0).abs() < 1e-12 && (x1 + 2.0 * y1 - 3.0).abs() < 1e-12);
        }
    }

    #[test]
    fn a_bowl_gives_a_closed_ring_around_its_minimum() {
        // z = x^2 + y^2 on [-2, 2]^2: every crossing of the level 1.05 (no grid node on it) lies
        // on a polygon inscribed in the circle of radius sqrt(1.05), within the interpolation
        // error of the 0.1 grid.
        let g: Vec<f64> = (0..41).map(|k| -2.0 + 0.1 * k as f64).collect();
        let z: Vec<f64> = g.iter().flat_map(|x| g.iter().map(move |y| x * x + y * y)).collect();
        let s = segments(&g, &g, &z, 1.05);
        for ((x0, y0), _) in &s {
            assert!(((x0 * x0 + y0 * y0).sqrt() - 1.05f64.sqrt()).abs() < 0.01);
        }
        // Closed: every end point is the start of another segment or its own end (each point
        // appears exactly twice).
        let key = |p: (f64, f64)| ((p.0 * 1e9).round() as i64, (p.1 * 1e9).round() as i64);
        let mut count = std::collections::HashMap::new();
        for (a, b) in &s {
            *count.entry(key(*a)).or_insert(0) += 1;
            *count.entry(key(*b)).or_insert(0) += 1;
        }
        assert!(count.values().all(|&c| c == 2), "an open contour");
        // Joined: one closed polyline through every segment.
        let l = lines(&g, &g, &z, 1.05);
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].len(), s.len() + 1);
        assert_eq!(key(l[0][0]), key(*l[0].last().unwrap()));
    }

    #[test]
    fn a_plane_gives_one_open_line() {
        let xs: Vec<f64> = (0..20).map(f64::from).collect();
        let z: Vec<f64> = xs.iter().flat_map(|x| xs.iter().map(move |y| x - y)).collect();
        let l = lines(&xs, &xs, &z, 0.5);
        assert_eq!(l.len(), 1);
        assert_eq!(l[0].len(), segments(&xs, &xs, &z, 0.5).len() + 1);
    }

    #[test]
    fn cells_with_a_missing_value_are_skipped() {
        let z = [0.0, f64::NAN, 2.0, 3.0];
        assert!(segments(&[0.0, 1.0], &[0.0, 1.0], &z, 1.5).is_empty());
    }
}
