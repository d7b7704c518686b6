//! One step of a chunk of envs: the vectorised passes ([`step_chunk`]), the math modes
//! ([`Fast`], [`Checked`]), the chunk loads and stores, the observation transpose and the
//! randomisation pre-pass ([`DrChunk`]).

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use super::params::{FastTraj, Params};
use super::soa::Lanes;
use super::Autoreset;
use crate::dynamics::{rk4_step_with, Coeffs, Input, Medium, State};
use crate::fastmath;
use crate::simd::SimdLevel;
use crate::task::{self, TaskConfig, EXT_DIM, INT_DIM, OBS_DIM};
use crate::trajectories::RefPoint;

/// Asks the CPU to bring `x` into the cache (L2 and up) ahead of its use; no effect on the
/// program's state, a no-op on other architectures.
#[inline(always)]
pub(super) fn prefetch<T>(x: &T) {
    let p = (x as *const T).cast::<u8>();
    for k in 0..std::mem::size_of::<T>().div_ceil(64) {
        crate::simd::prefetch_line::<false>(p.wrapping_add(64 * k));
    }
}

/// `|p - p_d| = sqrt(x_e² + y_e²)` \[m\] (no `hypot`: it does not vectorise; positions are
/// bounded far below overflow).
#[inline(always)]
pub(super) fn pos_error(x_e: f64, y_e: f64) -> f64 {
    (x_e * x_e + y_e * y_e).sqrt()
}

/// `if take_old { old } else { new }`: both values are loaded from the chunk's local arrays,
/// so the compiler emits a lane-wise select.
#[inline(always)]
pub(super) fn blend(take_old: bool, old: f64, new: f64) -> f64 {
    if take_old {
        old
    } else {
        new
    }
}

/// How the vectorised passes evaluate `sin_cos` and `exp`.
pub(super) trait MathMode {
    fn sin_cos(x: f64, out_of_range: &mut bool) -> (f64, f64);
    fn exp(x: f64, out_of_range: &mut bool) -> f64;
}

/// Branch-free kernels; records arguments outside their range.
pub(super) struct Fast;
/// The checked functions (the reference the fast path must equal).
pub(super) struct Checked;

impl MathMode for Fast {
    #[inline(always)]
    fn sin_cos(x: f64, out_of_range: &mut bool) -> (f64, f64) {
        *out_of_range |= !fastmath::sin_cos_in_range(x);
        fastmath::sin_cos_fast(x)
    }
    #[inline(always)]
    fn exp(x: f64, out_of_range: &mut bool) -> f64 {
        *out_of_range |= !fastmath::exp_in_range(x);
        fastmath::exp_fast(x)
    }
}

impl MathMode for Checked {
    #[inline(always)]
    fn sin_cos(x: f64, _: &mut bool) -> (f64, f64) {
        fastmath::sin_cos(x)
    }
    #[inline(always)]
    fn exp(x: f64, _: &mut bool) -> f64 {
        fastmath::exp(x)
    }
}

/// Envs per chunk of the vectorised step: one AVX-512 register of doubles (two AVX2 ones).
/// Every intermediate value of a chunk lives in its own local array, so the compiler knows
/// that nothing aliases and vectorises each loop over the lanes without run-time checks.
pub const LANES: usize = 8;

/// `src[o..o + m]` in the first `m` lanes, zeros in the others (a full chunk is one
/// fixed-size copy, not a `memcpy` call).
#[inline(always)]
pub(super) fn load<T: Copy + Default, const W: usize>(src: &[T], o: usize, m: usize) -> [T; W] {
    let mut a = [T::default(); W];
    if m == W {
        a.copy_from_slice(&src[o..o + W]);
    } else {
        for (d, s) in a.iter_mut().zip(&src[o..o + m]) {
            *d = *s;
        }
    }
    a
}

/// The first `m` lanes of `src` into `dst[o..o + m]`.
#[inline(always)]
pub(super) fn store<T: Copy, const W: usize>(dst: &mut [T], src: &[T; W], o: usize, m: usize) {
    if m == W {
        dst[o..o + W].copy_from_slice(src);
    } else {
        for (d, s) in dst[o..o + m].iter_mut().zip(src) {
            *d = *s;
        }
    }
}

/// Transposes the observation columns of a chunk (`obs[c][k]`: component `c` of lane `k`)
/// into the first [`OBS_DIM`] values of the rows of `dst` (rows of `od` values, `m = dst.len() / od`
/// lanes), and with `ext` the [`EXT_DIM`] extended components into the values after them
/// (`od >= OBS_DIM + EXT_DIM`). Pure data movement: the values are the same whichever path
/// writes them.
#[inline(always)]
pub(super) fn write_obs_rows<const W: usize>(
    simd: SimdLevel,
    obs: &[[f32; W]; OBS_DIM],
    ext: Option<&[[f32; W]; EXT_DIM]>,
    dst: &mut [f32],
    od: usize,
) {
    #[cfg(target_arch = "x86_64")]
    if simd != SimdLevel::Portable && W.is_multiple_of(8) && dst.len() == W * od {
        match ext {
            None if od >= OBS_DIM => {
                for (g, rows) in dst.chunks_exact_mut(8 * od).enumerate() {
                    // SAFETY: `simd` is a level this CPU supports (see `run_lanes`), and both imply
                    // AVX; `g < W / 8` (`dst` holds `W` rows).
                    unsafe { obs_rows_avx::<W, OBS_DIM>(|c| &obs[c], g, rows, od) };
                }
                return;
            }
            Some(ext) if od >= OBS_DIM + EXT_DIM => {
                let col = |c: usize| if c < OBS_DIM { &obs[c] } else { &ext[c - OBS_DIM] };
                for (g, rows) in dst.chunks_exact_mut(8 * od).enumerate() {
                    // SAFETY: as above.
                    unsafe { obs_rows_avx::<W, { OBS_DIM + EXT_DIM }>(col, g, rows, od) };
                }
                return;
            }
            _ => {}
        }
    }
    let _ = simd;
    for (k, row) in dst.chunks_exact_mut(od).enumerate() {
        for (x, col) in row.iter_mut().zip(obs) {
            *x = col[k];
        }
        if let Some(ext) = ext {
            for (x, col) in row[OBS_DIM..].iter_mut().zip(ext) {
                *x = col[k];
            }
        }
    }
}

/// The 8 × 8 transpose of `r` (row `i` of the result: element `i` of every input).
///
/// # Safety
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn transpose8(r: [std::arch::x86_64::__m256; 8]) -> [std::arch::x86_64::__m256; 8] {
    use std::arch::x86_64::{_mm256_permute2f128_ps, _mm256_shuffle_ps, _mm256_unpackhi_ps, _mm256_unpacklo_ps};
    let t0 = _mm256_unpacklo_ps(r[0], r[1]);
    let t1 = _mm256_unpackhi_ps(r[0], r[1]);
    let t2 = _mm256_unpacklo_ps(r[2], r[3]);
    let t3 = _mm256_unpackhi_ps(r[2], r[3]);
    let t4 = _mm256_unpacklo_ps(r[4], r[5]);
    let t5 = _mm256_unpackhi_ps(r[4], r[5]);
    let t6 = _mm256_unpacklo_ps(r[6], r[7]);
    let t7 = _mm256_unpackhi_ps(r[6], r[7]);
    let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
    let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
    let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
    let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
    let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
    let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
    let u6 = _mm256_shuffle_ps::<0x44>(t5, t7);
    let u7 = _mm256_shuffle_ps::<0xEE>(t5, t7);
    [
        _mm256_permute2f128_ps::<0x20>(u0, u4),
        _mm256_permute2f128_ps::<0x20>(u1, u5),
        _mm256_permute2f128_ps::<0x20>(u2, u6),
        _mm256_permute2f128_ps::<0x20>(u3, u7),
        _mm256_permute2f128_ps::<0x31>(u0, u4),
        _mm256_permute2f128_ps::<0x31>(u1, u5),
        _mm256_permute2f128_ps::<0x31>(u2, u6),
        _mm256_permute2f128_ps::<0x31>(u3, u7),
    ]
}

/// [`write_obs_rows`] for lanes `8 g .. 8 g + 8` of a chunk with AVX: the first `C` values of
/// the 8 rows of `od` values of `dst` (`od >= C`) from the columns `col(0) .. col(C - 1)`, in
/// 8 × 8 transposes. A last group of three or more components is transposed too and stored
/// under a mask, one or two are stored element by element (the base observation's last one).
///
/// # Safety
/// The CPU must support AVX, and `8 g + 8 <= W`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
pub(super) unsafe fn obs_rows_avx<'a, const W: usize, const C: usize>(
    col: impl Fn(usize) -> &'a [f32; W],
    g: usize,
    dst: &mut [f32],
    od: usize,
) {
    use std::arch::x86_64::{_mm256_loadu_ps, _mm256_maskstore_ps, _mm256_setr_epi32, _mm256_storeu_ps};
    if od < C || dst.len() != 8 * od || 8 * g + 8 > W {
        return;
    }
    let (full, tail) = (C / 8, C % 8);
    let d = dst.as_mut_ptr();
    let at = |h: usize, j: usize| col((8 * h + j).min(C - 1)).as_ptr();
    // SAFETY: every load reads the 8 floats `8 g .. 8 g + 8` of one `[f32; W]` column (checked
    // above; past the last component the last column again, stored under the mask). The full
    // stores write the floats `k od + 8 h .. k od + 8 h + 8` for `k < 8`, `8 h + 8 <= C`, the
    // masked and single ones `k od + 8 h .. k od + C`: at most `7 od + C <= 8 od`, inside `dst`
    // (length `8 od`, checked).
    unsafe {
        for h in 0..full {
            let rows = transpose8(std::array::from_fn(|j| _mm256_loadu_ps(at(h, j).add(8 * g))));
            for (k, r) in rows.iter().enumerate() {
                _mm256_storeu_ps(d.add(k * od + 8 * h), *r);
            }
        }
        if tail >= 3 {
            let on = |j: usize| -i32::from(j < tail);
            let mask = _mm256_setr_epi32(on(0), on(1), on(2), on(3), on(4), on(5), on(6), on(7));
            let rows = transpose8(std::array::from_fn(|j| _mm256_loadu_ps(at(full, j).add(8 * g))));
            for (k, r) in rows.iter().enumerate() {
                _mm256_maskstore_ps(d.add(k * od + 8 * full), mask, *r);
            }
        } else {
            for k in 0..8 {
                for c in 8 * full..C {
                    *d.add(k * od + c) = *at(full, c - 8 * full).add(8 * g + k);
                }
            }
        }
    }
}

/// Stores `new` into `dst[o..o + m]` except in the lanes where `keep` is set.
#[inline(always)]
pub(super) fn commit<const W: usize>(dst: &mut [f64], new: &[f64; W], keep: &[bool; W], o: usize, m: usize) {
    let old = load::<_, W>(dst, o, m);
    let mut v = [0.0; W];
    for k in 0..W {
        v[k] = blend(keep[k], old[k], new[k]);
    }
    store(dst, &v, o, m);
}

/// One step of the chunk `[o, o + m)` (`m <= LANES`). Passes 1-2 compute, lane-wise and
/// vectorised: RK4, envelope and time, the reference, errors, reward, flags, observation.
/// With `M = Fast`, if an argument fell outside the fast range of `sin_cos` or `exp` the
/// function returns `true` before writing anything (the caller then runs it with `Checked`).
/// Pass 3 writes the outputs and the state, then serves the rare autoresets lane by lane
/// (pending resets of `NextStep` ignore the computed step).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn step_chunk<M: MathMode, const W: usize, const DR: bool>(
    p: &Params,
    cfg: &TaskConfig,
    mode: Autoreset,
    l: &mut Lanes<'_>,
    o: usize,
    m: usize,
    dr: &DrChunk<W>,
) -> bool {
    let mut bad = false;
    let (c, h, tu_max, tr_max) = (p.coeffs, p.h, p.tau_u_max, p.tau_r_max);
    let (envelope, dt, ob, weights) = (p.envelope, p.dt, p.ob, p.weights);
    let (lost_m, reward_lo, max_steps) = (p.lost_m, p.reward_lo, p.max_steps);
    // inputs
    let mut act_u = [0.0; W];
    let mut act_r = [0.0; W];
    for (k, a) in l.actions[2 * o..2 * (o + m)].chunks_exact(2).enumerate() {
        act_u[k] = a[0];
        act_r[k] = a[1];
    }
    let (x, y, psi) = (load::<_, W>(l.st.x, o, m), load::<_, W>(l.st.y, o, m), load::<_, W>(l.st.psi, o, m));
    let (u, v, rr) = (load::<_, W>(l.st.u, o, m), load::<_, W>(l.st.v, o, m), load::<_, W>(l.st.r, o, m));
    let (sn0, cs0) = (load::<_, W>(l.st.sin_psi, o, m), load::<_, W>(l.st.cos_psi, o, m));
    let (du, dv, dr_) = (load::<_, W>(l.st.d_u, o, m), load::<_, W>(l.st.d_v, o, m), load::<_, W>(l.st.d_r, o, m));
    let (vcx, vcy) = (load::<_, W>(l.st.vc_x, o, m), load::<_, W>(l.st.vc_y, o, m));
    let (pau, par) = (load::<_, W>(l.st.prev_a_u, o, m), load::<_, W>(l.st.prev_a_r, o, m));
    let steps = load::<_, W>(l.st.steps, o, m);
    // pass 1: inputs and RK4
    let mut au = [0.0; W];
    let mut ar = [0.0; W];
    let mut tu = [0.0; W];
    let mut tr = [0.0; W];
    let mut x1 = [0.0; W];
    let mut y1 = [0.0; W];
    let mut psi1 = [0.0; W];
    let mut u1 = [0.0; W];
    let mut v1 = [0.0; W];
    let mut r1 = [0.0; W];
    let mut sn1 = [0.0; W];
    let mut cs1 = [0.0; W];
    // with randomisation, the plant's coefficients, input and medium of each lane come from
    // the pre-pass (`DR` is a constant: the other path compiles as if it did not exist)
    let medium = |k: usize| {
        let w = Medium { d_u: du[k], d_v: dv[k], d_r: dr_[k], vc_x: vcx[k], vc_y: vcy[k] };
        if DR {
            let z = dr.medium[k];
            Medium {
                d_u: w.d_u + z.d_u,
                d_v: w.d_v + z.d_v,
                d_r: w.d_r + z.d_r,
                vc_x: w.vc_x + z.vc_x,
                vc_y: w.vc_y + z.vc_y,
            }
        } else {
            w
        }
    };
    let plant = |k: usize| if DR { &dr.coeffs[k] } else { &c };
    for k in 0..W {
        let a_u = act_u[k].clamp(-1.0, 1.0);
        let a_r = act_r[k].clamp(-1.0, 1.0);
        let tau = Input { tau_u: a_u * tu_max, tau_r: a_r * tr_max };
        let applied = if DR { Input { tau_u: dr.tau[k][0], tau_r: dr.tau[k][1] } } else { tau };
        let w = medium(k);
        let s0 = State { x: x[k], y: y[k], psi: psi[k], u: u[k], v: v[k], r: rr[k] };
        let (s1, s, co) = rk4_step_with(plant(k), &s0, sn0[k], cs0[k], &applied, &w, h, |a| M::sin_cos(a, &mut bad));
        au[k] = a_u;
        ar[k] = a_r;
        tu[k] = tau.tau_u;
        tr[k] = tau.tau_r;
        x1[k] = s1.x;
        y1[k] = s1.y;
        psi1[k] = s1.psi;
        u1[k] = s1.u;
        v1[k] = s1.v;
        r1[k] = s1.r;
        sn1[k] = s;
        cs1[k] = co;
    }
    for _ in 1..p.substeps {
        for k in 0..W {
            let tau = if DR {
                Input { tau_u: dr.tau[k][0], tau_r: dr.tau[k][1] }
            } else {
                Input { tau_u: tu[k], tau_r: tr[k] }
            };
            let w = medium(k);
            let s = State { x: x1[k], y: y1[k], psi: psi1[k], u: u1[k], v: v1[k], r: r1[k] };
            let (s1, sn, co) = rk4_step_with(plant(k), &s, sn1[k], cs1[k], &tau, &w, h, |a| M::sin_cos(a, &mut bad));
            x1[k] = s1.x;
            y1[k] = s1.y;
            psi1[k] = s1.psi;
            u1[k] = s1.u;
            v1[k] = s1.v;
            r1[k] = s1.r;
            sn1[k] = sn;
            cs1[k] = co;
        }
    }
    if p.v2 {
        // a vehicle coming to rest would otherwise decay into subnormal velocities (slow
        // arithmetic for as long as it stays there)
        for k in 0..W {
            u1[k] = fastmath::flush_tiny(u1[k]);
            v1[k] = fastmath::flush_tiny(v1[k]);
            r1[k] = fastmath::flush_tiny(r1[k]);
        }
    }
    // pass 2a: envelope and time
    let mut div = [false; W];
    let mut steps1 = [0u32; W];
    let mut t = [0.0; W];
    let mut tobs = [0.0; W];
    for k in 0..W {
        let s1 = State { x: x1[k], y: y1[k], psi: psi1[k], u: u1[k], v: v1[k], r: r1[k] };
        let d = !envelope.contains(&s1);
        let st1 = steps[k].saturating_add(1);
        div[k] = d;
        steps1[k] = st1;
        t[k] = f64::from(st1) * dt;
        // a diverged step is rolled back: its observation is the previous state's
        tobs[k] = f64::from(st1.wrapping_sub(u32::from(d))) * dt;
    }
    // pass 2b: the reference at the observation time
    let mut rf = [[0.0; W]; 8];
    {
        let [px, py, vx, vy, ax, ay, jx, jy] = &mut rf;
        let mut put = |k: usize, q: RefPoint| {
            px[k] = q.p[0];
            py[k] = q.p[1];
            vx[k] = q.v[0];
            vy[k] = q.v[1];
            ax[k] = q.a[0];
            ay[k] = q.a[1];
            jx[k] = q.j[0];
            jy[k] = q.j[1];
        };
        match p.fast {
            FastTraj::Circle(ci) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, ci.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::Lemniscate(le) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, le.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::Line(li) => {
                for (k, &tk) in tobs.iter().enumerate() {
                    put(k, li.eval_with(tk, |a| M::sin_cos(a, &mut bad)));
                }
            }
            FastTraj::Bank => l.st.bank.eval_chunk(o, m, &tobs, |a| M::sin_cos(a, &mut bad), &mut rf),
            // the numerics chosen once per chunk, outside the loop
            FastTraj::PerEnv if p.v2 => {
                for (k, traj) in l.st.traj[o..o + m].iter().enumerate() {
                    put(k, traj.eval_portable(tobs[k]));
                }
            }
            FastTraj::PerEnv => {
                for (k, traj) in l.st.traj[o..o + m].iter().enumerate() {
                    put(k, traj.eval(tobs[k]));
                }
            }
        }
    }
    // pass 2c: errors, reward, flags, observation
    let mut reward = [0.0; W];
    let mut rw_base = [0.0; W];
    let mut x_e = [0.0; W];
    let mut y_e = [0.0; W];
    let mut pe = [0.0; W];
    let mut term = [false; W];
    let mut trunc = [false; W];
    let mut lost = [false; W];
    let mut obs = [[0f32; W]; OBS_DIM];
    let [px, py, rvx, rvy, rax, ray, rjx, rjy] = rf;
    // task version 2 with observation noise: the observation is that of the measured state,
    // built here in the vectorised passes from the normals the pre-pass drew
    let nz = DR && p.noise && p.v2;
    let mut ms = [[0.0; W]; 7];
    if nz {
        if let Some(rz) = &p.rz {
            let ns = &rz.config().obs_noise;
            let [mx, my, mu, mv, mr, msn, mcs] = &mut ms;
            for k in 0..W {
                let pick = |old: f64, new: f64| blend(div[k], old, new);
                let s = State {
                    x: pick(x[k], x1[k]),
                    y: pick(y[k], y1[k]),
                    psi: pick(psi[k], psi1[k]),
                    u: pick(u[k], u1[k]),
                    v: pick(v[k], v1[k]),
                    r: pick(rr[k], r1[k]),
                };
                let sm = ns.measure_with(&s, &dr.noise[k]);
                let (sn, cs) = M::sin_cos(sm.psi, &mut bad);
                (mx[k], my[k], mu[k], mv[k], mr[k], msn[k], mcs[k]) = (sm.x, sm.y, sm.u, sm.v, sm.r, sn, cs);
            }
        }
    }
    for k in 0..W {
        let d = div[k];
        // a diverged step keeps the previous state
        let pick = |old: f64, new: f64| blend(d, old, new);
        let s = State {
            x: pick(x[k], x1[k]),
            y: pick(y[k], y1[k]),
            psi: 0.0,
            u: pick(u[k], u1[k]),
            v: pick(v[k], v1[k]),
            r: pick(rr[k], r1[k]),
        };
        let (sn, cs) = (pick(sn0[k], sn1[k]), pick(cs0[k], cs1[k]));
        let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
        let (xe, ye) = (s.x - q.p[0], s.y - q.p[1]);
        let e = pos_error(xe, ye);
        let lo = !d & (e > lost_m);
        let wk = medium(k);
        let w = Medium { vc_x: wk.vc_x, vc_y: wk.vc_y, ..Medium::default() };
        let gv = task::ground_velocity(&s, sn, cs, &w);
        let a = [au[k], ar[k]];
        let hv = task::heading_vector(&weights, gv, sn, cs);
        // the fine term (w_fine > 0) is added in a loop of its own below
        let rw = task::reward_base_with(&weights, e, hv, &q, a, [pau[k], par[k]], |z| M::exp(z, &mut bad));
        rw_base[k] = rw;
        reward[k] = blend(d, reward_lo, rw);
        term[k] = d | lo;
        trunc[k] = steps1[k] >= max_steps;
        lost[k] = lo;
        x_e[k] = xe;
        y_e[k] = ye;
        pe[k] = e;
        let ov = if nz {
            let [mx, my, mu, mv, mr, msn, mcs] = &ms;
            let sm = State { x: mx[k], y: my[k], psi: 0.0, u: mu[k], v: mv[k], r: mr[k] };
            task::observation(&sm, msn[k], mcs[k], &q, a, &ob)
        } else {
            task::observation(&s, sn, cs, &q, a, &ob)
        };
        for (col, val) in obs.iter_mut().zip(ov) {
            col[k] = val;
        }
    }
    if weights.w_fine > 0.0 {
        for k in 0..W {
            let rw = task::reward_add_fine(&weights, rw_base[k], pe[k], |z| M::exp(z, &mut bad));
            reward[k] = blend(div[k], reward_lo, rw);
        }
    }
    if bad {
        return true;
    }
    // the extended observation's components (lane-wise; off for the -v0 ids)
    let mut ext = [[0f32; W]; EXT_DIM];
    if p.ext {
        for k in 0..W {
            let (sn, cs) = (blend(div[k], sn0[k], sn1[k]), blend(div[k], cs0[k], cs1[k]));
            let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
            let ev = if nz {
                let [mx, my, _, _, _, msn, mcs] = &ms;
                task::observation_ext(mx[k] - q.p[0], my[k] - q.p[1], msn[k], mcs[k], &q, &p.ob_ext)
            } else {
                task::observation_ext(x_e[k], y_e[k], sn, cs, &q, &p.ob_ext)
            };
            for (col, val) in ext.iter_mut().zip(ev) {
                col[k] = val;
            }
        }
    }
    if DR && p.noise && !p.v2 {
        // the observation of the measured state (after the fast/checked decision: the noise
        // stream advances exactly once per step)
        if let Some(rz) = &p.rz {
            for k in 0..m {
                let pick = |old: f64, new: f64| blend(div[k], old, new);
                let s = State {
                    x: pick(x[k], x1[k]),
                    y: pick(y[k], y1[k]),
                    psi: pick(psi[k], psi1[k]),
                    u: pick(u[k], u1[k]),
                    v: pick(v[k], v1[k]),
                    r: pick(rr[k], r1[k]),
                };
                let sm = rz.measure(&mut l.st.rz[o + k], &s);
                let (sn, cs) = fastmath::sin_cos(sm.psi);
                let q = RefPoint { p: [px[k], py[k]], v: [rvx[k], rvy[k]], a: [rax[k], ray[k]], j: [rjx[k], rjy[k]] };
                let ov = task::observation(&sm, sn, cs, &q, [au[k], ar[k]], &ob);
                for (col, val) in obs.iter_mut().zip(ov) {
                    col[k] = val;
                }
                if p.ext {
                    let ev = task::observation_ext(sm.x - q.p[0], sm.y - q.p[1], sn, cs, &q, &p.ob_ext);
                    for (col, val) in ext.iter_mut().zip(ev) {
                        col[k] = val;
                    }
                }
            }
        }
    }
    // outputs: reward, flags and infos are columns
    store(l.reward, &reward, o, m);
    let [f_term, f_trunc, f_div, f_lost] = &mut l.flags;
    store(f_term, &term, o, m);
    store(f_trunc, &trunc, o, m);
    store(f_div, &div, o, m);
    store(f_lost, &lost, o, m);
    let [i_tu, i_tr, i_xe, i_ye, i_pe, i_t] = &mut l.info;
    store(i_tu, &tu, o, m);
    store(i_tr, &tr, o, m);
    store(i_xe, &x_e, o, m);
    store(i_ye, &y_e, o, m);
    store(i_pe, &pe, o, m);
    store(i_t, &t, o, m);
    let od = l.od;
    write_obs_rows(p.simd, &obs, p.ext.then_some(&ext), &mut l.obs[o * od..(o + m) * od], od);
    if p.int {
        integral_obs(p.dt, &obs, l, o, m);
    }
    if DR {
        for i in o..o + m {
            l.write_context(i);
        }
    }
    // state: a diverged step is rolled back; pending envs are committed too, the reset below
    // overwrites them
    let keep = &div;
    commit(l.st.x, &x1, keep, o, m);
    commit(l.st.y, &y1, keep, o, m);
    commit(l.st.psi, &psi1, keep, o, m);
    commit(l.st.u, &u1, keep, o, m);
    commit(l.st.v, &v1, keep, o, m);
    commit(l.st.r, &r1, keep, o, m);
    commit(l.st.sin_psi, &sn1, keep, o, m);
    commit(l.st.cos_psi, &cs1, keep, o, m);
    store(l.st.prev_a_u, &au, o, m);
    store(l.st.prev_a_r, &ar, o, m);
    store(l.st.steps, &steps1, o, m);
    // autoresets
    let pending = load::<_, W>(l.st.pending_reset, o, m);
    let mut any = false;
    for k in 0..W {
        any |= pending[k] | term[k] | trunc[k];
    }
    if !any {
        return false;
    }
    for k in 0..m {
        let i = o + k;
        if pending[k] {
            let r0 = l.draw_episode(p, cfg, i);
            l.write_reset(p, i, &r0);
            continue;
        }
        let (term, trunc) = (term[k], trunc[k]);
        if !(term || trunc) {
            continue;
        }
        match mode {
            Autoreset::Disabled => {}
            Autoreset::NextStep => {
                l.st.pending_reset[i] = true;
                // the reset at the next step draws from the env's stream (and, for a
                // per-episode trajectory, replaces its copy): memory no step touches, so
                // request it now rather than miss on it then
                prefetch(&l.st.rng[i]);
                if p.ref0.is_none() {
                    prefetch(&l.st.traj[i]);
                }
            }
            Autoreset::SameStep => {
                if let Some(f) = l.fin.as_mut() {
                    f.obs[i * od..(i + 1) * od].copy_from_slice(&l.obs[i * od..(i + 1) * od]);
                    for (d, s) in f.flags.iter_mut().zip(l.flags.iter()) {
                        d[i] = s[i];
                    }
                    for (d, s) in f.info.iter_mut().zip(l.info.iter()) {
                        d[i] = s[i];
                    }
                }
                let rew = l.reward[i];
                let r0 = l.draw_episode(p, cfg, i);
                l.write_reset(p, i, &r0);
                l.reward[i] = rew;
                l.flags[0][i] = term;
                l.flags[1][i] = trunc;
            }
        }
    }
    false
}

/// The integral observation of a chunk (task version 3): the error integral and the previous
/// error, from the observed body-frame error `obs` (after the noise, as the policy sees it),
/// advanced in the state and written after the extended components of each env's row. Out of
/// line and behind its switch, so that the chunks of the other versions compile as if it did
/// not exist (inlined, its stores through the lane views cost the fixed-reference step about
/// 5 instructions per env-step of reloaded slice pointers, callgrind, AVX2).
#[inline(never)]
pub(super) fn integral_obs<const W: usize>(dt: f64, obs: &[[f32; W]; OBS_DIM], l: &mut Lanes<'_>, o: usize, m: usize) {
    let [es, ew] = task::OBS_E_BODY.map(|c| obs[c]);
    let od = l.od;
    let c0 = OBS_DIM + EXT_DIM;
    for k in 0..m {
        let e = [f64::from(es[k]), f64::from(ew[k])];
        let i0 = [l.st.int_s[o + k], l.st.int_w[o + k]];
        let i1 = task::integral_step(i0, e, dt);
        let prev = [l.st.prev_e_s[o + k], l.st.prev_e_w[o + k]];
        let row = &mut l.obs[(o + k) * od + c0..(o + k) * od + c0 + INT_DIM];
        for (x, v) in row.iter_mut().zip([i1[0], i1[1], prev[0], prev[1]]) {
            *x = v as f32;
        }
        (l.st.int_s[o + k], l.st.int_w[o + k]) = (i1[0], i1[1]);
        (l.st.prev_e_s[o + k], l.st.prev_e_w[o + k]) = (e[0], e[1]);
    }
}

/// What the randomisation contributes to one step of a chunk, computed lane by lane before
/// the vectorised passes (it advances each env's processes exactly once per step): the
/// medium of the processes and current, the input the actuator applies, and the plant's
/// coefficients.
pub(super) struct DrChunk<const W: usize> {
    pub(super) medium: [Medium; W],
    pub(super) tau: [[f64; 2]; W],
    pub(super) coeffs: [Coeffs; W],
    /// Task version 2: the normals of the step's observation noise (drawn here, in blocks).
    pub(super) noise: [[f64; 6]; W],
}

impl<const W: usize> DrChunk<W> {
    pub(super) fn nominal(p: &Params) -> Self {
        DrChunk { medium: [Medium::default(); W], tau: [[0.0; 2]; W], coeffs: [p.coeffs; W], noise: [[0.0; 6]; W] }
    }

    /// Advances the processes and the actuator of envs `o..o + m` for the step that starts
    /// at their current time, with their (finite, checked) actions. Inlined into the step
    /// loop, so that it is compiled for the instruction set of `run_lanes_simd` (the block
    /// normals of task version 2 vectorise there).
    #[inline(always)]
    pub(super) fn fill(&mut self, p: &Params, l: &mut Lanes<'_>, o: usize, m: usize) {
        let Some(rz) = &p.rz else { return };
        if p.v2 {
            let mut t = [0.0; W];
            let mut cmd = [[0.0; 2]; W];
            for k in 0..m {
                let i = o + k;
                t[k] = f64::from(l.st.steps[i]) * p.dt;
                let a_u = l.actions[2 * i].clamp(-1.0, 1.0);
                let a_r = l.actions[2 * i + 1].clamp(-1.0, 1.0);
                cmd[k] = [a_u * p.tau_u_max, a_r * p.tau_r_max];
                self.coeffs[k] = l.st.coeffs[i];
            }
            rz.step_lanes(&mut l.st.rz[o..o + m], &t, &cmd, &mut self.medium, &mut self.tau, &mut self.noise);
            return;
        }
        for k in 0..m {
            let i = o + k;
            let st = &mut l.st.rz[i];
            let t = f64::from(l.st.steps[i]) * p.dt;
            self.medium[k] = rz.medium(st, t);
            let a_u = l.actions[2 * i].clamp(-1.0, 1.0);
            let a_r = l.actions[2 * i + 1].clamp(-1.0, 1.0);
            self.tau[k] = rz.actuate(st, [a_u * p.tau_u_max, a_r * p.tau_r_max]);
            self.coeffs[k] = l.st.coeffs[i];
        }
    }
}
