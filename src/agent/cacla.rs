//! CACLA for the arguments of parametric options: the Continuous Actor
//! Critic Learning Automaton of van Hasselt & Wiering, "Reinforcement
//! Learning in Continuous Action Spaces" (IEEE ADPRL 2007), as the paper's
//! conclusion uses it ("using CACLA to implement parametric options, that
//! take continuous arguments when executed").
//!
//! The discrete choice of *which* option is the paper's learner, unchanged
//! ([`Learner`]: its network over the options with the OOI masks, REINFORCE
//! with the value baseline; `algorithm = "ppo"` takes the same calls but is
//! not tested here). CACLA learns *with which argument*:
//!
//! 1. **Actor.** One MLP from the observation's features (no option input)
//!    to a head of `d_ω` outputs per parametric option ω. Output `u` means
//!    `μ = c + h u`, with `c` and `h` the centre and half-width of θ's box:
//!    the network works in units of the box whatever its size. The output
//!    layer starts at zero: every mean at its box's centre.
//! 2. **Exploration.** When ω starts, `θ = clip(μ + σ h ε, low, high)`,
//!    `ε ~ N(0, I)`, with `σ` ([`CaclaConfig::sigma`], 0.1: a tenth of the
//!    half-width) fixed over training. θ is held while ω runs.
//! 3. **Critic.** The learner's value network, which REINFORCE fits to the
//!    Monte-Carlo returns of every decision. At the option's first step its
//!    input is `x ++ ω`, so `V(x, ω)` is the expected return of starting ω in
//!    `x` under the current arguments: the value of the choice whose argument
//!    is judged. After the option, `V(x′, ∅)` values the next top-level
//!    choice (0 if the episode terminated; `V(x′, ω)` if it was truncated
//!    while ω ran).
//! 4. **TD error of the choice.** When ω ends after `k` steps with rewards
//!    `r_0 … r_{k−1}`: `δ = Σ_i γ^i r_i + γ^k V(s′) − V(x, ω)`.
//! 5. **Update.** If `δ > 0` (the argument did better than expected), one
//!    Adam step on `½ ‖u(x) − (θ − c)/h‖²` over ω's head: the mean moves
//!    towards the θ it tried. If `δ ≤ 0`, nothing. (The original's rule,
//!    with Adam for its gradient step as the paper trains everything; its
//!    CACLA+Var variant, which repeats the step by δ's size, is not here.)
//!
//! The critic's inputs need [`Network::Mlp`] and `fixed_steps = "keep"`
//! (the option's first step is then an entry of the batch, which fits
//! `V(x, ω)`); other settings are refused ([`CaclaError`]).

use super::gaussian::standard_normal;
use super::ArgumentPolicy;
use super::{set_input, EnvRef, Episode, FixedSteps, Hierarchy, LearnError, Learner, LearnerConfig, Network};
use crate::action::{Bounds, ContinuousEnvironment};
use crate::env::Observation;
use crate::nn::{Adam, AdamConfig, Mlp};
use crate::options::parametric::{ContinuousOption, ContinuousOptions};
use crate::Rng;
use std::sync::Arc;

/// CACLA's settings: an experiment file's `[cacla]` table (and an agent's
/// `[agents.cacla]` over it).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaclaConfig {
    /// Hidden tanh units of the argument actor (20).
    pub hidden: usize,
    /// Adam's learning rate for the argument actor (0.0001). Measured on
    /// Dial ([`crate::envs::dial`]): at the paper's 0.001 the mean comes
    /// near θ* in 6,000 episodes but keeps jittering by up to 12% of it (each
    /// Adam step moves a weight by about the rate, however small the error);
    /// at 0.0001 it stays within 2.8% after 30,000.
    pub learning_rate: f32,
    /// Exploration: θ's standard deviation as a fraction of its box's
    /// half-width (0.1), fixed over training.
    pub sigma: f32,
    /// How the actor learns from the TD error δ of an option's choice
    /// (`"cacla"`, the default).
    pub rule: ArgumentRule,
}

impl Default for CaclaConfig {
    fn default() -> Self {
        CaclaConfig { hidden: 20, learning_rate: 0.0001, sigma: 0.1, rule: ArgumentRule::Cacla }
    }
}

/// The argument actor's update when an option ends with TD error δ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ArgumentRule {
    /// van Hasselt & Wiering's: if δ > 0, a step on `½ ‖u − t‖²` towards
    /// the θ tried, whatever δ's size; else nothing. It follows the arguments
    /// that do better than expected *more often than not*: where a faster
    /// θ usually gains a little and sometimes loses much (the wheel-speed
    /// robot's crashes), it drifts past the best mean.
    #[default]
    Cacla,
    /// The Gaussian policy's gradient: for every δ, a step on
    /// `δ · ½ ‖(u − t) / σ‖²` (the gradient of `−δ log N(θ; μ, σ)`): towards θ
    /// by δ's size when δ > 0, away from it when δ < 0, so that the mean
    /// follows the expected return (REINFORCE over the argument, with the
    /// critic as baseline).
    Gradient,
    /// θ is one more output of the learner's own network: a Gaussian head
    /// per parametric option, drawn at the top-level decision that starts
    /// it and trained with that decision by the learner's rule (the paper's
    /// REINFORCE or PPO, its ratio the joint one of the option and θ); while
    /// the option runs θ is an input of both networks, so that the critic is
    /// `V(x, ω, θ)`. The argument actor of the other rules is not used.
    Policy,
}

/// Settings CACLA cannot run with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CaclaError {
    /// The learner's network is not the memoryless MLP.
    #[error("network: parametric options need network = \"mlp\" (the critic reads V(x, ω) at the option's start)")]
    Network,
    /// The learner folds the options' fixed steps.
    #[error("fixed_steps: parametric options need fixed_steps = \"keep\" (the critic fits V(x, ω) on the option's first step)")]
    FixedSteps,
    /// A bad CACLA setting.
    #[error("{field} must be {expected}, found {found}")]
    Setting {
        /// The setting.
        field: &'static str,
        /// What it must be.
        expected: &'static str,
        /// What it is.
        found: f32,
    },
}

impl CaclaConfig {
    /// Whether CACLA can run with these settings over a top level
    /// configured as `learner`: the critic needs the memoryless MLP and the
    /// options' fixed steps kept, and `sigma`, `learning_rate` and `hidden`
    /// must be in range. The error names the key.
    pub fn check(&self, learner: &LearnerConfig) -> Result<(), CaclaError> {
        if self.rule == ArgumentRule::Policy {
            // The learner's own rule learns θ: no CACLA critic.
            return self.check_settings();
        }
        if learner.network != Network::Mlp {
            return Err(CaclaError::Network);
        }
        if learner.fixed_steps != FixedSteps::Keep {
            return Err(CaclaError::FixedSteps);
        }
        self.check_settings()
    }

    /// Whether `sigma`, `learning_rate` and `hidden` are in range, whatever
    /// the top level's settings.
    pub fn check_settings(&self) -> Result<(), CaclaError> {
        if !(self.sigma > 0.0 && self.sigma.is_finite()) {
            return Err(CaclaError::Setting { field: "sigma", expected: "a positive number", found: self.sigma });
        }
        if !(self.learning_rate >= 0.0 && self.learning_rate.is_finite()) {
            let found = self.learning_rate;
            return Err(CaclaError::Setting { field: "learning_rate", expected: "a number ≥ 0", found });
        }
        if self.hidden == 0 {
            return Err(CaclaError::Setting { field: "hidden", expected: "at least 1", found: 0.0 });
        }
        Ok(())
    }
}

/// Saved weights that do not fit a [`Cacla`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CaclaWeightsError {
    /// The top level's networks.
    #[error(transparent)]
    TopLevel(#[from] super::WeightsMismatch),
    /// The argument actor.
    #[error("the argument actor's weights have {found} parameters, this agent needs {needs}")]
    Arguments {
        /// Parameters given.
        found: usize,
        /// Parameters of this agent's actor.
        needs: usize,
    },
}

/// What CACLA did, since the learner was built.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CaclaStats {
    /// Parametric options that ended (or were cut by the episode's end).
    pub ended: usize,
    /// Of which with `δ > 0`: the actor stepped towards their θ.
    pub updates: usize,
}

/// A parametric option under way: what its update needs when it ends.
#[derive(Clone, Debug)]
struct Running {
    option: usize,
    /// The actor's input at the start (the features, sparse).
    input: Vec<(u32, f32)>,
    /// θ tried, in the head's units: `(θ − c) / h`.
    target: Vec<f32>,
    /// `V(x, ω)` at the start.
    value: f32,
    /// `Σ γ^i r_i` so far, and `γ^k`.
    ret: f32,
    discount: f32,
}

/// The argument actor of CACLA: what the learner's episode loop
/// ([`Learner::run`]) asks for a parametric option's θ when it starts, and
/// tells of every step, so that the rule runs when the option ends.
#[derive(Clone, Debug)]
pub(super) struct Arguments {
    config: CaclaConfig,
    /// Features → every parametric option's head.
    actor: Mlp,
    adam: Adam,
    /// Where option ω's head starts among the actor's outputs.
    heads: Vec<usize>,
    running: Option<Running>,
    stats: CaclaStats,
    /// The option [`Cacla::act`] last started with an argument, and θ.
    started: Option<(usize, Vec<f32>)>,
    // Scratch.
    h: Vec<f32>,
    dh: Vec<f32>,
    out: Vec<f32>,
    dout: Vec<f32>,
    input: Vec<(u32, f32)>,
}

impl Arguments {
    /// The actor for `options`' arguments: its hidden layer Glorot from
    /// `rng`, its output layer zero.
    fn new(options: &ContinuousOptions, n_features: usize, config: CaclaConfig, rng: &mut Rng) -> Arguments {
        let mut heads = Vec::with_capacity(options.options().len());
        let mut n_out = 0;
        for o in options.options() {
            heads.push(n_out);
            n_out += o.argument.dim();
        }
        let mut actor = Mlp::new(n_features, config.hidden, n_out.max(1), rng);
        // Every mean starts at its box's centre (u = 0): no argument is
        // favoured before anything is learned, so that the top level does
        // not learn to avoid an option whose first arguments were bad.
        let o = actor.output;
        actor.params[o.offset..o.offset + o.size()].fill(0.0);
        let adam =
            Adam::new(actor.params.len(), AdamConfig { learning_rate: config.learning_rate, ..Default::default() });
        Arguments {
            h: vec![0.0; config.hidden],
            dh: vec![0.0; config.hidden],
            out: vec![0.0; actor.n_out()],
            dout: vec![0.0; actor.n_out()],
            input: Vec::with_capacity(n_features),
            config,
            actor,
            adam,
            heads,
            running: None,
            stats: CaclaStats::default(),
            started: None,
        }
    }

    /// The hierarchy's [`ArgumentPolicy`] in training: θ drawn around the
    /// mean, the option's start kept for its update (`V(x, ω)` from
    /// `critic`).
    fn sampler<'a>(
        &'a mut self,
        critic: &'a mut dyn super::network::Network,
        n_features: usize,
    ) -> impl ArgumentPolicy + 'a {
        Sampler {
            actor: &self.actor,
            critic,
            heads: &self.heads,
            sigma: self.config.sigma,
            n_features,
            h: &mut self.h,
            out: &mut self.out,
            input: &mut self.input,
            running: &mut self.running,
        }
    }

    /// The actor's rule for the option `r` that ended with TD error `delta`
    /// ([`ArgumentRule`]): CACLA's, if `δ > 0`, one Adam step on
    /// `½ ‖u(x) − target‖²` over its head (gradient `u − target` there, 0 on
    /// the other heads); the gradient's, for any finite δ ≠ 0, the same
    /// times `δ / σ²`. Returns whether it stepped.
    fn update(&mut self, r: &Running, delta: f32) -> bool {
        // The output's gradient is `scale · (u − t)`.
        let scale = match self.config.rule {
            // NaN compares false: no step.
            ArgumentRule::Cacla if delta.partial_cmp(&0.0) == Some(std::cmp::Ordering::Greater) => 1.0,
            ArgumentRule::Gradient if delta.is_finite() && delta != 0.0 => {
                delta / (self.config.sigma * self.config.sigma)
            }
            _ => return false,
        };
        self.actor.forward(&r.input, &mut self.h, &mut self.out);
        self.dout.fill(0.0);
        let head = self.heads[r.option];
        for (i, &t) in r.target.iter().enumerate() {
            self.dout[head + i] = scale * (self.out[head + i] - t);
        }
        self.actor.backward(&r.input, &self.h, &self.dout, &mut self.dh);
        self.adam.step(&mut self.actor.params, &mut self.actor.grads);
        true
    }
}

impl super::ArgumentLearner for Arguments {
    fn start_episode(&mut self) {
        self.running = None;
    }

    fn argument(
        &mut self,
        critic: &mut dyn super::network::Network,
        n_features: usize,
        observation: &Observation,
        option: usize,
        bounds: &Bounds,
        theta: &mut [f32],
        rng: &mut Rng,
    ) {
        self.sampler(critic, n_features).argument(observation, option, bounds, theta, rng);
    }

    fn after_step(
        &mut self,
        act: &super::Act,
        reward: f32,
        gamma: f32,
        terminated: bool,
        done: bool,
        value: &mut dyn FnMut(Option<usize>) -> f32,
    ) {
        if let Some(r) = &mut self.running {
            r.ret += r.discount * reward;
            r.discount *= gamma;
        }
        if act.end || done {
            if let Some(r) = self.running.take() {
                let next = match (terminated, act.end) {
                    (true, _) => 0.0,
                    (false, true) => value(None),
                    (false, false) => value(Some(act.option)),
                };
                let delta = r.ret + r.discount * next - r.value;
                self.stats.ended += 1;
                if self.update(&r, delta) {
                    self.stats.updates += 1;
                }
            }
        }
    }
}

/// The paper's learner for the top level, and CACLA for the arguments of
/// parametric options, over an environment with continuous actions: one
/// [`Learner`], whose episode loop runs both action kinds, and the
/// argument actor it asks and tells.
#[derive(Clone, Debug)]
pub struct Cacla {
    learner: Learner,
    options: Arc<ContinuousOptions>,
    arguments: Arguments,
}

impl Cacla {
    /// A learner over `options` for observations of `n_features` features:
    /// the top level as `learner` configures it (built first, from `rng`,
    /// as [`Learner::new`]), then the argument actor (its hidden layer
    /// Glorot from `rng`, its output layer zero).
    pub fn new(
        options: ContinuousOptions,
        n_features: usize,
        learner: LearnerConfig,
        config: CaclaConfig,
        rng: &mut Rng,
    ) -> Result<Cacla, CaclaError> {
        // Without a parametric option the argument actor has nothing to
        // learn, and the critic's inputs need not be CACLA's.
        if options.options().iter().any(ContinuousOption::is_parametric) {
            config.check(&learner)?;
        } else {
            config.check_settings()?;
        }
        let options = Arc::new(options);
        let policy = config.rule == ArgumentRule::Policy;
        let mut learner = Learner::continuous(options.clone(), n_features, learner, policy, rng);
        // The arguments learn even where the top level has nothing to: the
        // batch is kept so that the critic is fitted.
        learner.learns = true;
        let arguments = Arguments::new(&options, n_features, config, rng);
        Ok(Cacla { learner, options, arguments })
    }

    /// The top level's learner (its networks, episodes, last update).
    pub fn learner(&self) -> &Learner {
        &self.learner
    }
    /// The options.
    pub fn options(&self) -> &ContinuousOptions {
        &self.options
    }
    /// Starts (`true`) or stops logging the option behind every primitive
    /// step of training ([`Cacla::take_option_log`]); changes nothing else.
    pub fn log_options(&mut self, on: bool) {
        self.learner.log_options(on);
    }
    /// The options logged since the last call, one per primitive step.
    pub fn take_option_log(&mut self) -> Vec<usize> {
        self.learner.take_option_log()
    }
    /// What CACLA did so far.
    pub fn stats(&self) -> CaclaStats {
        self.arguments.stats
    }
    /// The argument actor's parameters (flat, as `nn` lays them out).
    pub fn actor_params(&self) -> &[f32] {
        &self.arguments.actor.params
    }
    /// (inputs, hidden units, outputs) of the argument actor: the outputs
    /// are every parametric option's head in option order, `d_ω` each (1 if
    /// no option takes an argument).
    pub fn actor_shape(&self) -> (usize, usize, usize) {
        let a = &self.arguments.actor;
        (a.n_in(), a.n_hidden(), a.n_out())
    }
    /// The settings.
    pub fn config(&self) -> &CaclaConfig {
        &self.arguments.config
    }

    /// Replaces the top level's networks (as [`Learner::load_weights`]) and
    /// the argument actor's parameters by saved ones (a run's weights file,
    /// `experiment::results`); every size must match. Adam's moments start
    /// again: the weights are for acting, or for training on from them.
    pub fn load_weights(&mut self, actor: &[f32], critic: &[f32], arguments: &[f32]) -> Result<(), CaclaWeightsError> {
        let needs = self.arguments.actor.params.len();
        if arguments.len() != needs {
            return Err(CaclaWeightsError::Arguments { found: arguments.len(), needs });
        }
        self.learner.load_weights(actor, critic)?;
        self.arguments.actor.params.copy_from_slice(arguments);
        Ok(())
    }

    /// A copy that acts with the current policy and arguments and learns
    /// nothing (as [`Learner::frozen`]).
    pub fn frozen(&self) -> Cacla {
        let mut copy = self.clone();
        copy.learner = self.learner.frozen();
        copy.arguments.running = None;
        copy
    }

    /// The next continuous action at `observation` of the current policy,
    /// written to `action`, run step by step in `hierarchy` (a clone of the
    /// learner's [`Learner::hierarchy`], begun with
    /// [`Hierarchy::start_episode`] at each episode's start): the top level
    /// sampled from its policy (its most probable option with `greedy`),
    /// each parametric option's argument the actor's mean μ(x), no
    /// exploration. Learns nothing; [`Cacla::started`] then tells the
    /// argument of an option this step started.
    pub fn act(
        &mut self,
        hierarchy: &mut Hierarchy,
        observation: &Observation,
        greedy: bool,
        action: &mut [f32],
        rng: &mut Rng,
    ) -> Result<super::Act, LearnError> {
        let starting = hierarchy.current().is_none();
        let a = &mut self.arguments;
        a.started = None;
        let n_features = self.learner.n_features;
        let mut policy = super::Frozen { learner: &mut self.learner, greedy };
        let mut mean = Mean {
            actor: &a.actor,
            heads: &a.heads,
            n_features,
            h: &mut a.h,
            out: &mut a.out,
            input: &mut a.input,
            started: &mut a.started,
        };
        let act = hierarchy.act_continuous(observation, &mut policy, &mut mean, action, rng)?;
        if a.config.rule == ArgumentRule::Policy && starting {
            // The network drew θ (its mean) with the top-level choice.
            let bounds = &self.options.options()[act.option].argument;
            if bounds.dim() > 0 {
                let mut theta = vec![0.0; bounds.dim()];
                super::to_box(&self.learner.theta, bounds, &mut theta);
                bounds.clip(&mut theta);
                a.started = Some((act.option, theta));
            }
        }
        Ok(act)
    }

    /// The parametric option the last [`Cacla::act`] started, and the
    /// argument θ it gave it (`None` if that step continued an option or
    /// started one without argument).
    pub fn started(&self) -> Option<(usize, &[f32])> {
        self.arguments.started.as_ref().map(|(o, theta)| (*o, theta.as_slice()))
    }

    /// The actor's mean argument μ(x) of `option` at `observation`, clipped
    /// to its box, into `theta` (empty for an option without argument): the
    /// learned argument, as a greedy agent would take it.
    pub fn mean(&mut self, observation: &Observation, option: usize, theta: &mut [f32]) {
        let bounds = &self.options.options()[option].argument;
        if self.arguments.config.rule == ArgumentRule::Policy {
            self.learner.argument_mean(observation, option, bounds, theta);
            return;
        }
        let a = &mut self.arguments;
        let scratch = (&mut a.input, &mut a.h[..], &mut a.out[..]);
        let n = self.learner.n_features;
        draw_argument(&a.actor, &a.heads, n, scratch, observation, option, bounds, None, theta);
    }

    /// Whether the argument actor of CACLA's rules learns some option's θ
    /// (else every argument is the network's, `rule = "policy"`, or there
    /// is none): then the episodes run one environment at a time.
    pub fn uses_argument_actor(&self) -> bool {
        self.arguments.config.rule != ArgumentRule::Policy && self.options.options().iter().any(|o| o.is_parametric())
    }

    /// `n` lanes for [`Cacla::run_lanes`], as [`Learner::lanes`].
    pub fn lanes(&self, n: usize, rng: &mut Rng) -> super::Lanes {
        self.learner.lanes(n, rng)
    }

    /// Runs `episodes` more episodes over `envs` side by side, as
    /// [`Learner::run_continuous_lanes`]: for an agent whose arguments are
    /// the network's or who has none ([`Cacla::uses_argument_actor`] false);
    /// else [`LearnError::Lanes`].
    pub fn run_lanes(
        &mut self,
        lanes: &mut super::Lanes,
        envs: &mut [Box<dyn ContinuousEnvironment>],
        episodes: usize,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(usize, Episode) -> Result<(), LearnError>,
    ) -> Result<(), LearnError> {
        if self.uses_argument_actor() {
            return Err(LearnError::Lanes);
        }
        self.learner.run_continuous_lanes(lanes, envs, episodes, rng, on_episode)
    }

    /// The learner whose lanes ([`Learner::lane_act_continuous`],
    /// [`Learner::lane_step`]) a caller steps over environments of its own
    /// side by side (a Python vector env), under [`Cacla::run_lanes`]'s
    /// rule: for an agent without the argument actor; else
    /// [`LearnError::Lanes`].
    pub fn lanes_learner(&mut self) -> Result<&mut Learner, LearnError> {
        if self.uses_argument_actor() {
            return Err(LearnError::Lanes);
        }
        Ok(&mut self.learner)
    }

    /// Runs one episode, learning from it: the top level as
    /// [`Learner::run_episode`] does (its update every `update_every`
    /// episodes), each parametric option's argument by CACLA as it ends.
    pub fn run_episode(&mut self, env: &mut dyn ContinuousEnvironment, rng: &mut Rng) -> Result<Episode, LearnError> {
        let learns = self.arguments.config.rule != ArgumentRule::Policy;
        let arguments = learns.then_some(&mut self.arguments as &mut dyn super::ArgumentLearner);
        self.learner.run(EnvRef::Continuous(env), arguments, rng)
    }
}

/// The argument actor's mean as the hierarchy's [`ArgumentPolicy`] apart
/// from training: θ = μ(x), kept for [`Cacla::started`].
struct Mean<'a> {
    actor: &'a Mlp,
    heads: &'a [usize],
    n_features: usize,
    h: &'a mut [f32],
    out: &'a mut [f32],
    input: &'a mut Vec<(u32, f32)>,
    started: &'a mut Option<(usize, Vec<f32>)>,
}

impl ArgumentPolicy for Mean<'_> {
    fn argument(&mut self, observation: &Observation, option: usize, bounds: &Bounds, theta: &mut [f32], _: &mut Rng) {
        let scratch = (&mut *self.input, &mut *self.h, &mut *self.out);
        draw_argument(self.actor, self.heads, self.n_features, scratch, observation, option, bounds, None, theta);
        *self.started = Some((option, theta.to_vec()));
    }
}

/// θ of `option` at `observation`, into `theta`: the actor's mean, plus
/// `σ ε` (`ε ~ N(0, I)` from the RNG, in the head's units) with `noise`,
/// and `θ = c + h u` (`c`, `h` the box's centre and half-width) clipped to
/// `bounds`. The one place an argument is drawn, in training and apart from
/// it; leaves the actor's input for `observation` in `input`.
#[allow(clippy::too_many_arguments)]
fn draw_argument(
    actor: &Mlp,
    heads: &[usize],
    n_features: usize,
    scratch: (&mut Vec<(u32, f32)>, &mut [f32], &mut [f32]),
    observation: &Observation,
    option: usize,
    bounds: &Bounds,
    mut noise: Option<(f32, &mut Rng)>,
    theta: &mut [f32],
) {
    let (input, h, out) = scratch;
    set_input(input, n_features, observation, None);
    actor.forward(input, h, out);
    let head = &out[heads[option]..heads[option] + theta.len()];
    // u (the mean, or a draw around it), then θ = c + h u in place.
    for (t, &m) in theta.iter_mut().zip(head) {
        *t = match &mut noise {
            Some((sigma, rng)) => m + *sigma * standard_normal(rng),
            None => m,
        };
    }
    for (i, t) in theta.iter_mut().enumerate() {
        let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
        *t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * *t;
    }
    bounds.clip(theta);
}

/// The argument actor as the hierarchy's [`ArgumentPolicy`] in training:
/// draws θ around the mean and keeps what the option's update will need.
struct Sampler<'a> {
    actor: &'a Mlp,
    critic: &'a mut dyn super::network::Network,
    heads: &'a [usize],
    sigma: f32,
    n_features: usize,
    h: &'a mut [f32],
    out: &'a mut [f32],
    input: &'a mut Vec<(u32, f32)>,
    running: &'a mut Option<Running>,
}

impl ArgumentPolicy for Sampler<'_> {
    fn argument(
        &mut self,
        observation: &Observation,
        option: usize,
        bounds: &Bounds,
        theta: &mut [f32],
        rng: &mut Rng,
    ) {
        let scratch = (&mut *self.input, &mut *self.h, &mut *self.out);
        let noise = Some((self.sigma, rng));
        draw_argument(self.actor, self.heads, self.n_features, scratch, observation, option, bounds, noise, theta);
        // The target is the θ tried, clipped, back in the head's units.
        let target = theta
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
                if hi > lo {
                    (2.0 * t - lo - hi) / (hi - lo)
                } else {
                    0.0
                }
            })
            .collect();
        let features = self.input.clone();
        set_input(self.input, self.n_features, observation, Some(option));
        let mut v = [0.0];
        self.critic.inspect(self.input, &mut v);
        *self.running = Some(Running { option, input: features, target, value: v[0], ret: 0.0, discount: 1.0 });
    }
}

/// For the Python package: acting as in training, learning nothing.
impl Cacla {
    /// As [`Cacla::act`], but a parametric option's θ is drawn as in training
    /// unless `greedy`: the next action at `observation`, written to `action`, run step by
    /// step in `hierarchy` (a clone of the learner's
    /// [`Learner::hierarchy`], begun with [`Hierarchy::start_episode`] at
    /// each episode's start), learning nothing: the top level as
    /// [`Learner::act`] chooses, a parametric option's θ drawn around the
    /// actor's mean as in training (`μ + σ h ε`, clipped), or the mean
    /// itself with `greedy`.
    pub fn act_sampling(
        &mut self,
        hierarchy: &mut Hierarchy,
        observation: &Observation,
        greedy: bool,
        rng: &mut Rng,
        action: &mut [f32],
    ) -> Result<super::Act, LearnError> {
        /// The actor's arguments, apart from training (no record is kept).
        struct Drawn<'a> {
            actor: &'a Mlp,
            heads: &'a [usize],
            sigma: f32,
            greedy: bool,
            n_features: usize,
            h: &'a mut [f32],
            out: &'a mut [f32],
            input: &'a mut Vec<(u32, f32)>,
        }
        impl ArgumentPolicy for Drawn<'_> {
            fn argument(
                &mut self,
                observation: &Observation,
                option: usize,
                bounds: &Bounds,
                theta: &mut [f32],
                rng: &mut Rng,
            ) {
                let scratch = (&mut *self.input, &mut *self.h, &mut *self.out);
                let noise = (!self.greedy).then_some((self.sigma, rng));
                let (actor, heads, n) = (self.actor, self.heads, self.n_features);
                draw_argument(actor, heads, n, scratch, observation, option, bounds, noise, theta);
            }
        }
        let a = &mut self.arguments;
        let mut arguments = Drawn {
            actor: &a.actor,
            heads: &a.heads,
            sigma: a.config.sigma,
            greedy,
            n_features: self.learner.n_features,
            h: &mut a.h,
            out: &mut a.out,
            input: &mut a.input,
        };
        let mut top = super::Frozen { learner: &mut self.learner, greedy };
        hierarchy.act_continuous(observation, &mut top, &mut arguments, action, rng)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::dial::{best_dial, Dial};
    use crate::option_sets::dial;
    use rand::SeedableRng;

    fn knob(y: usize) -> Observation {
        let mut obs = Observation { features: vec![0.0; 4], index: None };
        obs.set_one_hot(2 + y);
        obs
    }

    /// The rule against its definition, worked by hand on a fresh learner,
    /// whose output layer starts at zero (every mean at the box's centre, 2):
    /// δ ≤ 0 (or NaN) leaves every weight as it was. δ > 0 with θ = 2.5 (a
    /// target u = 0.25 in the head's units) is one Adam step on ½(u − 0.25)²
    /// over set-0's head: the gradient is −0.25 on its bias and −0.25 h_k on
    /// its weights, zero elsewhere (the hidden layer's, through the zero
    /// output weights, too). Adam's first step moves each weight by lr
    /// against its gradient's sign (`nn/adam.rs`), so set-0's mean becomes
    /// 2 + 2 lr (1 + Σ_k |h_k|), and set-1's stays 2.
    #[test]
    fn the_update_is_the_rule() {
        let mut rng = Rng::seed_from_u64(1);
        let lr = 0.01;
        let config = CaclaConfig { learning_rate: lr, ..Default::default() };
        let mut c = Cacla::new(dial::options(true), 4, LearnerConfig::default(), config, &mut rng).unwrap();
        let (set0, set1) = (2, 3);
        assert_eq!(c.arguments.heads, [0, 0, 0, 1], "one head of one output per parametric option");
        let obs = knob(0);
        let mut theta = [0.0];
        c.mean(&obs, set0, &mut theta);
        assert_eq!(theta, [2.0]);
        let mut input = vec![];
        set_input(&mut input, 4, &obs, None);
        let r = Running { option: set0, input: input.clone(), target: vec![0.25], value: 0.0, ret: 0.0, discount: 1.0 };
        let params = c.arguments.actor.params.clone();
        for delta in [-1.0, 0.0, f32::NAN] {
            assert!(!c.arguments.update(&r, delta), "δ = {delta}");
            assert_eq!(c.arguments.actor.params, params, "δ = {delta} leaves the actor");
        }
        let (mut h, mut out) = (vec![0.0; 20], vec![0.0; 2]);
        c.arguments.actor.forward(&input, &mut h, &mut out);
        let expected = 2.0 + 2.0 * lr * (1.0 + h.iter().map(|v| v.abs()).sum::<f32>());
        assert!(c.arguments.update(&r, 0.3));
        c.mean(&obs, set0, &mut theta);
        assert!((theta[0] - expected).abs() < 1e-5, "{} against {expected}", theta[0]);
        assert!(theta[0] > 2.0 && theta[0] < 2.5, "towards θ, not past it");
        c.mean(&obs, set1, &mut theta);
        assert_eq!(theta, [2.0]);
        // A second step with the same positive δ goes on towards θ.
        assert!(c.arguments.update(&r, 1e-6));
        c.mean(&obs, set0, &mut theta);
        assert!(theta[0] > expected && theta[0] < 2.5);
    }

    /// The gradient rule against its definition, on a fresh learner (every
    /// mean 2): the output's gradient is `δ (u − t) / σ²`, so a δ < 0 moves
    /// set-0's mean away from the θ tried and δ > 0 towards it (Adam's first
    /// step: by `2 lr (1 + Σ|h_k|)` either way); δ = 0 and NaN leave it.
    /// CACLA's rule ignores the δ < 0 that this one follows.
    #[test]
    fn the_gradient_rule_follows_the_sign_of_delta() {
        let lr = 0.01;
        let fresh = |rule| {
            let mut rng = Rng::seed_from_u64(1);
            let config = CaclaConfig { learning_rate: lr, rule, ..Default::default() };
            Cacla::new(dial::options(true), 4, LearnerConfig::default(), config, &mut rng).unwrap()
        };
        let obs = knob(0);
        let mut input = vec![];
        set_input(&mut input, 4, &obs, None);
        let r = Running { option: 2, input: input.clone(), target: vec![0.25], value: 0.0, ret: 0.0, discount: 1.0 };
        let mut c = fresh(ArgumentRule::Gradient);
        let params = c.arguments.actor.params.clone();
        for delta in [0.0, f32::NAN, f32::INFINITY] {
            assert!(!c.arguments.update(&r, delta), "δ = {delta}");
            assert_eq!(c.arguments.actor.params, params);
        }
        let (mut h, mut out) = (vec![0.0; 20], vec![0.0; 2]);
        c.arguments.actor.forward(&input, &mut h, &mut out);
        let step = 2.0 * lr * (1.0 + h.iter().map(|v| v.abs()).sum::<f32>());
        let mut theta = [0.0];
        assert!(c.arguments.update(&r, -0.5));
        c.mean(&obs, 2, &mut theta);
        assert!((theta[0] - (2.0 - step)).abs() < 1e-5, "away from θ = 2.5: {}", theta[0]);
        let mut c = fresh(ArgumentRule::Gradient);
        assert!(c.arguments.update(&r, 0.5));
        c.mean(&obs, 2, &mut theta);
        assert!((theta[0] - (2.0 + step)).abs() < 1e-5, "towards θ = 2.5: {}", theta[0]);
        let mut c = fresh(ArgumentRule::Cacla);
        assert!(!c.arguments.update(&r, -0.5), "CACLA ignores δ < 0");
        let rule: CaclaConfig = toml::from_str("rule = \"gradient\"").unwrap();
        assert_eq!(rule.rule, ArgumentRule::Gradient);
    }

    /// Settings CACLA cannot run with are errors naming the key.
    #[test]
    fn refused_settings_name_their_key() {
        let mut rng = Rng::seed_from_u64(1);
        let mut new =
            |l: LearnerConfig, c: CaclaConfig| Cacla::new(dial::options(true), 4, l, c, &mut rng).unwrap_err();
        let lstm = LearnerConfig { network: Network::Lstm, ..Default::default() };
        assert_eq!(new(lstm, CaclaConfig::default()), CaclaError::Network);
        let skip = LearnerConfig { fixed_steps: FixedSteps::Skip, ..Default::default() };
        assert_eq!(new(skip, CaclaConfig::default()), CaclaError::FixedSteps);
        let e = new(LearnerConfig::default(), CaclaConfig { sigma: 0.0, ..Default::default() });
        assert_eq!(e.to_string(), "sigma must be a positive number, found 0");
    }

    /// Apart from training, the arguments are the actor's means, told by
    /// `started` when an option with one starts, and nothing is learned;
    /// saved weights load back, and weights of another size are refused.
    #[test]
    fn acting_apart_from_training_uses_the_mean_and_weights_load_back() {
        let mut rng = Rng::seed_from_u64(2);
        let mut c =
            Cacla::new(dial::options(true), 4, LearnerConfig::default(), CaclaConfig::default(), &mut rng).unwrap();
        let mut env = Dial::new();
        for _ in 0..300 {
            c.run_episode(&mut env, &mut rng).unwrap();
        }
        let mut frozen = c.frozen();
        let params = frozen.actor_params().to_vec();
        let mut hierarchy = frozen.learner().hierarchy().clone();
        let mut obs = Observation { features: vec![0.0; 4], index: None };
        let mut action = [0.0];
        for e in 0..20 {
            hierarchy.start_episode(e);
            env.reset(&mut rng, &mut obs);
            // The report: no argument.
            let act = frozen.act(&mut hierarchy, &obs, false, &mut action, &mut rng).unwrap();
            assert!(act.option < 2 && frozen.started().is_none());
            assert_eq!(action, [if act.option == 0 { 1.0 } else { 3.0 }]);
            env.step(&action, &mut rng, &mut obs).unwrap();
            let act = frozen.act(&mut hierarchy, &obs, true, &mut action, &mut rng).unwrap();
            let (option, theta) = frozen.started().map(|(o, t)| (o, t.to_vec())).expect("a setter starts");
            assert_eq!(option, act.option);
            let mut mean = [0.0];
            frozen.mean(&obs, option, &mut mean);
            assert_eq!((&theta[..], action), (&mean[..], mean), "θ is the mean, acted as it is");
            assert!(env.step(&action, &mut rng, &mut obs).unwrap().terminated);
        }
        assert_eq!(frozen.actor_params(), params, "nothing learned");
        assert_eq!(frozen.stats(), c.stats(), "no CACLA update counted");
        let (inputs, hidden, outputs) = c.actor_shape();
        assert_eq!((inputs, hidden, outputs), (4, 20, 2));
        assert_eq!(params.len(), Mlp::n_params(inputs, hidden, outputs));
        let mut fresh =
            Cacla::new(dial::options(true), 4, LearnerConfig::default(), CaclaConfig::default(), &mut rng).unwrap();
        let (actor, critic) = (c.learner().actor_params().to_vec(), c.learner().critic_params().to_vec());
        let e = fresh.load_weights(&actor, &critic, &params[1..]).unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "the argument actor's weights have {} parameters, this agent needs {}",
                params.len() - 1,
                params.len()
            )
        );
        assert!(matches!(fresh.load_weights(&actor[1..], &critic, &params), Err(CaclaWeightsError::TopLevel(_))));
        fresh.load_weights(&actor, &critic, &params).unwrap();
        let (mut a, mut b) = ([0.0], [0.0]);
        for y in 0..2 {
            fresh.mean(&knob(y), 2, &mut a);
            c.mean(&knob(y), 2, &mut b);
            assert_eq!(a, b);
        }
    }

    /// Trains on Dial from `seed` for `episodes`; returns the learned dial
    /// of the option the greedy top level starts after reporting each cue,
    /// for each knob, minus θ*, relative to θ*: `[x][y]` (an error if the
    /// top level reports a cue wrong).
    pub(crate) fn dial_errors_with(
        seed: u64,
        episodes: usize,
        lr: f32,
        actor_lr: f32,
        sigma: f32,
    ) -> Result<[[f32; 2]; 2], String> {
        let mut rng = Rng::seed_from_u64(seed);
        let learner = LearnerConfig { hidden: 16, learning_rate: lr, ..Default::default() };
        let config = CaclaConfig { learning_rate: actor_lr, sigma, ..Default::default() };
        let mut c = Cacla::new(dial::options(true), 4, learner, config, &mut rng).unwrap();
        let mut env = Dial::new();
        for _ in 0..episodes {
            c.run_episode(&mut env, &mut rng).unwrap();
        }
        let mut errors = [[0.0; 2]; 2];
        let mut p = vec![0.0; c.learner.options().n_outputs()];
        for (x, row) in errors.iter_mut().enumerate() {
            let mut cue = Observation { features: vec![0.0; 4], index: None };
            cue.set_one_hot(x);
            c.learner.policy(&cue, None, None, &mut p);
            let report = if p[0] > p[1] { 0 } else { 1 };
            if report != x {
                return Err(format!("seed {seed}: the top level reports cue {x} as {report} ({p:?})"));
            }
            for (y, e) in row.iter_mut().enumerate() {
                let mut theta = [0.0];
                c.mean(&knob(y), 2 + report, &mut theta);
                *e = (theta[0] - best_dial(x, y)) / best_dial(x, y);
            }
        }
        Ok(errors)
    }

    /// The closing test: in every one of 20 seeded runs of 30,000
    /// episodes (about 4 s in all with `--profile ci`), the greedy top level
    /// reports each cue right and the learned dial of the option it starts
    /// is within 5% of θ*(x, y) for all four (x, y). Measured: the worst of
    /// the 80 relative errors 2.8% (seed 4, θ*(0, 0) = 1); the actor's mean
    /// before learning (2, the box's centre) is off by 100%, 11%, 20% and 39%.
    #[test]
    fn cacla_learns_dial_in_20_runs() {
        for seed in 1..=20 {
            let e = dial_errors_with(seed, 30_000, 0.003, 0.0001, 0.1).unwrap();
            assert!(e.iter().flatten().all(|v| v.abs() < 0.05), "seed {seed}: relative errors {e:?}");
        }
    }

    /// A fresh learner over Dial's options with `rule` (every mean at 2).
    fn fresh(rule: ArgumentRule) -> Cacla {
        let mut rng = Rng::seed_from_u64(1);
        let config = CaclaConfig { rule, ..Default::default() };
        Cacla::new(dial::options(true), 4, LearnerConfig::default(), config, &mut rng).unwrap()
    }

    /// When a parametric option ends, `δ = Σ_i γ^i r_i + γ^k V(s′) − V(x,
    /// ω)`, with V(s′) 0 if the episode terminated, `V(x′, ∅)` if the
    /// option ended, `V(x′, ω)` if the episode was cut while it ran;
    /// CACLA steps iff δ > 0. Two steps of rewards 1 and 2 at γ = 0.5 (a
    /// return of 2, then γ² = 0.25), V(x′, ∅) = 4 and V(x′, ω) = 8: δ is 3,
    /// 2 or 4 minus V(x, ω); each is tried with V(x, ω) 0.05 below it
    /// (a step) and 0.05 above (none). An episode's start forgets an option
    /// under way.
    #[test]
    fn the_td_error_of_an_option_is_its_return_plus_the_next_value_minus_its_own() {
        use super::super::{Act, ArgumentLearner};
        let mut c = fresh(ArgumentRule::Cacla);
        let a = &mut c.arguments;
        let mut input = vec![];
        set_input(&mut input, 4, &knob(0), None);
        let start =
            |value| Running { option: 2, input: input.clone(), target: vec![0.25], value, ret: 0.0, discount: 1.0 };
        let mut value = |o: Option<usize>| match o {
            None => 4.0,
            Some(2) => 8.0,
            Some(o) => panic!("V of option {o}"),
        };
        let act = |end| Act { option: 2, action: 0, end, sampled: false };
        // (terminated, the option ends, the episode is done, the total).
        for (terminated, end, done, total) in
            [(false, true, false, 3.0), (true, false, true, 2.0), (false, false, true, 4.0)]
        {
            for (offset, steps) in [(-0.05, true), (0.05, false)] {
                a.running = Some(start(total + offset));
                let before = a.stats;
                a.after_step(&act(false), 1.0, 0.5, false, false, &mut value);
                assert_eq!(a.stats, before, "the option runs on");
                let r = a.running.as_ref().expect("under way");
                assert_eq!((r.ret, r.discount), (1.0, 0.5));
                a.after_step(&act(end), 2.0, 0.5, terminated, done, &mut value);
                assert!(a.running.is_none());
                let want = CaclaStats { ended: before.ended + 1, updates: before.updates + steps as usize };
                assert_eq!(a.stats, want, "terminated {terminated}, end {end}, V(x, ω) = {}", total + offset);
            }
        }
        assert_eq!(a.stats, CaclaStats { ended: 6, updates: 3 });
        a.running = Some(start(0.0));
        a.start_episode();
        assert!(a.running.is_none(), "an episode starts with no option under way");
    }

    /// Two options that act their argument, anywhere: `p` over [1, 5] and
    /// `q` over the box from `q_low` to `q_high`, under actions in [0, 1].
    fn p_and_q(q_low: [f32; 2], q_high: [f32; 2]) -> ContinuousOptions {
        use crate::options::parametric::ActArgument;
        use crate::options::InitiationSet;
        let p = ContinuousOption::new("p", vec![1.0], vec![5.0], Arc::new(ActArgument)).unwrap();
        let q = ContinuousOption::new("q", q_low.to_vec(), q_high.to_vec(), Arc::new(ActArgument)).unwrap();
        let actions = Bounds::new("actions", vec![0.0], vec![1.0]).unwrap();
        ContinuousOptions::new(actions, vec![p, q], vec![InitiationSet::everywhere(2); 2]).unwrap()
    }

    /// θ drawn for a training step is `clip(c + h (u + σ ε))`, `u` the
    /// actor's output for the option's head, `ε` the RNG's next standard
    /// normals; its record keeps the features, the target `(θ − c) / h` (0
    /// where the box is a point) and `V(x, ω)` from the critic. The mean
    /// apart from training is `clip(c + h u)`. Options over boxes [1, 5] and
    /// [−2, 0] × [3, 3], the actor's weights moved off their zero start.
    #[test]
    fn an_argument_is_the_box_centre_plus_half_width_times_the_draw() {
        use super::super::ArgumentLearner;
        use rand::Rng as _;
        let options = p_and_q([-2.0, 3.0], [0.0, 3.0]);
        let mut rng = Rng::seed_from_u64(3);
        let config = CaclaConfig { sigma: 0.3, hidden: 5, ..Default::default() };
        let mut c = Cacla::new(options.clone(), 3, LearnerConfig::default(), config, &mut rng).unwrap();
        for w in c.arguments.actor.params.iter_mut() {
            *w += rng.random_range(-0.5..0.5f32);
        }
        let obs = Observation { features: vec![1.0, 0.0, 0.5], index: None };
        let mut features = vec![];
        set_input(&mut features, 3, &obs, None);
        let (mut h, mut u) = (vec![0.0; 5], vec![0.0; 3]);
        c.arguments.actor.forward(&features, &mut h, &mut u);
        assert_eq!(c.arguments.heads, [0, 1]);
        let clip = |v: f32, lo: f32, hi: f32| v.clamp(lo, hi);
        // The means.
        let mut theta = vec![0.0];
        c.mean(&obs, 0, &mut theta);
        assert!((theta[0] - clip(3.0 + 2.0 * u[0], 1.0, 5.0)).abs() < 1e-6, "{theta:?}, u = {u:?}");
        assert!(theta[0] != 3.0, "the mean is off the centre");
        let mut theta = vec![0.0; 2];
        c.mean(&obs, 1, &mut theta);
        assert!((theta[0] - clip(-1.0 + u[1], -2.0, 0.0)).abs() < 1e-6 && theta[1] == 3.0, "{theta:?}");
        // Draws, replayed.
        for option in [0, 1, 0, 1] {
            let bounds = options.options()[option].argument.clone();
            let d = bounds.dim();
            let mut replay = rng.clone();
            let mut theta = vec![0.0; d];
            let critic = c.learner.critic.as_mut();
            c.arguments.argument(critic, 3, &obs, option, &bounds, &mut theta, &mut rng);
            let r = c.arguments.running.clone().expect("the draw is kept");
            assert_eq!((r.option, &r.input, r.ret, r.discount), (option, &features, 0.0, 1.0));
            for i in 0..d {
                let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
                let x = u[c.arguments.heads[option] + i] + 0.3 * standard_normal(&mut replay);
                let want = clip(0.5 * (lo + hi) + 0.5 * (hi - lo) * x, lo, hi);
                assert!((theta[i] - want).abs() < 1e-5, "option {option}, θ[{i}] = {}, want {want}", theta[i]);
                let target = if hi > lo { (theta[i] - 0.5 * (lo + hi)) / (0.5 * (hi - lo)) } else { 0.0 };
                assert!((r.target[i] - target).abs() < 1e-5, "option {option}, target[{i}] = {}", r.target[i]);
            }
            let mut with_option = vec![];
            set_input(&mut with_option, 3, &obs, Some(option));
            let mut v = [0.0];
            c.learner.critic.inspect(&with_option, &mut v);
            assert_eq!(r.value, v[0], "V(x, ω)");
        }
    }

    /// The output's gradient of an update is `u − t` over the option's head
    /// and 0 on the other heads under CACLA's rule, `δ / σ² (u − t)` under
    /// the gradient's (the gradients of `½ ‖u − t‖²` and of `δ log N(θ; μ,
    /// σ²)` in the head's units): options over [1, 5] and a box of two,
    /// [−2, 0] × [1, 3], the second's head outputs 1 and 2, the actor's
    /// weights moved off their zero start.
    #[test]
    fn an_update_s_output_gradient_is_that_of_its_rule() {
        use rand::Rng as _;
        let options = p_and_q([-2.0, 1.0], [0.0, 3.0]);
        for (rule, delta, scale) in
            [(ArgumentRule::Cacla, 0.7, 1.0), (ArgumentRule::Gradient, -0.5, -0.5 / (0.3 * 0.3))]
        {
            let mut rng = Rng::seed_from_u64(4);
            let config = CaclaConfig { sigma: 0.3, hidden: 5, rule, ..Default::default() };
            let mut c = Cacla::new(options.clone(), 3, LearnerConfig::default(), config, &mut rng).unwrap();
            for w in c.arguments.actor.params.iter_mut() {
                *w += rng.random_range(-0.5..0.5f32);
            }
            let obs = Observation { features: vec![0.5, 1.0, 0.0], index: None };
            let mut input = vec![];
            set_input(&mut input, 3, &obs, None);
            let (mut h, mut u) = (vec![0.0; 5], vec![0.0; 3]);
            c.arguments.actor.forward(&input, &mut h, &mut u);
            assert!(u.iter().all(|&v| v != 0.0) && u[1] != u[2], "{u:?}");
            let target = vec![0.5, -0.25];
            let r = Running { option: 1, input, target: target.clone(), value: 0.0, ret: 0.0, discount: 1.0 };
            assert!(c.arguments.update(&r, delta));
            let want = [0.0, scale * (u[1] - target[0]), scale * (u[2] - target[1])];
            for (d, w) in c.arguments.dout.iter().zip(want) {
                assert!((d - w).abs() < 1e-5 * (1.0 + w.abs()), "{rule:?}: {:?} against {want:?}", c.arguments.dout);
            }
        }
    }

    /// Every setting out of range is refused by its key; with `rule =
    /// "policy"` the critic's settings do not matter (no CACLA critic), its
    /// own still do.
    #[test]
    fn each_setting_out_of_range_is_refused() {
        let ok = CaclaConfig::default();
        let field = |c: CaclaConfig| match c.check(&LearnerConfig::default()) {
            Err(CaclaError::Setting { field, .. }) => field,
            other => panic!("{c:?}: {other:?}"),
        };
        for sigma in [0.0, -0.1, f32::NAN, f32::INFINITY] {
            assert_eq!(field(CaclaConfig { sigma, ..ok }), "sigma", "σ = {sigma}");
        }
        for learning_rate in [-0.1, f32::NAN, f32::INFINITY] {
            assert_eq!(field(CaclaConfig { learning_rate, ..ok }), "learning_rate", "{learning_rate}");
        }
        assert_eq!(field(CaclaConfig { hidden: 0, ..ok }), "hidden");
        assert_eq!(ok.check(&LearnerConfig::default()), Ok(()));
        assert_eq!(CaclaConfig { learning_rate: 0.0, ..ok }.check(&LearnerConfig::default()), Ok(()));
        let policy = CaclaConfig { rule: ArgumentRule::Policy, ..ok };
        let lstm = LearnerConfig { network: Network::Lstm, fixed_steps: FixedSteps::Skip, ..Default::default() };
        assert_eq!(policy.check(&lstm), Ok(()));
        assert_eq!(ok.check(&lstm), Err(CaclaError::Network));
        assert!(matches!(
            CaclaConfig { sigma: 0.0, ..policy }.check(&lstm),
            Err(CaclaError::Setting { field: "sigma", .. })
        ));
    }

    /// Training on Dial: one CACLA record per episode (its setter ends
    /// with it), some stepping; the log of options has one per primitive
    /// step, a report then its setter; the accessors say what was built.
    #[test]
    fn training_counts_each_setter_and_logs_each_step() {
        let mut rng = Rng::seed_from_u64(4);
        let config = CaclaConfig { learning_rate: 0.001, sigma: 0.2, hidden: 7, rule: ArgumentRule::Cacla };
        let mut c = Cacla::new(dial::options(true), 4, LearnerConfig::default(), config, &mut rng).unwrap();
        assert_eq!(c.config(), &config);
        assert_eq!(c.options().options().len(), 4);
        assert!(c.uses_argument_actor());
        let mut env = Dial::new();
        c.log_options(true);
        for e in 0..50 {
            c.run_episode(&mut env, &mut rng).unwrap();
            let log = c.take_option_log();
            assert!(log.len() == 2 && log[0] < 2 && log[1] == log[0] + 2, "episode {e}: {log:?}");
        }
        let stats = c.stats();
        assert_eq!(stats, c.arguments.stats);
        assert!(stats.ended == 50 && stats.updates > 0 && stats.updates < 50, "{stats:?}");
        assert_eq!(c.actor_params(), &c.arguments.actor.params[..]);
        assert_eq!(c.learner().episodes(), 50);
    }

    /// Lanes are for an agent whose arguments are not the argument actor's:
    /// with `rule = "policy"` they run; with CACLA's rule over parametric
    /// options they are refused; without parametric options the actor is
    /// not used.
    #[test]
    fn lanes_run_only_without_the_argument_actor() {
        use crate::options::parametric::GaussianEnds;
        use crate::options::InitiationSet;
        let mut rng = Rng::seed_from_u64(5);
        let mut envs: Vec<Box<dyn ContinuousEnvironment>> = (0..2).map(|_| Box::new(Dial::new()) as _).collect();
        let mut c = fresh(ArgumentRule::Cacla);
        let mut lanes = c.lanes(2, &mut rng);
        assert_eq!(lanes.len(), 2);
        assert!(matches!(c.run_lanes(&mut lanes, &mut envs, 4, &mut rng, &mut |_, _| Ok(())), Err(LearnError::Lanes)));
        let mut p = fresh(ArgumentRule::Policy);
        assert!(!p.uses_argument_actor());
        let mut lanes = p.lanes(2, &mut rng);
        let mut ended = 0;
        p.run_lanes(&mut lanes, &mut envs, 4, &mut rng, &mut |_, e| {
            ended += 1;
            assert_eq!(e.length, 2);
            Ok(())
        })
        .unwrap();
        assert_eq!((ended, p.learner().episodes()), (4, 4));
        let gaussians = vec![ContinuousOption::gaussian("g", GaussianEnds::Always)];
        let options =
            ContinuousOptions::new(Dial::new().action_bounds().clone(), gaussians, vec![InitiationSet::everywhere(1)])
                .unwrap();
        let g = Cacla::new(options, 4, LearnerConfig::default(), CaclaConfig::default(), &mut rng).unwrap();
        assert!(!g.uses_argument_actor());
    }

    /// With `rule = "policy"` the network draws θ with the top-level choice:
    /// apart from training, `started` tells the setter's θ, the network's
    /// mean (`Cacla::mean`, off the centre once the network's weights
    /// move), and a report (no argument) starts none. `act_sampling`
    /// with `greedy` acts the argument actor's mean under CACLA's rule, and
    /// draws around it without.
    #[test]
    fn acting_tells_the_argument_of_either_rule() {
        use rand::Rng as _;
        let mut rng = Rng::seed_from_u64(6);
        let mut p = fresh(ArgumentRule::Policy);
        for w in p.learner.actor.params_mut() {
            *w += rng.random_range(-0.5..0.5f32);
        }
        let mut c = fresh(ArgumentRule::Cacla);
        for w in c.arguments.actor.params.iter_mut() {
            *w += rng.random_range(-0.5..0.5f32);
        }
        let mut env = Dial::new();
        let mut obs = Observation { features: vec![0.0; 4], index: None };
        let mut action = [0.0];
        for e in 0..10 {
            let mut hierarchy = p.learner().hierarchy().clone();
            hierarchy.start_episode(e);
            env.reset(&mut rng, &mut obs);
            let act = p.act(&mut hierarchy, &obs, true, &mut action, &mut rng).unwrap();
            assert!(act.option < 2 && p.started().is_none(), "a report: no argument");
            env.step(&action, &mut rng, &mut obs).unwrap();
            let act = p.act(&mut hierarchy, &obs, true, &mut action, &mut rng).unwrap();
            let (option, theta) = p.started().map(|(o, t)| (o, t.to_vec())).expect("a setter starts");
            let mut mean = [0.0];
            p.mean(&obs, option, &mut mean);
            assert_eq!((option, &theta[..]), (act.option, &mean[..]));
            assert!(mean[0] != 2.0, "the network's mean, not the centre");

            for greedy in [true, false] {
                let mut hierarchy = c.learner().hierarchy().clone();
                hierarchy.start_episode(e);
                env.reset(&mut rng, &mut obs);
                c.act_sampling(&mut hierarchy, &obs, true, &mut rng, &mut action).unwrap();
                env.step(&action, &mut rng, &mut obs).unwrap();
                let act = c.act_sampling(&mut hierarchy, &obs, greedy, &mut rng, &mut action).unwrap();
                let mut mean = [0.0];
                c.mean(&obs, act.option, &mut mean);
                assert!(mean[0] != 2.0, "the actor's mean, not the centre");
                assert_eq!(action == mean, greedy, "greedy {greedy}: {action:?} against the mean {mean:?}");
                assert!((0.0..=4.0).contains(&action[0]));
            }
        }
    }
}
