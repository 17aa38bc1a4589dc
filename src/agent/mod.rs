//! The paper's learner (section "Learning Algorithm"), in four rooms: its
//! hyperparameters (`config.rs`), the trace of a batch (`trace.rs`), the
//! [`Hierarchy`] that runs options under OOIs and asks a policy for each
//! stochastic decision (`hierarchy.rs`), and the learning rule
//! (`reinforce.rs`: returns, baseline, update). What it does, top to bottom:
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
//!    option). A decision with one allowed output in an option (a fixed
//!    policy with a fixed termination) is not sampled and never trains the
//!    policy: that is the published code's "advantage 0" for hand-written
//!    options. A top-level decision with one option left is sampled and
//!    trained as the others, as published ([`SingleOption`]).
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
//!
//! The policy and value networks are one of three kinds behind one trait
//! (`agent/network.rs`): the paper's memoryless tanh layer, an LSTM whose
//! state runs through the episode, or the published code's LSTM over a
//! window of the last decisions. Nothing here branches on which.
//!
//! Several environments may run side by side, each in a lane of its own
//! (`lanes.rs`: `envs` under PPO, Python's vector envs), their episodes
//! feeding this one learner.

mod cacla;
mod config;
mod error;
mod gaussian;
mod hierarchy;
mod lanes;
mod network;
mod ppo;
mod reinforce;
mod trace;

pub use cacla::{ArgumentRule, Cacla, CaclaConfig, CaclaError, CaclaStats, CaclaWeightsError};
pub use config::{
    Algorithm, ConfigError, FixedSteps, Gate, LearnerConfig, LstmInput, Network, Normalisation, Ppo, RecurrentInit,
    RewardScaling, SingleOption, DEFAULT_AGENT_LEARNER,
};
pub use error::{LearnError, WeightsMismatch};
use hierarchy::pick;
pub use hierarchy::{Act, ArgumentPolicy, At, Decision, Hierarchy, Policy};
pub use lanes::Lanes;

use crate::action::{Bounds, ContinuousEnvironment};
use crate::env::{Environment, Observation};
use crate::nn::{sigmoid, Adam, AdamConfig, Lstm, LstmNet, Mlp};
use crate::options::parametric::ContinuousOptions;
use crate::options::{FixedTopLevel, OptionSet};
use crate::Rng;
use gaussian::Heads;
use rand::Rng as _;
use std::sync::Arc;
use trace::{Trace, NO_SLOT};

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
    /// PPO: the fraction of sampled decisions whose ratio was clipped, over
    /// the update's epochs.
    pub clip_fraction: f32,
    /// PPO: the mean of `ρ − 1 − log ρ` (an estimate of KL(π_old ‖ π)).
    pub approx_kl: f32,
}

/// The paper's agent: a policy network over options and actions with OOI
/// masks, a value baseline, policy gradient with Adam.
#[derive(Clone, Debug)]
pub struct Learner {
    config: LearnerConfig,
    /// The options, their initiation sets and the top level, run under OOIs.
    hierarchy: Hierarchy,
    /// Whether anything is learned at all (not so for a fully fixed agent,
    /// whose updates are skipped).
    learns: bool,
    n_features: usize,
    /// The policy network `y(x, ω)` and the value network `V(x, ω)`: two
    /// networks of the configured kind, behind one trait (`network.rs`).
    actor: Box<dyn network::Network>,
    critic: Box<dyn network::Network>,
    actor_adam: Adam,
    critic_adam: Adam,
    trace: Trace,
    episodes: usize,
    last_update: UpdateStats,
    // Scratch, reused at every step.
    observation: Observation,
    input: Vec<(u32, f32)>,
    out: Vec<f32>,
    mask: Vec<f32>,
    /// The policy's distribution while acting apart from training.
    probabilities: Vec<f32>,
    dout: Vec<f32>,
    advantages: Vec<f32>,
    /// The returns seen, for `reward_scaling = "returns"`.
    returns: RunningStd,
    /// The continuous action of the step, over a box.
    action: Vec<f32>,
    /// The Gaussian heads (`gaussian.rs`; none over discrete actions): the
    /// networks' outputs are the `M = 2(|O|+|A|)` of the masks, then theirs.
    heads: Heads,
    /// The running option's θ, in units of its box, as the networks read
    /// it (argument heads only).
    theta: Vec<f32>,
}

/// Welford's running mean and variance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct RunningStd {
    count: f64,
    mean: f64,
    m2: f64,
}

impl RunningStd {
    fn push(&mut self, x: f32) {
        let x = x as f64;
        self.count += 1.0;
        let d = x - self.mean;
        self.mean += d / self.count;
        self.m2 += d * (x - self.mean);
    }

    /// The factor rewards are multiplied by: 1/σ, or 1 while σ is unknown
    /// or too small to divide by.
    fn inverse_std(&self) -> f32 {
        let var = if self.count > 1.0 { self.m2 / (self.count - 1.0) } else { 0.0 };
        if var > 1e-12 {
            (1.0 / var.sqrt()) as f32
        } else {
            1.0
        }
    }
}

impl Learner {
    /// A learner for `options` over observations of `n_features` features.
    pub fn new(options: OptionSet, n_features: usize, config: LearnerConfig, rng: &mut Rng) -> Learner {
        Learner::build(options, n_features, config, Heads::default(), rng)
    }

    /// A learner for options over continuous actions: controllers (their
    /// arguments, if they take any, at their boxes' centres: [`Cacla`]
    /// learns them) and learned Gaussian options, whose mean and log σ are
    /// `2d` more outputs of the policy network (`d` the action box's
    /// dimension), starting at zero weights: every mean at the box's
    /// centre, σ at [`LearnerConfig::gaussian_sigma`]. Run it with
    /// [`Learner::run_continuous_episode`]. (With `rule = "policy"`,
    /// [`Cacla`] builds it with an argument head per parametric option too.)
    pub fn new_continuous(
        options: ContinuousOptions,
        n_features: usize,
        config: LearnerConfig,
        rng: &mut Rng,
    ) -> Learner {
        Learner::continuous(Arc::new(options), n_features, config, false, rng)
    }

    /// [`Learner::new_continuous`], over shared options, with an argument
    /// head per parametric option if `arguments`.
    fn continuous(
        options: Arc<ContinuousOptions>,
        n_features: usize,
        config: LearnerConfig,
        arguments: bool,
        rng: &mut Rng,
    ) -> Learner {
        let heads = Heads::new(&options, options.set().n_outputs(), arguments);
        let outputs = heads.outputs();
        let mut learner = Learner::build(options.set().clone(), n_features, config, heads, rng);
        learner.actor.zero_outputs(outputs);
        learner.set_continuous(options);
        learner
    }

    /// A learner with the Gaussian heads `heads` (and the inputs of θ they
    /// need).
    fn build(options: OptionSet, n_features: usize, config: LearnerConfig, mut heads: Heads, rng: &mut Rng) -> Learner {
        heads.theta_offset = n_features + options.n_option_inputs();
        let n_in = heads.theta_offset + heads.theta_inputs;
        let n_mask = options.n_outputs();
        let m = n_mask + heads.n_outputs();
        let layer = Lstm {
            gate: config.lstm_gate,
            recurrent_init: config.lstm_recurrent_init,
            ..Lstm::new(n_in, config.lstm_units, 0)
        };
        let (actor, critic): (Box<dyn network::Network>, Box<dyn network::Network>) =
            match (config.network, config.lstm_input) {
                (Network::Mlp, _) => (
                    Box::new(network::Memoryless::new(Mlp::new(n_in, config.hidden, m, rng))),
                    Box::new(network::Memoryless::new(Mlp::new(n_in, config.hidden, 1, rng))),
                ),
                (Network::Lstm, LstmInput::Recurrent) => (
                    Box::new(network::Recurrent::new(LstmNet::with_layer(layer, m, rng))),
                    Box::new(network::Recurrent::new(LstmNet::with_layer(layer, 1, rng))),
                ),
                (Network::Lstm, LstmInput::Window) => (
                    Box::new(network::Window::new(LstmNet::with_layer(layer, m, rng), config.lstm_window)),
                    Box::new(network::Window::new(LstmNet::with_layer(layer, 1, rng), config.lstm_window)),
                ),
            };
        let adam = AdamConfig { learning_rate: config.learning_rate, ..AdamConfig::default() };
        let hierarchy = Hierarchy::new(options, config.single_option);
        Learner {
            learns: hierarchy.learns(),
            actor_adam: Adam::new(actor.params().len(), adam),
            critic_adam: Adam::new(critic.params().len(), adam),
            actor,
            critic,
            config,
            n_features,
            trace: Trace::new(),
            episodes: 0,
            last_update: UpdateStats::default(),
            observation: Observation { features: vec![0.0; n_features], index: None },
            input: Vec::with_capacity(n_in),
            out: vec![0.0; m],
            mask: vec![0.0; n_mask],
            probabilities: vec![0.0; n_mask],
            dout: vec![0.0; m],
            advantages: Vec::new(),
            returns: RunningStd::default(),
            action: Vec::new(),
            heads,
            theta: Vec::new(),
            hierarchy,
        }
    }

    /// The policy network's parameters (flat, as `nn` lays them out).
    pub fn actor_params(&self) -> &[f32] {
        self.actor.params()
    }

    /// The value network's parameters.
    pub fn critic_params(&self) -> &[f32] {
        self.critic.params()
    }

    /// (inputs, hidden units, outputs) of the policy network.
    pub fn actor_shape(&self) -> (usize, usize, usize) {
        self.actor.shape()
    }

    /// Replaces the networks' parameters (saved by a run, see
    /// `experiment::results::Weights`); the sizes must match.
    pub fn load_weights(&mut self, actor: &[f32], critic: &[f32]) -> Result<(), WeightsMismatch> {
        let (na, nc) = (self.actor_params().len(), self.critic_params().len());
        if actor.len() != na || critic.len() != nc {
            return Err(WeightsMismatch {
                actor: actor.len(),
                critic: critic.len(),
                needs_actor: na,
                needs_critic: nc,
            });
        }
        self.actor.params_mut().copy_from_slice(actor);
        self.critic.params_mut().copy_from_slice(critic);
        Ok(())
    }

    /// Replaces the learned top level by a fixed one (the paper's expert).
    pub fn with_fixed_top_level(mut self, top_level: FixedTopLevel) -> Learner {
        self.hierarchy = self.hierarchy.with_fixed_top_level(top_level);
        self.learns = self.hierarchy.learns();
        self
    }

    /// The option set.
    pub fn options(&self) -> &OptionSet {
        self.hierarchy.options()
    }
    /// The hierarchy the learner trains in: clone it to act step by step
    /// with [`Learner::act`].
    pub fn hierarchy(&self) -> &Hierarchy {
        &self.hierarchy
    }
    /// The learner's hyperparameters.
    pub fn config(&self) -> &LearnerConfig {
        &self.config
    }
    /// Episodes run so far.
    pub fn episodes(&self) -> usize {
        self.episodes
    }
    /// Diagnostics of the last update.
    pub fn last_update(&self) -> UpdateStats {
        self.last_update
    }

    /// Starts (`true`) or stops logging the option behind every primitive
    /// step of training, read with [`Learner::take_option_log`]. Logging
    /// changes nothing else: same seed, same episodes.
    pub fn log_options(&mut self, on: bool) {
        self.hierarchy.log_options(on);
    }

    /// The options logged since the last call, one per primitive step.
    pub fn take_option_log(&mut self) -> Vec<usize> {
        self.hierarchy.take_option_log()
    }

    /// Starts (`true`) or stops logging every decision of training, read
    /// with [`Learner::take_decision_log`]. Logging changes nothing else.
    pub fn log_decisions(&mut self, on: bool) {
        self.hierarchy.log_decisions(on);
    }

    /// The decisions logged since the last call, in the order they were made.
    pub fn take_decision_log(&mut self) -> Vec<Decision> {
        self.hierarchy.take_decision_log()
    }

    /// A copy that acts with the current policy and learns nothing: its
    /// episodes leave its networks as they are (for evaluation and
    /// `ooi explain`).
    pub fn frozen(&self) -> Learner {
        let mut copy = self.clone();
        copy.learns = false;
        copy.forget_batch();
        copy
    }

    /// Starts a new sequence of [`Learner::policy`] (and [`Learner::act`])
    /// calls: an LSTM's state goes back to zero, as at the start of an
    /// episode.
    pub fn reset_policy(&mut self) {
        self.actor.reset_inspection();
        self.critic.reset_inspection();
    }

    /// The policy's distribution over outputs at `observation` in `option`
    /// (`None`: the top level, which also needs `previous`), written to
    /// `probabilities`. For inspection and tests.
    ///
    /// A memoryless network answers each call alone. An LSTM reads each
    /// call as the next decision of one sequence, begun by
    /// [`Learner::reset_policy`] (so the same call twice answers twice, from
    /// two states); with `fixed_steps = "skip"` its top-level input carries
    /// `previous`, as in training.
    pub fn policy(
        &mut self,
        observation: &Observation,
        option: Option<usize>,
        previous: Option<usize>,
        probabilities: &mut [f32],
    ) {
        match option {
            None => self.hierarchy.options().top_mask(observation.index, previous, &mut self.mask),
            Some(o) => self.hierarchy.options().option_mask_at(o, observation, &mut self.mask),
        };
        let mut frozen = Frozen { learner: self, greedy: false };
        frozen.probabilities(observation, At { option, previous }, None, probabilities);
    }

    /// The next primitive action at `observation` of the frozen policy, run
    /// step by step in `hierarchy` (a clone of [`Learner::hierarchy`], begun
    /// with [`Hierarchy::start_episode`] and [`Learner::reset_policy`] at
    /// each episode's start): each stochastic decision is sampled from the
    /// policy, or its most probable output with `greedy`; an LSTM's state
    /// moves through the fixed decisions as in training. Learns nothing.
    pub fn act(
        &mut self,
        hierarchy: &mut Hierarchy,
        observation: &Observation,
        greedy: bool,
        rng: &mut Rng,
    ) -> Result<Act, LearnError> {
        hierarchy.act(observation, &mut Frozen { learner: self, greedy }, rng)
    }

    /// As [`Learner::act`] over continuous actions (a learner of
    /// [`Learner::new_continuous`]): the next action written to `action`;
    /// a learned Gaussian's draw is its mean with `greedy`; a parametric
    /// option's argument is its box's centre.
    pub fn act_continuous(
        &mut self,
        hierarchy: &mut Hierarchy,
        observation: &Observation,
        greedy: bool,
        action: &mut [f32],
        rng: &mut Rng,
    ) -> Result<Act, LearnError> {
        hierarchy.act_continuous(observation, &mut Frozen { learner: self, greedy }, &mut Centre, action, rng)
    }

    /// The mean θ of parametric `option`'s argument head at `observation`
    /// (the top level's input, after ∅), clipped to `bounds`, into `theta`
    /// (a learner of `rule = "policy"`; the box's centre without a head).
    fn argument_mean(&mut self, observation: &Observation, option: usize, bounds: &Bounds, theta: &mut [f32]) {
        let at = At { option: None, previous: None };
        let slot = input_option(&self.config, learned_oois(self.hierarchy.options()), at);
        set_input(&mut self.input, self.n_features, observation, slot);
        self.actor.inspect(&self.input, &mut self.out);
        let mut x = vec![0.0; self.heads.theta_inputs.max(theta.len())];
        if let Some(h) = self.heads.argument.get(option).copied().flatten() {
            self.heads.draw(h, &self.out, self.config.gaussian_sigma().ln(), None, &mut x, None);
        }
        to_box(&x, bounds, theta);
        bounds.clip(theta);
    }

    /// The value network's estimate at `observation` in `option` (the
    /// baseline of the policy gradient); an LSTM's as [`Learner::policy`].
    pub fn value(&mut self, observation: &Observation, option: Option<usize>) -> f32 {
        value_of(self.critic.as_mut(), &mut self.input, self.n_features, observation, option)
    }

    /// Runs one episode, learning from it (every `update_every` episodes).
    ///
    /// Sets this thread's floating-point mode first
    /// ([`crate::nn::flush_subnormals`]), so that every caller, `ooi run` or
    /// a library user, gets the same numbers.
    pub fn run_episode(&mut self, env: &mut dyn Environment, rng: &mut Rng) -> Result<Episode, LearnError> {
        self.run(EnvRef::Discrete(env), None, rng)
    }

    /// Runs one episode over continuous actions (a learner of
    /// [`Learner::new_continuous`]), learning from it as
    /// [`Learner::run_episode`] does.
    pub fn run_continuous_episode(
        &mut self,
        env: &mut dyn ContinuousEnvironment,
        rng: &mut Rng,
    ) -> Result<Episode, LearnError> {
        self.run(EnvRef::Continuous(env), None, rng)
    }

    /// One episode in `env`, whichever its actions, learning from it: the
    /// one episode loop of every learner. With continuous actions, the
    /// options' arguments are asked of `arguments` (CACLA's actor, told of
    /// every step), or are their boxes' centres without.
    fn run(
        &mut self,
        mut env: EnvRef,
        mut arguments: Option<&mut dyn ArgumentLearner>,
        rng: &mut Rng,
    ) -> Result<Episode, LearnError> {
        crate::nn::flush_subnormals();
        let first = self.trace.len();
        self.trace.episode_start.push(first);
        self.actor.start_episode();
        self.hierarchy.start_episode(self.episodes);
        if let Some(a) = arguments.as_deref_mut() {
            a.start_episode();
        }
        let mut obs = std::mem::take(&mut self.observation);
        match &mut env {
            EnvRef::Discrete(env) => env.reset(rng, &mut obs),
            EnvRef::Continuous(env) => env.reset(rng, &mut obs),
        }
        let result = self.act_episode(&mut env, arguments, rng, &mut obs);
        self.observation = obs;
        let episode = result?;
        match self.config.algorithm {
            Algorithm::Reinforce => self.learn_from_episode(first, rng)?,
            Algorithm::Ppo => self.ppo_after_episode(rng)?,
        }
        self.episodes += 1;
        Ok(episode)
    }

    /// Runs the options of `options` over continuous actions
    /// ([`Hierarchy::with_continuous`]); the learner was built over their
    /// [`ContinuousOptions::set`].
    fn set_continuous(&mut self, options: Arc<ContinuousOptions>) {
        self.action = vec![0.0; options.actions().dim()];
        self.hierarchy = Hierarchy::with_continuous(options, self.config.single_option);
    }

    /// Empties the batch and what the networks kept of it.
    fn forget_batch(&mut self) {
        self.trace.clear();
        self.actor.end_batch();
        self.critic.end_batch();
    }

    /// The episode's steps through the hierarchy, every decision and reward
    /// recorded in the trace.
    fn act_episode(
        &mut self,
        env: &mut EnvRef,
        mut arguments: Option<&mut dyn ArgumentLearner>,
        rng: &mut Rng,
        obs: &mut Observation,
    ) -> Result<Episode, LearnError> {
        let gamma = self.config.gamma;
        let mut episode = Episode { ret: 0.0, length: 0 };
        loop {
            let mut recording = Recording {
                learned_oois: learned_oois(self.hierarchy.options()),
                actor: self.actor.as_mut(),
                trace: &mut self.trace,
                input: &mut self.input,
                out: &mut self.out,
                n_features: self.n_features,
                config: &self.config,
                episode: self.episodes,
                folded: false,
                heads: &self.heads,
                theta: &mut self.theta,
            };
            let (act, step) = match env {
                EnvRef::Discrete(env) => {
                    let act = self.hierarchy.act(obs, &mut recording, rng)?;
                    (act, env.step(act.action, rng, obs)?)
                }
                EnvRef::Continuous(env) => {
                    let act = match arguments.as_deref_mut() {
                        Some(learner) => {
                            let critic = self.critic.as_mut();
                            let mut asking = Asking { learner, critic, n_features: self.n_features };
                            self.hierarchy.act_continuous(obs, &mut recording, &mut asking, &mut self.action, rng)?
                        }
                        None => {
                            self.hierarchy.act_continuous(obs, &mut recording, &mut Centre, &mut self.action, rng)?
                        }
                    };
                    (act, env.step(&self.action, rng, obs)?)
                }
            };
            let folded = recording.folded;
            let t = &mut self.trace;
            if folded {
                let e = t.len() - 1;
                t.reward[e] += t.discount[e] * step.reward;
                t.discount[e] *= gamma;
            } else {
                t.reward.push(step.reward);
                t.discount.push(gamma);
            }
            episode.ret += step.reward;
            episode.length += 1;
            if let Some(a) = arguments.as_deref_mut() {
                let (critic, input, n) = (self.critic.as_mut(), &mut self.input, self.n_features);
                let mut value = |option| value_of(critic, input, n, obs, option);
                a.after_step(&act, step.reward, gamma, step.terminated, step.done(), &mut value);
            }
            if step.done() {
                return Ok(episode);
            }
        }
    }
}

/// What learns the options' arguments beside the network (CACLA's actor,
/// `cacla.rs`): the episode loop asks it for θ when a parametric option
/// starts and tells it of every step.
trait ArgumentLearner {
    /// An episode starts: no option runs.
    fn start_episode(&mut self);
    /// θ of `option` starting at `observation`, into `theta` (within
    /// `bounds`); `critic` values the start (`x ++ ω` of `n_features`
    /// features).
    #[allow(clippy::too_many_arguments)]
    fn argument(
        &mut self,
        critic: &mut dyn network::Network,
        n_features: usize,
        observation: &Observation,
        option: usize,
        bounds: &Bounds,
        theta: &mut [f32],
        rng: &mut Rng,
    );
    /// After a primitive step with `reward` (`terminated` and `done` as the
    /// environment said, `act` the hierarchy's), `value(ω)` the critic at
    /// the new observation in ω (`None`: the top level).
    #[allow(clippy::too_many_arguments)]
    fn after_step(
        &mut self,
        act: &Act,
        reward: f32,
        gamma: f32,
        terminated: bool,
        done: bool,
        value: &mut dyn FnMut(Option<usize>) -> f32,
    );
}

/// An [`ArgumentLearner`] as the hierarchy's [`ArgumentPolicy`].
struct Asking<'a> {
    learner: &'a mut dyn ArgumentLearner,
    critic: &'a mut dyn network::Network,
    n_features: usize,
}

impl ArgumentPolicy for Asking<'_> {
    fn argument(
        &mut self,
        observation: &Observation,
        option: usize,
        bounds: &Bounds,
        theta: &mut [f32],
        rng: &mut Rng,
    ) {
        self.learner.argument(self.critic, self.n_features, observation, option, bounds, theta, rng);
    }
}

/// The environment of an episode, whichever its actions.
enum EnvRef<'a> {
    /// Actions `0..n`.
    Discrete(&'a mut dyn Environment),
    /// A box of reals, through continuous options.
    Continuous(&'a mut dyn ContinuousEnvironment),
}

/// `x` in units of `bounds` (centre 0, half-width 1) as a point of the box,
/// into `theta`.
fn to_box(x: &[f32], bounds: &Bounds, theta: &mut [f32]) {
    for (i, t) in theta.iter_mut().enumerate() {
        let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
        *t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x[i];
    }
}

/// Every argument at its box's centre: the options' arguments where
/// nothing learns them.
struct Centre;

impl ArgumentPolicy for Centre {
    fn argument(&mut self, _: &Observation, _: usize, bounds: &crate::action::Bounds, theta: &mut [f32], _: &mut Rng) {
        for (i, t) in theta.iter_mut().enumerate() {
            *t = 0.5 * (bounds.low()[i] + bounds.high()[i]);
        }
    }
}

/// `critic`'s value at `observation` in `option` (`None`: the top level),
/// with `input` as scratch.
fn value_of(
    critic: &mut dyn network::Network,
    input: &mut Vec<(u32, f32)>,
    n_features: usize,
    observation: &Observation,
    option: Option<usize>,
) -> f32 {
    set_input(input, n_features, observation, option);
    let mut v = [0.0];
    critic.inspect(input, &mut v);
    v[0]
}

/// The running option's θ (`theta`, in units of its box) as inputs after
/// the option inputs, at an option's decision of a learner with argument
/// heads.
fn push_theta(input: &mut Vec<(u32, f32)>, heads: &Heads, at: At, theta: &[f32]) {
    if heads.theta_inputs > 0 && at.option.is_some() {
        for (i, &v) in theta.iter().enumerate() {
            if v != 0.0 {
                input.push(((heads.theta_offset + i) as u32, v));
            }
        }
    }
}

/// What a decision's input carries besides the observation: the running
/// option's one-hot inside an option; at the top level nothing, but for an
/// LSTM that skips the fixed steps, which would otherwise never see which
/// option ran: it reads the one that just ended.
///
/// With learned OOIs ([`OptionSet::with_learned_oois`]) the top level reads
/// the option that just ended in a block of its own, after the running
/// option's: the returned slot is then `|O| + previous`.
fn input_option(config: &LearnerConfig, learned_oois: Option<usize>, at: At) -> Option<usize> {
    if let (None, Some(n)) = (at.option, learned_oois) {
        return at.previous.map(|p| n + p);
    }
    let memory = config.fixed_steps == FixedSteps::Skip && config.network == Network::Lstm;
    at.option.or(if memory { at.previous } else { None })
}

/// `Some(|O|)` where the OOIs are learned: where [`input_option`] puts the
/// previous option's one-hot.
fn learned_oois(options: &OptionSet) -> Option<usize> {
    options.learned_oois().then(|| options.n_options())
}

/// `x ++ ω`, sparse: the observation's non-zero features and the option's
/// one-hot.
fn set_input(input: &mut Vec<(u32, f32)>, n_features: usize, observation: &Observation, option: Option<usize>) {
    input.clear();
    for (i, &v) in observation.features.iter().enumerate() {
        if v != 0.0 {
            input.push((i as u32, v));
        }
    }
    if let Some(o) = option {
        input.push(((n_features + o) as u32, 1.0));
    }
}

/// The actor as the hierarchy's policy in training: every decision is
/// recorded in the trace, the sampled ones with their masked sigmoids.
struct Recording<'a> {
    /// [`learned_oois`] of the option set.
    learned_oois: Option<usize>,
    actor: &'a mut dyn network::Network,
    trace: &'a mut Trace,
    input: &'a mut Vec<(u32, f32)>,
    out: &'a mut [f32],
    n_features: usize,
    config: &'a LearnerConfig,
    episode: usize,
    /// The last decision was an option's fixed step folded into the
    /// decision before it (`fixed_steps = "skip"`): it has no entry.
    folded: bool,
    /// The network's Gaussian heads.
    heads: &'a Heads,
    /// The running option's θ, drawn from its argument head.
    theta: &'a mut Vec<f32>,
}

impl Recording<'_> {
    /// A new entry of the trace for the decision at `at`; returns its index.
    fn record(&mut self, observation: &Observation, at: At) -> usize {
        set_input(self.input, self.n_features, observation, input_option(self.config, self.learned_oois, at));
        push_theta(self.input, self.heads, at, self.theta);
        let t = &mut *self.trace;
        let e = t.len();
        t.inputs.extend_from_slice(self.input);
        t.input_start.push(t.inputs.len() as u32);
        if at.option.is_none() {
            // Choosing an option earns nothing and is not discounted.
            t.reward.push(0.0);
            t.discount.push(1.0);
        }
        e
    }
}

impl Recording<'_> {
    /// A new entry for the decision at `at`, the actor run on it and one
    /// output sampled among those `mask` allows, from the masked sigmoids
    /// (kept in the trace; the outputs past the mask's, a Gaussian head's,
    /// stay in `out` as the network gave them).
    fn sample_output(
        &mut self,
        observation: &Observation,
        at: At,
        mask: &[f32],
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        self.folded = false;
        let e = self.record(observation, at);
        let t = &mut *self.trace;
        self.actor.act(t, e, Some(self.out));
        let m = mask.len();
        let slot = t.yhat.len() / m;
        let mut sum = 0.0f32;
        for (z, m) in self.out.iter_mut().zip(mask) {
            *z = if *m > 0.0 { sigmoid(*z) } else { 0.0 };
            sum += *z;
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(LearnError::NonFinite { episode: self.episode, what: "the policy's output" });
        }
        let u = rng.random::<f32>() * sum;
        let mut acc = 0.0;
        let mut k = 0;
        for (j, &y) in self.out[..m].iter().enumerate() {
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
        t.yhat.extend_from_slice(&self.out[..m]);
        Ok(k)
    }
}

impl Policy for Recording<'_> {
    fn sample(&mut self, observation: &Observation, at: At, mask: &[f32], rng: &mut Rng) -> Result<usize, LearnError> {
        let k = self.sample_output(observation, at, mask, rng)?;
        if self.heads.stride == 0 {
            return Ok(k);
        }
        // The top level chose option k: with an argument head, its θ now.
        let head = match at.option {
            None => {
                self.theta.clear();
                self.theta.resize(self.heads.theta_inputs, 0.0);
                self.heads.argument.get(k).copied().flatten()
            }
            Some(_) => None,
        };
        match head {
            Some(h) => {
                let ln_sigma0 = self.config.gaussian_sigma().ln();
                if !self.heads.draw(h, self.out, ln_sigma0, Some(rng), self.theta, Some(self.trace)) {
                    return Err(LearnError::NonFinite { episode: self.episode, what: "the argument's draw" });
                }
            }
            None => self.heads.no_draw(self.trace),
        }
        Ok(k)
    }

    fn argument(&mut self, _: &Observation, option: usize, bounds: &Bounds, theta: &mut [f32], _: &mut Rng) -> bool {
        if !self.draws_argument(option) {
            return false;
        }
        to_box(self.theta, bounds, theta);
        true
    }

    fn draws_argument(&self, option: usize) -> bool {
        self.heads.argument.get(option).is_some_and(Option::is_some)
    }

    fn sample_gaussian(
        &mut self,
        observation: &Observation,
        at: At,
        mask: &[f32],
        x: &mut [f32],
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        let k = self.sample_output(observation, at, mask, rng)?;
        let h = self.heads.action.expect("a learned Gaussian option has the action head");
        let ln_sigma0 = self.config.gaussian_sigma().ln();
        if !self.heads.draw(h, self.out, ln_sigma0, Some(rng), x, Some(self.trace)) {
            return Err(LearnError::NonFinite { episode: self.episode, what: "the Gaussian's action" });
        }
        Ok(k)
    }

    fn take(&mut self, observation: &Observation, at: At, k: usize) {
        self.folded = at.option.is_some() && self.config.fixed_steps == FixedSteps::Skip;
        if self.folded {
            debug_assert!(self.trace.len() > 0, "an option's step follows the top-level choice that started it");
            return;
        }
        let e = self.record(observation, at);
        // A state evolves through fixed decisions too.
        self.actor.act(self.trace, e, None);
        self.trace.chosen.push(k as u32);
        self.trace.slot.push(NO_SLOT);
    }
}

/// The actor as the hierarchy's policy apart from training (`ooi explain`,
/// Python's `act`): read through [`network::Network::inspect`], nothing
/// recorded.
struct Frozen<'a> {
    learner: &'a mut Learner,
    greedy: bool,
}

impl Frozen<'_> {
    /// The masked, normalised sigmoids at `at` into `probabilities`, with
    /// `mask` (or the learner's own scratch mask, already set).
    fn probabilities(&mut self, observation: &Observation, at: At, mask: Option<&[f32]>, probabilities: &mut [f32]) {
        let l = &mut *self.learner;
        set_input(
            &mut l.input,
            l.n_features,
            observation,
            input_option(&l.config, learned_oois(l.hierarchy.options()), at),
        );
        push_theta(&mut l.input, &l.heads, at, &l.theta);
        l.actor.inspect(&l.input, &mut l.out);
        let mask = mask.unwrap_or(&l.mask);
        let mut sum = 0.0;
        for ((p, z), m) in probabilities.iter_mut().zip(&l.out).zip(mask) {
            *p = sigmoid(*z) * m;
            sum += *p;
        }
        for p in probabilities.iter_mut() {
            *p /= sum;
        }
    }
}

impl Policy for Frozen<'_> {
    fn sample(&mut self, observation: &Observation, at: At, mask: &[f32], rng: &mut Rng) -> Result<usize, LearnError> {
        let mut p = std::mem::take(&mut self.learner.probabilities);
        self.probabilities(observation, at, Some(mask), &mut p);
        let k = pick(&p, self.greedy, rng);
        self.learner.probabilities = p;
        let l = &mut *self.learner;
        if l.heads.theta_inputs > 0 && at.option.is_none() {
            // θ of the option chosen, from its argument head.
            l.theta.clear();
            l.theta.resize(l.heads.theta_inputs, 0.0);
            if let Some(h) = l.heads.argument.get(k).copied().flatten() {
                let noise = (!self.greedy).then_some(&mut *rng);
                l.heads.draw(h, &l.out, l.config.gaussian_sigma().ln(), noise, &mut l.theta, None);
            }
        }
        Ok(k)
    }

    fn argument(&mut self, _: &Observation, option: usize, bounds: &Bounds, theta: &mut [f32], _: &mut Rng) -> bool {
        if !self.draws_argument(option) {
            return false;
        }
        to_box(&self.learner.theta, bounds, theta);
        true
    }

    fn draws_argument(&self, option: usize) -> bool {
        self.learner.heads.argument.get(option).is_some_and(Option::is_some)
    }

    fn sample_gaussian(
        &mut self,
        observation: &Observation,
        at: At,
        mask: &[f32],
        x: &mut [f32],
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        let k = self.sample(observation, at, mask, rng)?;
        // `probabilities` left the raw outputs in `out`: the head's past the mask's.
        let l = &*self.learner;
        let h = l.heads.action.expect("a learned Gaussian option has the action head");
        let noise = (!self.greedy).then_some(rng);
        l.heads.draw(h, &l.out, l.config.gaussian_sigma().ln(), noise, x, None);
        Ok(k)
    }

    fn take(&mut self, observation: &Observation, at: At, _: usize) {
        // An LSTM's state moves through the fixed decisions that training
        // records (all but the option steps that `fixed_steps = "skip"`
        // folds); a memoryless network has nothing to move.
        let l = &mut *self.learner;
        let folded = at.option.is_some() && l.config.fixed_steps == FixedSteps::Skip;
        if l.config.network == Network::Lstm && !folded {
            set_input(
                &mut l.input,
                l.n_features,
                observation,
                input_option(&l.config, learned_oois(l.hierarchy.options()), at),
            );
            push_theta(&mut l.input, &l.heads, at, &l.theta);
            l.actor.inspect(&l.input, &mut l.out);
        }
    }
}

#[cfg(test)]
mod tests;
