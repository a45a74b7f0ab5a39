//! Non-negative least squares (Lawson–Hanson), for the Lagrange multipliers of SPEC §6.

/// min ‖A μ − b‖ over μ ≥ 0 (Lawson & Hanson, "Solving Least Squares Problems", 1974, ch. 23),
/// for the small systems of the multipliers (A given by its columns, each of length m).
/// Returns μ (zeros for an empty or non-finite system).
pub fn nnls(columns: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let k = columns.len();
    let m = b.len();
    let mut x = vec![0.0; k];
    if k == 0
        || m == 0
        || columns.iter().any(|c| c.len() != m || c.iter().any(|v| !v.is_finite()))
        || b.iter().any(|v| !v.is_finite())
    {
        return x;
    }
    let scale = b.iter().chain(columns.iter().flatten()).fold(0.0f64, |s, v| s.max(v.abs())).max(1e-300);
    let tol = 1e-12 * scale * scale * (m * k) as f64;
    let residual =
        |x: &[f64]| -> Vec<f64> { (0..m).map(|r| b[r] - (0..k).map(|j| columns[j][r] * x[j]).sum::<f64>()).collect() };
    let gradient = |x: &[f64]| -> Vec<f64> {
        let res = residual(x);
        (0..k).map(|j| (0..m).map(|r| columns[j][r] * res[r]).sum()).collect()
    };
    // Least squares on the passive set (SVD-based, minimum norm when rank deficient).
    let ls = |passive: &[bool]| -> Vec<f64> {
        let idx: Vec<usize> = (0..k).filter(|&j| passive[j]).collect();
        let mut s = vec![0.0; k];
        if idx.is_empty() {
            return s;
        }
        let a = nalgebra::DMatrix::from_fn(m, idx.len(), |r, c| columns[idx[c]][r]);
        let rhs = nalgebra::DVector::from_column_slice(b);
        let svd = a.svd(true, true);
        if let Ok(sol) = svd.solve(&rhs, 1e-12 * scale) {
            for (c, &j) in idx.iter().enumerate() {
                s[j] = sol[c];
            }
        }
        s
    };
    let mut passive = vec![false; k];
    let mut w = gradient(&x);
    for _outer in 0..3 * k + 3 {
        let candidate = (0..k).filter(|&j| !passive[j]).max_by(|&a, &b| w[a].total_cmp(&w[b]));
        let Some(j) = candidate else { break };
        if w[j] <= tol {
            break;
        }
        passive[j] = true;
        for _inner in 0..3 * k + 3 {
            let s = ls(&passive);
            if (0..k).filter(|&i| passive[i]).all(|i| s[i] > 0.0) {
                x = s;
                break;
            }
            let mut alpha = f64::INFINITY;
            for i in (0..k).filter(|&i| passive[i] && s[i] <= 0.0) {
                let d = x[i] - s[i];
                if d > 0.0 {
                    alpha = alpha.min(x[i] / d);
                }
            }
            if !alpha.is_finite() {
                alpha = 0.0;
            }
            for i in 0..k {
                x[i] += alpha * (s[i] - x[i]);
                if passive[i] && x[i] <= 1e-15 * scale {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
            if !passive.iter().any(|&p| p) {
                break;
            }
        }
        w = gradient(&x);
    }
    x.iter().map(|v| v.max(0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_matches_hand_solved_cases() {
        // A = I, b = (1, −2): μ = (1, 0) (the negative component is clamped; hand-solved).
        let mu = nnls(&[vec![1.0, 0.0], vec![0.0, 1.0]], &[1.0, -2.0]);
        assert!((mu[0] - 1.0).abs() < 1e-12 && mu[1].abs() < 1e-12, "{mu:?}");
        // One column a = (1, 1), b = (1, 3): μ = a·b/‖a‖² = 2.
        let mu = nnls(&[vec![1.0, 1.0]], &[1.0, 3.0]);
        assert!((mu[0] - 2.0).abs() < 1e-12);
        // Columns (1, 0), (1, 1), b = (0, 1): the unconstrained LS solution (−1, 1) is infeasible;
        // NNLS: μ1 = 0, μ2 = argmin ‖μ (1, 1) − (0, 1)‖ = 0.5, residual 1/√2; the other
        // one-column option (μ1 ≥ 0 alone) gives residual 1 (hand-solved by enumeration).
        let mu = nnls(&[vec![1.0, 0.0], vec![1.0, 1.0]], &[0.0, 1.0]);
        assert!(mu[0].abs() < 1e-12 && (mu[1] - 0.5).abs() < 1e-12, "{mu:?}");
        // Exact positive solution of a square system: A = [[2, 1], [1, 3]], b = A (1, 2).
        let mu = nnls(&[vec![2.0, 1.0], vec![1.0, 3.0]], &[4.0, 7.0]);
        assert!((mu[0] - 1.0).abs() < 1e-10 && (mu[1] - 2.0).abs() < 1e-10, "{mu:?}");
    }
}
