//! The paper's learner for Python: trained over a built-in env in Rust
//! alone (the GIL released), or over any Gymnasium env stepped through
//! PyO3; and acting for evaluation.

use crate::env::EnvCore;
use crate::guard;
use crate::optionset::OptionSetCore;
use crate::pyenv::{read_observation, take_pending, ObsKind, PyEnv};
use crate::spaces::{space_from_json, ActionKind};
use crate::vector_train::{train_vector, Vector, VectorActions};
use indicatif::{ProgressBar, ProgressStyle};
use numpy::{IntoPyArray, PyArray1};
use ooi::agent::Hierarchy;
use ooi::experiment::results::{read_weights, Weights, WeightsShape, WEIGHTS_FORMAT};
use ooi::task::parse_params;
use ooi::{Environment, LearnError, Learner, LearnerConfig, Observation, Rng};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;

/// The learner's settings and their defaults, as JSON: every
/// `LearnerConfig` key with its default, PPO's with [`ooi::agent::Ppo`]'s
/// (the one source of `ooi.LEARNER_CONFIG`).
#[pyfunction]
pub fn learner_defaults() -> String {
    let p = ooi::agent::Ppo::default();
    // Every PPO key set to its default; the algorithm stays the default's.
    let all = LearnerConfig {
        clip: Some(p.clip),
        epochs: Some(p.epochs),
        minibatch: Some(p.minibatch),
        gae_lambda: Some(p.gae_lambda),
        entropy: Some(p.entropy),
        value_coef: Some(p.value_coef),
        max_grad_norm: Some(p.max_grad_norm),
        rollout: Some(p.rollout),
        envs: Some(p.envs),
        reward_scaling: Some(LearnerConfig::default().reward_scaling.unwrap_or_default()),
        gaussian_sigma: Some(LearnerConfig::default().gaussian_sigma()),
        ..LearnerConfig::default()
    };
    let table = all.to_table();
    serde_json::to_string(&table).expect("serialisable")
}

/// Episodes between two checks for Ctrl-C (and progress updates).
pub(crate) const CHUNK: usize = 64;

/// A learner, its RNG, and the state of its acting for evaluation.
#[pyclass(module = "ooi._core", unsendable)]
pub struct LearnerCore {
    learner: Learner,
    rng: Rng,
    kind: ObsKind,
    n_actions: usize,
    actions: ActionKind,
    python: bool,
    config: LearnerConfig,
    /// The options as `act` runs them, step by step (the running option,
    /// the one that ended last), apart from training's.
    hierarchy: Hierarchy,
    obs: Observation,
}

/// `learner`'s networks as the crate's weights format (`ooi-weights-1`)
/// writes them, for `agent`.
pub(crate) fn weights(learner: &Learner, agent: &str, network: ooi::agent::Network) -> Weights {
    let (inputs, hidden, outputs) = learner.actor_shape();
    Weights {
        format: WEIGHTS_FORMAT.into(),
        agent: agent.into(),
        run: 0,
        network,
        inputs,
        hidden,
        outputs,
        actor: learner.actor_params().to_vec(),
        critic: learner.critic_params().to_vec(),
    }
}

/// `e` as the Python exception to raise: a parked Python exception behind
/// it, else a `RuntimeError` for a non-finite number, a `ValueError` otherwise.
pub(crate) fn learn_error(e: LearnError) -> PyErr {
    // A Python exception behind the error is the real cause.
    if let Some(p) = take_pending() {
        return p;
    }
    match e {
        LearnError::NonFinite { .. } => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

pub(crate) fn bar(episodes: usize, progress: bool) -> ProgressBar {
    let bar = if progress { ProgressBar::new(episodes as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes  {per_sec}  ETA {eta}",
        )
        .expect("valid template"),
    );
    bar
}

/// Trains `episodes` episodes, `CHUNK` at a time, checking for Ctrl-C
/// between chunks; with `release` the GIL is released while training.
fn train(
    py: Python<'_>,
    learner: &mut Learner,
    env: &mut dyn Environment,
    rng: &mut Rng,
    episodes: usize,
    progress: bool,
    release: bool,
) -> PyResult<Vec<f32>> {
    ooi::nn::flush_subnormals();
    in_chunks(py, episodes, progress, release, |n, returns| {
        for _ in 0..n {
            returns.push(learner.run_episode(env, rng)?.ret);
        }
        Ok(())
    })
}

/// [`train`] over `envs` side by side, one lane each ([`Learner::run_lanes`]).
#[allow(clippy::too_many_arguments)]
fn train_lanes(
    py: Python<'_>,
    learner: &mut Learner,
    envs: &mut [Box<dyn Environment>],
    rng: &mut Rng,
    episodes: usize,
    progress: bool,
    release: bool,
) -> PyResult<Vec<f32>> {
    let mut lanes = learner.lanes(envs.len(), rng);
    in_chunks(py, episodes, progress, release, |n, returns| {
        learner.run_lanes(&mut lanes, envs, n, rng, &mut |_, ep| {
            returns.push(ep.ret);
            Ok(())
        })
    })
}

/// `episodes` returns, `run(n, returns)` pushing `n` at a time (at most
/// `CHUNK`): between chunks the bar moves and Ctrl-C is checked; with
/// `release` the GIL is released while a chunk trains. A Python exception
/// behind an error is the one raised.
pub(crate) fn in_chunks<F>(
    py: Python<'_>,
    episodes: usize,
    progress: bool,
    release: bool,
    mut run: F,
) -> PyResult<Vec<f32>>
where
    F: FnMut(usize, &mut Vec<f32>) -> Result<(), LearnError> + Send,
{
    let bar = bar(episodes, progress);
    let mut returns = Vec::with_capacity(episodes);
    while returns.len() < episodes {
        let n = CHUNK.min(episodes - returns.len());
        let result = if release { py.detach(|| run(n, &mut returns)) } else { run(n, &mut returns) };
        if let Some(e) = take_pending() {
            bar.abandon();
            return Err(e);
        }
        if let Err(e) = result {
            bar.abandon();
            return Err(learn_error(e));
        }
        bar.inc(n as u64);
        if let Err(e) = py.check_signals() {
            bar.abandon();
            return Err(e);
        }
    }
    bar.finish_and_clear();
    Ok(returns)
}

#[pymethods]
impl LearnerCore {
    /// A learner of `options` over observations of a `Discrete(n_observations)`
    /// space, or (with `n_observations=None`) a float `Box` of `n_features`,
    /// or any other space described by `space` (JSON, `ooi/spaces.py`); and
    /// `n_actions` actions, the product of `action_components` (`(start, n)`
    /// of each component of a `MultiDiscrete`); `config` is `LearnerConfig`
    /// as JSON.
    #[new]
    #[pyo3(signature = (options, n_actions, n_observations, n_features, config, seed, space=None, action_components=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        options: &OptionSetCore,
        n_actions: usize,
        n_observations: Option<usize>,
        n_features: usize,
        config: &str,
        seed: u64,
        space: Option<&str>,
        action_components: Option<Vec<(i64, usize)>>,
    ) -> PyResult<LearnerCore> {
        guard("Learner", || {
            let mut table = crate::toml_table(config, "config")?;
            if options.set.learned_oois() {
                LearnerConfig::apply_learned_oois_defaults(&mut table);
            }
            let config: LearnerConfig =
                parse_params(table).map_err(|e| PyValueError::new_err(format!("Learner: {e}")))?;
            config.check().map_err(|e| PyValueError::new_err(format!("Learner: {e}")))?;
            let kind = match (space, n_observations) {
                (Some(json), _) => ObsKind::Space(std::sync::Arc::new(space_from_json(json)?)),
                (None, Some(n)) => ObsKind::Discrete(n),
                (None, None) => ObsKind::Box(n_features),
            };
            let n_observations = kind.n_observations();
            options
                .set
                .check_sizes(n_actions, n_observations)
                .map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
            options.set.check_successors(n_observations).map_err(|e| PyValueError::new_err(format!("options: {e}")))?;
            let mut rng = Rng::seed_from_u64(seed);
            let mut learner = Learner::new(options.set.clone(), kind.n_features(), config, &mut rng);
            if let Some(mu) = &options.expert {
                learner = learner.with_fixed_top_level(mu.clone());
            }
            let n_features = kind.n_features();
            Ok(LearnerCore {
                hierarchy: learner.hierarchy().clone(),
                learner,
                rng,
                kind,
                n_actions,
                actions: ActionKind::new(action_components),
                python: options.python,
                config,
                obs: Observation { features: vec![0.0; n_features], index: None },
            })
        })
    }

    /// Trains `episodes` episodes on a fresh Rust environment of the
    /// built-in `env`'s task, without calling Python per step; with `lanes`
    /// > 1, on that many side by side ([`Learner::run_lanes`]).
    #[pyo3(signature = (env, episodes, progress, lanes=1))]
    fn learn_builtin<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'_, EnvCore>,
        episodes: usize,
        progress: bool,
        lanes: usize,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let mut rust_env = self.rust_env(&env)?;
        let release = !self.python;
        let returns = if lanes > 1 {
            let mut envs = vec![rust_env];
            for _ in 1..lanes {
                envs.push(self.rust_env(&env)?);
            }
            guard("learn", || {
                train_lanes(py, &mut self.learner, &mut envs, &mut self.rng, episodes, progress, release)
            })?
        } else {
            guard("learn", || {
                train(py, &mut self.learner, rust_env.as_mut(), &mut self.rng, episodes, progress, release)
            })?
        };
        Ok(returns.into_pyarray(py))
    }

    /// Trains `episodes` episodes on the Gymnasium vector env `env` of
    /// `n` environments, one lane each, its `step` called from Rust; its
    /// auto-reset is `"same-step"` (`same_step`) or Gymnasium's default
    /// next-step mode, whose step after an environment's episode ended
    /// resets it (its action ignored, its reward not counted).
    fn learn_vector<'py>(
        &mut self,
        py: Python<'py>,
        env: Bound<'py, PyAny>,
        n: usize,
        episodes: usize,
        progress: bool,
        same_step: bool,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        take_pending();
        let actions = VectorActions::Discrete(&self.actions);
        let (learner, rng, kind) = (&mut self.learner, &mut self.rng, &self.kind);
        let returns = guard("learn", || {
            let vector = Vector { env: &env, n, kind, same_step, actions };
            train_vector(py, learner, rng, vector, episodes, progress)
        })?;
        Ok(returns.into_pyarray(py))
    }

    /// Trains `episodes` episodes on the Python env `env`, stepped from Rust.
    fn learn_python<'py>(
        &mut self,
        py: Python<'py>,
        env: Py<PyAny>,
        episodes: usize,
        progress: bool,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let mut env = PyEnv::new(env, self.kind.clone(), self.n_actions, self.actions.clone());
        take_pending();
        let returns =
            guard("learn", || train(py, &mut self.learner, &mut env, &mut self.rng, episodes, progress, false))?;
        Ok(returns.into_pyarray(py))
    }

    /// Forgets the running option and an LSTM's state: the next `act`
    /// starts an episode.
    fn begin_episode(&mut self) {
        self.hierarchy.start_episode(self.learner.episodes());
        self.learner.reset_policy();
    }

    /// The primitive action in observation `obs`: the top level picks an
    /// option where none runs, the option picks the action and whether it
    /// ends after it, run by the same hierarchy as training. Sampled from
    /// the policy, or its most probable output with `greedy`.
    /// The action is an int, or a `MultiDiscrete`'s components (an array).
    #[pyo3(signature = (obs, greedy=false))]
    fn act<'py>(&mut self, py: Python<'py>, obs: &Bound<'py, PyAny>, greedy: bool) -> PyResult<Bound<'py, PyAny>> {
        read_observation(py, &self.kind, obs, &mut self.obs)?;
        let a = guard("act", || {
            let act = self.learner.act(&mut self.hierarchy, &self.obs, greedy, &mut self.rng);
            // A Python controller's exception is the real cause.
            if let Some(e) = take_pending() {
                return Err(e);
            }
            match act {
                Ok(act) => Ok(act.action),
                Err(e @ LearnError::FixedTopLevel { .. }) if self.obs.index.is_none() => Err(PyValueError::new_err(
                    format!("{e} (it reads the observation's index, which a Box observation from Python lacks)"),
                )),
                Err(e) => Err(learn_error(e)),
            }
        })?;
        self.actions.to_python(py, a)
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
    /// Episodes trained so far.
    #[getter]
    fn episodes(&self) -> usize {
        self.learner.episodes()
    }

    /// The networks in the crate's weights format (`ooi-weights-1`), as JSON.
    fn weights_json(&self) -> String {
        let w = weights(&self.learner, "python", self.config.network);
        serde_json::to_string(&w).expect("serialisable")
    }

    /// Replaces the networks by those of the weights file's JSON text.
    fn load_weights_json(&mut self, json: &str) -> PyResult<()> {
        let shape = WeightsShape {
            agent: None,
            run: None,
            network: self.config.network,
            top: self.learner.actor_shape(),
            arguments: None,
        };
        let (w, _) = read_weights(json, &shape).map_err(|e| PyValueError::new_err(format!("path: {e}")))?;
        self.learner.load_weights(&w.actor, &w.critic).map_err(|e| PyValueError::new_err(format!("path: {e}")))
    }
}

impl LearnerCore {
    /// A fresh Rust environment of the built-in `env`'s task, as the learner
    /// sees it from Python.
    fn rust_env(&self, env: &EnvCore) -> PyResult<Box<dyn Environment>> {
        let mut rust_env = env.task().environment();
        if let (Some(n), Some(m)) = (rust_env.n_observations(), self.kind.n_observations()) {
            if n == m && rust_env.n_features() != n {
                // Object gathering's Rust feature is its one "seen" bit; from
                // Python its `Discrete` observation is one-hot, as `act` reads it.
                rust_env = Box::new(OneHot { buf: Observation::for_env(rust_env.as_ref()), inner: rust_env, n });
            }
        }
        if rust_env.n_features() != self.kind.n_features()
            || rust_env.n_actions() != self.n_actions
            || rust_env.n_observations() != self.kind.n_observations()
        {
            return Err(PyValueError::new_err(format!(
                "env: {} has {} actions and {:?} observations of {} features; the learner was made for {} actions and {:?}",
                rust_env.name(),
                rust_env.n_actions(),
                rust_env.n_observations(),
                rust_env.n_features(),
                self.n_actions,
                self.kind
            )));
        }
        Ok(rust_env)
    }
}

/// A discrete environment whose features are not one-hot (object gathering),
/// seen through the one-hot encoding of its observation index, as a
/// `Discrete` observation space is from Python: the same episodes, the same
/// draws from the RNG.
struct OneHot {
    inner: Box<dyn Environment>,
    buf: Observation,
    n: usize,
}

impl OneHot {
    fn encode(&self, obs: &mut Observation) {
        obs.set_one_hot(self.buf.index.unwrap_or(0));
    }
}

impl Environment for OneHot {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn n_features(&self) -> usize {
        self.n
    }
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }
    fn n_observations(&self) -> Option<usize> {
        Some(self.n)
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.inner.reset(rng, &mut self.buf);
        self.encode(observation);
    }
    fn observation_label(&self, index: usize) -> String {
        self.inner.observation_label(index)
    }
    fn action_label(&self, action: usize) -> String {
        self.inner.action_label(action)
    }
    fn step(
        &mut self,
        action: usize,
        rng: &mut Rng,
        observation: &mut Observation,
    ) -> Result<ooi::Step, ooi::env::EnvError> {
        let s = self.inner.step(action, rng, &mut self.buf)?;
        self.encode(observation);
        Ok(s)
    }
}
