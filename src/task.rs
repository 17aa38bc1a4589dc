//! The unit the runner works on: a [`Task`] is an environment factory with
//! the designer's knowledge of it (named option sets, an expert, the
//! optimum), and [`TaskKinds`] maps an experiment file's
//! `[environment] kind = "…"` to a task.
//!
//! Every built-in environment is a task here, and a user's crate provides its
//! own the same way: implement [`Task`], register it with
//! [`TaskKinds::with`], and the same runner, results directory, `--resume`,
//! plots and `explain` serve it (see `examples/lamp_corridor.rs`, and
//! [`crate::cli::main_with`] for the whole command line over a user's kinds).
//!
//! ```
//! use ooi::task::{Task, TaskKinds};
//! use ooi::{Environment, OptionSet};
//! use std::sync::Arc;
//!
//! #[derive(Debug)]
//! struct Tiger;
//! impl Task for Tiger {
//!     fn environment(&self) -> Box<dyn Environment> {
//!         let model = ooi::pomdp::load("tiger").unwrap();
//!         Box::new(ooi::pomdp::PomdpEnv::new(Arc::new(model), 10))
//!     }
//! }
//! let kinds = TaskKinds::built_in().with("my-tiger", |_params| Ok(Arc::new(Tiger) as Arc<dyn Task>));
//! let text = "name = \"t\"\nepisodes = 5\n[environment]\nkind = \"my-tiger\"\n\
//!             [[options]]\nname = \"listen\"\npolicy = { \"*\" = \"listen\" }\nends = \"always\"\n\
//!             [[agents]]\nname = \"a\"\noptions = [\"listen\"]\n";
//! let exp = ooi::Experiment::parse_with(text, "t.toml", &kinds).unwrap();
//! assert_eq!(exp.agents[0].options.fixed().unwrap().n_options(), 1);
//! ```
//!
//! **Continuous actions.** A task whose environment takes a box of reals
//! also gives [`Task::continuous_environment`], its parametric option sets
//! ([`Task::continuous_option_set`]) and the controllers `[[options]]` may
//! name as `policy = "controller:NAME"` ([`Task::controller`], a
//! [`Controllers`] registry): agents over those options train with CACLA
//! ([`crate::agent::Cacla`]) on the continuous environment. Its
//! [`Task::environment`] still describes the observations (labels for
//! `[[options]]` and `explain`); a task with continuous actions only returns
//! [`ObservationsOnly`] there, an environment of no action, and an agent
//! over discrete options is then refused when the file is read. Dial
//! ([`DialTask`], kind `dial`) is the built-in example.

use crate::action::ContinuousEnvironment;
use crate::envs::{
    Dial, DuplicatedInput, DuplicatedInputConfig, Khepera, KheperaActions, KheperaConfig, KheperaContinuous,
    ObjectGathering, ObjectGatheringConfig, TreeMaze, TreeMazeConfig,
};
use crate::options::parametric::{ActArgument, ContinuousController, ContinuousOptions};
use crate::options::{FixedTopLevel, OptionSet};
use crate::pomdp::{Pomdp, PomdpEnv};
use crate::{option_sets, Environment};
use std::fmt;
use std::sync::Arc;

/// The limit of a task's `max_steps`, as of an environment's: see
/// [`crate::env::check_max_steps`].
pub use crate::env::MAX_EPISODE_STEPS;

/// An environment factory and what its designer knows of it.
///
/// Only [`Task::environment`] is required: a task without named option sets
/// takes its options from the experiment file's `[[options]]` (for a
/// discrete environment, by the observation and action labels its
/// environment gives) or `random-N`.
///
/// A task with continuous actions adds [`Task::continuous_environment`] and
/// its option sets or controllers (see the module docs).
pub trait Task: Send + Sync + fmt::Debug {
    /// A fresh environment; every run of a discrete agent builds its own.
    ///
    /// It also gives the observations' labels (for `[[options]]`, `in`
    /// filters and `ooi explain`). A task whose actions are continuous only
    /// returns [`ObservationsOnly`] of its continuous environment: no action,
    /// so that agents over discrete options are refused when the experiment
    /// file is read, naming the agent.
    fn environment(&self) -> Box<dyn Environment>;
    /// Names of the built-in option sets, for messages and `ooi list`.
    fn option_set_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The built-in option set `name`, with its designed OOIs.
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        let _ = name;
        None
    }
    /// A hand-written top level over option set `name` (`top_level =
    /// "expert"`), with the options it runs on.
    fn expert(&self, option_set: &str) -> Option<(OptionSet, FixedTopLevel)> {
        let _ = option_set;
        None
    }
    /// The best expected return, where known (drawn on plots).
    fn optimum(&self) -> Option<f32> {
        None
    }
    /// A fresh environment with continuous actions, for a task that has
    /// one: every run of an agent over parametric options
    /// ([`Task::continuous_option_set`], or `[[options]]` with a
    /// `controller:` policy) builds its own and trains on it with CACLA.
    fn continuous_environment(&self) -> Option<Box<dyn ContinuousEnvironment>> {
        None
    }
    /// Names of the built-in option sets over continuous actions, for
    /// messages and `ooi list`.
    fn continuous_option_set_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The built-in option set `name` over continuous actions, with its
    /// designed OOIs.
    fn continuous_option_set(&self, name: &str) -> Option<ContinuousOptions> {
        let _ = name;
        None
    }
    /// Names of the controllers `[[options]]` may name (`policy =
    /// "controller:NAME"`), for messages.
    fn controller_names(&self) -> Vec<String> {
        Vec::new()
    }
    /// The controller `[[options]]` names `controller:NAME`: a closed-loop
    /// policy over continuous actions, with its termination, given the
    /// option's argument θ (a user's crate registers its own, as a
    /// [`Controllers`] its task holds).
    fn controller(&self, name: &str) -> Option<Arc<dyn ContinuousController>> {
        let _ = name;
        None
    }
}

/// A registry of named [`ContinuousController`]s, for a task's
/// [`Task::controller`] and [`Task::controller_names`]:
///
/// ```
/// use ooi::options::parametric::ActArgument;
/// use std::sync::Arc;
/// let controllers = ooi::task::Controllers::new().with("act-argument", Arc::new(ActArgument));
/// assert!(controllers.get("act-argument").is_some());
/// assert_eq!(controllers.names(), ["act-argument"]);
/// ```
#[derive(Clone, Debug, Default)]
pub struct Controllers {
    controllers: Vec<(String, Arc<dyn ContinuousController>)>,
}

impl Controllers {
    /// No controller.
    pub fn new() -> Controllers {
        Controllers::default()
    }
    /// These controllers and `controller` as `name` (a name already present
    /// is replaced).
    pub fn with(mut self, name: &str, controller: Arc<dyn ContinuousController>) -> Controllers {
        self.controllers.retain(|(n, _)| n != name);
        self.controllers.push((name.to_owned(), controller));
        self
    }
    /// The controller registered as `name`.
    pub fn get(&self, name: &str) -> Option<Arc<dyn ContinuousController>> {
        self.controllers.iter().find(|(n, _)| n == name).map(|(_, c)| c.clone())
    }
    /// The names, in registration order.
    pub fn names(&self) -> Vec<String> {
        self.controllers.iter().map(|(n, _)| n.clone()).collect()
    }
}

/// The discrete side of a task with continuous actions only: the
/// continuous environment's observations (features, index, labels) and no
/// action, for [`Task::environment`]. Its `step` refuses every action; an
/// experiment never steps it, since agents over discrete options are
/// refused for an environment of no action.
pub struct ObservationsOnly {
    env: Box<dyn ContinuousEnvironment>,
    labels: Vec<String>,
}

impl ObservationsOnly {
    /// The observations of `env`, labelled `x0`, `x1`, … .
    pub fn new(env: Box<dyn ContinuousEnvironment>) -> ObservationsOnly {
        ObservationsOnly { env, labels: Vec::new() }
    }
    /// The same, observation `x` labelled `labels[x]`.
    pub fn with_labels(mut self, labels: &[&str]) -> ObservationsOnly {
        self.labels = labels.iter().map(|l| l.to_string()).collect();
        self
    }
}

impl Environment for ObservationsOnly {
    fn name(&self) -> &'static str {
        self.env.name()
    }
    fn n_features(&self) -> usize {
        self.env.n_features()
    }
    fn n_actions(&self) -> usize {
        0
    }
    fn n_observations(&self) -> Option<usize> {
        self.env.n_observations()
    }
    fn reset(&mut self, rng: &mut crate::Rng, observation: &mut crate::Observation) {
        self.env.reset(rng, observation);
    }
    fn observation_label(&self, index: usize) -> String {
        self.labels.get(index).cloned().unwrap_or_else(|| format!("x{index}"))
    }
    fn step(
        &mut self,
        action: usize,
        _: &mut crate::Rng,
        _: &mut crate::Observation,
    ) -> Result<crate::env::Step, crate::env::EnvError> {
        Err(crate::env::EnvError::ActionOutOfRange { env: self.env.name(), action, n_actions: 0 })
    }
}

/// Builds a task from the parameters of `[environment]` (without `kind`);
/// the error names what is wrong, and is reported under `environment`.
pub type TaskBuilder = dyn Fn(toml::Table) -> Result<Arc<dyn Task>, String> + Send + Sync;

/// The environment kinds an experiment file may name.
#[derive(Clone)]
pub struct TaskKinds {
    kinds: Vec<(String, Arc<TaskBuilder>)>,
}

impl fmt::Debug for TaskKinds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.kinds.iter().map(|(k, _)| k)).finish()
    }
}

impl Default for TaskKinds {
    fn default() -> TaskKinds {
        TaskKinds::built_in()
    }
}

/// Why [`parse_params`] could not read a table.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamsError {
    /// The table holds a value TOML cannot write back as text.
    #[error("parameters: {0}")]
    Text(String),
    /// A value is not what the configuration takes: serde's message,
    /// after the key it concerns where it does not name it itself.
    #[error("{}{message}", key.as_ref().map_or(String::new(), |k| format!("{k}: ")))]
    Value {
        /// The key (`inner.rate` in a nested table), where known and not
        /// already in the message.
        key: Option<String>,
        /// serde's message on one line.
        message: String,
    },
}

/// Lets a [`TaskBuilder`], whose error is text, use `?` on
/// [`parse_params`].
impl From<ParamsError> for String {
    fn from(e: ParamsError) -> String {
        e.to_string()
    }
}

/// Reads `params` as the configuration `C`, with serde's messages (unknown
/// fields, wrong types) as the error, naming the key whose value is wrong
/// (`lstm_gate: unknown variant ...`).
///
/// The table goes through TOML text because a deserializer over a
/// `toml::Value` loses where the error is; over text, its span lies on
/// the offending key's line.
pub fn parse_params<C: serde::de::DeserializeOwned>(params: toml::Table) -> Result<C, ParamsError> {
    let text = toml::to_string(&params).map_err(|e| ParamsError::Text(e.to_string()))?;
    toml::from_str(&text).map_err(|e| {
        let message = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
        // The key on the span's line, under the `[table]` header above it
        // (the serializer writes a nested table as one).
        let key = e.span().and_then(|span| {
            let (before, after) = text.split_at(span.start.min(text.len()));
            let line = before.rsplit('\n').next()?.to_owned() + after.lines().next().unwrap_or("");
            let key = line.split_once(" = ")?.0.trim().trim_matches('"');
            let table = before.lines().rev().find_map(|l| l.strip_prefix('[')?.strip_suffix(']'));
            Some(table.map_or(key.to_owned(), |t| format!("{t}.{key}")))
        });
        let key = key.filter(|key| !message.contains(&format!("`{key}`")));
        ParamsError::Value { key, message }
    })
}

impl TaskKinds {
    /// No kinds at all.
    pub fn empty() -> TaskKinds {
        TaskKinds { kinds: Vec::new() }
    }

    /// The crate's environments: `treemaze`, `object-gathering`,
    /// `duplicated-input`, `khepera`, `pomdp` and `dial` (continuous
    /// actions).
    pub fn built_in() -> TaskKinds {
        TaskKinds::empty()
            .with("treemaze", |p| {
                let c: TreeMazeConfig = parse_params(p)?;
                c.check().map_err(|e| e.to_string())?;
                Ok(Arc::new(c))
            })
            .with("object-gathering", |p| {
                let c: ObjectGatheringConfig = parse_params(p)?;
                c.check()?;
                Ok(Arc::new(c))
            })
            .with("duplicated-input", |p| Ok(Arc::new(parse_params::<DuplicatedInputConfig>(p)?)))
            .with("khepera", |p| {
                let c: KheperaConfig = parse_params(p)?;
                c.check().map_err(|e| e.to_string())?;
                Ok(Arc::new(c))
            })
            .with("pomdp", |p| Ok(Arc::new(PomdpTask::from_spec(parse_params(p)?).map_err(|e| e.to_string())?)))
            .with("dial", |p| Ok(Arc::new(parse_params::<DialTask>(p)?)))
    }

    /// These kinds and `kind`, built by `build` (a kind already present is
    /// replaced).
    pub fn with(
        mut self,
        kind: &str,
        build: impl Fn(toml::Table) -> Result<Arc<dyn Task>, String> + Send + Sync + 'static,
    ) -> TaskKinds {
        self.kinds.retain(|(k, _)| k != kind);
        self.kinds.push((kind.to_string(), Arc::new(build)));
        self
    }

    /// The kinds' names, in registration order.
    pub fn names(&self) -> Vec<&str> {
        self.kinds.iter().map(|(k, _)| k.as_str()).collect()
    }

    /// The task of `[environment]`: its `kind` and its parameters, seen
    /// through its last `history` steps if the table says so (any kind:
    /// [`WithHistory`]).
    pub fn build(&self, mut environment: toml::Table) -> Result<Arc<dyn Task>, String> {
        let history = environment.remove("history").map(|v| crate::envs::history::check_history(&v)).transpose()?;
        let task = self.build_kind(environment)?;
        match history {
            None => Ok(task),
            Some(_) if task.continuous_environment().is_some() => Err(
                "`history` applies to environments with discrete actions; this one's are continuous (remove `history`)"
                    .into(),
            ),
            Some(k) => Ok(Arc::new(WithHistory { task, k })),
        }
    }

    fn build_kind(&self, mut environment: toml::Table) -> Result<Arc<dyn Task>, String> {
        let names = self.names().join(", ");
        let kind = match environment.remove("kind") {
            Some(toml::Value::String(k)) => k,
            Some(other) => return Err(format!("`kind` must be a string, found {other}; the kinds are: {names}")),
            None => return Err(format!("missing `kind`; the kinds are: {names}")),
        };
        let (_, build) = self
            .kinds
            .iter()
            .find(|(k, _)| *k == kind)
            .ok_or_else(|| format!("unknown kind `{kind}`; the kinds are: {names}"))?;
        build(environment)
    }
}

/// A task whose agents see its environment through the last `k` steps
/// ([`History`](crate::envs::history::History)); everything else is the
/// task's own.
#[derive(Debug)]
pub struct WithHistory {
    task: Arc<dyn Task>,
    k: usize,
}

impl Task for WithHistory {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(crate::envs::history::History::new(self.task.environment(), self.k))
    }
    fn option_set_names(&self) -> Vec<String> {
        self.task.option_set_names()
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        self.task.option_set(name)
    }
    fn expert(&self, option_set: &str) -> Option<(OptionSet, FixedTopLevel)> {
        self.task.expert(option_set)
    }
    fn optimum(&self) -> Option<f32> {
        self.task.optimum()
    }
}

impl Task for TreeMazeConfig {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(TreeMaze::new(*self))
    }
    fn option_set_names(&self) -> Vec<String> {
        names(&option_sets::treemaze::NAMES)
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        option_sets::treemaze::by_name(name, self)
    }
    fn optimum(&self) -> Option<f32> {
        Some(self.optimal_return())
    }
}

impl Task for ObjectGatheringConfig {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(ObjectGathering::new(*self))
    }
    fn option_set_names(&self) -> Vec<String> {
        names(&option_sets::object_gathering::NAMES)
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        option_sets::object_gathering::by_name(name)
    }
    fn expert(&self, name: &str) -> Option<(OptionSet, FixedTopLevel)> {
        option_sets::object_gathering::expert(name)
    }
    // No optimum is drawn: a better policy than the expert exists (with
    // `fill = "same"`: alternate until the first emptying, then stay until
    // empty; 16 in expectation against the expert's 10).
}

impl Task for DuplicatedInputConfig {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(DuplicatedInput::new(*self))
    }
    fn option_set_names(&self) -> Vec<String> {
        names(&option_sets::duplicated_input::NAMES)
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        option_sets::duplicated_input::by_name(name, DuplicatedInput::new(*self).n_actions())
    }
    // The optimum depends on the tape: about 20.7 at the full length of 30.
}

/// `actions = "discrete"` (the default): the published robot's four actions
/// and the sets `khepera-12`, `khepera-primitive`. `actions = "continuous"`:
/// the wheel speeds ([`KheperaContinuous`]) and the sets
/// `khepera-continuous-12` (parametric options taking a cruising speed),
/// `khepera-continuous-primitive` (a Gaussian policy over the wheels); the
/// discrete sets are then refused, the robot having no discrete actions.
impl Task for KheperaConfig {
    fn environment(&self) -> Box<dyn Environment> {
        match self.actions {
            KheperaActions::Discrete => Box::new(Khepera::new(*self)),
            // The observations are the discrete robot's (QR reading as index).
            KheperaActions::Continuous => Box::new(ObservationsOnly::new(Box::new(KheperaContinuous::new(*self)))),
        }
    }
    fn option_set_names(&self) -> Vec<String> {
        match self.actions {
            KheperaActions::Discrete => names(&option_sets::khepera::NAMES),
            KheperaActions::Continuous => Vec::new(),
        }
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        match self.actions {
            KheperaActions::Discrete => option_sets::khepera::by_name(name),
            KheperaActions::Continuous => None,
        }
    }
    fn expert(&self, name: &str) -> Option<(OptionSet, FixedTopLevel)> {
        match self.actions {
            KheperaActions::Discrete => option_sets::khepera::expert(name),
            KheperaActions::Continuous => None,
        }
    }
    fn continuous_environment(&self) -> Option<Box<dyn ContinuousEnvironment>> {
        match self.actions {
            KheperaActions::Discrete => None,
            KheperaActions::Continuous => Some(Box::new(KheperaContinuous::new(*self))),
        }
    }
    fn continuous_option_set_names(&self) -> Vec<String> {
        match self.actions {
            KheperaActions::Discrete => Vec::new(),
            KheperaActions::Continuous => names(&option_sets::khepera_continuous::NAMES),
        }
    }
    fn continuous_option_set(&self, name: &str) -> Option<ContinuousOptions> {
        match self.actions {
            KheperaActions::Discrete => None,
            KheperaActions::Continuous => option_sets::khepera_continuous::by_name(name),
        }
    }
    fn controller_names(&self) -> Vec<String> {
        match self.actions {
            KheperaActions::Discrete => Vec::new(),
            KheperaActions::Continuous => vec!["act-argument".into()],
        }
    }
    fn controller(&self, name: &str) -> Option<Arc<dyn ContinuousController>> {
        (self.actions == KheperaActions::Continuous && name == "act-argument")
            .then(|| Arc::new(ActArgument) as Arc<dyn ContinuousController>)
    }
    // As object gathering: a better policy than the expert exists.
}

/// `[environment] kind = "dial"`: the two-step task over continuous actions
/// whose best arguments are known in closed form ([`crate::envs::dial`]),
/// with continuous actions only. It takes no parameter.
///
/// Option sets: `dial-4` (`report-0`, `report-1`, and `set-0`, `set-1`
/// taking θ ∈ [0, 4], with the OOIs of [`crate::option_sets::dial`]) and
/// `dial-primitive` (one option acting its argument, a Gaussian policy over
/// the dial under CACLA). Controllers for `[[options]]`: `act-argument`
/// (acts θ, one step), `report-low` and `report-high` (act 1 and 3, one
/// step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct DialTask {}

/// The names of Dial's option sets.
pub const DIAL_SETS: [&str; 2] = ["dial-4", "dial-primitive"];

/// Acts a constant for one step.
#[derive(Debug)]
struct Constant(f32);

impl ContinuousController for Constant {
    fn act(&self, _: &[f32], _: &[f32], action: &mut [f32]) {
        action.fill(self.0);
    }
    fn ends(&self, _: &[f32], _: &[f32]) -> bool {
        true
    }
}

impl DialTask {
    fn controllers() -> Controllers {
        Controllers::new()
            .with("act-argument", Arc::new(ActArgument))
            .with("report-low", Arc::new(Constant(1.0)))
            .with("report-high", Arc::new(Constant(3.0)))
    }
}

impl Task for DialTask {
    fn environment(&self) -> Box<dyn Environment> {
        let env = ObservationsOnly::new(Box::new(Dial::new()));
        Box::new(env.with_labels(&["cue-0", "cue-1", "knob-0", "knob-1"]))
    }
    fn continuous_environment(&self) -> Option<Box<dyn ContinuousEnvironment>> {
        Some(Box::new(Dial::new()))
    }
    fn continuous_option_set_names(&self) -> Vec<String> {
        names(&DIAL_SETS)
    }
    fn continuous_option_set(&self, name: &str) -> Option<ContinuousOptions> {
        match name {
            "dial-4" => Some(option_sets::dial::options(true)),
            "dial-primitive" => Some(ContinuousOptions::primitive(Dial::new().action_bounds().clone())),
            _ => None,
        }
    }
    fn controller_names(&self) -> Vec<String> {
        DialTask::controllers().names()
    }
    fn controller(&self, name: &str) -> Option<Arc<dyn ContinuousController>> {
        DialTask::controllers().get(name)
    }
    fn optimum(&self) -> Option<f32> {
        Some(0.0)
    }
}

/// `[environment] kind = "pomdp"` as written.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PomdpSpec {
    /// A shipped POMDP (`tiger`, `load-unload`, `abab`) or a path (relative
    /// to the working directory).
    pub file: String,
    /// Steps per episode (episodes of an explicit POMDP never terminate).
    pub max_steps: usize,
}

/// A `.pomdp` file as a task: its model is read once, shared by every run.
#[derive(Clone, Debug)]
pub struct PomdpTask {
    /// As written.
    pub spec: PomdpSpec,
    /// The model.
    pub model: Arc<Pomdp>,
}

/// The largest `.pomdp` file read: a device or a huge file would be read
/// whole before parsing.
const MAX_FILE_BYTES: u64 = 256 << 20;

/// Why a `.pomdp` task could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PomdpTaskError {
    /// `max_steps` out of range.
    #[error(transparent)]
    MaxSteps(#[from] crate::env::MaxStepsError),
    /// `file` names a directory or a device.
    #[error("file: {0} is not a regular file")]
    NotAFile(String),
    /// `file` is larger than 256 MiB.
    #[error("file: {file} has {bytes} bytes, more than the limit of {MAX_FILE_BYTES}")]
    TooLarge {
        /// The file.
        file: String,
        /// Its size.
        bytes: u64,
    },
    /// The model could not be read.
    #[error(transparent)]
    Load(#[from] crate::pomdp::LoadError),
}

impl PomdpTask {
    /// Reads the model of `spec`.
    pub fn from_spec(spec: PomdpSpec) -> Result<PomdpTask, PomdpTaskError> {
        crate::env::check_max_steps(spec.max_steps)?;
        // A shipped name is never a path, whatever the working directory
        // holds (`ooi reproduce --resume` run from its output directory
        // finds the results directory `abab` there).
        let shipped = crate::pomdp::BUILT_IN.iter().any(|(name, _)| *name == spec.file);
        if let Some(meta) = std::fs::metadata(&spec.file).ok().filter(|_| !shipped) {
            if !meta.is_file() {
                return Err(PomdpTaskError::NotAFile(spec.file));
            }
            if meta.len() > MAX_FILE_BYTES {
                return Err(PomdpTaskError::TooLarge { file: spec.file, bytes: meta.len() });
            }
        }
        let model = Arc::new(crate::pomdp::load(&spec.file)?);
        Ok(PomdpTask { spec, model })
    }
}

impl Task for PomdpTask {
    fn environment(&self) -> Box<dyn Environment> {
        Box::new(PomdpEnv::new(self.model.clone(), self.spec.max_steps))
    }
    fn option_set_names(&self) -> Vec<String> {
        names(&option_sets::pomdp::NAMES)
    }
    fn option_set(&self, name: &str) -> Option<OptionSet> {
        option_sets::pomdp::by_name(name, self.model.actions.len())
    }
    fn optimum(&self) -> Option<f32> {
        // ABAB earns at most 1 per step.
        (self.spec.file == "abab").then_some(self.spec.max_steps as f32)
    }
}

fn names(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> toml::Table {
        text.parse().unwrap()
    }

    /// A wrong value is named by its key; a message that names its field
    /// already (an unknown one) is left as serde wrote it.
    #[test]
    fn parameter_errors_name_the_key() {
        use crate::agent::LearnerConfig;
        let e = parse_params::<LearnerConfig>(table("hidden = 20\nlstm_gate = \"bad\"")).unwrap_err().to_string();
        assert!(e.starts_with("lstm_gate: unknown variant `bad`"), "{e}");
        let e = parse_params::<LearnerConfig>(table("hidden = \"wide\"")).unwrap_err();
        assert!(matches!(&e, ParamsError::Value { key: Some(k), .. } if k == "hidden"), "{e:?}");
        let e = e.to_string();
        assert!(e.starts_with("hidden: invalid type: string"), "{e}");
        let e = parse_params::<LearnerConfig>(table("hiden = 20")).unwrap_err().to_string();
        assert!(e.starts_with("unknown field `hiden`"), "{e}");
        // A nested table's key is named with its table.
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Outer {
            size: u32,
            inner: Inner,
        }
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Inner {
            rate: f32,
        }
        let e = parse_params::<Outer>(table("size = 2\n[inner]\nrate = \"fast\"")).unwrap_err().to_string();
        assert!(e.starts_with("inner.rate: invalid type: string"), "{e}");
        let e = parse_params::<Outer>(table("size = -2\n[inner]\nrate = 1.0")).unwrap_err().to_string();
        assert!(e.starts_with("size: invalid value"), "{e}");
        let c = parse_params::<LearnerConfig>(table("hidden = 20\nlstm_gate = \"hard-sigmoid\"")).unwrap();
        assert_eq!((c.hidden, c.lstm_gate), (20, crate::nn::Gate::HardSigmoid));
    }

    #[test]
    fn kinds_are_found_and_unknown_ones_listed() {
        let kinds = TaskKinds::built_in();
        assert_eq!(kinds.names(), ["treemaze", "object-gathering", "duplicated-input", "khepera", "pomdp", "dial"]);
        let task = kinds.build(table("kind = \"treemaze\"\ncorridor = 2")).unwrap();
        assert_eq!(task.environment().n_actions(), 3);
        assert_eq!(task.optimum(), Some(TreeMazeConfig { corridor: 2, ..Default::default() }.optimal_return()));
        let e = kinds.build(table("kind = \"maze\"")).unwrap_err();
        assert!(e.contains("unknown kind `maze`") && e.contains("treemaze, object-gathering"), "{e}");
        let e = kinds.build(table("corridor = 2")).unwrap_err();
        assert!(e.contains("missing `kind`"), "{e}");
        let e = kinds.build(table("kind = \"treemaze\"\ncoridor = 2")).unwrap_err();
        assert!(e.contains("unknown field `coridor`"), "{e}");
        let e = kinds.build(table("kind = \"pomdp\"\nfile = \"tiger\"\nmax_steps = 0")).unwrap_err();
        assert!(e.contains("max_steps"), "{e}");
    }

    #[test]
    fn duplicated_input_sets_take_the_environments_action_count() {
        let task = TaskKinds::built_in().build(table("kind = \"duplicated-input\"")).unwrap();
        let set = task.option_set("duplicated-input-2").unwrap();
        assert_eq!(set.n_actions(), task.environment().n_actions());
    }

    /// `khepera` with `actions = "continuous"` is the wheel-speed robot: its
    /// continuous sets, no discrete set, and the discrete robot's 19
    /// features then the two wheel speeds; with the default, the published
    /// robot, as before, and no continuous side.
    #[test]
    fn khepera_has_discrete_or_continuous_actions() {
        let kinds = TaskKinds::built_in();
        let discrete = kinds.build(table("kind = \"khepera\"")).unwrap();
        assert_eq!(discrete.option_set_names(), ["khepera-12", "khepera-primitive"]);
        assert!(discrete.continuous_environment().is_none() && discrete.continuous_option_set_names().is_empty());
        assert_eq!(discrete.environment().n_actions(), 4);
        let task = kinds.build(table("kind = \"khepera\"\nactions = \"continuous\"")).unwrap();
        assert!(task.option_set_names().is_empty() && task.option_set("khepera-12").is_none());
        assert!(task.expert("khepera-12").is_none());
        assert_eq!(task.continuous_option_set_names(), ["khepera-continuous-12", "khepera-continuous-primitive"]);
        let twelve = task.continuous_option_set("khepera-continuous-12").unwrap();
        assert_eq!(twelve.set(), &crate::option_sets::khepera_continuous::twelve().set().clone());
        let env = task.continuous_environment().unwrap();
        assert_eq!((env.name(), env.n_features(), env.action_bounds().dim()), ("khepera-continuous", 21, 2));
        let observations = task.environment();
        assert_eq!((observations.n_actions(), observations.n_features()), (0, 21));
        assert_eq!(task.controller_names(), ["act-argument"]);
        assert!(task.controller("act-argument").is_some() && discrete.controller("act-argument").is_none());
    }

    /// Dial has continuous actions only: its discrete side has its
    /// observations and labels and no action, its sets and controllers are
    /// found by name, and it takes no parameter.
    #[test]
    fn dial_is_a_task_of_continuous_actions_only() {
        let kinds = TaskKinds::built_in();
        let task = kinds.build(table("kind = \"dial\"")).unwrap();
        let mut env = task.environment();
        assert_eq!((env.name(), env.n_actions(), env.n_features(), env.n_observations()), ("dial", 0, 4, Some(4)));
        assert_eq!(
            (0..4).map(|x| env.observation_label(x)).collect::<Vec<_>>(),
            ["cue-0", "cue-1", "knob-0", "knob-1"]
        );
        let mut rng = <crate::Rng as rand::SeedableRng>::seed_from_u64(1);
        let mut obs = crate::Observation { features: vec![0.0; 4], index: None };
        env.reset(&mut rng, &mut obs);
        assert!(obs.index.is_some_and(|x| x < 2), "the cue is shown first");
        let e = env.step(0, &mut rng, &mut obs).unwrap_err();
        assert_eq!(e.to_string(), "dial: action 0 is out of range (the environment has 0 actions)");
        let continuous = task.continuous_environment().unwrap();
        assert_eq!((continuous.action_bounds().low(), continuous.action_bounds().high()), (&[0.0][..], &[4.0][..]));
        assert_eq!(task.continuous_option_set_names(), ["dial-4", "dial-primitive"]);
        assert_eq!(task.continuous_option_set("dial-4").unwrap().options().len(), 4);
        assert_eq!(task.continuous_option_set("dial-primitive").unwrap().options()[0].name, "gaussian");
        assert!(task.continuous_option_set("dial-5").is_none() && task.option_set("dial-4").is_none());
        assert_eq!(task.controller_names(), ["act-argument", "report-low", "report-high"]);
        let mut action = [0.0];
        task.controller("report-high").unwrap().act(&[0.0; 4], &[], &mut action);
        assert_eq!(action, [3.0]);
        task.controller("act-argument").unwrap().act(&[0.0; 4], &[2.5], &mut action);
        assert_eq!(action, [2.5]);
        assert!(task.controller("turn").is_none());
        let e = kinds.build(table("kind = \"dial\"\nsteps = 3")).unwrap_err();
        assert!(e.contains("unknown field `steps`"), "{e}");
        // A discrete task has none of it.
        let maze = kinds.build(table("kind = \"treemaze\"")).unwrap();
        assert!(maze.continuous_environment().is_none() && maze.controller_names().is_empty());
    }

    #[test]
    fn a_kind_can_be_replaced() {
        let kinds = TaskKinds::built_in().with("treemaze", |_| Err("mine".into()));
        assert_eq!(kinds.names().len(), 6);
        assert_eq!(kinds.build(table("kind = \"treemaze\"")).unwrap_err(), "mine");
    }
}
