//! Tests of the fast transcendental functions, the block normals and the flush.

use super::*;
use crate::rng::EnvRng;

/// Distance in units in the last place (0 for equal values, including both zeros).
fn ulps(a: f64, b: f64) -> u64 {
    if a == b {
        return 0;
    }
    let key = |x: f64| {
        let b = x.to_bits() as i64;
        if b < 0 {
            i64::MIN - b
        } else {
            b
        }
    };
    key(a).abs_diff(key(b))
}

#[test]
fn sin_cos_within_one_ulp_of_std_over_wide_ranges() {
    let mut rng = EnvRng::new(42);
    let mut worst = 0;
    for &range in &[1e-8, 1e-3, 0.7, 4.0, 100.0, 1e4, 1e6, SIN_COS_FAST_MAX] {
        for _ in 0..200_000 {
            let x = rng.uniform(-range, range);
            let (s, c) = sin_cos_fast(x);
            worst = worst.max(ulps(s, x.sin())).max(ulps(c, x.cos()));
        }
    }
    // glibc's sin/cos are correctly rounded; so is this to within one ulp
    assert!(worst <= 1, "worst {worst} ulp");
}

#[test]
fn sin_cos_near_multiples_of_pi_over_two_and_special_values() {
    let ks = (-2000i32..2000).chain((0..2000).map(|i| 1_048_000 - 523 * i)).chain((0..2000).map(|i| -7 - 517 * i));
    for k in ks.filter(|&k| k != 0) {
        let base = f64::from(k) * std::f64::consts::FRAC_PI_2;
        for x in [base, f64::from_bits(base.to_bits() + 1), f64::from_bits(base.to_bits().wrapping_sub(1))] {
            let (s, c) = sin_cos_fast(x);
            // relative accuracy near zeros of sin/cos: compare with an absolute bound
            assert!((s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.sin().abs().max(1e-300), "sin {x:e}");
            assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON * x.cos().abs().max(1e-300), "cos {x:e}");
        }
    }
    assert_eq!(sin_cos_fast(0.0), (0.0, 1.0));
    assert!(sin_cos_fast(-0.0).0.is_sign_negative());
    let (s, c) = sin_cos(f64::NAN);
    assert!(s.is_nan() && c.is_nan());
    let (s, c) = sin_cos(f64::INFINITY);
    assert!(s.is_nan() && c.is_nan());
    for x in [2e6, -3.3e8, 1e300] {
        // beyond the fast range: libm, within 1 ulp of the platform's
        assert_eq!(sin_cos(x), libm::sincos(x));
        assert!(ulps(sin_cos(x).0, x.sin()) <= 1 && ulps(sin_cos(x).1, x.cos()) <= 1, "{x:e}");
        assert!(!sin_cos_in_range(x));
    }
}

#[test]
fn exp_within_one_ulp_of_std() {
    let mut rng = EnvRng::new(7);
    let mut worst = 0;
    for &(lo, hi) in &[(-1e-9, 1e-9), (-1.0, 1.0), (-30.0, 0.0), (EXP_FAST_MIN, EXP_FAST_MAX)] {
        for _ in 0..200_000 {
            let x = rng.uniform(lo, hi);
            worst = worst.max(ulps(exp_fast(x), x.exp()));
        }
    }
    assert!(worst <= 1, "worst {worst} ulp");
    assert_eq!(exp_fast(0.0), 1.0);
    for x in [-745.2, -720.0, -708.5, 709.5, 800.0, f64::NEG_INFINITY, f64::INFINITY] {
        assert_eq!(exp(x).to_bits(), libm::exp(x).to_bits(), "{x}");
        assert!(ulps(exp(x), x.exp()) <= 1, "{x}");
    }
    assert!(exp(f64::NAN).is_nan());
}

/// `x` with a uniformly random binary exponent in `[e_lo, e_hi]` and a uniform mantissa.
fn log_uniform(rng: &mut EnvRng, e_lo: f64, e_hi: f64) -> f64 {
    rng.uniform(e_lo, e_hi).exp2()
}

#[test]
fn ln_within_one_ulp_of_std() {
    let mut rng = EnvRng::new(11);
    let mut worst = 0;
    for _ in 0..400_000 {
        let x = log_uniform(&mut rng, -1022.0, 1023.99);
        assert!(ln_in_range(x));
        worst = worst.max(ulps(ln_fast(x), x.ln()));
    }
    for &(lo, hi) in &[(0.5, 2.0), (1.0 - 1e-6, 1.0 + 1e-6), (0.7, 0.72), (1.4, 1.42)] {
        for _ in 0..200_000 {
            let x = rng.uniform(lo, hi);
            worst = worst.max(ulps(ln_fast(x), x.ln()));
        }
    }
    assert!(worst <= 1, "worst {worst} ulp");
    assert_eq!(ln_fast(1.0).to_bits(), 0);
    assert_eq!(ln_fast(f64::MIN_POSITIVE), f64::MIN_POSITIVE.ln());
    assert_eq!(ln_fast(f64::MAX), f64::MAX.ln());
    // outside the fast range: libm (the same values as the platform's here)
    for x in [0.0, -0.0, 5e-324, 1e-310, -1.0, f64::INFINITY] {
        assert!(!ln_in_range(x));
        assert_eq!(ln(x).to_bits(), libm::log(x).to_bits(), "{x:e}");
        assert!(ln(x).is_nan() == x.ln().is_nan() && (ln(x).is_nan() || ulps(ln(x), x.ln()) <= 1), "{x:e}");
    }
    assert!(ln(f64::NAN).is_nan() && !ln_in_range(f64::NAN));
}

/// The exponents of the control law: `gamma1, gamma2`, `gamma1 - 1`, `2 - gamma2` for the
/// paper's values, and the extremes the parameter validation allows.
const EXPONENTS: [f64; 9] = [1.0 / 3.0, 2.0 / 3.0, 4.0 / 3.0, 5.0 / 3.0, 7.0 / 3.0, 1e-3, 0.999, 9.0, 10.0];

#[test]
fn pow_within_two_ulp_of_std() {
    let mut rng = EnvRng::new(5);
    let mut worst = 0;
    let random: Vec<f64> = (0..16).map(|_| rng.uniform(1e-3, 10.0)).collect();
    for a in EXPONENTS.into_iter().chain(random) {
        for &(lo, hi) in &[(-101.0, 101.99), (-1.0, 1.0), (-1e-6, 1e-6), (-60.0, -20.0)] {
            for _ in 0..40_000 {
                let x = log_uniform(&mut rng, lo, hi);
                assert!(pow_in_range(x, a), "{x:e} {a}");
                worst = worst.max(ulps(pow_fast(x, a), x.powf(a)));
            }
        }
    }
    // huge and tiny bases with small exponents stay on the fast path
    for _ in 0..100_000 {
        let x = log_uniform(&mut rng, -1022.0, 1023.99);
        let a = 1.0 / 3.0;
        assert!(pow_in_range(x, a));
        worst = worst.max(ulps(pow_fast(x, a), x.powf(a)));
    }
    assert!(worst <= 2, "worst {worst} ulp");
    for a in EXPONENTS {
        assert_eq!(pow_fast(1.0, a), 1.0);
        assert_eq!(pow_fast(0.0, a).to_bits(), 0);
        assert_eq!(pow(0.0, a).to_bits(), 0);
        assert_eq!(pow(-0.0, a).to_bits(), 0);
        assert!(pow_in_range(0.0, a));
        // subnormal, non-finite or negative bases: libm, within 1 ulp of the platform's
        for x in [5e-324, 2.2e-310, f64::INFINITY, -1.0, -1e-300] {
            assert!(!pow_in_range(x, a), "{x:e} {a}");
            assert_eq!(pow(x, a).to_bits(), libm::pow(x, a).to_bits(), "{x:e} {a}");
            let (p, q) = (pow(x, a), x.powf(a));
            assert!(p.is_nan() == q.is_nan() && (p.is_nan() || ulps(p, q) <= 1), "{x:e} {a}");
        }
        // huge or tiny normal bases: fast exactly when |a ln x| stays below 707
        for x in [1e-300, f64::MIN_POSITIVE, 1e300, f64::MAX] {
            let e = (x.log2().floor().abs() + 1.0) * a;
            assert_eq!(pow_in_range(x, a), e <= 1020.0, "{x:e} {a}");
            assert!(ulps(pow(x, a), x.powf(a)) <= 2, "{x:e} {a}");
        }
        assert!(pow(f64::NAN, a).is_nan() && !pow_in_range(f64::NAN, a));
    }
    assert!(!pow_in_range(2.0, 0.0) && !pow_in_range(2.0, -1.0) && !pow_in_range(2.0, f64::NAN));
}

#[test]
fn tanh_sech2_against_std_over_wide_ranges() {
    let mut rng = EnvRng::new(3);
    let (mut worst_t, mut worst_s) = (0, 0);
    let ranges = [1e-300, 1e-8, 1e-3, 0.3, 0.35, 1.0, 3.0, 20.0, 100.0, TANH_SECH2_ZMAX];
    for &range in &ranges {
        for _ in 0..200_000 {
            let z = rng.uniform(-range, range);
            let (t, s) = tanh_sech2(z);
            worst_t = worst_t.max(ulps(t, z.tanh()));
            let c = z.cosh();
            worst_s = worst_s.max(ulps(s, 1.0 / (c * c)));
            assert_eq!((t, s), (tanh(z), sech2(z)));
        }
    }
    // std's own errors add to ours here (its 1/cosh² rounds three times); the errors
    // against correctly rounded values are checked in `golden_values_from_mpmath`
    assert!(worst_t <= 3, "tanh worst {worst_t} ulp");
    assert!(worst_s <= 8, "sech2 worst {worst_s} ulp");
    // exact values and limits
    assert_eq!(tanh_sech2(0.0), (0.0, 1.0));
    assert!(tanh(-0.0).is_sign_negative() && tanh(-0.0) == 0.0);
    for z in [5e-324, -5e-324, 2.5e-310, 1e-200] {
        assert_eq!(tanh(z), z, "{z:e}");
        assert_eq!(sech2(z), 1.0);
    }
    for z in [19.1, 20.0, 300.0, 352.0, 353.0, 1e6, 1e300, f64::MAX, f64::INFINITY] {
        assert_eq!(tanh(z), 1.0, "{z}");
        assert_eq!(tanh(-z), -1.0, "{z}");
    }
    for z in [352.5, 400.0, 1e300, f64::INFINITY] {
        assert_eq!(sech2(z).to_bits(), 0, "{z}");
        assert_eq!(sech2(-z).to_bits(), 0, "{z}");
    }
    let s = sech2(TANH_SECH2_ZMAX);
    assert!(s > 0.0 && s < 1e-305 && s.is_normal());
    let (t, s) = tanh_sech2(f64::NAN);
    assert!(t.is_nan() && s.is_nan());
}

/// Arguments with their correctly rounded results, computed with mpmath at 250 bits: the
/// worst cases of a 318 500-point comparison with mpmath, and random others.
#[test]
fn golden_values_from_mpmath() {
    let f = f64::from_bits;
    for (z, t, s) in TANH_SECH2_GOLDEN {
        let (gt, gs) = tanh_sech2(f(z));
        // errors below 2.5 and 3.8 ulp: within 2 and 4 ulp of the rounded values
        assert!(ulps(gt, f(t)) <= 2, "tanh({:e}) = {gt:e}, want {:e}", f(z), f(t));
        assert!(ulps(gs, f(s)) <= 4, "sech2({:e}) = {gs:e}, want {:e}", f(z), f(s));
    }
    for (x, a, p) in POW_GOLDEN {
        assert!(ulps(pow_fast(f(x), f(a)), f(p)) <= 1, "{:e}^{}", f(x), f(a));
    }
    for (x, l) in LN_GOLDEN {
        assert!(ulps(ln_fast(f(x)), f(l)) <= 1, "ln {:e}", f(x));
    }
}

/// `(z, tanh z, sech² z)`: bits of `z` and of the correctly rounded values (mpmath, 250 bits).
const TANH_SECH2_GOLDEN: [(u64, u64, u64); 44] = [
    (0x3FFB6FFB225A26C8, 0x3FEDFDDBC17A1168, 0x3FBF201E84520BB6),
    (0x3FFB9B27B02B8A68, 0x3FEE0840FDB2CC88, 0x3FBE84201A6F439D),
    (0xBFFB4C66BDE41A3C, 0xBFEDF522C4067603, 0x3FBFA2D901A70F69),
    (0xC017C91122F4A7F8, 0xBFEFFFE34F8DBAE6, 0x3EFCB06568CF4791),
    (0x4000D09EDE237C62, 0x3FEF0ED49798E07B, 0x3FADB3D3ABECBD60),
    (0x4021633B5EC6E7A2, 0x3FEFFFFFE1D4EC3C, 0x3E7E2B13B595F94F),
    (0x3FFB4CD3FA43C3F0, 0x3FEDF53DC2F2AF44, 0x3FBFA144A3BE52C6),
    (0xBFEC749674DA26B8, 0xBFE6C0A0BC821CE9, 0x3FDFA536E19F3AF3),
    (0x400089DCF98C2624, 0x3FEEFDD9353ABCBE, 0x3FAFC2B03D5D30D6),
    (0xC00BD47AB5818F80, 0xBFEFF06D06E1F86C, 0x3F6F1E5DCF7A3AE7),
    (0xC02164945126569E, 0xBFEFFFFFE1FD7758, 0x3E7E02889A128F3B),
    (0x3FF5E7572B4729F0, 0x3FEC1C56F83295CE, 0x3FCD393AD2230EF3),
    (0xC00649967518CCA0, 0xBFEFC1EBE0CBBE76, 0x3F8EEBF418BC5DA9),
    (0x4000A93479B21BEC, 0x3FEF0582D7DDB392, 0x3FAED518AC7FF337),
    (0xC008F47C483C8FC0, 0xBFEFE0137B9906FF, 0x3F7FDC97DCA3B649),
    (0x4000852B034808CA, 0x3FEEFCAE4DA28F53, 0x3FAFE6DF17305EF6),
    (0x3F4149DB22B0FFB2, 0x3F4149DB07C72297, 0x3FEFFFFF6A8DCD29),
    (0xC004DDC037CCB46E, 0xBFEFA79489B0F569, 0x3F95FC53855031C0),
    (0xBFCBDB8064D02BE2, 0xBFCB6CFFBC5C31A1, 0x3FEE87E9D2BF137A),
    (0x3FE92D347636D898, 0x3FE502A82609D7B5, 0x3FE23483159AC413),
    (0xBFFA10C85E466C80, 0xBFEDA13E1633DB3E, 0x3FC2424BFA288AE1),
    (0x4049796394D52F60, 0x3FF0000000000000, 0x36DFDEBF520DBFDB),
    (0x3F9294F55F67D830, 0x3F92946FB8F18C4E, 0x3FEFFD4D94713EDE),
    (0x3F4082A2D23C745E, 0x3F4082A2BACBBC1B, 0x3FEFFFFF77B47F7D),
    (0x3FD4FFBAB65F1110, 0x3FD446C7FAE1F2AC, 0x3FECC9BA5DA68D07),
    (0xBFD71411B86B6C28, 0xBFD620A48DAD03CA, 0x3FEC2CBF1C322488),
    (0x3F4F5643FD63C7E8, 0x3F4F56435D1CFFD9, 0x3FEFFFFE14FF4F0F),
    (0xBFBA355BA5B6C398, 0xBFBA1E04002BF6D4, 0x3FEFAABC7560DEF2),
    (0xC02B19A9736BC986, 0xBFEFFFFFFFFF885B, 0x3D9DE94688EED8FC),
    (0xBF9FFAED488412F0, 0xBF9FF844265B2940, 0x3FEFF803DD7532EE),
    (0x4062F54819DB6EBC, 0x3FF0000000000000, 0x24B4ECD59600E91A),
    (0x4042ABE46FA9E3B8, 0x3FF0000000000000, 0x39530AD8DEC15B03),
    (0xBE3DF2D040341D44, 0xBE3DF2D040341D44, 0x3FF0000000000000),
    (0xC05581AF6F16528C, 0xBFF0000000000000, 0x308B7BACAFD5CF33),
    (0xBFCE8812D5E548C2, 0xBFCDF72360248FA0, 0x3FEE3F09B377A6BD),
    (0xBFCFEBAE3D198AC6, 0xBFCF46642D00BBA2, 0x3FEE16F03115017C),
    (0x40552912D55B517A, 0x3FF0000000000000, 0x30CB63493112DCCA),
    (0x40172ED9E0A0C068, 0x3FEFFFD93A2049BE, 0x3F0362E41C726205),
    (0x3F46F4F09034A71C, 0x3F46F4F051313CEA, 0x3FEFFFFEF87E2B88),
    (0xBFC9CF386266D3A3, 0xBFC9771BF2ED5FF5, 0x3FEEBBC28FC75EB7),
    (0x3FE0000000000000, 0x3FDD9353D7568AF3, 0x3FE92A946FA34394),
    (0x4033000000000000, 0x3FEFFFFFFFFFFFFF, 0x3CA2188AD6AE3303),
    (0x4072C00000000000, 0x3FF0000000000000, 0x09F4DD4D0D12C071),
    (0xC075FE6666666666, 0xBFF0000000000000, 0x0098C83BDA0334B9),
];
/// `(x, a, x^a)`: bits of the arguments and of the correctly rounded power (mpmath).
const POW_GOLDEN: [(u64, u64, u64); 40] = [
    (0x43A65199DCBADE93, 0x4024000000000000, 0x651BE4AE2BADAB0F),
    (0x3B26505C96168967, 0x4024000000000000, 0x101BD534D2B4F3C7),
    (0x3FF775EA5CB6C08D, 0x4024000000000000, 0x4046F857C662F901),
    (0x3FE5FD3651954666, 0x4024000000000000, 0x3F98096BF069F155),
    (0x42B5F467512613CD, 0x4024000000000000, 0x5BB7A9CED937E32F),
    (0x3C56792CF47C5D67, 0x4024000000000000, 0x1BFDE2F9A043F5B1),
    (0x3FF6673624DFE392, 0x4024000000000000, 0x403CF767A58CF2FD),
    (0x460665214E645163, 0x4022000000000000, 0x76C49EB20BC4318F),
    (0x40468A390E7093C9, 0x4024000000000000, 0x435EC8BA8186D6FC),
    (0x3FE699AD4E63A02F, 0x4024000000000000, 0x3F9F9E5B30BE2D10),
    (0x3F777CF6CAFA3F82, 0x4024000000000000, 0x3B473DB867A82B49),
    (0x3DA69DCFDAFDF2BA, 0x4022000000000000, 0x2B6687680412BF2F),
    (0x3FE6141A69198A99, 0x4024000000000000, 0x3F990846F5ACED97),
    (0x3FE5EBC52CF6797F, 0x4024000000000000, 0x3F974D65653B8693),
    (0x3E1770FAB76237D0, 0x4024000000000000, 0x2D86C8312DFE1625),
    (0x4206AED5F62CF60C, 0x4022000000000000, 0x52C721D5E0A2A02D),
    (0x3FFE99499DF022BF, 0x3FFAAAAAAAAAAAAB, 0x400792701A6A1309),
    (0x3FE83D8FCDF8107C, 0x4022000000000000, 0x3FB506B3BB7AA11F),
    (0x3FFE71C5C6BF663A, 0x4022000000000000, 0x40746F4DF745C20D),
    (0x3FF000001123AA94, 0x3FFAAAAAAAAAAAAB, 0x3FF000001C90C701),
    (0x4490112000303471, 0x3FFAAAAAAAAAAAAB, 0x47A44CA59F84961C),
    (0x3FEFFFFFA494B6B3, 0x3FFAAAAAAAAAAAAB, 0x3FEFFFFF67A28666),
    (0x42080F513E5F6B6D, 0x3FD5555555555555, 0x40A254A48B20A7B3),
    (0x3FE6BFC33C7CB74B, 0x4024000000000000, 0x3FA0E1A02F5F5F25),
    (0x3FEFC782ACE6F62E, 0x3FE5555555555555, 0x3FEFDA4C00B356C3),
    (0x3FEFFFFFA656C79C, 0x4024000000000000, 0x3FEFFFFC7F63F841),
    (0x3FF15F7C2A9AE5CB, 0x4024000000000000, 0x400239415D02F1E9),
    (0x3B7A1F72D0AB8DB1, 0x4022000000000000, 0x17D49BC0E4E9E039),
    (0x41B71DD00F91E9BF, 0x4002AAAAAAAAAAAB, 0x4417C8F5052A13AA),
    (0x3FF0000007234065, 0x3FF5555555555555, 0x3FF00000098455DD),
    (0x3AF16899E4FD67C4, 0x4002AAAAAAAAAAAB, 0x34488B8E78E13D06),
    (0x3D005E9339132B49, 0x3FFAAAAAAAAAAAAB, 0x3B0A622142578C92),
    (0x3FEB2BBB255F2BF1, 0x3FF5555555555555, 0x3FE9BA961E175E1B),
    (0x3EBE7AE4FA7C1D4C, 0x4002AAAAAAAAAAAB, 0x3D26AC14B0D25365),
    (0x3E929D95D6596B48, 0x3FE5555555555555, 0x3F064CBF49AD1442),
    (0x3FF611C35658F8DD, 0x4022000000000000, 0x403212B671BC439F),
    (0x3FF000001A3F1D23, 0x3FD5555555555555, 0x3FF0000008BFB45C),
    (0x44C82C0394CE289D, 0x3FD5555555555555, 0x418D24A81F34FB0E),
    (0x3FF197A1F02A6755, 0x3FE5555555555555, 0x3FF10B6FA1F72A93),
    (0x3FEFFFFEB96DEF1D, 0x4024000000000000, 0x3FEFFFF33E4DA0F8),
];
/// `(x, ln x)`: bits of the argument and of the correctly rounded logarithm (mpmath).
const LN_GOLDEN: [(u64, u64); 24] = [
    (0x3FE645C369830B83, 0xBFD73146BA35F801),
    (0x3FF66F16CB1E78E4, 0x3FD5A19172967141),
    (0x3FF65F5EB01A8CCE, 0x3FD574A9A8AAF345),
    (0x3FF662E48A3EC47F, 0x3FD57EBCBFB83503),
    (0x3FF441E695E5625F, 0x3FCE330A9158C94B),
    (0x3FF480BCBAA509D7, 0x3FCFBDB2C01BE1B3),
    (0x3FE5E23C86A5E01D, 0xBFD851CAC0E56783),
    (0x3FF66359DFD01016, 0x3FD5800C2E6DFA8D),
    (0x3FFD8B7631592030, 0x3FE3A04D440D960D),
    (0x3FF3D1D85B161C8E, 0x3FCB673CC04B7902),
    (0x3FFF4B78FE7DF52C, 0x3FE577B7298DDFCF),
    (0x3FFC0DCBE8B1EC1E, 0x3FE1F81FF4EA036E),
    (0x05A3E9B1197BB97C, 0xC08433E67CAEEED6),
    (0x1D7318BD7B379437, 0xC077E70B8CE71CD3),
    (0x3FFD2F3BA52A4671, 0x3FE33BCB70D5A068),
    (0x3FF7770852B6BFF0, 0x3FD881C2CE4B63AA),
    (0x48CE077A0A2AB9F7, 0x40589740DDFC9564),
    (0x228411451F7B6787, 0xC07463EED7A3E25B),
    (0x2D773F6FB8613FDC, 0xC0699988C14A1925),
    (0x24883D3029FD1E7D, 0xC072FE051185EF56),
    (0x714AA92177D5B6B6, 0x40811B3AD4BBE157),
    (0x3FE86F7220E11FF6, 0xBFD142DB808253BC),
    (0x54E244535180AA8B, 0x406D0AC71FFC20EA),
    (0x3FF646C8E6028775, 0x3FD52E2E93D6C99D),
];

/// The exact pair of [`box_muller32`]'s own uniforms: `u1` as the function rounds it to `f32`,
/// `θ = 2π ⌊w2 / 2^8⌋ 2^-24`, in `f64` with `std`.
fn exact_pair32(w1: u32, w2: u32) -> (f64, f64) {
    let u1 = f64::from(((!w1 >> 1) as i32 as f32 + 1.0) / 2_147_483_648.0);
    let rho = (-2.0 * u1.ln()).sqrt();
    let th = std::f64::consts::TAU * f64::from(w2 >> 8) / 16_777_216.0;
    (rho * th.cos(), rho * th.sin())
}

#[test]
fn box_muller32_tracks_the_exact_pair_of_its_uniforms() {
    // random words, and the edges: the extreme radii, the quadrant boundaries of the phase
    // (v = j 2^22 and the rounding points j 2^22 ± 2^21), each with its neighbours
    let mut rng = EnvRng::new(2024);
    let mut words: Vec<(u32, u32)> = (0..200_000).map(|_| (rng.next_u64() as u32, rng.next_u64() as u32)).collect();
    let w1_edges = [0u32, 1, 2, 3, 1 << 24, 1 << 25, u32::MAX / 2, u32::MAX - 1, u32::MAX];
    for j in 0..=4u32 {
        for off in [0i64, -(1 << 21), 1 << 21] {
            for d in -1..=1i64 {
                let v = (i64::from(j) << 22) + off + d;
                if (0..1 << 24).contains(&v) {
                    let w2 = (v as u32) << 8;
                    for w1 in w1_edges {
                        words.extend([(w1, w2), (w1, w2 | 0xFF)]);
                    }
                }
            }
        }
    }
    let mut worst: f64 = 0.0;
    for &(w1, w2) in &words {
        let (z0, z1) = box_muller32(w1, w2);
        let (e0, e1) = exact_pair32(w1, w2);
        let rho = e0.hypot(e1);
        for (z, e) in [(z0, e0), (z1, e1)] {
            assert!(z.is_finite() && z.abs() <= 6.56, "{w1:#x} {w2:#x}: {z}");
            let err = (z - e).abs() / (1.0 + rho);
            worst = worst.max(err);
            assert!(err < 2e-7, "{w1:#x} {w2:#x}: {z} against {e}");
        }
    }
    // the radius of the smallest word is exactly 0 (u1 rounds to 1), the largest the largest
    assert_eq!(box_muller32(0, 0x1234_5600), (0.0, 0.0));
    let (a, b) = box_muller32(u32::MAX, 0);
    assert!((a - (62.0 * std::f64::consts::LN_2).sqrt()).abs() < 1e-6 && b == 0.0, "{a} {b}");
    assert!(worst > 0.0, "single precision cannot be exact everywhere");
}

#[test]
fn box_muller32_block_equals_the_scalar_function_lane_by_lane() {
    let mut rng = EnvRng::new(5);
    for _ in 0..1000 {
        let w1: [u32; 8] = std::array::from_fn(|_| rng.next_u64() as u32);
        let w2: [u32; 8] = std::array::from_fn(|_| rng.next_u64() as u32);
        let (mut z0, mut z1) = ([0.0; 8], [0.0; 8]);
        box_muller32_block(&w1, &w2, &mut z0, &mut z1);
        let (mut y0, mut y1) = ([0.0; 3], [0.0; 3]);
        box_muller32_block(&[w1[5], w1[6], w1[7]], &[w2[5], w2[6], w2[7]], &mut y0, &mut y1);
        for k in 0..8 {
            let (a, b) = box_muller32(w1[k], w2[k]);
            assert_eq!((z0[k].to_bits(), z1[k].to_bits()), (a.to_bits(), b.to_bits()), "lane {k}");
        }
        for k in 0..3 {
            assert_eq!((y0[k].to_bits(), y1[k].to_bits()), (z0[k + 5].to_bits(), z1[k + 5].to_bits()));
        }
    }
}

#[test]
fn box_muller32_is_box_muller_of_the_same_words_to_single_precision() {
    // task version 5 against version 4: the same words, version 4's uniforms `1 - w1 2^-32`
    // and `w2 2^-32`. The gap is a few f32 ulps but at the smallest radii, where rounding a
    // uniform near 1 to 24 bits moves `1 - u1` (largest seen over 2e6 pairs: 7.3e-5, and 0.18 %
    // of the pairs above 1e-6)
    let mut rng = EnvRng::new(77);
    let n = 500_000;
    let mut above = 0;
    for _ in 0..n {
        let (w1, w2) = (rng.next_u64() as u32, rng.next_u64() as u32);
        let (a, b) = box_muller32(w1, w2);
        let (c, d) = box_muller(1.0 - crate::rng::unit32(w1), crate::rng::unit32(w2));
        let gap = (a - c).abs().max((b - d).abs());
        assert!(gap < 1e-4, "{w1:#x} {w2:#x}: ({a}, {b}) against ({c}, {d})");
        above += usize::from(gap > 1e-6);
    }
    assert!(above < n / 200, "{above} of {n} pairs more than 1e-6 from version 4's");
}
