//! Why an agent could not be explained, shown or valued.

use crate::experiment::ExperimentError;
use crate::LearnError;
use std::path::{Path, PathBuf};

/// Why an agent could not be explained.
#[derive(Debug, thiserror::Error)]
pub enum ExplainError {
    /// A file of the results directory could not be read.
    #[error("{}: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The stored experiment file is not valid (or names a kind this program
    /// does not know).
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// No agent of that name.
    #[error("unknown agent `{agent}`; the experiment has: {known}")]
    UnknownAgent {
        /// The name asked for.
        agent: String,
        /// The experiment's agents.
        known: String,
    },
    /// The weights do not fit the agent.
    #[error("{}: {message}", path.display())]
    Weights {
        /// The weights file.
        path: PathBuf,
        /// What does not fit.
        message: String,
    },
    /// The weights file's header contradicts the agent the experiment builds
    /// (or is no weights file).
    #[error("{}: {source}", path.display())]
    Header {
        /// The weights file.
        path: PathBuf,
        /// The field and both values.
        source: crate::experiment::results::WeightsError,
    },
    /// The agent is no memoryless policy over (observation, option, previous
    /// option), so it has no finite chain to value or graph to draw.
    #[error("agent `{agent}` has no exact value or policy graph: {reason}")]
    NotMemoryless {
        /// Agent.
        agent: String,
        /// Why.
        reason: String,
    },
    /// The Monte-Carlo check would run longer than its bound.
    #[error("--episodes: {episodes} episodes of up to {horizon} steps (γ = {gamma}) are more than the limit of {limit} steps; use at most {} episodes", limit / *horizon as u64)]
    TooLong {
        /// Episodes asked for.
        episodes: usize,
        /// Steps per episode (γ^t < 10⁻⁹).
        horizon: usize,
        /// The discount.
        gamma: f64,
        /// [`super::trained::MAX_MONTE_CARLO_STEPS`].
        limit: u64,
    },
    /// Replaying the agent failed.
    #[error("replaying agent `{agent}`, run {run}: {source}")]
    Replay {
        /// Agent.
        agent: String,
        /// Run.
        run: usize,
        /// The cause.
        source: LearnError,
    },
}

pub(super) fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ExplainError> {
    let fail = |message: String| ExplainError::Read { path: path.to_path_buf(), message };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| fail(e.to_string()))
}
