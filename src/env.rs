//! The environment interface: a POMDP as seen by an agent.
//!
//! Shaped like Gymnasium's `Env`: [`Environment::reset`] starts an episode
//! and [`Environment::step`] applies one primitive action. Two signals end an
//! episode and are kept apart, as Gymnasium does: `terminated` (the task
//! reached a terminal state; nothing follows) and `truncated` (a time limit or
//! other outside cut). An option's *termination* is a third, unrelated signal:
//! it belongs to the agent's hierarchy, never to the environment, which knows
//! nothing of options.
//!
//! Observations are written into a caller-owned [`Observation`] so that a step
//! allocates nothing; an observation carries its feature vector and, for a
//! discrete environment, its index, which initiation sets and fixed option
//! policies may name.

use crate::Rng;

/// What the agent sees: a feature vector and, where the environment is
/// discrete, the observation's index in `0..n_observations`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// Features given to the networks, of length [`Environment::n_features`].
    pub features: Vec<f32>,
    /// Index of the observation, for environments with finitely many; a
    /// continuous environment may give a coarse label instead (Khepera: its
    /// QR reading), which initiation sets and hand-written top levels can
    /// name, while its `n_observations` stays `None`.
    pub index: Option<usize>,
}

impl Observation {
    /// An observation buffer sized for `env`.
    pub fn for_env(env: &dyn Environment) -> Observation {
        Observation { features: vec![0.0; env.n_features()], index: None }
    }

    /// Sets the features to the one-hot encoding of `index` (and the index).
    pub fn set_one_hot(&mut self, index: usize) {
        self.features.fill(0.0);
        self.features[index] = 1.0;
        self.index = Some(index);
    }
}

/// The outcome of one primitive action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Reward of the transition.
    pub reward: f32,
    /// The episode reached a terminal state of the task.
    pub terminated: bool,
    /// The episode was cut short (time limit); the state was not terminal.
    pub truncated: bool,
}

impl Step {
    /// True if the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An error from an environment; the learner reports it instead of panicking.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvError {
    /// An action index outside `0..n_actions`.
    #[error("{env}: action {action} is out of range (the environment has {n_actions} actions)")]
    ActionOutOfRange {
        /// Environment name.
        env: &'static str,
        /// The offending action.
        action: usize,
        /// The number of actions.
        n_actions: usize,
    },
    /// `step` after the episode ended, or before `reset`.
    #[error("{env}: step called on a finished episode; call reset first")]
    EpisodeOver {
        /// Environment name.
        env: &'static str,
    },
}

/// A partially observable environment with discrete actions.
///
/// Implementations must be deterministic given the RNG: the same seed gives
/// the same episode (checked for every built-in environment by
/// `tests/environments.rs`).
pub trait Environment: Send {
    /// A short name used in messages, such as `"treemaze"`.
    fn name(&self) -> &'static str;
    /// Length of the feature vector.
    fn n_features(&self) -> usize;
    /// Number of primitive actions.
    fn n_actions(&self) -> usize;
    /// Number of distinct observations, for a discrete environment.
    fn n_observations(&self) -> Option<usize>;
    /// Starts a new episode and writes its first observation.
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation);
    /// A short human-readable name of observation `index` (for `ooi explain`).
    fn observation_label(&self, index: usize) -> String {
        format!("x{index}")
    }
    /// A short human-readable name of action `action`.
    fn action_label(&self, action: usize) -> String {
        format!("a{action}")
    }
    /// Applies `action` and writes the next observation.
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError>;
}
