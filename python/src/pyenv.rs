//! Python code seen from the learner: a Gymnasium env as an
//! [`Environment`] ([`PyEnv`]), and Python option policies and terminations
//! as a [`Controller`] ([`PyController`]).
//!
//! Neither trait lets a call fail with an arbitrary error, so a Python
//! exception is parked in [`PENDING`] and the call returns something the
//! learner stops on (an environment error, an action out of range); the
//! caller then raises the parked exception, with its traceback, in place of
//! the learner's error. Every call here holds the GIL already (the learner
//! over Python code never releases it), so `Python::attach` only checks it.

use crate::spaces::{read_structured, ActionKind};
use numpy::PyArrayMethods;
use ooi::env::EnvError;
use ooi::options::Controller;
use ooi::space::ObservationSpace;
use ooi::{Environment, Observation, Rng, Step};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple};
use rand::{Rng as _, SeedableRng};
use std::sync::{Arc, Mutex};

/// The first Python exception raised inside a callback since it was last
/// taken.
pub static PENDING: Mutex<Option<PyErr>> = Mutex::new(None);

/// Parks `e` unless an earlier exception is waiting.
pub fn park(e: PyErr) {
    let mut p = PENDING.lock().unwrap_or_else(|p| p.into_inner());
    if p.is_none() {
        *p = Some(e);
    }
}

/// Whether an exception is parked (a callback failed and the learner has
/// not raised it yet).
pub fn pending() -> bool {
    PENDING.lock().unwrap_or_else(|p| p.into_inner()).is_some()
}

/// Takes the parked exception, if any.
pub fn take_pending() -> Option<PyErr> {
    PENDING.lock().unwrap_or_else(|p| p.into_inner()).take()
}

/// How observations of a Python env become features: a `Discrete(n)` index
/// one-hot (and kept as the index), a float `Box` flattened, or any other
/// space through the crate's featuriser ([`ooi::space`]).
#[derive(Clone, Debug, PartialEq)]
pub enum ObsKind {
    /// `Discrete(n)`.
    Discrete(usize),
    /// A float `Box` of this many values.
    Box(usize),
    /// Any other space, read part by part.
    Space(Arc<ObservationSpace>),
}

impl ObsKind {
    /// Length of the feature vector.
    pub fn n_features(&self) -> usize {
        match self {
            ObsKind::Discrete(n) | ObsKind::Box(n) => *n,
            ObsKind::Space(s) => s.n_features(),
        }
    }
    /// Observations of a discrete (indexed) space.
    pub fn n_observations(&self) -> Option<usize> {
        match self {
            ObsKind::Discrete(n) => Some(*n),
            ObsKind::Box(_) => None,
            ObsKind::Space(s) => s.n_observations(),
        }
    }
}

/// `env.step`'s result as the 5-tuple Gymnasium's API returns; `fields`
/// names its parts in the error (a vector env's are plural).
pub(crate) fn step_result<'py>(r: Bound<'py, PyAny>, fields: &str) -> PyResult<Bound<'py, PyTuple>> {
    let r = r.cast_into::<PyTuple>().map_err(|_| PyTypeError::new_err(format!("env.step must return ({fields})")))?;
    if r.len() != 5 {
        return Err(PyTypeError::new_err(format!("env.step must return ({fields}), found {} values", r.len())));
    }
    Ok(r)
}

static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

/// Writes the Python observation `o` into `obs`.
pub fn read_observation(py: Python<'_>, kind: &ObsKind, o: &Bound<'_, PyAny>, obs: &mut Observation) -> PyResult<()> {
    match kind {
        ObsKind::Space(space) => return read_structured(py, space, o, obs),
        &ObsKind::Discrete(n) => {
            let x: usize = o.extract().map_err(|_| {
                PyTypeError::new_err(format!("env: a Discrete({n}) observation must be an integer, found {o:?}"))
            })?;
            if x >= n {
                return Err(PyValueError::new_err(format!("env: observation {x} is outside Discrete({n})")));
            }
            obs.set_one_hot(x);
        }
        &ObsKind::Box(n) => {
            let arr = match o.cast::<numpy::PyArrayDyn<f32>>() {
                Ok(a) => a.clone(),
                Err(_) => {
                    let asarray = ASARRAY.get_or_try_init(py, || -> PyResult<Py<PyAny>> {
                        Ok(py.import("numpy")?.getattr("asarray")?.unbind())
                    })?;
                    let kw = PyDict::new(py);
                    kw.set_item("dtype", "float32")?;
                    asarray.bind(py).call((o,), Some(&kw))?.cast_into::<numpy::PyArrayDyn<f32>>()?
                }
            };
            let ro = arr.readonly();
            let values = ro.as_array();
            if values.len() != n {
                return Err(PyValueError::new_err(format!(
                    "env: an observation of {} values, the observation space has {n}",
                    values.len()
                )));
            }
            for (f, v) in obs.features.iter_mut().zip(values.iter()) {
                *f = *v;
            }
            obs.index = None;
        }
    }
    Ok(())
}

/// A Python Gymnasium env as both action kinds step it from Rust: its first
/// reset is seeded from the learner's RNG, so that a seeded learner gives
/// the same episodes; later resets go on with the env's own generator, as
/// Gymnasium intends. An exception is parked and the episode ends with an
/// error ([`GymEnv::failed`]) before Python is called again.
pub struct GymEnv {
    env: Py<PyAny>,
    kind: ObsKind,
    seeded: bool,
    failed: bool,
}

impl GymEnv {
    /// `env` with observations of `kind`.
    pub fn new(env: Py<PyAny>, kind: ObsKind) -> GymEnv {
        GymEnv { env, kind, seeded: false, failed: false }
    }

    /// Length of the feature vector.
    pub fn n_features(&self) -> usize {
        self.kind.n_features()
    }

    /// Observations of a discrete (indexed) space.
    pub fn n_observations(&self) -> Option<usize> {
        self.kind.n_observations()
    }

    /// Whether the episode ended with a parked exception (of `reset` or
    /// `step`), so that the next step must fail without calling Python.
    pub fn failed(&self) -> bool {
        self.failed
    }

    /// `env.reset()`, the observation written into `observation`. It cannot
    /// fail: an exception is parked and the next step reports it.
    pub fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        // Below 2^32: envs that seed NumPy's legacy generator with it
        // (POPGym's Labyrinths: `np.random.seed`) refuse larger seeds.
        let seed = (!self.seeded).then(|| rng.random::<u64>() >> 32);
        self.seeded = true;
        let result = Python::attach(|py| -> PyResult<()> {
            let kw = PyDict::new(py);
            if let Some(s) = seed {
                kw.set_item(pyo3::intern!(py, "seed"), s)?;
            }
            let r = self.env.bind(py).call_method(pyo3::intern!(py, "reset"), (), Some(&kw))?;
            let r = r.cast_into::<PyTuple>().map_err(|_| PyTypeError::new_err("env.reset must return (obs, info)"))?;
            read_observation(py, &self.kind, &r.get_item(0)?, observation)
        });
        self.failed = false;
        if let Err(e) = result {
            park(e);
            self.failed = true;
        }
    }

    /// `env.step(action(py))`, its observation written into `observation`;
    /// `None` when it failed (the exception parked).
    pub fn step(
        &mut self,
        observation: &mut Observation,
        action: impl for<'a> FnOnce(Python<'a>) -> PyResult<Bound<'a, PyAny>>,
    ) -> Option<Step> {
        if self.failed {
            return None;
        }
        let result = Python::attach(|py| -> PyResult<Step> {
            let a = action(py)?;
            let r = self.env.bind(py).call_method1(pyo3::intern!(py, "step"), (a,))?;
            let r = step_result(r, "obs, reward, terminated, truncated, info")?;
            read_observation(py, &self.kind, &r.get_item(0)?, observation)?;
            let reward: f64 = r.get_item(1)?.extract()?;
            let terminated: bool = r.get_item(2)?.is_truthy()?;
            let truncated: bool = r.get_item(3)?.is_truthy()?;
            Ok(Step { reward: reward as f32, terminated, truncated })
        });
        result
            .map_err(|e| {
                park(e);
                self.failed = true;
            })
            .ok()
    }
}

/// A Python Gymnasium env with discrete actions, stepped from Rust
/// ([`GymEnv`]).
pub struct PyEnv {
    gym: GymEnv,
    n_actions: usize,
    actions: ActionKind,
}

impl PyEnv {
    /// `env` with observations of `kind` and `n_actions` actions, given to
    /// it as `actions` says (checked against its spaces by the Python side).
    pub fn new(env: Py<PyAny>, kind: ObsKind, n_actions: usize, actions: ActionKind) -> PyEnv {
        PyEnv { gym: GymEnv::new(env, kind), n_actions, actions }
    }
}

impl Environment for PyEnv {
    fn name(&self) -> &'static str {
        "python"
    }
    fn n_features(&self) -> usize {
        self.gym.n_features()
    }
    fn n_actions(&self) -> usize {
        self.n_actions
    }
    fn n_observations(&self) -> Option<usize> {
        self.gym.n_observations()
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.gym.reset(rng, observation)
    }
    fn step(&mut self, action: usize, _rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        let actions = &self.actions;
        self.gym.step(observation, |py| actions.to_python(py, action)).ok_or(EnvError::EpisodeOver { env: "python" })
    }
}

/// An option's policy and/or termination written in Python, as callables of
/// the observation: an integer for a discrete env, else a float32 array.
#[derive(Debug)]
pub struct PyController {
    /// The option's name, for messages.
    pub name: String,
    /// `policy(observation) -> action`, if the policy is Python's.
    pub policy: Option<Py<PyAny>>,
    /// `ends(observation) -> bool`, if the termination is Python's.
    pub ends: Option<Py<PyAny>>,
    /// Whether the env's observations are `Discrete` (the callables then
    /// see the index; otherwise the feature vector).
    pub discrete: bool,
    /// Primitive actions, to refuse an action out of range.
    pub n_actions: usize,
    /// How the callables' actions read (a `MultiDiscrete`'s components).
    pub actions: ActionKind,
}

impl PyController {
    fn argument<'py>(&self, py: Python<'py>, features: &[f32]) -> PyResult<Bound<'py, PyAny>> {
        if self.discrete {
            let x = features.iter().position(|&v| v == 1.0).unwrap_or(0);
            Ok(x.into_pyobject(py)?.into_any())
        } else {
            Ok(numpy::PyArray1::from_slice(py, features).into_any())
        }
    }
}

impl Controller for PyController {
    fn act(&self, features: &[f32]) -> usize {
        let Some(f) = &self.policy else { return usize::MAX };
        let r = Python::attach(|py| -> PyResult<usize> {
            let a = f.bind(py).call1((self.argument(py, features)?,))?;
            let flat = self.actions.from_python(&a, self.n_actions).map_err(|_| {
                PyTypeError::new_err(format!("option `{}`: policy must return an action index, found {a:?}", self.name))
            })?;
            flat.ok_or_else(|| {
                PyValueError::new_err(format!(
                    "option `{}`: policy returned action {a}, the env has {} actions",
                    self.name, self.n_actions
                ))
            })
        });
        r.unwrap_or_else(|e| {
            park(e);
            usize::MAX
        })
    }
    fn ends(&self, features: &[f32]) -> bool {
        let Some(f) = &self.ends else { return true };
        let r = Python::attach(|py| f.bind(py).call1((self.argument(py, features)?,))?.is_truthy());
        r.unwrap_or_else(|e| {
            park(e);
            true
        })
    }
}

/// Steps the Python env `env` (observations of `Discrete(n_observations)` if
/// given, else a `Box` of `n_features`) from Rust for `steps` steps of
/// uniformly random actions, resetting when an episode ends, exactly as the
/// learner steps it; returns the seconds taken. The per-step cost of the
/// crossing is this minus a Python loop over the same steps.
#[pyfunction]
#[pyo3(signature = (env, n_actions, steps, seed, n_observations=None, n_features=None))]
pub fn step_python_env(
    env: Py<PyAny>,
    n_actions: usize,
    steps: usize,
    seed: u64,
    n_observations: Option<usize>,
    n_features: Option<usize>,
) -> PyResult<f64> {
    let kind = match (n_observations, n_features) {
        (Some(n), _) => ObsKind::Discrete(n),
        (None, Some(f)) => ObsKind::Box(f),
        _ => return Err(PyValueError::new_err("n_observations or n_features is needed")),
    };
    let mut env = PyEnv::new(env, kind.clone(), n_actions, ActionKind::Discrete);
    let mut rng = Rng::seed_from_u64(seed);
    let mut obs = Observation { features: vec![0.0; kind.n_features()], index: None };
    let start = std::time::Instant::now();
    env.reset(&mut rng, &mut obs);
    for _ in 0..steps {
        let a = rng.random_range(0..n_actions);
        match env.step(a, &mut rng, &mut obs) {
            Ok(s) if s.done() => env.reset(&mut rng, &mut obs),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    match take_pending() {
        Some(e) => Err(e),
        None => Ok(seconds),
    }
}
