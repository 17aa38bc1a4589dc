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

use crate::env::{EnvError, Environment, Observation};
use crate::nn::{dot, sigmoid, Adam, AdamConfig, Lstm, LstmNet, Mlp};
pub use crate::nn::{Gate, RecurrentInit};
use crate::options::{Choice, FixedTopLevel, OptionPolicy, OptionSet, Termination};
use crate::Rng;
use rand::Rng as _;

mod network;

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
    /// How the policy's masked sigmoids are normalised in the loss; see
    /// [`Normalisation`].
    pub normalisation: Normalisation,
    /// The hidden layer of both networks: `"mlp"` (the paper's 100 tanh
    /// units, `hidden`) or `"lstm"` (the paper's "LSTM over options",
    /// `lstm_units` units, its state carried through the episode).
    pub network: Network,
    /// LSTM units (paper: 20).
    pub lstm_units: usize,
    /// How the LSTM is fed; see [`LstmInput`].
    pub lstm_input: LstmInput,
    /// Decisions in the window of `lstm_input = "window"` (published: 30).
    pub lstm_window: usize,
    /// The LSTM's input, forget and output gates: `"sigmoid"` or
    /// `"hard-sigmoid"` (Keras 2's default, which the published code ran
    /// with); see [`Gate`].
    pub lstm_gate: Gate,
    /// How the LSTM's recurrent weights start: `"glorot"` or `"orthogonal"`
    /// (Keras' default); see [`RecurrentInit`].
    pub lstm_recurrent_init: RecurrentInit,
    /// Whether the fixed steps of options are kept in the batch; see
    /// [`FixedSteps`].
    pub fixed_steps: FixedSteps,
    /// A top-level decision whose initiation sets leave one option; see
    /// [`SingleOption`].
    pub single_option: SingleOption,
}

/// A top-level decision of a learned top level at which the initiation
/// sets leave a single option (after ω2 in DuplicatedInput, which may not
/// follow itself; after an option that only itself may follow).
///
/// The published code sampled and recorded it like any other decision: with
/// the batch normalisation its masked sigmoid counts in the batch's sum and
/// its advantage trains the network at that input, which the top level's
/// other decisions in the same observation share (with the per-decision
/// normalisation its gradient is zero).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SingleOption {
    /// Recorded and trained as every other decision (the published code;
    /// default: it reproduces the published DuplicatedInput curve).
    #[default]
    Train,
    /// Taken without sampling; it never trains the policy, as a fixed
    /// option's steps (this crate's rule before it was found to slow the
    /// OOIs' learning of DuplicatedInput down by half).
    Skip,
}

/// What becomes of an option's fixed steps (one allowed output: a fixed or
/// closed-loop policy with a fixed termination) in the batch.
///
/// They never train the policy. The published code still fed them to the
/// value network and counted them in the loss's mean (`Keep`, the default:
/// it reproduced the published curves). With closed-loop options of a
/// hundred primitive steps that makes nearly every entry of the batch a
/// fixed step, so `Skip` folds each one into the decision before it: its
/// reward is added to that decision's (discounted per primitive step), and
/// neither the critic nor an LSTM sees it. The LSTM then runs over the
/// agent's decisions only: over options, as the paper's baseline is named.
/// Since it no longer steps through an option (whose input carries the
/// option's one-hot), its top-level input carries the one-hot of the option
/// that just ended instead. A memoryless network's top-level input stays
/// without it, as in the paper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FixedSteps {
    /// In the batch, as the published code (default).
    #[default]
    Keep,
    /// Folded into the previous decision.
    Skip,
}

/// How an LSTM network sees the episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LstmInput {
    /// State carried through the episode, BPTT through the episode (default).
    #[default]
    Recurrent,
    /// The published code's: a stateless LSTM reads the last `lstm_window`
    /// decisions, zero-padded in front, at every decision.
    Window,
}

/// The hidden layer of the policy and value networks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Network {
    /// One dense tanh layer: the memoryless networks of the paper.
    #[default]
    Mlp,
    /// An LSTM layer stepped at every decision of an episode, its state
    /// carried from the episode's start, trained by backpropagation through
    /// the whole episode (the policy in one pass per update, the value in
    /// `critic_epochs` passes over the episodes in shuffled order, one Adam
    /// step per episode). The published code instead fed a zero-padded
    /// window of the last 30 decisions to a stateless LSTM.
    Lstm,
}

/// The denominator of `y = ŷ / Σ ŷ` in the actor loss.
///
/// While acting both are the paper's per-decision distribution. When
/// learning, the published code computed the sum with `K.sum` over the
/// whole batch tensor, so each decision's probability was divided by the sum
/// over *every* sampled decision of the batch (`Batch`, the default: it is
/// what reproduced the published curves). `Decision` divides by the
/// decision's own sum, as the paper's equation reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Normalisation {
    /// Over all sampled decisions of the batch (published code).
    Batch,
    /// Over each decision's outputs (paper).
    Decision,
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
            normalisation: Normalisation::Batch,
            network: Network::Mlp,
            lstm_units: 20,
            lstm_input: LstmInput::Recurrent,
            lstm_window: 30,
            lstm_gate: Gate::Sigmoid,
            lstm_recurrent_init: RecurrentInit::Glorot,
            fixed_steps: FixedSteps::Keep,
            single_option: SingleOption::Train,
        }
    }
}

impl LearnerConfig {
    /// Checks ranges, naming the first field out of range. The upper
    /// bounds keep every buffer the learner allocates from these sizes
    /// within memory (a network's parameters, with the environment's inputs,
    /// are bounded again by the experiment's validation).
    pub fn check(&self) -> Result<(), String> {
        for (name, v, max) in [
            ("hidden", self.hidden, 10_000),
            ("lstm_units", self.lstm_units, 1_000),
            ("lstm_window", self.lstm_window, 10_000),
            ("update_every", self.update_every, 100_000),
            ("critic_epochs", self.critic_epochs, 10_000),
            ("critic_batch", self.critic_batch, 1_000_000),
        ] {
            if v == 0 || v > max {
                return Err(format!("{name} must be from 1 to {max}, found {v}"));
            }
        }
        if !(self.learning_rate > 0.0 && self.learning_rate.is_finite()) {
            return Err(format!("learning_rate must be a positive number, found {}", self.learning_rate));
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(format!("gamma must be in [0, 1], found {}", self.gamma));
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
    /// The fixed top-level policy has no choice here, or one the OOIs forbid.
    #[error("episode {episode}: the fixed top-level policy picks {chosen:?} in observation {observation:?}, which the initiation sets do not allow")]
    FixedTopLevel {
        /// Episode index.
        episode: usize,
        /// The option it picked, if any.
        chosen: Option<String>,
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

/// Weights of another shape than the learner's networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error(
    "the weights have {actor} actor and {critic} critic parameters, this agent needs {needs_actor} and {needs_critic}"
)]
pub struct WeightsMismatch {
    /// Actor parameters given.
    pub actor: usize,
    /// Critic parameters given.
    pub critic: usize,
    /// Actor parameters of this learner.
    pub needs_actor: usize,
    /// Critic parameters of this learner.
    pub needs_critic: usize,
}

/// One finished episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// Undiscounted sum of rewards.
    pub ret: f32,
    /// Primitive steps.
    pub length: usize,
}

/// One decision of the hierarchy, as [`Learner::log_decisions`] records it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Decision {
    /// The top level started `option` in `observation` after `previous`
    /// (`None`: ∅, the start of the episode).
    Top {
        /// The observation's index, where it has one.
        observation: Option<usize>,
        /// The option that just ended.
        previous: Option<usize>,
        /// The option started.
        option: usize,
    },
    /// Inside `option`, primitive `action` in `observation`, then ending the
    /// option (`end`) or not.
    Step {
        /// The running option.
        option: usize,
        /// The observation's index, where it has one.
        observation: Option<usize>,
        /// The primitive action.
        action: usize,
        /// The option ends after this step.
        end: bool,
    },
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
    /// `R_e = reward[e] + discount[e] · R_{e+1}`: a primitive step has its
    /// reward and γ, a top-level choice 0 and 1; a folded fixed step adds its
    /// reward to the entry before it and multiplies that entry's discount.
    reward: Vec<f32>,
    discount: Vec<f32>,
    /// Slot in `yhat` of a sampled decision, `u32::MAX` if fixed.
    slot: Vec<u32>,
    /// Masked sigmoids of sampled decisions, kept from acting: the actor's
    /// weights do not change until the update.
    yhat: Vec<f32>,
    ret: Vec<f32>,
    /// Where each episode of the batch starts.
    episode_start: Vec<usize>,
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
        self.discount.clear();
        self.slot.clear();
        self.yhat.clear();
        self.ret.clear();
        self.episode_start.clear();
    }
    /// The entries of each episode of the batch.
    fn episodes(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let ends = self.episode_start.iter().skip(1).copied().chain([self.len()]);
        self.episode_start.iter().zip(ends).map(|(&s, e)| s..e).filter(|r| !r.is_empty())
    }
    /// Where the episode of entry `e` starts.
    fn episode_of(&self, e: usize) -> usize {
        let i = self.episode_start.partition_point(|&s| s <= e);
        if i == 0 {
            0
        } else {
            self.episode_start[i - 1]
        }
    }
}

const NO_SLOT: u32 = u32::MAX;

/// Whether an agent has any decision to learn: an option's policy or
/// termination, or the top level's choice when it is not fixed and has more
/// than one option. A fully fixed agent (the expert) skips its updates.
fn learns(options: &OptionSet, fixed_top_level: bool) -> bool {
    let options_learn = options
        .options()
        .iter()
        .any(|o| matches!(o.policy, OptionPolicy::Learned { .. }) || o.termination == Termination::Learned);
    options_learn || (!fixed_top_level && options.n_options() > 1)
}

/// The paper's agent: a policy network over options and actions with OOI
/// masks, a value baseline, policy gradient with Adam.
#[derive(Clone, Debug)]
pub struct Learner {
    config: LearnerConfig,
    options: OptionSet,
    /// A hand-written top level (the expert), or `None` to learn it.
    top_level: Option<FixedTopLevel>,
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
    /// The option of every primitive step, while logging (for rendering).
    option_log: Option<Vec<usize>>,
    /// Every decision, while logging (for `ooi explain` by behaviour).
    decision_log: Option<Vec<Decision>>,
    // Scratch, reused at every step.
    observation: Observation,
    input: Vec<(u32, f32)>,
    out: Vec<f32>,
    mask: Vec<f32>,
    dout: Vec<f32>,
    advantages: Vec<f32>,
}

impl Learner {
    /// A learner for `options` over observations of `n_features` features.
    pub fn new(options: OptionSet, n_features: usize, config: LearnerConfig, rng: &mut Rng) -> Learner {
        let n_in = n_features + options.n_options();
        let m = options.n_outputs();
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
        let mut trace = Trace::default();
        trace.input_start.push(0);
        let learns = learns(&options, false);
        Learner {
            top_level: None,
            learns,
            actor_adam: Adam::new(actor.params().len(), adam),
            critic_adam: Adam::new(critic.params().len(), adam),
            actor,
            critic,
            config,
            n_features,
            trace,
            episodes: 0,
            last_update: UpdateStats::default(),
            option_log: None,
            decision_log: None,
            observation: Observation { features: vec![0.0; n_features], index: None },
            input: Vec::with_capacity(n_in),
            out: vec![0.0; m],
            mask: vec![0.0; m],
            dout: vec![0.0; m],
            advantages: Vec::new(),
            options,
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
        self.top_level = Some(top_level);
        self.learns = learns(&self.options, true);
        self
    }

    /// The option set.
    pub fn options(&self) -> &OptionSet {
        &self.options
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
    /// step, read with [`Learner::take_option_log`]. Logging changes nothing
    /// else: same seed, same episodes.
    pub fn log_options(&mut self, on: bool) {
        self.option_log = on.then(Vec::new);
    }

    /// The options logged since the last call, one per primitive step.
    pub fn take_option_log(&mut self) -> Vec<usize> {
        self.option_log.as_mut().map(std::mem::take).unwrap_or_default()
    }

    /// Starts (`true`) or stops logging every decision, read with
    /// [`Learner::take_decision_log`]. Logging changes nothing else.
    pub fn log_decisions(&mut self, on: bool) {
        self.decision_log = on.then(Vec::new);
    }

    /// The decisions logged since the last call, in the order they were made.
    pub fn take_decision_log(&mut self) -> Vec<Decision> {
        self.decision_log.as_mut().map(std::mem::take).unwrap_or_default()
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

    /// Starts a new sequence of [`Learner::policy`] calls: an LSTM's state
    /// goes back to zero, as at the start of an episode.
    pub fn reset_policy(&mut self) {
        self.actor.reset_inspection();
        self.critic.reset_inspection();
    }

    /// The policy's distribution over outputs at `observation` in `option`
    /// (`None`: the top level, which also needs `previous`), written to
    /// `probabilities`. For inspection and tests; acting does the same inline.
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
            None => self.options.top_mask(observation.index, previous, &mut self.mask),
            Some(o) => self.options.option_mask_at(o, observation, &mut self.mask),
        };
        self.set_input(observation, option.or(self.top_level_memory(previous)));
        self.actor.inspect(&self.input, &mut self.out);
        let mut sum = 0.0;
        for ((p, z), m) in probabilities.iter_mut().zip(&self.out).zip(&self.mask) {
            *p = sigmoid(*z) * m;
            sum += *p;
        }
        for p in probabilities.iter_mut() {
            *p /= sum;
        }
    }

    /// The value network's estimate at `observation` in `option` (the
    /// baseline of the policy gradient); an LSTM's as [`Learner::policy`].
    pub fn value(&mut self, observation: &Observation, option: Option<usize>) -> f32 {
        self.set_input(observation, option);
        let mut v = [0.0];
        self.critic.inspect(&self.input, &mut v);
        v[0]
    }

    /// Whether a decision with one allowed output (a fixed one) in `option`
    /// (`None`: the top level) still moves the networks' state, as in
    /// training: an LSTM steps at every decision, but for the option steps
    /// that `fixed_steps = "skip"` folds into the decision before them. For
    /// callers that act step by step through [`Learner::policy`].
    pub fn fixed_decision_moves_state(&self, option: Option<usize>) -> bool {
        let folded = option.is_some() && self.config.fixed_steps == FixedSteps::Skip;
        self.config.network == Network::Lstm && !folded
    }

    /// What a top-level decision's input carries besides the observation:
    /// nothing, but for an LSTM that skips the fixed steps, which would
    /// otherwise never see which option ran: it reads the one that just ended.
    fn top_level_memory(&self, previous: Option<usize>) -> Option<usize> {
        let skip = self.config.fixed_steps == FixedSteps::Skip;
        if skip && self.config.network == Network::Lstm {
            previous
        } else {
            None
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
    ///
    /// Sets this thread's floating-point mode first
    /// ([`crate::nn::flush_subnormals`]), so that every caller, `ooi run` or
    /// a library user, gets the same numbers.
    pub fn run_episode(&mut self, env: &mut dyn Environment, rng: &mut Rng) -> Result<Episode, LearnError> {
        crate::nn::flush_subnormals();
        let first = self.trace.len();
        self.trace.episode_start.push(first);
        self.actor.start_episode();
        let mut obs = std::mem::take(&mut self.observation);
        env.reset(rng, &mut obs);
        let result = self.act_episode(env, rng, &mut obs, first);
        self.observation = obs;
        let episode = result?;
        // Returns, backwards over this episode's entries.
        let t = &mut self.trace;
        t.ret.resize(t.len(), 0.0);
        let mut g = 0.0f32;
        for e in (first..t.len()).rev() {
            g = t.reward[e] + t.discount[e] * g;
            t.ret[e] = g;
        }
        if !self.learns {
            self.forget_batch();
        } else if self.episodes % self.config.update_every == 0 {
            self.update(rng)?;
        }
        self.episodes += 1;
        Ok(episode)
    }

    /// Empties the batch and what the networks kept of it.
    fn forget_batch(&mut self) {
        self.trace.clear();
        self.actor.end_batch();
        self.critic.end_batch();
    }

    fn act_episode(
        &mut self,
        env: &mut dyn Environment,
        rng: &mut Rng,
        obs: &mut Observation,
        first: usize,
    ) -> Result<Episode, LearnError> {
        let gamma = self.config.gamma;
        let skip = self.config.fixed_steps == FixedSteps::Skip;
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
                    let forced = match &self.top_level {
                        None => None,
                        Some(fixed) => match fixed.choose(obs.index, previous) {
                            Some(o) if self.mask.get(o).is_some_and(|&m| m > 0.0) => Some(o),
                            chosen => {
                                return Err(LearnError::FixedTopLevel {
                                    episode: self.episodes,
                                    chosen: chosen.map(|o| self.options.options()[o].name.clone()),
                                    observation: obs.index,
                                })
                            }
                        },
                    };
                    let lone = allowed == 1 && self.config.single_option == SingleOption::Skip;
                    let sample = forced.is_none() && !lone;
                    let k = self.decide(obs, self.top_level_memory(previous), sample, forced, rng)?;
                    self.trace.reward.push(0.0);
                    self.trace.discount.push(1.0);
                    match self.options.output(k).choice {
                        Choice::Option(o) => current = Some(o),
                        Choice::Action(_) => unreachable!("the top-level mask only allows options"),
                    }
                    if let (Some(log), Some(option)) = (&mut self.decision_log, current) {
                        log.push(Decision::Top { observation: obs.index, previous, option });
                    }
                }
                Some(o) => {
                    let allowed = self.options.option_mask_at(o, obs, &mut self.mask);
                    if allowed == 0 {
                        return Err(LearnError::Uncovered {
                            episode: self.episodes,
                            option: self.options.options()[o].name.clone(),
                            observation: obs.index,
                        });
                    }
                    let t = &self.trace;
                    let fold = skip && allowed == 1 && t.len() > first;
                    let k = if fold {
                        self.mask.iter().position(|&m| m > 0.0).expect("one allowed output")
                    } else {
                        self.decide(obs, Some(o), allowed > 1, None, rng)?
                    };
                    let output = self.options.output(k);
                    let Choice::Action(a) = output.choice else { unreachable!("an option's mask only allows actions") };
                    if let Some(log) = &mut self.decision_log {
                        log.push(Decision::Step { option: o, observation: obs.index, action: a, end: output.end });
                    }
                    let step = env.step(a, rng, obs)?;
                    if let Some(log) = &mut self.option_log {
                        log.push(o);
                    }
                    let t = &mut self.trace;
                    if fold {
                        let e = t.len() - 1;
                        t.reward[e] += t.discount[e] * step.reward;
                        t.discount[e] *= gamma;
                    } else {
                        t.reward.push(step.reward);
                        t.discount.push(gamma);
                    }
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

    /// Samples an output under `self.mask` and records the decision, or,
    /// unless `sample`, takes `forced` (a fixed policy's choice) or the one
    /// allowed output, recorded as a decision that does not train the policy.
    fn decide(
        &mut self,
        obs: &Observation,
        option: Option<usize>,
        sample: bool,
        forced: Option<usize>,
        rng: &mut Rng,
    ) -> Result<usize, LearnError> {
        self.set_input(obs, option);
        let t = &mut self.trace;
        let e = t.len();
        t.inputs.extend_from_slice(&self.input);
        t.input_start.push(t.inputs.len() as u32);
        if !sample {
            // A state evolves through fixed decisions too.
            self.actor.act(t, e, None);
            let k = forced.unwrap_or_else(|| self.mask.iter().position(|&m| m > 0.0).expect("one allowed output"));
            t.chosen.push(k as u32);
            t.slot.push(NO_SLOT);
            return Ok(k);
        }
        self.actor.act(t, e, Some(&mut self.out));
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
        t.yhat.extend_from_slice(&self.out);
        Ok(k)
    }

    /// One update of the actor and the critic on the batch, then clears it.
    fn update(&mut self, rng: &mut Rng) -> Result<(), LearnError> {
        if self.trace.len() == 0 {
            return Ok(());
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
    fn actor_gradient(&mut self) -> UpdateStats {
        let n = self.trace.len();
        let m = self.out.len();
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

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::envs::{TreeMaze, TreeMazeConfig};
    use crate::nn::{lstm_reference, SparseInput};
    use crate::options::{InitiationSet, OptionDef, OptionPolicy, Termination};
    use crate::{Environment, Observation, Step};
    use rand::SeedableRng;

    /// One observation, one action; the reward of step t is t; ends after 3.
    struct Chain(usize);
    impl Environment for Chain {
        fn name(&self) -> &'static str {
            "chain"
        }
        fn n_features(&self) -> usize {
            1
        }
        fn n_actions(&self) -> usize {
            1
        }
        fn n_observations(&self) -> Option<usize> {
            Some(1)
        }
        fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
            self.0 = 0;
            o.set_one_hot(0);
        }
        fn step(&mut self, _: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
            self.0 += 1;
            o.set_one_hot(0);
            Ok(Step { reward: self.0 as f32, terminated: self.0 == 3, truncated: false })
        }
    }

    fn one_step_option() -> OptionSet {
        let o = OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
        OptionSet::new(1, vec![o], vec![InitiationSet::everywhere(1)]).unwrap()
    }

    #[test]
    fn returns_sum_later_rewards_and_discount_per_primitive_step() {
        for (gamma, expected) in [(1.0, [6.0, 6.0, 5.0, 5.0, 3.0, 3.0]), (0.5, [2.75, 2.75, 3.5, 3.5, 3.0, 3.0])] {
            let mut rng = Rng::seed_from_u64(0);
            let config = LearnerConfig { gamma, update_every: 1000, ..Default::default() };
            let mut l = Learner::new(one_step_option(), 1, config, &mut rng);
            l.episodes = 1; // no update after this episode
            l.learns = true; // nothing is learned here, but keep the trace to look at
            let ep = l.run_episode(&mut Chain(0), &mut rng).unwrap();
            assert_eq!(ep, Episode { ret: 6.0, length: 3 });
            assert_eq!(l.trace.discount, [1.0, gamma, 1.0, gamma, 1.0, gamma]);
            assert_eq!(l.trace.reward, [0.0, 1.0, 0.0, 2.0, 0.0, 3.0]);
            assert_eq!(l.trace.ret, expected, "gamma {gamma}");
            // Every decision here had one allowed output: the option's steps
            // are not sampled; the top level's, with one option left, are
            // (the published code), unless `single_option = "skip"`.
            let sampled: Vec<bool> = l.trace.slot.iter().map(|&s| s != NO_SLOT).collect();
            assert_eq!(sampled, [true, false, true, false, true, false]);
            let config = LearnerConfig { single_option: SingleOption::Skip, ..config };
            let mut l = Learner::new(one_step_option(), 1, config, &mut rng);
            l.episodes = 1;
            l.learns = true;
            l.run_episode(&mut Chain(0), &mut rng).unwrap();
            assert!(l.trace.slot.iter().all(|&s| s == NO_SLOT));
        }
    }

    /// `fixed_steps = "skip"` keeps only the top-level choices, with the same
    /// returns there as when every step is kept.
    #[test]
    fn skipped_fixed_steps_fold_into_the_decision_before_them() {
        // A three-step option: a fixed action, ending at the third step.
        #[derive(Debug)]
        struct Count;
        impl crate::options::Controller for Count {
            fn act(&self, _: &[f32]) -> usize {
                0
            }
            fn ends(&self, f: &[f32]) -> bool {
                f[0] == 1.0
            }
        }
        struct Steps(usize);
        impl Environment for Steps {
            fn name(&self) -> &'static str {
                "steps"
            }
            fn n_features(&self) -> usize {
                1
            }
            fn n_actions(&self) -> usize {
                1
            }
            fn n_observations(&self) -> Option<usize> {
                None
            }
            fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
                self.0 = 0;
                o.features[0] = 0.0;
            }
            fn step(&mut self, _: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
                self.0 += 1;
                // Ends the option on the third step of each block of three.
                o.features[0] = if self.0 % 3 == 2 { 1.0 } else { 0.0 };
                Ok(Step { reward: self.0 as f32, terminated: self.0 == 6, truncated: false })
            }
        }
        let c = crate::options::ControllerRef(std::sync::Arc::new(Count));
        let o = OptionDef {
            name: "c".into(),
            policy: OptionPolicy::Controller(c.clone()),
            termination: Termination::Controller(c),
        };
        let set = OptionSet::new(1, vec![o], vec![InitiationSet::everywhere(1)]).unwrap();
        for gamma in [1.0f32, 0.5] {
            let mut ret = [vec![], vec![]];
            for (i, fixed_steps) in [FixedSteps::Keep, FixedSteps::Skip].into_iter().enumerate() {
                let mut rng = Rng::seed_from_u64(0);
                let config = LearnerConfig { gamma, update_every: 1000, fixed_steps, ..Default::default() };
                let mut l = Learner::new(set.clone(), 1, config, &mut rng);
                l.episodes = 1;
                l.learns = true;
                let ep = l.run_episode(&mut Steps(0), &mut rng).unwrap();
                assert_eq!(ep, Episode { ret: 21.0, length: 6 });
                ret[i] = l.trace.ret.clone();
                if fixed_steps == FixedSteps::Skip {
                    // Two options of three steps: two choices, three rewards each.
                    let g2 = gamma * gamma;
                    assert_eq!(l.trace.reward, [1.0 + gamma * 2.0 + g2 * 3.0, 4.0 + gamma * 5.0 + g2 * 6.0]);
                    assert_eq!(l.trace.discount, [g2 * gamma, g2 * gamma]);
                }
            }
            assert_eq!(ret[0].len(), 8);
            assert_eq!([ret[0][0], ret[0][4]], [ret[1][0], ret[1][1]], "gamma {gamma}");
        }
        // What the top level reads after the first option ended (feature 0
        // is 0 there): an LSTM that skips reads the option's one-hot (input
        // 1), a memoryless network nothing.
        for (network, expected) in [(Network::Lstm, vec![(1, 1.0)]), (Network::Mlp, vec![])] {
            let mut rng = Rng::seed_from_u64(0);
            let config =
                LearnerConfig { update_every: 1000, fixed_steps: FixedSteps::Skip, network, ..Default::default() };
            let mut l = Learner::new(set.clone(), 1, config, &mut rng);
            l.episodes = 1;
            l.learns = true;
            l.run_episode(&mut Steps(0), &mut rng).unwrap();
            assert_eq!(l.trace.input(0), &[], "{network:?}: nothing ended before the first choice");
            assert_eq!(l.trace.input(1), expected.as_slice(), "{network:?}");
        }
    }

    fn learner_with_learned_options(seed: u64) -> (Learner, TreeMaze, Rng) {
        let mut rng = Rng::seed_from_u64(seed);
        let set = OptionSet::random_oois(4, 3, &mut rng);
        let config = LearnerConfig { hidden: 8, update_every: 1000, ..Default::default() };
        let env = TreeMaze::new(TreeMazeConfig { max_steps: 12, ..Default::default() });
        let l = Learner::new(set, env.n_features(), config, &mut rng);
        (l, env, rng)
    }

    /// The policy is σ(z) ∘ mask / Σ, computed here from the network's
    /// logits and the option set's mask, independently of `policy`.
    #[test]
    fn policy_is_the_masked_normalised_sigmoid() {
        let (mut l, _, _) = learner_with_learned_options(3);
        let mut obs = Observation { features: vec![0.0; 40], index: Some(7) };
        obs.features[7] = 1.0;
        let m = l.options.n_outputs();
        let mut p = vec![0.0; m];
        for (option, previous) in [(None, None), (None, Some(2)), (Some(1), None)] {
            l.policy(&obs, option, previous, &mut p);
            let mut mask = vec![0.0; m];
            match option {
                None => l.options.top_mask(Some(7), previous, &mut mask),
                Some(o) => l.options.option_mask(o, Some(7), &mut mask),
            };
            let mut input = vec![(7u32, 1.0f32)];
            if let Some(o) = option {
                input.push((40 + o as u32, 1.0));
            }
            let mut h = vec![0.0; 8];
            let mut z = vec![0.0; m];
            actor_mlp(&l).forward(&input, &mut h, &mut z);
            let yhat: Vec<f64> = z.iter().zip(&mask).map(|(z, m)| *m as f64 / (1.0 + (-*z as f64).exp())).collect();
            let s: f64 = yhat.iter().sum();
            for j in 0..m {
                assert!((p[j] as f64 - yhat[j] / s).abs() < 1e-6, "output {j}");
                if mask[j] == 0.0 {
                    assert_eq!(p[j], 0.0);
                }
            }
            assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            if option.is_none() {
                // The top level picks only options and never ends.
                assert!(p[4..].iter().all(|&x| x == 0.0));
            }
        }
    }

    /// An LSTM's `policy` reads each call as the next decision: the same
    /// call twice answers from two states, and `reset_policy` starts over.
    #[test]
    fn lstm_policy_is_stateful_until_reset() {
        for lstm_input in [LstmInput::Recurrent, LstmInput::Window] {
            let mut rng = Rng::seed_from_u64(3);
            let set = OptionSet::random_oois(4, 3, &mut rng);
            let config = LearnerConfig { network: Network::Lstm, lstm_units: 6, lstm_input, ..Default::default() };
            let mut l = Learner::new(set, 40, config, &mut rng);
            let mut obs = Observation { features: vec![0.0; 40], index: Some(7) };
            obs.features[7] = 1.0;
            let m = l.options.n_outputs();
            let (mut first, mut second, mut again) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
            l.policy(&obs, Some(1), None, &mut first);
            l.policy(&obs, Some(1), None, &mut second);
            l.reset_policy();
            l.policy(&obs, Some(1), None, &mut again);
            assert_ne!(first, second, "{lstm_input:?}: the second call reads the state the first left");
            assert_eq!(first, again, "{lstm_input:?}: reset_policy starts from the zero state");
        }
    }

    /// Decisions are sampled with the policy's probabilities.
    #[test]
    fn sampling_follows_the_policy() {
        let (mut l, _, mut rng) = learner_with_learned_options(4);
        let mut obs = Observation { features: vec![0.0; 40], index: Some(3) };
        obs.features[3] = 1.0;
        let m = l.options.n_outputs();
        let mut p = vec![0.0; m];
        l.policy(&obs, Some(0), None, &mut p);
        let mut counts = vec![0usize; m];
        let n = 60_000;
        for _ in 0..n {
            let allowed = l.options.option_mask(0, Some(3), &mut l.mask);
            let k = l.decide(&obs, Some(0), allowed > 1, None, &mut rng).unwrap();
            counts[k] += 1;
        }
        for j in 0..m {
            let f = counts[j] as f32 / n as f32;
            // 4.5 standard deviations of a binomial frequency.
            let tol = 4.5 * (p[j] * (1.0 - p[j]) / n as f32).sqrt() + 1e-6;
            assert!((f - p[j]).abs() <= tol, "output {j}: frequency {f}, probability {}", p[j]);
        }
    }

    /// The actor's gradient against central differences of the loss
    /// −1/(N·M) Σ_e A_e log(y_e[k_e] + 1e-8) recomputed from scratch, over a
    /// batch with learned top-level and option decisions.
    #[test]
    fn actor_gradient_matches_finite_differences() {
        for normalisation in [Normalisation::Decision, Normalisation::Batch] {
            check_actor_gradient(normalisation);
        }
    }

    fn check_actor_gradient(normalisation: Normalisation) {
        let (mut l, mut env, mut rng) = learner_with_learned_options(11);
        l.config.normalisation = normalisation;
        l.episodes = 1;
        for _ in 0..3 {
            l.run_episode(&mut env, &mut rng).unwrap();
        }
        let n = l.trace.len();
        let m = l.options.n_outputs();
        let learned: Vec<usize> = (0..n).filter(|&e| l.trace.slot[e] != NO_SLOT).collect();
        assert!(learned.len() > 5);
        let is_action = |e: usize| matches!(l.options.output(l.trace.chosen[e] as usize).choice, Choice::Action(_));
        assert!(learned.iter().any(|&e| is_action(e)), "option decisions are learned too");
        // Advantages from the critic, and masks from the stored decisions.
        let critic = critic_mlp(&l);
        let advantages: Vec<f64> = learned
            .iter()
            .map(|&e| {
                let mut h = vec![0.0; 8];
                let mut v = [0.0];
                critic.forward(l.trace.input(e), &mut h, &mut v);
                (l.trace.ret[e] - v[0]) as f64
            })
            .collect();
        let masks: Vec<Vec<f32>> = learned
            .iter()
            .map(|&e| {
                let s = l.trace.slot[e] as usize;
                l.trace.yhat[s * m..(s + 1) * m].iter().map(|&y| if y > 0.0 { 1.0 } else { 0.0 }).collect()
            })
            .collect();
        l.actor.zero_grad();
        l.actor_gradient();
        let analytic = l.actor.grads().to_vec();
        let actor = actor_mlp(&l);
        // Decision: y = ŷ / Σ_j ŷ_j per decision. Batch: y = ŷ / Σ_{e,j} ŷ_ej.
        let loss = |params: &[f64]| -> f64 {
            let yhats: Vec<Vec<f64>> = learned
                .iter()
                .enumerate()
                .map(|(i, &e)| {
                    let z = mlp_f64(&actor, params, l.trace.input(e));
                    z.iter().zip(&masks[i]).map(|(z, m)| *m as f64 / (1.0 + (-z).exp())).collect()
                })
                .collect();
            let batch: f64 = yhats.iter().flatten().sum();
            let mut total = 0.0;
            for (i, &e) in learned.iter().enumerate() {
                let s: f64 = match normalisation {
                    Normalisation::Decision => yhats[i].iter().sum(),
                    Normalisation::Batch => batch,
                };
                let k = l.trace.chosen[e] as usize;
                total -= advantages[i] * (yhats[i][k] / s + 1e-8).ln();
            }
            total / (n * m) as f64
        };
        let numeric = numeric_gradient_f64(&actor.params, loss);
        assert_gradients_match(&format!("actor, {normalisation:?}"), &analytic, &numeric, 1e-3, 1e-5);
    }

    /// A copy of the learner's memoryless policy network.
    fn actor_mlp(l: &Learner) -> Mlp {
        let (n_in, hidden, n_out) = l.actor_shape();
        let mut net = Mlp::new(n_in, hidden, n_out, &mut Rng::seed_from_u64(0));
        net.params.copy_from_slice(l.actor_params());
        net
    }

    /// A copy of the learner's memoryless value network.
    fn critic_mlp(l: &Learner) -> Mlp {
        let (n_in, hidden, _) = l.actor_shape();
        let mut net = Mlp::new(n_in, hidden, 1, &mut Rng::seed_from_u64(0));
        net.params.copy_from_slice(l.critic_params());
        net
    }

    /// `net`'s outputs at `x` in f64 with parameters `params` (the layout of
    /// [`Mlp`]: input-major `W1`, `b1`, `W2`, `b2`), with libm's tanh.
    fn mlp_f64(net: &Mlp, params: &[f64], x: &SparseInput) -> Vec<f64> {
        let (hd, od) = (net.hidden, net.output);
        let w1 = &params[hd.offset..hd.offset + hd.n_in * hd.n_out];
        let mut h = params[hd.offset + hd.n_in * hd.n_out..][..hd.n_out].to_vec();
        for &(i, v) in x {
            for j in 0..hd.n_out {
                h[j] += v as f64 * w1[i as usize * hd.n_out + j];
            }
        }
        h.iter_mut().for_each(|v| *v = v.tanh());
        let w2 = &params[od.offset..od.offset + od.n_in * od.n_out];
        let mut out = params[od.offset + od.n_in * od.n_out..][..od.n_out].to_vec();
        for i in 0..od.n_in {
            for k in 0..od.n_out {
                out[k] += h[i] * w2[i * od.n_out + k];
            }
        }
        out
    }

    /// Central differences in f64 (ε = 1e-6) of `loss` at `params`.
    fn numeric_gradient_f64(params: &[f32], loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
        numeric_gradient(params, 1e-6, loss)
    }

    /// Central differences of `loss` at `params` with step `eps`.
    fn numeric_gradient(params: &[f32], eps: f64, loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
        let mut p: Vec<f64> = params.iter().map(|&x| x as f64).collect();
        (0..p.len())
            .map(|i| {
                let keep = p[i];
                p[i] = keep + eps;
                let up = loss(&p);
                p[i] = keep - eps;
                let down = loss(&p);
                p[i] = keep;
                (up - down) / (2.0 * eps)
            })
            .collect()
    }

    /// Every parameter's analytic gradient within `rtol` of the numeric
    /// one, relative to the parameter's own gradient, with an absolute floor
    /// of `floor` times the largest gradient (below which an f32
    /// accumulation cannot be told from zero). A wrong sign fails wherever
    /// the gradient is above twice the floor; returns how many are, and
    /// requires them to be most of the non-zero gradients.
    fn assert_gradients_match(what: &str, analytic: &[f32], numeric: &[f64], rtol: f64, floor: f64) -> usize {
        let scale = numeric.iter().fold(0.0f64, |a, g| a.max(g.abs()));
        assert!(scale > 0.0, "{what}: the gradient is zero");
        let atol = floor * scale;
        let (mut checked, mut relative) = (0, 0);
        for (i, (&a, &n)) in analytic.iter().zip(numeric).enumerate() {
            let err = (a as f64 - n).abs();
            assert!(
                err <= rtol * n.abs() + atol,
                "{what}: param {i}: analytic {a}, numeric {n} (relative error {:.2e})",
                err / n.abs()
            );
            checked += (n.abs() > 2.0 * atol) as usize;
            relative += (n.abs() * rtol >= atol) as usize;
        }
        // Most exact zeros are the weights of inputs the batch never saw.
        let nonzero = numeric.iter().filter(|&&n| n != 0.0).count();
        eprintln!("{what}: of {nonzero} non-zero gradients, {checked} above the floor, {relative} checked to {rtol:e}");
        assert!(checked * 2 > nonzero, "{what}: only {checked} of {nonzero} non-zero gradients above the floor");
        checked
    }

    /// The gradient the critic's `fit` applied, read back from its step:
    /// with β1 = β2 = 0, ε = lr = 1, one Adam step moves each parameter by
    /// −g / (|g| + 1). `l.config` must make the fit one step.
    fn critic_fit_gradient(l: &mut Learner, rng: &mut Rng) -> Vec<f32> {
        let sgd = AdamConfig { learning_rate: 1.0, beta1: 0.0, beta2: 0.0, epsilon: 1.0 };
        l.critic_adam = Adam::new(l.critic_params().len(), sgd);
        let before = l.critic_params().to_vec();
        let trace = l.trace.clone();
        l.critic.fit(&trace, &l.config, &mut l.critic_adam, rng);
        before
            .iter()
            .zip(l.critic_params())
            .map(|(b, a)| {
                let step = (*a as f64 - *b as f64) as f32;
                -step / (1.0 - step.abs())
            })
            .collect()
    }

    /// The critic's gradient of the value loss (mean squared error to the
    /// returns over a minibatch) against central differences in f64. With
    /// β1 = β2 = 0, ε = lr = 1, one Adam step moves each parameter by
    /// −g / (|g| + 1), which gives back the gradient `train_critic` used.
    #[test]
    fn critic_gradient_matches_finite_differences() {
        let (mut l, mut env, mut rng) = learner_with_learned_options(12);
        l.episodes = 1;
        for _ in 0..3 {
            l.run_episode(&mut env, &mut rng).unwrap();
        }
        let n = l.trace.len();
        assert!(n > 10);
        l.config.critic_epochs = 1;
        l.config.critic_batch = n;
        let before = critic_mlp(&l);
        let returns = l.trace.ret.clone();
        let inputs: Vec<Vec<(u32, f32)>> = (0..n).map(|e| l.trace.input(e).to_vec()).collect();
        let analytic = critic_fit_gradient(&mut l, &mut rng);
        let loss = |params: &[f64]| -> f64 {
            let se: f64 = (0..n).map(|e| (mlp_f64(&before, params, &inputs[e])[0] - returns[e] as f64).powi(2)).sum();
            se / n as f64
        };
        let numeric = numeric_gradient_f64(&before.params, loss);
        // The step is read back from f32 parameters of order 0.1–1, so its
        // absolute precision is about 1e-7: a relative floor of 1e-4.
        assert_gradients_match("critic", &analytic, &numeric, 1e-3, 1e-4);
    }

    /// The recurrent actor's gradient (backpropagation through each episode)
    /// against central differences of the loss recomputed from scratch.
    #[test]
    fn recurrent_actor_gradient_matches_finite_differences() {
        let cases = [
            (Normalisation::Decision, LstmInput::Recurrent, Gate::Sigmoid),
            (Normalisation::Batch, LstmInput::Recurrent, Gate::Sigmoid),
            (Normalisation::Decision, LstmInput::Window, Gate::Sigmoid),
            (Normalisation::Batch, LstmInput::Window, Gate::Sigmoid),
            (Normalisation::Batch, LstmInput::Recurrent, Gate::HardSigmoid),
            (Normalisation::Batch, LstmInput::Window, Gate::HardSigmoid),
        ];
        for (normalisation, lstm_input, lstm_gate) in cases {
            let mut rng = Rng::seed_from_u64(13);
            let set = OptionSet::random_oois(3, 3, &mut rng);
            let config = LearnerConfig {
                network: Network::Lstm,
                lstm_units: 5,
                lstm_input,
                lstm_window: 4,
                lstm_gate,
                lstm_recurrent_init: RecurrentInit::Orthogonal,
                normalisation,
                update_every: 1000,
                ..Default::default()
            };
            let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 8, ..Default::default() });
            let mut l = Learner::new(set, env.n_features(), config, &mut rng);
            l.episodes = 1;
            for _ in 0..3 {
                l.run_episode(&mut env, &mut rng).unwrap();
            }
            let n = l.trace.len();
            let m = l.options.n_outputs();
            let (n_in, units, _) = l.actor_shape();
            let layer = Lstm { gate: lstm_gate, ..Lstm::new(n_in, units, 0) };
            let actor = LstmNet::with_layer(layer, m, &mut rng);
            let mut critic = LstmNet::with_layer(layer, 1, &mut rng);
            critic.params.copy_from_slice(l.critic_params());
            let actor_params = l.actor_params().to_vec();
            l.actor_gradient();
            let analytic = l.actor.grads().to_vec();
            let episodes: Vec<_> = l.trace.episodes().collect();
            assert_eq!(episodes.len(), 3);
            // The state at each entry through the reference LSTM (libm's
            // activations): over each episode, or each entry's padded window.
            let states = |net: &LstmNet, params: &[f32]| -> Vec<Vec<f32>> {
                let mut hs = vec![vec![]; n];
                for range in &episodes {
                    let caches = lstm_reference::run(&net.lstm, params, range.clone().map(|e| l.trace.input(e)));
                    for (e, c) in range.clone().zip(&caches) {
                        hs[e] = match lstm_input {
                            LstmInput::Recurrent => c.h.clone(),
                            LstmInput::Window => {
                                let first = range.start.max((e + 1).saturating_sub(4));
                                let pad = 4 - (e + 1 - first);
                                let empty: &SparseInput = &[];
                                let inputs =
                                    std::iter::repeat_n(empty, pad).chain((first..=e).map(|x| l.trace.input(x)));
                                lstm_reference::run(&net.lstm, params, inputs).pop().unwrap().h
                            }
                        };
                    }
                }
                hs
            };
            let values: Vec<f64> = states(&critic, &critic.params)
                .iter()
                .map(|h| {
                    let mut v = [0.0];
                    critic.output(h, &mut v);
                    v[0] as f64
                })
                .collect();
            let masks: Vec<Vec<f32>> = (0..n)
                .map(|e| match l.trace.slot[e] {
                    NO_SLOT => vec![],
                    s => l.trace.yhat[s as usize * m..(s as usize + 1) * m]
                        .iter()
                        .map(|&y| (y > 0.0) as u8 as f32)
                        .collect(),
                })
                .collect();
            let loss = |params: &[f32]| -> f64 {
                let mut net = actor.clone();
                net.params.copy_from_slice(params);
                let mut yhats: Vec<(usize, Vec<f64>)> = vec![];
                for (e, h) in states(&net, params).iter().enumerate() {
                    if l.trace.slot[e] == NO_SLOT {
                        continue;
                    }
                    let mut z = vec![0.0; m];
                    net.output(h, &mut z);
                    yhats.push((
                        e,
                        z.iter().zip(&masks[e]).map(|(z, k)| *k as f64 / (1.0 + (-*z as f64).exp())).collect(),
                    ));
                }
                let batch: f64 = yhats.iter().flat_map(|(_, y)| y).sum();
                let mut total = 0.0;
                for (e, y) in &yhats {
                    let s = if normalisation == Normalisation::Batch { batch } else { y.iter().sum() };
                    let k = l.trace.chosen[*e] as usize;
                    total -= (l.trace.ret[*e] as f64 - values[*e]) * (y[k] / s + 1e-8).ln();
                }
                total / (n * m) as f64
            };
            let numeric = numeric_gradient(&actor_params, 2e-3, |p: &[f64]| {
                loss(&p.iter().map(|&x| x as f32).collect::<Vec<f32>>())
            });
            // The LSTM runs in f32 here: differences of f32 losses over
            // 2ε = 4e-3 have a noise floor near 1e-4 of the largest gradient.
            let what = format!("{normalisation:?} {lstm_input:?} {lstm_gate:?}");
            assert_gradients_match(&what, &analytic, &numeric, 2e-2, 1e-3);
        }
    }

    /// The LSTM critics' fit: one Adam step (as in
    /// `critic_gradient_matches_finite_differences`) over one minibatch of
    /// every window of the batch (the padding chain shared), or over the
    /// one episode of the batch, against central differences of the mean
    /// squared error recomputed through the reference LSTM.
    #[test]
    fn lstm_critic_fit_matches_finite_differences() {
        for (lstm_input, episodes) in [(LstmInput::Window, 3), (LstmInput::Recurrent, 1)] {
            let mut rng = Rng::seed_from_u64(21);
            let set = OptionSet::random_oois(3, 3, &mut rng);
            let config = LearnerConfig {
                network: Network::Lstm,
                lstm_units: 4,
                lstm_input,
                lstm_window: 5,
                critic_epochs: 1,
                update_every: 1000,
                ..Default::default()
            };
            let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 9, ..Default::default() });
            let mut l = Learner::new(set, env.n_features(), config, &mut rng);
            l.episodes = 1;
            for _ in 0..episodes {
                l.run_episode(&mut env, &mut rng).unwrap();
            }
            let n = l.trace.len();
            l.config.critic_batch = n;
            let before = l.critic_params().to_vec();
            let (n_in, units, _) = l.actor_shape();
            let layer = Lstm::new(n_in, units, 0);
            let head = crate::nn::Dense::new(units, 1, layer.size());
            let trace = l.trace.clone();
            let analytic = critic_fit_gradient(&mut l, &mut rng);
            let loss = |params: &[f64]| -> f64 {
                let p: Vec<f32> = params.iter().map(|&x| x as f32).collect();
                let value = |inputs: Vec<&SparseInput>| {
                    let h = lstm_reference::run(&layer, &p, inputs).pop().unwrap().h;
                    let mut v = [0.0];
                    head.forward_dense(&p, &h, &mut v);
                    v[0] as f64
                };
                let se: f64 = (0..n)
                    .map(|e| {
                        let start = trace.episode_of(e);
                        let first = match lstm_input {
                            LstmInput::Window => start.max((e + 1).saturating_sub(5)),
                            LstmInput::Recurrent => start,
                        };
                        let pad = if lstm_input == LstmInput::Window { 5 - (e + 1 - first) } else { 0 };
                        let empty: &SparseInput = &[];
                        let inputs =
                            std::iter::repeat_n(empty, pad).chain((first..=e).map(|x| trace.input(x))).collect();
                        (value(inputs) - trace.ret[e] as f64).powi(2)
                    })
                    .sum();
                se / n as f64
            };
            // f32 forward passes: a wider step and looser tolerances than
            // the memoryless critic's f64 check.
            let numeric = numeric_gradient(&before, 2e-3, loss);
            assert_gradients_match(&format!("critic {lstm_input:?}"), &analytic, &numeric, 2e-2, 3e-4);
        }
    }

    /// A one-step bandit: option `a` earns 1, option `b` earns 0. The policy
    /// must come to prefer `a` and the baseline must predict its return.
    #[test]
    fn learns_a_bandit_and_its_baseline() {
        struct Bandit;
        impl Environment for Bandit {
            fn name(&self) -> &'static str {
                "bandit"
            }
            fn n_features(&self) -> usize {
                1
            }
            fn n_actions(&self) -> usize {
                2
            }
            fn n_observations(&self) -> Option<usize> {
                Some(1)
            }
            fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
                o.set_one_hot(0);
            }
            fn step(&mut self, a: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
                o.set_one_hot(0);
                Ok(Step { reward: if a == 0 { 1.0 } else { 0.0 }, terminated: true, truncated: false })
            }
        }
        let fixed = |name: &str, a| OptionDef {
            name: name.into(),
            policy: OptionPolicy::Fixed(vec![a]),
            termination: Termination::Always,
        };
        let set = OptionSet::new(2, vec![fixed("a", 0), fixed("b", 1)], vec![InitiationSet::everywhere(2); 2]).unwrap();
        let mut rng = Rng::seed_from_u64(2);
        let mut l = Learner::new(set, 1, LearnerConfig { update_every: 1, ..Default::default() }, &mut rng);
        let mut env = Bandit;
        for _ in 0..1500 {
            l.run_episode(&mut env, &mut rng).unwrap();
        }
        let obs = Observation { features: vec![1.0], index: Some(0) };
        let mut p = vec![0.0; 8];
        l.policy(&obs, None, None, &mut p);
        assert!(p[0] > 0.9, "P(a) = {}", p[0]);
        let v = l.value(&obs, None);
        assert!((v - p[0]).abs() < 0.1, "V(top) = {v} for an expected return of {}", p[0]);
    }

    /// A learner sets the thread's floating-point mode itself: a subnormal
    /// result is flushed to zero after `run_episode`, on a fresh thread that
    /// did not flush before (as in a library user's own thread).
    #[test]
    fn run_episode_flushes_subnormals_on_its_thread() {
        std::thread::spawn(|| {
            let tiny = || std::hint::black_box(1e-30f32) * std::hint::black_box(1e-10f32);
            assert!(tiny() > 0.0, "a new thread keeps subnormals");
            let mut rng = Rng::seed_from_u64(0);
            let mut l = Learner::new(one_step_option(), 1, LearnerConfig::default(), &mut rng);
            l.run_episode(&mut Chain(0), &mut rng).unwrap();
            #[cfg(target_arch = "x86_64")]
            assert_eq!(tiny(), 0.0, "after run_episode subnormals are flushed");
        })
        .join()
        .unwrap();
    }

    #[test]
    fn no_option_available_is_an_error_not_a_panic() {
        let o = OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
        let init = InitiationSet { at_start: true, after: vec![false], observations: None };
        let set = OptionSet::new(1, vec![o], vec![init]).unwrap();
        let mut rng = Rng::seed_from_u64(0);
        let mut l = Learner::new(set, 1, LearnerConfig::default(), &mut rng);
        let e = l.run_episode(&mut Chain(0), &mut rng).unwrap_err();
        assert!(e.to_string().contains("no option may start after option `o` ends"), "{e}");
    }
}
