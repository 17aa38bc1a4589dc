//! Why an episode, an update or a load of weights could not go on.

use crate::action::ActionError;
use crate::env::EnvError;

/// Why an episode or an update could not go on.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LearnError {
    /// The environment refused an action.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A continuous environment refused an action.
    #[error(transparent)]
    Action(#[from] ActionError),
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
    /// Environments side by side for an agent whose arguments CACLA's
    /// actor learns, which follows one option at a time.
    #[error("CACLA's argument actor learns from one environment at a time: train on one, or learn θ with the network (rule = \"policy\")")]
    Lanes,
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
