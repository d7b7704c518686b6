//! The plant of SPEC §1 written once in Fossen's matrix form, with `nalgebra`: the readable,
//! tested reference of the scalar coefficient form that the step loop runs
//! ([`super::derivative`], [`super::rk4_step_with`]).
//!
//! With `η = [x, y, ψ]ᵀ` in {I}, `ν = [u, v, r]ᵀ` in {B} and `τ = [τ_u, 0, τ_r]ᵀ` (no sway
//! input), the model is Fossen's 3-DOF manoeuvring model in the relative velocity (Fossen,
//! *Handbook of Marine Craft Hydrodynamics and Motion Control*, 2nd ed. 2021, §6.3 and §10.3;
//! 1st ed. 2011, §8.3), with the paper's equation numbers:
//!
//! ```text
//! η' = R(ψ) ν_r + [V_cx, V_cy, 0]ᵀ                         paper eqs. (1)-(3)
//! M ν_r' + C(ν_r) ν_r + D ν_r = τ,   ν_r' = M⁻¹ (τ - C(ν_r) ν_r - D ν_r) + d   eqs. (4)-(6)
//! ```
//!
//! - [`R(ψ)`](FossenModel::rotation) `= [[cos ψ, -sin ψ, 0], [sin ψ, cos ψ, 0], [0, 0, 1]]`,
//!   the rotation from {B} to {I} about the z axis: SPEC §1's `x'`, `y'` and `ψ' = r`.
//! - [`M`](FossenModel::mass) `= M_RB + M_A` with the rigid body `M_RB = diag(m, m, Iz)` (origin
//!   at the centre of gravity, `x_g = 0`) and the added mass `M_A = -diag(Xu_dot, Yv_dot,
//!   Nr_dot)`: `M = diag(m - Xu_dot, m - Yv_dot, Iz - Nr_dot) = diag(1/M1, 1/M2, 1/M3)` of
//!   SPEC §1. Symmetric positive definite whenever [`ModelParams::validate`] accepts the
//!   parameters (the effective masses are positive). `M⁻¹` is computed once, at construction.
//! - [`C(ν)`](FossenModel::coriolis) `= C_RB(ν) + C_A(ν)`, both skew-symmetric for every `ν`,
//!   so `νᵀ C(ν) ν = 0` (they do no work):
//!   - `C_RB(ν) = [[0, -m r, 0], [m r, 0, 0], [0, 0, 0]]`, the parametrisation independent of
//!     the linear velocities (the form the current model below needs; the other common form,
//!     `[[0, 0, -m v], [0, 0, m u], [m v, -m u, 0]]`, gives the same `C_RB(ν) ν` for `x_g = 0`);
//!   - `C_A(ν) = [[0, 0, Yv_dot v], [0, 0, -Xu_dot u], [-Yv_dot v, Xu_dot u, 0]]`.
//!
//!   Their sum gives `-C(ν) ν = [a23 v r, a13 u r, a12 u v]ᵀ` with SPEC §1's `a23 = m - Yv_dot`,
//!   `a13 = Xu_dot - m` and `a12 = Yv_dot - Xu_dot`.
//! - [`D`](FossenModel::damping) `= -diag(Xu, Yv, Nr)`, linear damping only: SPEC §1 has no
//!   quadratic (nonlinear) damping term, so `D(ν) = D` does not depend on `ν`. Positive
//!   semi-definite because every damping coefficient is `<= 0` (`ModelParams::validate`).
//! - `d = [d_u, d_v, d_r]ᵀ` ([`Medium`]) are the disturbance *accelerations* of SPEC §1, added to
//!   `ν'` after `M⁻¹` (a force disturbance `τ_d` would be `M d`).
//! - Ocean current: `ν_r = [u, v, r]ᵀ` is the velocity relative to the water (the state's `u, v`
//!   when a current is on) and the irrotational current `V_c` of [`Medium`] (in {I}, held over a
//!   step) is added to the kinematics. The kinetics keep their form in `ν_r` because `C_RB` is
//!   parametrised independently of the linear velocities (Fossen 2011 §8.3, Property 8.1) and
//!   `C_A` and `D` are functions of `ν_r` by definition.
//!
//! Parameter randomisation changes only the [`ModelParams`] the model is built from
//! ([`crate::disturbances::params::apply_scales`]); the matrices are those of the scaled
//! parameters.
//!
//! [`FossenModel::rk4_step`] is the classical RK4 of [`super::rk4_step`] on top of the matrix
//! derivative, with `sin`, `cos` from `std` (the step loop uses [`crate::fastmath`]'s; both
//! are within about an ulp of the exact values). `tests/dynamics_fossen.rs` checks the
//! coefficient form of the step loop, scalar and batched, against this model to 1e-12. The
//! step loop does not use this module: it stays the coefficient form, which is what the SIMD
//! passes compile to.

use nalgebra::{Matrix3, Vector3};

use super::{Input, Medium, ModelParams, State};
use crate::error::{AuvError, Result};

/// The 3-DOF model `M ν' + C(ν) ν + D ν = τ` of one set of [`ModelParams`], as `nalgebra`
/// matrices, with `M⁻¹` precomputed (see the [module documentation](self)).
///
/// ```
/// use approx::assert_relative_eq;
/// use auv_core::dynamics::{derivative, FossenModel, Input, Medium, ModelParams, State};
/// let model = FossenModel::new(&ModelParams::PAPER).unwrap();
/// let s = State { x: 1.0, y: -2.0, psi: 0.3, u: 1.2, v: -0.1, r: 0.2 };
/// let tau = Input { tau_u: 20.0, tau_r: -3.0 };
/// let w = Medium { d_u: 0.7, d_r: 0.45, ..Medium::default() };
/// let fast = derivative(&ModelParams::PAPER.coeffs(), &s, 0.3f64.sin(), 0.3f64.cos(), &tau, &w);
/// let reference = model.derivative(&s, &tau, &w);
/// assert_relative_eq!(fast.u, reference.u, epsilon = 1e-12);
/// assert_relative_eq!(fast.r, reference.r, epsilon = 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FossenModel {
    params: ModelParams,
    m_rb: Matrix3<f64>,
    m_a: Matrix3<f64>,
    m: Matrix3<f64>,
    m_inv: Matrix3<f64>,
    d: Matrix3<f64>,
}

impl FossenModel {
    /// Builds the matrices of `p` and inverts `M` once.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] when [`ModelParams::validate`] rejects `p`, or (which that
    /// check should make unreachable) when `M` is not invertible.
    pub fn new(p: &ModelParams) -> Result<Self> {
        p.validate()?;
        let m_rb = Matrix3::from_diagonal(&Vector3::new(p.m_kg, p.m_kg, p.iz_kgm2));
        let m_a = -Matrix3::from_diagonal(&Vector3::new(p.xu_dot_kg, p.yv_dot_kg, p.nr_dot_kgm2));
        let m = m_rb + m_a;
        let m_inv = m.try_inverse().ok_or_else(|| AuvError::invalid("params", format!("{p:?}"), "M is singular"))?;
        let d = -Matrix3::from_diagonal(&Vector3::new(p.xu_kg_s, p.yv_kg_s, p.nr_kgm2_s));
        Ok(FossenModel { params: *p, m_rb, m_a, m, m_inv, d })
    }

    /// The parameters the matrices were built from.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }

    /// The rigid-body inertia `M_RB = diag(m, m, Iz)`.
    pub fn mass_rigid_body(&self) -> &Matrix3<f64> {
        &self.m_rb
    }

    /// The added mass `M_A = -diag(Xu_dot, Yv_dot, Nr_dot)`.
    pub fn added_mass(&self) -> &Matrix3<f64> {
        &self.m_a
    }

    /// The system inertia `M = M_RB + M_A`.
    pub fn mass(&self) -> &Matrix3<f64> {
        &self.m
    }

    /// `M⁻¹`, computed at construction.
    pub fn mass_inverse(&self) -> &Matrix3<f64> {
        &self.m_inv
    }

    /// The rigid-body Coriolis-centripetal matrix `C_RB(ν) = [[0, -m r, 0], [m r, 0, 0], [0, 0, 0]]`
    /// of `ν = [u, v, r]ᵀ` (parametrised independently of the linear velocities).
    pub fn coriolis_rigid_body(&self, nu: &Vector3<f64>) -> Matrix3<f64> {
        let mr = self.params.m_kg * nu.z;
        Matrix3::new(0.0, -mr, 0.0, mr, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    /// The added-mass Coriolis-centripetal matrix `C_A(ν) = [[0, 0, Yv_dot v], [0, 0, -Xu_dot u],
    /// [-Yv_dot v, Xu_dot u, 0]]` of `ν = [u, v, r]ᵀ`.
    pub fn coriolis_added_mass(&self, nu: &Vector3<f64>) -> Matrix3<f64> {
        let p = &self.params;
        let (a, b) = (p.yv_dot_kg * nu.y, p.xu_dot_kg * nu.x);
        Matrix3::new(0.0, 0.0, a, 0.0, 0.0, -b, -a, b, 0.0)
    }

    /// `C(ν) = C_RB(ν) + C_A(ν)`.
    pub fn coriolis(&self, nu: &Vector3<f64>) -> Matrix3<f64> {
        self.coriolis_rigid_body(nu) + self.coriolis_added_mass(nu)
    }

    /// The damping matrix `D = -diag(Xu, Yv, Nr)` (linear only, so independent of `ν`).
    pub fn damping(&self) -> &Matrix3<f64> {
        &self.d
    }

    /// The rotation `R(ψ)` from {B} to {I} about the z axis.
    pub fn rotation(psi: f64) -> Matrix3<f64> {
        let (s, c) = psi.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    /// The kinematics `η' = R(ψ) ν_r + [V_cx, V_cy, 0]ᵀ`.
    pub fn eta_dot(&self, eta: &Vector3<f64>, nu: &Vector3<f64>, w: &Medium) -> Vector3<f64> {
        Self::rotation(eta.z) * nu + Vector3::new(w.vc_x, w.vc_y, 0.0)
    }

    /// The kinetics `ν_r' = M⁻¹ (τ - C(ν_r) ν_r - D ν_r) + d` with `τ = [τ_u, 0, τ_r]ᵀ`.
    pub fn nu_dot(&self, nu: &Vector3<f64>, tau: &Input, w: &Medium) -> Vector3<f64> {
        let tau = Vector3::new(tau.tau_u, 0.0, tau.tau_r);
        let d = Vector3::new(w.d_u, w.d_v, w.d_r);
        self.m_inv * (tau - self.coriolis(nu) * nu - self.d * nu) + d
    }

    /// The state derivative `(η', ν_r')` of `s`, as a [`State`] of rates.
    pub fn derivative(&self, s: &State, tau: &Input, w: &Medium) -> State {
        let (eta, nu) = split(s);
        join(&self.eta_dot(&eta, &nu, w), &self.nu_dot(&nu, tau, w))
    }

    /// One classical RK4 step of length `h` \[s\] with `tau` and `w` held (the scheme of
    /// [`super::rk4_step`]).
    pub fn rk4_step(&self, s: &State, tau: &Input, w: &Medium, h: f64) -> State {
        let f = |eta: &Vector3<f64>, nu: &Vector3<f64>| (self.eta_dot(eta, nu, w), self.nu_dot(nu, tau, w));
        let (eta, nu) = split(s);
        let (k1e, k1n) = f(&eta, &nu);
        let (k2e, k2n) = f(&(eta + k1e * (0.5 * h)), &(nu + k1n * (0.5 * h)));
        let (k3e, k3n) = f(&(eta + k2e * (0.5 * h)), &(nu + k2n * (0.5 * h)));
        let (k4e, k4n) = f(&(eta + k3e * h), &(nu + k3n * h));
        let h6 = h / 6.0;
        join(&(eta + (k1e + k2e * 2.0 + k3e * 2.0 + k4e) * h6), &(nu + (k1n + k2n * 2.0 + k3n * 2.0 + k4n) * h6))
    }

    /// `substeps` RK4 steps of `dt / substeps` (the control period of [`super::integrate`];
    /// `substeps == 0` is treated as 1).
    pub fn integrate(&self, s: &State, tau: &Input, w: &Medium, dt: f64, substeps: u32) -> State {
        let n = substeps.max(1);
        let h = dt / f64::from(n);
        (0..n).fold(*s, |s, _| self.rk4_step(&s, tau, w, h))
    }
}

/// `(η, ν)` of a state.
fn split(s: &State) -> (Vector3<f64>, Vector3<f64>) {
    (Vector3::new(s.x, s.y, s.psi), Vector3::new(s.u, s.v, s.r))
}

/// The state of `(η, ν)`.
fn join(eta: &Vector3<f64>, nu: &Vector3<f64>) -> State {
    State { x: eta.x, y: eta.y, psi: eta.z, u: nu.x, v: nu.y, r: nu.z }
}
