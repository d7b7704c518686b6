//! Branch-free, vectorisable `sin_cos` and `exp` in double precision for the step loop.
//!
//! `libm` calls cannot be vectorised by the compiler, and the step of every env needs five
//! sine/cosine pairs and one exponential. The functions here are written from straight-line
//! IEEE operations only (no FMA, no table lookups, no branches in the `*_fast` kernels), so a
//! loop over envs vectorises, and the result of every element is the same whichever
//! instruction set (SSE2, AVX2, AVX-512) or lane the compiler uses: bit-identical rollouts do
//! not depend on the batch size, the partition across threads or the machine.
//!
//! - Range reduction for `sin_cos`: Cody-Waite with two 33-bit parts of `π/2` and a 53-bit
//!   tail (about 119 bits), carried as a double-double `y0 + y1` (fdlibm `__rem_pio2`, medium
//!   case, second round, taken unconditionally). Valid for `|x| <= 2^20 π/2`
//!   ([`SIN_COS_FAST_MAX`]).
//! - Kernels: the minimax polynomials of fdlibm/musl `__sin`/`__cos` on `[-π/4, π/4]`
//!   (< 1 ulp).
//! - `exp`: Cody-Waite `x = k ln2 + r` with a 32-bit `ln2_hi`, fdlibm's rational
//!   approximation of `exp(r)` (< 1 ulp), and the scale `2^k` built from its bits.
//!
//! Arguments outside the fast range (`|x| > SIN_COS_FAST_MAX`, `x` outside [`EXP_FAST_MIN`,
//! [`EXP_FAST_MAX`]] or non-finite) go to `std` in the checked functions [`sin_cos`] and
//! [`exp`]; batched callers run the `*_fast` kernel, record [`sin_cos_in_range`] /
//! [`exp_in_range`] and redo the rare out-of-range elements with the checked function, so
//! every element always equals the checked function.
//!
//! Constants are given by their bit patterns, as printed in fdlibm. Source: Sun Microsystems
//! fdlibm 5.3 (`e_rem_pio2.c`, `k_sin.c`, `k_cos.c`, `e_exp.c`), as
//! in musl 1.2 (`__sin.c`, `__cos.c`, `__rem_pio2.c`, `exp.c` before 1.1.20).

/// `2/π`.
const INV_PIO2: f64 = f64::from_bits(0x3FE4_5F30_6DC9_C883); // 6.366_197_723_675_813_824_33e-1
/// First 33 bits of `π/2`.
const PIO2_1: f64 = f64::from_bits(0x3FF9_21FB_5440_0000); // 1.570_796_326_734_125_614_17
/// Second 33 bits of `π/2`.
const PIO2_2: f64 = f64::from_bits(0x3DD0_B461_1A60_0000); // 6.077_100_506_303_965_976_60e-11
/// `π/2 - (PIO2_1 + PIO2_2)`.
const PIO2_2T: f64 = f64::from_bits(0x3BA3_198A_2E03_7073); // 2.022_266_248_795_950_631_54e-21
/// `1.5 * 2^52`: adding and subtracting it rounds to the nearest integer (ties to even), and
/// the low mantissa bits of the sum hold that integer in two's complement.
const TOINT: f64 = 6_755_399_441_055_744.0;

const S1: f64 = f64::from_bits(0xBFC5_5555_5555_5549); // -1.666_666_666_666_663_243_48e-1
const S2: f64 = f64::from_bits(0x3F81_1111_1110_F8A6); // 8.333_333_333_322_489_461_24e-3
const S3: f64 = f64::from_bits(0xBF2A_01A0_19C1_61D5); // -1.984_126_982_985_794_931_34e-4
const S4: f64 = f64::from_bits(0x3EC7_1DE3_57B1_FE7D); // 2.755_731_370_707_006_767_89e-6
const S5: f64 = f64::from_bits(0xBE5A_E5E6_8A2B_9CEB); // -2.505_076_025_340_686_341_95e-8
const S6: f64 = f64::from_bits(0x3DE5_D93A_5ACF_D57C); // 1.589_690_995_211_550_102_21e-10

const C1: f64 = f64::from_bits(0x3FA5_5555_5555_554C); // 4.166_666_666_666_660_190_37e-2
const C2: f64 = f64::from_bits(0xBF56_C16C_16C1_5177); // -1.388_888_888_887_410_957_49e-3
const C3: f64 = f64::from_bits(0x3EFA_01A0_19CB_1590); // 2.480_158_728_947_672_941_78e-5
const C4: f64 = f64::from_bits(0xBE92_7E4F_809C_52AD); // -2.755_731_435_139_066_330_35e-7
const C5: f64 = f64::from_bits(0x3E21_EE9E_BDB4_B1C4); // 2.087_572_321_298_174_827_90e-9
const C6: f64 = f64::from_bits(0xBDA8_FAE9_BE88_38D4); // -1.135_964_755_778_819_482_65e-11

/// Largest `|x|` for which [`sin_cos_fast`] is accurate: `2^20 π/2`, where `k PIO2_1` stops
/// being exact.
pub const SIN_COS_FAST_MAX: f64 = 1_647_099.0;

const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000); // 6.931_471_803_691_238_164_90e-1
const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76); // 1.908_214_929_270_587_700_02e-10
const INV_LN2: f64 = f64::from_bits(0x3FF7_1547_652B_82FE); // 1.442_695_040_888_963_387_00
const P1: f64 = f64::from_bits(0x3FC5_5555_5555_553E); // 1.666_666_666_666_660_190_37e-1
const P2: f64 = f64::from_bits(0xBF66_C16C_16BE_BD93); // -2.777_777_777_701_559_338_42e-3
const P3: f64 = f64::from_bits(0x3F11_566A_AF25_DE2C); // 6.613_756_321_437_934_361_17e-5
const P4: f64 = f64::from_bits(0xBEBB_BD41_C5D2_6BF1); // -1.653_390_220_546_525_153_90e-6
const P5: f64 = f64::from_bits(0x3E66_3769_72BE_A4D0); // 4.138_136_797_057_238_460_39e-8

/// Smallest argument of [`exp_fast`] (below it the result is subnormal).
pub const EXP_FAST_MIN: f64 = -708.0;
/// Largest argument of [`exp_fast`] (above it `2^k` overflows).
pub const EXP_FAST_MAX: f64 = 709.0;

/// `sin r` for the reduced argument `r = y0 + y1`, `|r| <= π/4` (musl `__sin`, `iy = 1`).
#[inline(always)]
fn k_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let v = z * x;
    x - ((z * (0.5 * y - v * r) - y) - v * S1)
}

/// `cos r` for the reduced argument `r = y0 + y1`, `|r| <= π/4` (musl `__cos`).
#[inline(always)]
fn k_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// `(sin x, cos x)` without range check: accurate (< 1 ulp against the correctly rounded
/// value in our tests) for `|x| <= SIN_COS_FAST_MAX`, finite garbage or NaN beyond.
/// Branch-free; vectorises.
///
/// `x = k π/2 + r`, `|r| <= π/4`; `(sin x, cos x)` is `(s, c)`, `(c, -s)`, `(-s, -c)` or
/// `(-c, s)` for `k mod 4 = 0, 1, 2, 3`, with `s = sin r`, `c = cos r` (fdlibm `s_sin.c`).
///
/// ```
/// use approx::assert_relative_eq;
/// let (s, c) = auv_core::fastmath::sin_cos_fast(2.5);
/// assert_relative_eq!(s, 2.5f64.sin(), epsilon = 1e-16);
/// assert_relative_eq!(c, 2.5f64.cos(), epsilon = 1e-16);
/// ```
#[inline(always)]
pub fn sin_cos_fast(x: f64) -> (f64, f64) {
    let t = x * INV_PIO2 + TOINT;
    let k = t - TOINT;
    let q = t.to_bits();
    // fdlibm's second Cody-Waite round (`__rem_pio2`, good to 118 bits): `x - k PIO2_1` is
    // exact (33-bit constant, |k| < 2^20, Sterbenz), `k PIO2_2` is exact, the subtraction's
    // rounding error is recovered, and the tail `k PIO2_2T` completes about 119 bits of π/2.
    // The result is the double-double `y0 + y1`.
    let r1 = x - k * PIO2_1;
    let w = k * PIO2_2;
    let r = r1 - w;
    let w = k * PIO2_2T - ((r1 - r) - w);
    let y0 = r - w;
    let y1 = (r - y0) - w;
    let s = k_sin(y0, y1);
    let c = k_cos(y0, y1);
    let swap = q & 1 != 0;
    let (a, b) = if swap { (c, s) } else { (s, c) };
    let neg_sin = (q & 2) << 62;
    let neg_cos = (q.wrapping_add(1) & 2) << 62;
    (f64::from_bits(a.to_bits() ^ neg_sin), f64::from_bits(b.to_bits() ^ neg_cos))
}

/// True when [`sin_cos_fast`] is accurate for `x` (false for NaN).
#[inline(always)]
pub fn sin_cos_in_range(x: f64) -> bool {
    x.abs() <= SIN_COS_FAST_MAX
}

/// `(sin x, cos x)` for every `x`: [`sin_cos_fast`] in its range, `std` beyond (and for
/// non-finite `x`, giving NaN). Accurate to < 1 ulp.
///
/// ```
/// use approx::assert_relative_eq;
/// let (s, c) = auv_core::fastmath::sin_cos(1e7);
/// assert_relative_eq!(s, 1e7f64.sin(), epsilon = 1e-15);
/// assert_relative_eq!(c, 1e7f64.cos(), epsilon = 1e-15);
/// ```
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if sin_cos_in_range(x) {
        sin_cos_fast(x)
    } else {
        x.sin_cos()
    }
}

/// `exp x` without range check: < 1 ulp for `EXP_FAST_MIN <= x <= EXP_FAST_MAX`, garbage
/// beyond. Branch-free; vectorises.
///
/// `k = round(x / ln 2)`, `r = x - k ln2` (Cody-Waite, `ln2_hi` has 32 significant bits so
/// `k ln2_hi` is exact), `exp r = 1 + r + r c(r) / (2 - c(r))` with fdlibm's `c(r) = r - r²
/// P(r²)`, times `2^k`.
///
/// ```
/// use approx::assert_relative_eq;
/// assert_relative_eq!(auv_core::fastmath::exp_fast(-1.25), (-1.25f64).exp(), epsilon = 1e-16);
/// ```
#[inline(always)]
pub fn exp_fast(x: f64) -> f64 {
    let t = x * INV_LN2 + TOINT;
    let k = t - TOINT;
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + ((r * c) / (2.0 - c) - lo + hi);
    // k from the low mantissa bits of t (two's complement), the exponent field of 2^k
    let ki = t.to_bits().wrapping_sub(TOINT.to_bits());
    let scale = f64::from_bits(ki.wrapping_add(1023) << 52);
    y * scale
}

/// True when [`exp_fast`] is accurate for `x` (false for NaN).
#[inline(always)]
pub fn exp_in_range(x: f64) -> bool {
    (EXP_FAST_MIN..=EXP_FAST_MAX).contains(&x)
}

/// `exp x` for every `x`: [`exp_fast`] in its range, `std` beyond. Accurate to < 1 ulp.
///
/// ```
/// use approx::assert_relative_eq;
/// assert_relative_eq!(auv_core::fastmath::exp(-720.0), (-720.0f64).exp(), epsilon = 1e-320);
/// ```
#[inline]
pub fn exp(x: f64) -> f64 {
    if exp_in_range(x) {
        exp_fast(x)
    } else {
        x.exp()
    }
}

#[cfg(test)]
mod tests {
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
            assert_eq!(sin_cos(x), x.sin_cos());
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
            assert_eq!(exp(x).to_bits(), x.exp().to_bits(), "{x}");
        }
        assert!(exp(f64::NAN).is_nan());
    }
}
