//! The learner of the paper's section "Learning Algorithm", top to bottom.
//!
//! 1. **Inputs.** `x ++ ω`: the observation's features and the one-hot
//!    current option (all zeros at the top level).
//! 2. **Policy.** One network for the top level and every option:
//!    `y = σ(W2 tanh(W1 x + b1) + b2) ∘ mask / 1ᵀ(σ(…) ∘ mask)` over the
//!    `2(|O|+|A|)` outputs of [`OptionSet::output`]; the mask comes from the
//!    initiation sets (top level) or the option's allowed actions and
//!    termination (inside an option).
//! 3. **Acting.** The top level picks an option; the option picks an action
//!    and whether to end after it, until it ends; then the top level picks
//!    again, among the options whose initiation set holds (x, previous
//!    option). A decision with one allowed output (a fixed policy with a fixed
//!    termination) is not sampled and never trains the policy: that is the
//!    published code's "advantage 0" for hand-written options.
//! 4. **Trace.** Every decision, in the order it was made (a top-level choice
//!    before the steps of its option), with the primitive reward it produced
//!    (0 for choosing an option).
//! 5. **Returns.** `R_e = r_e + γ R_{e+1}` over primitive steps; a top-level
//!    choice shares the return of the step it precedes. With γ = 1 (the
//!    default, as in the published code) `R_e` is the sum of the entry's
//!    reward and all later ones. The paper writes the discounted sum
//!    `Σ_{τ≥t} γ^τ r_τ`; γ < 1 gives the usual `γ^(τ−t)` form of it.
//! 6. **Baseline.** A separate network `V(x, ω)` of the same shape with a
//!    linear scalar output, trained on the Monte-Carlo returns by mean squared
//!    error, in shuffled minibatches of 10 for 10 epochs per update (Keras'
//!    `fit`, as published). The advantage `R − V` uses V before that training.
//! 7. **Update.** Every `update_every` episodes (the first after episode 0),
//!    one full-batch Adam step on the actor loss
//!    `−1/(N·M) Σ_e (R_e − V_e) log(y_e[k_e] + 1e-8)` over all N decisions of
//!    the batch and the M = 2(|O|+|A|) outputs (Keras' mean), then the critic.

use crate::env::{EnvError, Environment, Observation};
use crate::nn::{dot, sigmoid, Adam, AdamConfig, Mlp};
use crate::options::{Choice, OptionSet};
use crate::Rng;
use rand::seq::SliceRandom;
use rand::Rng as _;

/// The learner's hyperparameters; what an experiment file's `[learner]`
/// table holds. Defaults are the paper's and the published code's.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    /// Hidden units of the policy and value networks (paper: 100).
    pub hidden: usize,
    /// Adam's learning rate, for both networks (paper: 0.001).
    pub learning_rate: f32,
    /// Episodes between two updates (published code: 10).
    pub update_every: usize,
    /// Discount of the returns (published code: 1; see the module docs).
    pub gamma: f32,
    /// Epochs of critic training per update (published code: 10).
    pub critic_epochs: usize,
    /// Minibatch size of critic training (published code: 10).
    pub critic_batch: usize,
}

impl Default for LearnerConfig {
    fn default() -> Self {
        LearnerConfig {
            hidden: 100,
            learning_rate: 0.001,
            update_every: 10,
            gamma: 1.0,
            critic_epochs: 10,
            critic_batch: 10,
        }
    }
}

impl LearnerConfig {
    /// Checks ranges, naming the first field out of range.
    pub fn check(&self) -> Result<(), String> {
        if self.hidden == 0 {
            return Err("hidden must be at least 1".into());
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(format!("learning_rate must be a positive number, found {}", self.learning_rate));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(format!("gamma must be in [0, 1], found {}", self.gamma));
        }
        for (name, v) in [("update_every", self.update_every), ("critic_epochs", self.critic_epochs), ("critic_batch", self.critic_batch)] {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        Ok(())
    }
}

/// Why an episode or an update could not go on.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LearnError {
    /// The environment refused an action.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// No initiation set holds: the option set is missing a successor.
    #[error("episode {episode}: no option may start {after} in observation {observation:?}; the OOIs must allow at least one")]
    NoOptionAvailable {
        /// Episode index.
        episode: usize,
        /// "after option `x` ends" or "at the start of the episode".
        after: String,
        /// The observation's index.
        observation: Option<usize>,
    },
    /// A fixed policy or termination table does not cover the observation.
    #[error("episode {episode}: option `{option}` has no action or termination for observation {observation:?}")]
    Uncovered {
        /// Episode index.
        episode: usize,
        /// The option.
        option: String,
        /// The observation's index.
        observation: Option<usize>,
    },
    /// Training diverged.
    #[error("episode {episode}: {what} is not finite; training diverged (try a smaller learning_rate)")]
    NonFinite {
        /// Episode index.
        episode: usize,
        /// What was not finite.
        what: &'static str,
    },
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// Undiscounted sum of rewards.
    pub ret: f32,
    /// Primitive steps.
    pub length: usize,
}

/// Diagnostics of the last update, for profiling learning.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// Decisions in the batch (N).
    pub decisions: usize,
    /// Of which sampled from the network.
    pub learned: usize,
    /// Mean advantage R − V over learned decisions.
    pub mean_advantage: f32,
    /// Mean |R − V| over learned decisions.
    pub mean_abs_advantage: f32,
    /// Mean entropy (nats) of the sampled distributions.
    pub entropy: f32,
    /// L2 norm of the actor's gradient.
    pub actor_grad_norm: f32,
    /// Critic mean squared error before its training.
    pub critic_loss: f32,
}

/// Decisions of the current batch of episodes, flat.
#[derive(Default, Debug, Clone)]
struct Trace {
    /// `input_start[e]..input_start[e+1]` indexes `inputs`.
    input_start: Vec<u32>,
    inputs: Vec<(u32, f32)>,
    chosen: Vec<u32>,
    reward: Vec<f32>,
    primitive: Vec<bool>,
    /// Slot in `hidden`/`yhat` of a sampled decision, `u32::MAX` if fixed.
    slot: Vec<u32>,
    /// Hidden activations and masked sigmoids of sampled decisions, kept
    /// from acting: the actor's weights do not change until the update.
    hidden: Vec<f32>,
    yhat: Vec<f32>,
    ret: Vec<f32>,
}

impl Trace {
    fn len(&self) -> usize {
        self.chosen.len()
    }
    fn input(&self, e: usize) -> &[(u32, f32)] {
        &self.inputs[self.input_start[e] as usize..self.input_start[e + 1] as usize]
    }
    fn clear(&mut self) {
        self.input_start.truncate(1);
        self.inputs.clear();
        self.chosen.clear();
        self.reward.clear();
        self.primitive.clear();
        self.slot.clear();
        self.hidden.clear();
        self.yhat.clear();
        self.ret.clear();
    }
}

const NO_SLOT: u32 = u32::MAX;

/// The paper's agent: a policy network over options and actions with OOI
/// masks, a value baseline, policy gradient with Adam.
#[derive(Clone, Debug)]
pub struct Learner {
    config: LearnerConfig,
    options: OptionSet,
    n_features: usize,
    actor: Mlp,
    critic: Mlp,
    actor_adam: Adam,
    critic_adam: Adam,
    trace: Trace,
    episodes: usize,
    last_update: UpdateStats,
    // Scratch, reused at every step.
    observation: Observation,
    input: Vec<(u32, f32)>,
    hidden: Vec<f32>,
    out: Vec<f32>,
    mask: Vec<f32>,
    dout: Vec<f32>,
    dh: Vec<f32>,
    order: Vec<u32>,
}

impl Learner {
    /// A learner for `options` over observations of `n_features` features.
    pub fn new(options: OptionSet, n_features: usize, config: LearnerConfig, rng: &mut Rng) -> Learner {
        let n_in = n_features + options.n_options();
        let m = options.n_outputs();
        let actor = Mlp::new(n_in, config.hidden, m, rng);
        let critic = Mlp::new(n_in, config.hidden, 1, rng);
        let adam = AdamConfig { learning_rate: config.learning_rate, ..AdamConfig::default() };
        let mut trace = Trace::default();
        trace.input_start.push(0);
        Learner {
            actor_adam: Adam::new(actor.params.len(), adam),
            critic_adam: Adam::new(critic.params.len(), adam),
            actor,
            critic,
            config,
            n_features,
            trace,
            episodes: 0,
            last_update: UpdateStats::default(),
            observation: Observation { features: vec![0.0; n_features], index: None },
            input: Vec::with_capacity(n_in),
            hidden: vec![0.0; config.hidden],
            out: vec![0.0; m],
            mask: vec![0.0; m],
            dout: vec![0.0; m],
            dh: vec![0.0; config.hidden],
            order: Vec::new(),
            options,
        }
    }

    /// The option set.
    pub fn options(&self) -> &OptionSet {
        &self.options
    }
    /// The policy network.
    pub fn actor(&self) -> &Mlp {
        &self.actor
    }
    /// The value network.
    pub fn critic(&self) -> &Mlp {
        &self.critic
    }
    /// Episodes run so far.
    pub fn episodes(&self) -> usize {
        self.episodes
    }
    /// Diagnostics of the last update.
    pub fn last_update(&self) -> UpdateStats {
        self.last_update
    }

    /// The policy's distribution over outputs at `observation` in `option`
    /// (`None`: the top level, which also needs `previous`), written to
    /// `probabilities`. For inspection and tests; acting does the same inline.
    pub fn policy(&mut self, observation: &Observation, option: Option<usize>, previous: Option<usize>, probabilities: &mut [f32]) {
        match option {
            None => self.options.top_mask(observation.index, previous, &mut self.mask),
            Some(o) => self.options.option_mask(o, observation.index, &mut self.mask),
        };
        self.set_input(observation, option);
        self.actor.forward(&self.input, &mut self.hidden, &mut self.out);
        let mut sum = 0.0;
        for ((p, z), m) in probabilities.iter_mut().zip(&self.out).zip(&self.mask) {
            *p = sigmoid(*z) * m;
            sum += *p;
        }
        for p in probabilities.iter_mut() {
            *p /= sum;
        }
    }

    fn set_input(&mut self, observation: &Observation, option: Option<usize>) {
        self.input.clear();
        for (i, &v) in observation.features.iter().enumerate() {
            if v != 0.0 {
                self.input.push((i as u32, v));
            }
        }
        if let Some(o) = option {
            self.input.push(((self.n_features + o) as u32, 1.0));
        }
    }

    /// Runs one episode, learning from it (every `update_every` episodes).
    pub fn run_episode(&mut self, env: &mut dyn Environment, rng: &mut Rng) -> Result<Episode, LearnError> {
        let first = self.trace.len();
        let mut obs = std::mem::take(&mut self.observation);
        env.reset(rng, &mut obs);
        let result = self.act_episode(env, rng, &mut obs);
        self.observation = obs;
        let episode = result?;
        // Returns, backwards over this episode's entries.
        let gamma = self.config.gamma;
        let t = &mut self.trace;
        t.ret.resize(t.len(), 0.0);
        let mut g = 0.0f32;
        for e in (first..t.len()).rev() {
            if t.primitive[e] {
                g = t.reward[e] + gamma * g;
            }
            t.ret[e] = g;
        }
        if self.episodes % self.config.update_every == 0 {
            self.update(rng)?;
        }
        self.episodes += 1;
        Ok(episode)
    }

    fn act_episode(&mut self, env: &mut dyn Environment, rng: &mut Rng, obs: &mut Observation) -> Result<Episode, LearnError> {
        let mut previous: Option<usize> = None;
        let mut current: Option<usize> = None;
        let mut episode = Episode { ret: 0.0, length: 0 };
        loop {
            match current {
                None => {
                    let allowed = self.options.top_mask(obs.index, previous, &mut self.mask);
                    if allowed == 0 {
                        return Err(LearnError::NoOptionAvailable {
                            episode: self.episodes,
                            after: match previous {
                                None => "at the start of the episode".into(),
                                Some(p) => format!("after option `{}` ends", self.options.options()[p].name),
                            },
                            observation: obs.index,
                        });
                    }
                    let k = self.decide(obs, None, allowed, rng)?;
                    self.trace.reward.push(0.0);
                    self.trace.primitive.push(false);
                    match self.options.output(k).choice {
                        Choice::Option(o) => current = Some(o),
                        Choice::Action(_) => unreachable!("the top-level mask only allows options"),
                    }
                }
                Some(o) => {
                    let allowed = self.options.option_mask(o, obs.index, &mut self.mask);
                    if allowed == 0 {
                        return Err(LearnError::Uncovered {
                            episode: self.episodes,
                            option: self.options.options()[o].name.clone(),
                            observation: obs.index,
                        });
                    }
                    let k = self.decide(obs, Some(o), allowed, rng)?;
                    let output = self.options.output(k);
                    let Choice::Action(a) = output.choice else {
                        unreachable!("an option's mask only allows actions")
                    };
                    let step = env.step(a, rng, obs)?;
                    self.trace.reward.push(step.reward);
                    self.trace.primitive.push(true);
                    episode.ret += step.reward;
                    episode.length += 1;
                    if output.end {
                        previous = Some(o);
                        current = None;
                    }
                    if step.done() {
                        return Ok(episode);
                    }
                }
            }
        }
    }

    /// Chooses an output under `self.mask` and records the decision.
    fn decide(&mut self, obs: &Observation, option: Option<usize>, allowed: usize, rng: &mut Rng) -> Result<usize, LearnError> {
        self.set_input(obs, option);
        let t = &mut self.trace;
        t.inputs.extend_from_slice(&self.input);
        t.input_start.push(t.inputs.len() as u32);
        if allowed == 1 {
            let k = self.mask.iter().position(|&m| m > 0.0).expect("one allowed output");
            t.chosen.push(k as u32);
            t.slot.push(NO_SLOT);
            return Ok(k);
        }
        self.actor.forward(&self.input, &mut self.hidden, &mut self.out);
        let slot = t.yhat.len() / self.out.len();
        let mut sum = 0.0f32;
        for (z, m) in self.out.iter_mut().zip(&self.mask) {
            *z = if *m > 0.0 { sigmoid(*z) } else { 0.0 };
            sum += *z;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(LearnError::NonFinite { episode: self.episodes, what: "the policy's output" });
        }
        let u = rng.random::<f32>() * sum;
        let mut acc = 0.0;
        let mut k = 0;
        for (j, &y) in self.out.iter().enumerate() {
            if y > 0.0 {
                k = j;
                acc += y;
                if u < acc {
                    break;
                }
            }
        }
        t.chosen.push(k as u32);
        t.slot.push(slot as u32);
        t.hidden.extend_from_slice(&self.hidden);
        t.yhat.extend_from_slice(&self.out);
        Ok(k)
    }

    /// One update of the actor and the critic on the batch, then clears it.
    fn update(&mut self, rng: &mut Rng) -> Result<(), LearnError> {
        let n = self.trace.len();
        if n == 0 {
            return Ok(());
        }
        let m = self.out.len();
        let nh = self.config.hidden;
        let mut stats = UpdateStats { decisions: n, ..Default::default() };
        // Actor: gradient of −1/(N·M) Σ A log(y_k + 1e-8) with respect to the
        // logits z, through y = ŷ / S and ŷ = σ(z) ∘ mask:
        // ∂L/∂z_j = g (δ_jk − y_k) / S · ŷ_j (1 − ŷ_j), g = −A / (N·M (y_k + 1e-8)).
        // Gradients start at zero: Adam::step clears them.
        let mut critic_out = [0.0f32];
        let mut sq_err = 0.0f64;
        for e in 0..n {
            let slot = self.trace.slot[e];
            if slot == NO_SLOT {
                continue;
            }
            let input = self.trace.input(e);
            self.critic.forward(input, &mut self.hidden, &mut critic_out);
            let advantage = self.trace.ret[e] - critic_out[0];
            sq_err += (advantage as f64).powi(2);
            let s = slot as usize;
            let yhat = &self.trace.yhat[s * m..(s + 1) * m];
            let h = &self.trace.hidden[s * nh..(s + 1) * nh];
            let sum: f32 = yhat.iter().sum();
            let k = self.trace.chosen[e] as usize;
            let yk = yhat[k] / sum;
            let g = -advantage / ((n * m) as f32 * (yk + 1e-8));
            let mut entropy = 0.0;
            for (j, (d, &y)) in self.dout.iter_mut().zip(yhat).enumerate() {
                let delta = if j == k { 1.0 } else { 0.0 };
                *d = g * (delta - yk) / sum * y * (1.0 - y);
                if y > 0.0 {
                    let p = y / sum;
                    entropy -= p * p.ln();
                }
            }
            self.actor.backward(input, h, &self.dout, &mut self.dh);
            stats.learned += 1;
            stats.mean_advantage += advantage;
            stats.mean_abs_advantage += advantage.abs();
            stats.entropy += entropy;
        }
        if stats.learned > 0 {
            let l = stats.learned as f32;
            stats.mean_advantage /= l;
            stats.mean_abs_advantage /= l;
            stats.entropy /= l;
            stats.critic_loss = (sq_err / stats.learned as f64) as f32;
            stats.actor_grad_norm = dot(&self.actor.grads, &self.actor.grads).sqrt();
            if !stats.actor_grad_norm.is_finite() {
                self.actor.zero_grad();
                return Err(LearnError::NonFinite { episode: self.episodes, what: "the policy gradient" });
            }
            self.actor_adam.step(&mut self.actor.params, &mut self.actor.grads);
        }
        // Critic: MSE on the returns, shuffled minibatches, several epochs.
        self.order.clear();
        self.order.extend(0..n as u32);
        for _ in 0..self.config.critic_epochs {
            self.order.shuffle(rng);
            for batch in self.order.chunks(self.config.critic_batch) {
                let scale = 2.0 / batch.len() as f32;
                for &e in batch {
                    let e = e as usize;
                    let input = &self.trace.inputs[self.trace.input_start[e] as usize..self.trace.input_start[e + 1] as usize];
                    self.critic.forward(input, &mut self.hidden, &mut critic_out);
                    let dv = [scale * (critic_out[0] - self.trace.ret[e])];
                    self.critic.backward(input, &self.hidden, &dv, &mut self.dh);
                }
                self.critic_adam.step(&mut self.critic.params, &mut self.critic.grads);
            }
        }
        if !self.critic.params.iter().all(|p| p.is_finite()) {
            return Err(LearnError::NonFinite { episode: self.episodes, what: "the value network" });
        }
        self.last_update = stats;
        self.trace.clear();
        Ok(())
    }
}
