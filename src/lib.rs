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
//!   camera ([`envs::Khepera`]), which describes itself for a picture as a
//!   [`scene::Scene`]; an environment with structured observations describes
//!   them as parts ([`space::Part`], Gymnasium's spaces) and gets the features
//!   Python's learner gives the same space ([`space::ObservationSpace`]).
//! - [`OptionDef`], [`InitiationSet`], [`OptionSet`] (module [`options`]): the
//!   options ⟨π, I, β⟩ and the masks their initiation sets imply; an option's
//!   policy may be a table, learned, or a closed-loop [`options::Controller`];
//!   [`option_sets`] holds the paper's designs.
//! - [`Learner`] (module [`agent`]): the paper's policy-gradient learner, one
//!   network for the top level and all options, with a value baseline.
//! - [`action`]: action spaces, discrete or a box of reals, and
//!   [`action::ContinuousEnvironment`]; [`options::parametric`]: options that
//!   take a continuous argument θ when they start; [`agent::Cacla`] learns θ
//!   by CACLA while the paper's learner picks the options (issue 24, first
//!   slice: `docs/continuous.md`).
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
//! // The OOIs: after the option `0--` (the first goal bit was 0) ends, only
//! // its two children may start; this is the memory of the agent.
//! let named = |name: &str| options.options().iter().position(|o| o.name == name);
//! let mut mask = vec![0.0; options.n_outputs()];
//! options.top_mask(Some(0), named("0--"), &mut mask);
//! let allowed: Vec<&str> =
//!     options.options().iter().enumerate().filter(|(j, _)| mask[*j] > 0.0).map(|(_, o)| o.name.as_str()).collect();
//! assert_eq!(allowed, ["00-", "01-"]);
//!
//! // A memoryless learner over these options finds the optimum (8.2 in 19
//! // steps) in a few thousand episodes; it starts below 0.
//! let mut rng = Rng::seed_from_u64(1);
//! let mut learner = Learner::new(options, env.n_features(), LearnerConfig::default(), &mut rng);
//! let returns: Vec<f32> = (0..8_000).map(|_| learner.run_episode(&mut env, &mut rng).unwrap().ret).collect();
//! let mean = |r: &[f32]| r.iter().sum::<f32>() / r.len() as f32;
//! assert!(mean(&returns[..500]) < 0.0, "{}", mean(&returns[..500]));
//! assert!(mean(&returns[7_000..]) > 7.5, "{}", mean(&returns[7_000..]));
//! ```
#![deny(missing_docs)]

pub mod action;
pub mod agent;
pub mod bounds;
#[cfg(feature = "cli")]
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
pub mod progress;
pub mod scene;
pub mod solve;
pub mod space;
pub mod task;

pub use agent::{Decision, Episode, LearnError, Learner, LearnerConfig};
pub use env::{Environment, Observation, Rng, Step};
pub use experiment::Experiment;
pub use options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
pub use task::{Task, TaskKinds};
