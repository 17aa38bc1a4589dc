//! Options written in an experiment file (`[[options]]`), by the labels of a
//! discrete environment's observations and actions.
//!
//! ```toml
//! [[options]]
//! name = "up"
//! policy = { "*" = "east", junction = "north" }  # observation -> action; "*": every other one
//! ends = ["junction"]                            # ends after acting there; or "always", "never", "learned"
//!
//! [[options]]
//! name = "explore"
//! policy = "learned"                 # or { learned = ["east", "west"] }: learned over these only
//! ends = "learned"
//! ```
//!
//! A label is what the environment's `observation_label` / `action_label`
//! give (a `.pomdp` file's names), or a decimal index. Both `policy` and
//! `ends` default to `"learned"`.
//!
//! Over continuous actions (a task with
//! [`crate::task::Task::continuous_environment`]), an option is a controller
//! the task registers, and may take an argument θ chosen when it starts
//! (learned by CACLA, [`crate::agent::Cacla`]):
//!
//! ```toml
//! [[options]]
//! name = "set"
//! policy = "controller:act-argument"         # a controller of the task (Task::controller)
//! argument = { low = [0.0], high = [4.0] }   # θ ∈ [low, high]; none: no argument
//! ```
//!
//! Such an option ends when its controller says (no `ends`). A learned
//! Gaussian option over the box takes no argument; its mean and log σ are
//! outputs of the learner's network, and it ends as `ends` says:
//!
//! ```toml
//! [[options]]
//! name = "swing"
//! policy = "gaussian"                        # or "learned", over continuous actions only
//! ends = "learned"                           # or "always", "never"
//! ```

use crate::action::{Bounds, BoundsError};
use crate::options::parametric::{ContinuousOption, GaussianEnds};
use crate::options::{OptionDef, OptionPolicy, Termination};
use crate::task::Task;
use crate::Environment;

/// One `[[options]]` table as written.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionSpec {
    /// Name, unique among the file's options; agents list options by it.
    pub name: String,
    /// `"learned"`, `{ learned = [actions] }`, or a table observation → action.
    #[serde(default = "learned")]
    pub policy: toml::Value,
    /// `"learned"`, `"always"`, `"never"`, or the observations after acting
    /// in which the option ends.
    #[serde(default = "learned")]
    pub ends: toml::Value,
}

fn learned() -> toml::Value {
    toml::Value::String("learned".into())
}

/// `argument = { low = [...], high = [...] }`: the box of a parametric
/// option's argument θ, one pair of bounds per dimension.
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArgumentSpec {
    /// Lower bounds.
    pub low: Vec<f32>,
    /// Upper bounds.
    pub high: Vec<f32>,
}

/// One `[[options]]` table as an experiment file writes it: an
/// [`OptionSpec`] over discrete actions, or a controller's option (with an
/// argument or not) over continuous ones.
#[derive(Clone, Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptionTable {
    /// Name, unique among the file's options; agents list options by it.
    pub name: String,
    /// As [`OptionSpec::policy`], or `"controller:NAME"`.
    #[serde(default)]
    pub policy: Option<toml::Value>,
    /// As [`OptionSpec::ends`]; a controller's option takes none.
    #[serde(default)]
    pub ends: Option<toml::Value>,
    /// θ's box, for a controller's option.
    #[serde(default)]
    pub argument: Option<ArgumentSpec>,
}

/// An option of the file, built.
#[derive(Clone, Debug)]
pub enum FileOption {
    /// Over the environment's discrete actions.
    Discrete(OptionDef),
    /// A controller over its continuous actions.
    Continuous(ContinuousOption),
}

impl FileOption {
    /// The option's name.
    pub fn name(&self) -> &str {
        match self {
            FileOption::Discrete(o) => &o.name,
            FileOption::Continuous(o) => &o.name,
        }
    }
}

/// What a file's options are built against: the environment's labels and
/// name, and the task (its controllers, whether its actions are discrete,
/// continuous or both).
pub struct OptionContext<'a> {
    /// The discrete environment's labels.
    pub labels: &'a Labels,
    /// The environment's name, for messages.
    pub env: &'a str,
    /// Whether the environment has discrete actions (a task of continuous
    /// actions only has none, [`crate::task::ObservationsOnly`]).
    pub discrete: bool,
    /// The task.
    pub task: &'a dyn Task,
}

impl OptionTable {
    /// The option: a controller's (`policy = "controller:NAME"`) if the
    /// task has continuous actions, otherwise as [`OptionSpec::build`].
    pub fn build(&self, cx: &OptionContext) -> Result<FileOption, OptionError> {
        let policy = self.policy.as_ref().and_then(|p| p.as_str());
        let controller = policy.and_then(|p| p.strip_prefix("controller:"));
        let continuous = cx.task.continuous_environment().is_some();
        // "gaussian", or "learned" where the actions are continuous only: a
        // learned Gaussian over the box.
        let learned_policy = self.policy.is_none() || policy == Some("learned");
        let gaussian = policy == Some("gaussian") || (learned_policy && !cx.discrete);
        if gaussian {
            return self.gaussian(cx, continuous).map(FileOption::Continuous);
        }
        let Some(controller) = controller else {
            if self.argument.is_some() {
                let m = match continuous {
                    true => {
                        "only a controller's option takes an argument: give it policy = \"controller:NAME\"".to_owned()
                    }
                    false => format!(
                        "an option with an argument (a parametric option) needs continuous actions and a controller \
                         (policy = \"controller:NAME\"); the `{}` environment's actions are discrete, and a table or \
                         learned policy acts without argument",
                        cx.env
                    ),
                };
                return Err(("argument", m));
            }
            if !cx.discrete {
                let m = format!(
                    "the `{}` environment's actions are continuous only: an option is a controller, policy = \"controller:NAME\" ({})",
                    cx.env,
                    registered(cx.task)
                );
                return Err(("policy", m));
            }
            let spec = OptionSpec {
                name: self.name.clone(),
                policy: self.policy.clone().unwrap_or_else(learned),
                ends: self.ends.clone().unwrap_or_else(learned),
            };
            return spec.build(cx.labels).map(FileOption::Discrete);
        };
        if !continuous {
            let m = format!(
                "`controller:{controller}`: controllers act over continuous actions; the `{}` environment's actions are \
                 discrete (use a table policy or \"learned\")",
                cx.env
            );
            return Err(("policy", m));
        }
        let Some(c) = cx.task.controller(controller) else {
            return Err(("policy", format!("no controller is named `{controller}`; {}", registered(cx.task))));
        };
        if self.ends.is_some() {
            return Err(("ends", "an option with a controller ends when its controller says; remove `ends`".into()));
        }
        let (low, high) = self.argument.clone().map_or((vec![], vec![]), |a| (a.low, a.high));
        let argument = Bounds::new("argument", low, high).map_err(|e| ("argument", without_field(&e)))?;
        Ok(FileOption::Continuous(ContinuousOption {
            name: self.name.clone(),
            argument,
            policy: crate::options::parametric::ContinuousPolicy::Controller(c),
        }))
    }
}

impl OptionTable {
    /// A learned Gaussian option (`policy = "gaussian"`, or `"learned"` over
    /// continuous actions only), ending as `ends` says: `"learned"` (the
    /// default), `"always"` or `"never"`.
    fn gaussian(&self, cx: &OptionContext, continuous: bool) -> Result<ContinuousOption, OptionError> {
        if !continuous {
            let m = format!(
                "\"gaussian\" is a learned Gaussian over continuous actions; the `{}` environment's actions are \
                 discrete (use \"learned\" for a learned policy over them)",
                cx.env
            );
            return Err(("policy", m));
        }
        if self.argument.is_some() {
            let m = "a learned Gaussian option takes no argument (its action is learned whole); an argument is a \
                     controller's (policy = \"controller:NAME\")";
            return Err(("argument", m.into()));
        }
        let ends = match self.ends.as_ref().map(|e| e.as_str()) {
            None | Some(Some("learned")) => GaussianEnds::Learned,
            Some(Some("always")) => GaussianEnds::Always,
            Some(Some("never")) => GaussianEnds::Never,
            Some(_) => {
                let m = "a learned Gaussian option ends \"learned\", \"always\" or \"never\"";
                return Err(("ends", m.into()));
            }
        };
        Ok(ContinuousOption::gaussian(&self.name, ends))
    }
}

/// "the task registers: a, b" or that it registers none.
fn registered(task: &dyn Task) -> String {
    let names = task.controller_names();
    match names.is_empty() {
        true => "this task registers no controller".into(),
        false => format!("the task registers: {}", names.join(", ")),
    }
}

/// A [`BoundsError`] of the field `argument`, without that field (the
/// experiment error names it).
fn without_field(e: &BoundsError) -> String {
    let m = e.to_string();
    m.strip_prefix("argument: ").map_or(m.clone(), str::to_owned)
}

/// The names of an environment's observations (empty if it is not discrete)
/// and actions.
#[derive(Clone, Debug, PartialEq)]
pub struct Labels {
    /// `observations[x]` labels observation `x`.
    pub observations: Vec<String>,
    /// `actions[a]` labels action `a`.
    pub actions: Vec<String>,
}

impl Labels {
    /// The labels `env` gives.
    pub fn of(env: &dyn Environment) -> Labels {
        Labels {
            observations: (0..env.n_observations().unwrap_or(0)).map(|x| env.observation_label(x)).collect(),
            actions: (0..env.n_actions()).map(|a| env.action_label(a)).collect(),
        }
    }

    /// The observation labelled `label`, or of index `label`.
    pub fn observation(&self, label: &str) -> Result<usize, LabelError> {
        if self.observations.is_empty() {
            return Err(LabelError::NotDiscrete { label: label.to_owned() });
        }
        resolve(label, &self.observations, "observation")
    }

    /// The action labelled `label`, or of index `label`.
    pub fn action(&self, label: &str) -> Result<usize, LabelError> {
        resolve(label, &self.actions, "action")
    }
}

/// A label [`Labels`] does not know.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum LabelError {
    /// An observation named where the observations are not discrete.
    #[error("observation `{label}`: this environment's observations are not discrete, so options cannot name them")]
    NotDiscrete {
        /// As written.
        label: String,
    },
    /// Neither a label nor an index in range.
    #[error("unknown {what} `{label}`; the {what}s are: {} (or an index 0–{})", shown(labels), labels.len().saturating_sub(1))]
    Unknown {
        /// `"observation"` or `"action"`.
        what: &'static str,
        /// As written.
        label: String,
        /// The labels there are.
        labels: Vec<String>,
    },
}

/// The first 40 labels, and how many there are if more.
fn shown(labels: &[String]) -> String {
    const SHOWN: usize = 40;
    let shown: Vec<&str> = labels.iter().take(SHOWN).map(|s| s.as_str()).collect();
    let more = if labels.len() > SHOWN { format!(", … ({} in all)", labels.len()) } else { String::new() };
    format!("{}{more}", shown.join(", "))
}

fn resolve(label: &str, labels: &[String], what: &'static str) -> Result<usize, LabelError> {
    if let Some(i) = labels.iter().position(|l| l == label) {
        return Ok(i);
    }
    if let Ok(i) = label.parse::<usize>() {
        if i < labels.len() {
            return Ok(i);
        }
    }
    Err(LabelError::Unknown { what, label: label.to_owned(), labels: labels.to_vec() })
}

/// A label written as a string, or an index written as an integer.
fn label_of(value: &toml::Value, what: &str) -> Result<String, String> {
    match value {
        toml::Value::String(s) => Ok(s.clone()),
        toml::Value::Integer(i) if *i >= 0 => Ok(i.to_string()),
        other => Err(format!("expected an {what} label (a string) or index, found {other}")),
    }
}

fn labels_in(value: &toml::Value, what: &str) -> Result<Vec<String>, String> {
    match value {
        toml::Value::Array(items) => items.iter().map(|v| label_of(v, what)).collect(),
        other => Err(format!("expected a list of {what} labels, found {other}")),
    }
}

/// A problem with one option: the sub-field (`policy`, `ends`) and what.
pub type OptionError = (&'static str, String);

impl OptionSpec {
    /// The option, its labels resolved against `labels`.
    pub fn build(&self, labels: &Labels) -> Result<OptionDef, OptionError> {
        let n_actions = labels.actions.len();
        let policy = match &self.policy {
            toml::Value::String(s) if s == "learned" => OptionPolicy::Learned { allowed: vec![true; n_actions] },
            toml::Value::Table(t) if t.len() == 1 && t.contains_key("learned") => {
                let mut allowed = vec![false; n_actions];
                for label in labels_in(&t["learned"], "action").map_err(|m| ("policy", m))? {
                    allowed[labels.action(&label).map_err(|m| ("policy", m.to_string()))?] = true;
                }
                if !allowed.contains(&true) {
                    return Err(("policy", "`learned = []` allows no action; list at least one".into()));
                }
                OptionPolicy::Learned { allowed }
            }
            toml::Value::Table(t) => OptionPolicy::Fixed(self.table(t, labels).map_err(|m| ("policy", m))?),
            other => {
                let m = format!(
                    "expected \"learned\", {{ learned = [actions] }} or a table observation = action, found {other}"
                );
                return Err(("policy", m));
            }
        };
        let termination = match &self.ends {
            toml::Value::String(s) => match s.as_str() {
                "learned" => Termination::Learned,
                "always" => Termination::Always,
                "never" => Termination::Never,
                other => {
                    let m = format!(
                        "unknown value `{other}`; use \"learned\", \"always\", \"never\" or a list of observations"
                    );
                    return Err(("ends", m));
                }
            },
            value @ toml::Value::Array(_) => {
                let mut ends = vec![false; labels.observations.len()];
                for label in labels_in(value, "observation").map_err(|m| ("ends", m))? {
                    ends[labels.observation(&label).map_err(|m| ("ends", m.to_string()))?] = true;
                }
                Termination::Table(ends)
            }
            other => {
                let m = format!("expected \"learned\", \"always\", \"never\" or a list of observations, found {other}");
                return Err(("ends", m));
            }
        };
        Ok(OptionDef { name: self.name.clone(), policy, termination })
    }

    /// A fixed policy's table over every observation.
    fn table(&self, t: &toml::Table, labels: &Labels) -> Result<Vec<usize>, String> {
        let n = labels.observations.len();
        if n == 0 {
            return Err("a table policy needs an environment with discrete observations".into());
        }
        let mut table: Vec<Option<usize>> = vec![None; n];
        let mut default = None;
        for (key, value) in t {
            let action = labels.action(&label_of(value, "action")?).map_err(|e| e.to_string())?;
            if key == "*" {
                default = Some(action);
                continue;
            }
            let x = labels.observation(key).map_err(|e| e.to_string())?;
            if table[x].replace(action).is_some() {
                return Err(format!("observation `{}` is given twice", labels.observations[x]));
            }
        }
        let missing: Vec<&str> =
            (0..n).filter(|&x| table[x].is_none()).map(|x| labels.observations[x].as_str()).collect();
        match default {
            Some(a) => Ok(table.into_iter().map(|t| t.unwrap_or(a)).collect()),
            None if missing.is_empty() => Ok(table.into_iter().map(|t| t.expect("all given")).collect()),
            None => Err(format!(
                "the table misses observation{} {}; give each an action or add \"*\" = action for every other one",
                if missing.len() > 1 { "s" } else { "" },
                missing.iter().map(|m| format!("`{m}`")).collect::<Vec<_>>().join(", ")
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels() -> Labels {
        Labels {
            observations: vec!["corridor".into(), "junction".into(), "goal".into()],
            actions: vec!["east".into(), "west".into(), "north".into()],
        }
    }

    fn spec(text: &str) -> OptionSpec {
        toml::from_str(&format!("name = \"o\"\n{text}")).unwrap()
    }

    #[test]
    fn tables_resolve_labels_indices_and_the_default() {
        let o = spec("policy = { \"*\" = \"east\", junction = \"north\", \"2\" = 1 }\nends = [\"junction\", \"0\"]")
            .build(&labels())
            .unwrap();
        assert_eq!(o.policy, OptionPolicy::Fixed(vec![0, 2, 1]));
        assert_eq!(o.termination, Termination::Table(vec![true, true, false]));
    }

    #[test]
    fn learned_over_a_subset() {
        let o = spec("policy = { learned = [\"west\", 2] }").build(&labels()).unwrap();
        assert_eq!(o.policy, OptionPolicy::Learned { allowed: vec![false, true, true] });
        assert_eq!(o.termination, Termination::Learned);
        let o = spec("ends = \"always\"").build(&labels()).unwrap();
        assert_eq!(o.policy, OptionPolicy::Learned { allowed: vec![true; 3] });
        assert_eq!(o.termination, Termination::Always);
        assert_eq!(spec("ends = \"never\"").build(&labels()).unwrap().termination, Termination::Never);
    }

    #[test]
    fn errors_name_the_sub_field_and_the_valid_labels() {
        let (f, m) = spec("policy = { corridor = \"up\" }").build(&labels()).unwrap_err();
        assert_eq!(f, "policy");
        assert!(m.contains("unknown action `up`; the actions are: east, west, north (or an index 0–2)"), "{m}");
        let (f, m) = spec("policy = { corridor = \"east\" }").build(&labels()).unwrap_err();
        assert_eq!(f, "policy");
        assert!(m.contains("misses observations `junction`, `goal`") && m.contains("\"*\""), "{m}");
        let (f, m) = spec("ends = [\"hall\"]").build(&labels()).unwrap_err();
        assert_eq!(f, "ends");
        assert!(m.contains("unknown observation `hall`; the observations are: corridor, junction, goal"), "{m}");
        let (_, m) = spec("ends = \"sometimes\"").build(&labels()).unwrap_err();
        assert!(m.contains("unknown value `sometimes`"), "{m}");
        let (_, m) = spec("policy = { learned = [] }").build(&labels()).unwrap_err();
        assert!(m.contains("allows no action"), "{m}");
        let (_, m) = spec("policy = { \"3\" = \"east\" }").build(&labels()).unwrap_err();
        assert!(m.contains("unknown observation `3`"), "{m}");
        let (_, m) =
            spec("policy = { junction = \"east\", \"1\" = \"west\", \"*\" = 0 }").build(&labels()).unwrap_err();
        assert!(m.contains("`junction` is given twice"), "{m}");
        let continuous = Labels { observations: vec![], actions: labels().actions };
        let (_, m) = spec("policy = { \"*\" = \"east\" }").build(&continuous).unwrap_err();
        assert!(m.contains("discrete"), "{m}");
    }
}
