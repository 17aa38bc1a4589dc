//! Option sets for Python: written in the experiment files' `[[options]]`
//! vocabulary (with Python callables for closed-loop policies and
//! terminations), built in by name, or random OOIs; and their masks.

use crate::pyenv::PyController;
use crate::spaces::ActionKind;
use crate::{guard, toml_table};
use ooi::experiment::options_file::{Labels, OptionSpec};
use ooi::options::{ControllerRef, FixedTopLevel, InitiationSet, NamedOoiError, OptionDef, OptionPolicy, Termination};
use ooi::task::TaskKinds;
use ooi::{Observation, OptionSet, Rng};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::SeedableRng;
use std::sync::Arc;

/// A resolved option set: sizes known, labels resolved.
#[pyclass(module = "ooi._core", frozen)]
#[derive(Clone)]
pub struct OptionSetCore {
    /// The set.
    pub set: OptionSet,
    /// Whether some option calls Python (the learner then keeps the GIL).
    pub python: bool,
    /// The built-in expert top level the set comes with (`top_level =
    /// "expert"` of the experiment files), if asked for.
    pub expert: Option<FixedTopLevel>,
    /// The observation labels of the built-in environment a built-in set
    /// belongs to (empty for a continuous one); `None` for other sets.
    pub labels: Option<Vec<String>>,
}

fn value(json: &str, what: &str) -> PyResult<toml::Value> {
    serde_json::from_str::<toml::Value>(json).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
}

/// One option as the Python side hands it over: its name, its policy and
/// its termination, each as the JSON of the `[[options]]` value or a
/// callable.
type Spec = (String, Option<String>, Option<Py<PyAny>>, Option<String>, Option<Py<PyAny>>);

/// One option of `build`: its `[[options]]` spec resolved against
/// `labels`, with the Python callables (if any) as its controller. The flag
/// says whether it calls Python.
fn option(spec: Spec, labels: &Labels, discrete: bool, actions: &ActionKind) -> PyResult<(OptionDef, bool)> {
    let (name, policy, policy_fn, ends, ends_fn) = spec;
    let at = |f: &str| format!("options: option `{name}`: {f}");
    let learned = toml::Value::String("learned".into());
    let spec = OptionSpec {
        name: name.clone(),
        policy: match &policy {
            Some(j) => value(j, &at("policy"))?,
            None => learned.clone(),
        },
        ends: match &ends {
            Some(j) => value(j, &at("ends"))?,
            None => learned,
        },
    };
    let mut def = spec.build(labels).map_err(|(f, m)| PyValueError::new_err(format!("{}: {m}", at(f))))?;
    if policy_fn.is_none() && ends_fn.is_none() {
        return Ok((def, false));
    }
    let has_policy = policy_fn.is_some();
    let has_ends = ends_fn.is_some();
    let c = ControllerRef(Arc::new(PyController {
        name: name.clone(),
        policy: policy_fn,
        ends: ends_fn,
        discrete,
        n_actions: labels.actions.len(),
        actions: actions.clone(),
    }));
    if has_policy {
        def.policy = OptionPolicy::Controller(c.clone());
    }
    if has_ends {
        def.termination = Termination::Controller(c);
    }
    Ok((def, true))
}

/// The initiation sets of `build`: everywhere without `after`, otherwise
/// the experiment file's rule (`InitiationSet::named`), with messages that
/// name Python's arguments.
pub(crate) fn initiation_sets(
    names: &[&str],
    after: Option<Vec<(String, Vec<String>)>>,
    start: Option<Vec<String>>,
) -> PyResult<Vec<InitiationSet>> {
    let n = names.len();
    let Some(after) = after else {
        if start.is_some() {
            return Err(PyValueError::new_err("start: only goes with `after`"));
        }
        return Ok(vec![InitiationSet::everywhere(n); n]);
    };
    let unknown = |what: &str, name: &str| {
        PyValueError::new_err(format!("{what}: unknown option `{name}`; the options are: {}", names.join(", ")))
    };
    let by_name = after.iter().map(|(previous, nexts)| (previous.as_str(), nexts.as_slice()));
    InitiationSet::named(names, by_name, start.as_deref()).map_err(|e| match e {
        NamedOoiError::UnknownPrevious(previous) => unknown("after", &previous),
        NamedOoiError::UnknownNext { previous, name } => unknown(&format!("after[{previous:?}]"), &name),
        NamedOoiError::UnknownStart(name) => unknown("start", &name),
        NamedOoiError::NotListed(name) => PyValueError::new_err(format!(
            "after: option `{name}` is not listed; with `after`, list the options that may follow every option"
        )),
    })
}

#[pymethods]
impl OptionSetCore {
    /// The set of `specs` over `action_labels` (and `observation_labels`,
    /// empty for a continuous env) with OOIs `after` (previous option →
    /// options that may follow it; `None`: no OOIs) and `start`. `discrete`:
    /// callables see the observation's index (a `Discrete` space), else its
    /// features; `action_components`: `(start, n)` of each component of a
    /// `MultiDiscrete` action space, whose callables may return components.
    #[staticmethod]
    #[pyo3(signature = (specs, after, start, observation_labels, action_labels, discrete, action_components=None))]
    fn build(
        specs: Vec<Spec>,
        after: Option<Vec<(String, Vec<String>)>>,
        start: Option<Vec<String>>,
        observation_labels: Vec<String>,
        action_labels: Vec<String>,
        discrete: bool,
        action_components: Option<Vec<(i64, usize)>>,
    ) -> PyResult<OptionSetCore> {
        guard("OptionSet", || {
            let labels = Labels { observations: observation_labels, actions: action_labels };
            let actions = ActionKind::new(action_components);
            let mut options = Vec::with_capacity(specs.len());
            let mut python = false;
            for spec in specs {
                let (def, calls_python) = option(spec, &labels, discrete, &actions)?;
                python |= calls_python;
                options.push(def);
            }
            let names: Vec<&str> = options.iter().map(|o| o.name.as_str()).collect();
            let initiation = initiation_sets(&names, after, start)?;
            let set = OptionSet::new(labels.actions.len(), options, initiation)
                .map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
            Ok(OptionSetCore { set, python, expert: None, labels: None })
        })
    }

    /// The built-in option set `name` of the first built-in environment
    /// that has it, with that environment's parameters `params` (JSON); with
    /// `expert`, the set the environment's built-in expert top level runs on,
    /// and that top level (`top_level = "expert"` of the experiment files).
    #[staticmethod]
    #[pyo3(signature = (name, params, expert=false))]
    fn builtin(name: &str, params: &str, expert: bool) -> PyResult<OptionSetCore> {
        guard("OptionSet.builtin", || {
            let kinds = TaskKinds::built_in();
            let mut known = Vec::new();
            let mut experts = Vec::new();
            for kind in kinds.names() {
                let mut table = toml_table(params, "parameters")?;
                table.insert("kind".into(), toml::Value::String(kind.into()));
                let Ok(task) = kinds.build(table) else { continue };
                let labels = || Some(Labels::of(task.environment().as_ref()).observations);
                if expert {
                    if let Some((set, mu)) = task.expert(name) {
                        return Ok(OptionSetCore { set, python: false, expert: Some(mu), labels: labels() });
                    }
                } else if let Some(set) = task.option_set(name) {
                    return Ok(OptionSetCore { set, python: false, expert: None, labels: labels() });
                }
                let names = task.option_set_names();
                experts.extend(names.iter().filter(|n| task.expert(n).is_some()).cloned());
                known.extend(names);
            }
            if expert && known.iter().any(|n| n == name) {
                return Err(PyValueError::new_err(format!(
                    "expert: option set `{name}` has no built-in expert; the sets with one are: {}",
                    experts.join(", ")
                )));
            }
            Err(PyValueError::new_err(format!(
                "name: unknown option set `{name}`; the built-in sets are: {} (and alternate-2 of a pomdp, with file=…, max_steps=…)",
                known.join(", ")
            )))
        })
    }

    /// `n` learned options with random OOIs over `n_actions` actions (the
    /// paper's "Modified DuplicatedInput"), drawn from `seed`.
    #[staticmethod]
    fn random(n: usize, n_actions: usize, seed: u64) -> PyResult<OptionSetCore> {
        if n == 0 || n_actions == 0 {
            return Err(PyValueError::new_err("n and n_actions: must be at least 1"));
        }
        let set = OptionSet::random_oois(n, n_actions, &mut Rng::seed_from_u64(seed));
        Ok(OptionSetCore { set, python: false, expert: None, labels: None })
    }

    /// The same options without OOIs.
    fn without_oois(&self) -> PyResult<OptionSetCore> {
        if self.expert.is_some() {
            return Err(PyValueError::new_err("without_oois: the expert runs on the designed OOIs"));
        }
        Ok(OptionSetCore { set: self.set.without_oois(), ..self.clone() })
    }

    /// The same options with learned OOIs ([`OptionSet::with_learned_oois`]):
    /// every option may start anywhere, and the top level sees the option
    /// that just ended.
    fn with_learned_oois(&self) -> PyResult<OptionSetCore> {
        if self.expert.is_some() {
            return Err(PyValueError::new_err("with_learned_oois: the expert runs on the designed OOIs"));
        }
        if self.set.n_options() < 2 {
            return Err(PyValueError::new_err(
                "with_learned_oois: learned OOIs need at least 2 options to choose between",
            ));
        }
        Ok(OptionSetCore { set: self.set.with_learned_oois(), ..self.clone() })
    }

    /// Whether the OOIs are learned.
    #[getter]
    fn learned_oois(&self) -> bool {
        self.set.learned_oois()
    }

    /// The set with observation filters, as an experiment file's
    /// `[agents.in]`: option `name` may start only in the observations
    /// listed for it (labels, or indices as text), on top of its OOIs.
    /// `observation_labels` are the env's (default: those of the built-in
    /// environment a built-in set belongs to).
    #[pyo3(signature = (filters, observation_labels=None))]
    fn only_in(
        &self,
        filters: Vec<(String, Vec<String>)>,
        observation_labels: Option<Vec<String>>,
    ) -> PyResult<OptionSetCore> {
        if self.expert.is_some() {
            return Err(PyValueError::new_err("only_in: the expert runs on the designed OOIs"));
        }
        let observations = observation_labels.or_else(|| self.labels.clone()).ok_or_else(|| {
            PyValueError::new_err("only_in: the observations' labels are unknown; pass observation_labels")
        })?;
        let labels = Labels { observations, actions: Vec::new() };
        let mut initiation = self.set.initiation_sets().to_vec();
        for (name, listed) in &filters {
            let at = format!("only_in[{name:?}]");
            let j = self.set.find(name).ok_or_else(|| {
                let names: Vec<&str> = self.set.options().iter().map(|o| o.name.as_str()).collect();
                PyValueError::new_err(format!(
                    "{at}: no option is named `{name}`; the options are: {}",
                    names.join(", ")
                ))
            })?;
            let mut allowed = vec![false; labels.observations.len()];
            for label in listed {
                allowed[labels.observation(label).map_err(|m| PyValueError::new_err(format!("{at}: {m}")))?] = true;
            }
            initiation[j].observations = Some(allowed);
        }
        let set = OptionSet::new(self.set.n_actions(), self.set.options().to_vec(), initiation)
            .map_err(|e| PyValueError::new_err(format!("only_in: {e}")))?;
        Ok(OptionSetCore { set, ..self.clone() })
    }

    /// Whether the set comes with the built-in expert top level.
    #[getter]
    fn expert(&self) -> bool {
        self.expert.is_some()
    }
    /// Whether the set knows its environment's observation labels (a
    /// built-in set), which `only_in` then resolves against by default.
    #[getter]
    fn labels_known(&self) -> bool {
        self.labels.is_some()
    }

    /// The options' names, in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.set.options().iter().map(|o| o.name.clone()).collect()
    }
    /// Primitive actions the set is over.
    #[getter]
    fn n_actions(&self) -> usize {
        self.set.n_actions()
    }
    /// Whether some option calls Python.
    #[getter]
    fn python(&self) -> bool {
        self.python
    }

    /// Checks the set against an env of `n_actions` actions and, if
    /// discrete, `n_observations` observations.
    #[pyo3(signature = (n_actions, n_observations=None))]
    fn check(&self, n_actions: usize, n_observations: Option<usize>) -> PyResult<()> {
        self.set.check_sizes(n_actions, n_observations).map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
        self.set.check_successors(n_observations).map_err(|e| PyValueError::new_err(format!("options: {e}")))
    }

    /// `mask[ω]`: ω may start in observation `observation` (an index, or
    /// `None` for a continuous env) after `previous` (`None`: the start).
    #[pyo3(signature = (observation, previous))]
    fn top_mask(&self, observation: Option<usize>, previous: Option<usize>) -> PyResult<Vec<bool>> {
        if let Some(p) = previous.filter(|&p| p >= self.set.n_options()) {
            return Err(PyValueError::new_err(format!("previous: option {p} of {}", self.set.n_options())));
        }
        let mut mask = vec![0.0; self.set.n_outputs()];
        self.set.top_mask(observation, previous, &mut mask);
        Ok(mask[..self.set.n_options()].iter().map(|&m| m > 0.0).collect())
    }

    /// The names of the options whose policy or termination is learned (an
    /// `OptionsEnv` cannot execute those by itself).
    fn learned(&self) -> Vec<String> {
        self.set
            .options()
            .iter()
            .filter(|o| {
                matches!(o.policy, OptionPolicy::Learned { .. }) || matches!(o.termination, Termination::Learned)
            })
            .map(|o| o.name.clone())
            .collect()
    }

    /// What fixed option `option` does at the observation (`index`, and
    /// `features` for closed-loop options): `(action, ends)`.
    #[pyo3(signature = (option, index, features))]
    fn option_step(&self, option: usize, index: Option<usize>, features: Vec<f32>) -> PyResult<(usize, bool)> {
        if option >= self.set.n_options() {
            return Err(PyValueError::new_err(format!("option: {option} of {}", self.set.n_options())));
        }
        let mut mask = vec![0.0; self.set.n_outputs()];
        let obs = Observation { features, index };
        let allowed = self.set.option_mask_at(option, &obs, &mut mask);
        if let Some(e) = crate::pyenv::take_pending() {
            return Err(e);
        }
        let name = &self.set.options()[option].name;
        match allowed {
            0 => Err(PyValueError::new_err(format!(
                "option `{name}` has no action or termination for observation {index:?}"
            ))),
            1 => {
                let k = mask.iter().position(|&m| m > 0.0).expect("one allowed output");
                let out = self.set.output(k);
                match out.choice {
                    ooi::options::Choice::Action(a) => Ok((a, out.end)),
                    ooi::options::Choice::Option(_) => unreachable!("an option's mask allows actions only"),
                }
            }
            _ => Err(PyValueError::new_err(format!(
                "option `{name}` has a learned policy or termination; OptionsEnv executes fixed options only"
            ))),
        }
    }
}
