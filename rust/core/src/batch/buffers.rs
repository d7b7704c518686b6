//! Output buffers of a step or reset (observation rows, rewards, flag and info columns) and
//! the helpers that cut them into columns and rows.

// Indices below are bounded by `n`, and every buffer's length is checked against `n` at
// construction or at the entry of the public method that receives it.
#![allow(clippy::indexing_slicing)]

use crate::task::{FLAG_DIM, INFO_DIM, OBS_DIM};

/// Output buffers of a step or reset with flags and infos stored column by column, each in
/// one buffer (the layout Python's dict-of-arrays infos need). A [`ColumnOut`] with contiguous
/// columns: see [`SoaOut::columns`].
#[derive(Debug)]
pub struct SoaOut<'a> {
    /// `n × OBS_DIM` observations, one row per env.
    pub obs: &'a mut [f32],
    /// `n` rewards.
    pub reward: &'a mut [f64],
    /// `FLAG_DIM × n`: flag `k` of env `i` at `k n + i` (terminated, truncated, diverged,
    /// lost_track).
    pub flags: &'a mut [bool],
    /// `INFO_DIM × n`: info `k` of env `i` at `k n + i` (tau_u, tau_r, x_e, y_e, pos_error, t).
    pub info: &'a mut [f64],
}

/// Terminal data of [`Autoreset::SameStep`](super::Autoreset::SameStep), column layout as [`SoaOut`]. Entries of envs
/// that did not end in the step are left untouched.
#[derive(Debug)]
pub struct SoaFinalOut<'a> {
    /// `n × OBS_DIM` terminal observations.
    pub obs: &'a mut [f32],
    /// `FLAG_DIM × n` terminal flags.
    pub flags: &'a mut [bool],
    /// `INFO_DIM × n` terminal infos.
    pub info: &'a mut [f64],
}

/// Owned output buffers of `n` envs in the layout of [`SoaOut`] (and of [`SoaFinalOut`] for
/// the terminal data of [`Autoreset::SameStep`](super::Autoreset::SameStep)): what a Rust
/// caller of [`BatchEnv`](super::BatchEnv) allocates once ([`BatchEnv::output_buffers`](super::BatchEnv::output_buffers))
/// and lends to every reset and step.
///
/// ```
/// use auv_core::batch::{Autoreset, BatchEnv, SoaBufs};
/// use auv_core::task::TaskConfig;
/// let mut env = BatchEnv::new(TaskConfig::default(), 4, Autoreset::NextStep)?;
/// let mut out = env.output_buffers();
/// env.reset_all(Some(&[0, 1, 2, 3]), &mut out.soa())?;
/// env.step(&mut out.soa(), None)?;
/// assert!(out.obs.iter().chain(&[0.0]).all(|x| x.is_finite()) && out.reward.len() == 4);
/// # Ok::<(), auv_core::AuvError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SoaBufs {
    /// `n × obs_dim` observations, one row per env.
    pub obs: Vec<f32>,
    /// `n` rewards.
    pub reward: Vec<f64>,
    /// `FLAG_DIM × n` flags, column by column.
    pub flags: Vec<bool>,
    /// `INFO_DIM × n` infos, column by column.
    pub info: Vec<f64>,
}

impl SoaBufs {
    /// Zeroed buffers of `n` envs with observation rows of `obs_dim` values.
    pub fn new(n: usize, obs_dim: usize) -> Self {
        SoaBufs {
            obs: vec![0.0; n * obs_dim],
            reward: vec![0.0; n],
            flags: vec![false; n * FLAG_DIM],
            info: vec![0.0; n * INFO_DIM],
        }
    }

    /// The buffers as the [`SoaOut`] of a step or reset.
    pub fn soa(&mut self) -> SoaOut<'_> {
        SoaOut { obs: &mut self.obs, reward: &mut self.reward, flags: &mut self.flags, info: &mut self.info }
    }

    /// The buffers as the [`SoaFinalOut`] of a same-step autoreset (the rewards unused).
    pub fn final_out(&mut self) -> SoaFinalOut<'_> {
        SoaFinalOut { obs: &mut self.obs, flags: &mut self.flags, info: &mut self.info }
    }
}

/// Output buffers of a step with every flag and info in its own slice of `n` (what a caller
/// that hands out one array per info key writes into directly): what the step and the resets
/// write.
#[derive(Debug)]
pub struct ColumnOut<'a> {
    /// `n × OBS_DIM` observations, one row per env.
    pub obs: &'a mut [f32],
    /// `n` rewards.
    pub reward: &'a mut [f64],
    /// terminated, truncated, diverged, lost_track: `n` each.
    pub flags: [&'a mut [bool]; FLAG_DIM],
    /// tau_u, tau_r, x_e, y_e, pos_error, t: `n` each.
    pub info: [&'a mut [f64]; INFO_DIM],
}

impl SoaOut<'_> {
    /// The same buffers as a [`ColumnOut`] of `n` envs: `flags` and `info` cut into their
    /// columns of `n`. Never panics: a buffer of the wrong length gives a column of the wrong
    /// length, which the step and the resets reject.
    pub fn columns(&mut self, n: usize) -> ColumnOut<'_> {
        ColumnOut {
            obs: &mut *self.obs,
            reward: &mut *self.reward,
            flags: columns(&mut *self.flags, n),
            info: columns(&mut *self.info, n),
        }
    }
}

impl ColumnOut<'_> {
    /// No buffers: for lane views that write no outputs (drawing episodes).
    pub(super) fn empty() -> ColumnOut<'static> {
        ColumnOut { obs: &mut [], reward: &mut [], flags: Default::default(), info: Default::default() }
    }
}

/// Splits `K` column slices at `mid`.
#[allow(clippy::type_complexity)]
pub(super) fn split_cols<T, const K: usize>(cols: [&mut [T]; K], mid: usize) -> ([&mut [T]; K], [&mut [T]; K]) {
    let mut pairs = cols.map(|c| c.split_at_mut(mid));
    let left = std::array::from_fn(|k| std::mem::take(&mut pairs[k].0));
    let right = std::array::from_fn(|k| std::mem::take(&mut pairs[k].1));
    (left, right)
}

/// Cuts a `K × n` column-major buffer into its `K` columns. A buffer of another length than
/// `K n` gives a short column (or a long last one) instead of a panic.
pub(super) fn columns<T, const K: usize>(flat: &mut [T], n: usize) -> [&mut [T]; K] {
    let mut rest = flat;
    std::array::from_fn(|k| {
        let rest_now = std::mem::take(&mut rest);
        let len = if k + 1 == K { rest_now.len() } else { n.min(rest_now.len()) };
        let (col, tail) = rest_now.split_at_mut(len);
        rest = tail;
        col
    })
}

/// The first [`OBS_DIM`] values of row `i` of a buffer with rows of `od >= OBS_DIM` values.
#[inline(always)]
pub(super) fn obs_row(buf: &mut [f32], od: usize, i: usize) -> &mut [f32; OBS_DIM] {
    let row = &mut buf[i * od..i * od + OBS_DIM];
    match <&mut [f32; OBS_DIM]>::try_from(row) {
        Ok(r) => r,
        // The slice has exactly OBS_DIM elements.
        Err(_) => unreachable!(),
    }
}
