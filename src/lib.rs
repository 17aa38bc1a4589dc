//! # ooi: options with Option-Observation Initiation Sets
//!
//! Reinforcement learning in POMDPs with memoryless options whose initiation
//! sets depend on the observation *and the option that just ended*
//! (Steckelmacher et al., AAAI 2018). With such OOIs a memoryless top-level
//! policy over memoryless options is as expressive as a finite state
//! controller.
//!
//! The pieces, each one concept, each arrow one way:
//!
//! - [`Environment`] (module [`env`](mod@env)): a Gymnasium-shaped POMDP;
//!   [`envs`] holds the paper's, and the robot task as a simulation with a
//!   camera ([`envs::Khepera`]).
//! - [`OptionDef`], [`InitiationSet`], [`OptionSet`] (module [`options`]): the
//!   options ⟨π, I, β⟩ and the masks their initiation sets imply; an option's
//!   policy may be a table, learned, or a closed-loop [`options::Controller`];
//!   [`option_sets`] holds the paper's designs.
//! - [`Learner`] (module [`agent`]): the paper's policy-gradient learner, one
//!   network for the top level and all options, with a value baseline.
//! - [`nn`]: the dense layers and Adam it is built on.
//! - [`experiment`]: experiment files, the parallel seeded runner, results and
//!   plots.
//!
//! ```
//! use ooi::{envs::{TreeMaze, TreeMazeConfig}, option_sets, Environment, Learner, LearnerConfig, Rng};
//! use rand::SeedableRng;
//!
//! let config = TreeMazeConfig::default();
//! let mut env = TreeMaze::new(config);
//! let options = option_sets::treemaze::fourteen(&config);
//! let mut rng = Rng::seed_from_u64(1);
//! let mut learner = Learner::new(options, env.n_features(), LearnerConfig::default(), &mut rng);
//! for _ in 0..20 {
//!     let episode = learner.run_episode(&mut env, &mut rng).unwrap();
//!     assert!(episode.length >= 19);
//! }
//! ```
#![deny(missing_docs)]

pub mod agent;
pub mod cli;
pub mod env;
pub mod envs;
pub mod evaluate;
pub mod experiment;
pub mod explain;
pub mod fsc;
pub mod nn;
pub mod option_sets;
pub mod options;
pub mod pomdp;
pub mod task;

pub use agent::{Decision, Episode, LearnError, Learner, LearnerConfig};
pub use env::{Environment, Observation, Rng, Step};
pub use experiment::Experiment;
pub use options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
pub use task::{Task, TaskKinds};
