//! A built-in environment for Python behind a Gymnasium env ([`EnvCore`]),
//! and what the vector env ([`crate::vec_env::VecEnvCore`]) shares with it:
//! the task of a kind, environment errors as Python exceptions.
//!
//! The environment draws every random number from the crate's [`Rng`]
//! seeded by `reset(seed)` (as each of the vector env's does), so a seed
//! gives the episode the Rust environment gives with
//! `Rng::seed_from_u64(seed)`.

use crate::{guard, toml_table};
use numpy::PyArray1;
use ooi::env::EnvError;
use ooi::task::{Task, TaskKinds};
use ooi::{Environment, Observation, Rng};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rand::SeedableRng;
use std::sync::Arc;

/// The task of `kind` (`treemaze`, …) with the parameters `params` (JSON).
pub fn task(kind: &str, params: &str) -> PyResult<Arc<dyn Task>> {
    let mut table = toml_table(params, "parameters")?;
    table.insert("kind".into(), toml::Value::String(kind.into()));
    TaskKinds::built_in().build(table).map_err(|e| PyValueError::new_err(format!("{kind}: {e}")))
}

/// An environment error as the Python exception a Gymnasium user expects.
pub fn env_error(e: EnvError) -> PyErr {
    match e {
        EnvError::ActionOutOfRange { .. } => PyValueError::new_err(e.to_string()),
        EnvError::EpisodeOver { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The observation as Python sees it: the index of a discrete environment,
/// or a fresh float32 array of the features.
fn observation<'py>(py: Python<'py>, discrete: bool, obs: &Observation) -> PyResult<Bound<'py, PyAny>> {
    if discrete {
        Ok(obs.index.unwrap_or(0).into_pyobject(py)?.into_any())
    } else {
        Ok(PyArray1::from_slice(py, &obs.features).into_any())
    }
}

/// One built-in environment and its RNG.
#[pyclass(module = "ooi._core", unsendable)]
pub struct EnvCore {
    task: Arc<dyn Task>,
    env: Box<dyn Environment>,
    rng: Rng,
    obs: Observation,
    discrete: bool,
}

impl EnvCore {
    /// The task this environment was made from (the learner trains on a
    /// fresh environment of it, in Rust).
    pub fn task(&self) -> Arc<dyn Task> {
        self.task.clone()
    }
}

#[pymethods]
impl EnvCore {
    /// A `kind` environment (`treemaze`, `object-gathering`,
    /// `duplicated-input`, `khepera`, `pomdp`) with its parameters as JSON.
    #[new]
    fn new(kind: &str, params: &str) -> PyResult<EnvCore> {
        guard("EnvCore", || {
            let task = task(kind, params)?;
            let env = task.environment();
            let obs = Observation::for_env(env.as_ref());
            let discrete = env.n_observations().is_some();
            Ok(EnvCore { task, env, rng: Rng::seed_from_u64(0), obs, discrete })
        })
    }

    /// The environment's short name.
    #[getter]
    fn name(&self) -> &'static str {
        self.env.name()
    }
    /// Primitive actions.
    #[getter]
    fn n_actions(&self) -> usize {
        self.env.n_actions()
    }
    /// Length of the feature vector.
    #[getter]
    fn n_features(&self) -> usize {
        self.env.n_features()
    }
    /// Distinct observations of a discrete environment, else `None`.
    #[getter]
    fn n_observations(&self) -> Option<usize> {
        self.env.n_observations()
    }
    /// The observations' labels (empty for a continuous environment).
    #[getter]
    fn observation_labels(&self) -> Vec<String> {
        (0..self.env.n_observations().unwrap_or(0)).map(|x| self.env.observation_label(x)).collect()
    }
    /// The actions' labels.
    #[getter]
    fn action_labels(&self) -> Vec<String> {
        (0..self.env.n_actions()).map(|a| self.env.action_label(a)).collect()
    }
    /// The built-in option sets of this environment.
    #[getter]
    fn option_sets(&self) -> Vec<String> {
        self.task.option_set_names()
    }
    /// The index (or coarse label) of the last observation.
    #[getter]
    fn observation_index(&self) -> Option<usize> {
        self.obs.index
    }

    /// Starts an episode; with `seed`, from a fresh RNG of that seed,
    /// otherwise going on with the current one.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyAny>> {
        if let Some(s) = seed {
            self.rng = Rng::seed_from_u64(s);
        }
        guard("reset", || {
            self.env.reset(&mut self.rng, &mut self.obs);
            observation(py, self.discrete, &self.obs)
        })
    }

    /// Applies `action`: `(observation, reward, terminated, truncated)`.
    fn step<'py>(&mut self, py: Python<'py>, action: i64) -> PyResult<Bound<'py, PyTuple>> {
        if action < 0 {
            return Err(PyValueError::new_err(format!(
                "action: {action} is out of range (the environment has {} actions)",
                self.env.n_actions()
            )));
        }
        guard("step", || {
            let step = self.env.step(action as usize, &mut self.rng, &mut self.obs).map_err(env_error)?;
            let o = observation(py, self.discrete, &self.obs)?;
            (o, step.reward as f64, step.terminated, step.truncated).into_pyobject(py)
        })
    }
}

/// A reference episode: the features and index of every observation, and
/// (reward, terminated, truncated) of every step.
type Reference = (Vec<Vec<f32>>, Vec<Option<usize>>, Vec<(f32, bool, bool)>);

/// One episode of the Rust environment `kind` from `seed`, stepping through
/// `actions` until it ends: the features of every observation, and the
/// reward, terminated and truncated of every step. The reference the
/// Gymnasium wrapper is tested against.
#[pyfunction]
pub fn reference_episode(kind: &str, params: &str, seed: u64, actions: Vec<usize>) -> PyResult<Reference> {
    guard("reference_episode", || {
        let mut env = task(kind, params)?.environment();
        let mut rng = Rng::seed_from_u64(seed);
        let mut obs = Observation::for_env(env.as_ref());
        env.reset(&mut rng, &mut obs);
        let (mut features, mut indices, mut steps) = (vec![obs.features.clone()], vec![obs.index], vec![]);
        for a in actions {
            let s = env.step(a, &mut rng, &mut obs).map_err(env_error)?;
            features.push(obs.features.clone());
            indices.push(obs.index);
            steps.push((s.reward, s.terminated, s.truncated));
            if s.done() {
                break;
            }
        }
        Ok((features, indices, steps))
    })
}

/// The built-in environment kinds.
#[pyfunction]
pub fn kinds() -> Vec<String> {
    TaskKinds::built_in().names().into_iter().map(String::from).collect()
}
