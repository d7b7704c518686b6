//! The coefficient form of the step loop against the matrix-form reference
//! [`FossenModel`] (issue 13, item 7), and hand-checked properties of the matrices.
//!
//! Closeness: two numbers `a`, `b` agree when `|a - b| <= 1e-12 max(1, |a|, |b|)`, component by
//! component (relative for magnitudes above 1, absolute below: the states are in SI units of
//! order 1, so an absolute floor of 1e-12 m, rad, m/s, rad/s is far below anything physical,
//! and it keeps components that cancel to nearly 0 from demanding a relative match of their
//! round-off). The two forms round differently (the reference multiplies by `M⁻¹` from a 3×3
//! inversion, the kernel by `M1 = 1/(m - Xu_dot)`; the reference uses `std`'s sine and cosine,
//! the kernel `fastmath`'s), so they agree to a few ulp of the largest term, not bit for bit.
//!
//! Compared: the scalar derivative ([`derivative`]), one RK4 step ([`rk4_step`],
//! [`rk4_step_with`] with its returned sine/cosine), a control period of sub-steps
//! ([`integrate`]), and the batched kernel itself: a [`BatchEnv`] of 1 to 20 envs (the scalar
//! remainder and the SIMD chunks, every supported instruction set) stepped once from random
//! states with random actions, with and without randomisation (per-env parameter scales,
//! ocean current).

#![allow(clippy::unwrap_used, clippy::panic, clippy::indexing_slicing)]

use auv_core::batch::{Autoreset, BatchEnv, SimdLevel, SoaOut};
use auv_core::disturbances::params::apply_scales;
use auv_core::disturbances::{
    CurrentSpec, DisturbanceSpec, ParamRandomization, RandomizationConfig, Randomizer, ScaleDist, PARAM_DIM,
};
use auv_core::dynamics::{
    derivative, integrate, rk4_step, rk4_step_with, ActuatorLimits, FossenModel, Input, Medium, ModelParams, State,
};
use auv_core::task::{Envelope, TaskConfig, FLAG_DIM, INFO_DIM};
use auv_core::AuvError;
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

const REL: f64 = 1e-12;

/// `|a - b| <= REL max(1, |a|, |b|)` for every component; the message names the worst one.
fn assert_close(what: &str, a: &State, b: &State) {
    let names = ["x", "y", "psi", "u", "v", "r"];
    for ((name, x), y) in names.iter().zip(a.to_array()).zip(b.to_array()) {
        let tol = REL * 1f64.max(x.abs()).max(y.abs());
        assert!((x - y).abs() <= tol, "{what}: {name} differs: {x:e} vs {y:e} (|diff| {:e} > {tol:e})", (x - y).abs());
    }
}

fn nominal() -> impl Strategy<Value = ModelParams> {
    prop_oneof![Just(ModelParams::PAPER), Just(ModelParams::PRESTERO_NR_DOT)]
}

/// A nominal set scaled as the randomisation scales it (`apply_scales`), each scale in
/// `[0.1, 10]` (`SCALE_MAX = 10`); every such set is valid (all scaled signs are kept).
fn params() -> impl Strategy<Value = ModelParams> {
    (nominal(), prop::array::uniform8(0.1f64..10.0)).prop_map(|(p, s): (ModelParams, [f64; PARAM_DIM])| {
        let q = apply_scales(&p, &s);
        q.validate().unwrap();
        q
    })
}

/// A state in the default envelope (|u|, |v|, |r| <= 10), positions within 1 km, the
/// heading unwrapped over several turns.
fn state() -> impl Strategy<Value = State> {
    (-1e3f64..1e3, -1e3f64..1e3, -20.0f64..20.0, -10.0f64..10.0, -10.0f64..10.0, -10.0f64..10.0)
        .prop_map(|(x, y, psi, u, v, r)| State { x, y, psi, u, v, r })
}

fn input() -> impl Strategy<Value = Input> {
    (-200.0f64..200.0, -100.0f64..100.0).prop_map(|(tau_u, tau_r)| Input { tau_u, tau_r })
}

/// Disturbance accelerations up to 2 (the paper's are 0.7 and 0.45) and a current up to 5 m/s
/// per axis.
fn medium() -> impl Strategy<Value = Medium> {
    (-2.0f64..2.0, -2.0f64..2.0, -2.0f64..2.0, -5.0f64..5.0, -5.0f64..5.0)
        .prop_map(|(d_u, d_v, d_r, vc_x, vc_y)| Medium { d_u, d_v, d_r, vc_x, vc_y })
}

/// `‖J‖∞` of the kinetics' Jacobian `J = ∂ν'/∂ν` at `s` [1/s]: the fastest rate of the
/// velocity dynamics there. A step `h` with `h ‖J‖∞ <= 1` resolves them (the kinematics have
/// no faster rate than `|r|`, which the bound contains). Longer steps with the stiffer random
/// plants (a tenth of the mass, ten times the damping) leave RK4's stability region; both
/// forms then blow up and their round-off differences grow with them, so that regime is not
/// a test of the model.
fn rate_bound(p: &ModelParams, s: &State) -> f64 {
    let c = p.coeffs();
    let (u, v, r) = (s.u.abs(), s.v.abs(), s.r.abs());
    let rows = [
        c.m1 * (c.xu.abs() + c.a23.abs() * (r + v)),
        c.m2 * (c.yv.abs() + c.a13.abs() * (r + u)),
        c.m3 * (c.nr.abs() + c.a12.abs() * (v + u)),
    ];
    rows.into_iter().fold(r, f64::max)
}

/// A step `frac / ‖J‖∞`, at most 0.1 s.
fn step(p: &ModelParams, s: &State, frac: f64) -> f64 {
    (frac / rate_bound(p, s)).min(0.1)
}

fn nu(s: &State) -> Vector3<f64> {
    Vector3::new(s.u, s.v, s.r)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn derivative_matches_the_matrix_form(p in params(), s in state(), tau in input(), w in medium()) {
        let model = FossenModel::new(&p).unwrap();
        let (sn, cs) = auv_core::fastmath::sin_cos(s.psi);
        assert_close("derivative", &derivative(&p.coeffs(), &s, sn, cs, &tau, &w), &model.derivative(&s, &tau, &w));
    }

    #[test]
    fn rk4_step_matches_the_matrix_form(
        p in params(), s in state(), tau in input(), w in medium(), frac in 1e-3f64..1.0,
    ) {
        let model = FossenModel::new(&p).unwrap();
        let h = step(&p, &s, frac);
        let c = p.coeffs();
        let want = model.rk4_step(&s, &tau, &w, h);
        assert_close("rk4_step", &rk4_step(&c, &s, &tau, &w, h), &want);
        // the batch's entry point, here with std's sine and cosine: the pair it returns is that
        // of the final heading
        let (sn, cs) = s.psi.sin_cos();
        let (got, sn1, cs1) = rk4_step_with(&c, &s, sn, cs, &tau, &w, h, f64::sin_cos);
        assert_close("rk4_step_with", &got, &want);
        prop_assert!((sn1 - want.psi.sin()).abs() <= REL && (cs1 - want.psi.cos()).abs() <= REL);
    }

    #[test]
    fn control_period_matches_the_matrix_form(
        p in params(), s in state(), tau in input(), w in medium(), frac in 1e-3f64..1.0, substeps in 1u32..6,
    ) {
        let model = FossenModel::new(&p).unwrap();
        let dt = f64::from(substeps) * step(&p, &s, frac);
        let got = integrate(&p.coeffs(), &s, &tau, &w, dt, substeps);
        assert_close("integrate", &got, &model.integrate(&s, &tau, &w, dt, substeps));
    }

    /// `M` is symmetric positive definite and `M M⁻¹ = I`; `C(ν)` is skew-symmetric (so it
    /// does no work); `D` is symmetric positive semi-definite; power balance
    /// `d/dt (½ νᵀ M ν) = νᵀ (τ - D ν) + νᵀ M d`.
    #[test]
    fn matrices_have_their_structure(p in params(), s in state(), tau in input(), w in medium()) {
        let model = FossenModel::new(&p).unwrap();
        let m = model.mass();
        prop_assert_eq!(m, &m.transpose());
        prop_assert!(m.cholesky().is_some(), "M is not positive definite: {}", m);
        prop_assert!(m.symmetric_eigenvalues().iter().all(|&l| l > 0.0));
        let id = m * model.mass_inverse();
        prop_assert!((id - Matrix3::identity()).abs().max() <= 4.0 * f64::EPSILON, "M M^-1 = {}", id);
        let v = nu(&s);
        let c = model.coriolis(&v);
        prop_assert_eq!(c, -c.transpose());
        prop_assert_eq!(model.coriolis_rigid_body(&v), -model.coriolis_rigid_body(&v).transpose());
        prop_assert_eq!(model.coriolis_added_mass(&v), -model.coriolis_added_mass(&v).transpose());
        let work = v.dot(&(c * v));
        prop_assert!(work.abs() <= 1e-12 * (m.max() * v.norm_squared()), "nu' C nu = {}", work);
        let d = model.damping();
        prop_assert_eq!(d, &d.transpose());
        prop_assert!(d.symmetric_eigenvalues().iter().all(|&l| l >= 0.0));
        prop_assert!(v.dot(&(d * v)) >= 0.0);
        // power balance of the kinetics (the Coriolis terms cancel)
        let nu_dot = model.nu_dot(&v, &tau, &w);
        let lhs = v.dot(&(m * nu_dot));
        let dist = Vector3::new(w.d_u, w.d_v, w.d_r);
        let tau_v = Vector3::new(tau.tau_u, 0.0, tau.tau_r);
        let rhs = v.dot(&tau_v) - v.dot(&(d * v)) + v.dot(&(m * dist));
        let mag = v.abs().dot(&(tau_v.abs() + c.abs() * v.abs() + d.abs() * v.abs() + m.abs() * dist.abs()));
        prop_assert!((lhs - rhs).abs() <= 1e-12 * (1.0 + mag), "power {} vs {}", lhs, rhs);
        // R(psi) is a rotation about z
        let r = FossenModel::rotation(s.psi);
        prop_assert!((r.transpose() * r - Matrix3::identity()).abs().max() <= 4.0 * f64::EPSILON);
        prop_assert!((r.determinant() - 1.0).abs() <= 4.0 * f64::EPSILON);
    }
}

/// The matrices of the paper's parameters, checked by hand against SPEC §1's derived numbers.
#[test]
fn paper_matrices_by_hand() {
    let model = FossenModel::new(&ModelParams::PAPER).unwrap();
    let eq = |a: &Matrix3<f64>, b: Matrix3<f64>| (a - b).abs().max() <= 1e-12;
    // M = diag(30.48 + 0.93, 30.48 + 35.5, 3.45 + 35.5) = diag(1/M1, 1/M2, 1/M3)
    assert!(eq(model.mass(), Matrix3::from_diagonal(&Vector3::new(31.41, 65.98, 38.95))));
    assert!(eq(model.mass_inverse(), Matrix3::from_diagonal(&Vector3::new(1.0 / 31.41, 1.0 / 65.98, 1.0 / 38.95))));
    assert!(eq(model.mass_rigid_body(), Matrix3::from_diagonal(&Vector3::new(30.48, 30.48, 3.45))));
    assert!(eq(model.added_mass(), Matrix3::from_diagonal(&Vector3::new(0.93, 35.5, 35.5))));
    assert!(eq(model.damping(), Matrix3::from_diagonal(&Vector3::new(8.8065, 65.5457, 6.7352))));
    // nu = (1, 0.5, 0.2): C_RB = [[0, -6.096, 0], [6.096, 0, 0], 0]; C_A has Yv_dot v = -17.75
    // and Xu_dot u = -0.93
    let v = Vector3::new(1.0, 0.5, 0.2);
    assert!(eq(&model.coriolis_rigid_body(&v), Matrix3::new(0.0, -6.096, 0.0, 6.096, 0.0, 0.0, 0.0, 0.0, 0.0)));
    assert!(eq(&model.coriolis_added_mass(&v), Matrix3::new(0.0, 0.0, -17.75, 0.0, 0.0, 0.93, 17.75, -0.93, 0.0)));
    // -C(nu) nu = [a23 v r, a13 u r, a12 u v] = [65.98 * 0.1, -31.41 * 0.2, -34.57 * 0.5]
    let c_nu = -(model.coriolis(&v) * v);
    assert!((c_nu - Vector3::new(6.598, -6.282, -17.285)).abs().max() <= 1e-12, "{c_nu}");
    // the other common parametrisation of C_RB gives the same C_RB(nu) nu (x_g = 0)
    let m = ModelParams::PAPER.m_kg;
    let c_rb_lin = Matrix3::new(0.0, 0.0, -m * v.y, 0.0, 0.0, m * v.x, m * v.y, -m * v.x, 0.0);
    assert!(((c_rb_lin - model.coriolis_rigid_body(&v)) * v).abs().max() <= 1e-12);
    // R(pi/2) maps surge onto +y
    let r = FossenModel::rotation(std::f64::consts::FRAC_PI_2) * Vector3::new(1.0, 0.0, 0.0);
    assert!((r - Vector3::new(0.0, 1.0, 0.0)).abs().max() <= 1e-15);
    // the kinematics add the current: at rest, eta' = (Vc_x, Vc_y, 0)
    let w = Medium { vc_x: 0.3, vc_y: -0.2, ..Medium::default() };
    let d = model.derivative(&State { psi: 1.0, ..State::default() }, &Input::default(), &w);
    assert_eq!((d.x, d.y, d.psi, d.u, d.v, d.r), (0.3, -0.2, 0.0, 0.0, 0.0, 0.0));
}

#[test]
fn invalid_parameters_are_rejected_with_their_field() {
    let p = ModelParams { yv_dot_kg: 40.0, ..ModelParams::PAPER }; // m - Yv_dot < 0
    assert!(matches!(FossenModel::new(&p), Err(AuvError::InvalidConfig { field, .. }) if field == "params.yv_dot_kg"));
    let p = ModelParams { nr_kgm2_s: 1.0, ..ModelParams::PAPER }; // energy injection
    assert!(matches!(FossenModel::new(&p), Err(AuvError::InvalidConfig { field, .. }) if field == "params.nr_kgm2_s"));
}

/// One env's inputs to the batched check.
#[derive(Debug, Clone)]
struct EnvCase {
    s: State,
    action: [f64; 2],
}

fn env_case() -> impl Strategy<Value = EnvCase> {
    // |u|, |v|, |r| <= 5: one step cannot leave the envelope (100) below, so no step is
    // rolled back; actions beyond [-1, 1] check the clamp
    (-1e3f64..1e3, -1e3f64..1e3, -20.0f64..20.0, -5.0f64..5.0, -5.0f64..5.0, -5.0f64..5.0, -1.5f64..1.5, -1.5f64..1.5)
        .prop_map(|(x, y, psi, u, v, r, a_u, a_r)| EnvCase { s: State { x, y, psi, u, v, r }, action: [a_u, a_r] })
}

/// What the batched check varies besides the envs.
#[derive(Debug, Clone)]
struct BatchCase {
    params: ModelParams,
    limits: ActuatorLimits,
    d: [f64; 3],
    dt: f64,
    substeps: u32,
    /// With randomisation: a constant current (speed, direction) and every parameter scale
    /// drawn per env from `U[0.5, 2)`.
    dr: Option<(f64, f64)>,
    envs: Vec<EnvCase>,
}

fn batch_case() -> impl Strategy<Value = BatchCase> {
    (
        params(),
        (1.0f64..200.0, 1.0f64..100.0),
        prop::array::uniform3(-1.0f64..1.0),
        0.01f64..1.0,
        1u32..5,
        prop::option::of((0.0f64..2.0, -3.0f64..3.0)),
        prop::collection::vec(env_case(), 1..=20),
    )
        .prop_map(|(params, (lu, lr), d, frac, substeps, dr, envs)| {
            // a sub-step that resolves every env's dynamics: with randomisation, each entry of
            // the Jacobian grows at most 4-fold (a parameter over an effective mass, each
            // scaled by [0.5, 2))
            let k = if dr.is_some() { 4.0 } else { 1.0 };
            let fastest = envs.iter().map(|e| k * rate_bound(&params, &e.s)).fold(0.0, f64::max);
            let dt = f64::from(substeps) * (frac / fastest).min(0.1);
            (params, (lu, lr), d, dt, substeps, dr, envs)
        })
        .prop_map(|(params, (lu, lr), d, dt, substeps, dr, envs)| BatchCase {
            params,
            limits: ActuatorLimits { tau_u_max_n: lu, tau_r_max_nm: lr },
            d,
            dt,
            substeps,
            dr,
            envs,
        })
}

fn task(c: &BatchCase) -> TaskConfig {
    let mut randomization = RandomizationConfig::default();
    if let Some((speed_m_s, direction_rad)) = c.dr {
        randomization.current = CurrentSpec::Constant { speed_m_s, direction_rad };
        let u = ScaleDist::Uniform { lo: 0.5, hi: 2.0 };
        randomization.params = ParamRandomization {
            m_kg: u,
            iz_kgm2: u,
            xu_kg_s: u,
            yv_kg_s: u,
            nr_kgm2_s: u,
            xu_dot_kg: u,
            yv_dot_kg: u,
            nr_dot_kgm2: u,
        };
    }
    TaskConfig {
        params: c.params,
        limits: c.limits,
        disturbance: DisturbanceSpec::Constant { d_u: c.d[0], d_v: c.d[1], d_r: c.d[2] },
        dt_s: c.dt,
        substeps: c.substeps,
        horizon_s: 10.0,
        lost_track_m: 1e4,
        envelope: Envelope { u_max_m_s: 100.0, v_max_m_s: 100.0, r_max_rad_s: 100.0 },
        randomization,
        ..TaskConfig::default()
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, failure_persistence: None, ..ProptestConfig::default() })]

    /// One `BatchEnv::step` of every env against `substeps` RK4 steps of the matrix form with
    /// the env's plant (the nominal parameters, or the env's scaled ones), its medium (the
    /// configured disturbance plus the randomised current) and the clamped, scaled action.
    #[test]
    fn batched_step_matches_the_matrix_form(c in batch_case()) {
        let cfg = task(&c);
        let n = c.envs.len();
        let rz = Randomizer::new(&cfg.randomization, cfg.dt_s, cfg.params).unwrap();
        for level in [SimdLevel::Portable, SimdLevel::Avx2, SimdLevel::Avx512] {
            if !level.supported() {
                continue;
            }
            let mut e = BatchEnv::new(cfg.clone(), n, Autoreset::NextStep).unwrap();
            e.set_simd_level(level).unwrap();
            let od = e.obs_dim();
            let (mut obs, mut reward) = (vec![0.0f32; n * od], vec![0.0; n]);
            let (mut flags, mut info) = (vec![false; n * FLAG_DIM], vec![0.0; n * INFO_DIM]);
            let seeds: Vec<u64> = (0..n as u64).map(|i| 7 + i).collect();
            let mut out = SoaOut { obs: &mut obs, reward: &mut reward, flags: &mut flags, info: &mut info };
            e.reset_all(Some(&seeds), &mut out).unwrap();
            let mut want = Vec::with_capacity(n);
            for (i, env) in c.envs.iter().enumerate() {
                e.set_state(i, env.s).unwrap();
                e.actions_mut()[2 * i..2 * i + 2].copy_from_slice(&env.action);
                let cmd = [
                    env.action[0].clamp(-1.0, 1.0) * c.limits.tau_u_max_n,
                    env.action[1].clamp(-1.0, 1.0) * c.limits.tau_r_max_nm,
                ];
                let mut w = e.medium(i).unwrap();
                let (plant, tau) = match e.randomization_state(i).unwrap() {
                    None => {
                        prop_assert!(c.dr.is_none());
                        (c.params, cmd)
                    }
                    Some(st) => {
                        // the pre-pass's medium and actuator, on a copy of the env's state
                        let mut st = st.clone();
                        let t = f64::from(e.elapsed_steps(i).unwrap()) * cfg.dt_s;
                        let z = rz.medium(&mut st, t);
                        w = Medium {
                            d_u: w.d_u + z.d_u,
                            d_v: w.d_v + z.d_v,
                            d_r: w.d_r + z.d_r,
                            vc_x: w.vc_x + z.vc_x,
                            vc_y: w.vc_y + z.vc_y,
                        };
                        prop_assert!(st.scales().iter().all(|s| (0.5..2.0).contains(s)));
                        (st.plant_params(&cfg.params), rz.actuate(&mut st, cmd))
                    }
                };
                let tau = Input { tau_u: tau[0], tau_r: tau[1] };
                let model = FossenModel::new(&plant).unwrap();
                want.push(model.integrate(&env.s, &tau, &w, cfg.dt_s, cfg.substeps));
            }
            let mut out = SoaOut { obs: &mut obs, reward: &mut reward, flags: &mut flags, info: &mut info };
            e.step(&mut out, None).unwrap();
            for (i, w) in want.iter().enumerate() {
                prop_assert!(!flags[2 * n + i], "env {} diverged", i);
                assert_close(&format!("{level:?}: env {i} of {n}"), &e.state(i).unwrap(), w);
            }
        }
    }
}
