//! Branch-free, vectorisable `sin_cos` and `exp` in double precision for the step loop, and
//! `ln`, `pow`, `tanh` and `sech²` for the control law.
//!
//! `libm` calls cannot be vectorised by the compiler, and the step of every env needs five
//! sine/cosine pairs and one exponential (the NFTSM controller: six powers and two
//! `tanh`/`sech²` pairs). The functions here are written from straight-line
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
//! [`EXP_FAST_MAX`]] or non-finite) go to the pure-Rust `libm` crate in the checked functions
//! [`sin_cos`] and [`exp`] (not to the platform's `std`, so that no result depends on the C
//! library); batched callers run the `*_fast` kernel, record [`sin_cos_in_range`] /
//! [`exp_in_range`] and redo the rare out-of-range elements with the checked function, so
//! every element always equals the checked function.
//!
//! - `ln`: fdlibm's `e_log.c` carried in double-double ([`ln_dd_fast`]); `pow(x, a)` is
//!   `exp(a ln x)` with `a ln x` formed as a double-double and the `exp` kernel taking it
//!   (within 1.5 ulp); `tanh` and `sech²` come from one fdlibm `expm1` reduction
//!   ([`tanh_sech2`], within 2.5 and 4 ulp). `tanh_sech2` is total (selects only); `pow` and
//!   `ln` have a fast range ([`pow_in_range`], [`ln_in_range`]) with `libm` beyond, as above.
//! - Normals: [`box_muller`] in double precision on the kernels above (task versions 2 to 4),
//!   and [`box_muller32`] in single precision from two 32-bit words (task version 5: fdlibm's
//!   `logf` kernel, Cephes' `sinf`/`cosf` polynomials, the phase reduced exactly in integers).
//!
//! Constants are given by their bit patterns, as printed in fdlibm. Source: Sun Microsystems
//! fdlibm 5.3 (`e_rem_pio2.c`, `k_sin.c`, `k_cos.c`, `e_exp.c`, `e_log.c`, `s_expm1.c`), as
//! in musl 1.2 (`__sin.c`, `__cos.c`, `__rem_pio2.c`, `exp.c`, `log.c` before 1.1.20).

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

/// `(sin x, cos x)` for every `x`: [`sin_cos_fast`] in its range, `libm` beyond (and for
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
        libm::sincos(x)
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
    // the double-double kernel with a zero low part: `k ln2_lo - 0.0` is `k ln2_lo` exactly
    // (also for -0.0), so this is the same arithmetic, bit for bit
    exp_dd_fast(x, 0.0)
}

/// True when [`exp_fast`] is accurate for `x` (false for NaN).
#[inline(always)]
pub fn exp_in_range(x: f64) -> bool {
    (EXP_FAST_MIN..=EXP_FAST_MAX).contains(&x)
}

/// `exp x` for every `x`: [`exp_fast`] in its range, `libm` beyond. Accurate to < 1 ulp.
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
        libm::exp(x)
    }
}

// ---------------------------------------------------------------------------------------------
// `ln`, `pow`, `tanh`, `sech²` for the control law (NFTSM/NTSMC, `crate::control`)
// ---------------------------------------------------------------------------------------------

// fdlibm `e_log.c`: minimax polynomial of `R(s²)` in `ln(1+f) = 2s + s R`, `s = f/(2+f)`.
const LG1: f64 = f64::from_bits(0x3FE5_5555_5555_5593); // 6.666_666_666_666_735_130e-1
const LG2: f64 = f64::from_bits(0x3FD9_9999_9997_FA04); // 3.999_999_999_940_941_908e-1
const LG3: f64 = f64::from_bits(0x3FD2_4924_9422_9359); // 2.857_142_874_366_239_149e-1
const LG4: f64 = f64::from_bits(0x3FCC_71C5_1D8E_78AF); // 2.222_219_843_214_978_396e-1
const LG5: f64 = f64::from_bits(0x3FC7_4664_96CB_03DE); // 1.818_357_216_161_805_012e-1
const LG6: f64 = f64::from_bits(0x3FC3_9A09_D078_C69F); // 1.531_383_769_920_937_332e-1
const LG7: f64 = f64::from_bits(0x3FC2_F112_DF3E_5244); // 1.479_819_860_511_658_591e-1

// fdlibm `s_expm1.c`: the scaled coefficients of its rational approximation of `expm1(r)`.
const Q1: f64 = f64::from_bits(0xBFA1_1111_1111_10F4); // -3.333_333_333_333_313_164_28e-2
const Q2: f64 = f64::from_bits(0x3F5A_01A0_19FE_5585); // 1.587_301_587_254_814_601_65e-3
const Q3: f64 = f64::from_bits(0xBF14_CE19_9EAA_DBB7); // -7.936_507_578_674_879_424_73e-5
const Q4: f64 = f64::from_bits(0x3ED0_CFCA_86E6_5239); // 4.008_217_827_329_362_395_52e-6
const Q5: f64 = f64::from_bits(0xBE8A_FDB7_6E09_C32D); // -2.010_992_181_836_243_713_26e-7

/// `2^27 + 1`: Dekker's splitting constant (a double times it splits into two 26-bit halves).
const SPLIT: f64 = 134_217_729.0;
/// `2^52`: `from_bits(2^52 bits | i) - 2^52 = i` converts a small integer without `cvtqq2pd`.
const TWO52: f64 = 4_503_599_627_370_496.0;

/// Dekker's exact product without FMA: `a b = p + e` exactly (no overflow for the magnitudes
/// used here, `|a|, |b| < 2^995`).
#[inline(always)]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    let e = ((ah * bh - p) + ah * bl + al * bh) + al * bl;
    (p, e)
}

/// `a` with its mantissa cut to 26 significant bits (so `a - trunc26(a)` is exact and has at
/// most 27, and the product of two such halves is exact).
#[inline(always)]
fn trunc26(a: f64) -> f64 {
    f64::from_bits(a.to_bits() & 0xFFFF_FFFF_F800_0000)
}

/// `a = hi + lo` with 26 significant bits in each half (Veltkamp).
#[inline(always)]
fn split(a: f64) -> (f64, f64) {
    let c = SPLIT * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

/// `ln x` as a double-double `hi + lo` (`|lo| <= ulp(hi) / 2`) without range check, for
/// positive normal finite `x` ([`ln_in_range`]); finite garbage otherwise. Branch-free;
/// vectorises.
///
/// fdlibm's `e_log.c` (musl `log.c` before 1.1.20) carried in double-double:
/// `x = 2^k (1 + f)` with `1 + f` in `[√2/2, √2)` (from the bits), `s = f / (2 + f)`,
/// `ln(1 + f) = f - f²/2 + s (f²/2 + R(s²))`, and `ln x = k ln2_hi + ln(1 + f) + k ln2_lo`.
/// `k ln2_hi` (32-bit constant) and `f` are exact, `f²` is formed exactly (Dekker), the two
/// leading sums are error-free (two-sum), so only the small correction `s (f²/2 + R)` (at most
/// `0.024`) carries a rounding error (the polynomial's own error is below `2^-61`): the
/// absolute error is below `2^-56` and the relative error below `2^-55` (largest seen against
/// mpmath, 20 000 points: `2^-56.8` and `2^-55.3`, near `√2/2` and `√2`).
#[inline(always)]
pub fn ln_dd_fast(x: f64) -> (f64, f64) {
    let ix = x.to_bits();
    // musl: move the high word so that the exponent field counts from √2/2, not from 1
    let hx = (ix >> 32).wrapping_add(0x3FF0_0000 - 0x3FE6_A09E);
    let biased = (hx >> 20) & 0x7FF;
    let dk = f64::from_bits(TWO52.to_bits() | biased) - (TWO52 + 1023.0);
    let m = f64::from_bits((((hx & 0x000F_FFFF) + 0x3FE6_A09E) << 32) | (ix & 0xFFFF_FFFF));
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2 + w * (LG4 + w * LG6));
    let t2 = z * (LG1 + w * (LG3 + w * (LG5 + w * LG7)));
    let r = t2 + t1;
    // f²/2 exactly, as hfsq_hi + hfsq_lo
    let (ff, ff_err) = two_prod(f, f);
    let (hfsq_hi, hfsq_lo) = (0.5 * ff, 0.5 * ff_err);
    let corr = s * (hfsq_hi + r);
    // f - hfsq_hi (|f| > |hfsq_hi|: fast two-sum)
    let a1 = f - hfsq_hi;
    let e1 = (f - a1) - hfsq_hi;
    // k ln2_hi + a1 (either may be larger: two-sum)
    let big = dk * LN2_HI;
    let sum = big + a1;
    let bb = sum - big;
    let e2 = (big - (sum - bb)) + (a1 - bb);
    let lo = ((e2 + e1) - hfsq_lo + corr) + dk * LN2_LO;
    // renormalise (|sum| > |lo|)
    let hi = sum + lo;
    (hi, lo - (hi - sum))
}

/// True when [`ln_dd_fast`] / [`ln_fast`] are valid for `x`: positive, normal and finite
/// (false for 0, subnormals, infinities, negative numbers and NaN).
#[inline(always)]
pub fn ln_in_range(x: f64) -> bool {
    (f64::MIN_POSITIVE..=f64::MAX).contains(&x)
}

/// `ln x` without range check (the `hi` of [`ln_dd_fast`], i.e. the double-double rounded
/// once): < 0.6 ulp (0.5 ulp plus the double-double's error; 0.59 the largest seen against
/// mpmath) for [`ln_in_range`] arguments.
///
/// ```
/// use approx::assert_relative_eq;
/// assert_relative_eq!(auv_core::fastmath::ln_fast(3.7), 3.7f64.ln(), epsilon = 1e-16);
/// ```
#[inline(always)]
pub fn ln_fast(x: f64) -> f64 {
    ln_dd_fast(x).0
}

/// `ln x` for every `x`: [`ln_fast`] in its range, `libm` beyond (0 gives `-inf`, a
/// subnormal its logarithm, a negative number or NaN gives NaN).
#[inline]
pub fn ln(x: f64) -> f64 {
    if ln_in_range(x) {
        ln_fast(x)
    } else {
        libm::log(x)
    }
}

/// `exp(hi + lo)` for a double-double argument (`|lo| <= 2^-25 |hi|`), without range check: valid
/// for `EXP_FAST_MIN <= hi <= EXP_FAST_MAX`. [`exp_fast`] with the tail `lo` folded into the
/// Cody-Waite remainder: `r = (hi - k ln2_hi) - (k ln2_lo - lo)`; < 1 ulp.
#[inline(always)]
fn exp_dd_fast(xh: f64, xl: f64) -> f64 {
    let t = xh * INV_LN2 + TOINT;
    let k = t - TOINT;
    let hi = xh - k * LN2_HI;
    let lo = k * LN2_LO - xl;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 + ((r * c) / (2.0 - c) - lo + hi);
    // k from the low mantissa bits of t (two's complement), the exponent field of 2^k
    let ki = t.to_bits().wrapping_sub(TOINT.to_bits());
    let scale = f64::from_bits(ki.wrapping_add(1023) << 52);
    y * scale
}

/// `x^a` for `x >= 0`, `a > 0`, without range check: `exp(a ln x)` with `ln x` a
/// double-double ([`ln_dd_fast`]), `a ln x` formed as a double-double from 26-bit halves and
/// the exponential taking the double-double ([`exp_fast`]'s kernel). `0^a = 0`. Valid for
/// [`pow_in_range`] arguments, where it is within 1.5 ulp of `x^a` (< 1 ulp from the
/// exponential plus the logarithm's absolute error times `a`, at most `a 2^-56`; largest seen
/// against mpmath over 136 500 points with `a` up to 10: 1.25 ulp). Finite garbage or NaN
/// outside the range. Branch-free; vectorises.
///
/// ```
/// use approx::assert_relative_eq;
/// let p = auv_core::fastmath::pow_fast(0.37, 5.0 / 3.0);
/// assert_relative_eq!(p, 0.37f64.powf(5.0 / 3.0), max_relative = 3e-16);
/// assert_eq!(auv_core::fastmath::pow_fast(0.0, 1.0 / 3.0), 0.0);
/// ```
#[inline(always)]
pub fn pow_fast(x: f64, a: f64) -> f64 {
    let (lh, ll) = ln_dd_fast(x);
    // a (lh + ll) = yh + yl with 26-bit halves: a_hi lh_hi is exact (52 bits), a_hi lh_lo
    // too (26 + 27 bits), and what is rounded (a_lo lh, a ll) is below 2^-78 |y|; |yl| is at
    // most 2^-25 |yh|, which the exponential's reduction absorbs (|r| <= ln2/2 + 2e-5)
    let (ah, al) = (trunc26(a), a - trunc26(a));
    let hh = trunc26(lh);
    let yh = ah * hh;
    let yl = ah * (lh - hh) + (al * lh + a * ll);
    let v = exp_dd_fast(yh, yl);
    if x == 0.0 {
        0.0
    } else {
        v
    }
}

/// True when [`pow_fast`] is valid for `(x, a)`: `a` in `(0, 1020]` and `x = 0`, or `x`
/// positive, normal and finite with `a (|e| + 1) <= 1020`, where `e` is the binary exponent of
/// `x` (so `|a ln x| <= 707` and neither the exponential's scale nor its result leave the
/// normal range). For the control law (`a <= 10`) that is every `x` in `[2^-101, 2^102)`.
/// False for NaN.
#[inline(always)]
pub fn pow_in_range(x: f64, a: f64) -> bool {
    let biased = (x.to_bits() >> 52) as i64; // sign bit included: negative x fail below
    let e = (biased - 1023).abs() + 1;
    let exp_ok = (1..=2046).contains(&biased) && a * (e as f64) <= 1020.0;
    a > 0.0 && a <= 1020.0 && (x == 0.0 || exp_ok)
}

/// `x^a` for every `x >= 0`, `a > 0`: [`pow_fast`] in its range, `libm::pow` beyond
/// (subnormal or huge `x`, infinity, NaN). Within 1.5 ulp ([`pow_fast`]; `libm` beyond, < 1 ulp).
///
/// ```
/// use approx::assert_relative_eq;
/// assert_relative_eq!(auv_core::fastmath::pow(1e-200, 1.0 / 3.0), 1e-200f64.powf(1.0 / 3.0));
/// ```
#[inline]
pub fn pow(x: f64, a: f64) -> f64 {
    if pow_in_range(x, a) {
        pow_fast(x, a)
    } else {
        libm::pow(x, a)
    }
}

/// Largest `|z|` for which [`tanh_sech2`] evaluates `sech² z`; beyond it `sech² z` is returned
/// as 0 (its true value is below `4 e^-704 < 1e-305`) and `tanh z` as `±1`.
pub const TANH_SECH2_ZMAX: f64 = 352.0;

/// `(tanh z, sech² z)` for every `z`, branch-free (selects only); vectorises.
///
/// With `t = min(|z|, TANH_SECH2_ZMAX)`, `E = e^(-2t)` and `M = E - 1 = expm1(-2t)` from one
/// fdlibm `expm1` reduction (`s_expm1.c`: `-2t = k ln2 + r`, the rational approximation of
/// `expm1(r)` with the reduction's rounding error carried along, then
/// `M = 2^k expm1(r) + (2^k - 1)` and `E = 2^k (1 + expm1(r))`):
/// `tanh |z| = -M / (2 + M)` and `sech² z = 4E / (1 + E)²` (no cancellation: `2 + M = 1 + E`
/// is in `[1, 2]`), `tanh z` takes the sign of `z` (so `tanh(-0) = -0`).
///
/// Accuracy for `|z| <= TANH_SECH2_ZMAX`: `tanh` within 2.5 ulp, `sech²` within 4 ulp (largest
/// errors seen against mpmath over 162 000 points: 2.45 and 3.80 ulp; the tests check a
/// table of worst cases); `tanh` is exactly `±1` for `|z| >= 19.1`,
/// `sech²` is exactly 0 beyond `TANH_SECH2_ZMAX` (`std`'s `1/cosh²` reaches 0 at `|z| = 355`);
/// `tanh(0) = 0`, `sech²(0) = 1`; NaN gives NaN. Infinities give `(±1, 0)`.
///
/// ```
/// use approx::assert_relative_eq;
/// let (t, s) = auv_core::fastmath::tanh_sech2(0.8);
/// assert_relative_eq!(t, 0.8f64.tanh(), max_relative = 5e-16);
/// assert_relative_eq!(s, 1.0 / 0.8f64.cosh().powi(2), max_relative = 1e-15);
/// assert_eq!(auv_core::fastmath::tanh_sech2(-1e6), (-1.0, 0.0));
/// ```
#[inline(always)]
pub fn tanh_sech2(z: f64) -> (f64, f64) {
    let az = z.abs();
    // NaN compares false and stays NaN
    let t = if az > TANH_SECH2_ZMAX { TANH_SECH2_ZMAX } else { az };
    let x = -2.0 * t; // in [-704, 0]: k in [-1016, 0], 2^k normal
    let tt = x * INV_LN2 + TOINT;
    let k = tt - TOINT;
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let c = (hi - r) - lo;
    // fdlibm expm1 on the primary range: expm1(r + c) = r - e
    let hfx = 0.5 * r;
    let hxs = r * hfx;
    let r1 = 1.0 + hxs * (Q1 + hxs * (Q2 + hxs * (Q3 + hxs * (Q4 + hxs * Q5))));
    let t3 = 3.0 - r1 * hfx;
    let e = hxs * ((r1 - t3) / (6.0 - r * t3));
    let e = (r * (e - c) - c) - hxs;
    let d = r - e;
    let ki = tt.to_bits().wrapping_sub(TOINT.to_bits());
    let two_k = f64::from_bits(ki.wrapping_add(1023) << 52);
    let em1 = two_k * d + (two_k - 1.0);
    let ex = two_k * (1.0 + d);
    // 1 + e^(-2t) twice: from `em1` for tanh (exact at small t, where `em1 = d`), from `ex`
    // for sech² (whose error shrinks with `ex` at large t)
    // 1 + e^(-2t) twice: from `em1` for tanh (exact at small t, where `em1 = d`), from `ex`
    // for sech² (whose error shrinks with `ex` at large t)
    let den = 2.0 + em1;
    let th = -em1 / den;
    let den_s = 1.0 + ex;
    let s2 = 4.0 * ex / (den_s * den_s);
    (th.copysign(z), if az > TANH_SECH2_ZMAX { 0.0 } else { s2 })
}

/// `tanh z` ([`tanh_sech2`]; within 2.5 ulp, exactly `±1` for large `|z|`). Branch-free.
#[inline(always)]
pub fn tanh(z: f64) -> f64 {
    tanh_sech2(z).0
}

/// `sech² z = 1 / cosh² z` ([`tanh_sech2`]; within 4 ulp, 0 for `|z| > TANH_SECH2_ZMAX`,
/// never NaN for non-NaN `z`). Branch-free.
#[inline(always)]
pub fn sech2(z: f64) -> f64 {
    tanh_sech2(z).1
}

// ---------------------------------------------------------------------------------------------
// Normals in blocks (the randomisation processes of task version 2, `crate::disturbances`)
// ---------------------------------------------------------------------------------------------

/// One Box-Muller pair from two uniforms: `(ρ cos θ, ρ sin θ)` with `ρ = sqrt(-2 ln u1)`,
/// `θ = 2π u2` (Box & Muller, Ann. Math. Stat. 29, 1958), on [`ln_fast`] and
/// [`sin_cos_fast`]. Branch-free; vectorises; IEEE operations only, so every lane of every
/// instruction set gives the same bits.
///
/// Total for the uniforms of [`crate::rng::EnvRng::unit_pair`] (`u1 = 1 - k 2^-53` in
/// `[2^-53, 1]`, `u2 = j 2^-53` in `[0, 1)`): `u1` is positive and normal, so [`ln_in_range`]
/// holds, and `|θ| < 2π <= SIN_COS_FAST_MAX`, so [`sin_cos_in_range`] holds. No fallback is
/// needed on those inputs (the function is the checked one there); `|z| <= sqrt(2 · 53 ln 2)
/// ≈ 8.57`. Other inputs must satisfy both range checks.
///
/// ```
/// use approx::assert_relative_eq;
/// let (z0, z1) = auv_core::fastmath::box_muller(0.3, 0.8);
/// let rho = (-2.0 * 0.3f64.ln()).sqrt();
/// let th = std::f64::consts::TAU * 0.8;
/// assert_relative_eq!(z0, rho * th.cos(), max_relative = 1e-15);
/// assert_relative_eq!(z1, rho * th.sin(), max_relative = 1e-15);
/// ```
#[inline(always)]
pub fn box_muller(u1: f64, u2: f64) -> (f64, f64) {
    let rho = (-2.0 * ln_fast(u1)).sqrt();
    let (s, c) = sin_cos_fast(std::f64::consts::TAU * u2);
    (rho * c, rho * s)
}

/// [`box_muller`] over `W` lanes: `z0[k], z1[k]` from `u1[k], u2[k]`. The loop has no
/// branches and no lane depends on another, so it vectorises at any `W` and each lane equals
/// the scalar [`box_muller`] bit for bit (the block changes the speed, never the values).
#[inline(always)]
pub fn box_muller_block<const W: usize>(u1: &[f64; W], u2: &[f64; W], z0: &mut [f64; W], z1: &mut [f64; W]) {
    for (((a, b), x), y) in z0.iter_mut().zip(z1.iter_mut()).zip(u1).zip(u2) {
        (*a, *b) = box_muller(*x, *y);
    }
}

// Single-precision normals (task version 5, `normals = "single"`)

/// `ln 2` in two parts for single precision (fdlibm `e_logf.c`): `LN2_HI_F` has 16
/// significant bits, so `k LN2_HI_F` is exact for `|k| < 2^8`.
const LN2_HI_F: f32 = f32::from_bits(0x3F31_7180); // 6.931_381_225_6e-1
const LN2_LO_F: f32 = f32::from_bits(0x3717_F7D1); // 9.058_000_614_5e-6
/// fdlibm `e_logf.c`: `|(ln(1+s) - ln(1-s))/s - Lg(s)| < 2^-34.24`.
const LG1_F: f32 = f32::from_bits(0x3F2A_AAAA); // 0.666_666_626_93
const LG2_F: f32 = f32::from_bits(0x3ECC_CE13); // 0.400_009_721_52
const LG3_F: f32 = f32::from_bits(0x3E91_E9EE); // 0.284_987_866_88
const LG4_F: f32 = f32::from_bits(0x3E78_9E26); // 0.242_790_788_41
/// Cephes `sinf.c`/`cosf.c`: minimax polynomials of `sin` and `cos` on `[-π/4, π/4]` in
/// single precision (peak relative error about `3e-8`).
const SF1: f32 = f32::from_bits(0xBE2A_AAA3); // -1.666_665_461_1e-1
const SF2: f32 = f32::from_bits(0x3C08_839E); // 8.332_160_873_6e-3
const SF3: f32 = f32::from_bits(0xB94C_A1F9); // -1.951_529_589_1e-4
const CF1: f32 = f32::from_bits(0x3D2A_AAA5); // 4.166_664_568_298_827e-2
const CF2: f32 = f32::from_bits(0xBAB6_061A); // -1.388_731_625_493_765e-3
const CF3: f32 = f32::from_bits(0x37CC_F5CE); // 2.443_315_711_809_948e-5
/// `2^-31`.
const TWO_M31_F: f32 = 1.0 / 2_147_483_648.0;
/// `π 2^-23`: the angle of one step of the 24-bit phase of [`box_muller32`].
const PI_2M23_F: f32 = std::f32::consts::PI / 8_388_608.0;

/// `ln x` in single precision for positive normal `x` (fdlibm `e_logf.c`'s kernel, without
/// its branches for zero, negative, subnormal and non-finite `x`, which [`box_muller32`]
/// never passes): within 1 ulp of `ln x` in `f32`.
#[inline(always)]
fn ln_f32_kernel(x: f32) -> f32 {
    // x = 2^k m with m in [sqrt(2)/2, sqrt(2))
    let ix = x.to_bits().wrapping_add(0x3F80_0000 - 0x3F35_04F3);
    let k = (ix >> 23) as i32 - 0x7F;
    let m = f32::from_bits((ix & 0x007F_FFFF) + 0x3F35_04F3);
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * (LG2_F + w * LG4_F);
    let t2 = z * (LG1_F + w * LG3_F);
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    let dk = k as f32;
    s * (hfsq + r) + dk * LN2_LO_F - hfsq + f + dk * LN2_HI_F
}

/// One Box-Muller pair in single precision from two 32-bit words (task version 5, the
/// counter-based blocks' words, [`crate::rng::chacha8_block`]): `(ρ cos θ, ρ sin θ)` with
///
/// - `u1 = (⌊(2^32 - 1 - w1) / 2⌋ + 1) 2^-31` rounded to `f32`, in `[2^-31, 1]` (the
///   uniform `1 - w1 2^-32` of [`box_muller`]'s callers to 31 bits), and `ρ = sqrt(-2 ln u1)`
///   in `f32` (fdlibm's `logf` kernel), so `|z| <= sqrt(62 ln 2) ≈ 6.56`;
/// - `θ = 2π ⌊w2 / 2^8⌋ 2^-24` (their `2π w2 2^-32` to 24 bits), reduced exactly in integers
///   to the nearest quadrant `q` and a remainder `|θ - q π/2| <= π/4` before one `f32`
///   product, then Cephes' single-precision `sin`/`cos` polynomials;
///
/// widened to `f64`. Branch-free on IEEE `f32` operations only (no FMA), so it vectorises
/// (eight lanes to an AVX2 register) and every lane of every instruction set gives the same
/// bits. Each output is within `2e-7 (1 + ρ)` of the exact pair of the same `u1` and `θ`
/// (largest seen `1.3e-7 (1 + ρ)` over 200,000 random pairs and the edge words: a few `f32`
/// ulps), far below anything the randomisation's processes resolve, at a fraction of the
/// cost of [`box_muller`].
///
/// ```
/// use approx::assert_relative_eq;
/// let (w1, w2) = (0xC000_0000u32, 0x2000_0000u32);
/// let (z0, z1) = auv_core::fastmath::box_muller32(w1, w2);
/// let u1 = 1.0 - f64::from(w1) / 2f64.powi(32);
/// let th = std::f64::consts::TAU * f64::from(w2 >> 8) / 2f64.powi(24);
/// let rho = (-2.0 * u1.ln()).sqrt();
/// assert_relative_eq!(z0, rho * th.cos(), max_relative = 1e-6);
/// assert_relative_eq!(z1, rho * th.sin(), max_relative = 1e-6);
/// ```
#[inline(always)]
pub fn box_muller32(w1: u32, w2: u32) -> (f64, f64) {
    let (z0, z1) = box_muller32_f32(w1, w2);
    (f64::from(z0), f64::from(z1))
}

/// [`box_muller32`] before the widening to `f64`.
#[inline(always)]
fn box_muller32_f32(w1: u32, w2: u32) -> (f32, f32) {
    // (2^32 - 1 - w1) / 2 + 1 <= 2^31 converts to f32 rounded to nearest (exactly below 2^24)
    let u1 = ((!w1 >> 1) as i32 as f32 + 1.0) * TWO_M31_F;
    let rho = (-2.0 * ln_f32_kernel(u1)).sqrt();
    // the 24-bit phase v: quadrant q = round(v / 2^22) (mod 4), remainder v - q 2^22 exact
    let v = w2 >> 8;
    let qr = v.wrapping_add(1 << 21) >> 22;
    let rem = v as i32 - (qr << 22) as i32;
    let t = rem as f32 * PI_2M23_F;
    let z = t * t;
    let s = t + t * z * (SF1 + z * (SF2 + z * SF3));
    let c = 1.0 - 0.5 * z + z * z * (CF1 + z * (CF2 + z * CF3));
    let q = qr & 3;
    let (a, b) = if q & 1 != 0 { (c, s) } else { (s, c) };
    let neg_sin = (q & 2) << 30;
    let neg_cos = (q.wrapping_add(1) & 2) << 30;
    let (sin, cos) = (f32::from_bits(a.to_bits() ^ neg_sin), f32::from_bits(b.to_bits() ^ neg_cos));
    (rho * cos, rho * sin)
}

/// [`box_muller32`] over `W` lanes: `z0[k], z1[k]` from `w1[k], w2[k]`, each lane equal to the
/// scalar function bit for bit.
#[inline(always)]
pub fn box_muller32_block<const W: usize>(w1: &[u32; W], w2: &[u32; W], z0: &mut [f64; W], z1: &mut [f64; W]) {
    // in `f32` first, then widened: one loop that also widened ran the `f32` arithmetic at
    // the `f64` outputs' width (four lanes to an AVX2 register instead of eight)
    let (mut s0, mut s1) = ([0.0f32; W], [0.0f32; W]);
    for (((a, b), x), y) in s0.iter_mut().zip(s1.iter_mut()).zip(w1).zip(w2) {
        (*a, *b) = box_muller32_f32(*x, *y);
    }
    for (((a, b), x), y) in z0.iter_mut().zip(z1.iter_mut()).zip(s0).zip(s1) {
        (*a, *b) = (f64::from(x), f64::from(y));
    }
}

/// Magnitude below which [`flush_tiny`] returns 0: `2^-450 ≈ 3.5e-136`. Chosen so that the
/// product of two values at or above it, times factors (model coefficients, step sizes) down
/// to `2^-120`, is still a normal number (`2^-1020 > f64::MIN_POSITIVE = 2^-1022`): a state
/// whose components are all 0 or `>= FLUSH_TINY` in magnitude produces no subnormal in the
/// quadratic model of `crate::dynamics`. Physically nothing: `3.5e-136` m/s, rad/s or N.
pub const FLUSH_TINY: f64 = f64::from_bits((1023 - 450) << 52);

/// `x` with magnitudes below [`FLUSH_TINY`] replaced by `+0` (NaN and everything else
/// unchanged). A select, branch-free; vectorises.
///
/// ```
/// use auv_core::fastmath::{flush_tiny, FLUSH_TINY};
/// assert_eq!(flush_tiny(1e-300), 0.0);
/// assert_eq!(flush_tiny(-FLUSH_TINY), -FLUSH_TINY);
/// assert_eq!(flush_tiny(0.25), 0.25);
/// assert!(flush_tiny(f64::NAN).is_nan());
/// ```
#[inline(always)]
pub fn flush_tiny(x: f64) -> f64 {
    if x.abs() < FLUSH_TINY {
        0.0
    } else {
        x
    }
}

#[cfg(test)]
mod tests;
