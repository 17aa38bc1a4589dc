//! Experiments: the file schema, the seeded parallel runner, results and
//! plots.
//!
//! An experiment file ([`schema`]) names an environment, the learner's
//! hyperparameters and the agents to compare. [`run`] trains every
//! (agent, run) pair on a thread pool, each run seeded from
//! (experiment seed, agent name, run index) alone, so results do not depend on
//! the number of threads. Results are written as they finish and never
//! overwritten ([`results`]); [`plot`] draws the mean curves with a band.

pub mod behaviour;
pub mod claim;
pub mod merge;
pub mod options_file;
pub mod plot;
#[cfg(feature = "plots")]
pub mod render;
pub mod report;
pub mod results;
mod runner;
pub mod schema;
pub mod shard;

pub use merge::{merge, MergeError};
// The old name of `train_run`, from when only `benches/` and `ooi bench`
// called it: kept so that callers of 0.1 still build, hidden from the
// documentation; new code calls `train_run`.
#[doc(hidden)]
pub use runner::train_run as train_run_for_bench;
pub use runner::{
    new_agent_learner, new_cacla, new_learner, run, run_seed, run_shared, train_run, AgentLearner, Report, RunError,
    RunOptions, Workers,
};
pub use schema::{
    Agent, AgentOptions, Experiment, ExperimentError, RandomOois, DEFAULT_OPTIONS, MAX_EPISODES, MAX_RUNS,
};
pub use shard::{Shard, ShardError};
