//! The 6-DOF vertical half-car model of SPEC.md §1: vehicle parameters, the general M-C-K
//! assembly with its wheel-input matrices, the first-order state space, and the block structure
//! (bounce pair, pitch pair, two bogie-pitch scalars) that the fast frequency path and the modal
//! analysis use.
//!
//! Coordinates `q = [z_c, θ_c, z_b1, θ_b1, z_b2, θ_b2]` (m, rad), x forward, z up, pitch
//! nose-up (a point at x on a body moves `z + x·θ`). Front bogie at `x = +l_c`, rear at `−l_c`;
//! wheelsets at `l_c + l_b`, `l_c − l_b`, `−l_c + l_b`, `−l_c − l_b` (wheelset 1 leads).

pub mod elements;
pub mod first_order;
pub mod flex;
pub mod modal;
pub mod shapes;

use crate::error::{require_positive, Error, Result};
pub use elements::ElementOptions;
pub use flex::BodyFlex;
use nalgebra::{SMatrix, SVector};
use std::ops::{Add, Mul, Neg};

/// 6×6 real matrix.
pub type Mat6 = SMatrix<f64, 6, 6>;
/// 6×4 real matrix (wheel-input columns).
pub type Mat6x4 = SMatrix<f64, 6, 4>;
/// 12×12 real matrix (first-order system).
pub type Mat12 = SMatrix<f64, 12, 12>;
/// 12×4 real matrix (first-order input matrix).
pub type Mat12x4 = SMatrix<f64, 12, 4>;
/// 6-vector.
pub type Vec6 = SVector<f64, 6>;
/// 7×7 real matrix (the flexible-body model, SPEC §9).
pub type Mat7 = SMatrix<f64, 7, 7>;
/// 7×4 real matrix (wheel-input columns of the flexible-body model).
pub type Mat7x4 = SMatrix<f64, 7, 4>;
/// 7-vector.
pub type Vec7 = SVector<f64, 7>;

/// Index of each coordinate in `q`.
pub mod dof {
    /// Body bounce z_c [m].
    pub const ZC: usize = 0;
    /// Body pitch θ_c [rad].
    pub const THC: usize = 1;
    /// Front bogie bounce z_b1 [m].
    pub const ZB1: usize = 2;
    /// Front bogie pitch θ_b1 [rad].
    pub const THB1: usize = 3;
    /// Rear bogie bounce z_b2 [m].
    pub const ZB2: usize = 4;
    /// Rear bogie pitch θ_b2 [rad].
    pub const THB2: usize = 5;
    /// Body bending q_b [m], the deflection at the body centre (SPEC §9; flexible body only).
    pub const QB: usize = 6;
}

/// The four design parameters of the suspension (the nominal value of each element type).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Suspension {
    /// Primary vertical stiffness per wheelset [N/m].
    pub k1z: f64,
    /// Primary vertical damping per wheelset [N·s/m].
    pub c1z: f64,
    /// Secondary vertical stiffness per bogie [N/m].
    pub k2z: f64,
    /// Secondary vertical damping per bogie [N·s/m].
    pub c2z: f64,
    /// Air-spring orifice damping per bogie [N·s/m] (SPEC §10), a design value like c2z when the
    /// vehicle has an air-spring reservoir (`None` without one). [`Vehicle::with_suspension`]
    /// carries it into [`Vehicle::elements`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c2r: Option<f64>,
}

impl Suspension {
    /// The value of design variable `i` in (k1z, c1z, k2z, c2z, c2r) order (c2r: NaN when absent).
    pub fn value(&self, i: usize) -> f64 {
        match i {
            0..=3 => self.to_array()[i],
            _ => self.c2r.unwrap_or(f64::NAN),
        }
    }

    /// The design with variable `i` (as in [`Suspension::value`]) set to `x`.
    pub fn with_value(&self, i: usize, x: f64) -> Suspension {
        let mut out = *self;
        match i {
            0 => out.k1z = x,
            1 => out.c1z = x,
            2 => out.k2z = x,
            3 => out.c2z = x,
            _ => out.c2r = Some(x),
        }
        out
    }

    /// True when every value is finite and > 0 (the design can be evaluated).
    pub fn is_valid(&self) -> bool {
        self.to_array().iter().chain(&self.c2r).all(|x| x.is_finite() && *x > 0.0)
    }

    /// The values in the order (k1z, c1z, k2z, c2z).
    pub fn to_array(&self) -> [f64; 4] {
        [self.k1z, self.c1z, self.k2z, self.c2z]
    }
    /// Builds from (k1z, c1z, k2z, c2z).
    pub fn from_array(a: [f64; 4]) -> Self {
        Suspension { k1z: a[0], c1z: a[1], k2z: a[2], c2z: a[3], c2r: None }
    }
    /// Each value multiplied by `factor` (c2r kept).
    pub fn scaled(&self, factors: [f64; 4]) -> Self {
        let a = self.to_array();
        let s = Self::from_array([a[0] * factors[0], a[1] * factors[1], a[2] * factors[2], a[3] * factors[3]]);
        Suspension { c2r: self.c2r, ..s }
    }
}

/// Largest |k/m| or |c/m| entry of a validated vehicle's model [1/s², 1/s]
/// ([`Vehicle::validated`]).
pub const MODEL_RATE_LIMIT: f64 = 1e100;

/// Per-element multipliers of the nominal suspension values, for vehicles whose elements differ
/// (this breaks the block structure; the general M-C-K path is then used). All 1 = symmetric.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ElementFactors {
    /// Multipliers of k1z for wheelsets 1–4 [-].
    pub k1z: [f64; 4],
    /// Multipliers of c1z for wheelsets 1–4 [-].
    pub c1z: [f64; 4],
    /// Multipliers of k2z for the front and rear secondary [-].
    pub k2z: [f64; 2],
    /// Multipliers of c2z for the front and rear secondary [-].
    pub c2z: [f64; 2],
}

impl Default for ElementFactors {
    fn default() -> Self {
        ElementFactors { k1z: [1.0; 4], c1z: [1.0; 4], k2z: [1.0; 2], c2z: [1.0; 2] }
    }
}

impl ElementFactors {
    /// True when every factor is exactly 1.
    pub fn is_unity(&self) -> bool {
        self.k1z.iter().chain(&self.c1z).chain(&self.k2z).chain(&self.c2z).all(|&f| f.to_bits() == 1.0f64.to_bits())
    }
}

/// A vehicle: inertia, geometry and suspension. All SI.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Vehicle {
    /// Car-body mass m_c [kg].
    pub m_c: f64,
    /// Car-body pitch inertia I_c [kg·m²].
    pub i_c: f64,
    /// Half bogie spacing l_c [m].
    pub l_c: f64,
    /// Bogie mass m_b [kg].
    pub m_b: f64,
    /// Bogie pitch inertia I_b [kg·m²].
    pub i_b: f64,
    /// Half wheelbase l_b [m].
    pub l_b: f64,
    /// Optional wheelset mass m_w [kg] (only for the dynamic wheel load and Q₀).
    pub m_w: Option<f64>,
    /// Nominal suspension values (the design variables).
    pub suspension: Suspension,
    /// Per-element multipliers (default: all 1, symmetric).
    pub factors: ElementFactors,
    /// The body's first vertical bending mode (SPEC §9); `None`: a rigid body (the 6-DOF model
    /// of SPEC §1, every figure exactly as without it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flex: Option<BodyFlex>,
    /// Damper end stiffnesses and the air-spring reservoir (SPEC §10); all `None` (the default):
    /// ideal dashpots and no reservoir, every figure exactly as without them.
    #[serde(default, skip_serializing_if = "ElementOptions::is_ideal")]
    pub elements: ElementOptions,
}

/// Standard gravity used for the static wheel load [m/s²] (SPEC §3.4).
pub const G: f64 = 9.81;

/// Per-element suspension values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElementValues {
    /// Primary stiffness per wheelset [N/m].
    pub k1: [f64; 4],
    /// Primary damping per wheelset [N·s/m].
    pub c1: [f64; 4],
    /// Secondary stiffness front, rear [N/m].
    pub k2: [f64; 2],
    /// Secondary damping front, rear [N·s/m].
    pub c2: [f64; 2],
}

/// A block coefficient: one number for every frequency node (ideal elements, SPEC §1) or one
/// per node of a chunk ([`PerNode`]: frequency-dependent element stiffnesses, SPEC §10). The
/// block formulas are written once over this trait, so both give the same arithmetic.
pub trait Coef:
    Copy + Add<Output = Self> + Add<f64, Output = Self> + Mul<f64, Output = Self> + Neg<Output = Self>
{
    /// The value at node `i` of a chunk.
    fn at(&self, i: usize) -> f64;
}

impl Coef for f64 {
    #[inline(always)]
    fn at(&self, _: usize) -> f64 {
        *self
    }
}

/// One value per node of a chunk of `N` frequency nodes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PerNode<const N: usize>(pub [f64; N]);

impl<const N: usize> Coef for PerNode<N> {
    #[inline(always)]
    fn at(&self, i: usize) -> f64 {
        self.0[i]
    }
}

impl<const N: usize> Add for PerNode<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        PerNode(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl<const N: usize> Add<f64> for PerNode<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: f64) -> Self {
        PerNode(self.0.map(|x| x + o))
    }
}

impl<const N: usize> Mul<f64> for PerNode<N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: f64) -> Self {
        PerNode(self.0.map(|x| x * o))
    }
}

impl<const N: usize> Neg for PerNode<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        PerNode(self.0.map(|x| -x))
    }
}

/// A symmetric 2-DOF block `diag(m) q̈ + C q̇ + K q = (k_in + s c_in) u` of the structured model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block2<T = f64> {
    /// Diagonal masses (or inertias) of the two coordinates.
    pub m: [f64; 2],
    /// Symmetric stiffness matrix (row-major: k11, k12, k22).
    pub k: [T; 3],
    /// Symmetric damping matrix (c11, c12, c22).
    pub c: [T; 3],
    /// Input stiffness on coordinate 2 (coordinate 1 is not driven directly).
    pub k_in: T,
    /// Input damping on coordinate 2.
    pub c_in: T,
}

/// A scalar block `m q̈ + c q̇ + k q = (k_in + s c_in) u` (bogie pitch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block1<T = f64> {
    /// Inertia [kg·m²].
    pub m: f64,
    /// Stiffness [N·m/rad].
    pub k: T,
    /// Damping [N·m·s/rad].
    pub c: T,
    /// Input stiffness [N·m/m] per unit of the input difference.
    pub k_in: T,
    /// Input damping.
    pub c_in: T,
}

/// The block form of a symmetric vehicle (SPEC §1 "Structure").
///
/// * bounce pair `(z_c, z̄_b)` with masses `(m_c, 2m_b)`, driven by `w̄ = Σ z_wj / 4`;
/// * pitch pair `(θ_c, δ)`, `δ = (z_b1 − z_b2)/2`, masses `(I_c, 2m_b)`, driven by
///   `w_d = (z_w1 + z_w2 − z_w3 − z_w4)/4`;
/// * bogie pitch `θ_bi`, driven by `z_w1 − z_w2` (front) or `z_w3 − z_w4` (rear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blocks<T = f64> {
    /// Bounce pair.
    pub bounce: Block2<T>,
    /// Pitch pair.
    pub pitch: Block2<T>,
    /// Bogie pitch (identical front and rear).
    pub bogie_pitch: Block1<T>,
}

impl Blocks {
    /// True when the bounce and pitch pairs share their second row and their input (`k[2]`,
    /// `c[2]`, `m[1]`, `k_in`, `c_in`, to the bit) and the bounce coupling damping is the negated
    /// direct one (`c[1] = −c[0]`), as [`Vehicle::blocks_of`] builds them: the kernel then
    /// computes those terms once.
    pub fn shares_rows(&self) -> bool {
        let (b, p) = (&self.bounce, &self.pitch);
        let same = |x: f64, y: f64| x.to_bits() == y.to_bits();
        same(b.k[2], p.k[2])
            && same(b.c[2], p.c[2])
            && same(b.m[1], p.m[1])
            && same(b.k_in, p.k_in)
            && same(b.c_in, p.c_in)
            && same(b.c[1], -b.c[0])
    }
}

/// A symmetric 3-DOF block `diag(m) q̈ + C q̇ + K q = (k_in + s c_in) u` driven on coordinate 2:
/// the bounce triple (z_c, z̄_b, q_b) of the flexible body (SPEC §9 "Structure").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Block3<T = f64> {
    /// Diagonal masses (m_c, 2 m_b, μ m_c) [kg].
    pub m: [f64; 3],
    /// Symmetric stiffness matrix, upper triangle row by row: k11, k12, k13, k22, k23, k33.
    pub k: [T; 6],
    /// Symmetric damping matrix, same order.
    pub c: [T; 6],
    /// Input stiffness on coordinate 2 (4 k_1z).
    pub k_in: T,
    /// Input damping on coordinate 2 (4 c_1z).
    pub c_in: T,
}

impl Block3 {
    /// Full 3×3 matrix from the upper triangle `[a11, a12, a13, a22, a23, a33]`.
    pub fn full(t: &[f64; 6]) -> [[f64; 3]; 3] {
        [[t[0], t[1], t[2]], [t[1], t[3], t[4]], [t[2], t[4], t[5]]]
    }
}

/// The block form of a symmetric vehicle with a flexible body (SPEC §9 "Structure"): the bounce
/// triple (z_c, z̄_b, q_b) replaces the bounce pair; the pitch pair and the bogie-pitch scalars
/// are those of [`Blocks`] (the symmetric mode does not couple with pitch).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexBlocks<T = f64> {
    /// Bounce triple, driven by w̄ = Σ z_wj / 4.
    pub bounce: Block3<T>,
    /// Pitch pair.
    pub pitch: Block2<T>,
    /// Bogie pitch (identical front and rear).
    pub bogie_pitch: Block1<T>,
    /// φ_c = φ(l_c/L): the mode shape at the secondary suspension [-].
    pub phi_c: f64,
}

impl Vehicle {
    /// Checks every parameter (finite, > 0) and returns the vehicle (the design's c2r taken from the
    /// elements when not given, SPEC §10).
    pub fn validated(mut self) -> Result<Self> {
        // The orifice damping of the elements is also the design's (SPEC §10: a design value).
        if self.suspension.c2r.is_none() {
            self.suspension.c2r = self.elements.c2r;
        }
        require_positive("m_c", self.m_c)?;
        require_positive("i_c", self.i_c)?;
        require_positive("l_c", self.l_c)?;
        require_positive("m_b", self.m_b)?;
        require_positive("i_b", self.i_b)?;
        require_positive("l_b", self.l_b)?;
        if let Some(mw) = self.m_w {
            require_positive("m_w", mw)?;
        }
        for (name, m) in [("m_c", self.m_c), ("m_b", self.m_b)].into_iter().chain(self.m_w.map(|m| ("m_w", m))) {
            crate::limits::mass_kg(name, m)?;
        }
        crate::limits::inertia_kg_m2("i_c", self.i_c)?;
        crate::limits::inertia_kg_m2("i_b", self.i_b)?;
        // Half lengths (> 0 checked above) of at most half of LENGTH_M.
        for (name, half, what) in [("l_c", self.l_c, "half the bogie spacing"), ("l_b", self.l_b, "half the wheelbase")]
        {
            if half > crate::limits::LENGTH_M / 2.0 {
                return Err(Error::invalid(
                    name,
                    format!("{} m", crate::limits::num(half)),
                    format!("at most {} m ({what})", crate::limits::LENGTH_M / 2.0),
                ));
            }
        }
        // Masses near the end of the f64 range overflow Q₀ (every wheel-load ratio would read 0).
        require_positive("static wheel load (m_c/4 + m_b/2) g", self.static_wheel_load())?;
        self.suspension_checked(&self.suspension)?;
        let f = &self.factors;
        for (name, v) in [("k1z", &f.k1z[..]), ("c1z", &f.c1z[..]), ("k2z", &f.k2z[..]), ("c2z", &f.c2z[..])] {
            for x in v {
                require_positive(&format!("{name} element factor"), *x)?;
            }
        }
        if let Some(f) = self.flex {
            f.validated(self.l_c)?;
        }
        self.elements.validated()?;
        if self.l_b >= self.l_c {
            return Err(Error::invalid(
                "l_b",
                self.l_b,
                format!("less than l_c = {} m (the bogies would overlap)", self.l_c),
            ));
        }
        self.check_model_range()?;
        Ok(self)
    }

    /// Refuses parameters whose model would overflow: every stiffness and damping entry over
    /// its mass (the rates of the first-order system; a series damper counts as if it were
    /// ideal) must stay within [`MODEL_RATE_LIMIT`], and with suspension elements (SPEC §10)
    /// every series branch's rate k_s/c within 1/[`MODEL_RATE_LIMIT`] … [`MODEL_RATE_LIMIT`], so
    /// that the box and element factors (up to 1e3 each) and the highest frequencies keep every
    /// product far from the ends of the f64 range; the eigen-solvers of the modal analysis never
    /// converge on non-finite matrices, and the Maxwell branches' ω c / k_s stay representable.
    fn check_model_range(&self) -> Result<()> {
        // Largest magnitude, NaN counted as infinite.
        let largest = |xs: &mut dyn Iterator<Item = f64>| {
            xs.map(f64::abs).fold(0.0, |a: f64, b| if b.is_nan() { f64::INFINITY } else { a.max(b) })
        };
        let pairs =
            |r: std::ops::Range<usize>, c: Vec<usize>| r.flat_map(move |i| c.clone().into_iter().map(move |j| (i, j)));
        let (k_rate, c_rate) = match self.mck7() {
            Some((m, k, c, _, _)) => (
                largest(&mut pairs(0..7, (0..7).collect()).map(|(i, j)| k[(i, j)] / m[(i, i)])),
                largest(&mut pairs(0..7, (0..7).collect()).map(|(i, j)| c[(i, j)] / m[(i, i)])),
            ),
            None => {
                let (m, (k, c, _, _)) = (self.mass_matrix(), self.mck());
                (
                    largest(&mut pairs(0..6, (0..6).collect()).map(|(i, j)| k[(i, j)] / m[(i, i)])),
                    largest(&mut pairs(0..6, (0..6).collect()).map(|(i, j)| c[(i, j)] / m[(i, i)])),
                )
            }
        };
        let mut checks = vec![("stiffness over mass", k_rate, "1/s^2"), ("damping over mass", c_rate, "1/s")];
        if !self.elements.is_ideal() {
            // The first-order system (states [q, q̇, y]): rows n..2n hold M⁻¹K and the branch
            // forces k_s g / m; each series damper also counts as the ideal c g gᵀ / m.
            let fo = self.first_order();
            let (n, ns) = (fo.n, fo.states());
            let m = fo.m.diagonal();
            let stiff: Vec<usize> = (0..n).chain(2 * n..ns).collect();
            let branch_k = largest(&mut pairs(n..2 * n, stiff).map(|(i, j)| fo.a[(i, j)]));
            let branch_c = largest(&mut fo.branches.iter().flat_map(|b| {
                let m = &m;
                pairs(0..n, (0..n).collect()).map(move |(i, j)| b.c * b.g[i] * b.g[j] / m[i])
            }));
            checks.push(("stiffness over mass", branch_k, "1/s^2"));
            checks.push(("damping over mass (series dampers included)", branch_c, "1/s"));
        }
        for (name, rate, unit) in checks {
            if rate > MODEL_RATE_LIMIT {
                return Err(Error::invalid(
                    format!("vehicle {name}"),
                    format!("{} {unit}", crate::limits::num(rate)),
                    "at most 1e100: the model would overflow; check the masses, inertias, stiffnesses and dampings (and the bending frequency, the suspension elements)",
                ));
            }
        }
        for b in self.branches() {
            let rate = b.ks / b.c;
            if !(1.0 / MODEL_RATE_LIMIT..=MODEL_RATE_LIMIT).contains(&rate) {
                let (ks, c) = match b.of {
                    first_order::BranchOf::PrimaryDamper(_) => ("k1s", "c1z"),
                    first_order::BranchOf::SecondaryDamper(_) => ("k2s", "c2z"),
                    first_order::BranchOf::Reservoir(_) => ("k2r", "c2r"),
                };
                return Err(Error::invalid(
                    format!("vehicle {ks}/{c}"),
                    format!("{} 1/s", crate::limits::num(rate)),
                    "a series stiffness over its damping between 1e-100 and 1e100 1/s: the model would overflow",
                ));
            }
        }
        Ok(())
    }

    fn suspension_checked(&self, s: &Suspension) -> Result<()> {
        require_positive("k1z", s.k1z)?;
        require_positive("c1z", s.c1z)?;
        require_positive("k2z", s.k2z)?;
        require_positive("c2z", s.c2z)?;
        crate::limits::stiffness_n_m("k1z", s.k1z)?;
        crate::limits::damping_n_s_m("c1z", s.c1z)?;
        crate::limits::stiffness_n_m("k2z", s.k2z)?;
        crate::limits::damping_n_s_m("c2z", s.c2z)?;
        if s.c2r.is_some() && s.c2r != self.elements.c2r {
            return Err(Error::invalid(
                "c2r",
                format!("{:?} in the design, {:?} in the elements", s.c2r, self.elements.c2r),
                "the same value (Vehicle::with_suspension keeps them together)",
            ));
        }
        Ok(())
    }

    /// The same vehicle with a flexible body (`Some`) or a rigid one (`None`); not validated.
    pub fn with_flex(&self, flex: Option<BodyFlex>) -> Vehicle {
        Vehicle { flex, ..self.clone() }
    }

    /// Number of coordinates: 6 (rigid body) or 7 (with the bending coordinate q_b, SPEC §9).
    pub fn ndof(&self) -> usize {
        if self.flex.is_some() {
            7
        } else {
            6
        }
    }

    /// φ(x/L) of the bending mode at body position `x` [m]; 0 for a rigid body (SPEC §9: a body
    /// point moves `z_c + x θ_c + φ(x/L) q_b`).
    pub fn bending_phi(&self, x: f64) -> f64 {
        self.flex.map(|f| f.phi_at(x)).unwrap_or(0.0)
    }

    /// The same vehicle with another suspension (element factors kept).
    pub fn with_suspension(&self, s: Suspension) -> Vehicle {
        let mut v = Vehicle { suspension: s, ..self.clone() };
        if s.c2r.is_some() {
            v.elements.c2r = s.c2r;
        }
        v
    }

    /// True when all elements of a type are equal, so the block structure holds.
    pub fn is_symmetric(&self) -> bool {
        self.factors.is_unity()
    }

    /// Per-element values.
    pub fn element_values(&self) -> ElementValues {
        let s = &self.suspension;
        let f = &self.factors;
        ElementValues {
            k1: f.k1z.map(|x| x * s.k1z),
            c1: f.c1z.map(|x| x * s.c1z),
            k2: f.k2z.map(|x| x * s.k2z),
            c2: f.c2z.map(|x| x * s.c2z),
        }
    }

    /// Per-element equivalent values at ω [rad/s] (SPEC §10): each element's complex stiffness
    /// `z_e(ω) = k + jω c` with the Maxwell branches folded in; without elements exactly
    /// [`Vehicle::element_values`].
    pub fn element_values_at(&self, omega: f64) -> ElementValues {
        let mut e = self.element_values();
        if self.elements.is_ideal() {
            return e;
        }
        let o = &self.elements;
        let (inv1, inv2) = (elements::inverse(o.k1s), elements::inverse(o.k2s));
        let (kr, cr) = o.reservoir(omega);
        for j in 0..4 {
            let (kb, c) = elements::maxwell_equivalent(e.c1[j], inv1, omega);
            e.k1[j] += kb;
            e.c1[j] = c;
        }
        for i in 0..2 {
            let (kb, c) = elements::maxwell_equivalent(e.c2[i], inv2, omega);
            e.k2[i] += kb + kr;
            e.c2[i] = c + cr;
        }
        e
    }

    /// The vehicle with SPEC §10's elements folded into its suspension at ω: the ideal-element
    /// vehicle whose `k + jω c` equal the elements' `z(ω)` (symmetric vehicles; the block
    /// structure then holds at that frequency).
    pub fn equivalent_at(&self, omega: f64) -> Vehicle {
        let s = &self.suspension;
        let [k1z, c1z, k2z, c2z] = self.elements.stage_values(s.k1z, s.c1z, s.k2z, s.c2z, omega);
        Vehicle {
            suspension: Suspension { k1z, c1z, k2z, c2z, c2r: None },
            elements: ElementOptions::default(),
            ..self.clone()
        }
    }

    /// Longitudinal wheelset positions [m] (wheelset 1 leads).
    pub fn wheelset_x(&self) -> [f64; 4] {
        [self.l_c + self.l_b, self.l_c - self.l_b, -self.l_c + self.l_b, -self.l_c - self.l_b]
    }

    /// Distances behind wheelset 1 [m]: `d = [0, 2l_b, 2l_c, 2l_c + 2l_b]` (SPEC §2.1).
    pub fn wheelset_lags(&self) -> [f64; 4] {
        let (lb, lc) = (self.l_b, self.l_c);
        [0.0, 2.0 * lb, 2.0 * lc, 2.0 * lc + 2.0 * lb]
    }

    /// Static wheel load of this half-car model, Q₀ = (m_c/4 + m_b/2 [+ m_w])·g [N] (SPEC §3.4).
    pub fn static_wheel_load(&self) -> f64 {
        (self.m_c / 4.0 + self.m_b / 2.0 + self.m_w.unwrap_or(0.0)) * G
    }

    /// Mass matrix `diag(m_c, I_c, m_b, I_b, m_b, I_b)`.
    pub fn mass_matrix(&self) -> Mat6 {
        Mat6::from_diagonal(&Vec6::from([self.m_c, self.i_c, self.m_b, self.i_b, self.m_b, self.i_b]))
    }

    /// `g_e = ∂d_e/∂q` of the secondary elements (front, rear).
    pub fn secondary_gradients(&self) -> [Vec6; 2] {
        let lc = self.l_c;
        [Vec6::from([-1.0, -lc, 1.0, 0.0, 0.0, 0.0]), Vec6::from([-1.0, lc, 0.0, 0.0, 1.0, 0.0])]
    }

    /// `g_e = ∂d_e/∂q` of the primary elements (wheelsets 1–4); `∂d_e/∂z_wj = δ_ej`.
    pub fn primary_gradients(&self) -> [Vec6; 4] {
        let lb = self.l_b;
        [
            Vec6::from([0.0, 0.0, -1.0, -lb, 0.0, 0.0]),
            Vec6::from([0.0, 0.0, -1.0, lb, 0.0, 0.0]),
            Vec6::from([0.0, 0.0, 0.0, 0.0, -1.0, -lb]),
            Vec6::from([0.0, 0.0, 0.0, 0.0, -1.0, lb]),
        ]
    }

    /// `(K, C, K_w, C_w)` of `M q̈ + C q̇ + K q = K_w z_w + C_w ż_w` (SPEC §1).
    pub fn mck(&self) -> (Mat6, Mat6, Mat6x4, Mat6x4) {
        self.mck_of(&self.element_values())
    }

    /// [`Vehicle::mck`] for per-element values `e` (e.g. the equivalent values of SPEC §10's
    /// elements at one frequency, [`Vehicle::element_values_at`]).
    pub fn mck_of(&self, e: &ElementValues) -> (Mat6, Mat6, Mat6x4, Mat6x4) {
        let mut k = Mat6::zeros();
        let mut c = Mat6::zeros();
        let mut kw = Mat6x4::zeros();
        let mut cw = Mat6x4::zeros();
        for (i, g) in self.secondary_gradients().iter().enumerate() {
            k += e.k2[i] * g * g.transpose();
            c += e.c2[i] * g * g.transpose();
        }
        for (j, g) in self.primary_gradients().iter().enumerate() {
            k += e.k1[j] * g * g.transpose();
            c += e.c1[j] * g * g.transpose();
            kw.set_column(j, &(-e.k1[j] * g));
            cw.set_column(j, &(-e.c1[j] * g));
        }
        (k, c, kw, cw)
    }

    /// First-order system `ẋ = A x + B_k z_w + B_c ż_w` with `x = [q; q̇]` (ideal elements; SPEC
    /// §10's branch states: [`Vehicle::first_order`]).
    pub fn state_space(&self) -> (Mat12, Mat12x4, Mat12x4) {
        let m_inv = self.mass_matrix().try_inverse().expect("diagonal positive mass matrix");
        let (k, c, kw, cw) = self.mck();
        let mut a = Mat12::zeros();
        a.fixed_view_mut::<6, 6>(0, 6).copy_from(&Mat6::identity());
        a.fixed_view_mut::<6, 6>(6, 0).copy_from(&(-m_inv * k));
        a.fixed_view_mut::<6, 6>(6, 6).copy_from(&(-m_inv * c));
        let mut bk = Mat12x4::zeros();
        bk.fixed_view_mut::<6, 4>(6, 0).copy_from(&(m_inv * kw));
        let mut bc = Mat12x4::zeros();
        bc.fixed_view_mut::<6, 4>(6, 0).copy_from(&(m_inv * cw));
        (a, bk, bc)
    }

    /// The block form (SPEC §1 "Structure"); `None` when the elements are not symmetric, the
    /// body is flexible (then [`Vehicle::blocks_flex`] holds the structure) or SPEC §10's
    /// elements are present (their stiffness depends on frequency: [`Vehicle::blocks_of`] with
    /// the values of [`Vehicle::stage_values_at`]), so no consumer can silently drop them.
    pub fn blocks(&self) -> Option<Blocks> {
        if !self.is_symmetric() || self.flex.is_some() || !self.elements.is_ideal() {
            return None;
        }
        let s = &self.suspension;
        Some(self.blocks_of(s.k1z, s.c1z, s.k2z, s.c2z))
    }

    /// The block form of a symmetric vehicle with a flexible body (SPEC §9 "Structure"); `None`
    /// when the body is rigid, the elements are not symmetric or SPEC §10's elements are present.
    pub fn blocks_flex(&self) -> Option<FlexBlocks> {
        if !self.elements.is_ideal() {
            return None;
        }
        let s = &self.suspension;
        self.flex_blocks_of(s.k1z, s.c1z, s.k2z, s.c2z)
    }

    /// The block form of a symmetric rigid-body vehicle for stage values (k1, c1) per wheelset
    /// and (k2, c2) per bogie, which may differ per frequency node (the equivalent stiffness and
    /// damping `z(ω) = k(ω) + jω c(ω)` of SPEC §10's elements); ignores `flex` and `elements`.
    pub fn blocks_of<T: Coef>(&self, k1: T, c1: T, k2: T, c2: T) -> Blocks<T> {
        let (lc, lb) = (self.l_c, self.l_b);
        let bounce = Block2 {
            m: [self.m_c, 2.0 * self.m_b],
            k: [k2 * 2.0, -(k2 * 2.0), k2 * 2.0 + k1 * 4.0],
            c: [c2 * 2.0, -(c2 * 2.0), c2 * 2.0 + c1 * 4.0],
            k_in: k1 * 4.0,
            c_in: c1 * 4.0,
        };
        let pitch = Block2 {
            m: [self.i_c, 2.0 * self.m_b],
            k: [k2 * (2.0 * lc * lc), k2 * (-2.0 * lc), k2 * 2.0 + k1 * 4.0],
            c: [c2 * (2.0 * lc * lc), c2 * (-2.0 * lc), c2 * 2.0 + c1 * 4.0],
            k_in: k1 * 4.0,
            c_in: c1 * 4.0,
        };
        let bogie_pitch =
            Block1 { m: self.i_b, k: k1 * (2.0 * lb * lb), c: c1 * (2.0 * lb * lb), k_in: k1 * lb, c_in: c1 * lb };
        Blocks { bounce, pitch, bogie_pitch }
    }

    /// The block form of a symmetric flexible-body vehicle for stage values as in
    /// [`Vehicle::blocks_of`]; `None` for a rigid body or an asymmetric vehicle.
    pub fn flex_blocks_of<T: Coef>(&self, k1: T, c1: T, k2: T, c2: T) -> Option<FlexBlocks<T>> {
        let f = self.flex?;
        if !self.is_symmetric() {
            return None;
        }
        let b = self.blocks_of(k1, c1, k2, c2);
        let phi_c = f.phi_at(self.l_c);
        let (mq, kq, cq) = (f.modal_mass(self.m_c), f.modal_stiffness(self.m_c), f.modal_damping(self.m_c));
        let bounce = Block3 {
            m: [self.m_c, 2.0 * self.m_b, mq],
            k: [
                k2 * 2.0,
                -(k2 * 2.0),
                k2 * 2.0 * phi_c,
                k2 * 2.0 + k1 * 4.0,
                -(k2 * 2.0) * phi_c,
                k2 * 2.0 * phi_c * phi_c + kq,
            ],
            c: [
                c2 * 2.0,
                -(c2 * 2.0),
                c2 * 2.0 * phi_c,
                c2 * 2.0 + c1 * 4.0,
                -(c2 * 2.0) * phi_c,
                c2 * 2.0 * phi_c * phi_c + cq,
            ],
            k_in: k1 * 4.0,
            c_in: c1 * 4.0,
        };
        Some(FlexBlocks { bounce, pitch: b.pitch, bogie_pitch: b.bogie_pitch, phi_c })
    }

    /// `g_e = ∂d_e/∂q` of the secondary elements (front, rear) of the flexible body (SPEC §9:
    /// `d_2i = z_bi − (z_c ± l_c θ_c + φ_c q_b)`); `None` for a rigid body.
    pub fn secondary_gradients7(&self) -> Option<[Vec7; 2]> {
        let f = self.flex?;
        let (lc, pc) = (self.l_c, f.phi_at(self.l_c));
        Some([Vec7::from([-1.0, -lc, 1.0, 0.0, 0.0, 0.0, -pc]), Vec7::from([-1.0, lc, 0.0, 0.0, 1.0, 0.0, -pc])])
    }

    /// `(M, K, C, K_w, C_w)` of the 7-DOF flexible-body model (SPEC §9: the rigid part keeps
    /// I_c; `M[q_b,q_b] = μ m_c`, `K[q_b,q_b] += μ m_c ω_b²`, `C[q_b,q_b] += 2 ζ_b μ m_c ω_b`;
    /// primary elements unchanged); `None` for a rigid body.
    pub fn mck7(&self) -> Option<(Mat7, Mat7, Mat7, Mat7x4, Mat7x4)> {
        self.mck7_of(&self.element_values())
    }

    /// [`Vehicle::mck7`] for per-element values `e` (as [`Vehicle::mck_of`]).
    pub fn mck7_of(&self, e: &ElementValues) -> Option<(Mat7, Mat7, Mat7, Mat7x4, Mat7x4)> {
        let f = self.flex?;
        let m6 = self.mass_matrix();
        let mut m = Mat7::zeros();
        m.fixed_view_mut::<6, 6>(0, 0).copy_from(&m6);
        m[(dof::QB, dof::QB)] = f.modal_mass(self.m_c);
        let mut k = Mat7::zeros();
        let mut c = Mat7::zeros();
        let mut kw = Mat7x4::zeros();
        let mut cw = Mat7x4::zeros();
        for (i, g) in self.secondary_gradients7()?.iter().enumerate() {
            k += e.k2[i] * g * g.transpose();
            c += e.c2[i] * g * g.transpose();
        }
        for (j, g6) in self.primary_gradients().iter().enumerate() {
            let mut g = Vec7::zeros();
            g.fixed_rows_mut::<6>(0).copy_from(g6);
            k += e.k1[j] * g * g.transpose();
            c += e.c1[j] * g * g.transpose();
            kw.set_column(j, &(-e.k1[j] * g));
            cw.set_column(j, &(-e.c1[j] * g));
        }
        k[(dof::QB, dof::QB)] += f.modal_stiffness(self.m_c);
        c[(dof::QB, dof::QB)] += f.modal_damping(self.m_c);
        Some((m, k, c, kw, cw))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn thalys() -> Vehicle {
        Vehicle {
            m_c: 26721.0,
            i_c: 1.15e6,
            l_c: 18.7 / 2.0,
            m_b: 3261.0,
            i_b: 2870.0,
            l_b: 1.5,
            m_w: None,
            suspension: Suspension { k1z: 2.09e6, c1z: 40e3, k2z: 2.45e6, c2z: 40e3, c2r: None },
            factors: ElementFactors::default(),
            flex: None,
            elements: Default::default(),
        }
    }

    #[test]
    fn k_and_c_are_symmetric() {
        let (k, c, _, _) = thalys().mck();
        assert!((k - k.transpose()).norm() <= 1e-12 * k.norm());
        assert!((c - c.transpose()).norm() <= 1e-12 * c.norm());
    }

    #[test]
    fn static_equilibrium_of_uniform_lift_is_rigid_lift() {
        // Lifting all four wheelsets by h lifts every body by h with no pitch: K q = K_w z_w
        // has the solution q = (h, 0, h, 0, h, 0) (closed form of the rigid-body motion).
        let (k, _, kw, _) = thalys().mck();
        let h = 0.01;
        let q = k.lu().solve(&(kw * nalgebra::Vector4::repeat(h))).unwrap();
        let expected = Vec6::from([h, 0.0, h, 0.0, h, 0.0]);
        assert!((q - expected).norm() < 1e-12);
    }

    #[test]
    fn blocks_reproduce_mck_in_transformed_coordinates() {
        // T maps (Z, B, T, D, θb1, θb2) to q; T^T K T must equal the block matrices up to the
        // factor 2 carried by the (m_c, 2 m_b) mass convention on the bogie coordinates.
        let v = thalys();
        let (k, _, _, _) = v.mck();
        let b = v.blocks().unwrap();
        // Bounce: z_b1 = z_b2 = B. Generalised stiffness on (Z, B).
        let mut t = SMatrix::<f64, 6, 2>::zeros();
        t[(dof::ZC, 0)] = 1.0;
        t[(dof::ZB1, 1)] = 1.0;
        t[(dof::ZB2, 1)] = 1.0;
        let kb = t.transpose() * k * t;
        assert!((kb[(0, 0)] - b.bounce.k[0]).abs() < 1e-6);
        assert!((kb[(0, 1)] - b.bounce.k[1]).abs() < 1e-6);
        assert!((kb[(1, 1)] - b.bounce.k[2]).abs() < 1e-6);
        // Pitch: z_b1 = D, z_b2 = −D.
        let mut t = SMatrix::<f64, 6, 2>::zeros();
        t[(dof::THC, 0)] = 1.0;
        t[(dof::ZB1, 1)] = 1.0;
        t[(dof::ZB2, 1)] = -1.0;
        let kp = t.transpose() * k * t;
        assert!((kp[(0, 0)] - b.pitch.k[0]).abs() < 1e-3);
        assert!((kp[(0, 1)] - b.pitch.k[1]).abs() < 1e-6);
        assert!((kp[(1, 1)] - b.pitch.k[2]).abs() < 1e-6);
    }

    fn thalys_flex(f_b: f64) -> Vehicle {
        // SPEC §9 reference case: L = 25.5 m, ζ_b = 0.02.
        thalys().with_flex(Some(BodyFlex { length_m: 25.5, bending_hz: f_b, damping_ratio: 0.02 }))
    }

    #[test]
    fn flexible_model_matrices_are_symmetric_and_a_uniform_lift_does_not_bend_the_body() {
        let v = thalys_flex(10.0).validated().unwrap();
        let (m, k, c, kw, _) = v.mck7().unwrap();
        assert!((k - k.transpose()).norm() <= 1e-12 * k.norm());
        assert!((c - c.transpose()).norm() <= 1e-12 * c.norm());
        assert!((m - Mat7::from_diagonal(&m.diagonal())).norm() == 0.0, "M stays diagonal (φ ⟂ 1, x)");
        // K q = K_w h·1 has the rigid lift q = (h, 0, h, 0, h, 0, 0): the secondary deflections
        // vanish, so the bending coordinate is not loaded (closed form).
        let h = 0.01;
        let q = k.lu().solve(&(kw * nalgebra::Vector4::repeat(h))).unwrap();
        let expected = Vec7::from([h, 0.0, h, 0.0, h, 0.0, 0.0]);
        assert!((q - expected).norm() < 1e-12, "{q}");
        // The 6×6 rigid part of K is the rigid model's K plus the secondary φ_c couplings only.
        let (k6, _, _, _) = v.with_flex(None).mck();
        assert!((k.fixed_view::<6, 6>(0, 0) - k6).norm() <= 1e-9 * k6.norm());
    }

    #[test]
    fn bounce_triple_is_the_projection_of_the_7dof_matrices() {
        // T maps (Z, B, Q) to q (z_b1 = z_b2 = B); Tᵀ K T and Tᵀ C T must be the triple's.
        let v = thalys_flex(10.0);
        let (_, k, c, _, _) = v.mck7().unwrap();
        let fb = v.blocks_flex().unwrap();
        assert!(v.blocks().is_none(), "the rigid block form must not be used for a flexible body");
        let mut t = SMatrix::<f64, 7, 3>::zeros();
        t[(dof::ZC, 0)] = 1.0;
        t[(dof::ZB1, 1)] = 1.0;
        t[(dof::ZB2, 1)] = 1.0;
        t[(dof::QB, 2)] = 1.0;
        for (full, tri) in [(t.transpose() * k * t, fb.bounce.k), (t.transpose() * c * t, fb.bounce.c)] {
            let want = Block3::full(&tri);
            for r in 0..3 {
                for col in 0..3 {
                    let scale = full[(r, r)].abs().max(full[(col, col)].abs());
                    assert!((full[(r, col)] - want[r][col]).abs() <= 1e-12 * scale, "({r},{col})");
                }
            }
        }
        // The pitch coordinates do not couple with q_b (φ symmetric): K[θ_c, q_b] = 0.
        assert!(k[(dof::THC, dof::QB)].abs() <= 1e-9 * k[(dof::THC, dof::THC)].abs());
        assert!((fb.phi_c - (-0.63528)).abs() < 5e-6);
    }

    #[test]
    fn flexible_thalys_modes_match_spec_section_9() {
        // SPEC §9 reference values (independent implementation, tolerance 0.2 %): undamped
        // 1.6680 (body bounce), 2.3515, 7.2190, 7.4435, 9.1108, 9.1108, 10.1990 (body bending) Hz;
        // the damped bending entry 10.0765 Hz (|λ|/2π), ζ 0.0397.
        let m = crate::model::modal::modes(&thalys_flex(10.0));
        let want = [1.6680, 2.3515, 7.2190, 7.4435, 9.1108, 9.1108, 10.1990];
        assert_eq!(m.undamped.len(), 7);
        for (u, w) in m.undamped.iter().zip(want) {
            assert!((u.freq_hz / w - 1.0).abs() < 2e-3, "{} Hz vs {w} ({})", u.freq_hz, u.kind);
        }
        assert_eq!(m.undamped[0].kind, crate::model::modal::kind::BODY_BOUNCE);
        assert_eq!(m.undamped[6].kind, crate::model::modal::kind::BODY_BENDING);
        let bend: Vec<_> = m.damped.iter().filter(|d| d.kind == crate::model::modal::kind::BODY_BENDING).collect();
        assert_eq!(bend.len(), 1, "{:?}", m.damped);
        assert!((bend[0].freq_hz / 10.0765 - 1.0).abs() < 2e-3, "{}", bend[0].freq_hz);
        assert!((bend[0].damping_ratio / 0.0397 - 1.0).abs() < 2e-3, "{}", bend[0].damping_ratio);
    }

    #[test]
    fn a_very_stiff_body_has_the_rigid_modes() {
        // SPEC §9: rigid limit f_b → ∞. At 1e5 Hz the six rigid-body modes move by < 1e-4.
        let rigid = crate::model::modal::modes(&thalys());
        let flex = crate::model::modal::modes(&thalys_flex(1e5));
        for (r, f) in rigid.undamped.iter().zip(&flex.undamped) {
            assert!((f.freq_hz / r.freq_hz - 1.0).abs() < 1e-4, "{} vs {}", f.freq_hz, r.freq_hz);
            assert_eq!(f.kind, r.kind);
        }
    }
}
