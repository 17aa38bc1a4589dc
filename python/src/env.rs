//! Built-in environments for Python: one behind a Gymnasium env
//! ([`EnvCore`]), and N stepped in one call ([`VecEnvCore`]).
//!
//! Both draw every random number from the crate's [`Rng`] seeded by
//! `reset(seed)`, so a seed gives the episode the Rust environment gives
//! with `Rng::seed_from_u64(seed)`.

use crate::{guard, toml_table};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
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

/// N environments of one task stepped in one call, with the GIL released,
/// into arrays allocated once and owned here (`index`, `features`,
/// `rewards`, `terminated`, `truncated`). Auto-reset is Gymnasium's
/// next-step mode: the step after an episode ends resets that environment
/// (its action is ignored, its reward 0).
#[pyclass(module = "ooi._core", unsendable)]
pub struct VecEnvCore {
    envs: Vec<Box<dyn Environment>>,
    rngs: Vec<Rng>,
    obs: Vec<Observation>,
    needs_reset: Vec<bool>,
    discrete: bool,
    n_features: usize,
    n_actions: usize,
    index: Py<PyArray1<i64>>,
    features: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
}

/// Writes observation `o` of environment `i` into the batch.
fn write(discrete: bool, n_features: usize, o: &Observation, i: usize, index: &mut [i64], features: &mut [f32]) {
    if discrete {
        index[i] = o.index.unwrap_or(0) as i64;
    } else {
        features[i * n_features..(i + 1) * n_features].copy_from_slice(&o.features);
    }
}

/// The batch buffers as slices.
struct Buffers<'a> {
    index: &'a mut [i64],
    features: &'a mut [f32],
    rewards: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
}

impl VecEnvCore {
    /// The buffers, borrowed for one call.
    ///
    /// SAFETY: the arrays are this object's own, contiguous, and of the
    /// sizes `new` gave them; Python sees them only through the getters,
    /// whose documentation says that `reset` and `step` overwrite them, and
    /// `OoiVectorEnv` copies them out (unless made with `copy=False`).
    /// Nothing else writes them while a call holds these slices.
    fn buffers<'a>(&'a self, py: Python<'a>) -> Buffers<'a> {
        unsafe {
            Buffers {
                index: self.index.bind(py).as_slice_mut().expect("contiguous"),
                features: self.features.bind(py).as_slice_mut().expect("contiguous"),
                rewards: self.rewards.bind(py).as_slice_mut().expect("contiguous"),
                terminated: self.terminated.bind(py).as_slice_mut().expect("contiguous"),
                truncated: self.truncated.bind(py).as_slice_mut().expect("contiguous"),
            }
        }
    }
}

#[pymethods]
impl VecEnvCore {
    /// `n` environments of `kind` with parameters `params` (JSON).
    #[new]
    fn new(py: Python<'_>, kind: &str, params: &str, n: usize) -> PyResult<VecEnvCore> {
        guard("VecEnvCore", || {
            if n == 0 {
                return Err(PyValueError::new_err("num_envs: must be at least 1"));
            }
            let task = task(kind, params)?;
            let envs: Vec<Box<dyn Environment>> = (0..n).map(|_| task.environment()).collect();
            let obs = envs.iter().map(|e| Observation::for_env(e.as_ref())).collect();
            let (discrete, n_features, n_actions) =
                (envs[0].n_observations().is_some(), envs[0].n_features(), envs[0].n_actions());
            let width = if discrete { 0 } else { n_features };
            Ok(VecEnvCore {
                rngs: (0..n as u64).map(Rng::seed_from_u64).collect(),
                envs,
                obs,
                needs_reset: vec![true; n],
                discrete,
                n_features,
                n_actions,
                index: PyArray1::zeros(py, n, false).unbind(),
                features: PyArray2::zeros(py, [n, width], false).unbind(),
                rewards: PyArray1::zeros(py, n, false).unbind(),
                terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
                truncated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            })
        })
    }

    /// The observations' indices (discrete environments), overwritten by
    /// every `reset` and `step`.
    #[getter]
    fn index(&self, py: Python<'_>) -> Py<PyArray1<i64>> {
        self.index.clone_ref(py)
    }
    /// The observations' features (`n × n_features`; continuous environments).
    #[getter]
    fn features(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.features.clone_ref(py)
    }
    /// The last step's rewards.
    #[getter]
    fn rewards(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.rewards.clone_ref(py)
    }
    /// The last step's terminations.
    #[getter]
    fn terminated(&self, py: Python<'_>) -> Py<PyArray1<bool>> {
        self.terminated.clone_ref(py)
    }
    /// The last step's truncations.
    #[getter]
    fn truncated(&self, py: Python<'_>) -> Py<PyArray1<bool>> {
        self.truncated.clone_ref(py)
    }

    /// Resets every environment (environment `i` from `seeds[i]`, where
    /// given) and writes the observations.
    fn reset(&mut self, py: Python<'_>, seeds: Vec<Option<u64>>) -> PyResult<()> {
        let (discrete, nf) = (self.discrete, self.n_features);
        let mut envs = std::mem::take(&mut self.envs);
        let mut rngs = std::mem::take(&mut self.rngs);
        let mut obs = std::mem::take(&mut self.obs);
        let b = self.buffers(py);
        py.detach(|| {
            for i in 0..envs.len() {
                if let Some(Some(s)) = seeds.get(i) {
                    rngs[i] = Rng::seed_from_u64(*s);
                }
                envs[i].reset(&mut rngs[i], &mut obs[i]);
                write(discrete, nf, &obs[i], i, b.index, b.features);
            }
        });
        self.needs_reset.fill(false);
        (self.envs, self.rngs, self.obs) = (envs, rngs, obs);
        Ok(())
    }

    /// Steps every environment with `actions`, writing observations,
    /// rewards, terminations and truncations into the buffers.
    fn step(&mut self, py: Python<'_>, actions: PyReadonlyArray1<'_, i64>) -> PyResult<()> {
        let actions = actions.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let n = self.envs.len();
        if actions.len() != n {
            return Err(PyValueError::new_err(format!("actions: {} actions for {n} environments", actions.len())));
        }
        if let Some(&a) = actions.iter().find(|&&a| a < 0 || a as usize >= self.n_actions) {
            return Err(PyValueError::new_err(format!(
                "actions: {a} is out of range (the environment has {} actions)",
                self.n_actions
            )));
        }
        let (discrete, nf) = (self.discrete, self.n_features);
        let mut envs = std::mem::take(&mut self.envs);
        let mut rngs = std::mem::take(&mut self.rngs);
        let mut obs = std::mem::take(&mut self.obs);
        let mut needs_reset = std::mem::take(&mut self.needs_reset);
        let b = self.buffers(py);
        let result: Result<(), EnvError> = py.detach(|| {
            for i in 0..n {
                if needs_reset[i] {
                    envs[i].reset(&mut rngs[i], &mut obs[i]);
                    needs_reset[i] = false;
                    b.rewards[i] = 0.0;
                    b.terminated[i] = false;
                    b.truncated[i] = false;
                } else {
                    let s = envs[i].step(actions[i] as usize, &mut rngs[i], &mut obs[i])?;
                    b.rewards[i] = s.reward as f64;
                    b.terminated[i] = s.terminated;
                    b.truncated[i] = s.truncated;
                    needs_reset[i] = s.done();
                }
                write(discrete, nf, &obs[i], i, b.index, b.features);
            }
            Ok(())
        });
        (self.envs, self.rngs, self.obs, self.needs_reset) = (envs, rngs, obs, needs_reset);
        result.map_err(env_error)
    }
}
