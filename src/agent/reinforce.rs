//! The paper's learning rule (section "Learning Algorithm"), REINFORCE with
//! a value baseline, over the trace the hierarchy recorded:
//!
//! 1. **Returns.** `R_e = r_e + γ R_{e+1}` over primitive steps, backwards
//!    over the episode's entries; a top-level choice shares the return of
//!    the step it precedes (its reward 0, its discount 1).
//! 2. **Advantages.** `R_e − V(x_e, ω_e)` with the critic as it was while
//!    acting, at every sampled decision.
//! 3. **Actor.** One full-batch Adam step on
//!    `−1/(N·M) Σ_e A_e log(y_e[k_e] + 1e-8)`, `y` normalised per decision or
//!    over the batch ([`Normalisation`]).
//! 4. **Critic.** Fitted to the returns (`network.rs`'s `fit`: Keras' `fit`,
//!    as published).

use super::{LearnError, Learner, Normalisation, RewardScaling, UpdateStats, NO_SLOT};
use crate::nn::dot;
use crate::Rng;

impl Learner {
    /// After an episode whose entries start at `first`: its returns, then,
    /// every `update_every` episodes, an update on the batch.
    pub(super) fn learn_from_episode(&mut self, first: usize, rng: &mut Rng) -> Result<(), LearnError> {
        let t = &mut self.trace;
        t.ret.resize(t.len(), 0.0);
        let mut g = 0.0f32;
        for e in (first..t.len()).rev() {
            g = t.reward[e] + t.discount[e] * g;
            t.ret[e] = g;
        }
        if self.config.reward_scaling == Some(RewardScaling::Returns) {
            for e in first..t.len() {
                self.returns.push(t.ret[e]);
            }
        }
        if !self.learns {
            self.forget_batch();
        } else if self.episodes % self.config.update_every == 0 {
            self.update(rng)?;
        }
        Ok(())
    }

    /// One update of the actor and the critic on the batch, then clears it.
    pub(super) fn update(&mut self, rng: &mut Rng) -> Result<(), LearnError> {
        if self.trace.len() == 0 {
            return Ok(());
        }
        if self.config.reward_scaling == Some(RewardScaling::Returns) {
            let f = self.returns.inverse_std();
            self.trace.ret.iter_mut().for_each(|r| *r *= f);
        }
        let stats = self.actor_gradient();
        if !stats.actor_grad_norm.is_finite() {
            self.actor.zero_grad();
            return Err(LearnError::NonFinite { episode: self.episodes, what: "the policy gradient" });
        }
        if stats.learned > 0 {
            self.actor.adam_step(&mut self.actor_adam);
        }
        self.critic.fit(&self.trace, &self.config, &mut self.critic_adam, rng);
        if !self.critic_params().iter().all(|p| p.is_finite()) {
            return Err(LearnError::NonFinite { episode: self.episodes, what: "the value network" });
        }
        self.last_update = stats;
        self.forget_batch();
        Ok(())
    }

    /// Accumulates into the actor's gradients that of the actor loss over
    /// the batch, with advantages from the current critic.
    ///
    /// Through y = ŷ / S and ŷ = σ(z) ∘ mask, with g = −A / (N·M (y_k + 1e-8)):
    /// ∂L/∂z_j = g (δ_jk − y_k) / S · ŷ_j (1 − ŷ_j), zero where masked.
    #[allow(clippy::needless_range_loop)] // e indexes several parallel arrays
    pub(super) fn actor_gradient(&mut self) -> UpdateStats {
        let n = self.trace.len();
        let m = self.mask.len();
        let c = 1.0 / (n * m) as f32;
        let mut stats = UpdateStats { decisions: n, ..Default::default() };
        let mut sq_err = 0.0f64;
        // Advantages with the critic as it was while acting.
        self.advantages.clear();
        self.critic.values(&self.trace, &mut self.advantages);
        let mut i = 0;
        for e in 0..n {
            if self.trace.slot[e] != NO_SLOT {
                self.advantages[i] = self.trace.ret[e] - self.advantages[i];
                i += 1;
            }
        }
        // With the batch normalisation, π_e = ŷ_e[k_e] / S with S the sum of
        // ŷ over every sampled decision of the batch; the common term
        // G = c/S Σ_e A_e π_e / (π_e + 1e-8) then pushes every allowed output.
        let (batch_sum, common) = match self.config.normalisation {
            Normalisation::Decision => (0.0, 0.0),
            Normalisation::Batch => {
                let total: f32 = self.trace.yhat.iter().sum();
                let mut g = 0.0f32;
                let mut i = 0;
                for e in 0..n {
                    let slot = self.trace.slot[e];
                    if slot == NO_SLOT {
                        continue;
                    }
                    let pk = self.trace.yhat[slot as usize * m + self.trace.chosen[e] as usize] / total;
                    g += self.advantages[i] * pk / (pk + 1e-8);
                    i += 1;
                }
                (total, c * g / total)
            }
        };
        let mut i = 0;
        for e in 0..n {
            let slot = self.trace.slot[e];
            if slot == NO_SLOT {
                continue;
            }
            let advantage = self.advantages[i];
            i += 1;
            sq_err += (advantage as f64).powi(2);
            let s = slot as usize;
            let yhat = &self.trace.yhat[s * m..(s + 1) * m];
            let sum: f32 = yhat.iter().sum();
            let k = self.trace.chosen[e] as usize;
            let yk = yhat[k] / sum;
            let mut entropy = 0.0;
            match self.config.normalisation {
                Normalisation::Decision => {
                    let g = -advantage * c / (yk + 1e-8);
                    for (j, (d, &y)) in self.dout.iter_mut().zip(yhat).enumerate() {
                        let delta = if j == k { 1.0 } else { 0.0 };
                        *d = g * (delta - yk) / sum * y * (1.0 - y);
                    }
                }
                Normalisation::Batch => {
                    let pk = yhat[k] / batch_sum;
                    let direct = -advantage * c / ((pk + 1e-8) * batch_sum);
                    for (j, (d, &y)) in self.dout.iter_mut().zip(yhat).enumerate() {
                        let own = if j == k { direct } else { 0.0 };
                        *d = (own + common) * y * (1.0 - y);
                    }
                }
            }
            for &y in yhat {
                if y > 0.0 {
                    let p = y / sum;
                    entropy -= p * p.ln();
                }
            }
            if self.heads.stride > 0 {
                entropy += self.heads.gradient(&self.trace, s, -advantage * c, &mut self.dout);
            }
            self.actor.backward(&self.trace, e, s, &self.dout);
            stats.learned += 1;
            stats.mean_advantage += advantage;
            stats.mean_abs_advantage += advantage.abs();
            stats.entropy += entropy;
        }
        self.actor.finish_backward();
        if stats.learned > 0 {
            let l = stats.learned as f32;
            stats.mean_advantage /= l;
            stats.mean_abs_advantage /= l;
            stats.entropy /= l;
            stats.critic_loss = (sq_err / stats.learned as f64) as f32;
        }
        let grads = self.actor.grads();
        stats.actor_grad_norm = dot(grads, grads).sqrt();
        stats
    }
}
