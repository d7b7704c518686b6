//! What the random words of a `RandomTrackingDR-v2` step cost, and what a counter-based
//! generator evaluated across lanes would cost instead (a prototype for a future task version;
//! no task uses it): `counter_rng [n] [steps] [mode]`, `mode` one of
//! - `stream`: the task's layout, each env drawing its 12 words per step (6 from the process
//!   stream, 6 from the noise stream) from its own two buffered ChaCha8 streams
//!   ([`auv_core::rng::EnvRng`], 320 bytes each), turned into the `(1 - u, u)` pairs of
//!   Box-Muller;
//! - `counter`: ChaCha8 as a counter-based generator, keyed per env (32 bytes, struct of
//!   arrays) with the counter `(step, stream)`: one 64-byte block per env and stream per step
//!   (8 words, of which 6 are used), the block function evaluated for 16 envs at a time on
//!   `u32` lanes, the same pairs formed;
//! - `both` (default): the two, interleaved, 5 rounds each.
//!
//! Prints ns per env-step (median of the rounds) and a checksum. Under
//! `valgrind --tool=callgrind` (AVX2) run one mode at two step counts and difference the
//! totals for instructions and cache misses per env-step (`docs/performance.md`, "Where the
//! time goes").
// lane loops index several state words at once, as the block function is written
#![allow(clippy::needless_range_loop)]
use auv_core::rng::EnvRng;

/// Lanes of the block function: one AVX-512 register of `u32`.
const L: usize = 16;

#[inline(always)]
fn qr(x: &mut [[u32; L]; 16], a: usize, b: usize, c: usize, d: usize) {
    for k in 0..L {
        x[a][k] = x[a][k].wrapping_add(x[b][k]);
        x[d][k] = (x[d][k] ^ x[a][k]).rotate_left(16);
        x[c][k] = x[c][k].wrapping_add(x[d][k]);
        x[b][k] = (x[b][k] ^ x[c][k]).rotate_left(12);
        x[a][k] = x[a][k].wrapping_add(x[b][k]);
        x[d][k] = (x[d][k] ^ x[a][k]).rotate_left(8);
        x[c][k] = x[c][k].wrapping_add(x[d][k]);
        x[b][k] = (x[b][k] ^ x[c][k]).rotate_left(7);
    }
}

#[inline(always)]
fn double_round(x: &mut [[u32; L]; 16]) {
    qr(x, 0, 4, 8, 12);
    qr(x, 1, 5, 9, 13);
    qr(x, 2, 6, 10, 14);
    qr(x, 3, 7, 11, 15);
    qr(x, 0, 5, 10, 15);
    qr(x, 1, 6, 11, 12);
    qr(x, 2, 7, 8, 13);
    qr(x, 3, 4, 9, 14);
}

/// ChaCha8 blocks of `L` envs: `key[w][k]` word `w` of env `k`'s key, the 64-bit counter and
/// the stream id in words 12-15; `out[w][k]` word `w` of env `k`'s block.
#[inline(always)]
fn chacha8_lanes(key: &[[u32; L]; 8], counter: u64, stream: u32, out: &mut [[u32; L]; 16]) {
    const C: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];
    let mut x = [[0u32; L]; 16];
    for w in 0..4 {
        x[w] = [C[w]; L];
    }
    x[4..12].copy_from_slice(key);
    x[12] = [counter as u32; L];
    x[13] = [(counter >> 32) as u32; L];
    x[14] = [stream; L];
    x[15] = [0; L];
    // four double rounds, written out (a loop kept the state in memory, with gathers)
    double_round(&mut x);
    double_round(&mut x);
    double_round(&mut x);
    double_round(&mut x);
    // the input added back, formed again rather than kept (registers)
    for w in 0..4 {
        for k in 0..L {
            out[w][k] = x[w][k].wrapping_add(C[w]);
        }
    }
    for w in 0..8 {
        for k in 0..L {
            out[4 + w][k] = x[4 + w][k].wrapping_add(key[w][k]);
        }
    }
    let tail = [counter as u32, (counter >> 32) as u32, stream, 0];
    for w in 0..4 {
        for k in 0..L {
            out[12 + w][k] = x[12 + w][k].wrapping_add(tail[w]);
        }
    }
}

const SCALE: f64 = 1.0 / (1u64 << 53) as f64;

/// One step of the counter-based words of the envs of `keys` (blocks of `L`): per env and
/// stream the 6 words of the step, as 3 `(1 - u, u)` pairs, summed into `acc`.
#[inline(always)]
fn counter_step(keys: &[[[u32; L]; 8]], step: u64, acc: &mut [f64; L]) {
    let mut blk = [[0u32; L]; 16];
    for key in keys {
        for stream in 0..2 {
            chacha8_lanes(key, step, stream, &mut blk);
            for q in blk[..12].chunks_exact(4) {
                let (lo1, hi1, lo2, hi2) = (&q[0], &q[1], &q[2], &q[3]);
                for k in 0..L {
                    let w1 = u64::from(lo1[k]) | (u64::from(hi1[k]) << 32);
                    let w2 = u64::from(lo2[k]) | (u64::from(hi2[k]) << 32);
                    let u1 = 1.0 - (w1 >> 11) as f64 * SCALE;
                    let u2 = (w2 >> 11) as f64 * SCALE;
                    acc[k] += u1 + u2;
                }
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn counter_step_avx512(keys: &[[[u32; L]; 8]], step: u64, acc: &mut [f64; L]) {
    counter_step(keys, step, acc);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn counter_step_avx2(keys: &[[[u32; L]; 8]], step: u64, acc: &mut [f64; L]) {
    counter_step(keys, step, acc);
}

fn counter_dispatch(keys: &[[[u32; L]; 8]], step: u64, acc: &mut [f64; L]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512dq") {
            // SAFETY: the features are detected above.
            unsafe { counter_step_avx512(keys, step, acc) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma") {
            // SAFETY: the features are detected above.
            unsafe { counter_step_avx2(keys, step, acc) };
            return;
        }
    }
    counter_step(keys, step, acc);
}

/// One step of the task's layout: per env 3 pairs from each of its two streams.
fn stream_step(rngs: &mut [[EnvRng; 2]], acc: &mut [f64; L]) {
    for (i, r) in rngs.iter_mut().enumerate() {
        let mut s = 0.0;
        for g in r.iter_mut() {
            for _ in 0..3 {
                let (u1, u2) = g.unit_pair();
                s += u1 + u2;
            }
        }
        acc[i % L] += s;
    }
}

fn main() {
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let num: Vec<usize> = argv.iter().filter_map(|a| a.parse().ok()).collect();
    let n = num.first().copied().unwrap_or(4096).div_ceil(L) * L;
    let steps = num.get(1).copied().unwrap_or(200);
    let mode = argv.iter().find(|a| a.parse::<usize>().is_err()).map_or("both", String::as_str);
    let mut rngs: Vec<[EnvRng; 2]> = (0..n as u64).map(|i| [EnvRng::new(2 * i), EnvRng::new(2 * i + 1)]).collect();
    let mut seed = EnvRng::new(99);
    let keys: Vec<[[u32; L]; 8]> =
        (0..n / L).map(|_| std::array::from_fn(|_| std::array::from_fn(|_| seed.next_u64() as u32))).collect();
    let mut acc = [0.0; L];
    let (mut t_stream, mut t_counter) = (Vec::new(), Vec::new());
    let rounds = if mode == "both" { 5 } else { 1 };
    let mut step = 0u64;
    for _ in 0..rounds {
        if mode != "counter" {
            let t = std::time::Instant::now();
            for _ in 0..steps {
                stream_step(&mut rngs, &mut acc);
            }
            t_stream.push(t.elapsed().as_secs_f64() * 1e9 / (n * steps) as f64);
        }
        if mode != "stream" {
            let t = std::time::Instant::now();
            for _ in 0..steps {
                counter_dispatch(&keys, step, &mut acc);
                step += 1;
            }
            t_counter.push(t.elapsed().as_secs_f64() * 1e9 / (n * steps) as f64);
        }
    }
    for (name, mut v) in [("stream (task layout)", t_stream), ("counter-based", t_counter)] {
        if v.is_empty() {
            continue;
        }
        v.sort_by(f64::total_cmp);
        println!("{name}: median {:.2} ns/env-step (min {:.2}) for 12 words, n = {n}", v[v.len() / 2], v[0]);
    }
    println!("checksum {}", acc.iter().sum::<f64>());
}
