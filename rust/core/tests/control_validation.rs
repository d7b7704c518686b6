//! Test 7: validation names the offending field; plus API edge cases (convergence time,
//! simulate arguments, memory rules, finiteness of the law for arbitrary finite inputs).

// Helpers outside `#[test]` fns are test code too: failing loudly is their job.
#![allow(clippy::unwrap_used, clippy::panic)]

use auv_core::control::{
    control, convergence_time, simulate, ControlOutput, ControllerInput, ControllerMemory, ControllerParams,
};
use auv_core::dynamics::{ActuatorLimits, Medium, ModelParams, State};
use auv_core::trajectories::{Line, Trajectory};
use auv_core::AuvError;
use proptest::prelude::*;

fn field_of(r: auv_core::Result<()>) -> String {
    match r {
        Err(AuvError::InvalidConfig { field, .. }) => field,
        other => panic!("expected InvalidConfig, got {other:?}"),
    }
}

#[test]
fn validation_rejects_bad_params_naming_the_field() {
    let p = ControllerParams::PAPER_CASE1;
    assert!(p.validate().is_ok() && p.ntsmc().validate().is_ok());
    assert!(ControllerParams::PAPER_CASE2.validate().is_ok());
    let cases: Vec<(ControllerParams, &str)> = vec![
        (ControllerParams { g_x: 0.0, ..p }, "controller.g_x"),
        (ControllerParams { g_y: -1.0, ..p }, "controller.g_y"),
        (ControllerParams { h_x: f64::NAN, ..p }, "controller.h_x"),
        (ControllerParams { h_y: 0.0, ..p }, "controller.h_y"),
        (ControllerParams { alpha1: -0.1, ..p }, "controller.alpha1"),
        (ControllerParams { alpha2: f64::INFINITY, ..p }, "controller.alpha2"),
        (ControllerParams { beta1: 0.0, ..p }, "controller.beta1"),
        (ControllerParams { beta2: -1.3, ..p }, "controller.beta2"),
        (ControllerParams { gamma2: 1.0, ..p }, "controller.gamma2"),
        (ControllerParams { gamma2: 2.0, ..p }, "controller.gamma2"),
        (ControllerParams { gamma1: 5.0 / 3.0, ..p }, "controller.gamma1"),
        (ControllerParams { gamma1: 1.2, ..p }, "controller.gamma1"),
        (ControllerParams { k1: 0.0, ..p }, "controller.k1"),
        (ControllerParams { k2: -10.0, ..p }, "controller.k2"),
        (ControllerParams { l1: -1.0, ..p }, "controller.l1"),
        (ControllerParams { l2: f64::NAN, ..p }, "controller.l2"),
        (ControllerParams { phi: 0.0, ..p }, "controller.phi"),
        (ControllerParams { ue_int0: f64::NAN, ..p }, "controller.ue_int0"),
        (ControllerParams { den_min: 0.0, ..p }, "controller.den_min"),
    ];
    for (bad, field) in cases {
        assert_eq!(field_of(bad.validate()), field);
    }
    // allowed edge values
    assert!(ControllerParams { l1: 0.0, l2: 0.0, alpha1: 0.0, ..p }.validate().is_ok());
}

#[test]
fn simulate_validates_its_arguments() {
    let m = ModelParams::PAPER;
    let p = ControllerParams::PAPER_CASE1;
    let t = Trajectory::Line(Line::PAPER);
    let w = Medium::default();
    let s = State::default();
    let f = |r: auv_core::Result<auv_core::control::Trace>| field_of(r.map(|_| ()));
    assert_eq!(f(simulate(&m, &m, &p, &t, &w, s, 0.0, 1.0, None, 1)), "simulate.dt");
    assert_eq!(f(simulate(&m, &m, &p, &t, &w, s, 1e-3, -1.0, None, 1)), "simulate.horizon_s");
    assert_eq!(f(simulate(&m, &m, &p, &t, &w, s, 1e-3, 1.0, None, 0)), "simulate.record_every");
    let bad_p = ControllerParams { phi: -1.0, ..p };
    assert_eq!(f(simulate(&m, &m, &bad_p, &t, &w, s, 1e-3, 1.0, None, 1)), "controller.phi");
    let bad_l = ActuatorLimits { tau_u_max_n: 0.0, tau_r_max_nm: 1.0 };
    assert_eq!(f(simulate(&m, &m, &p, &t, &w, s, 1e-3, 1.0, Some(bad_l), 1)), "limits.tau_u_max_n");
    let bad_m = ModelParams { xu_kg_s: 1.0, ..m };
    assert_eq!(f(simulate(&bad_m, &m, &p, &t, &w, s, 1e-3, 1.0, None, 1)), "params.xu_kg_s");
    // recording stride and sizes
    let tr = simulate(&m, &m, &p, &t, &w, s, 1e-3, 1.0, None, 10).unwrap();
    assert_eq!(tr.len(), 101);
    assert!((tr.t[100] - 1.0).abs() < 1e-12);
    assert_eq!(tr.u_e.len(), 101);
    // limits are applied to the recorded command
    let lim = ActuatorLimits::DEFAULT;
    let tr = simulate(&m, &m, &p, &t, &w, s, 1e-3, 2.0, Some(lim), 1).unwrap();
    assert!(
        tr.tau_u.iter().all(|x| x.abs() <= lim.tau_u_max_n) && tr.tau_r.iter().all(|x| x.abs() <= lim.tau_r_max_nm)
    );
}

#[test]
fn convergence_time_semantics() {
    let t: Vec<f64> = (0..5).map(f64::from).collect();
    assert_eq!(convergence_time(&t, &[0.0; 5], 0.1), Some(0.0));
    assert_eq!(convergence_time(&t, &[1.0, 1.0, 1.0, 1.0, 1.0], 0.1), None);
    assert_eq!(convergence_time(&t, &[1.0, -1.0, 0.0, 0.0, 1.0], 0.1), None);
    // last violation at t = 1 (|e| = 1), below at t = 2 (|e| = 0): crossing of 0.5 at 1.5
    assert_eq!(convergence_time(&t, &[1.0, -1.0, 0.0, 0.0, 0.0], 0.5), Some(1.5));
    // re-entry counts: the run must stay below for the rest
    assert_eq!(convergence_time(&t, &[1.0, 0.0, 1.0, 0.0, 0.0], 0.5), Some(2.5));
    // |e| == eps is not below
    assert_eq!(convergence_time(&t, &[0.5, 0.5, 0.5, 0.5, 0.0], 0.5), Some(3.0));
    // NaN is not below
    assert_eq!(convergence_time(&t, &[0.0, f64::NAN, 0.0, 0.0, 0.0], 0.5), Some(2.0));
    assert_eq!(convergence_time(&[], &[], 0.5), None);
}

#[test]
fn memory_rules() {
    let p = ControllerParams::PAPER_CASE1;
    let mut mem = ControllerMemory::new(&p);
    assert_eq!((mem.ue_int, mem.guard_count, mem.steps), (0.05, 0, 0));
    let out = ControlOutput { u_e: -0.5, guard_active: true, ..ControlOutput::default() };
    mem.advance(&out, 0.01);
    assert!((mem.ue_int - (0.05 - 0.005)).abs() < 1e-15);
    assert_eq!((mem.guard_count, mem.steps), (1, 1));
    mem.advance(&ControlOutput { u_e: 1.0, ..out }, 0.0);
    mem.advance(&ControlOutput { guard_active: false, ..out }, 0.0);
    assert_eq!((mem.guard_count, mem.steps), (2, 3));
    mem.reset(&p);
    assert_eq!(mem, ControllerMemory::new(&p));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, failure_persistence: None, ..ProptestConfig::default() })]
    /// The law never returns NaN or infinity for finite inputs of physical size (errors up to
    /// 1 km, speeds up to 20 m/s, yaw rate up to 10 rad/s, reference derivatives up to 1e2,
    /// |u~_e| up to 1e3), including exact zeros of every signal.
    #[test]
    fn control_is_finite_for_finite_inputs(
        x_e in prop_oneof![Just(0.0), -1e3f64..1e3], y_e in prop_oneof![Just(0.0), -1e3f64..1e3],
        psi in -10.0f64..10.0,
        u in prop_oneof![Just(0.0), -20.0f64..20.0], v in prop_oneof![Just(0.0), -20.0f64..20.0],
        r in prop_oneof![Just(0.0), -10.0f64..10.0],
        rv in prop::array::uniform2(-1e2f64..1e2), ra in prop::array::uniform2(-1e2f64..1e2),
        rj in prop::array::uniform2(-1e2f64..1e2),
        ue_int in prop_oneof![Just(0.0), -1e3f64..1e3], case2 in any::<bool>(), ntsmc in any::<bool>(),
    ) {
        let base = if case2 { ControllerParams::PAPER_CASE2 } else { ControllerParams::PAPER_CASE1 };
        let p = if ntsmc { base.ntsmc() } else { base };
        let c = ModelParams::PAPER.coeffs();
        let inp = ControllerInput { x_e, y_e, sin_psi: psi.sin(), cos_psi: psi.cos(), u, v, r, ref_v: rv, ref_a: ra, ref_j: rj };
        let mem = ControllerMemory { ue_int, ..ControllerMemory::new(&p) };
        let out = control(&c, &p, &mem, &inp);
        for x in [out.tau_u, out.tau_r, out.u_d, out.v_d, out.u_e, out.v_e, out.ve_dot, out.s1, out.s2, out.den] {
            prop_assert!(x.is_finite(), "{out:?}");
        }
        prop_assert_eq!(out.guard_active, out.den.abs() < p.den_min);
    }
}
