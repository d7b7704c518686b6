//! The randomisation pre-pass of task version 2 over lanes: one control step of `W` envs at a
//! time ([`Randomizer::step_lanes`]), with the normals drawn in blocks.
//!
//! Each env keeps its own streams and draws from them exactly the words, in exactly the order,
//! of the scalar path (see [`Randomizer::medium`], [`Randomizer::measure`]): per step, from the
//! process stream, the acceleration's words (4 for `gauss_markov`: two Box-Muller pairs, the
//! last sine unused; 4 uniforms for `piecewise_constant`), then the current's pair (2 words,
//! time-varying current only); from the noise stream, three pairs (12 words, noise on only).
//! Only the arithmetic is laid out across lanes: the words of the `W` envs are gathered into
//! arrays, turned into normals by [`fastmath::box_muller_block`], and the Gauss-Markov,
//! sinusoid and current updates run lane-wise on those arrays. Every function used is
//! `fastmath`'s, IEEE operations only, so a lane's values do not depend on `W`, on its
//! position in the block, on the instruction set or on the thread: the results depend on each
//! env's own stream and nothing else, and [`Randomizer::medium`] (`W = 1`) gives the same bits
//! as any block.
//!
//! Task version 4 ([`Randomizer::with_counter_streams`]) keeps the arithmetic and replaces the
//! words: each env's variates of a step are the slots of one ChaCha8 block of its episode key
//! at its step counter ([`crate::rng`]), and the blocks of the `W` envs are computed together
//! on `u32` lanes ([`crate::rng::chacha8_lanes`]) for the processes and the noise at once
//! ([`Randomizer::step_lanes`]); no env reads a stream buffer.
//!
//! Task version 5 ([`Randomizer::with_single_normals`]) keeps version 4's words and slots and
//! replaces the normals' arithmetic: each pair is [`fastmath::box_muller32`] of its two words,
//! taken from the blocks' slot arrays as they are (no uniforms are formed), eight lanes to an
//! AVX2 register.
//!
//! The argument ranges: Box-Muller's inputs are always in range ([`fastmath::box_muller`]);
//! the sinusoid phases `ω t + φ` and the current directions `β̄ + δβ` are checked with
//! [`fastmath::sin_cos_in_range`], and a block with one out of range is recomputed lane by
//! lane with the checked [`fastmath::sin_cos`] (which equals the fast kernel in range).

// Lane indices are below `W` (fixed-size arrays) and env indices below `st.len().min(W)`; the
// channel loops index three arrays at once.
#![allow(clippy::indexing_slicing, clippy::needless_range_loop)]

use super::current::CURRENT_SPEED_MAX_M_S;
use super::randomization::{RandomizationState, Randomizer};
use super::DisturbanceSpec;
use crate::dynamics::Medium;
use crate::fastmath;
use crate::rng::{chacha8_lanes, unit32, BlockUnits, BLOCK_NOISE, BLOCK_PROC, BLOCK_WORDS};

/// The counter-based blocks of one step of `W` lanes (task version 4), lane-major:
/// `b[w][k]` word `w` of lane `k`'s block.
type Blocks<const W: usize> = [[u32; W]; BLOCK_WORDS];

/// The six normals of the observation noise of the first `m` lanes from their three
/// Box-Muller pairs `(u1[j][k], u2[j][k])`, in the order of [`super::NoiseSpec::measure_with`]
/// (pair `j` gives normals `2j` and `2j + 1`), whichever stream the uniforms came from.
#[inline(always)]
fn noise_of_pairs<const W: usize>(u1: &[[f64; W]; 3], u2: &[[f64; W]; 3], m: usize, out: &mut [[f64; 6]; W]) {
    for j in 0..3 {
        let (mut z0, mut z1) = ([0.0; W], [0.0; W]);
        fastmath::box_muller_block(&u1[j], &u2[j], &mut z0, &mut z1);
        for k in 0..m.min(W) {
            out[k][2 * j] = z0[k];
            out[k][2 * j + 1] = z1[k];
        }
    }
}

/// `(sin x, cos x)` of every lane: the fast kernel, and the checked function for all lanes
/// when some lane is out of its range (the same values in range).
#[inline(always)]
fn sin_cos_lanes<const W: usize>(x: &[f64; W], s: &mut [f64; W], c: &mut [f64; W]) {
    let mut ok = true;
    for k in 0..W {
        let (a, b) = fastmath::sin_cos_fast(x[k]);
        s[k] = a;
        c[k] = b;
        ok &= fastmath::sin_cos_in_range(x[k]);
    }
    if !ok {
        for k in 0..W {
            let (a, b) = fastmath::sin_cos(x[k]);
            s[k] = a;
            c[k] = b;
        }
    }
}

impl Randomizer {
    /// The media of one control step of the envs `st` (`st.len() <= W`; lane `k` is env
    /// `st[k]` at the step that starts at `t_s[k]` \[s\]), then the advance of their
    /// processes: [`Randomizer::medium`] for each env, with the normals drawn in blocks (see
    /// the [module docs](self)). Lanes beyond `st.len()` get unspecified finite values.
    #[inline(always)]
    pub fn medium_lanes<const W: usize>(&self, st: &mut [RandomizationState], t_s: &[f64; W], out: &mut [Medium; W]) {
        if self.counter {
            let mut b = [[0u32; W]; BLOCK_WORDS];
            self.advance_blocks(st, self.uses_proc_rng(), &mut b);
            self.medium_from(st, t_s, Some(&b), out);
        } else {
            self.medium_from(st, t_s, None, out);
        }
    }

    /// Task version 4: advances the counters of the envs `st` (`st.len() <= W`) by one step
    /// and, when `compute`, writes their blocks at the new counters to `b` (lane `k` env
    /// `st[k]`; lanes beyond `st.len()` get the block of key 0 at counter 0).
    #[inline(always)]
    fn advance_blocks<const W: usize>(&self, st: &mut [RandomizationState], compute: bool, b: &mut Blocks<W>) {
        if !compute {
            for z in st.iter_mut().take(W) {
                z.ctr = z.ctr.wrapping_add(1);
            }
            return;
        }
        let mut key = [[0u32; W]; 8];
        let mut ctr = [0u64; W];
        for (k, z) in st.iter_mut().take(W).enumerate() {
            z.ctr = z.ctr.wrapping_add(1);
            ctr[k] = z.ctr;
            for w in 0..8 {
                key[w][k] = z.key[w];
            }
        }
        chacha8_lanes(&key, &ctr, b);
    }

    /// [`Randomizer::medium_lanes`] with the variates of the buffered streams (`blocks` none)
    /// or of the counter-based blocks `blocks`.
    #[inline(always)]
    fn medium_from<const W: usize>(
        &self,
        st: &mut [RandomizationState],
        t_s: &[f64; W],
        blocks: Option<&Blocks<W>>,
        out: &mut [Medium; W],
    ) {
        let m = st.len().min(W);
        let st = &mut st[..m];
        let cur = self.current.time_varying;
        // the words, per env in the order of the scalar path: acceleration, then current
        let mut g1 = [[1.0; W]; 2];
        let mut g2 = [[0.0; W]; 2];
        let mut c1 = [1.0; W];
        let mut c2 = [0.0; W];
        let mut d = [[0.0; W]; 3];
        let p0 = BLOCK_PROC.start;
        // task version 5: the normals come from the blocks' words, not from these uniforms
        let single = blocks.filter(|_| self.single);
        for (k, z) in st.iter_mut().enumerate() {
            match self.accel.spec {
                DisturbanceSpec::GaussMarkov { .. } if single.is_some() => {}
                DisturbanceSpec::GaussMarkov { .. } => {
                    for j in 0..2 {
                        (g1[j][k], g2[j][k]) = match blocks {
                            Some(b) => (1.0 - unit32(b[p0 + 2 * j][k]), unit32(b[p0 + 2 * j + 1][k])),
                            None => z.proc_rng.unit_pair(),
                        };
                    }
                }
                DisturbanceSpec::PiecewiseConstant { .. } => {
                    // uniforms and a comparison only: the scalar step, in stream order
                    let v = match blocks {
                        Some(b) => {
                            let mut u = BlockUnits::new([0, 1, 2, 3].map(|j| b[p0 + j][k]));
                            self.accel.step(&mut z.accel, t_s[k], &mut u)
                        }
                        None => self.accel.step(&mut z.accel, t_s[k], &mut z.proc_rng),
                    };
                    for c in 0..3 {
                        d[c][k] = v[c];
                    }
                }
                DisturbanceSpec::Sinusoidal { .. } => {}
                DisturbanceSpec::None | DisturbanceSpec::Constant { .. } | DisturbanceSpec::UniformConstant { .. } => {
                    for c in 0..3 {
                        d[c][k] = z.accel.value[c];
                    }
                }
            }
            if cur && single.is_none() {
                (c1[k], c2[k]) = match blocks {
                    Some(b) => (1.0 - unit32(b[p0 + 4][k]), unit32(b[p0 + 5][k])),
                    None => z.proc_rng.unit_pair(),
                };
            }
        }
        match self.accel.spec {
            DisturbanceSpec::GaussMarkov { .. } => {
                let mut n = [[0.0; W]; 3];
                let mut unused = [0.0; W];
                {
                    let [n0, n1, n2] = &mut n;
                    match single {
                        // task version 5: the pairs of the words themselves
                        Some(b) => {
                            fastmath::box_muller32_block(&b[p0], &b[p0 + 1], n0, n1);
                            fastmath::box_muller32_block(&b[p0 + 2], &b[p0 + 3], n2, &mut unused);
                        }
                        None => {
                            fastmath::box_muller_block(&g1[0], &g2[0], n0, n1);
                            fastmath::box_muller_block(&g1[1], &g2[1], n2, &mut unused);
                        }
                    }
                }
                let gm = self.accel.gm;
                for (k, z) in st.iter_mut().enumerate() {
                    let a = &mut z.accel;
                    for c in 0..3 {
                        d[c][k] = a.value[c];
                        a.value[c] = gm.step(a.value[c], a.mean[c], a.amp[c], n[c][k]);
                    }
                }
            }
            DisturbanceSpec::Sinusoidal { .. } => {
                let half = 0.5 * self.accel.dt_s;
                for c in 0..3 {
                    let mut arg = [0.0; W];
                    for (k, z) in st.iter().enumerate() {
                        arg[k] = z.accel.omega[c] * (t_s[k] + half) + z.accel.phase[c];
                    }
                    let (mut s, mut co) = ([0.0; W], [0.0; W]);
                    sin_cos_lanes(&arg, &mut s, &mut co);
                    for (k, z) in st.iter().enumerate() {
                        let a = &z.accel;
                        d[c][k] = a.mean[c] + a.amp[c] * a.gain[c] * s[k];
                    }
                }
            }
            _ => {}
        }
        let (mut vx, mut vy) = ([0.0; W], [0.0; W]);
        if cur {
            let cp = &self.current;
            let (mut speed, mut dir) = ([0.0; W], [0.0; W]);
            for (k, z) in st.iter().enumerate() {
                let q = &z.current;
                speed[k] = (q.mean_speed + q.d_speed).clamp(0.0, CURRENT_SPEED_MAX_M_S);
                dir[k] = q.mean_dir + q.d_dir;
            }
            let (mut s, mut co) = ([0.0; W], [0.0; W]);
            sin_cos_lanes(&dir, &mut s, &mut co);
            let (mut n_v, mut n_b) = ([0.0; W], [0.0; W]);
            match single {
                Some(b) => fastmath::box_muller32_block(&b[p0 + 4], &b[p0 + 5], &mut n_v, &mut n_b),
                None => fastmath::box_muller_block(&c1, &c2, &mut n_v, &mut n_b),
            }
            for (k, z) in st.iter_mut().enumerate() {
                let q = &mut z.current;
                q.d_speed = cp.gm_speed.step(q.d_speed, 0.0, cp.sigma_speed, n_v[k]);
                q.d_dir = cp.gm_dir.step(q.d_dir, 0.0, cp.sigma_dir, n_b[k]);
                vx[k] = speed[k] * co[k];
                vy[k] = speed[k] * s[k];
            }
        } else {
            for (k, z) in st.iter().enumerate() {
                [vx[k], vy[k]] = z.current.vc_mean;
            }
        }
        for k in 0..m {
            out[k] = Medium { d_u: d[0][k], d_v: d[1][k], d_r: d[2][k], vc_x: vx[k], vc_y: vy[k] };
        }
    }

    /// The standard normals of the next observation of each env of `st` (`st.len() <= W`),
    /// in the order `x, y, ψ, u, v, r` of [`super::NoiseSpec::measure_with`]: the six normals
    /// [`Randomizer::measure`] would draw, in blocks. Draws nothing and writes nothing when the
    /// observation noise is off.
    #[inline(always)]
    pub fn noise_lanes<const W: usize>(&self, st: &mut [RandomizationState], out: &mut [[f64; 6]; W]) {
        if !self.uses_noise_rng() {
            return;
        }
        if self.counter {
            // task version 4: the noise slots of each env's block at its counter
            for (k, z) in st.iter().take(W).enumerate() {
                out[k] = super::randomization::noise_normals(&crate::rng::chacha8_block(&z.key, z.ctr), self.single);
            }
            return;
        }
        let m = st.len().min(W);
        let mut u1 = [[1.0; W]; 3];
        let mut u2 = [[0.0; W]; 3];
        for (k, z) in st[..m].iter_mut().enumerate() {
            for j in 0..3 {
                (u1[j][k], u2[j][k]) = z.noise_rng.unit_pair();
            }
        }
        noise_of_pairs(&u1, &u2, m, out);
    }

    /// One control step of the randomisation of the envs `st` (`st.len() <= W`) in blocks:
    /// the media ([`Randomizer::medium_lanes`]), the inputs applied for the (saturated)
    /// commands `tau_cmd` ([`Randomizer::actuate`], lane by lane: no arithmetic worth a
    /// vector), and the normals of the observation that ends the step
    /// ([`Randomizer::noise_lanes`]; `noise` untouched when the noise is off). For an env,
    /// equal to `medium`, `actuate` and the draws of `measure` in that order, bit for bit,
    /// for a randomiser of task version 2 or 4 (version 4: one block per env for the media
    /// and the noise); for one of versions 0 and 1 the media and noise are still
    /// `fastmath`'s (use the scalar methods there).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn step_lanes<const W: usize>(
        &self,
        st: &mut [RandomizationState],
        t_s: &[f64; W],
        tau_cmd: &[[f64; 2]; W],
        medium: &mut [Medium; W],
        tau: &mut [[f64; 2]; W],
        noise: &mut [[f64; 6]; W],
    ) {
        if !self.counter {
            self.medium_lanes(st, t_s, medium);
            for (k, z) in st.iter_mut().enumerate().take(W) {
                tau[k] = self.actuate(z, tau_cmd[k]);
            }
            self.noise_lanes(st, noise);
            return;
        }
        // task version 4: one block per env for the processes and the noise
        let mut b = [[0u32; W]; BLOCK_WORDS];
        self.advance_blocks(st, self.uses_proc_rng() || self.uses_noise_rng(), &mut b);
        self.medium_from(st, t_s, Some(&b), medium);
        for (k, z) in st.iter_mut().enumerate().take(W) {
            tau[k] = self.actuate(z, tau_cmd[k]);
        }
        if self.uses_noise_rng() && self.single {
            // task version 5: the pairs of the noise slots' words
            let n0 = BLOCK_NOISE.start;
            let m = st.len().min(W);
            for j in 0..3 {
                let (mut z0, mut z1) = ([0.0; W], [0.0; W]);
                fastmath::box_muller32_block(&b[n0 + 2 * j], &b[n0 + 2 * j + 1], &mut z0, &mut z1);
                for k in 0..m {
                    noise[k][2 * j] = z0[k];
                    noise[k][2 * j + 1] = z1[k];
                }
            }
        } else if self.uses_noise_rng() {
            let n0 = BLOCK_NOISE.start;
            let mut u1 = [[1.0; W]; 3];
            let mut u2 = [[0.0; W]; 3];
            for j in 0..3 {
                for k in 0..W {
                    u1[j][k] = 1.0 - unit32(b[n0 + 2 * j][k]);
                    u2[j][k] = unit32(b[n0 + 2 * j + 1][k]);
                }
            }
            noise_of_pairs(&u1, &u2, st.len().min(W), noise);
        }
    }
}
