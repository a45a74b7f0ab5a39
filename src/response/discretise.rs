//! Time-step limits and exact discretisation of the time-domain model (SPEC §2.3): the state
//! `x = [q; q̇ − M⁻¹C_w z_w]` obeys `ẋ = A x + B̃ z_w` with
//! `B̃ = [M⁻¹C_w; M⁻¹(K_w − C M⁻¹C_w)]`, which needs no input derivative and stays continuous
//! when an input jumps (the damper impulse `q̇(t⁺) = q̇(t⁻) + M⁻¹C_w Δz_w` is then exact).
//!
//! Discretisation with the matrix exponential of an augmented matrix, computed once per run:
//! zero-order hold `x_{k+1} = Φ x_k + Γ₀ u_k` for piecewise-constant inputs, first-order hold
//! `x_{k+1} = Φ x_k + (Γ₀ − Γ₁) u_k + Γ₁ u_{k+1}` for piecewise-linear inputs, with
//! `exp([[A h, B h, 0], [0, 0, I], [0, 0, 0]]) = [[Φ, Γ₀, Γ₁], …]`. This file holds the
//! continuous systems (the full 12-state one and the four blocks of SPEC §1: bounce pair, pitch
//! pair, two bogie-pitch scalars; for a flexible body, SPEC §9, the full 14-state one and the
//! bounce triple (z_c, z̄_b, q_b) in place of the bounce pair), their discretisation, and the
//! limits `dt_max` and the step count (the modal analysis includes the bending eigenvalue, so
//! dt_max covers it); the steppers are in [`crate::response::step`]. With SPEC §10's elements
//! the system is the first-order one with one state per series branch (`ElementSystem`, sizes
//! known at run time, `discretise_dyn`); dt_max and the run-in then come from its eigenvalues
//! (the modal analysis with the branch states, extra real roots included).

use crate::error::{Error, Result};
use crate::excitation::inputs::Hold;
use crate::model::{Block1, Block2, Block3, Vehicle};
use nalgebra::{DMatrix, SMatrix};

/// Largest eigenvalue modulus `max_i |λ_i|` of the first-order system [rad/s] and the
/// slowest decay time `1 / min_i(−Re λ_i)` [s], from the modal analysis of SPEC §1
/// ([`crate::model::modal::modes`]).
pub(crate) fn eigen_limits(vehicle: &Vehicle) -> (f64, f64) {
    let m = crate::model::modal::modes(vehicle);
    (m.eigenvalues_max_abs(), -1.0 / m.max_real_part())
}

/// Largest allowed time step [s] (SPEC §2.3): `1 / (20 · max|λ| / 2π)`, and for track inputs at
/// most `λ_min / (10 v)` (`track = Some((lambda_min_m, speed_m_s))`).
pub fn dt_max(vehicle: &Vehicle, track: Option<(f64, f64)>) -> f64 {
    let (max_abs, _) = eigen_limits(vehicle);
    let modal = 2.0 * std::f64::consts::PI / (20.0 * max_abs);
    match track {
        Some((lambda_min, v)) => modal.min(lambda_min / (10.0 * v)),
        None => modal,
    }
}

/// Checks `dt` against (0, dt_max]; the error gives dt_max.
pub fn check_dt(vehicle: &Vehicle, dt: f64, track: Option<(f64, f64)>) -> Result<()> {
    let limit = dt_max(vehicle, track);
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("dt", dt, format!("a time step > 0 s and at most dt_max = {limit:.6e} s")));
    }
    if dt > limit * (1.0 + 1e-12) {
        let why = match track {
            Some(_) => "1/(20 · largest modal frequency), and λ_min/(10 v) for track inputs",
            None => "1/(20 · largest modal frequency)",
        };
        return Err(Error::invalid("dt", dt, format!("at most dt_max = {limit:.6e} s ({why}, SPEC §2.3)")));
    }
    Ok(())
}

/// Number of steps `n = duration/dt`; an error unless `duration > 0`, it is an integer multiple
/// of `dt` (relative mismatch ≤ 1e-9) and `n` ≤ [`crate::limits::TIME_STEPS`].
pub fn step_count(duration: f64, dt: f64) -> Result<usize> {
    if !(duration.is_finite() && duration > 0.0) {
        return Err(Error::invalid("duration", duration, "a finite duration > 0 s"));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::invalid("dt", dt, "a time step > 0 s"));
    }
    let n = (duration / dt).round();
    if n > crate::limits::TIME_STEPS {
        return Err(Error::invalid(
            "dt",
            crate::limits::num(dt),
            format!(
                "at least duration / {:e} = {} s (at most {:e} time steps per run)",
                crate::limits::TIME_STEPS,
                crate::limits::num(duration / crate::limits::TIME_STEPS),
                crate::limits::TIME_STEPS
            ),
        ));
    }
    if n < 1.0 || (n * dt - duration).abs() > 1e-9 * duration {
        return Err(Error::invalid("duration", duration, format!("a whole multiple of dt = {dt} s")));
    }
    Ok(n as usize)
}

/// Discrete system `x_{k+1} = Φ x_k + G₀ u_k + G₁ u_{k+1}`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Disc<const N: usize, const M: usize> {
    /// Φ = e^{A h}.
    pub(crate) phi: SMatrix<f64, N, N>,
    /// G₀ = Γ₀ − Γ₁ (ZOH: Γ₀).
    pub(crate) g0: SMatrix<f64, N, M>,
    /// G₁ = Γ₁ (ZOH: 0).
    pub(crate) g1: SMatrix<f64, N, M>,
}

/// Exact discretisation of `ẋ = a x + b u` at step `h` [s] for inputs held as `hold` says.
pub(crate) fn discretise<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    h: f64,
    hold: Hold,
) -> Disc<N, M> {
    let d =
        discretise_dyn(&DMatrix::from_fn(N, N, |i, j| a[(i, j)]), &DMatrix::from_fn(N, M, |i, j| b[(i, j)]), h, hold);
    Disc {
        phi: SMatrix::from_fn(|i, j| d.phi[(i, j)]),
        g0: SMatrix::from_fn(|i, j| d.g0[(i, j)]),
        g1: SMatrix::from_fn(|i, j| d.g1[(i, j)]),
    }
}

/// [`Disc`] with sizes known at run time (the first-order system of SPEC §10's elements).
#[derive(Debug, Clone)]
pub(crate) struct DiscDyn {
    /// Φ = e^{A h}.
    pub(crate) phi: DMatrix<f64>,
    /// G₀ = Γ₀ − Γ₁ (ZOH: Γ₀).
    pub(crate) g0: DMatrix<f64>,
    /// G₁ = Γ₁ (ZOH: 0).
    pub(crate) g1: DMatrix<f64>,
}

/// [`discretise`] for matrices sized at run time (`a` n × n, `b` n × m).
pub(crate) fn discretise_dyn(a: &DMatrix<f64>, b: &DMatrix<f64>, h: f64, hold: Hold) -> DiscDyn {
    let (n, m) = (a.nrows(), b.ncols());
    let size = match hold {
        Hold::Zero => n + m,
        Hold::FirstOrder => n + 2 * m,
    };
    let mut aug = DMatrix::<f64>::zeros(size, size);
    for i in 0..n {
        for j in 0..n {
            aug[(i, j)] = a[(i, j)] * h;
        }
        for j in 0..m {
            aug[(i, n + j)] = b[(i, j)] * h;
        }
    }
    if hold == Hold::FirstOrder {
        for j in 0..m {
            aug[(n + j, n + m + j)] = 1.0;
        }
    }
    let e = aug.exp();
    let phi = e.view((0, 0), (n, n)).into_owned();
    let gam0 = e.view((0, n), (n, m)).into_owned();
    let gam1 = match hold {
        Hold::FirstOrder => e.view((0, n + m), (n, m)).into_owned(),
        Hold::Zero => DMatrix::zeros(n, m),
    };
    DiscDyn { phi, g0: &gam0 - &gam1, g1: gam1 }
}

/// The first-order system of SPEC §10's elements in the no-derivative form of SPEC §2.3: with
/// `x = [q, q̇, y]` ([`Vehicle::first_order`]: `ẋ = A x + B_z z_w + B_ż z_w'`) the state
/// `x̃ = x − E z_w`, `E = B_ż` (non-zero only in the q̇ rows of the bogies: `M⁻¹C_w` of the ideal
/// primary dampers; zero when the primary dampers sit on bushes), obeys
/// `x̃' = A x̃ + (A E + B_z) z_w`: no input derivative, continuous at a jump (an ideal damper's
/// impulse is exact, a damper on bushes passes none). For the ideal model this is the
/// `B̃ = [M⁻¹C_w; M⁻¹(K_w − C M⁻¹C_w)]` of [`full_system`].
#[derive(Debug, Clone)]
pub(crate) struct ElementSystem {
    /// The first-order system (A, the branches, M, K, C, K_w).
    pub(crate) fo: crate::model::first_order::FirstOrder,
    /// `B̃ = A E + B_z` (states × 4).
    pub(crate) b: DMatrix<f64>,
    /// `E = B_ż` (states × 4): `x = x̃ + E z_w`.
    pub(crate) e: DMatrix<f64>,
}

/// [`ElementSystem`] of a vehicle (any vehicle; meant for one with SPEC §10's elements).
pub(crate) fn element_system(vehicle: &Vehicle) -> ElementSystem {
    let fo = vehicle.first_order();
    let e = fo.b_zdot.clone();
    let b = &fo.a * &e + &fo.b_z;
    ElementSystem { fo, b, e }
}

/// Continuous no-derivative form of a 2-DOF block: state `[q1, q2, v1, v2]`,
/// `v = q̇ − M⁻¹C_w u`, C_w = (0, c_in).
pub(crate) fn block2_system(b: &Block2) -> (SMatrix<f64, 4, 4>, SMatrix<f64, 4, 1>) {
    let [m1, m2] = b.m;
    let (k11, k12, k22) = (b.k[0], b.k[1], b.k[2]);
    let (c11, c12, c22) = (b.c[0], b.c[1], b.c[2]);
    let mut a = SMatrix::<f64, 4, 4>::zeros();
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    a[(2, 0)] = -k11 / m1;
    a[(2, 1)] = -k12 / m1;
    a[(3, 0)] = -k12 / m2;
    a[(3, 1)] = -k22 / m2;
    a[(2, 2)] = -c11 / m1;
    a[(2, 3)] = -c12 / m1;
    a[(3, 2)] = -c12 / m2;
    a[(3, 3)] = -c22 / m2;
    let mcw = [0.0, b.c_in / m2];
    let mut bb = SMatrix::<f64, 4, 1>::zeros();
    bb[0] = mcw[0];
    bb[1] = mcw[1];
    // M⁻¹(K_w − C M⁻¹C_w), K_w = (0, k_in)
    bb[2] = (0.0 - (c11 * mcw[0] + c12 * mcw[1])) / m1;
    bb[3] = (b.k_in - (c12 * mcw[0] + c22 * mcw[1])) / m2;
    (a, bb)
}

/// Continuous no-derivative form of a bogie-pitch scalar: state `[θ, v]`, `v = θ̇ − c_in u / m`.
pub(crate) fn block1_system(b: &Block1) -> (SMatrix<f64, 2, 2>, SMatrix<f64, 2, 1>) {
    let mut a = SMatrix::<f64, 2, 2>::zeros();
    a[(0, 1)] = 1.0;
    a[(1, 0)] = -b.k / b.m;
    a[(1, 1)] = -b.c / b.m;
    let mcw = b.c_in / b.m;
    let bb = SMatrix::<f64, 2, 1>::new(mcw, (b.k_in - b.c * mcw) / b.m);
    (a, bb)
}

/// Full 12-state no-derivative form `(A, B̃, M⁻¹C_w)`.
pub(crate) fn full_system(vehicle: &Vehicle) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 4>, SMatrix<f64, 6, 4>) {
    let m = vehicle.mass_matrix();
    let m_inv = m.try_inverse().expect("positive diagonal mass matrix");
    let (k, c, kw, cw) = vehicle.mck();
    let (a, _, _) = vehicle.state_space();
    let mcw = m_inv * cw;
    let mut b = SMatrix::<f64, 12, 4>::zeros();
    b.fixed_view_mut::<6, 4>(0, 0).copy_from(&mcw);
    b.fixed_view_mut::<6, 4>(6, 0).copy_from(&(m_inv * (kw - c * mcw)));
    let _ = k;
    (a, b, mcw)
}

/// Continuous no-derivative form of the bounce triple of a flexible body (SPEC §9): state
/// `[Z, B̄, Q, v_Z, v_B, v_Q]`, `v = q̇ − M⁻¹C_w u`, C_w = (0, c_in, 0), K_w = (0, k_in, 0).
pub(crate) fn block3_system(b: &Block3) -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 1>) {
    let m = b.m;
    let k = Block3::full(&b.k);
    let c = Block3::full(&b.c);
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    for i in 0..3 {
        a[(i, 3 + i)] = 1.0;
        for j in 0..3 {
            a[(3 + i, j)] = -k[i][j] / m[i];
            a[(3 + i, 3 + j)] = -c[i][j] / m[i];
        }
    }
    let mcw = [0.0, b.c_in / m[1], 0.0];
    let kw = [0.0, b.k_in, 0.0];
    let mut bb = SMatrix::<f64, 6, 1>::zeros();
    for i in 0..3 {
        bb[i] = mcw[i];
        bb[3 + i] = (kw[i] - (c[i][0] * mcw[0] + c[i][1] * mcw[1] + c[i][2] * mcw[2])) / m[i];
    }
    (a, bb)
}

/// Full 14-state no-derivative form `(A, B̃, M⁻¹C_w)` of a flexible body (SPEC §9, from
/// [`Vehicle::mck7`]); `None` for a rigid body.
#[allow(clippy::type_complexity)]
pub(crate) fn full_system7(
    vehicle: &Vehicle,
) -> Option<(SMatrix<f64, 14, 14>, SMatrix<f64, 14, 4>, SMatrix<f64, 7, 4>)> {
    let (m, k, c, kw, cw) = vehicle.mck7()?;
    let m_inv = m.try_inverse().expect("positive diagonal mass matrix");
    let mcw = m_inv * cw;
    let mut a = SMatrix::<f64, 14, 14>::zeros();
    a.fixed_view_mut::<7, 7>(0, 7).copy_from(&SMatrix::<f64, 7, 7>::identity());
    a.fixed_view_mut::<7, 7>(7, 0).copy_from(&(-m_inv * k));
    a.fixed_view_mut::<7, 7>(7, 7).copy_from(&(-m_inv * c));
    let mut b = SMatrix::<f64, 14, 4>::zeros();
    b.fixed_view_mut::<7, 4>(0, 0).copy_from(&mcw);
    b.fixed_view_mut::<7, 4>(7, 0).copy_from(&(m_inv * (kw - c * mcw)));
    Some((a, b, mcw))
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Train;

    fn thalys() -> Vehicle {
        Train::builtin("thalys").unwrap().vehicle
    }

    #[test]
    fn eigen_limits_from_the_modal_analysis_equal_the_full_state_space() {
        // dt_max and the run-in come from `modal::modes` (block eigenvalues); the 12-state
        // first-order matrix has the same spectrum (SPEC §1 structure).
        for key in ["thalys", "ice3", "crh2"] {
            let v = Train::builtin(key).unwrap().vehicle;
            let (a, _, _) = v.state_space();
            let ev = a.complex_eigenvalues();
            let max_abs = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
            let min_decay = ev.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
            let (m, decay) = eigen_limits(&v);
            assert!((m / max_abs - 1.0).abs() < 1e-12, "{key}: {m} vs {max_abs}");
            assert!((decay * min_decay - 1.0).abs() < 1e-12, "{key}: {decay} vs {}", 1.0 / min_decay);
        }
    }

    #[test]
    fn flexible_eigen_limits_cover_the_bending_eigenvalue() {
        // SPEC §9 "Numerics": dt_max must cover the bending eigenvalue. The 14-state first-order
        // matrix of the 7-DOF model (an independent path from `mck7`) has the same spectrum as
        // the modal analysis, and its largest |λ| is above the rigid one (the coupled bending
        // mode at ≈ 10.08 Hz damped, SPEC §9 reference, lies above the rigid 9.11 Hz bogie pitch).
        for f_b in [6.0, 10.0, 16.0, 30.0] {
            let v = thalys().with_flex(Some(crate::model::BodyFlex {
                length_m: 25.5,
                bending_hz: f_b,
                damping_ratio: 0.02,
            }));
            let (a, _, _) = full_system7(&v).unwrap();
            let ev = a.complex_eigenvalues();
            let max_abs = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
            let min_decay = ev.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
            let (m, decay) = eigen_limits(&v);
            assert!((m / max_abs - 1.0).abs() < 1e-9, "f_b {f_b}: {m} vs {max_abs}");
            assert!((decay * min_decay - 1.0).abs() < 1e-9, "f_b {f_b}: {decay} vs {}", 1.0 / min_decay);
            let want = 2.0 * std::f64::consts::PI / (20.0 * max_abs);
            assert!((dt_max(&v, None) / want - 1.0).abs() < 1e-9);
            if f_b >= 10.0 {
                assert!(dt_max(&v, None) < dt_max(&thalys(), None), "f_b {f_b}");
            }
        }
    }

    #[test]
    fn element_limits_come_from_the_first_order_system_with_the_branch_states() {
        // SPEC §10 with §2.3: dt_max and the run-in use the eigenvalues of the extended system
        // (nalgebra's eigenvalues of its state matrix here, unbalanced and unrefined, against
        // the modal analysis), the branch roots included: dt_max shrinks with the bushes.
        let all = crate::model::ElementOptions { k1s: Some(3e7), k2s: Some(5e6), k2r: Some(1.5e6), c2r: Some(60e3) };
        for t in Train::all_builtin() {
            for flex in [
                None,
                Some(crate::model::BodyFlex {
                    length_m: 2.0 * t.vehicle.l_c + 6.8,
                    bending_hz: 9.0,
                    damping_ratio: 0.02,
                }),
            ] {
                let ideal = t.vehicle.with_flex(flex);
                let v = Vehicle { elements: all, ..ideal.clone() };
                let ev = v.first_order().a.complex_eigenvalues();
                let max_abs = ev.iter().map(|l| l.norm()).fold(0.0, f64::max);
                let min_decay = ev.iter().map(|l| -l.re).fold(f64::INFINITY, f64::min);
                let (m, decay) = eigen_limits(&v);
                assert!((m / max_abs - 1.0).abs() < 1e-9, "{}: {m} vs {max_abs}", t.key);
                assert!((decay * min_decay - 1.0).abs() < 1e-9, "{}: {decay} vs {}", t.key, 1.0 / min_decay);
                assert!(dt_max(&v, None) < dt_max(&ideal, None));
            }
        }
    }

    #[test]
    fn the_no_derivative_form_of_the_first_order_system_is_spec_2_3s() {
        // Without branches x̃ = x − E z_w with E = B_ż gives B̃ = A E + B_z = [M⁻¹C_w;
        // M⁻¹(K_w − C M⁻¹C_w)] (SPEC §2.3), the matrix of the ideal paths.
        for key in ["thalys", "crh2"] {
            let v = Train::builtin(key).unwrap().vehicle;
            let sys = element_system(&v);
            let (_, b, _) = full_system(&v);
            let scale = b.abs().max();
            assert_eq!(sys.b.shape(), (12, 4));
            for i in 0..12 {
                for j in 0..4 {
                    assert!((sys.b[(i, j)] - b[(i, j)]).abs() <= 1e-12 * scale, "{key} ({i},{j})");
                }
            }
        }
    }

    #[test]
    fn bad_steps_are_refused_with_dt_max() {
        let v = thalys();
        let lim = dt_max(&v, None);
        let msg = check_dt(&v, 2.0 * lim, None).unwrap_err().to_string();
        assert!(msg.contains(&format!("{lim:.6e}")), "{msg}");
        assert!(check_dt(&v, 0.0, None).is_err());
        assert!(check_dt(&v, -1e-3, None).is_err());
        assert!(step_count(0.0, 1e-3).is_err());
        assert!(step_count(1.0005, 1e-3).is_err());
        assert_eq!(step_count(20.0, 1e-3).unwrap(), 20_000);
    }
}
