//! The Gaussian heads of the policy network, over continuous actions: where
//! their outputs are, how a draw is made and kept, and the gradient of its
//! log-density.
//!
//! A learner over [`ContinuousOptions`] has, after the `M = 2(|O|+|A|)`
//! outputs of the masks, one head per Gaussian it draws from, each `d`
//! means then `d` log σ:
//! - the **action head**, shared by every learned Gaussian option (the
//!   network reads `x ++ ω`, so each option has its own Gaussian, as each
//!   discrete option has its own action probabilities), `d` the action box's
//!   dimension; drawn at every step of such an option;
//! - with `rule = "policy"` ([`super::ArgumentRule::Policy`]), an **argument
//!   head** per parametric option, drawn at the top-level decision that
//!   starts it: θ is then one more output the top level learns, by the
//!   learner's own rule. While the option runs, θ is an input of both
//!   networks (a block after the option inputs), so that the value network
//!   is `V(x, ω, θ)` and the option's steps know the argument they serve.
//!
//! A draw is in units of its box (centre 0, half-width 1; the hierarchy maps
//! it to `c + h x` and clips): `x = μ + σ ε`, `log σ = ln σ₀ + z` held within
//! [`LOG_SIGMA`] (σ₀ = `gaussian_sigma`). The trace keeps `x`, μ and log σ
//! of every draw, [`Heads::stride`] each, and which head it came from.

use super::trace::{Trace, NO_SLOT};
use crate::options::parametric::ContinuousOptions;
use crate::Rng;
use rand::Rng as _;

/// One Gaussian head: its `dim` means start at output `offset`, its log σ
/// right after them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Head {
    pub(super) offset: usize,
    pub(super) dim: usize,
}

/// The network's Gaussian heads (none over discrete actions).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(super) struct Heads {
    pub(super) list: Vec<Head>,
    /// The action head's index in `list`, with learned Gaussian options.
    pub(super) action: Option<u32>,
    /// Option ω's argument head, with `rule = "policy"`.
    pub(super) argument: Vec<Option<u32>>,
    /// The largest head's `dim`: the trace keeps `3 · stride` values per
    /// sampled decision (0: no head, nothing kept).
    pub(super) stride: usize,
    /// Inputs of the running option's θ (the largest argument's dimension;
    /// 0 without argument heads), after the option inputs.
    pub(super) theta_inputs: usize,
    /// Where those inputs start (`n_features + n_option_inputs`).
    pub(super) theta_offset: usize,
}

impl Heads {
    /// The heads of `options` after `m` mask outputs: the action head if an
    /// option is a learned Gaussian, and with `arguments` one head per
    /// parametric option.
    pub(super) fn new(options: &ContinuousOptions, m: usize, arguments: bool) -> Heads {
        let mut heads = Heads::default();
        let mut offset = m;
        let mut push = |heads: &mut Heads, dim: usize| {
            heads.list.push(Head { offset, dim });
            offset += 2 * dim;
            heads.stride = heads.stride.max(dim);
            (heads.list.len() - 1) as u32
        };
        let d = options.gaussian_dim();
        if d > 0 {
            heads.action = Some(push(&mut heads, d));
        }
        for o in options.options() {
            let head = (arguments && o.is_parametric()).then(|| push(&mut heads, o.argument.dim()));
            heads.theta_inputs = heads.theta_inputs.max(head.map_or(0, |_| o.argument.dim()));
            heads.argument.push(head);
        }
        heads
    }

    /// Outputs of every head.
    pub(super) fn n_outputs(&self) -> usize {
        self.list.iter().map(|h| 2 * h.dim).sum()
    }

    /// The outputs of every head, from the first.
    pub(super) fn outputs(&self) -> std::ops::Range<usize> {
        let start = self.list.first().map_or(0, |h| h.offset);
        start..start + self.n_outputs()
    }

    /// Draws from head `h` of the outputs `out` into `x` (its first `dim`
    /// entries): μ + σ ε, or μ without `noise`; records the draw in `trace`
    /// as the Gaussian part of its last sampled decision. Returns whether
    /// every entry is finite.
    pub(super) fn draw(
        &self,
        h: u32,
        out: &[f32],
        ln_sigma0: f32,
        noise: Option<&mut Rng>,
        x: &mut [f32],
        trace: Option<&mut Trace>,
    ) -> bool {
        let Head { offset, dim } = self.list[h as usize];
        let mut noise = noise;
        for (i, x) in x[..dim].iter_mut().enumerate() {
            let mu = out[offset + i];
            *x = match noise.as_deref_mut() {
                Some(rng) => mu + log_sigma(out[offset + dim + i], ln_sigma0).0.exp() * standard_normal(rng),
                None => mu,
            };
        }
        if let Some(t) = trace {
            let s = self.stride;
            let start = t.gaussian.len();
            t.gaussian.resize(start + 3 * s, 0.0);
            let g = &mut t.gaussian[start..];
            for i in 0..dim {
                g[i] = x[i];
                g[s + i] = out[offset + i];
                g[2 * s + i] = log_sigma(out[offset + dim + i], ln_sigma0).0;
            }
            t.gaussian_head.push(h);
        }
        x[..dim].iter().all(|v| v.is_finite())
    }

    /// A sampled decision without a Gaussian part, in `trace`.
    pub(super) fn no_draw(&self, trace: &mut Trace) {
        if self.stride > 0 {
            trace.gaussian.extend(std::iter::repeat_n(0.0, 3 * self.stride));
            trace.gaussian_head.push(NO_SLOT);
        }
    }

    /// The draw of sampled decision `slot`: its head, and `x`, μ, log σ
    /// (`stride` values each, the head's `dim` first).
    pub(super) fn drawn<'t>(&self, trace: &'t Trace, slot: usize) -> Option<(Head, &'t [f32])> {
        if self.stride == 0 {
            return None;
        }
        let h = trace.gaussian_head[slot];
        (h != NO_SLOT)
            .then(|| (self.list[h as usize], &trace.gaussian[3 * self.stride * slot..3 * self.stride * (slot + 1)]))
    }

    /// The Gaussian part of the paper's loss at sampled decision `slot`, as
    /// the gradient with respect to the outputs `dout` (all of them; the
    /// heads' are written, zero but at the draw's head): the loss is
    /// `−A c log N(x; μ, σ)`, here with `g = −A c`, so
    /// `∂/∂μ_i = g (x_i − μ_i) / σ_i²` and
    /// `∂/∂ log σ_i = g ((x_i − μ_i)² / σ_i² − 1)` (0 where log σ is held at
    /// its bounds). Returns the draw's entropy (0 without one).
    pub(super) fn gradient(&self, trace: &Trace, slot: usize, g: f32, dout: &mut [f32]) -> f32 {
        dout[self.outputs()].fill(0.0);
        let Some((Head { offset, dim }, v)) = self.drawn(trace, slot) else { return 0.0 };
        let s = self.stride;
        let (lo, hi) = LOG_SIGMA;
        let mut entropy = 0.0;
        for i in 0..dim {
            let (x, mu, ls) = (v[i], v[s + i], v[2 * s + i]);
            let inv_var = (-2.0 * ls).exp();
            let u = x - mu;
            dout[offset + i] = g * u * inv_var;
            dout[offset + dim + i] = if ls > lo && ls < hi { g * (u * u * inv_var - 1.0) } else { 0.0 };
            entropy += ls + GAUSSIAN_ENTROPY;
        }
        entropy
    }

    /// Overwrites the μ and log σ kept of sampled decision `slot` by those
    /// of the outputs `out` (the paper's rule over lanes re-runs an episode
    /// with the current weights; `x` stays the draw).
    pub(super) fn refresh(&self, trace: &mut Trace, slot: usize, out: &[f32], ln_sigma0: f32) {
        if self.stride == 0 || trace.gaussian_head[slot] == NO_SLOT {
            return;
        }
        let Head { offset, dim } = self.list[trace.gaussian_head[slot] as usize];
        let s = self.stride;
        let g = &mut trace.gaussian[3 * s * slot..3 * s * (slot + 1)];
        for i in 0..dim {
            g[s + i] = out[offset + i];
            g[2 * s + i] = log_sigma(out[offset + dim + i], ln_sigma0).0;
        }
    }
}

/// log σ of a Gaussian head's output `z`, `ln σ₀ + z` kept within
/// [`LOG_SIGMA`], and whether it is inside (else its gradient is 0).
pub(super) fn log_sigma(z: f32, ln_sigma0: f32) -> (f32, bool) {
    let ls = ln_sigma0 + z;
    let (lo, hi) = LOG_SIGMA;
    if ls < lo {
        (lo, false)
    } else if ls > hi {
        (hi, false)
    } else {
        (ls, true)
    }
}

/// The range of a Gaussian's log σ, in units of the box's half-width: from
/// about 0.001 (a deterministic action, as far as an f32 box can tell) to
/// e ≈ 2.7 (beyond, every draw is clipped to the box's faces).
pub(super) const LOG_SIGMA: (f32, f32) = (-7.0, 1.0);

/// The entropy of a standard normal, `½ ln(2πe)`.
pub(super) const GAUSSIAN_ENTROPY: f32 = 1.418_938_5;

/// A standard normal draw (Box–Muller; `rand_distr` is not a dependency).
pub(super) fn standard_normal(rng: &mut Rng) -> f32 {
    let u1 = 1.0 - rng.random::<f32>(); // in (0, 1]: ln is finite
    let u2 = rng.random::<f32>();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
