//! [`Mlp`]: a learned agent's deterministic action, computed the same to the last bit on every
//! machine.
//!
//! A stable-baselines3 agent acts through torch's float32 kernels. Their blocking and their
//! vector width depend on the CPU (AVX-512, AVX2, ...), so the same weights give actions that
//! differ in the last bits from one host to another. The closed loop amplifies that into
//! scores that differ in the 4th digit. This is the same forward pass with a fixed order of
//! operations:
//!
//! - every sum runs over its inputs in index order, one `+` per term, from the bias;
//! - arithmetic is IEEE double precision with no fused multiply-add (Rust never contracts
//!   `a * b + c`);
//! - `tanh` is [`crate::fastmath::tanh`], built from the same IEEE operations.
//!
//! So the result of every row is one function of the weights and the observation, whatever the
//! instruction set, the vector width or the batch size. The inner loop runs across a layer's
//! outputs, so the compiler may vectorise it without changing any sum's order.
//!
//! The pass is the deterministic one of SB3's `predict(obs, deterministic=True)`:
//! 1. observation normalisation (`VecNormalize.normalize_obs`, optional): `clip((o - mean) /
//!    sqrt(var + eps), -clip, clip)`, rounded to float32 as the training pipeline feeds it;
//! 2. the dense layers, each `act(W x + b)`;
//! 3. the map to the action space, in float32 as SB3 forms it: [`Squash::Clip`] (PPO, A2C: the
//!    Gaussian's mean, clipped to the bounds) or [`Squash::Tanh`] (SAC, TD3: `tanh`, then
//!    `low + 0.5 (a + 1) (high - low)`).
//!
//! The weights are the agent's float32 parameters, held exactly as doubles.

use crate::error::{AuvError, Result};
use crate::fastmath;
use crate::simd::{simd_dispatch, SimdLevel};

#[inline(always)]
fn forward_rows_impl(m: &Mlp, obs: &[f32], out: &mut [f32], a: &mut Vec<f64>, b: &mut Vec<f64>) {
    m.forward_rows_body(obs, out, a, b);
}

simd_dispatch! {
    fn forward_rows(m: &Mlp, obs: &[f32], out: &mut [f32], a: &mut Vec<f64>, b: &mut Vec<f64>) => forward_rows_impl
}

/// The most inputs or outputs a layer may have (the shipped agents have 128).
pub const MAX_WIDTH: usize = 4096;
/// The most dense layers a network may have.
pub const MAX_LAYERS: usize = 16;

/// A layer's activation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// `x` (the output layer).
    Identity,
    /// [`crate::fastmath::tanh`].
    Tanh,
    /// `max(x, 0)`.
    Relu,
}

impl Activation {
    /// The activation named `name` (`"identity"`, `"tanh"`, `"relu"`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `field` for any other name.
    pub fn parse(field: &str, name: &str) -> Result<Self> {
        match name {
            "identity" => Ok(Activation::Identity),
            "tanh" => Ok(Activation::Tanh),
            "relu" => Ok(Activation::Relu),
            _ => Err(AuvError::invalid(field, name, "must be one of \"identity\", \"tanh\", \"relu\"")),
        }
    }

    #[inline(always)]
    fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Identity => x,
            Activation::Tanh => fastmath::tanh(x),
            // NaN stays NaN (and is reported by `Mlp::act`)
            Activation::Relu => {
                if x < 0.0 {
                    0.0
                } else {
                    x
                }
            }
        }
    }
}

/// How the network's last output becomes an action in `[low, high]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Squash {
    /// Clip to the bounds (the mean of PPO's and A2C's Gaussian).
    Clip,
    /// `tanh`, then rescale from `[-1, 1]` to the bounds (SAC, TD3).
    Tanh,
}

impl Squash {
    /// The squash named `name` (`"clip"`, `"tanh"`).
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `field` for any other name.
    pub fn parse(field: &str, name: &str) -> Result<Self> {
        match name {
            "clip" => Ok(Squash::Clip),
            "tanh" => Ok(Squash::Tanh),
            _ => Err(AuvError::invalid(field, name, "must be \"clip\" or \"tanh\"")),
        }
    }
}

/// One dense layer `act(W x + b)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    n_in: usize,
    n_out: usize,
    /// `w[k n_out + j]`: the weight of input `k` in output `j` (torch's `weight[j][k]`).
    w: Vec<f64>,
    b: Vec<f64>,
    act: Activation,
}

impl Dense {
    /// A layer from torch's layout: `weight` row-major `(n_out, n_in)`, `bias` `(n_out,)`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `field.weight` or `field.bias` for a size out of
    /// range, inconsistent lengths or a non-finite value.
    pub fn new(field: &str, weight: &[f64], bias: &[f64], n_in: usize, act: Activation) -> Result<Self> {
        let n_out = bias.len();
        if n_in == 0 || n_in > MAX_WIDTH {
            return Err(AuvError::invalid(
                format!("{field}.weight"),
                n_in,
                format!("inputs must be in [1, {MAX_WIDTH}]"),
            ));
        }
        if n_out == 0 || n_out > MAX_WIDTH {
            return Err(AuvError::invalid(
                format!("{field}.bias"),
                n_out,
                format!("outputs must be in [1, {MAX_WIDTH}]"),
            ));
        }
        if weight.len() != n_out * n_in {
            return Err(AuvError::invalid(
                format!("{field}.weight"),
                weight.len(),
                format!("must hold {n_out} x {n_in} = {} values (outputs x inputs)", n_out * n_in),
            ));
        }
        finite(&format!("{field}.weight"), weight)?;
        finite(&format!("{field}.bias"), bias)?;
        // transposed: input k's weights on every output, contiguous
        let mut w = Vec::with_capacity(n_in * n_out);
        for k in 0..n_in {
            w.extend(weight.chunks_exact(n_in).map(|row| row.get(k).copied().unwrap_or(0.0)));
        }
        Ok(Dense { n_in, n_out, w, b: bias.to_vec(), act })
    }

    /// Inputs.
    pub fn n_in(&self) -> usize {
        self.n_in
    }

    /// Outputs.
    pub fn n_out(&self) -> usize {
        self.n_out
    }

    /// `y = act(W x + b)`, each sum from the bias over `k = 0, 1, ...` in order.
    #[inline(always)]
    fn forward(&self, x: &[f64], y: &mut [f64]) {
        let y = y.get_mut(..self.n_out).unwrap_or_default();
        for (yj, &bj) in y.iter_mut().zip(&self.b) {
            *yj = bj;
        }
        for (&xk, wk) in x.iter().take(self.n_in).zip(self.w.chunks_exact(self.n_out)) {
            for (yj, &wkj) in y.iter_mut().zip(wk) {
                *yj += xk * wkj;
            }
        }
        // tanh in a loop of its own (not behind a `match` per value), so that it vectorises
        if self.act == Activation::Tanh {
            for yj in y.iter_mut() {
                *yj = fastmath::tanh(*yj);
            }
        } else {
            for yj in y.iter_mut() {
                *yj = self.act.apply(*yj);
            }
        }
    }
}

fn finite(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((i, x)) => Err(AuvError::invalid(format!("{field}[{i}]"), x, "must be finite")),
        None => Ok(()),
    }
}

/// SB3's `VecNormalize` observation statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Normalizer {
    mean: Vec<f64>,
    /// `sqrt(var + eps)`, formed once (the same bits as forming it per call).
    sd: Vec<f64>,
    clip: f64,
}

impl Normalizer {
    /// From the running mean and variance, `epsilon` and `clip_obs`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `field.mean`, `field.var`, `field.epsilon` or
    /// `field.clip` for mismatched lengths, non-finite values, a variance or epsilon below 0,
    /// a zero `var + eps`, or a clip that is not positive.
    pub fn new(field: &str, mean: &[f64], var: &[f64], epsilon: f64, clip: f64) -> Result<Self> {
        if var.len() != mean.len() {
            return Err(AuvError::invalid(
                format!("{field}.var"),
                var.len(),
                format!("must have {} values, as the mean", mean.len()),
            ));
        }
        finite(&format!("{field}.mean"), mean)?;
        finite(&format!("{field}.var"), var)?;
        if !(epsilon.is_finite() && epsilon >= 0.0) {
            return Err(AuvError::invalid(format!("{field}.epsilon"), epsilon, "must be finite and >= 0"));
        }
        if clip.is_nan() || clip <= 0.0 {
            return Err(AuvError::invalid(format!("{field}.clip"), clip, "must be > 0 (inf for none)"));
        }
        let mut sd = Vec::with_capacity(var.len());
        for (i, &v) in var.iter().enumerate() {
            let s = (v + epsilon).sqrt();
            if s.is_nan() || s <= 0.0 {
                return Err(AuvError::invalid(format!("{field}.var[{i}]"), v, "var + epsilon must be > 0"));
            }
            sd.push(s);
        }
        Ok(Normalizer { mean: mean.to_vec(), sd, clip })
    }
}

/// A multilayer perceptron policy: optional normalisation, dense layers, squash (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    norm: Option<Normalizer>,
    layers: Vec<Dense>,
    squash: Squash,
    /// The bounds, as float32 (they come from a float32 Box, so exactly).
    low: [f32; 2],
    high: [f32; 2],
    width: usize,
}

impl Mlp {
    /// The network `layers` (each layer's inputs the previous one's outputs, two outputs at the
    /// end), after `norm` (whose length is the first layer's inputs), mapped by `squash` into
    /// the box `[low, high]`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `layers`, `layers[i].weight`, `norm.mean`, `low` or
    /// `high` for an empty or too deep network, mismatched widths, not two outputs, or bounds
    /// that are not finite with `low < high`.
    pub fn new(
        norm: Option<Normalizer>,
        layers: Vec<Dense>,
        squash: Squash,
        low: [f64; 2],
        high: [f64; 2],
    ) -> Result<Self> {
        if layers.is_empty() || layers.len() > MAX_LAYERS {
            return Err(AuvError::invalid("layers", layers.len(), format!("must hold 1 to {MAX_LAYERS} layers")));
        }
        for (i, pair) in layers.windows(2).enumerate() {
            if let [a, b] = pair {
                if b.n_in != a.n_out {
                    return Err(AuvError::invalid(
                        format!("layers[{}].weight", i + 1),
                        b.n_in,
                        format!("inputs must equal layers[{i}]'s {} outputs", a.n_out),
                    ));
                }
            }
        }
        let last = layers.len() - 1;
        let n_out = layers.last().map_or(0, |l| l.n_out);
        let n_in = layers.first().map_or(0, |l| l.n_in);
        if n_out != 2 {
            return Err(AuvError::invalid(
                format!("layers[{last}].bias"),
                n_out,
                "the last layer must have 2 outputs (the action)",
            ));
        }
        if let Some(n) = &norm {
            if n.mean.len() != n_in {
                return Err(AuvError::invalid(
                    "norm.mean",
                    n.mean.len(),
                    format!("must have {n_in} values, the network's inputs"),
                ));
            }
        }
        for (c, (&lo, &hi)) in low.iter().zip(&high).enumerate() {
            let single = |x: f64| (x as f32).is_finite();
            if !(single(lo) && single(hi) && lo < hi) {
                return Err(AuvError::invalid(
                    format!("low[{c}]"),
                    lo,
                    format!("bounds must be finite float32 values with low < high ({hi})"),
                ));
            }
        }
        let width = layers.iter().map(|l| l.n_out.max(l.n_in)).max().unwrap_or(0);
        let (low, high) = (low.map(|x| x as f32), high.map(|x| x as f32));
        Ok(Mlp { norm, layers, squash, low, high, width })
    }

    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.layers.first().map_or(0, |l| l.n_in)
    }

    /// The layers.
    pub fn layers(&self) -> &[Dense] {
        &self.layers
    }

    /// The actions `(n, 2)` for the observations `(n, obs_dim)`, row-major, `n = out.len() / 2`.
    ///
    /// # Errors
    /// [`AuvError::InvalidConfig`] naming `obs` for a length that is not `n obs_dim` or a
    /// non-finite value, and naming `action` when a row's action is not finite (the row is
    /// given).
    pub fn act(&self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        self.act_at(SimdLevel::detect(), obs, out)
    }

    /// [`Mlp::act`] compiled for the instruction set `level` (the same bits at every level;
    /// a level this CPU lacks runs the baseline build).
    ///
    /// # Errors
    /// As [`Mlp::act`].
    pub fn act_at(&self, level: SimdLevel, obs: &[f32], out: &mut [f32]) -> Result<()> {
        let d = self.obs_dim();
        let n = out.len() / 2;
        if out.len() != 2 * n || obs.len() != n * d {
            return Err(AuvError::invalid("obs", obs.len(), format!("must hold {n} x {d} values")));
        }
        if let Some((i, x)) = obs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(AuvError::invalid(format!("obs[{}][{}]", i / d, i % d), x, "must be finite"));
        }
        let level = if level.supported() { level } else { SimdLevel::Portable };
        let mut a = vec![0.0; self.width];
        let mut b = vec![0.0; self.width];
        forward_rows(level, self, obs, out, &mut a, &mut b);
        match out.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            Some((i, v)) => Err(AuvError::invalid(
                format!("action[{}][{}]", i / 2, i % 2),
                v,
                "the network's output must be finite",
            )),
            None => Ok(()),
        }
    }

    /// Every row's action into `out` (non-finite values are left for the caller to report).
    #[inline(always)]
    fn forward_rows_body(&self, obs: &[f32], out: &mut [f32], a: &mut Vec<f64>, b: &mut Vec<f64>) {
        for (o, act) in obs.chunks_exact(self.obs_dim()).zip(out.chunks_exact_mut(2)) {
            self.input(o, a);
            for layer in &self.layers {
                layer.forward(a, b);
                std::mem::swap(a, b);
            }
            for (((slot, &y), &lo), &hi) in act.iter_mut().zip(a.iter()).zip(&self.low).zip(&self.high) {
                *slot = self.squash_one(lo, hi, y);
            }
        }
    }

    /// The network's input for the observation row `o`.
    #[inline(always)]
    fn input(&self, o: &[f32], x: &mut [f64]) {
        match &self.norm {
            None => {
                for (xk, &ok) in x.iter_mut().zip(o) {
                    *xk = f64::from(ok);
                }
            }
            Some(nm) => {
                for (((xk, &ok), &m), &s) in x.iter_mut().zip(o).zip(&nm.mean).zip(&nm.sd) {
                    let z = ((f64::from(ok) - m) / s).clamp(-nm.clip, nm.clip);
                    // the training pipeline fed the network float32
                    *xk = f64::from(z as f32);
                }
            }
        }
    }

    /// An action in `[lo, hi]` from the network's output `y`: in float32 after the network, as
    /// SB3's `predict` forms it from the float32 network output (`np.clip`, or
    /// `unscale_action`'s `low + 0.5 (a + 1) (high - low)` on float32 arrays), so that the
    /// bounds are reached exactly where SB3 reaches them.
    #[inline(always)]
    fn squash_one(&self, lo: f32, hi: f32, y: f64) -> f32 {
        match self.squash {
            Squash::Clip => (y as f32).clamp(lo, hi),
            Squash::Tanh => {
                let t = fastmath::tanh(y) as f32;
                lo + 0.5 * (t + 1.0) * (hi - lo)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::invalid_field;

    fn dense(n_in: usize, n_out: usize, act: Activation, seed: u64) -> Dense {
        let mut s = seed;
        let mut next = move || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            // a float32 value in [-0.5, 0.5), as torch's weights are float32
            f64::from(((s >> 40) as f32) / (1u64 << 24) as f32 - 0.5)
        };
        let w: Vec<f64> = (0..n_in * n_out).map(|_| next()).collect();
        let b: Vec<f64> = (0..n_out).map(|_| next()).collect();
        Dense::new("l", &w, &b, n_in, act).unwrap()
    }

    fn net(squash: Squash) -> Mlp {
        let norm = Normalizer::new("norm", &[0.5; 5], &[4.0; 5], 1e-8, 10.0).unwrap();
        let layers = vec![
            dense(5, 7, Activation::Tanh, 1),
            dense(7, 7, Activation::Relu, 2),
            dense(7, 2, Activation::Identity, 3),
        ];
        Mlp::new(Some(norm), layers, squash, [-1.0; 2], [1.0; 2]).unwrap()
    }

    fn obs(n: usize) -> Vec<f32> {
        (0..n * 5).map(|i| ((i * 37 % 101) as f32 - 50.0) / 7.0).collect()
    }

    /// The forward pass written out naively, one output at a time: each sum from the bias in
    /// input order, as the module promises.
    fn reference(m: &Mlp, o: &[f32]) -> [f32; 2] {
        let nm = m.norm.as_ref().unwrap();
        let mut x: Vec<f64> = o
            .iter()
            .enumerate()
            .map(|(k, &v)| f64::from((((f64::from(v) - nm.mean[k]) / nm.sd[k]).clamp(-nm.clip, nm.clip)) as f32))
            .collect();
        for l in &m.layers {
            let mut y = vec![0.0; l.n_out];
            for (j, yj) in y.iter_mut().enumerate() {
                let mut acc = l.b[j];
                for (k, &xk) in x.iter().enumerate() {
                    acc += xk * l.w[k * l.n_out + j];
                }
                *yj = l.act.apply(acc);
            }
            x = y;
        }
        [m.squash_one(m.low[0], m.high[0], x[0]), m.squash_one(m.low[1], m.high[1], x[1])]
    }

    #[test]
    fn every_row_is_the_naive_fixed_order_pass_bit_for_bit_whatever_the_batch() {
        for squash in [Squash::Clip, Squash::Tanh] {
            let m = net(squash);
            let o = obs(33);
            let mut all = vec![0.0f32; 66];
            m.act(&o, &mut all).unwrap();
            for (r, row) in o.chunks_exact(5).enumerate() {
                let want = reference(&m, row);
                assert_eq!([all[2 * r].to_bits(), all[2 * r + 1].to_bits()], [want[0].to_bits(), want[1].to_bits()]);
                let mut one = [0.0f32; 2];
                m.act(row, &mut one).unwrap();
                assert_eq!([one[0].to_bits(), one[1].to_bits()], [all[2 * r].to_bits(), all[2 * r + 1].to_bits()]);
            }
            assert!(all.iter().all(|a| (-1.0..=1.0).contains(a)));
            // not a constant: the rows differ
            assert!(all.chunks_exact(2).any(|a| a != &all[..2]));
        }
    }

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        for squash in [Squash::Clip, Squash::Tanh] {
            let m = net(squash);
            let o = obs(41);
            let mut base = vec![0.0f32; 82];
            m.act_at(SimdLevel::Portable, &o, &mut base).unwrap();
            for level in [SimdLevel::Avx2, SimdLevel::Avx512] {
                let mut got = vec![0.0f32; 82];
                m.act_at(level, &o, &mut got).unwrap();
                assert_eq!(
                    got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    base.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{level:?}"
                );
            }
        }
    }

    #[test]
    fn squash_maps_to_the_bounds_as_sb3_does() {
        let layers = vec![dense(3, 2, Activation::Identity, 9)];
        let m = Mlp::new(None, layers.clone(), Squash::Tanh, [-2.0, 0.0], [2.0, 1.0]).unwrap();
        assert_eq!(m.squash_one(m.low[0], m.high[0], 0.0), 0.0);
        assert_eq!(m.squash_one(m.low[1], m.high[1], 0.0), 0.5);
        assert_eq!(m.squash_one(m.low[0], m.high[0], 50.0), 2.0);
        // as SB3's float32 unscale: tanh(8.5) rounds to 1 - 2^-24 in float32, and (t + 1) to 2
        // (a tie, to even), so the bound is reached exactly
        assert_eq!(fastmath::tanh(8.5) as f32, 1.0 - f32::EPSILON / 2.0);
        let sym =
            Mlp::new(None, vec![dense(3, 2, Activation::Identity, 9)], Squash::Tanh, [-1.0; 2], [1.0; 2]).unwrap();
        assert_eq!(sym.squash_one(sym.low[0], sym.high[0], 8.5), 1.0);
        // and below: t + 1 is 2^-24 exactly, so the lower bound is missed by one float32 step,
        // as in SB3
        assert_eq!(sym.squash_one(sym.low[0], sym.high[0], -8.5), -1.0 + f32::EPSILON / 2.0);
        assert_eq!(sym.squash_one(sym.low[0], sym.high[0], -50.0), -1.0);
        let c = Mlp::new(None, layers, Squash::Clip, [-1.0; 2], [1.0; 2]).unwrap();
        assert_eq!(c.squash_one(c.low[0], c.high[0], 3.0), 1.0);
        assert_eq!(c.squash_one(c.low[1], c.high[1], -3.0), -1.0);
        assert_eq!(c.squash_one(c.low[1], c.high[1], 0.25), 0.25);
    }

    #[test]
    fn bad_networks_and_inputs_are_errors_naming_the_field() {
        let a = Activation::Tanh;
        assert_eq!(invalid_field(Dense::new("layers[0]", &[0.0; 5], &[0.0; 2], 3, a)), "layers[0].weight");
        assert_eq!(invalid_field(Dense::new("layers[0]", &[f64::NAN, 0.0], &[0.0; 1], 2, a)), "layers[0].weight[0]");
        assert_eq!(invalid_field(Dense::new("layers[1]", &[0.0; 2], &[0.0, f64::INFINITY], 1, a)), "layers[1].bias[1]");
        assert_eq!(invalid_field(Dense::new("layers[0]", &[], &[], 0, a)), "layers[0].weight");
        let two = || vec![dense(3, 4, a, 1), dense(4, 2, Activation::Identity, 2)];
        assert_eq!(invalid_field(Mlp::new(None, vec![], Squash::Clip, [-1.0; 2], [1.0; 2])), "layers");
        assert_eq!(
            invalid_field(Mlp::new(
                None,
                vec![dense(3, 4, a, 1), dense(5, 2, a, 2)],
                Squash::Clip,
                [-1.0; 2],
                [1.0; 2]
            )),
            "layers[1].weight"
        );
        assert_eq!(
            invalid_field(Mlp::new(None, vec![dense(3, 3, a, 1)], Squash::Clip, [-1.0; 2], [1.0; 2])),
            "layers[0].bias"
        );
        assert_eq!(invalid_field(Mlp::new(None, two(), Squash::Clip, [1.0, -1.0], [1.0; 2])), "low[0]");
        let norm = Normalizer::new("norm", &[0.0; 2], &[1.0; 2], 1e-8, 10.0).unwrap();
        assert_eq!(invalid_field(Mlp::new(Some(norm), two(), Squash::Clip, [-1.0; 2], [1.0; 2])), "norm.mean");
        assert_eq!(invalid_field(Normalizer::new("norm", &[0.0; 2], &[1.0; 3], 1e-8, 10.0)), "norm.var");
        assert_eq!(invalid_field(Normalizer::new("norm", &[0.0; 2], &[-1.0, 1.0], 0.0, 10.0)), "norm.var[0]");
        assert_eq!(invalid_field(Normalizer::new("norm", &[0.0; 2], &[1.0; 2], f64::NAN, 10.0)), "norm.epsilon");
        assert_eq!(invalid_field(Normalizer::new("norm", &[0.0; 2], &[1.0; 2], 0.0, 0.0)), "norm.clip");
        let m = Mlp::new(None, two(), Squash::Clip, [-1.0; 2], [1.0; 2]).unwrap();
        let mut out = [0.0f32; 4];
        assert_eq!(invalid_field(m.act(&[0.0; 5], &mut out)), "obs");
        assert_eq!(invalid_field(m.act(&[0.0, 0.0, 0.0, 0.0, f32::NAN, 0.0], &mut out)), "obs[1][1]");
        assert!(m.act(&[0.0; 6], &mut out).is_ok());
        assert_eq!(Activation::parse("a", "relu").unwrap(), Activation::Relu);
        assert_eq!(invalid_field(Activation::parse("layers[2].activation", "gelu")), "layers[2].activation");
        assert_eq!(invalid_field(Squash::parse("squash", "sigmoid")), "squash");
    }

    #[test]
    fn an_overflowing_output_is_an_error_not_an_infinite_action() {
        let big = Dense::new("l", &[1e300, 1e300], &[0.0, 0.0], 1, Activation::Identity).unwrap();
        let up = Dense::new("l", &[1e300; 4], &[0.0; 2], 2, Activation::Identity).unwrap();
        let m = Mlp::new(None, vec![big, up], Squash::Tanh, [-1.0; 2], [1.0; 2]).unwrap();
        let mut out = [0.0f32; 2];
        // tanh saturates: 1e300 * 1e300 is inf, tanh(inf) is 1
        m.act(&[1.0], &mut out).unwrap();
        assert_eq!(out, [1.0, 1.0]);
        let c = Mlp::new(
            None,
            vec![
                Dense::new("l", &[1e300, -1e300], &[0.0; 2], 1, Activation::Identity).unwrap(),
                Dense::new("l", &[1e300, 1e300, 1e300, 1e300], &[0.0; 2], 2, Activation::Identity).unwrap(),
            ],
            Squash::Clip,
            [-1.0; 2],
            [1.0; 2],
        )
        .unwrap();
        // inf + -inf is NaN: reported, not clipped into a silent action
        assert_eq!(invalid_field(c.act(&[1e10], &mut out)), "action[0][0]");
    }
}
