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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::action::Bounds;
    use crate::options::parametric::{ActArgument, ContinuousOption, GaussianEnds};
    use crate::options::InitiationSet;
    use rand::SeedableRng;
    use std::sync::Arc;

    /// A learned Gaussian over a box of 2, then parametric options of 3 and
    /// 1 arguments: three options, one placeholder action, so `M = 8`.
    fn options() -> ContinuousOptions {
        let param = |name: &str, d: usize| {
            ContinuousOption::new(name, vec![0.0; d], vec![1.0; d], Arc::new(ActArgument)).expect("a box")
        };
        let actions = Bounds::new("actions", vec![-1.0, 0.0], vec![1.0, 4.0]).expect("a box");
        let list = vec![ContinuousOption::gaussian("g", GaussianEnds::Learned), param("p3", 3), param("p1", 1)];
        ContinuousOptions::new(actions, list, vec![InitiationSet::everywhere(3); 3]).expect("three options")
    }

    /// `m` mask outputs then `d` means and `d` log σ per head, in the order
    /// action head, then each parametric option's; `stride` the largest `d`.
    #[test]
    fn heads_follow_the_masks_means_then_log_sigmas() {
        let o = options();
        let m = o.set().n_outputs();
        assert_eq!(m, 8, "2 (|O| + |A|)");
        let heads = Heads::new(&o, m, true);
        let expected = vec![Head { offset: 8, dim: 2 }, Head { offset: 12, dim: 3 }, Head { offset: 18, dim: 1 }];
        assert_eq!(heads.list, expected);
        assert_eq!(heads.action, Some(0));
        assert_eq!(heads.argument, vec![None, Some(1), Some(2)]);
        assert_eq!((heads.stride, heads.theta_inputs), (3, 3));
        assert_eq!(heads.n_outputs(), 2 * (2 + 3 + 1));
        assert_eq!(heads.outputs(), 8..20);

        // Without argument heads: the action head alone, no θ inputs.
        let heads = Heads::new(&o, m, false);
        assert_eq!(heads.list, vec![Head { offset: 8, dim: 2 }]);
        assert_eq!(heads.argument, vec![None; 3]);
        assert_eq!((heads.stride, heads.theta_inputs, heads.n_outputs()), (2, 0, 4));
        assert_eq!(heads.outputs(), 8..12);

        // No head at all: nothing kept, no outputs.
        let none = Heads::default();
        assert_eq!((none.n_outputs(), none.outputs()), (0, 0..0));
    }

    /// The outputs of `options()`'s heads: masks 0.5, then for each head
    /// means and z's chosen apart, some z far outside [`LOG_SIGMA`].
    fn outputs() -> Vec<f32> {
        let mut out = vec![0.5; 8];
        // Action head: μ = (0.3, −0.6), z = (0.2, −20: held at −7).
        out.extend([0.3, -0.6, 0.2, -20.0]);
        // p3: μ = (0.1, 0.7, −0.2), z = (−0.5, 0.4, 5: held at 1).
        out.extend([0.1, 0.7, -0.2, -0.5, 0.4, 5.0]);
        // p1: μ = −0.4, z = 0.6.
        out.extend([-0.4, 0.6]);
        out
    }

    const SIGMA0: f64 = 0.4;

    /// log σ by its definition, `ln σ₀ + z` clipped to [−7, 1], in f64.
    fn ls_of(z: f64) -> f64 {
        (SIGMA0.ln() + z).clamp(-7.0, 1.0)
    }

    #[test]
    fn log_sigma_is_ln_sigma0_plus_z_held_within_its_range() {
        let ln0 = (SIGMA0 as f32).ln();
        let (ls, inside) = log_sigma(0.5, ln0);
        assert!((ls - (ln0 + 0.5)).abs() < 1e-6 && inside, "{ls}");
        assert_eq!(log_sigma(-20.0, ln0), (-7.0, false));
        assert_eq!(log_sigma(5.0, ln0), (1.0, false));
        assert_eq!(log_sigma(-6.5, -0.4), (-6.9, true));
        assert_eq!(LOG_SIGMA, (-7.0, 1.0));
        assert!((GAUSSIAN_ENTROPY as f64 - 0.5 * (std::f64::consts::TAU * std::f64::consts::E).ln()).abs() < 1e-6);
    }

    /// Box–Muller's draws against the standard normal's CDF at seven
    /// points: 200,000 draws, so each frequency's standard error is at most
    /// 0.0011; 0.005 is 4.5 of them.
    #[test]
    fn standard_normal_draws_follow_the_standard_normal() {
        let mut rng = Rng::seed_from_u64(11);
        let n = 200_000;
        let draws: Vec<f32> = (0..n).map(|_| standard_normal(&mut rng)).collect();
        assert!(draws.iter().all(|x| x.is_finite()));
        // Φ(q), from the tables.
        let cdf = [
            (-2.0, 0.02275),
            (-1.0, 0.15866),
            (-0.5, 0.30854),
            (0.0, 0.5),
            (0.5, 0.69146),
            (1.0, 0.84134),
            (2.0, 0.97725),
        ];
        for (q, phi) in cdf {
            let f = draws.iter().filter(|&&x| x <= q).count() as f64 / n as f64;
            assert!((f - phi).abs() < 0.005, "P(X ≤ {q}) = {f}, Φ = {phi}");
        }
        let mean = draws.iter().map(|&x| x as f64).sum::<f64>() / n as f64;
        let var = draws.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.02, "mean {mean}, variance {var}");
    }

    /// Draws kept in a trace: slot 0 from p1's head, slot 1 nothing, slot 2
    /// from the action head, slot 3 from p3's; `x` as drawn.
    fn trace_of_draws(heads: &Heads, out: &[f32], rng: &mut Rng) -> (Trace, Vec<Vec<f32>>) {
        let ln0 = (SIGMA0 as f32).ln();
        let mut trace = Trace::new();
        let mut xs = vec![];
        for h in [Some(2), None, Some(0), Some(1)] {
            let mut x = vec![9.0; 4];
            match h {
                Some(h) => assert!(heads.draw(h, out, ln0, Some(rng), &mut x, Some(&mut trace))),
                None => heads.no_draw(&mut trace),
            }
            xs.push(x);
        }
        (trace, xs)
    }

    /// `x = μ + σ ε` with `ε` the next standard normal of the same stream,
    /// σ = e^(log σ) held within its range; without noise `x = μ`. The trace
    /// keeps `x`, μ and log σ, `stride` values each (the head's `dim`
    /// first, zeros after), and the head; nothing drawn, zeros and
    /// `NO_SLOT`.
    #[test]
    fn a_draw_is_mu_plus_sigma_epsilon_and_the_trace_keeps_it() {
        let heads = Heads::new(&options(), 8, true);
        let out = outputs();
        let mut rng = Rng::seed_from_u64(5);
        let mut replay = rng.clone();
        let (trace, xs) = trace_of_draws(&heads, &out, &mut rng);
        let mut expected_x = vec![];
        for (head, x) in [(Some((18, 1)), &xs[0]), (None, &xs[1]), (Some((8, 2)), &xs[2]), (Some((12, 3)), &xs[3])] {
            let Some((offset, dim)) = head else {
                assert_eq!(x, &vec![9.0; 4], "no draw writes nothing");
                continue;
            };
            let want: Vec<f64> = (0..dim)
                .map(|i| {
                    let sigma = ls_of(out[offset + dim + i] as f64).exp();
                    out[offset + i] as f64 + sigma * standard_normal(&mut replay) as f64
                })
                .collect();
            for i in 0..dim {
                assert!((x[i] as f64 - want[i]).abs() < 1e-5, "x[{i}] = {}, want {}", x[i], want[i]);
            }
            assert!(x[dim..].iter().all(|&v| v == 9.0), "only the head's dim is written");
            expected_x.push(want);
        }
        let ls = |z: f32| ls_of(z as f64) as f32;
        let mut want = vec![xs[0][0], 0.0, 0.0, -0.4, 0.0, 0.0, ls(0.6), 0.0, 0.0];
        want.extend([0.0; 9]);
        want.extend([xs[2][0], xs[2][1], 0.0, 0.3, -0.6, 0.0, ls(0.2), -7.0, 0.0]);
        want.extend([xs[3][0], xs[3][1], xs[3][2], 0.1, 0.7, -0.2, ls(-0.5), ls(0.4), 1.0]);
        assert_eq!(trace.gaussian.len(), want.len());
        for (k, (a, b)) in trace.gaussian.iter().zip(&want).enumerate() {
            assert!((a - b).abs() < 1e-6, "gaussian[{k}] = {a}, want {b}");
        }
        assert_eq!(trace.gaussian_head, vec![2, NO_SLOT, 0, 1]);

        // Without noise, the mean.
        let mut x = vec![9.0; 4];
        assert!(heads.draw(1, &out, 0.0, None, &mut x, None));
        assert_eq!(x, vec![0.1, 0.7, -0.2, 9.0]);
        // A draw that is not finite says so.
        let mut bad = out.clone();
        bad[13] = f32::INFINITY;
        assert!(!heads.draw(1, &bad, 0.0, None, &mut x, None));
        bad[13] = f32::NAN;
        assert!(!heads.draw(1, &bad, 0.0, Some(&mut rng), &mut x, None));

        // Without heads, a decision keeps nothing.
        let mut t = Trace::new();
        Heads::default().no_draw(&mut t);
        assert!(t.gaussian.is_empty() && t.gaussian_head.is_empty());
    }

    /// The gradient with respect to the outputs of `g log N(x; μ, σ)`, x
    /// the kept draw, μ the head's means and log σ = clip(ln σ₀ + z),
    /// against central differences of that definition (0 for a z whose log
    /// σ is held); the other heads' outputs 0, the masks' untouched; the
    /// entropy `Σ_i log σ_i + ½ ln(2πe)`.
    #[test]
    fn the_gradient_is_that_of_the_log_density_at_the_draw() {
        let heads = Heads::new(&options(), 8, true);
        let out = outputs();
        let mut rng = Rng::seed_from_u64(8);
        let (trace, xs) = trace_of_draws(&heads, &out, &mut rng);
        let g = -1.3f64;
        let log_density = |x: &[f32], outs: &[f64], offset: usize, dim: usize| -> f64 {
            (0..dim)
                .map(|i| {
                    let (mu, ls) = (outs[offset + i], ls_of(outs[offset + dim + i]));
                    let u = x[i] as f64 - mu;
                    -u * u / (2.0 * (2.0 * ls).exp()) - ls - 0.5 * std::f64::consts::TAU.ln()
                })
                .sum()
        };
        let h_normal = 0.5 * (std::f64::consts::TAU * std::f64::consts::E).ln();
        for (slot, head) in [(0, Some((18, 1))), (1, None), (2, Some((8, 2))), (3, Some((12, 3)))] {
            let mut dout = vec![7.0f32; 20];
            let entropy = heads.gradient(&trace, slot, g as f32, &mut dout);
            assert!(dout[..8].iter().all(|&d| d == 7.0), "the masks' gradient is not the heads'");
            let Some((offset, dim)) = head else {
                assert_eq!(entropy, 0.0);
                assert!(dout[8..].iter().all(|&d| d == 0.0), "nothing drawn: zeros");
                continue;
            };
            let outs: Vec<f64> = out.iter().map(|&v| v as f64).collect();
            for k in 8..20 {
                let want = if (offset..offset + 2 * dim).contains(&k) {
                    let step = 1e-4;
                    let (mut plus, mut minus) = (outs.clone(), outs.clone());
                    plus[k] += step;
                    minus[k] -= step;
                    g * (log_density(&xs[slot], &plus, offset, dim) - log_density(&xs[slot], &minus, offset, dim))
                        / (2.0 * step)
                } else {
                    0.0
                };
                let d = dout[k] as f64;
                assert!((d - want).abs() < 1e-3 * (1.0 + want.abs()), "slot {slot}, output {k}: {d}, want {want}");
            }
            let want: f64 = (0..dim).map(|i| ls_of(outs[offset + dim + i]) + h_normal).sum();
            assert!((entropy as f64 - want).abs() < 1e-5, "slot {slot}: entropy {entropy}, want {want}");
        }
        // Without heads: nothing drawn, no gradient.
        let mut dout = vec![7.0f32; 3];
        assert_eq!(Heads::default().gradient(&Trace::new(), 0, 1.0, &mut dout), 0.0);
        assert_eq!(dout, vec![7.0; 3]);
        assert!(Heads::default().drawn(&Trace::new(), 0).is_none());
    }

    /// Refreshing a slot overwrites its μ and log σ by those of the new
    /// outputs and keeps `x`; a slot that drew nothing, or heads without
    /// any, are left alone.
    #[test]
    fn refresh_takes_the_new_mean_and_log_sigma_and_keeps_the_draw() {
        let heads = Heads::new(&options(), 8, true);
        let out = outputs();
        let mut rng = Rng::seed_from_u64(2);
        let (mut trace, _) = trace_of_draws(&heads, &out, &mut rng);
        let new: Vec<f32> = (0..20).map(|k| 0.05 * k as f32 - 0.3).collect();
        let ls = |z: f32| ls_of(z as f64) as f32;
        let before = trace.gaussian.clone();
        heads.refresh(&mut trace, 1, &new, (SIGMA0 as f32).ln());
        assert_eq!(trace.gaussian, before, "slot 1 drew nothing");
        for slot in [3, 0, 2] {
            heads.refresh(&mut trace, slot, &new, (SIGMA0 as f32).ln());
        }
        let mut want = before.clone();
        // Slot 0, p1's head at 18: μ = new[18], z = new[19].
        want[3] = new[18];
        want[6] = ls(new[19]);
        // Slot 2, the action head at 8.
        want[18 + 3..18 + 5].copy_from_slice(&new[8..10]);
        want[18 + 6] = ls(new[10]);
        want[18 + 7] = ls(new[11]);
        // Slot 3, p3's head at 12.
        want[27 + 3..27 + 6].copy_from_slice(&new[12..15]);
        for i in 0..3 {
            want[27 + 6 + i] = ls(new[15 + i]);
        }
        for (k, (a, b)) in trace.gaussian.iter().zip(&want).enumerate() {
            assert!((a - b).abs() < 1e-6, "gaussian[{k}] = {a}, want {b}");
        }
        // Heads without any: a discrete learner's trace keeps no draw.
        let mut empty = Trace::new();
        Heads::default().refresh(&mut empty, 0, &new, 0.0);
        assert!(empty.gaussian.is_empty());
    }
}
