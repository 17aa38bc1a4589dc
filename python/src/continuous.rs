//! `Box` action spaces for Python: parametric options whose policy and
//! termination are Python callables of the observation and the argument θ
//! ([`PyContinuousController`]), their set with its OOIs
//! ([`ContinuousOptionsCore`]), a Gymnasium env with `Box` actions as a
//! [`ContinuousEnvironment`] ([`PyBoxEnv`]), and CACLA over them
//! ([`ContinuousLearnerCore`]).
//!
//! A callable's exception is parked as in [`crate::pyenv`]. The controller's
//! `act` cannot fail, so it parks the exception and writes NaN (the
//! hierarchy clips it to the box's low end); the env's next `step` sees the
//! parked exception and ends the episode with an error before calling
//! Python, and the learner raises the parked exception in its place.

use crate::learner::{in_chunks, learn_error, weights};
use crate::optionset::initiation_sets;
use crate::pyenv::{park, pending, read_observation, take_pending, GymEnv, ObsKind};
use crate::spaces::space_from_json;
use crate::vector_train::{train_vector, Vector, VectorActions};
use crate::{guard, toml_table};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyArrayMethods};
use ooi::action::{ActionError, Bounds, BoundsError, ContinuousEnvironment};
use ooi::agent::{ArgumentRule, Cacla, CaclaConfig, CaclaError, Hierarchy};
use ooi::experiment::results::{self, ArgumentWeights};
use ooi::options::parametric::{ActArgument, ContinuousController, ContinuousOption, ContinuousOptions, GaussianEnds};
use ooi::task::parse_params;
use ooi::{LearnerConfig, Observation, Rng, Step};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rand::SeedableRng;
use std::sync::Arc;

/// A shape as Python writes it: `(2,)`, `()`, `(2, 3)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")),
    }
}

/// `low` and `high` as a box, or a `ValueError` with [`BoundsError`]'s
/// message (`field: low[0] = 3 is above high[0] = 1`); an action space
/// that is not finite also says what to do.
#[pyfunction]
pub fn check_bounds(field: &str, low: Vec<f32>, high: Vec<f32>) -> PyResult<()> {
    bounds(field, low, high).map(|_| ())
}

fn bounds(field: &str, low: Vec<f32>, high: Vec<f32>) -> PyResult<Bounds> {
    Bounds::new(field, low, high).map_err(|e| {
        let hint = match (&e, field) {
            (BoundsError::NotFinite { .. }, "action_space") => {
                "; CACLA explores in units of the box, so give the Learner a bounded \
                 action_space=gymnasium.spaces.Box(low, high, shape) inside the env's (the actions it may take)"
            }
            _ => "",
        };
        PyValueError::new_err(format!("{e}{hint}"))
    })
}

/// What a Python continuous option acts.
#[derive(Debug)]
enum Acts {
    /// Its argument θ (the action box's shape).
    Argument,
    /// `policy(obs, theta) -> action`.
    Callable(Py<PyAny>),
}

/// When a Python continuous option ends.
#[derive(Debug)]
enum Ends {
    Always,
    Never,
    /// `ends(obs, theta) -> bool`.
    Callable(Py<PyAny>),
}

/// A continuous option's policy and termination written in Python, as
/// callables of the observation (its index for a `Discrete` space, else its
/// float32 features) and θ (a float32 array of the argument's shape; empty
/// for an option without argument).
#[derive(Debug)]
pub struct PyContinuousController {
    name: String,
    acts: Acts,
    ends: Ends,
    discrete: bool,
    theta_shape: Vec<usize>,
    action_shape: Vec<usize>,
}

impl PyContinuousController {
    fn arguments<'py>(&self, py: Python<'py>, features: &[f32], theta: &[f32]) -> PyResult<Bound<'py, PyTuple>> {
        let obs = if self.discrete {
            features.iter().position(|&v| v == 1.0).unwrap_or(0).into_pyobject(py)?.into_any()
        } else {
            PyArray1::from_slice(py, features).into_any()
        };
        let theta = PyArray1::from_slice(py, theta).reshape(self.theta_shape.clone())?.into_any();
        PyTuple::new(py, [obs, theta])
    }

    fn call_policy(
        &self,
        py: Python<'_>,
        f: &Py<PyAny>,
        features: &[f32],
        theta: &[f32],
        action: &mut [f32],
    ) -> PyResult<()> {
        let a = f.bind(py).call1(self.arguments(py, features, theta)?)?;
        let kw = PyDict::new(py);
        kw.set_item("dtype", "float32")?;
        let array = py
            .import("numpy")?
            .getattr("asarray")?
            .call((&a,), Some(&kw))
            .ok()
            .and_then(|x| x.cast_into::<PyArrayDyn<f32>>().ok())
            .ok_or_else(|| {
                PyTypeError::new_err(format!(
                    "option `{}`: policy must return an array of floats, found {a:?}",
                    self.name
                ))
            })?;
        let ro = array.readonly();
        let values = ro.as_array();
        // A float stands for a box of one value.
        let scalar = values.ndim() == 0 && action.len() == 1;
        if values.shape() != self.action_shape.as_slice() && !scalar {
            return Err(PyValueError::new_err(format!(
                "option `{}`: policy returned an action of shape {}, the action space's shape is {}",
                self.name,
                shape_text(values.shape()),
                shape_text(&self.action_shape)
            )));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "option `{}`: policy returned a non-finite action {a}",
                self.name
            )));
        }
        for (o, &v) in action.iter_mut().zip(values.iter()) {
            *o = v;
        }
        Ok(())
    }
}

impl ContinuousController for PyContinuousController {
    fn act(&self, features: &[f32], theta: &[f32], action: &mut [f32]) {
        let f = match &self.acts {
            Acts::Argument => return action.copy_from_slice(theta),
            Acts::Callable(f) => f,
        };
        if pending() {
            return action.fill(f32::NAN);
        }
        if let Err(e) = Python::attach(|py| self.call_policy(py, f, features, theta, action)) {
            park(e);
            action.fill(f32::NAN);
        }
    }
    fn ends(&self, features: &[f32], theta: &[f32]) -> bool {
        let f = match &self.ends {
            Ends::Always => return true,
            Ends::Never => return false,
            Ends::Callable(f) => f,
        };
        if pending() {
            return true;
        }
        let r = Python::attach(|py| f.bind(py).call1(self.arguments(py, features, theta)?)?.is_truthy());
        r.unwrap_or_else(|e| {
            park(e);
            true
        })
    }
}

/// One continuous option as the Python side hands it over: its name, what
/// it acts (`"argument"`, or a callable), its argument (low, high, shape;
/// `None`: none, or the action box for `"argument"`), its termination
/// (`"always"`, `"never"`, or a callable).
type Spec = (
    String,
    Option<String>,
    Option<Py<PyAny>>,
    Option<(Vec<f32>, Vec<f32>, Vec<usize>)>,
    Option<String>,
    Option<Py<PyAny>>,
);

/// Options over a `Box` action space with their OOIs.
#[pyclass(module = "ooi._core", frozen)]
#[derive(Clone)]
pub struct ContinuousOptionsCore {
    /// The options.
    pub options: ContinuousOptions,
    /// Whether some option calls Python.
    pub python: bool,
}

#[pymethods]
impl ContinuousOptionsCore {
    /// The set of `specs` over the action box `[low, high]` of `shape`,
    /// with OOIs `after` and `start` as [`crate::optionset::OptionSetCore::build`]'s;
    /// `discrete`: callables see the observation's index (a `Discrete`
    /// space), else its features.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn build(
        specs: Vec<Spec>,
        after: Option<Vec<(String, Vec<String>)>>,
        start: Option<Vec<String>>,
        low: Vec<f32>,
        high: Vec<f32>,
        shape: Vec<usize>,
        discrete: bool,
    ) -> PyResult<ContinuousOptionsCore> {
        guard("OptionSet", || {
            let actions = bounds("action_space", low, high)?;
            let mut options = Vec::with_capacity(specs.len());
            let mut python = false;
            for (name, acts, policy, argument, ends, ends_fn) in specs {
                let at = |f: &str| format!("options: option `{name}`: {f}");
                if let (Some("learned" | "gaussian"), None) = (acts.as_deref(), &policy) {
                    // A learned Gaussian over the box (ooi.Option checked its
                    // ends and that it takes no argument).
                    let ends = match ends.as_deref() {
                        Some("always") => GaussianEnds::Always,
                        Some("never") => GaussianEnds::Never,
                        Some("learned") => GaussianEnds::Learned,
                        other => return Err(PyValueError::new_err(format!("{}: {other:?}", at("ends")))),
                    };
                    if ends_fn.is_some() || argument.is_some() {
                        return Err(PyValueError::new_err(format!(
                            "{}: a learned Gaussian option ends \"always\", \"never\" or \"learned\", and takes no argument",
                            at("policy")
                        )));
                    }
                    options.push(ContinuousOption::gaussian(&name, ends));
                    continue;
                }
                let acts = match (acts.as_deref(), policy) {
                    (_, Some(f)) => Acts::Callable(f),
                    (Some("argument"), None) => Acts::Argument,
                    (other, None) => return Err(PyValueError::new_err(format!("{}: {other:?}", at("policy")))),
                };
                let ends = match (ends.as_deref(), ends_fn) {
                    (_, Some(f)) => Ends::Callable(f),
                    (Some("always"), None) => Ends::Always,
                    (Some("never"), None) => Ends::Never,
                    (other, None) => return Err(PyValueError::new_err(format!("{}: {other:?}", at("ends")))),
                };
                let (low, high, theta_shape) = match (argument, &acts) {
                    (Some(a), _) => a,
                    (None, Acts::Argument) => (actions.low().to_vec(), actions.high().to_vec(), shape.clone()),
                    (None, Acts::Callable(_)) => (vec![], vec![], vec![0]),
                };
                if matches!(acts, Acts::Argument) && low.len() != actions.dim() {
                    return Err(PyValueError::new_err(format!(
                        "{}: policy=\"argument\" acts θ, so θ must have the action space's {} values, found {}",
                        at("argument"),
                        actions.dim(),
                        low.len()
                    )));
                }
                let controller: Arc<dyn ContinuousController> = match (&acts, &ends) {
                    (Acts::Argument, Ends::Always) => Arc::new(ActArgument),
                    _ => {
                        python = true;
                        Arc::new(PyContinuousController {
                            name: name.clone(),
                            acts,
                            ends,
                            discrete,
                            theta_shape,
                            action_shape: shape.clone(),
                        })
                    }
                };
                let o = ContinuousOption::new(&name, low, high, controller)
                    .map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
                options.push(o);
            }
            let names: Vec<&str> = options.iter().map(|o| o.name.as_str()).collect();
            let initiation = initiation_sets(&names, after, start)?;
            let options = ContinuousOptions::new(actions, options, initiation)
                .map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
            Ok(ContinuousOptionsCore { options, python })
        })
    }

    /// No options: one `gaussian` option that acts its argument, drawn over
    /// the action box `[low, high]` ([`ContinuousOptions::primitive`]).
    #[staticmethod]
    fn primitive(low: Vec<f32>, high: Vec<f32>) -> PyResult<ContinuousOptionsCore> {
        Ok(ContinuousOptionsCore {
            options: ContinuousOptions::primitive(bounds("action_space", low, high)?),
            python: false,
        })
    }

    /// The options' names, in order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.options.options().iter().map(|o| o.name.clone()).collect()
    }
    /// Whether some option calls Python.
    #[getter]
    fn python(&self) -> bool {
        self.python
    }
}

/// A Python Gymnasium env with `Box` actions, stepped from Rust
/// ([`GymEnv`]).
pub struct PyBoxEnv {
    gym: GymEnv,
    bounds: Bounds,
    shape: Vec<usize>,
    /// For an action space of another dtype than float32: `(dtype, low,
    /// high)`, the action cast to the dtype and clipped to the space's
    /// bounds there (a float32 bound may round outside a float64 box).
    cast: Option<Cast>,
}

/// An action space's dtype other than float32, and its bounds there.
pub type Cast = (Py<PyAny>, Py<PyAny>, Py<PyAny>);

/// `action` (float32, flat) as the env takes it: reshaped to `shape`, and
/// cast and clipped as `cast` says.
pub fn box_action<'py>(
    py: Python<'py>,
    action: &[f32],
    shape: &[usize],
    cast: Option<&Cast>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_slice(py, action).reshape(shape.to_vec())?.into_any();
    match cast {
        None => Ok(a),
        Some((dtype, low, high)) => {
            let cast = a.call_method1(pyo3::intern!(py, "astype"), (dtype,))?;
            py.import("numpy")?.getattr("clip")?.call1((cast, low, high))
        }
    }
}

impl ContinuousEnvironment for PyBoxEnv {
    fn name(&self) -> &'static str {
        "python"
    }
    fn n_features(&self) -> usize {
        self.gym.n_features()
    }
    fn n_observations(&self) -> Option<usize> {
        self.gym.n_observations()
    }
    fn action_bounds(&self) -> &Bounds {
        &self.bounds
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.gym.reset(rng, observation)
    }
    fn step(&mut self, action: &[f32], _rng: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError> {
        // A controller's exception ends the episode before the env acts.
        let over = ActionError::EpisodeOver { env: "python" };
        if pending() {
            return Err(over);
        }
        let (shape, cast) = (&self.shape, self.cast.as_ref());
        self.gym.step(observation, |py| box_action(py, action, shape, cast)).ok_or(over)
    }
}

/// CACLA's settings by their Python names (`sigma`, `argument_learning_rate`,
/// `argument_hidden`, `argument_rule`), and their defaults, as JSON.
#[pyfunction]
pub fn cacla_defaults() -> String {
    let c = CaclaConfig::default();
    // Through the shortest text of the f32, so that 0.1 reads 0.1.
    let short = |x: f32| x.to_string().parse::<f64>().expect("a float's text");
    serde_json::json!({
        "sigma": short(c.sigma),
        "argument_learning_rate": short(c.learning_rate),
        "argument_hidden": c.hidden,
        "argument_rule": c.rule,
    })
    .to_string()
}

/// CACLA over parametric options (or a Gaussian policy) for a `Box` action
/// space, its RNG, and the state of its acting for evaluation.
#[pyclass(module = "ooi._core", unsendable)]
pub struct ContinuousLearnerCore {
    cacla: Cacla,
    rng: Rng,
    kind: ObsKind,
    config: LearnerConfig,
    /// The options as `act` runs them, apart from training's.
    hierarchy: Hierarchy,
    obs: Observation,
    action: Vec<f32>,
    theta: Vec<f32>,
}

#[pymethods]
impl ContinuousLearnerCore {
    /// A learner of `options` over observations as [`crate::learner::LearnerCore`]'s
    /// (`space` JSON, or `Discrete(n_observations)`, or a float `Box` of
    /// `n_features`); `config` is `LearnerConfig` as JSON, the other
    /// settings CACLA's.
    #[new]
    #[pyo3(signature = (options, n_observations, n_features, config, seed, sigma, argument_learning_rate, argument_hidden, space=None, argument_rule="cacla"))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        options: &ContinuousOptionsCore,
        n_observations: Option<usize>,
        n_features: usize,
        config: &str,
        seed: u64,
        sigma: f32,
        argument_learning_rate: f32,
        argument_hidden: usize,
        space: Option<&str>,
        argument_rule: &str,
    ) -> PyResult<ContinuousLearnerCore> {
        guard("Learner", || {
            let table = toml_table(config, "config")?;
            let config: LearnerConfig =
                parse_params(table).map_err(|e| PyValueError::new_err(format!("Learner: {e}")))?;
            config.check().map_err(|e| PyValueError::new_err(format!("Learner: {e}")))?;
            let kind = match (space, n_observations) {
                (Some(json), _) => ObsKind::Space(Arc::new(space_from_json(json)?)),
                (None, Some(n)) => ObsKind::Discrete(n),
                (None, None) => ObsKind::Box(n_features),
            };
            let set = options.options.set();
            set.check_successors(kind.n_observations()).map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
            let rule = match argument_rule {
                "cacla" => ArgumentRule::Cacla,
                "gradient" => ArgumentRule::Gradient,
                "policy" => ArgumentRule::Policy,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "argument_rule: expected \"cacla\", \"gradient\" or \"policy\", found {other:?}"
                    )))
                }
            };
            let cacla_config =
                CaclaConfig { hidden: argument_hidden, learning_rate: argument_learning_rate, sigma, rule };
            let mut rng = Rng::seed_from_u64(seed);
            let cacla = Cacla::new(options.options.clone(), kind.n_features(), config, cacla_config, &mut rng)
                .map_err(|e| {
                    PyValueError::new_err(match e {
                        CaclaError::Setting { field, expected, found } => {
                            let name = match field {
                                "learning_rate" => "argument_learning_rate",
                                "hidden" => "argument_hidden",
                                other => other,
                            };
                            format!("{name}: must be {expected}, found {found}")
                        }
                        e => format!("Learner: {e}"),
                    })
                })?;
            let dim = options.options.actions().dim();
            Ok(ContinuousLearnerCore {
                hierarchy: cacla.learner().hierarchy().clone(),
                cacla,
                rng,
                obs: Observation { features: vec![0.0; kind.n_features()], index: None },
                kind,
                config,
                action: vec![0.0; dim],
                theta: Vec::new(),
            })
        })
    }

    /// Trains `episodes` episodes on the Python env `env`, stepped from
    /// Rust, its actions reshaped to `shape` (and, for an action space of
    /// another dtype than float32, `cast` = `(dtype, low, high)`).
    #[pyo3(signature = (env, episodes, progress, shape, cast=None))]
    fn learn_python<'py>(
        &mut self,
        py: Python<'py>,
        env: Py<PyAny>,
        episodes: usize,
        progress: bool,
        shape: Vec<usize>,
        cast: Option<Cast>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let bounds = self.cacla.options().actions().clone();
        let mut env = PyBoxEnv { gym: GymEnv::new(env, self.kind.clone()), bounds, shape, cast };
        take_pending();
        let (cacla, rng) = (&mut self.cacla, &mut self.rng);
        let returns = guard("learn", || {
            in_chunks(py, episodes, progress, false, |n, returns| {
                for _ in 0..n {
                    returns.push(cacla.run_episode(&mut env, rng)?.ret);
                }
                Ok(())
            })
        })?;
        Ok(returns.into_pyarray(py))
    }

    /// Trains `episodes` episodes on the Gymnasium vector env `env` of `n`
    /// environments, one lane each, as [`crate::learner::LearnerCore`]'s
    /// `learn_vector` (`shape` and `cast` as [`ContinuousLearnerCore::learn_python`]'s):
    /// for an agent without CACLA's argument actor
    /// ([`ContinuousLearnerCore::uses_argument_actor`]).
    #[pyo3(signature = (env, n, episodes, progress, same_step, shape, cast=None))]
    #[allow(clippy::too_many_arguments)]
    fn learn_vector<'py>(
        &mut self,
        py: Python<'py>,
        env: Bound<'py, PyAny>,
        n: usize,
        episodes: usize,
        progress: bool,
        same_step: bool,
        shape: Vec<usize>,
        cast: Option<Cast>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        take_pending();
        let actions = self.cacla.options().actions();
        let idle = actions.low().iter().zip(actions.high()).map(|(l, h)| 0.5 * (l + h)).collect();
        let (cacla, rng, kind) = (&mut self.cacla, &mut self.rng, &self.kind);
        let returns = guard("learn", || {
            let learner = cacla.lanes_learner().map_err(|_| {
                PyValueError::new_err(
                    "env: CACLA's argument actor learns from one environment at a time: train on one env, \
                     or learn θ with the network (argument_rule=\"policy\")",
                )
            })?;
            let actions = VectorActions::Box { shape: &shape, cast: cast.as_ref(), idle };
            train_vector(py, learner, rng, Vector { env: &env, n, kind, same_step, actions }, episodes, progress)
        })?;
        Ok(returns.into_pyarray(py))
    }

    /// Whether CACLA's argument actor learns some option's θ: then the
    /// learner trains on one env at a time (not a vector env).
    #[getter]
    fn uses_argument_actor(&self) -> bool {
        self.cacla.uses_argument_actor()
    }

    /// Forgets the running option: the next `act` starts an episode.
    fn begin_episode(&mut self) {
        self.hierarchy.start_episode(self.cacla.learner().episodes());
    }

    /// The action at observation `obs` (flat float32), run by the same
    /// hierarchy as training: the top level picks an option where none
    /// runs, with its argument drawn around the actor's mean (the mean with
    /// `greedy`, and the most probable option).
    #[pyo3(signature = (obs, greedy=false))]
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        greedy: bool,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        read_observation(py, &self.kind, obs, &mut self.obs)?;
        take_pending();
        guard("act", || {
            let act = self.cacla.act_sampling(&mut self.hierarchy, &self.obs, greedy, &mut self.rng, &mut self.action);
            // A Python controller's exception is the real cause.
            if let Some(e) = take_pending() {
                return Err(e);
            }
            act.map_err(learn_error)
        })?;
        Ok(PyArray1::from_slice(py, &self.action))
    }

    /// The actor's mean argument μ(x) of option `option` at observation
    /// `obs`, clipped to its box (flat; empty for an option without one).
    fn mean<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        option: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let n = self.cacla.options().options().len();
        if option >= n {
            return Err(PyValueError::new_err(format!("option: {option} of {n}")));
        }
        read_observation(py, &self.kind, obs, &mut self.obs)?;
        self.theta.resize(self.cacla.options().options()[option].argument.dim(), 0.0);
        self.cacla.mean(&self.obs, option, &mut self.theta);
        Ok(PyArray1::from_slice(py, &self.theta))
    }

    /// The option running (its index), if any.
    #[getter]
    fn current_option(&self) -> Option<usize> {
        self.hierarchy.current()
    }
    /// The option that ended last in this episode, if any.
    #[getter]
    fn previous_option(&self) -> Option<usize> {
        self.hierarchy.previous()
    }
    /// The running option's argument θ (flat; empty if none runs or it takes none).
    #[getter]
    fn argument<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, self.hierarchy.argument())
    }
    /// Episodes trained so far.
    #[getter]
    fn episodes(&self) -> usize {
        self.cacla.learner().episodes()
    }
    /// `(ended, updates)`: parametric options that ended in training, and
    /// of them those with δ > 0, towards whose θ the actor stepped.
    #[getter]
    fn stats(&self) -> (usize, usize) {
        let s = self.cacla.stats();
        (s.ended, s.updates)
    }

    /// The networks as JSON: the crate's weights format (`ooi-weights-1`),
    /// with the argument actor as `arguments`, as `ooi run` writes it
    /// ([`results::weights_json`]).
    fn weights_json(&self) -> String {
        let w = weights(self.cacla.learner(), "python-cacla", self.config.network);
        let (inputs, hidden, outputs) = self.cacla.actor_shape();
        let arguments = ArgumentWeights { inputs, hidden, outputs, actor: self.cacla.actor_params().to_vec() };
        results::weights_json(&w, Some(&arguments))
    }

    /// Replaces the networks by those of [`ContinuousLearnerCore::weights_json`]'s text.
    fn load_weights_json(&mut self, json: &str) -> PyResult<()> {
        let bad = |m: String| PyValueError::new_err(format!("path: {m}"));
        let shape = results::WeightsShape {
            agent: None,
            run: None,
            network: self.config.network,
            top: self.cacla.learner().actor_shape(),
            arguments: Some(self.cacla.actor_shape()),
        };
        let (w, arguments) = results::read_weights(json, &shape).map_err(|e| bad(e.to_string()))?;
        let arguments = arguments.expect("checked against the shape");
        self.cacla.load_weights(&w.actor, &w.critic, &arguments.actor).map_err(|e| bad(e.to_string()))
    }
}
