//! The experiment file: TOML, read once and validated at the edge.
//!
//! ```toml
//! name = "treemaze"            # names the results directory
//! runs = 20                    # independent runs per agent
//! episodes = 20000             # episodes per run
//! seed = 1                     # with the agent and run index, seeds each run
//!
//! [environment]
//! kind = "treemaze"            # and the environment's own parameters
//! corridor = 5
//! height = 3
//!
//! [learner]                    # optional; the paper's defaults
//! learning_rate = 0.001
//!
//! [[agents]]
//! name = "ooi-14"
//! options = "treemaze-14"      # a built-in option set of the environment
//! oois = "designed"            # "designed" (the set's OOIs) or "none"
//! # after = { "0--" = ["00-", "01-"], … }   # or your own OOIs: which options
//! # start = ["0--", "1--"]                   # may follow each one, and start
//! ```
//!
//! With `after`, every option of the set must be listed, and options missing
//! from `start` may not begin an episode (all may, if `start` is absent).
//! `[agents.in]` restricts where an option may start: `up = ["corridor"]`.
//!
//! Options may also be written in the file, for any discrete environment
//! (see [`super::options_file`]), and agents list them by name:
//!
//! ```toml
//! [[options]]
//! name = "up"
//! policy = { "*" = "east", junction = "north" }
//! ends = ["junction"]
//!
//! [[agents]]
//! name = "ooi"
//! options = ["up", "explore"]    # the file's options (a string names a built-in set)
//! start = ["explore"]
//! [agents.after]
//! up = ["explore"]
//! explore = ["up", "explore"]
//! ```
//!
//! `[environment] kind` is looked up in a [`TaskKinds`]: the built-in
//! environments, and a user's own with [`Experiment::parse_with`].

use super::options_file::{FileOption, Labels, OptionContext, OptionTable};
use crate::action::ContinuousEnvironment;
use crate::agent::CaclaConfig;
use crate::options::parametric::ContinuousOptions;
use crate::options::{FixedTopLevel, InitiationSet, NamedOoiError, OptionSet};
use crate::task::{Task, TaskKinds};
use crate::LearnerConfig;
use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

/// The file as written, before validation.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentFile {
    /// Name of the experiment (and of its default results directory).
    pub name: String,
    /// One line for `ooi list`.
    #[serde(default)]
    pub description: String,
    /// Runs per agent (paper: 20).
    #[serde(default = "default_runs")]
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Experiment seed.
    #[serde(default)]
    pub seed: u64,
    /// The environment: its `kind` (see [`TaskKinds`]) and its parameters.
    pub environment: toml::Table,
    /// Hyperparameters shared by every agent.
    #[serde(default)]
    pub learner: LearnerConfig,
    /// CACLA's settings for every agent over parametric options
    /// ([`CaclaConfig`]'s keys).
    #[serde(default)]
    pub cacla: Option<toml::Table>,
    /// Options defined in the file, for agents to list by name.
    #[serde(default)]
    pub options: Vec<OptionTable>,
    /// The agents to compare.
    pub agents: Vec<AgentSpec>,
}

fn default_runs() -> usize {
    20
}

/// One agent as written.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// Name, unique in the file (a column of the results).
    pub name: String,
    /// A built-in option set of the environment (a string, `random-N` or
    /// `learned-N`), or a list of the file's `[[options]]` by name; left
    /// out, the default agent's ([`DEFAULT_OPTIONS`], with the learner
    /// settings of [`crate::agent::DEFAULT_AGENT_LEARNER`] where the file
    /// writes none).
    #[serde(default)]
    pub options: Option<toml::Value>,
    /// `"designed"` or `"none"`.
    #[serde(default = "default_oois")]
    pub oois: String,
    /// Custom OOIs: for each option, the options that may follow it.
    #[serde(default)]
    pub after: Option<BTreeMap<String, Vec<String>>>,
    /// With `after`: the options that may start an episode.
    #[serde(default)]
    pub start: Option<Vec<String>>,
    /// Observation filters of initiation sets: for an option, the
    /// observations in which it may start (all, if it is not listed).
    #[serde(default, rename = "in")]
    pub in_observations: Option<BTreeMap<String, Vec<String>>>,
    /// `"learned"` or `"expert"` (the paper's hand-written top level, where
    /// the environment has one).
    #[serde(default = "default_top_level")]
    pub top_level: String,
    /// Any `[learner]` keys for this agent alone (`[agents.learner]`),
    /// over the file's `[learner]`; the shorthands below apply after it.
    #[serde(default)]
    pub learner: Option<toml::Table>,
    /// `"reinforce"` or `"ppo"`: this agent's learning rule. This and the
    /// five keys below are shorthands for the same keys of
    /// `[agents.learner]` ([`LEARNER_SHORTHANDS`]), read and checked by
    /// [`LearnerConfig`] alone: here, each is the value as written.
    #[serde(default)]
    pub algorithm: Option<toml::Spanned<toml::Value>>,
    /// `"mlp"` (default) or `"lstm"`: the hidden layer of this agent's
    /// networks.
    #[serde(default)]
    pub network: Option<toml::Spanned<toml::Value>>,
    /// LSTM units of this agent.
    #[serde(default)]
    pub lstm_units: Option<toml::Spanned<toml::Value>>,
    /// `"recurrent"` or `"window"`: how this agent's LSTM is fed.
    #[serde(default)]
    pub lstm_input: Option<toml::Spanned<toml::Value>>,
    /// `"sigmoid"` or `"hard-sigmoid"`: this agent's LSTM gates.
    #[serde(default)]
    pub lstm_gate: Option<toml::Spanned<toml::Value>>,
    /// `"glorot"` or `"orthogonal"`: how this agent's LSTM recurrent weights
    /// start.
    #[serde(default)]
    pub lstm_recurrent_init: Option<toml::Spanned<toml::Value>>,
    /// Episodes per run of this agent, overriding the experiment's.
    #[serde(default)]
    pub episodes: Option<usize>,
    /// Over parametric options: every parametric option's argument fixed at
    /// this θ (the best-fixed agent), instead of learned.
    #[serde(default)]
    pub argument: Option<Vec<f32>>,
    /// Over parametric options: `[cacla]` keys for this agent alone, over
    /// the file's.
    #[serde(default)]
    pub cacla: Option<toml::Table>,
    /// The level this agent reached where it was published, for plots and
    /// `ooi reproduce`'s report.
    #[serde(default)]
    pub published: Option<PublishedField>,
}

/// The `[learner]` keys an `[[agents]]` table may hold beside its own, as
/// shorthands for the same keys of its `[agents.learner]`.
pub const LEARNER_SHORTHANDS: [&str; 6] =
    ["algorithm", "network", "lstm_units", "lstm_input", "lstm_gate", "lstm_recurrent_init"];

impl AgentSpec {
    /// Whether this agent's OOIs are learned: `learned-N`, `oois =
    /// "learned"`, or no options (the default agent's `learned-N`).
    fn learns_its_oois(&self) -> bool {
        self.oois == "learned" || self.options().as_str().is_some_and(|s| s.starts_with("learned-"))
    }

    /// `options` as written, or the default agent's.
    fn options(&self) -> toml::Value {
        self.options.clone().unwrap_or_else(|| toml::Value::String(DEFAULT_OPTIONS.into()))
    }

    /// The shorthands written, as (key, value), in [`LEARNER_SHORTHANDS`]'s
    /// order.
    pub fn learner_shorthands(&self) -> impl Iterator<Item = (&'static str, &toml::Spanned<toml::Value>)> {
        let values = [
            &self.algorithm,
            &self.network,
            &self.lstm_units,
            &self.lstm_input,
            &self.lstm_gate,
            &self.lstm_recurrent_init,
        ];
        LEARNER_SHORTHANDS.into_iter().zip(values).filter_map(|(key, value)| Some((key, value.as_ref()?)))
    }
}

/// A published level: `published = 8.18`, or `published = { level = 0.63,
/// at = 29280, tolerance = 2, runs = 8, std = 1.61, source = "…" }`.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(untagged)]
pub enum PublishedSpec {
    /// The level alone.
    Level(f64),
    /// The level with its context.
    Full(Published),
}

/// A level an agent reached where it was published.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Published {
    /// The mean return (over runs) that was published.
    pub level: f64,
    /// The episode at which it was read; the comparison uses the 10% of
    /// episodes before it (default: the run's end, as `final_mean`).
    #[serde(default)]
    pub at: Option<usize>,
    /// How far from it a reproduction still counts as reproducing it.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// The published curve's highest point, where it rises and falls back
    /// (the DuplicatedInput LSTM): compared, within the same tolerance, with
    /// the highest point of the mean curve smoothed as the authors' plots
    /// (every 64th episode, exponential moving average 0.9).
    #[serde(default)]
    pub peak: Option<f64>,
    /// How many runs the published curve averages. The authors' repository
    /// holds 8 runs per agent (6 for the DuplicatedInput LSTM), and its plot
    /// scripts average the files present, although the paper says 20. With
    /// it, the difference in standard errors counts the published mean's
    /// error too, and a published peak is compared with the peaks of the
    /// mean over that many of this reproduction's runs: the highest point of
    /// a mean over few runs is biased upwards by their noise.
    #[serde(default)]
    pub runs: Option<usize>,
    /// The standard deviation over the published runs of their levels,
    /// where their data are known; else they are taken to spread as the
    /// reproduction's runs.
    #[serde(default)]
    pub std: Option<f64>,
    /// Points `[episode, level]` of the published mean curve, as plotted
    /// (smoothed as the authors' plots): the report sets this
    /// reproduction's curve, smoothed the same way, beside them, for the
    /// pace of learning that an end level does not show.
    #[serde(default)]
    pub curve: Vec<(usize, f64)>,
    /// Where the number comes from.
    #[serde(default)]
    pub source: String,
}

/// A [`Published`] number the report cannot compute with.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PublishedError {
    /// Infinite or not a number (`level`, `peak`, a point of `curve`).
    #[error("{key} must be a number, found {found}")]
    NotANumber {
        /// The key, or `curve at episode N`.
        key: String,
        /// As given.
        found: f64,
    },
    /// Negative or not a number (`tolerance`, `std`).
    #[error("{key} must be a number ≥ 0, found {found}")]
    Negative {
        /// The key.
        key: &'static str,
        /// As given.
        found: f64,
    },
    /// `runs = 0`.
    #[error("runs must be at least 1 (how many runs the published mean averages)")]
    NoRuns,
}

impl Published {
    /// Checks that every number is one the report can compute with (a
    /// published mean of 0 runs would make its standard error infinite),
    /// naming the first that is not.
    pub fn check(&self) -> Result<(), PublishedError> {
        let finite = |key: String, v: f64| match v.is_finite() {
            true => Ok(()),
            false => Err(PublishedError::NotANumber { key, found: v }),
        };
        finite("level".into(), self.level)?;
        if let Some(t) = self.tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return Err(PublishedError::Negative { key: "tolerance", found: t });
        }
        if let Some(p) = self.peak {
            finite("peak".into(), p)?;
        }
        if self.runs == Some(0) {
            return Err(PublishedError::NoRuns);
        }
        if let Some(s) = self.std.filter(|s| !(s.is_finite() && *s >= 0.0)) {
            return Err(PublishedError::Negative { key: "std", found: s });
        }
        for &(episode, level) in &self.curve {
            finite(format!("curve at episode {episode}"), level)?;
        }
        Ok(())
    }

    /// A level and nothing else known of it.
    pub fn level(level: f64) -> Published {
        Published {
            level,
            at: None,
            tolerance: None,
            peak: None,
            runs: None,
            std: None,
            curve: vec![],
            source: String::new(),
        }
    }
}

impl<'de> serde::Deserialize<'de> for PublishedField {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(PublishedField(match PublishedSpec::deserialize(d)? {
            PublishedSpec::Level(level) => Published::level(level),
            PublishedSpec::Full(p) => p,
        }))
    }
}

/// [`Published`] as the file writes it: a number or a table.
#[derive(Clone, Debug, PartialEq)]
pub struct PublishedField(pub Published);

/// The published levels of an experiment file's agents, read leniently from
/// its text without building anything (for plots and reports of a results
/// directory, whatever its environment kind): (agent, level).
pub fn published_levels(text: &str) -> Vec<(String, Published)> {
    #[derive(serde::Deserialize)]
    struct Agents {
        #[serde(default)]
        agents: Vec<AgentLevel>,
    }
    #[derive(serde::Deserialize)]
    struct AgentLevel {
        name: String,
        #[serde(default)]
        published: Option<PublishedField>,
    }
    toml::from_str::<Agents>(text)
        .map(|a| a.agents.into_iter().filter_map(|a| Some((a.name, a.published?.0))).collect())
        .unwrap_or_default()
}

fn default_top_level() -> String {
    "learned".into()
}

/// The options of an agent that names none (the default agent): the
/// sweep's choice for a POMDP nobody designed options for
/// (docs/defaults.md), with [`crate::agent::DEFAULT_AGENT_LEARNER`].
pub const DEFAULT_OPTIONS: &str = "primitive";

fn default_oois() -> String {
    "designed".into()
}

/// A validated experiment.
#[derive(Clone, Debug)]
pub struct Experiment {
    /// Where it came from: a path or `built-in <name>`.
    pub source: String,
    /// The file's text, stored beside the results.
    pub text: String,
    /// Name.
    pub name: String,
    /// One line.
    pub description: String,
    /// Runs per agent.
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Experiment seed.
    pub seed: u64,
    /// The task `[environment]` names.
    pub task: Arc<dyn Task>,
    /// `[environment]` as written, `kind` included.
    pub environment: toml::Table,
    /// Shared hyperparameters.
    pub learner: LearnerConfig,
    /// The agents, in file order.
    pub agents: Vec<Agent>,
    /// What is allowed but probably not meant (an option no agent uses).
    pub warnings: Vec<String>,
}

/// A validated agent.
#[derive(Clone, Debug)]
pub struct Agent {
    /// Name.
    pub name: String,
    /// Its options and initiation sets.
    pub options: AgentOptions,
    /// A fixed top level, or `None` to learn it.
    pub top_level: Option<FixedTopLevel>,
    /// Its hyperparameters: the experiment's, with the agent's overrides.
    pub learner: LearnerConfig,
    /// Episodes per run, where the agent has its own count.
    pub episodes: Option<usize>,
    /// Its published level, if any.
    pub published: Option<Published>,
}

/// An agent's options: a fixed set, random OOIs drawn for each run, or
/// parametric options over continuous actions.
#[derive(Clone, Debug)]
pub enum AgentOptions {
    /// The same set in every run.
    Set(OptionSet),
    /// `n` learned options with random OOIs ([`OptionSet::random_oois`]),
    /// drawn from the run's RNG before anything else (or without OOIs).
    Random {
        /// Number of options.
        n: usize,
        /// Primitive actions of the environment.
        n_actions: usize,
        /// Draw the OOIs, give every option every initiation, or learn them.
        oois: RandomOois,
    },
    /// Options over the task's continuous actions (controllers, some
    /// taking an argument θ), the same in every run: the top level learned
    /// by the agent's learner, the arguments by CACLA
    /// ([`crate::agent::Cacla`]) on [`Task::continuous_environment`].
    Continuous {
        /// The options and their OOIs.
        options: ContinuousOptions,
        /// CACLA's settings: the file's `[cacla]` with the agent's own.
        cacla: CaclaConfig,
    },
}

/// The OOIs of `options = "random-N"` (or `"learned-N"`) options.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RandomOois {
    /// Drawn for each run (`oois = "designed"`, the default of `random-N`).
    Drawn,
    /// None: every option may start anywhere (`oois = "none"`).
    None,
    /// Learned ([`OptionSet::with_learned_oois`]; `random-N` with `oois =
    /// "learned"`): the random set's options, whose terminations are learned.
    Learned,
    /// `learned-N`: N one-step options with learned OOIs
    /// ([`OptionSet::learned_controller`]).
    Controller,
}

impl AgentOptions {
    /// The option set of one run (for continuous options, the names and
    /// OOIs the top level sees, [`ContinuousOptions::set`]).
    pub fn build(&self, rng: &mut crate::Rng) -> OptionSet {
        match self {
            AgentOptions::Set(set) => set.clone(),
            AgentOptions::Continuous { options, .. } => options.set().clone(),
            AgentOptions::Random { n, n_actions, oois } => {
                // Drawn in every case, so that the run's RNG is where it
                // would be with random OOIs.
                let set = OptionSet::random_oois(*n, *n_actions, rng);
                match oois {
                    RandomOois::Drawn => set,
                    RandomOois::Controller => OptionSet::learned_controller(*n, *n_actions),
                    RandomOois::None => set.without_oois(),
                    RandomOois::Learned => set.with_learned_oois(),
                }
            }
        }
    }

    /// The set, if it is the same in every run (for continuous options,
    /// their names and OOIs).
    pub fn fixed(&self) -> Option<&OptionSet> {
        match self {
            AgentOptions::Set(set) => Some(set),
            AgentOptions::Continuous { options, .. } => Some(options.set()),
            AgentOptions::Random { .. } => None,
        }
    }

    /// The continuous options and CACLA's settings, for an agent over
    /// continuous actions.
    pub fn continuous(&self) -> Option<(&ContinuousOptions, &CaclaConfig)> {
        match self {
            AgentOptions::Continuous { options, cacla } => Some((options, cacla)),
            _ => None,
        }
    }
}

/// A problem with an experiment file: where, and what to change.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentError {
    /// The file (or `built-in <name>`).
    pub source: String,
    /// The field, as a TOML path (`agents[2].oois`), or empty.
    pub field: String,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}: {}", self.source, self.message)
        } else {
            write!(f, "{}: `{}`: {}", self.source, self.field, self.message)
        }
    }
}

impl std::error::Error for ExperimentError {}

/// The built-in experiments: (name, file text).
pub const BUILT_IN: [(&str, &str); 7] = [
    ("treemaze", include_str!("../../experiments/treemaze.toml")),
    ("object-gathering", include_str!("../../experiments/object-gathering.toml")),
    ("duplicated-input", include_str!("../../experiments/duplicated-input.toml")),
    ("abab", include_str!("../../experiments/abab.toml")),
    ("khepera", include_str!("../../experiments/khepera.toml")),
    ("dial", include_str!("../../experiments/dial.toml")),
    ("khepera-continuous", include_str!("../../experiments/khepera-continuous.toml")),
];

impl Experiment {
    /// A built-in experiment by name, or a TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Experiment, ExperimentError> {
        Experiment::load_with(name_or_path, &TaskKinds::built_in())
    }

    /// [`Experiment::load`] with the environment kinds `kinds` (a user's own
    /// beside the built-in ones).
    pub fn load_with(name_or_path: &str, kinds: &TaskKinds) -> Result<Experiment, ExperimentError> {
        if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Experiment::parse_with(text, &format!("built-in {name}"), kinds);
        }
        let path = std::path::Path::new(name_or_path);
        match std::fs::read_to_string(path) {
            Ok(text) => Experiment::parse_with(&text, name_or_path, kinds),
            Err(e) => {
                let names: Vec<&str> = BUILT_IN.iter().map(|(n, _)| *n).collect();
                Err(ExperimentError {
                    source: name_or_path.into(),
                    field: String::new(),
                    message: format!("not a built-in experiment ({}) and not a readable file: {e}", names.join(", ")),
                })
            }
        }
    }

    /// Parses and validates the text of an experiment file.
    pub fn parse(text: &str, source: &str) -> Result<Experiment, ExperimentError> {
        Experiment::parse_with(text, source, &TaskKinds::built_in())
    }

    /// [`Experiment::parse`] with the environment kinds `kinds`.
    pub fn parse_with(text: &str, source: &str, kinds: &TaskKinds) -> Result<Experiment, ExperimentError> {
        let err =
            |field: &str, message: String| ExperimentError { source: source.into(), field: field.into(), message };
        // TOML's messages give the line and column, and serde's list the
        // allowed fields and kinds.
        let file: ExperimentFile = toml::from_str(text).map_err(|e| err("", toml_error(&e, text)))?;
        check_header(&file).map_err(|(f, m)| err(f, m))?;
        let task = kinds.build(file.environment.clone()).map_err(|m| err("environment", m))?;
        file.learner.check().map_err(|m| err("learner", m.to_string()))?;
        if let Some(table) = &file.cacla {
            // The settings alone; each agent's learner is checked with them.
            let c: CaclaConfig = crate::task::parse_params(table.clone()).map_err(|e| err("cacla", e.to_string()))?;
            c.check(&LearnerConfig::default()).map_err(|e| err("cacla", e.to_string()))?;
        }
        if file.agents.is_empty() {
            return Err(err("agents", "no agent; add an [[agents]] table".into()));
        }
        let env = task.environment();
        let continuous = task.continuous_environment();
        let labels = Labels::of(env.as_ref());
        let option_context =
            OptionContext { labels: &labels, env: env.name(), discrete: env.n_actions() > 0, task: task.as_ref() };
        let mut defined: Vec<FileOption> = Vec::new();
        for (i, spec) in file.options.iter().enumerate() {
            if defined.iter().any(|o| o.name() == spec.name) {
                return Err(err(&format!("options[{i}].name"), format!("`{}` names two options", spec.name)));
            }
            let option = spec.build(&option_context).map_err(|(f, m)| err(&format!("options[{i}].{f}"), m))?;
            defined.push(option);
        }
        let mut used = vec![false; defined.len()];
        let mut agents: Vec<Agent> = Vec::new();
        let context = AgentContext {
            file: &file,
            text,
            task: task.as_ref(),
            env: env.as_ref(),
            continuous: continuous.as_deref(),
            labels: &labels,
            defined: &defined,
        };
        for (i, spec) in file.agents.iter().enumerate() {
            if agents.iter().any(|a| a.name == spec.name) && valid_name(&spec.name) {
                return Err(err(&format!("agents[{i}].name"), format!("`{}` names two agents", spec.name)));
            }
            let agent = context.agent(spec, &mut used).map_err(|(f, m)| match f.is_empty() {
                // The message locates itself, as a TOML error does.
                true => err("", m),
                false => err(&format!("agents[{i}].{f}"), m),
            })?;
            agents.push(agent);
        }
        let mut warnings: Vec<String> = defined
            .iter()
            .zip(&used)
            .filter(|(_, &u)| !u)
            .map(|(o, _)| format!("{source}: option `{}` is defined in [[options]] but no agent uses it", o.name()))
            .collect();
        if file.cacla.is_some() && agents.iter().all(|a| a.options.continuous().is_none()) {
            warnings.push(format!("{source}: [cacla] is given but no agent has options over continuous actions"));
        }
        Ok(Experiment {
            source: source.into(),
            text: text.into(),
            name: file.name,
            description: file.description,
            runs: file.runs,
            episodes: file.episodes,
            seed: file.seed,
            task,
            environment: file.environment,
            learner: file.learner,
            agents,
            warnings,
        })
    }

    /// The environment's kind, as `[environment] kind` names it.
    pub fn kind(&self) -> &str {
        self.environment.get("kind").and_then(|k| k.as_str()).unwrap_or("")
    }
}

/// A name that may name a directory: letters, digits, `-` or `_`.
fn valid_name(name: &str) -> bool {
    !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// The file's own keys: its name, runs, episodes and how many options.
fn check_header(file: &ExperimentFile) -> Result<(), (&'static str, String)> {
    if !valid_name(&file.name) {
        let m = format!("must be non-empty letters, digits, - or _ (it names a directory), found {:?}", file.name);
        return Err(("name", m));
    }
    if !(1..=MAX_RUNS).contains(&file.runs) {
        return Err(("runs", format!("must be from 1 to {MAX_RUNS}, found {}", file.runs)));
    }
    if !(1..=MAX_EPISODES).contains(&file.episodes) {
        return Err(("episodes", format!("must be from 1 to {MAX_EPISODES}, found {}", file.episodes)));
    }
    if file.options.len() > MAX_OPTIONS {
        return Err(("options", format!("at most {MAX_OPTIONS} options, found {}", file.options.len())));
    }
    Ok(())
}

/// What each `[[agents]]` table is checked against; errors are (the field
/// within the agent, message).
struct AgentContext<'a> {
    file: &'a ExperimentFile,
    /// The file's text, where a shorthand's bad value is located.
    text: &'a str,
    task: &'a dyn Task,
    env: &'a dyn crate::Environment,
    /// The task's environment with continuous actions, if it has one.
    continuous: Option<&'a dyn ContinuousEnvironment>,
    labels: &'a Labels,
    /// The file's `[[options]]`.
    defined: &'a [FileOption],
}

/// (field under `agents[i]`, message); an empty field for a message that
/// gives its own line and key (`line 11, column 11: agents[1].network: …`).
type AgentError = (String, String);

fn at(field: &str) -> impl Fn(String) -> AgentError + '_ {
    move |m| (field.to_owned(), m)
}

impl AgentContext<'_> {
    /// One agent: its own keys, its learner, then its options (random, a
    /// built-in set or the file's), OOIs, observation filters and top level.
    fn agent(&self, spec: &AgentSpec, used: &mut [bool]) -> Result<Agent, AgentError> {
        if !valid_name(&spec.name) {
            return Err(at("name")(format!("must be non-empty letters, digits, - or _, found {:?}", spec.name)));
        }
        if let Some(e) = spec.episodes.filter(|e| !(1..=MAX_EPISODES).contains(e)) {
            return Err(at("episodes")(format!("must be from 1 to {MAX_EPISODES}, found {e}")));
        }
        if let Some(p) = &spec.published {
            p.0.check().map_err(|e| at("published")(e.to_string()))?;
        }
        let defaults: Option<fn(&mut toml::Table)> = if spec.options.is_none() {
            Some(LearnerConfig::apply_default_agent_defaults)
        } else if spec.learns_its_oois() {
            Some(LearnerConfig::apply_learned_oois_defaults)
        } else {
            None
        };
        let learner =
            agent_learner(&self.file.learner, spec, self.text, defaults).map_err(|(f, m)| (f.to_owned(), m))?;
        let options = spec.options();
        let set_name = match &options {
            toml::Value::String(name) => Some(name.as_str()),
            toml::Value::Array(_) => None,
            other => {
                let m =
                    format!("expected a built-in option set (a string) or a list of [[options]] names, found {other}");
                return Err(at("options")(m));
            }
        };
        let agent = |options, top_level| Agent {
            name: spec.name.clone(),
            options,
            top_level,
            learner,
            episodes: spec.episodes,
            published: spec.published.clone().map(|p| p.0),
        };
        if let Some(options) = self.continuous_options(spec, set_name, used)? {
            return Ok(agent(self.continuous_agent(spec, options, &learner)?, None));
        }
        if spec.argument.is_some() {
            let m = "only parametric options take an argument; this agent's options act over discrete actions";
            return Err(at("argument")(m.into()));
        }
        if spec.cacla.is_some() {
            let m = "only agents over options with continuous actions train with CACLA; remove [agents.cacla]";
            return Err(at("cacla")(m.into()));
        }
        if self.env.n_actions() == 0 {
            let m = match set_name.filter(|n| {
                self.task.option_set(n).is_none() && !n.starts_with("random-") && !n.starts_with("learned-")
            }) {
                Some(name) => unknown_set(self.task, name, false),
                None => format!(
                    "the `{}` environment's actions are continuous only: give the agent one of its option sets over \
                     them ({}) or [[options]] with policy = \"controller:NAME\"",
                    self.env.name(),
                    self.task.continuous_option_set_names().join(", ")
                ),
            };
            return Err(at("options")(m));
        }
        if let Some(n) = set_name.and_then(|s| s.strip_prefix("random-")) {
            return Ok(agent(self.random(spec, "random", n, &learner)?, None));
        }
        if let Some(n) = set_name.and_then(|s| s.strip_prefix("learned-")) {
            return Ok(agent(self.random(spec, "learned", n, &learner)?, None));
        }
        if set_name == Some("primitive") && self.task.option_set("primitive").is_none() {
            if spec.oois != "designed"
                || spec.after.is_some()
                || spec.in_observations.is_some()
                || spec.top_level != "learned"
            {
                let m = "`primitive` is one option over every action: it takes no `oois`, `after`, `in` or expert top level";
                return Err(at("options")(m.into()));
            }
            let env = self.env;
            check_network(env.n_features(), 1, 1, env.n_actions(), &learner).map_err(at("options"))?;
            return Ok(agent(AgentOptions::Set(OptionSet::primitive(env.n_actions())), None));
        }
        let (options, top_level) = self.options(spec, set_name, used)?;
        let env = self.env;
        options
            .check_sizes(env.n_actions(), env.n_observations())
            .map_err(|e| at("options")(format!("{e} (does the option set fit this environment?)")))?;
        check_network(env.n_features(), options.n_option_inputs(), options.n_options(), env.n_actions(), &learner)
            .map_err(at("options"))?;
        options.check_successors(env.n_observations()).map_err(|e| at("after")(e.to_string()))?;
        Ok(agent(AgentOptions::Set(options), top_level))
    }

    /// `options = "random-N"`: N learned options with random OOIs (or
    /// none, or learned ones, by `oois`); `"learned-N"`: the same options
    /// with learned OOIs.
    fn random(
        &self,
        spec: &AgentSpec,
        kind: &str,
        n: &str,
        learner: &LearnerConfig,
    ) -> Result<AgentOptions, AgentError> {
        let n: usize =
            n.parse().ok().filter(|&n| (2..=MAX_OPTIONS).contains(&n)).ok_or_else(|| {
                at("options")(format!("`{kind}-{n}`: {kind}-N needs a whole N from 2 to {MAX_OPTIONS}"))
            })?;
        if spec.after.is_some() || spec.start.is_some() || spec.in_observations.is_some() || spec.top_level != "learned"
        {
            return Err(at("options")(format!("{kind} OOIs take no `after`, `start`, `in` or expert top level")));
        }
        let oois = match (kind, spec.oois.as_str()) {
            ("random", "designed") => RandomOois::Drawn,
            ("random", "none") => RandomOois::None,
            ("learned", "learned" | "designed") => RandomOois::Controller,
            (_, "learned") => RandomOois::Learned,
            ("learned", other) => {
                let m = format!(
                    "`learned-{n}` learns its OOIs: `{other}` contradicts it; use `random-{n}` with oois = \"{other}\""
                );
                return Err(at("oois")(m));
            }
            (_, other) => return Err(at("oois")(unknown_oois(other))),
        };
        let env = self.env;
        let n_inputs = if matches!(oois, RandomOois::Learned | RandomOois::Controller) { 2 * n } else { n };
        check_network(env.n_features(), n_inputs, n, env.n_actions(), learner).map_err(at("options"))?;
        Ok(AgentOptions::Random { n, n_actions: env.n_actions(), oois })
    }

    /// A built-in set or the file's options, with the agent's OOIs,
    /// observation filters and top level.
    fn options(
        &self,
        spec: &AgentSpec,
        set_name: Option<&str>,
        used: &mut [bool],
    ) -> Result<(OptionSet, Option<FixedTopLevel>), AgentError> {
        let task = self.task;
        let designed = match set_name {
            Some(name) => task.option_set(name).ok_or_else(|| at("options")(unknown_set(task, name, true)))?,
            None => {
                let names = labels_list(&spec.options()).map_err(at("options"))?;
                file_options(&names, self.defined, used, task, self.env.n_actions()).map_err(at("options"))?
            }
        };
        let options = agent_oois(spec, designed, self.labels)?;
        match spec.top_level.as_str() {
            "learned" => Ok((options, None)),
            "expert" => {
                if spec.oois != "designed" || spec.after.is_some() || spec.in_observations.is_some() {
                    let m = "the expert runs on the designed OOIs; remove `oois`, `after` and `in`";
                    return Err(at("top_level")(m.into()));
                }
                let Some(name) = set_name else {
                    let m = "the expert runs on a built-in option set; this agent lists [[options]]";
                    return Err(at("top_level")(m.into()));
                };
                let (set, mu) = task
                    .expert(name)
                    .ok_or_else(|| at("top_level")(format!("option set `{name}` has no built-in expert")))?;
                Ok((set, Some(mu)))
            }
            other => Err(at("top_level")(format!("unknown value `{other}`; use \"learned\" or \"expert\""))),
        }
    }
}

impl AgentContext<'_> {
    /// The agent's options if they act over continuous actions: a built-in
    /// continuous set of the task, or a list of the file's controller
    /// options (all of them, then; marked used).
    fn continuous_options(
        &self,
        spec: &AgentSpec,
        set_name: Option<&str>,
        used: &mut [bool],
    ) -> Result<Option<ContinuousOptions>, AgentError> {
        let Some(env) = self.continuous else { return Ok(None) };
        if let Some(name) = set_name {
            let Some(set) = self.task.continuous_option_set(name) else { return Ok(None) };
            if set.actions().dim() != env.action_bounds().dim() {
                let m = format!(
                    "option set `{name}` acts over {} reals, the `{}` environment takes {}",
                    set.actions().dim(),
                    env.name(),
                    env.action_bounds().dim()
                );
                return Err(at("options")(m));
            }
            return Ok(Some(set));
        }
        let names = labels_list(&spec.options()).map_err(at("options"))?;
        let kind = |name: &String| self.defined.iter().position(|o| o.name() == name);
        let continuous = |j: usize| matches!(self.defined[j], FileOption::Continuous(_));
        let Some(first) = names.iter().find(|n| kind(n).is_some_and(continuous)) else { return Ok(None) };
        let mut options = Vec::with_capacity(names.len());
        for name in &names {
            let j = match kind(name) {
                Some(j) if continuous(j) => j,
                Some(_) => {
                    let m = format!(
                        "`{first}` acts over continuous actions and `{name}` over discrete ones: an agent's options are of one kind"
                    );
                    return Err(at("options")(m));
                }
                None => {
                    let known: Vec<&str> = self.defined.iter().map(|o| o.name()).collect();
                    let m = format!("no option is named `{name}`; the file's [[options]] are: {}", known.join(", "));
                    return Err(at("options")(m));
                }
            };
            if options.iter().any(|o: &crate::options::parametric::ContinuousOption| &o.name == name) {
                return Err(at("options")(format!("`{name}` is listed twice")));
            }
            used[j] = true;
            let FileOption::Continuous(o) = &self.defined[j] else { unreachable!("checked continuous") };
            options.push(o.clone());
        }
        let n = options.len();
        let set = ContinuousOptions::new(env.action_bounds().clone(), options, vec![InitiationSet::everywhere(n); n])
            .map_err(|e| at("options")(e.to_string()))?;
        Ok(Some(set))
    }

    /// An agent over continuous options: its OOIs and observation filters
    /// as for a discrete set, a fixed argument if it has one, and CACLA's
    /// settings checked against its learner.
    fn continuous_agent(
        &self,
        spec: &AgentSpec,
        designed: ContinuousOptions,
        learner: &LearnerConfig,
    ) -> Result<AgentOptions, AgentError> {
        if spec.top_level != "learned" {
            let m = "options over continuous actions have no built-in expert; use top_level = \"learned\"";
            return Err(at("top_level")(m.into()));
        }
        if spec.oois == "learned" {
            let m =
                "learned OOIs are for options over discrete actions; over continuous ones use \"designed\" or \"none\"";
            return Err(at("oois")(m.into()));
        }
        let set = agent_oois(spec, designed.set().clone(), self.labels)?;
        let options = ContinuousOptions::new(
            designed.actions().clone(),
            designed.options().to_vec(),
            set.initiation_sets().to_vec(),
        )
        .map_err(|e| at("options")(e.to_string()))?;
        let options = match &spec.argument {
            None => options,
            Some(theta) => {
                if !options.options().iter().any(|o| o.is_parametric()) {
                    return Err(at("argument")("no option of this agent takes an argument".into()));
                }
                options.with_fixed_argument(theta).map_err(|e| at("argument")(e.to_string()))?
            }
        };
        let mut table = self.file.cacla.clone().unwrap_or_default();
        table.extend(spec.cacla.clone().unwrap_or_default());
        let cacla: CaclaConfig = crate::task::parse_params(table).map_err(|e| at("cacla")(e.to_string()))?;
        // CACLA's constraints on the critic hold where an option takes an
        // argument (as `Cacla::new` checks).
        let parametric = options.options().iter().any(|o| o.is_parametric());
        let checked = if parametric { cacla.check(learner) } else { cacla.check_settings() };
        checked.map_err(|e| match e {
            crate::agent::CaclaError::Network => at("network")(
                "parametric options need network = \"mlp\" (the critic reads V(x, ω) at the option's start)".into(),
            ),
            crate::agent::CaclaError::FixedSteps => at("fixed_steps")(
                "parametric options need fixed_steps = \"keep\" (the critic fits V(x, ω) on the option's first step)"
                    .into(),
            ),
            other => at("cacla")(other.to_string()),
        })?;
        if learner.ppo().envs > 1 && parametric && cacla.rule != crate::agent::ArgumentRule::Policy {
            let m = format!(
                "CACLA's argument actor trains on one environment at a time, found envs = {}; learn θ with the network (cacla = {{ rule = \"policy\" }}) to train side by side",
                learner.ppo().envs
            );
            return Err(at("learner")(m));
        }
        let env = self.env;
        let n = options.set().n_options();
        // One placeholder action, and a Gaussian head's 2d outputs as d more.
        check_network(env.n_features(), n, n, 1 + options.gaussian_dim(), learner).map_err(at("options"))?;
        let heads: usize = options.options().iter().map(|o| o.argument.dim()).sum();
        let params = crate::nn::Mlp::n_params(env.n_features(), cacla.hidden, heads.max(1));
        if params > MAX_PARAMETERS {
            let m = format!(
                "the argument actor would have {params} parameters ({} inputs, hidden = {}, {heads} outputs), more than the limit of {MAX_PARAMETERS}",
                env.n_features(),
                cacla.hidden
            );
            return Err(at("cacla")(m));
        }
        options.set().check_successors(env.n_observations()).map_err(|e| at("after")(e.to_string()))?;
        Ok(AgentOptions::Continuous { options, cacla })
    }
}

/// `unknown option set` and the sets the task has, discrete and continuous.
fn unknown_set(task: &dyn Task, name: &str, discrete: bool) -> String {
    let mut known = task.option_set_names();
    known.extend(task.continuous_option_set_names());
    // Every environment with discrete actions also takes these.
    let generic =
        if discrete { "; or random-N, learned-N, primitive, or no `options` (the default agent)" } else { "" };
    if known.is_empty() {
        format!("unknown option set `{name}`; this environment has no built-in set: define [[options]] and list them, options = [\"…\"]{generic}")
    } else {
        format!("unknown option set `{name}`; this environment has: {}{generic}", known.join(", "))
    }
}

/// The agent's OOIs over `designed` (the designed ones, none, or its
/// `after` and `start`), then its observation filters (`in`).
fn agent_oois(spec: &AgentSpec, designed: OptionSet, labels: &Labels) -> Result<OptionSet, AgentError> {
    let options = match (spec.oois.as_str(), &spec.after) {
        ("designed", None) => designed,
        ("none", None) => designed.without_oois(),
        ("designed", Some(after)) => custom_oois(&designed, after, spec.start.as_deref())?,
        ("none", Some(_)) => return Err(at("after")("is given but oois = \"none\"; remove one of them".into())),
        ("learned", None) => {
            if spec.in_observations.is_some() {
                let m =
                    "learned OOIs let every option start in every observation; remove `in` or use oois = \"designed\"";
                return Err(at("in")(m.into()));
            }
            if designed.n_options() < 2 {
                return Err(at("oois")("learned OOIs need at least 2 options to choose between".into()));
            }
            designed.with_learned_oois()
        }
        ("learned", Some(_)) => {
            return Err(at("after")(
                "is given but oois = \"learned\" learns which option follows which; remove one of them".into(),
            ))
        }
        (other, _) => return Err(at("oois")(unknown_oois(other))),
    };
    if spec.start.is_some() && spec.after.is_none() {
        return Err(at("start")("only goes with `after`".into()));
    }
    match &spec.in_observations {
        None => Ok(options),
        Some(filters) => observation_filters(&options, filters, labels),
    }
}

/// The error of an unknown `oois` value.
fn unknown_oois(value: &str) -> String {
    format!("unknown value `{value}`; use \"designed\", \"none\" or \"learned\"")
}

/// Most runs per agent an experiment may ask for.
pub const MAX_RUNS: usize = 100_000;
/// Most episodes per run (a run's record and CSV grow with them: about 8
/// bytes and 20 bytes an episode).
pub const MAX_EPISODES: usize = 10_000_000;

/// Most options an agent may have (`random-N`, `[[options]]`).
pub const MAX_OPTIONS: usize = 1_000;
/// Most parameters of one network (the learner holds four copies of each
/// network's: the parameters, a gradient and Adam's two moments).
pub const MAX_PARAMETERS: usize = 1 << 25;

/// Checks that the networks of an agent with `n_options` options over an
/// environment of `n_features` inputs and `n_actions` actions fit the
/// parameter limit.
fn check_network(
    n_features: usize,
    n_option_inputs: usize,
    n_options: usize,
    n_actions: usize,
    learner: &LearnerConfig,
) -> Result<(), String> {
    let n_in = n_features.saturating_add(n_option_inputs);
    let n_out = n_options.saturating_add(n_actions).saturating_mul(2);
    let params = match learner.network {
        crate::agent::Network::Mlp => crate::nn::Mlp::n_params(n_in, learner.hidden, n_out),
        crate::agent::Network::Lstm => crate::nn::LstmNet::n_params(n_in, learner.lstm_units, n_out),
    };
    if params > MAX_PARAMETERS {
        let width = match learner.network {
            crate::agent::Network::Mlp => format!("hidden = {}", learner.hidden),
            crate::agent::Network::Lstm => format!("lstm_units = {}", learner.lstm_units),
        };
        return Err(format!(
            "the policy network would have {params} parameters ({n_in} inputs, {width}, {n_out} outputs), more than the limit of {MAX_PARAMETERS}; use fewer hidden units or options"
        ));
    }
    Ok(())
}

fn labels_list(value: &toml::Value) -> Result<Vec<String>, String> {
    let toml::Value::Array(items) = value else { unreachable!("checked by the caller") };
    items
        .iter()
        .map(|v| v.as_str().map(String::from).ok_or_else(|| format!("expected option names (strings), found {v}")))
        .collect()
}

/// The set of the file's options `names`, every option starting anywhere
/// (OOIs come from `after`); marks them used.
fn file_options(
    names: &[String],
    defined: &[FileOption],
    used: &mut [bool],
    task: &dyn Task,
    n_actions: usize,
) -> Result<OptionSet, String> {
    if names.is_empty() {
        return Err("lists no option".into());
    }
    let mut options = Vec::new();
    for name in names {
        let Some(j) = defined.iter().position(|o| o.name() == name) else {
            if task.option_set(name).is_some() || name.starts_with("random-") || name.starts_with("learned-") {
                return Err(format!(
                    "`{name}` is a built-in option set: an agent takes either a built-in set (options = \"{name}\") or options of this file (options = [\"…\"]), not both"
                ));
            }
            let known: Vec<&str> = defined.iter().map(|o| o.name()).collect();
            return Err(if known.is_empty() {
                format!("no option is named `{name}`: the file defines no [[options]]")
            } else {
                format!("no option is named `{name}`; the file's [[options]] are: {}", known.join(", "))
            });
        };
        if options.iter().any(|o: &crate::OptionDef| &o.name == name) {
            return Err(format!("`{name}` is listed twice"));
        }
        let FileOption::Discrete(option) = &defined[j] else {
            unreachable!("an agent listing a continuous option is a continuous agent")
        };
        used[j] = true;
        options.push(option.clone());
    }
    let n = options.len();
    OptionSet::new(n_actions, options, (0..n).map(|_| InitiationSet::everywhere(n)).collect())
        .map_err(|e| e.to_string())
}

/// `options` with the observation filters of `[agents.in]`.
fn observation_filters(
    options: &OptionSet,
    filters: &BTreeMap<String, Vec<String>>,
    labels: &Labels,
) -> Result<OptionSet, (String, String)> {
    let mut initiation = options.initiation_sets().to_vec();
    for (name, observations) in filters {
        let field = format!("in.{name}");
        let j = options.find(name).ok_or_else(|| {
            let names: Vec<&str> = options.options().iter().map(|o| o.name.as_str()).collect();
            (field.clone(), format!("no option is named `{name}`; the options are: {}", names.join(", ")))
        })?;
        let mut allowed = vec![false; labels.observations.len()];
        for label in observations {
            allowed[labels.observation(label).map_err(|m| (field.clone(), m.to_string()))?] = true;
        }
        initiation[j].observations = Some(allowed);
    }
    OptionSet::new(options.n_actions(), options.options().to_vec(), initiation)
        .map_err(|e| ("in".into(), e.to_string()))
}

/// A TOML error on one line, as every error of the command line is:
/// `line L, column C: what` (the toml crate's own message draws a caret
/// diagram over several lines).
pub fn toml_error(e: &toml::de::Error, text: &str) -> String {
    let what = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    match e.span() {
        Some(span) => located(text, span.start, &what),
        None => what,
    }
}

/// `what` at byte `at` of `text`: `line L, column C: key: what`, the key
/// left out where `what` names it.
fn located(text: &str, at: usize, what: &str) -> String {
    let before = &text[..at.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    match key_at(text, at) {
        Some(key) if !what.contains(&format!("`{}`", key.rsplit('.').next().unwrap_or(""))) => {
            format!("line {line}, column {column}: {key}: {what}")
        }
        _ => format!("line {line}, column {column}: {what}"),
    }
}

/// The key of the `key = value` line holding byte `at`, under its table
/// (`learner.algorithm`, `agents[1].network`), if the line is one.
fn key_at(text: &str, at: usize) -> Option<String> {
    let at = at.min(text.len());
    let start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next()?;
    let key = line.split_once('=')?.0.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') || key.contains(' ') {
        return None;
    }
    let headers: Vec<&str> = text[..start].lines().map(str::trim).filter(|l| l.starts_with('[')).collect();
    let Some(header) = headers.last() else { return Some(key.to_owned()) };
    let table = match header.strip_prefix("[[").and_then(|h| h.split(']').next()) {
        Some(name) => {
            let index = headers.iter().filter(|h| h.starts_with(&format!("[[{name}]]"))).count() - 1;
            format!("{name}[{index}]")
        }
        None => header.trim_start_matches('[').split(']').next()?.to_owned(),
    };
    Some(format!("{table}.{key}"))
}

/// The experiment's hyperparameters with an agent's overrides: its
/// `[agents.learner]` over the file's `[learner]`, then its shorthands
/// over both, each a key of the same table, read and checked by
/// [`LearnerConfig`] alone. Errors as (field, message): a shorthand's
/// bad value is located in `text` as a TOML error is.
fn agent_learner(
    base: &LearnerConfig,
    spec: &AgentSpec,
    text: &str,
    defaults: Option<fn(&mut toml::Table)>,
) -> Result<LearnerConfig, (&'static str, String)> {
    let mut config = *base;
    if defaults.is_some() || spec.learner.is_some() || spec.learner_shorthands().next().is_some() {
        let mut table = toml::Table::try_from(base).map_err(|e| ("learner", e.to_string()))?;
        let mut written = spec.learner.clone().unwrap_or_default();
        written.extend(spec.learner_shorthands().map(|(key, value)| (key.to_owned(), value.get_ref().clone())));
        if let Some(apply) = defaults {
            // What the file's [learner] wrote counts as written too.
            let file = text.parse::<toml::Table>().ok();
            let file = file.as_ref().and_then(|t| t.get("learner")).and_then(|l| l.as_table());
            let mut all = file.cloned().unwrap_or_default();
            all.extend(written.clone());
            let before: Vec<String> = all.keys().cloned().collect();
            apply(&mut all);
            written.extend(all.into_iter().filter(|(k, _)| !before.contains(k)));
        }
        table.extend(written);
        config = crate::task::parse_params(table).map_err(|e| {
            let written = match &e {
                crate::task::ParamsError::Value { key: Some(key), message } => {
                    spec.learner_shorthands().find(|(k, _)| k == key).map(|(_, v)| (v.span().start, message))
                }
                _ => None,
            };
            match written {
                Some((at, message)) => ("", located(text, at, message)),
                None => ("learner", e.to_string()),
            }
        })?;
    }
    config.check().map_err(|e| {
        // A shorthand's key is named as the agent's own, others under its
        // learner table.
        let named = LEARNER_SHORTHANDS.into_iter().find(|&k| e.key() == k);
        (named.unwrap_or("learner"), e.to_string())
    })?;
    Ok(config)
}

/// The designed options with OOIs from the file; errors as (field, message).
fn custom_oois(
    designed: &OptionSet,
    after: &BTreeMap<String, Vec<String>>,
    start: Option<&[String]>,
) -> Result<OptionSet, (String, String)> {
    let names: Vec<&str> = designed.options().iter().map(|o| o.name.as_str()).collect();
    let unknown = |field: String, name: &str| {
        (field, format!("no option is named `{name}`; the options are: {}", names.join(", ")))
    };
    let by_name = after.iter().map(|(previous, nexts)| (previous.as_str(), nexts.as_slice()));
    let initiation = InitiationSet::named(&names, by_name, start).map_err(|e| match e {
        NamedOoiError::UnknownPrevious(previous) => unknown(format!("after.{previous}"), &previous),
        NamedOoiError::UnknownNext { previous, name } => unknown(format!("after.{previous}"), &name),
        NamedOoiError::UnknownStart(name) => unknown("start".into(), &name),
        NamedOoiError::NotListed(name) => (
            "after".into(),
            format!("option `{name}` is not listed; give every option the list of options that may follow it"),
        ),
    })?;
    OptionSet::new(designed.n_actions(), designed.options().to_vec(), initiation)
        .map_err(|e| ("after".into(), e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn built_in_treemaze_is_valid() {
        let e = Experiment::load("treemaze").unwrap();
        assert_eq!(e.runs, 20);
        assert_eq!(e.episodes, 20000);
        let names: Vec<_> = e.agents.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["ooi-14", "ooi-8", "ooi-4", "no-ooi-14", "no-ooi-8", "no-ooi-4", "lstm-14"]);
        assert_eq!(e.agents[6].episodes, Some(100_000));
        assert_eq!(e.agents[6].learner.network, crate::agent::Network::Lstm);
        // The defaults, but for the published quirks the file sets.
        let published = LearnerConfig {
            normalisation: crate::agent::Normalisation::Batch,
            single_option: crate::agent::SingleOption::Train,
            ..LearnerConfig::default()
        };
        assert_eq!(e.learner, published);
        let p = e.agents[0].published.as_ref().unwrap();
        assert_eq!((p.level, p.tolerance, p.at, p.runs, p.std), (8.14, Some(0.3), None, Some(8), Some(0.02)));
        assert_eq!(e.agents[6].published.as_ref().unwrap().at, Some(29280));
        assert!(e.agents[4].published.is_none());
        let levels = published_levels(&e.text);
        assert_eq!(levels.len(), 5);
        assert_eq!(levels[0].0, "ooi-14");
    }

    /// The built-in continuous Khepera: learned speeds with and without
    /// OOIs, the grid search's best speed fixed for every option, and the
    /// Gaussian policy over the wheels on its own episode count; CACLA's
    /// settings as the file gives them.
    #[test]
    fn built_in_khepera_continuous_is_valid() {
        let mut e = Experiment::load("khepera-continuous").unwrap();
        let names: Vec<_> = e.agents.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["ooi", "no-ooi", "ooi-gradient", "best-fixed", "primitive"]);
        let (_, gradient) = e.agents[2].options.continuous().unwrap();
        assert_eq!(gradient.rule, crate::agent::ArgumentRule::Gradient);
        e.agents.remove(2);
        assert!(e.warnings.is_empty(), "{:?}", e.warnings);
        let (ooi, cacla) = e.agents[0].options.continuous().unwrap();
        assert_eq!(*cacla, CaclaConfig { hidden: 20, learning_rate: 0.0001, sigma: 0.1, ..Default::default() });
        assert_eq!(ooi.options().len(), 12);
        assert!(ooi.options().iter().all(|o| (o.argument.low(), o.argument.high()) == (&[0.05][..], &[0.5][..])));
        let (fixed, _) = e.agents[2].options.continuous().unwrap();
        assert!(fixed.options().iter().all(|o| (o.argument.low(), o.argument.high()) == (&[0.2][..], &[0.2][..])));
        assert_eq!(fixed.set(), ooi.set(), "the same OOIs");
        let (primitive, _) = e.agents[3].options.continuous().unwrap();
        assert_eq!(primitive.options()[0].argument.dim(), 2, "the two wheel speeds");
        assert_eq!((e.agents[3].episodes, e.agents[0].episodes), (Some(500), None));
        let mut mask = vec![0.0; 12];
        let no_ooi = e.agents[1].options.fixed().unwrap();
        assert_eq!(no_ooi.top_mask(None, Some(0), &mut mask), 12, "no OOIs: every option after R1");
        assert_eq!(ooi.set().top_mask(None, Some(0), &mut mask), 2, "OOIs: after R1, G1 and B1 only");
    }

    /// The built-in Dial experiment: four agents over continuous options,
    /// CACLA's settings from its `[cacla]`, the best-fixed agent's setters
    /// at θ = 2.15 and the others' boxes [0, 4], OOIs designed or none.
    #[test]
    fn built_in_dial_is_valid() {
        let e = Experiment::load("dial").unwrap();
        let names: Vec<_> = e.agents.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["ooi", "no-ooi", "best-fixed", "primitive"]);
        assert!(e.warnings.is_empty(), "{:?}", e.warnings);
        let box_of = |a: usize, o: usize| {
            let (options, _) = e.agents[a].options.continuous().unwrap();
            let b = &options.options()[o].argument;
            (b.low().to_vec(), b.high().to_vec())
        };
        assert_eq!(box_of(0, 2), (vec![0.0], vec![4.0]));
        assert_eq!(box_of(2, 2), (vec![2.15], vec![2.15]));
        assert_eq!(box_of(2, 3), (vec![2.15], vec![2.15]));
        assert_eq!(box_of(2, 0), (vec![], vec![]));
        let (_, cacla) = e.agents[0].options.continuous().unwrap();
        assert_eq!(*cacla, CaclaConfig { hidden: 20, learning_rate: 0.0001, sigma: 0.1, ..Default::default() });
        let mut mask = vec![0.0; 8];
        let ooi = e.agents[0].options.fixed().unwrap();
        assert_eq!(ooi.top_mask(Some(2), Some(0), &mut mask), 1, "only set-0 after report-0");
        assert_eq!(e.agents[1].options.fixed().unwrap().top_mask(Some(2), Some(0), &mut mask), 4);
        assert_eq!(e.agents[3].options.fixed().unwrap().n_options(), 1);
        // An agent's [agents.cacla] over the file's [cacla].
        let text =
            e.text.replace("options = \"dial-primitive\"", "options = \"dial-primitive\"\ncacla = { sigma = 0.3 }");
        let e = Experiment::parse(&text, "dial.toml").unwrap();
        let (_, cacla) = e.agents[3].options.continuous().unwrap();
        assert_eq!(*cacla, CaclaConfig { hidden: 20, learning_rate: 0.0001, sigma: 0.3, ..Default::default() });
    }

    #[test]
    fn toml_errors_are_one_line_with_line_and_column() {
        let e = Experiment::parse("name = \"t\"\nepisodes = = 3\n", "x.toml").unwrap_err();
        assert_eq!(e.to_string().lines().count(), 1, "{e}");
        assert!(e.message.starts_with("line 2, column 12: "), "{e}");
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\nhiden = 3\n").unwrap_err();
        assert!(e.message.starts_with("line 8, column 1: unknown field `hiden`, expected one of"), "{e}");
        assert_eq!(e.to_string().lines().count(), 1, "{e}");
        // A wrong value is named by its key, under its table.
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\n[[agents]]\nname = \"b\"\noptions = \"treemaze-4\"\nnetwork = \"rnn\"\n").unwrap_err();
        assert!(e.message.starts_with("line 11, column 11: agents[1].network: unknown variant `rnn`"), "{e}");
        let e = Experiment::parse("name = \"t\"\n[learner]\nalgorithm = \"sarsa\"\n", "x.toml").unwrap_err();
        assert!(e.message.contains("learner.algorithm: unknown variant `sarsa`, expected `reinforce` or `ppo`"), "{e}");
    }

    /// An agent's shorthand is the same key of its `[agents.learner]`: the
    /// same configuration, over the table where both give it, checked by
    /// `LearnerConfig` and named as the agent's key.
    #[test]
    fn a_shorthand_is_its_key_of_the_agents_learner_table() {
        let agent = "[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\n";
        let short = parse(&format!("{agent}network = \"lstm\"\nlstm_units = 7\n")).unwrap();
        let table = parse(&format!("{agent}[agents.learner]\nnetwork = \"lstm\"\nlstm_units = 7\n")).unwrap();
        assert_eq!(short.agents[0].learner, table.agents[0].learner);
        let l = short.agents[0].learner;
        assert_eq!((l.network, l.lstm_units), (crate::agent::Network::Lstm, 7));
        let both = parse(&format!("{agent}lstm_units = 9\n[agents.learner]\nlstm_units = 7\n")).unwrap();
        assert_eq!(both.agents[0].learner.lstm_units, 9);
        let e = parse(&format!("{agent}lstm_units = 0\n")).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("agents[0].lstm_units", "lstm_units must be from 1 to 1000, found 0")
        );
        // A bad value is located in the file, as a TOML error is.
        let e = parse(&format!("{agent}lstm_units = \"many\"\n")).unwrap_err();
        assert_eq!(e.field, "");
        assert!(e.message.starts_with("line 8, column 14: agents[0].lstm_units: invalid type: string"), "{e}");
    }

    #[test]
    fn a_published_level_is_a_number_or_a_table() {
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\npublished = 1.5\n[[agents]]\nname = \"b\"\noptions = \"treemaze-4\"\npublished = { level = 2, at = 5, tolerance = 0.5, source = \"x\" }\n").unwrap();
        assert_eq!(e.agents[0].published, Some(Published::level(1.5)));
        assert_eq!(
            e.agents[1].published,
            Some(Published { at: Some(5), tolerance: Some(0.5), source: "x".into(), ..Published::level(2.0) })
        );
        // The published runs, their spread and points of their curve.
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\npublished = { level = 3, peak = 11.7, runs = 6, std = 1.5, curve = [[30000, 13.3], [40000, 17]] }\n").unwrap();
        let p = e.agents[0].published.as_ref().unwrap();
        assert_eq!((p.peak, p.runs, p.std), (Some(11.7), Some(6), Some(1.5)));
        assert_eq!(p.curve, [(30000, 13.3), (40000, 17.0)]);
        assert!(parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\npublished = { lvl = 2 }\n").is_err());
        // Numbers the report could not compute with are refused, by name.
        for (bad, says) in [
            ("runs = 0", "`agents[0].published`: runs must be at least 1"),
            ("std = -1", "`agents[0].published`: std must be a number ≥ 0, found -1"),
            ("tolerance = -0.5", "`agents[0].published`: tolerance must be a number ≥ 0, found -0.5"),
            ("curve = [[100, nan]]", "`agents[0].published`: curve at episode 100 must be a number, found NaN"),
        ] {
            let text =
                format!("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\npublished = {{ level = 3, {bad} }}\n");
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains(says), "{bad}: {e}");
        }
    }

    const BASE: &str = "name = \"t\"\nepisodes = 10\n[environment]\nkind = \"treemaze\"\n";

    fn parse(agents: &str) -> Result<Experiment, ExperimentError> {
        Experiment::parse(&format!("{BASE}{agents}"), "t.toml")
    }

    #[test]
    fn custom_oois_are_read() {
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\nstart = [\"000\"]\n[agents.after]\n\"000\" = [\"010\"]\n\"010\" = [\"000\"]\n\"100\" = [\"000\"]\n\"110\" = [\"000\"]\n").unwrap();
        let set = e.agents[0].options.fixed().unwrap();
        let mut mask = vec![0.0; set.n_outputs()];
        assert_eq!(set.top_mask(None, None, &mut mask), 1);
        assert_eq!(mask[0], 1.0);
        assert_eq!(set.top_mask(None, Some(0), &mut mask), 1);
        assert_eq!(mask[1], 1.0);
    }

    #[test]
    fn errors_name_the_file_and_field() {
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-14\"\nhidden = 3\n").unwrap_err();
        assert!(e.to_string().starts_with("t.toml: "), "{e}");
        assert!(e.message.contains("unknown field `hidden`"), "{e}");
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-15\"\n").unwrap_err();
        assert_eq!(e.field, "agents[0].options");
        assert!(e.message.contains("treemaze-14"), "{e}");
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\n[agents.after]\n\"000\" = [\"011\"]\n")
            .unwrap_err();
        assert_eq!(e.field, "agents[0].after.000");
        assert!(e.message.contains("no option is named `011`"), "{e}");
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\n[agents.after]\n\"000\" = []\n\"010\" = [\"000\"]\n\"100\" = [\"000\"]\n\"110\" = [\"000\"]\n").unwrap_err();
        assert!(e.message.contains("no option may start after option `000` ends"), "{e}");
        let e = parse("[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\noois = \"some\"\n").unwrap_err();
        assert_eq!(e.field, "agents[0].oois");
        let e =
            Experiment::parse("name = \"t\"\nepisodes = 10\n[environment]\nkind = \"maze\"\n[[agents]]\nname=\"a\"\noptions=\"treemaze-4\"\n", "x.toml").unwrap_err();
        assert!(e.message.contains("treemaze"), "{e}");
        let e = Experiment::parse("name = \"t\"\nepisodes = 0\n[environment]\nkind = \"treemaze\"\n[[agents]]\nname=\"a\"\noptions=\"treemaze-4\"\n", "x.toml").unwrap_err();
        assert_eq!(e.field, "episodes");
        let e = Experiment::parse("name = \"t\"\nepisodes = 3\n[environment]\nkind = \"treemaze\"\nheight = 0\n[[agents]]\nname=\"a\"\noptions=\"treemaze-4\"\n", "x.toml").unwrap_err();
        assert_eq!(e.field, "environment");
    }

    /// A POMDP file's names label the options: tiger's observations are
    /// `hear-left` and `hear-right`, its actions `listen`, `open-left`,
    /// `open-right`.
    const TIGER: &str = "name = \"t\"\nepisodes = 10\n[environment]\nkind = \"pomdp\"\nfile = \"tiger\"\nmax_steps = 10\n\
        [[options]]\nname = \"listen\"\npolicy = { \"*\" = \"listen\" }\nends = \"always\"\n\
        [[options]]\nname = \"open\"\npolicy = { hear-left = \"open-right\", hear-right = \"open-left\" }\nends = [\"hear-left\", 1]\n\
        [[options]]\nname = \"free\"\npolicy = { learned = [\"open-left\", \"open-right\"] }\n";

    fn tiger(agents: &str) -> Result<Experiment, ExperimentError> {
        Experiment::parse(&format!("{TIGER}{agents}"), "t.toml")
    }

    /// Learned OOIs (issue 31): `learned-N` and `oois = "learned"` beside a
    /// set; and the default agent of a file that names no options.
    #[test]
    fn learned_oois_are_read_and_an_agent_without_options_is_the_default_agent() {
        use crate::agent::{Algorithm, Network};
        let mut rng = crate::Rng::seed_from_u64(0);
        let e = tiger("[[agents]]\nname = \"d\"\n[[agents]]\nname = \"l\"\noptions = \"learned-3\"\n[[agents]]\nname = \"r\"\noptions = \"random-4\"\noois = \"learned\"\n[[agents]]\nname = \"f\"\noptions = [\"free\", \"listen\"]\noois = \"learned\"\n").unwrap();
        let sets: Vec<OptionSet> = e.agents.iter().map(|a| a.options.build(&mut rng)).collect();
        let n: Vec<usize> = sets.iter().map(|s| s.n_options()).collect();
        assert_eq!(n[1..], [3, 4, 2]);
        assert!(sets[1..].iter().all(|s| s.learned_oois()), "every set but the default agent's learns its OOIs");
        let mut mask = vec![0.0; sets[3].n_outputs()];
        assert_eq!(sets[3].top_mask(Some(0), Some(1), &mut mask), 2, "any option after any");
        assert_eq!(sets[3].options()[1].name, "listen", "the file's options, kept");
        // The default agent: DEFAULT_OPTIONS under DEFAULT_AGENT_LEARNER.
        let by_hand = tiger(&format!("[[agents]]\nname = \"d\"\noptions = \"{DEFAULT_OPTIONS}\"\n")).unwrap();
        assert_eq!(sets[0], by_hand.agents[0].options.build(&mut rng));
        let mut written = toml::Table::new();
        LearnerConfig::apply_default_agent_defaults(&mut written);
        let expected: LearnerConfig = crate::task::parse_params(written).unwrap();
        assert_eq!(
            (e.agents[0].learner.algorithm, e.agents[0].learner.network),
            (expected.algorithm, expected.network)
        );
        assert_eq!((expected.algorithm, expected.network), (Algorithm::Ppo, Network::Lstm));
        // What the file writes wins.
        let e = tiger("[[agents]]\nname = \"d\"\nnetwork = \"mlp\"\n").unwrap();
        assert_eq!((e.agents[0].learner.algorithm, e.agents[0].learner.network), (Algorithm::Ppo, Network::Mlp));
    }

    /// An agent whose OOIs are learned trains with PPO unless its file or
    /// itself says otherwise (its PPO settings are PPO's defaults, or its
    /// own); designed and random OOIs keep the paper's rule.
    #[test]
    fn learned_oois_default_to_ppo_unless_written() {
        use crate::agent::Algorithm;
        let e = tiger("[[agents]]\nname = \"d\"\n[[agents]]\nname = \"r\"\noptions = \"random-4\"\n[[agents]]\nname = \"w\"\noptions = \"learned-2\"\nalgorithm = \"reinforce\"\n[[agents]]\nname = \"p\"\noptions = \"learned-2\"\n[agents.learner]\nentropy = 0.1\n").unwrap();
        let got: Vec<(Algorithm, f32)> =
            e.agents.iter().map(|a| (a.learner.algorithm, a.learner.ppo().entropy)).collect();
        assert_eq!(
            got,
            [(Algorithm::Ppo, 0.0), (Algorithm::Reinforce, 0.0), (Algorithm::Reinforce, 0.0), (Algorithm::Ppo, 0.1)]
        );
        let file = TIGER.replace("[environment]", "[learner]\nalgorithm = \"reinforce\"\n[environment]");
        let e = Experiment::parse(&format!("{file}[[agents]]\nname = \"d\"\n"), "t.toml").unwrap();
        assert_eq!(e.agents[0].learner.algorithm, Algorithm::Reinforce, "the file's [learner] is written too");
    }

    /// Learned OOIs beside what cannot take them, and out of range: one
    /// error naming the field.
    #[test]
    fn learned_oois_refuse_what_contradicts_them() {
        for (agent, field, says) in [
            ("options = \"learned-1\"", "options", "`learned-1`: learned-N needs a whole N from 2 to 1000"),
            ("options = \"learned-x\"", "options", "learned-N needs a whole N"),
            ("options = \"learned-4\"\noois = \"none\"", "oois", "`learned-4` learns its OOIs"),
            ("options = \"random-4\"\noois = \"sometimes\"", "oois", "use \"designed\", \"none\" or \"learned\""),
            ("options = [\"listen\"]\noois = \"learned\"", "oois", "at least 2 options"),
            (
                "options = [\"free\", \"listen\"]\noois = \"learned\"\n[agents.after]\nfree = [\"listen\"]\nlisten = [\"free\"]",
                "after",
                "oois = \"learned\" learns which option follows which",
            ),
            (
                "options = [\"free\", \"listen\"]\noois = \"learned\"\n[agents.in]\nfree = [\"hear-left\"]",
                "in",
                "remove `in`",
            ),
            ("options = \"learned-4\"\n[agents.in]\n\"ω1\" = [\"hear-left\"]", "options", "take no `after`, `start`, `in`"),
        ] {
            let e = tiger(&format!("[[agents]]\nname = \"a\"\n{agent}\n")).unwrap_err();
            assert_eq!(e.field, format!("agents[0].{field}"), "{agent}: {e}");
            assert!(e.message.contains(says), "{agent}: {}", e.message);
        }
    }

    #[test]
    fn file_options_are_built_from_labels_with_their_oois() {
        let e = tiger("[[agents]]\nname = \"a\"\noptions = [\"listen\", \"open\"]\nstart = [\"listen\"]\n[agents.after]\nlisten = [\"listen\", \"open\"]\nopen = [\"listen\"]\n[agents.in]\nopen = [\"hear-left\"]\n").unwrap();
        let set = e.agents[0].options.fixed().unwrap();
        assert_eq!(set.n_options(), 2);
        assert_eq!(set.options()[0].policy, crate::OptionPolicy::Fixed(vec![0, 0]));
        assert_eq!(set.options()[1].policy, crate::OptionPolicy::Fixed(vec![2, 1]));
        assert_eq!(set.options()[1].termination, crate::Termination::Table(vec![true, true]));
        let mut mask = vec![0.0; set.n_outputs()];
        // At the start only `listen`; after `listen`, `open` only where it hears left.
        assert_eq!(set.top_mask(Some(0), None, &mut mask), 1);
        assert_eq!(mask[0], 1.0);
        assert_eq!(set.top_mask(Some(0), Some(0), &mut mask), 2);
        assert_eq!(set.top_mask(Some(1), Some(0), &mut mask), 1);
        assert_eq!(set.top_mask(Some(1), Some(1), &mut mask), 1);
        assert_eq!(mask[0], 1.0);
        assert_eq!(e.warnings, ["t.toml: option `free` is defined in [[options]] but no agent uses it"]);
    }

    #[test]
    fn file_options_without_after_start_anywhere_and_oois_none_works() {
        for oois in ["designed", "none"] {
            let e = tiger(&format!("[[agents]]\nname = \"a\"\noptions = [\"free\", \"listen\"]\noois = \"{oois}\"\n"))
                .unwrap();
            let set = e.agents[0].options.fixed().unwrap();
            let mut mask = vec![0.0; set.n_outputs()];
            assert_eq!(set.top_mask(Some(1), Some(0), &mut mask), 2, "{oois}");
            assert_eq!(set.options()[0].policy, crate::OptionPolicy::Learned { allowed: vec![false, true, true] });
        }
        let e = tiger("[[agents]]\nname = \"r\"\noptions = \"random-4\"\n").unwrap();
        assert!(e.agents[0].options.fixed().is_none());
        let e = tiger("[[agents]]\nname = \"b\"\noptions = \"alternate-2\"\noois = \"none\"\n[agents.in]\n\"ω1\" = [\"hear-left\"]\n").unwrap();
        let set = e.agents[0].options.fixed().unwrap();
        assert_eq!(set.initiation_sets()[0].observations, Some(vec![true, false]));
    }

    #[test]
    fn bad_file_options_name_the_field() {
        const TIGER: &str = concat!("name = \"t\"\nepisodes = 10\n[[agents]]\nname = \"z\"\noptions = \"alternate-2\"\n", "[environment]\nkind = \"pomdp\"\nfile = \"tiger\"\nmax_steps = 10\n\
        [[options]]\nname = \"listen\"\npolicy = { \"*\" = \"listen\" }\nends = \"always\"\n\
        [[options]]\nname = \"open\"\npolicy = { hear-left = \"open-right\", hear-right = \"open-left\" }\nends = [\"hear-left\", 1]\n");
        let e = Experiment::parse(&TIGER.replace("\"*\" = \"listen\"", "\"*\" = \"shout\""), "t.toml").unwrap_err();
        assert_eq!(e.field, "options[0].policy");
        assert!(e.message.contains("unknown action `shout`; the actions are: listen, open-left, open-right"), "{e}");
        let e = Experiment::parse(&TIGER.replace("hear-left = \"open-right\", ", ""), "t.toml").unwrap_err();
        assert_eq!(e.field, "options[1].policy");
        assert!(e.message.contains("misses observation `hear-left`"), "{e}");
        let e = Experiment::parse(&TIGER.replace("[\"hear-left\", 1]", "[\"hear-up\"]"), "t.toml").unwrap_err();
        assert_eq!(e.field, "options[1].ends");
        assert!(e.message.contains("the observations are: hear-left, hear-right"), "{e}");
        let e = tiger("[[agents]]\nname = \"a\"\noptions = [\"listen\", \"alternate-2\"]\n").unwrap_err();
        assert_eq!(e.field, "agents[0].options");
        assert!(e.message.contains("`alternate-2` is a built-in option set") && e.message.contains("not both"), "{e}");
        let e = tiger("[[agents]]\nname = \"a\"\noptions = [\"lisen\"]\n").unwrap_err();
        assert!(
            e.message.contains("no option is named `lisen`; the file's [[options]] are: listen, open, free"),
            "{e}"
        );
        let e = tiger("[[agents]]\nname = \"a\"\noptions = [\"listen\", \"open\"]\n[agents.after]\nlisten = [\"open\"]\nopen = [\"open\"]\n[agents.in]\nopen = [\"hear-left\"]\n").unwrap_err();
        assert_eq!(e.field, "agents[0].after");
        assert!(e.message.contains("no option may start"), "{e}");
        let e = tiger("[[agents]]\nname = \"a\"\noptions = [\"listen\"]\n[agents.in]\nlisten = [\"hear-nothing\"]\n")
            .unwrap_err();
        assert_eq!(e.field, "agents[0].in.listen");
        let e = Experiment::parse(
            &format!("{TIGER}[[options]]\nname = \"listen\"\n[[agents]]\nname = \"a\"\noptions = [\"listen\"]\n"),
            "t.toml",
        )
        .unwrap_err();
        assert_eq!(e.field, "options[2].name");
    }

    #[test]
    fn option_sets_must_fit_the_environment() {
        // Object gathering's options are tables over its 2 observations and
        // its 3 actions; TreeMaze has 3 actions but 40 observations.
        let set = crate::option_sets::object_gathering::by_name("object-gathering-12").unwrap();
        let e = set.check_sizes(3, Some(40)).unwrap_err();
        assert!(e.to_string().contains("covers 2 observations, the environment has 40"), "{e}");
        let e = set.check_sizes(4, Some(2)).unwrap_err();
        assert!(e.to_string().contains("over 3 actions, the environment has 4"), "{e}");
        assert!(set.check_sizes(3, Some(2)).is_ok());
    }
}
