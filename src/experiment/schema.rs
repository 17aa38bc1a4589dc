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

use crate::envs::{
    DuplicatedInput, DuplicatedInputConfig, Khepera, KheperaConfig, ObjectGathering, ObjectGatheringConfig, TreeMaze,
    TreeMazeConfig,
};
use crate::options::{FixedTopLevel, InitiationSet, OptionSet};
use crate::{option_sets, Environment, LearnerConfig};
use std::collections::BTreeMap;
use std::fmt;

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
    /// The environment and its parameters.
    pub environment: EnvironmentSpec,
    /// Hyperparameters shared by every agent.
    #[serde(default)]
    pub learner: LearnerConfig,
    /// The agents to compare.
    pub agents: Vec<AgentSpec>,
}

fn default_runs() -> usize {
    20
}

/// An environment with its parameters, tagged by `kind`.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum EnvironmentSpec {
    /// [`TreeMaze`].
    Treemaze(TreeMazeConfig),
    /// [`ObjectGathering`].
    ObjectGathering(ObjectGatheringConfig),
    /// [`DuplicatedInput`].
    DuplicatedInput(DuplicatedInputConfig),
    /// [`Khepera`]: object gathering as a robot simulation.
    Khepera(KheperaConfig),
    /// An explicit POMDP from a `.pomdp` file ([`crate::pomdp::PomdpEnv`]).
    Pomdp(PomdpSpec),
}

/// A `.pomdp` file as an environment.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PomdpSpec {
    /// A shipped POMDP (`tiger`, `load-unload`, `abab`) or a path (relative
    /// to the working directory).
    pub file: String,
    /// Steps per episode (episodes of an explicit POMDP never terminate).
    pub max_steps: usize,
    /// The model, read when the experiment is validated.
    #[serde(skip)]
    pub model: Option<std::sync::Arc<crate::pomdp::Pomdp>>,
}

impl EnvironmentSpec {
    /// A fresh environment.
    pub fn build(&self) -> Box<dyn Environment> {
        match self {
            EnvironmentSpec::Treemaze(c) => Box::new(TreeMaze::new(*c)),
            EnvironmentSpec::ObjectGathering(c) => Box::new(ObjectGathering::new(*c)),
            EnvironmentSpec::DuplicatedInput(c) => Box::new(DuplicatedInput::new(*c)),
            EnvironmentSpec::Khepera(c) => Box::new(Khepera::new(*c)),
            EnvironmentSpec::Pomdp(p) => {
                let model = p.model.clone().expect("the POMDP is read when the experiment is validated");
                Box::new(crate::pomdp::PomdpEnv::new(model, p.max_steps))
            }
        }
    }

    fn check(&mut self) -> Result<(), String> {
        match self {
            EnvironmentSpec::Treemaze(c) => c.check(),
            EnvironmentSpec::ObjectGathering(c) => c.check(),
            EnvironmentSpec::DuplicatedInput(_) => Ok(()),
            EnvironmentSpec::Khepera(c) => c.check(),
            EnvironmentSpec::Pomdp(p) => {
                if p.max_steps == 0 {
                    return Err("max_steps must be at least 1".into());
                }
                p.model = Some(std::sync::Arc::new(crate::pomdp::load(&p.file)?));
                Ok(())
            }
        }
    }

    /// The built-in option set `name` for this environment.
    pub fn option_set(&self, name: &str) -> Option<OptionSet> {
        match self {
            EnvironmentSpec::Treemaze(c) => option_sets::treemaze::by_name(name, c),
            EnvironmentSpec::ObjectGathering(_) => option_sets::object_gathering::by_name(name),
            EnvironmentSpec::DuplicatedInput(_) => option_sets::duplicated_input::by_name(name, 20),
            EnvironmentSpec::Khepera(_) => option_sets::khepera::by_name(name),
            EnvironmentSpec::Pomdp(p) => option_sets::pomdp::by_name(name, p.model.as_ref()?.actions.len()),
        }
    }

    /// The hand-written expert for option set `name`, where the paper has one.
    pub fn expert(&self, name: &str) -> Option<(OptionSet, FixedTopLevel)> {
        match self {
            EnvironmentSpec::ObjectGathering(_) => option_sets::object_gathering::expert(name),
            EnvironmentSpec::Khepera(_) => option_sets::khepera::expert(name),
            _ => None,
        }
    }

    /// Names of the built-in option sets for this environment.
    pub fn option_set_names(&self) -> &'static [&'static str] {
        match self {
            EnvironmentSpec::Treemaze(_) => &option_sets::treemaze::NAMES,
            EnvironmentSpec::ObjectGathering(_) => &option_sets::object_gathering::NAMES,
            EnvironmentSpec::DuplicatedInput(_) => &option_sets::duplicated_input::NAMES,
            EnvironmentSpec::Khepera(_) => &option_sets::khepera::NAMES,
            EnvironmentSpec::Pomdp(_) => &option_sets::pomdp::NAMES,
        }
    }

    /// The best expected return, where known (drawn on plots).
    pub fn optimum(&self) -> Option<f32> {
        match self {
            EnvironmentSpec::Treemaze(c) => Some(c.optimal_return()),
            // A better policy than the expert exists (with `fill = "same"`:
            // alternate until the first emptying, then stay until empty; 16
            // in expectation against the expert's 10), so none is drawn.
            EnvironmentSpec::ObjectGathering(_) | EnvironmentSpec::Khepera(_) => None,
            // Depends on the tape; about 20.7 at the full length of 30.
            EnvironmentSpec::DuplicatedInput(_) => None,
            // ABAB earns at most 1 per step.
            EnvironmentSpec::Pomdp(p) if p.file == "abab" => Some(p.max_steps as f32),
            EnvironmentSpec::Pomdp(_) => None,
        }
    }
}

/// One agent as written.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// Name, unique in the file (a column of the results).
    pub name: String,
    /// A built-in option set of the environment.
    pub options: String,
    /// `"designed"` or `"none"`.
    #[serde(default = "default_oois")]
    pub oois: String,
    /// Custom OOIs: for each option, the options that may follow it.
    #[serde(default)]
    pub after: Option<BTreeMap<String, Vec<String>>>,
    /// With `after`: the options that may start an episode.
    #[serde(default)]
    pub start: Option<Vec<String>>,
    /// `"learned"` or `"expert"` (the paper's hand-written top level, where
    /// the environment has one).
    #[serde(default = "default_top_level")]
    pub top_level: String,
    /// `"mlp"` (default) or `"lstm"`: the hidden layer of this agent's
    /// networks, overriding `[learner]`.
    #[serde(default)]
    pub network: Option<crate::agent::Network>,
    /// LSTM units of this agent, overriding `[learner]`.
    #[serde(default)]
    pub lstm_units: Option<usize>,
    /// `"recurrent"` or `"window"`: how this agent's LSTM is fed, overriding
    /// `[learner]`.
    #[serde(default)]
    pub lstm_input: Option<crate::agent::LstmInput>,
    /// Episodes per run of this agent, overriding the experiment's.
    #[serde(default)]
    pub episodes: Option<usize>,
}

fn default_top_level() -> String {
    "learned".into()
}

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
    /// The environment.
    pub environment: EnvironmentSpec,
    /// Shared hyperparameters.
    pub learner: LearnerConfig,
    /// The agents, in file order.
    pub agents: Vec<Agent>,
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
}

/// An agent's options: a fixed set, or random OOIs drawn for each run.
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
        /// Draw the OOIs (`true`) or give every option every initiation.
        with_oois: bool,
    },
}

impl AgentOptions {
    /// The option set of one run.
    pub fn build(&self, rng: &mut crate::Rng) -> OptionSet {
        match self {
            AgentOptions::Set(set) => set.clone(),
            AgentOptions::Random { n, n_actions, with_oois } => {
                let set = OptionSet::random_oois(*n, *n_actions, rng);
                if *with_oois {
                    set
                } else {
                    set.without_oois()
                }
            }
        }
    }

    /// The set, if it is the same in every run.
    pub fn fixed(&self) -> Option<&OptionSet> {
        match self {
            AgentOptions::Set(set) => Some(set),
            AgentOptions::Random { .. } => None,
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
pub const BUILT_IN: [(&str, &str); 5] = [
    ("treemaze", include_str!("../../experiments/treemaze.toml")),
    ("object-gathering", include_str!("../../experiments/object-gathering.toml")),
    ("duplicated-input", include_str!("../../experiments/duplicated-input.toml")),
    ("abab", include_str!("../../experiments/abab.toml")),
    ("khepera", include_str!("../../experiments/khepera.toml")),
];

impl Experiment {
    /// A built-in experiment by name, or a TOML file by path.
    pub fn load(name_or_path: &str) -> Result<Experiment, ExperimentError> {
        if let Some((name, text)) = BUILT_IN.iter().find(|(n, _)| *n == name_or_path) {
            return Experiment::parse(text, &format!("built-in {name}"));
        }
        let path = std::path::Path::new(name_or_path);
        match std::fs::read_to_string(path) {
            Ok(text) => Experiment::parse(&text, name_or_path),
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
        let err =
            |field: &str, message: String| ExperimentError { source: source.into(), field: field.into(), message };
        // TOML's messages give the line and column, and serde's list the
        // allowed fields and kinds.
        let mut file: ExperimentFile =
            toml::from_str(text).map_err(|e| err("", e.to_string().trim_end().to_string()))?;
        if file.name.is_empty() || !file.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
            return Err(err(
                "name",
                format!("must be non-empty letters, digits, - or _ (it names a directory), found {:?}", file.name),
            ));
        }
        if file.runs == 0 {
            return Err(err("runs", "must be at least 1".into()));
        }
        if file.episodes == 0 {
            return Err(err("episodes", "must be at least 1".into()));
        }
        file.environment.check().map_err(|m| err("environment", m))?;
        file.learner.check().map_err(|m| err("learner", m))?;
        if file.agents.is_empty() {
            return Err(err("agents", "no agent; add an [[agents]] table".into()));
        }
        let env = file.environment.build();
        let mut agents = Vec::new();
        for (i, spec) in file.agents.iter().enumerate() {
            let at = |f: &str| format!("agents[{i}].{f}");
            if spec.name.is_empty() || !spec.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
                return Err(err(
                    &at("name"),
                    format!("must be non-empty letters, digits, - or _, found {:?}", spec.name),
                ));
            }
            if agents.iter().any(|a: &Agent| a.name == spec.name) {
                return Err(err(&at("name"), format!("`{}` names two agents", spec.name)));
            }
            if let Some(n) = spec.options.strip_prefix("random-") {
                let n: usize =
                    n.parse().ok().filter(|&n| n >= 2).ok_or_else(|| {
                        err(&at("options"), format!("`{}`: random-N needs a whole N ≥ 2", spec.options))
                    })?;
                if spec.after.is_some() || spec.start.is_some() || spec.top_level != "learned" {
                    let m = "random OOIs take no `after`, `start` or expert top level";
                    return Err(err(&at("options"), m.into()));
                }
                let with_oois = match spec.oois.as_str() {
                    "designed" => true,
                    "none" => false,
                    other => {
                        let m = format!("unknown value `{other}`; use \"designed\" or \"none\"");
                        return Err(err(&at("oois"), m));
                    }
                };
                let options = AgentOptions::Random { n, n_actions: env.n_actions(), with_oois };
                let learner = agent_learner(&file.learner, spec).map_err(|m| err(&at("lstm_units"), m))?;
                agents.push(Agent {
                    name: spec.name.clone(),
                    options,
                    top_level: None,
                    learner,
                    episodes: spec.episodes,
                });
                continue;
            }
            let designed = file.environment.option_set(&spec.options).ok_or_else(|| {
                err(
                    &at("options"),
                    format!(
                        "unknown option set `{}`; this environment has: {}",
                        spec.options,
                        file.environment.option_set_names().join(", ")
                    ),
                )
            })?;
            let options = match (spec.oois.as_str(), &spec.after) {
                ("designed", None) => designed,
                ("none", None) => designed.without_oois(),
                ("designed", Some(after)) => {
                    custom_oois(&designed, after, spec.start.as_deref()).map_err(|(f, m)| err(&at(&f), m))?
                }
                ("none", Some(_)) => {
                    return Err(err(&at("after"), "is given but oois = \"none\"; remove one of them".into()))
                }
                (other, _) => {
                    return Err(err(&at("oois"), format!("unknown value `{other}`; use \"designed\" or \"none\"")))
                }
            };
            if spec.start.is_some() && spec.after.is_none() {
                return Err(err(&at("start"), "only goes with `after`".into()));
            }
            let (options, top_level) = match spec.top_level.as_str() {
                "learned" => (options, None),
                "expert" => {
                    if spec.oois != "designed" || spec.after.is_some() {
                        let m = "the expert runs on the designed OOIs; remove `oois` and `after`";
                        return Err(err(&at("top_level"), m.into()));
                    }
                    let (set, mu) = file.environment.expert(&spec.options).ok_or_else(|| {
                        let m = format!("option set `{}` has no built-in expert", spec.options);
                        err(&at("top_level"), m)
                    })?;
                    (set, Some(mu))
                }
                other => {
                    let m = format!("unknown value `{other}`; use \"learned\" or \"expert\"");
                    return Err(err(&at("top_level"), m));
                }
            };
            options.check_successors(env.n_observations()).map_err(|e| err(&at("after"), e.to_string()))?;
            let learner = agent_learner(&file.learner, spec).map_err(|m| err(&at("lstm_units"), m))?;
            if spec.episodes == Some(0) {
                return Err(err(&at("episodes"), "must be at least 1".into()));
            }
            agents.push(Agent {
                name: spec.name.clone(),
                options: AgentOptions::Set(options),
                top_level,
                learner,
                episodes: spec.episodes,
            });
        }
        Ok(Experiment {
            source: source.into(),
            text: text.into(),
            name: file.name,
            description: file.description,
            runs: file.runs,
            episodes: file.episodes,
            seed: file.seed,
            environment: file.environment,
            learner: file.learner,
            agents,
        })
    }
}

/// The experiment's hyperparameters with an agent's overrides.
fn agent_learner(base: &LearnerConfig, spec: &AgentSpec) -> Result<LearnerConfig, String> {
    let mut config = *base;
    if let Some(n) = spec.network {
        config.network = n;
    }
    if let Some(u) = spec.lstm_units {
        config.lstm_units = u;
    }
    if let Some(i) = spec.lstm_input {
        config.lstm_input = i;
    }
    config.check()?;
    Ok(config)
}

/// The designed options with OOIs from the file; errors as (field, message).
fn custom_oois(
    designed: &OptionSet,
    after: &BTreeMap<String, Vec<String>>,
    start: Option<&[String]>,
) -> Result<OptionSet, (String, String)> {
    let names: Vec<&str> = designed.options().iter().map(|o| o.name.as_str()).collect();
    let find = |field: String, name: &str| {
        designed
            .find(name)
            .ok_or_else(|| (field, format!("no option is named `{name}`; the options are: {}", names.join(", "))))
    };
    let n = designed.n_options();
    let mut initiation: Vec<InitiationSet> = (0..n)
        .map(|_| InitiationSet { at_start: start.is_none(), after: vec![false; n], observations: None })
        .collect();
    for (previous, nexts) in after {
        let p = find(format!("after.{previous}"), previous)?;
        for next in nexts {
            let j = find(format!("after.{previous}"), next)?;
            initiation[j].after[p] = true;
        }
    }
    if let Some(missing) = names.iter().find(|name| !after.contains_key(**name)) {
        return Err((
            "after".into(),
            format!("option `{missing}` is not listed; give every option the list of options that may follow it"),
        ));
    }
    for s in start.unwrap_or(&[]) {
        let j = find("start".into(), s)?;
        initiation[j].at_start = true;
    }
    OptionSet::new(designed.n_actions(), designed.options().to_vec(), initiation)
        .map_err(|e| ("after".into(), e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn built_in_treemaze_is_valid() {
        let e = Experiment::load("treemaze").unwrap();
        assert_eq!(e.runs, 20);
        assert_eq!(e.episodes, 20000);
        let names: Vec<_> = e.agents.iter().map(|a| a.name.as_str()).collect();
        assert_eq!(names, ["ooi-14", "ooi-8", "ooi-4", "no-ooi-14", "no-ooi-8", "no-ooi-4", "lstm-14"]);
        assert_eq!(e.agents[6].episodes, Some(100_000));
        assert_eq!(e.agents[6].learner.network, crate::agent::Network::Lstm);
        assert_eq!(e.learner, LearnerConfig::default());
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
            Experiment::parse("name = \"t\"\nepisodes = 10\n[environment]\nkind = \"maze\"\n", "x.toml").unwrap_err();
        assert!(e.message.contains("treemaze"), "{e}");
        let e = Experiment::parse("name = \"t\"\nepisodes = 0\n[environment]\nkind = \"treemaze\"\n[[agents]]\nname=\"a\"\noptions=\"treemaze-4\"\n", "x.toml").unwrap_err();
        assert_eq!(e.field, "episodes");
        let e = Experiment::parse("name = \"t\"\nepisodes = 3\n[environment]\nkind = \"treemaze\"\nheight = 0\n[[agents]]\nname=\"a\"\noptions=\"treemaze-4\"\n", "x.toml").unwrap_err();
        assert_eq!(e.field, "environment");
    }
}
