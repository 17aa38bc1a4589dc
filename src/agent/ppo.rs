//! PPO over options (Schulman et al. 2017), on the same joint network, the
//! same OOI masks and the same trace as the paper's learner, so that OOIs
//! mean the same thing under both rules. Top to bottom:
//!
//! 1. **Rollout.** Whole episodes are run through the hierarchy until the
//!    trace holds at least `rollout` decisions; every sampled decision keeps
//!    its masked sigmoids `ŷ = σ(z) ∘ mask` from acting, so its old
//!    probability `π_old(k) = ŷ_k / Σ ŷ` (normalised per decision).
//! 2. **Advantages.** GAE(λ) over each episode's decisions, from the value
//!    network `V(x, ω)` before the update: `δ_e = r_e + d_e V_{e+1} − V_e`,
//!    `A_e = δ_e + d_e λ_e A_{e+1}`, 0 past the episode's end (an episode
//!    cut at `max_steps` is taken as ended, as the paper's returns do).
//!    `d_e` is the entry's discount (γ per primitive step it holds, 1 for a
//!    top-level choice). A top-level choice holds no primitive step when its
//!    option's first step follows it in the trace: it is not a time step, so
//!    `λ_e = 1` there (its advantage is `V_{e+1} − V_e + A_{e+1}`), λ
//!    elsewhere. The value targets are `A_e + V_e`.
//! 3. **Epochs.** `epochs` passes over the rollout in shuffled minibatches of
//!    `minibatch` decisions (an LSTM: whole episodes, from the zero state,
//!    grouped until they hold `minibatch` decisions). In each minibatch the
//!    sampled decisions' advantages are normalised (mean 0, std 1, as
//!    Stable-Baselines3 does), then one Adam step on each network over
//!    `L = −mean min(ρ A, clip(ρ, 1 ± ε) A) − c_H mean H(π) + c_V mean (V − R)²`
//!    with `ρ = π(k) / π_old(k)`, the gradients of both networks scaled
//!    together to `max_grad_norm` at most. Decisions taken without sampling
//!    (fixed steps, a fixed top level) train only the value network.
//!
//! Gradients through `π_j = ŷ_j / S`: `∂ log π_k / ∂z_j = (δ_jk − π_j)(1 − ŷ_j)`
//! and `∂H / ∂z_j = −π_j (1 − ŷ_j)(log π_j + H)` over the allowed `j`, zero
//! where masked. An output whose sigmoid was 0 while acting (masked, or
//! underflowed: it could not be sampled) stays masked in the update.

use super::gaussian::{log_sigma, Head, GAUSSIAN_ENTROPY};
use super::trace::NO_SLOT;
use super::{LearnError, Learner, RewardScaling, UpdateStats};
use crate::nn::{dot, sigmoid};
use crate::options::Choice;
use crate::Rng;
use rand::seq::SliceRandom;

impl Learner {
    /// After an episode: an update once the rollout holds `rollout`
    /// decisions.
    pub(super) fn ppo_after_episode(&mut self, rng: &mut Rng) -> Result<(), LearnError> {
        if !self.learns {
            self.forget_batch();
        } else if self.trace.len() >= self.config.ppo().rollout {
            self.ppo_update(rng)?;
        }
        Ok(())
    }

    /// GAE(λ) advantages and value targets of every decision of the rollout,
    /// from the value network's current outputs.
    pub(super) fn gae(&mut self, advantages: &mut [f32], targets: &mut [f32]) {
        let lambda = self.config.ppo().gae_lambda;
        let values = targets;
        self.critic.evaluate(&self.trace, &mut |e, v| values[e] = v[0]);
        let t = &self.trace;
        let is_option =
            |e: usize| matches!(self.hierarchy.options().output(t.chosen[e] as usize).choice, Choice::Option(_));
        for range in t.episodes() {
            let (mut next_value, mut next_advantage) = (0.0f32, 0.0f32);
            let end = range.end;
            for e in range.rev() {
                let d = t.discount[e];
                let delta = t.reward[e] + d * next_value - values[e];
                let holds_no_step = is_option(e) && e + 1 < end && !is_option(e + 1);
                let l = if holds_no_step { 1.0 } else { lambda };
                next_advantage = delta + d * l * next_advantage;
                next_value = values[e];
                advantages[e] = next_advantage;
            }
        }
        for (v, a) in values.iter_mut().zip(advantages.iter()) {
            *v += *a;
        }
    }

    /// `reward_scaling = "returns"`: the rollout's returns join the running
    /// statistic, then its rewards are divided by the returns' std.
    fn scale_rewards(&mut self) {
        let t = &mut self.trace;
        for range in t.episodes() {
            let mut g = 0.0f32;
            for e in range.rev() {
                g = t.reward[e] + t.discount[e] * g;
                self.returns.push(g);
            }
        }
        let f = self.returns.inverse_std();
        t.reward.iter_mut().for_each(|r| *r *= f);
    }

    /// The minibatches of one epoch, shuffled: single decisions, or whole
    /// episodes for a recurrent network.
    fn minibatches(&self, whole_episodes: bool, rng: &mut Rng) -> Vec<Vec<u32>> {
        let size = self.config.ppo().minibatch;
        if whole_episodes {
            let mut episodes: Vec<_> = self.trace.episodes().collect();
            episodes.shuffle(rng);
            let mut batches = vec![];
            let mut batch: Vec<u32> = vec![];
            for range in episodes {
                batch.extend(range.start as u32..range.end as u32);
                if batch.len() >= size {
                    batches.push(std::mem::take(&mut batch));
                }
            }
            if !batch.is_empty() {
                batches.push(batch);
            }
            batches
        } else {
            let mut order: Vec<u32> = (0..self.trace.len() as u32).collect();
            order.shuffle(rng);
            order.chunks(size).map(|c| c.to_vec()).collect()
        }
    }

    /// One PPO update on the rollout, then clears it.
    fn ppo_update(&mut self, rng: &mut Rng) -> Result<(), LearnError> {
        let p = self.config.ppo();
        let n = self.trace.len();
        let m = self.mask.len();
        let heads = self.heads.clone();
        let ln_sigma0 = self.config.gaussian_sigma().ln();
        if self.config.reward_scaling == Some(RewardScaling::Returns) {
            self.scale_rewards();
        }
        let (mut advantages, mut targets) = (vec![0.0f32; n], vec![0.0f32; n]);
        self.gae(&mut advantages, &mut targets);
        let mut stats = UpdateStats { decisions: n, ..Default::default() };
        let t = &self.trace;
        for e in (0..n).filter(|&e| t.slot[e] != NO_SLOT) {
            stats.learned += 1;
            stats.mean_advantage += advantages[e];
            stats.mean_abs_advantage += advantages[e].abs();
        }
        // The value network's error before the update: V − (A + V) = −A.
        let sq: f64 = advantages.iter().map(|&a| (a as f64).powi(2)).sum();
        stats.critic_loss = (sq / n as f64) as f32;
        if stats.learned > 0 {
            stats.mean_advantage /= stats.learned as f32;
            stats.mean_abs_advantage /= stats.learned as f32;
        }
        let whole_episodes =
            self.config.network == super::Network::Lstm && self.config.lstm_input == super::LstmInput::Recurrent;
        let mut normalised = vec![0.0f32; n];
        // The bonus' weight at this update (`entropy_episodes`: falling).
        let entropy_weight = p.entropy_at(self.episodes);
        let (mut clipped, mut kl, mut entropy, mut counted) = (0usize, 0.0f64, 0.0f64, 0usize);
        for _ in 0..p.epochs {
            for batch in self.minibatches(whole_episodes, rng) {
                let t = &self.trace;
                let n_sampled = normalise(t, &batch, &advantages, &mut normalised);
                let (c_pi, c_h) = (1.0 / n_sampled.max(1) as f32, entropy_weight / n_sampled.max(1) as f32);
                self.actor.train_entries(t, &batch, &mut |e, z, dout| {
                    dout.fill(0.0);
                    let slot = t.slot[e];
                    if slot == NO_SLOT {
                        return;
                    }
                    let (s, k) = (slot as usize, t.chosen[e] as usize);
                    let old = &t.yhat[s * m..(s + 1) * m];
                    let surrogate = Surrogate { clip: p.clip, c_pi, c_h };
                    let d = match heads.drawn(t, s) {
                        Some((head, drawn)) => {
                            let drawn = Drawn { head, values: drawn, stride: heads.stride };
                            surrogate.gradient_gaussian(z, old, k, drawn, ln_sigma0, normalised[e], dout)
                        }
                        None => surrogate.gradient(z, old, k, normalised[e], dout),
                    };
                    clipped += d.clipped as usize;
                    kl += (d.ratio - 1.0 - d.ratio.ln()) as f64;
                    entropy += d.entropy as f64;
                    counted += 1;
                });
                let c_v = p.value_coef * 2.0 / batch.len() as f32;
                self.critic.train_entries(t, &batch, &mut |e, v, dv| dv[0] = c_v * (v[0] - targets[e]));
                let (ga, gc) = (self.actor.grads(), self.critic.grads());
                let norm = (dot(ga, ga) + dot(gc, gc)).sqrt();
                if !norm.is_finite() {
                    self.actor.zero_grad();
                    self.critic.zero_grad();
                    return Err(LearnError::NonFinite { episode: self.episodes, what: "the PPO gradient" });
                }
                stats.actor_grad_norm = dot(ga, ga).sqrt();
                if norm > p.max_grad_norm {
                    let s = p.max_grad_norm / (norm + 1e-6);
                    self.actor.scale_grads(s);
                    self.critic.scale_grads(s);
                }
                if n_sampled > 0 {
                    self.actor.adam_step(&mut self.actor_adam);
                } else {
                    self.actor.zero_grad();
                }
                self.critic.adam_step(&mut self.critic_adam);
            }
        }
        if !self.actor.params().iter().chain(self.critic.params()).all(|w| w.is_finite()) {
            return Err(LearnError::NonFinite { episode: self.episodes, what: "the networks' weights" });
        }
        if counted > 0 {
            stats.entropy = (entropy / counted as f64) as f32;
            stats.clip_fraction = clipped as f32 / counted as f32;
            stats.approx_kl = (kl / counted as f64) as f32;
        }
        self.last_update = stats;
        self.forget_batch();
        Ok(())
    }
}

/// The advantages of the sampled decisions of `batch`, normalised to mean 0
/// and standard deviation 1 over them (left as they are for one); returns
/// how many there are.
fn normalise(t: &super::trace::Trace, batch: &[u32], advantages: &[f32], out: &mut [f32]) -> usize {
    let sampled = || batch.iter().map(|&e| e as usize).filter(|&e| t.slot[e] != NO_SLOT);
    let n = sampled().count();
    if n == 0 {
        return 0;
    }
    let mean = sampled().map(|e| advantages[e] as f64).sum::<f64>() / n as f64;
    let (mean, std) = if n > 1 {
        let var = sampled().map(|e| (advantages[e] as f64 - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (mean, var.sqrt())
    } else {
        (0.0, 1.0 - 1e-8)
    };
    for e in sampled() {
        out[e] = ((advantages[e] as f64 - mean) / (std + 1e-8)) as f32;
    }
    n
}

/// PPO's loss at one sampled decision, `−c_π min(ρ A, clip(ρ, 1 ± ε) A) − c_H H(π)`,
/// as a function of the actor's outputs `z`.
#[derive(Clone, Copy, Debug)]
struct Surrogate {
    clip: f32,
    /// The surrogate's weight: 1 / (sampled decisions in the minibatch).
    c_pi: f32,
    /// The entropy bonus' weight over the same count.
    c_h: f32,
}

/// What [`Surrogate::gradient`] saw.
#[derive(Clone, Copy, Debug)]
struct SurrogateStep {
    ratio: f32,
    clipped: bool,
    entropy: f32,
}

impl Surrogate {
    /// Writes `∂loss/∂z` to `dout` for output `k` taken with advantage `a`,
    /// where `old` are the masked sigmoids it was sampled from.
    fn gradient(&self, z: &[f32], old: &[f32], k: usize, a: f32, dout: &mut [f32]) -> SurrogateStep {
        let old_pk = old[k] / old.iter().sum::<f32>();
        let mut sum = 0.0f32;
        for (d, (&z, &o)) in dout.iter_mut().zip(z.iter().zip(old)) {
            // ŷ_j, kept in dout until the gradient overwrites it.
            *d = if o > 0.0 { sigmoid(z) } else { 0.0 };
            sum += *d;
        }
        let mut h = 0.0f32;
        for &y in dout.iter() {
            if y > 0.0 {
                let p = y / sum;
                h -= p * p.ln();
            }
        }
        let ratio = dout[k] / sum / old_pk;
        let clipped = (a > 0.0 && ratio > 1.0 + self.clip) || (a < 0.0 && ratio < 1.0 - self.clip);
        // ∂loss/∂ log π_k of the surrogate.
        let g = if clipped { 0.0 } else { -a * ratio * self.c_pi };
        for (j, d) in dout.iter_mut().enumerate() {
            let y = *d;
            if y > 0.0 {
                let p = y / sum;
                let delta = if j == k { 1.0 } else { 0.0 };
                *d = (1.0 - y) * (g * (delta - p) + self.c_h * p * (p.ln() + h));
            }
        }
        SurrogateStep { ratio, clipped, entropy: h }
    }

    /// As [`Surrogate::gradient`], at a decision that also drew `x` from a
    /// Gaussian head ([`Drawn`]: its outputs in `z` past `old`'s, `dim`
    /// means then `dim` log σ as [`log_sigma`] reads them, and the draw kept
    /// from acting). The ratio is the joint one,
    /// `π(k) N(x; μ, σ) / (π_old(k) N(x; μ_old, σ_old))`; the entropy is the
    /// discrete one plus the Gaussian's, `Σ_i (log σ_i + ½ ln 2πe)`. `dout`
    /// must be zero past the mask's outputs: only the head's are written.
    #[allow(clippy::too_many_arguments)]
    fn gradient_gaussian(
        &self,
        z: &[f32],
        old: &[f32],
        k: usize,
        drawn: Drawn,
        ln_sigma0: f32,
        a: f32,
        dout: &mut [f32],
    ) -> SurrogateStep {
        let m = old.len();
        let (Head { offset, dim }, v, s) = (drawn.head, drawn.values, drawn.stride);
        let old_pk = old[k] / old.iter().sum::<f32>();
        let mut sum = 0.0f32;
        for (dj, (&zj, &o)) in dout[..m].iter_mut().zip(z.iter().zip(old)) {
            *dj = if o > 0.0 { sigmoid(zj) } else { 0.0 };
            sum += *dj;
        }
        let mut h = 0.0f32;
        for &y in &dout[..m] {
            if y > 0.0 {
                let p = y / sum;
                h -= p * p.ln();
            }
        }
        let mut log_ratio = (dout[k] / sum / old_pk).ln();
        let mut h_gaussian = 0.0f32;
        for i in 0..dim {
            let (x, mu_old, ls_old) = (v[i], v[s + i], v[2 * s + i]);
            let mu = z[offset + i];
            let (ls, _) = log_sigma(z[offset + dim + i], ln_sigma0);
            let (u, u_old) = (x - mu, x - mu_old);
            log_ratio += -0.5 * u * u * (-2.0 * ls).exp() - ls + 0.5 * u_old * u_old * (-2.0 * ls_old).exp() + ls_old;
            h_gaussian += ls + GAUSSIAN_ENTROPY;
        }
        let ratio = log_ratio.exp();
        let clipped = (a > 0.0 && ratio > 1.0 + self.clip) || (a < 0.0 && ratio < 1.0 - self.clip);
        // ∂loss/∂ log π(k, x) of the surrogate.
        let g = if clipped { 0.0 } else { -a * ratio * self.c_pi };
        for (j, dj) in dout[..m].iter_mut().enumerate() {
            let y = *dj;
            if y > 0.0 {
                let p = y / sum;
                let delta = if j == k { 1.0 } else { 0.0 };
                *dj = (1.0 - y) * (g * (delta - p) + self.c_h * p * (p.ln() + h));
            }
        }
        for i in 0..dim {
            let mu = z[offset + i];
            let (ls, inside) = log_sigma(z[offset + dim + i], ln_sigma0);
            let inv_var = (-2.0 * ls).exp();
            let u = v[i] - mu;
            dout[offset + i] = g * u * inv_var;
            // −c_H ∂H/∂ log σ_i = −c_H.
            dout[offset + dim + i] = if inside { g * (u * u * inv_var - 1.0) - self.c_h } else { 0.0 };
        }
        SurrogateStep { ratio, clipped, entropy: h + h_gaussian }
    }
}

/// A decision's Gaussian draw as the trace keeps it: its head, and `x`, μ,
/// log σ (`stride` values each).
#[derive(Clone, Copy, Debug)]
struct Drawn<'a> {
    head: Head,
    values: &'a [f32],
    stride: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng as _, SeedableRng};

    /// The loss of [`Surrogate`] from its definition, in f64.
    fn loss(s: Surrogate, z: &[f64], old: &[f32], k: usize, a: f64) -> f64 {
        let yhat: Vec<f64> =
            z.iter().zip(old).map(|(&z, &o)| if o > 0.0 { 1.0 / (1.0 + (-z).exp()) } else { 0.0 }).collect();
        let sum: f64 = yhat.iter().sum();
        let p: Vec<f64> = yhat.iter().map(|y| y / sum).collect();
        let old_sum: f64 = old.iter().map(|&o| o as f64).sum();
        let ratio = p[k] / (old[k] as f64 / old_sum);
        let eps = s.clip as f64;
        let surrogate = (ratio * a).min(ratio.clamp(1.0 - eps, 1.0 + eps) * a);
        let h: f64 = -p.iter().filter(|&&p| p > 0.0).map(|p| p * p.ln()).sum::<f64>();
        -(s.c_pi as f64) * surrogate - s.c_h as f64 * h
    }

    /// [`Surrogate::gradient_gaussian`]'s loss from its definition, in f64:
    /// the joint ratio `π(k) N(x; μ, σ) / (π_old(k) N(x; μ_old, σ_old))`, the
    /// entropy of the discrete part plus the Gaussian's.
    fn loss_gaussian(s: Surrogate, z: &[f64], old: &[f32], k: usize, drawn: &[f32], ln_sigma0: f64, a: f64) -> f64 {
        let (m, d) = (old.len(), drawn.len() / 3);
        let yhat: Vec<f64> = (0..m).map(|j| if old[j] > 0.0 { 1.0 / (1.0 + (-z[j]).exp()) } else { 0.0 }).collect();
        let sum: f64 = yhat.iter().sum();
        let p: Vec<f64> = yhat.iter().map(|y| y / sum).collect();
        let old_sum: f64 = old.iter().map(|&o| o as f64).sum();
        let log_n = |x: f64, mu: f64, ls: f64| -0.5 * ((x - mu) / ls.exp()).powi(2) - ls;
        let mut log_ratio = (p[k] / (old[k] as f64 / old_sum)).ln();
        let mut h: f64 = -p.iter().filter(|&&p| p > 0.0).map(|p| p * p.ln()).sum::<f64>();
        for i in 0..d {
            let (x, mu_old, ls_old) = (drawn[i] as f64, drawn[d + i] as f64, drawn[2 * d + i] as f64);
            let ls = ln_sigma0 + z[m + d + i];
            log_ratio += log_n(x, z[m + i], ls) - log_n(x, mu_old, ls_old);
            h += ls + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln();
        }
        let ratio = log_ratio.exp();
        let eps = s.clip as f64;
        let surrogate = (ratio * a).min(ratio.clamp(1.0 - eps, 1.0 + eps) * a);
        -(s.c_pi as f64) * surrogate - s.c_h as f64 * h
    }

    /// The joint gradient of a decision with a Gaussian part (two action
    /// entries) against central differences of its loss, inside and
    /// outside the clipping range, for both signs of the advantage; the
    /// discrete part with a masked output.
    #[test]
    fn gaussian_surrogate_gradient_matches_finite_differences() {
        let mut rng = Rng::seed_from_u64(6);
        let s = Surrogate { clip: 0.2, c_pi: 0.25, c_h: 0.01 };
        let (m, d, ln_sigma0) = (4, 2, 0.5f32.ln());
        let (mut inside, mut outside) = (0, 0);
        for case in 0..200 {
            let old: Vec<f32> = (0..m).map(|j| if j == 1 { 0.0 } else { rng.random_range(0.05..0.95f32) }).collect();
            let k = [0, 2, 3][case % 3];
            let mut z: Vec<f32> = old
                .iter()
                .map(|&o| if o > 0.0 { (o / (1.0 - o)).ln() } else { 0.0 } + rng.random_range(-0.3..0.3f32))
                .collect();
            // The head: means near the old ones, log σ near ln σ₀ (inside its bounds).
            let mu_old: Vec<f32> = (0..d).map(|_| rng.random_range(-0.5..0.5f32)).collect();
            let ls_old: Vec<f32> = (0..d).map(|_| ln_sigma0 + rng.random_range(-0.3..0.3f32)).collect();
            let x: Vec<f32> = (0..d).map(|i| mu_old[i] + ls_old[i].exp() * rng.random_range(-1.5..1.5f32)).collect();
            z.extend((0..d).map(|i| mu_old[i] + rng.random_range(-0.2..0.2f32)));
            z.extend((0..d).map(|i| ls_old[i] - ln_sigma0 + rng.random_range(-0.2..0.2f32)));
            let drawn: Vec<f32> = x.iter().chain(&mu_old).chain(&ls_old).copied().collect();
            let a = if case % 2 == 0 { 1.3 } else { -0.7 };
            let mut dout = vec![0.0; m + 2 * d];
            let head = Drawn { head: Head { offset: m, dim: d }, values: &drawn, stride: d };
            let step = s.gradient_gaussian(&z, &old, k, head, ln_sigma0, a, &mut dout);
            if step.clipped {
                outside += 1;
            } else {
                inside += 1;
            }
            assert_eq!(dout[1], 0.0, "a masked output has no gradient");
            // The entropy it reports: the discrete part's, and each
            // Gaussian's log σ + ½ ln(2πe).
            let y: Vec<f64> = (0..m).map(|j| if old[j] > 0.0 { sigmoid(z[j]) as f64 } else { 0.0 }).collect();
            let sum: f64 = y.iter().sum();
            let h: f64 = -y.iter().filter(|&&y| y > 0.0).map(|y| y / sum * (y / sum).ln()).sum::<f64>()
                + (0..d)
                    .map(|i| {
                        (ln_sigma0 + z[m + d + i]) as f64
                            + 0.5 * (2.0 * std::f64::consts::PI * std::f64::consts::E).ln()
                    })
                    .sum::<f64>();
            assert!((step.entropy as f64 - h).abs() < 1e-5, "case {case}: entropy {} against {h}", step.entropy);
            let r = step.ratio as f64;
            if (r - 1.2).abs() < 1e-3 || (r - 0.8).abs() < 1e-3 {
                continue;
            }
            let z64: Vec<f64> = z.iter().map(|&v| v as f64).collect();
            for j in 0..m + 2 * d {
                let h = 1e-5;
                let (mut up, mut down) = (z64.clone(), z64.clone());
                up[j] += h;
                down[j] -= h;
                let f = |z: &[f64]| loss_gaussian(s, z, &old, k, &drawn, ln_sigma0 as f64, a as f64);
                let numeric = (f(&up) - f(&down)) / (2.0 * h);
                assert!(
                    (dout[j] as f64 - numeric).abs() < 1e-4 + 1e-3 * numeric.abs(),
                    "case {case}, output {j}: {} against {numeric}",
                    dout[j]
                );
            }
        }
        assert!(inside > 20 && outside > 20, "both regions checked: {inside} inside, {outside} clipped");
    }

    /// The gradient against central differences of the loss, inside and
    /// outside the clipping range, with masked outputs, for both signs of
    /// the advantage.
    #[test]
    fn surrogate_gradient_matches_finite_differences() {
        let mut rng = Rng::seed_from_u64(5);
        let s = Surrogate { clip: 0.2, c_pi: 0.25, c_h: 0.01 };
        let (mut inside, mut outside) = (0, 0);
        for case in 0..200 {
            let m = 6;
            let old: Vec<f32> = (0..m).map(|j| if j == 2 { 0.0 } else { rng.random_range(0.05..0.95f32) }).collect();
            let k = [0, 1, 3, 4, 5][case % 5];
            let z: Vec<f32> = old
                .iter()
                .map(|&o| if o > 0.0 { (o / (1.0 - o)).ln() } else { 0.0 } + rng.random_range(-0.6..0.6f32))
                .collect();
            let a = if case % 2 == 0 { 1.3 } else { -0.7 };
            let mut dout = vec![0.0; m];
            let step = s.gradient(&z, &old, k, a, &mut dout);
            if step.clipped {
                outside += 1;
            } else {
                inside += 1;
            }
            assert_eq!(dout[2], 0.0, "a masked output has no gradient");
            let z64: Vec<f64> = z.iter().map(|&v| v as f64).collect();
            for j in 0..m {
                let h = 1e-5;
                let (mut up, mut down) = (z64.clone(), z64.clone());
                up[j] += h;
                down[j] -= h;
                let numeric = (loss(s, &up, &old, k, a as f64) - loss(s, &down, &old, k, a as f64)) / (2.0 * h);
                // Skip the kink of the clipping, where the derivative jumps.
                let r = step.ratio as f64;
                if (r - 1.2).abs() < 1e-3 || (r - 0.8).abs() < 1e-3 {
                    continue;
                }
                assert!(
                    (dout[j] as f64 - numeric).abs() < 1e-4 + 1e-3 * numeric.abs(),
                    "case {case}, output {j}: {} against {numeric}",
                    dout[j]
                );
            }
        }
        assert!(inside > 20 && outside > 20, "both regions checked: {inside} inside, {outside} clipped");
    }

    /// The advantages of a batch's sampled decisions, by hand: 1, 2 and 6
    /// (mean 3, sample variance (4 + 1 + 9) / 2 = 7) become (a − 3) / √7;
    /// a decision not sampled is left alone; one sampled decision keeps its
    /// advantage; none, nothing.
    #[test]
    fn advantages_are_normalised_over_the_sampled_decisions_by_hand() {
        let t = super::super::trace::Trace { slot: vec![0, NO_SLOT, 1, 2], ..Default::default() };
        let advantages = [1.0, 5.0, 2.0, 6.0];
        let mut out = [9.0; 4];
        assert_eq!(normalise(&t, &[0, 1, 2, 3], &advantages, &mut out), 3);
        let s7 = 7.0f32.sqrt();
        let want = [-2.0 / s7, 9.0, -1.0 / s7, 3.0 / s7];
        for (o, w) in out.iter().zip(want) {
            assert!((o - w).abs() < 1e-6, "{out:?} against {want:?}");
        }
        let mut out = [9.0; 4];
        assert_eq!(normalise(&t, &[3, 1], &advantages, &mut out), 1);
        assert_eq!(out, [9.0, 9.0, 9.0, 6.0]);
        assert_eq!(normalise(&t, &[1], &advantages, &mut out), 0);
        assert_eq!(out, [9.0, 9.0, 9.0, 6.0]);
    }

    /// A learner of one fixed one-step option over one action, PPO with
    /// `rollout` and `minibatch`.
    fn ppo_learner(rollout: usize, minibatch: usize) -> Learner {
        ppo_learner_with(rollout, minibatch, super::super::SingleOption::Train)
    }

    fn ppo_learner_with(rollout: usize, minibatch: usize, single_option: super::super::SingleOption) -> Learner {
        use crate::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
        let o = OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
        let set = OptionSet::new(1, vec![o], vec![InitiationSet::everywhere(1)]).unwrap();
        let config = super::super::LearnerConfig {
            algorithm: super::super::Algorithm::Ppo,
            rollout: Some(rollout),
            minibatch: Some(minibatch),
            single_option,
            ..Default::default()
        };
        let mut l = Learner::new(set, 1, config, &mut Rng::seed_from_u64(0));
        // One option: nothing to learn, but the trace is kept and updated.
        l.learns = true;
        l
    }

    /// An epoch's minibatches cover the rollout once: shuffled decisions
    /// in chunks of `minibatch` (the last what is left), or, for a
    /// recurrent network, whole episodes, a batch closed as soon as it holds
    /// `minibatch` decisions.
    #[test]
    fn minibatches_cover_the_rollout_once() {
        let mut l = ppo_learner(100, 4);
        l.trace.chosen = vec![0; 10];
        l.trace.episode_start = vec![0, 3, 4, 8];
        let episodes = [0..3, 3..4, 4..8, 8..10];
        let mut rng = Rng::seed_from_u64(1);
        let mut orders = std::collections::HashSet::new();
        for _ in 0..20 {
            let batches = l.minibatches(false, &mut rng);
            assert_eq!(batches.iter().map(Vec::len).collect::<Vec<_>>(), [4, 4, 2]);
            let mut all: Vec<u32> = batches.concat();
            orders.insert(all.clone());
            all.sort_unstable();
            assert_eq!(all, (0..10).collect::<Vec<u32>>());

            let batches = l.minibatches(true, &mut rng);
            let mut all: Vec<u32> = batches.concat();
            all.sort_unstable();
            assert_eq!(all, (0..10).collect::<Vec<u32>>(), "{batches:?}");
            for (b, batch) in batches.iter().enumerate() {
                // Whole episodes, in some order.
                let mut rest = &batch[..];
                let mut last = 0;
                while let Some(&first) = rest.first() {
                    let r = episodes.iter().find(|r| r.start == first as usize).expect("an episode's start");
                    assert_eq!(&rest[..r.len()], &(r.start as u32..r.end as u32).collect::<Vec<_>>()[..]);
                    last = r.len();
                    rest = &rest[r.len()..];
                }
                if b + 1 < batches.len() {
                    assert!(batch.len() >= 4 && batch.len() - last < 4, "closed at 4: {batches:?}");
                }
            }
        }
        assert!(orders.len() > 1, "shuffled");
    }

    /// `reward_scaling = "returns"`: every return of the rollout,
    /// `G_e = r_e + d_e G_{e+1}` within its episode, joins the statistic, then the
    /// rewards are divided by its standard deviation. By hand: rewards 1, 2
    /// then 3, discounts 0.5: returns 2, 2 and 3, sample variance 1/3, so
    /// every reward is multiplied by √3.
    #[test]
    fn rewards_are_scaled_by_the_std_of_the_returns() {
        let mut l = ppo_learner(100, 4);
        l.trace.chosen = vec![0; 3];
        l.trace.reward = vec![1.0, 2.0, 3.0];
        l.trace.discount = vec![0.5; 3];
        l.trace.episode_start = vec![0, 2];
        l.scale_rewards();
        assert_eq!(l.returns.count, 3.0);
        assert!((l.returns.mean - 7.0 / 3.0).abs() < 1e-9);
        let r3 = 3.0f32.sqrt();
        for (r, w) in l.trace.reward.iter().zip([r3, 2.0 * r3, 3.0 * r3]) {
            assert!((r - w).abs() < 1e-5, "{:?}", l.trace.reward);
        }
    }

    /// The update comes once the rollout holds `rollout` decisions, not
    /// before: episodes of 6 decisions (3 steps of a one-step option, each
    /// after its top-level choice) with a rollout of 12.
    #[test]
    fn an_update_comes_when_the_rollout_is_full() {
        use crate::agent::tests::Chain;
        let mut l = ppo_learner(12, 4);
        let mut rng = Rng::seed_from_u64(2);
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        assert_eq!((l.trace.len(), l.last_update().decisions), (6, 0), "6 of 12: no update");
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        assert_eq!((l.trace.len(), l.last_update().decisions), (0, 12), "12 of 12: the update, the rollout emptied");
        assert_eq!(l.last_update().learned, 6, "the top level's choices, sampled under `single_option = \"train\"`");
    }

    /// A PPO learner of two one-step options (fixed policies: the top
    /// level's choice is the one sampled decision) after two episodes of
    /// `Chain` (12 decisions, 6 sampled), before its first update.
    fn two_episodes_of_two_options(config: super::super::LearnerConfig) -> Learner {
        use crate::agent::tests::Chain;
        use crate::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
        let o = |name: &str| OptionDef {
            name: name.into(),
            policy: OptionPolicy::Fixed(vec![0]),
            termination: Termination::Always,
        };
        let set = OptionSet::new(1, vec![o("a"), o("b")], vec![InitiationSet::everywhere(2); 2]).unwrap();
        let mut l = Learner::new(set, 1, config, &mut Rng::seed_from_u64(0));
        let mut rng = Rng::seed_from_u64(5);
        for _ in 0..2 {
            l.run_episode(&mut Chain(0), &mut rng).unwrap();
        }
        l
    }

    /// The update's statistics against their definitions, on two episodes
    /// of `Chain` with two one-step options (the top level's choice
    /// sampled, the options' steps fixed), two epochs of one minibatch:
    /// `learned`, the mean and mean |·| of the advantages over the sampled
    /// decisions, the critic's loss Σ A² / N over all N; the entropy, the
    /// mean `ρ − 1 − ln ρ` and the clipped fraction over both epochs'
    /// sampled decisions (the first at the old policy, ρ = 1; the second at
    /// the actor after one step, taken from the same update run for one
    /// epoch); the actor's gradient norm, the second epoch's, with `c_π =
    /// 1 / n` and `c_H = entropy / n`.
    #[test]
    fn update_statistics_are_their_definitions() {
        let (clip, entropy) = (0.2f32, 0.5f32);
        let config = super::super::LearnerConfig {
            algorithm: super::super::Algorithm::Ppo,
            learning_rate: 0.05,
            rollout: Some(1000),
            minibatch: Some(1000),
            epochs: Some(2),
            clip: Some(clip),
            entropy: Some(entropy),
            max_grad_norm: Some(1e9),
            ..Default::default()
        };
        let mut l = two_episodes_of_two_options(config);
        let mut before = l.clone();
        let mut one_epoch = l.clone();
        one_epoch.config.epochs = Some(1);
        l.ppo_update(&mut Rng::seed_from_u64(9)).unwrap();
        one_epoch.ppo_update(&mut Rng::seed_from_u64(9)).unwrap();
        let stats = l.last_update();

        let n = before.trace.len();
        let (mut adv, mut targets) = (vec![0.0f32; n], vec![0.0f32; n]);
        before.gae(&mut adv, &mut targets);
        let t = &before.trace;
        let sampled: Vec<usize> = (0..n).filter(|&e| t.slot[e] != NO_SLOT).collect();
        assert_eq!((n, sampled.len()), (12, 6), "3 steps an episode, each a sampled choice and a fixed step");
        assert_eq!((stats.decisions, stats.learned), (n, sampled.len()));
        let close = |x: f32, y: f64, what: &str| {
            assert!((x as f64 - y).abs() <= 1e-5 * y.abs().max(1e-3), "{what}: {x} against {y}")
        };
        let k = sampled.len() as f64;
        close(stats.mean_advantage, sampled.iter().map(|&e| adv[e] as f64).sum::<f64>() / k, "mean advantage");
        close(stats.mean_abs_advantage, sampled.iter().map(|&e| adv[e].abs() as f64).sum::<f64>() / k, "mean |A|");
        close(stats.critic_loss, adv.iter().map(|&a| (a as f64).powi(2)).sum::<f64>() / n as f64, "critic loss");

        let m = before.mask.len();
        let old = |e: usize| &t.yhat[t.slot[e] as usize * m..(t.slot[e] as usize + 1) * m];
        let h_old: f64 = sampled
            .iter()
            .map(|&e| {
                let sum: f32 = old(e).iter().sum();
                -old(e).iter().filter(|&&y| y > 0.0).map(|&y| (y / sum) as f64 * ((y / sum) as f64).ln()).sum::<f64>()
            })
            .sum();
        let batch: Vec<u32> = (0..n as u32).collect();
        let mut normalised = vec![0.0f32; n];
        assert_eq!(normalise(t, &batch, &adv, &mut normalised), sampled.len());
        let surrogate = Surrogate { clip, c_pi: 1.0 / k as f32, c_h: entropy / k as f32 };
        let (mut h_new, mut kl, mut clipped) = (0.0f64, 0.0f64, 0usize);
        let actor = &mut one_epoch.actor;
        actor.zero_grad();
        actor.train_entries(t, &batch, &mut |e, z, dout| {
            dout.fill(0.0);
            if t.slot[e] == NO_SLOT {
                return;
            }
            let d = surrogate.gradient(z, old(e), t.chosen[e] as usize, normalised[e], dout);
            h_new += d.entropy as f64;
            kl += d.ratio as f64 - 1.0 - (d.ratio as f64).ln();
            clipped += d.clipped as usize;
        });
        assert!(kl > 1e-4 && clipped > 0, "the first step moved the policy: KL {kl}, {clipped} clipped");
        close(stats.entropy, (h_old + h_new) / (2.0 * k), "entropy");
        close(stats.approx_kl, kl / (2.0 * k), "approximate KL");
        assert_eq!(stats.clip_fraction, clipped as f32 / (2.0 * k) as f32);
        let g = actor.grads();
        close(stats.actor_grad_norm, dot(g, g).sqrt() as f64, "the actor's gradient norm");
    }

    /// The update uses the bonus' weight at the learner's episode count:
    /// after 2 episodes, `entropy_episodes = 2` has brought 0.5 to 0, and
    /// the update is the one without a bonus; `entropy_episodes = 4` (0.25
    /// left) is not.
    #[test]
    fn the_update_takes_the_entropy_weight_at_its_episode() {
        let config = super::super::LearnerConfig {
            algorithm: super::super::Algorithm::Ppo,
            rollout: Some(1000),
            minibatch: Some(1000),
            ..Default::default()
        };
        let l = two_episodes_of_two_options(config);
        assert_eq!(l.episodes, 2);
        let updated = |entropy: f32, entropy_episodes: Option<usize>| {
            let mut l = l.clone();
            (l.config.entropy, l.config.entropy_episodes) = (Some(entropy), entropy_episodes);
            l.ppo_update(&mut Rng::seed_from_u64(9)).unwrap();
            l.actor.params().to_vec()
        };
        let none = updated(0.0, None);
        assert_eq!(updated(0.5, Some(2)), none);
        assert_ne!(updated(0.5, Some(4)), none);
    }

    /// A minibatch without a sampled decision steps the critic, not the
    /// actor (Adam's moments would move it on a zero gradient); a rollout
    /// without one reports 0, not 0 / 0, for the advantages, the entropy,
    /// the KL and the clipping. One option and `single_option = "skip"`:
    /// every decision fixed; with `"train"`, minibatches of one decision,
    /// half of them the top level's sampled choice.
    #[test]
    fn minibatches_without_a_sampled_decision_leave_the_actor() {
        use crate::agent::tests::Chain;
        let mut l = ppo_learner_with(1000, 1, super::super::SingleOption::Skip);
        l.config.epochs = Some(2);
        let mut rng = Rng::seed_from_u64(4);
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        let n = l.trace.len();
        assert!(n > 0 && l.trace.slot.iter().all(|&s| s == NO_SLOT), "{:?}", l.trace.slot);
        l.ppo_update(&mut rng).unwrap();
        let s = l.last_update();
        assert_eq!((s.decisions, s.learned), (n, 0));
        for (x, what) in [(s.mean_advantage, "mean advantage"), (s.mean_abs_advantage, "mean |A|")] {
            assert_eq!(x, 0.0, "{what}");
        }
        assert_eq!((s.entropy, s.approx_kl, s.clip_fraction), (0.0, 0.0, 0.0));
        assert_eq!((l.actor_adam.steps(), l.critic_adam.steps()), (0, 2 * n as i32), "minibatches of one");

        let mut l = ppo_learner(1000, 1);
        l.config.epochs = Some(1);
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        let sampled = l.trace.slot.iter().filter(|&&s| s != NO_SLOT).count() as i32;
        let n = l.trace.len() as i32;
        assert!(0 < sampled && sampled < n, "{:?}", l.trace.slot);
        l.ppo_update(&mut rng).unwrap();
        assert_eq!((l.actor_adam.steps(), l.critic_adam.steps()), (sampled, n));
    }

    /// GAE(λ) where a fixed option's step is folded into the top-level
    /// choice before it (`fixed_steps = "skip"`): every entry is a choice
    /// that holds its step, so λ applies at each, the last of the rollout
    /// included: `A_e = Σ_{l ≥ e} (γλ)^{l−e} δ_l`, `δ_l = r_l + γ V_{l+1} −
    /// V_l`, 0 past the end.
    #[test]
    fn gae_over_folded_steps_applies_lambda_at_every_choice() {
        use crate::agent::tests::Chain;
        let (gamma, lambda) = (0.9f32, 0.8f32);
        let mut l = ppo_learner(1000, 4);
        l.config.gamma = gamma;
        l.config.gae_lambda = Some(lambda);
        l.config.fixed_steps = super::super::FixedSteps::Skip;
        let mut rng = Rng::seed_from_u64(3);
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        assert_eq!(l.trace.len(), 3, "three choices, each step folded into its own");
        assert_eq!(l.trace.discount, [gamma; 3]);
        let mut values = [0.0f32; 3];
        l.critic.evaluate(&l.trace, &mut |e, v| values[e] = v[0]);
        let (mut advantages, mut targets) = (vec![0.0; 3], vec![0.0; 3]);
        l.gae(&mut advantages, &mut targets);
        let value = |e: usize| if e < 3 { values[e] as f64 } else { 0.0 };
        let delta = |e: usize| (e + 1) as f64 + gamma as f64 * value(e + 1) - value(e);
        for e in 0..3 {
            let expected: f64 = (e..3).map(|k| ((gamma * lambda) as f64).powi((k - e) as i32) * delta(k)).sum();
            assert!((advantages[e] as f64 - expected).abs() < 1e-5, "entry {e}: {} against {expected}", advantages[e]);
            assert!((targets[e] as f64 - expected - value(e)).abs() < 1e-5);
        }
    }
}
