//! Training over a Gymnasium vector env, whichever the action kind: every
//! sub-environment runs in a lane of its own ([`ooi::agent::Lanes`]), the
//! vector env is stepped once a round from Rust, and the lanes take their
//! rewards in index order. Gymnasium's two auto-reset modes are handled:
//! `SAME_STEP`, and `NEXT_STEP` (its default), whose step after an
//! environment's episode ended resets it (the action ignored, the reward
//! not counted).

use crate::continuous::{box_action, Cast};
use crate::learner::{bar, learn_error, CHUNK};
use crate::pyenv::{read_observation, step_result, take_pending, ObsKind};
use crate::spaces::ActionKind;
use numpy::{PyArray1, PyArrayMethods};
use ooi::agent::Lanes;
use ooi::{LearnError, Learner, Rng};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rand::Rng as _;

/// How a vector env takes its batch of actions.
pub(crate) enum VectorActions<'a> {
    /// One int per environment, or a row of a `MultiDiscrete`'s components.
    Discrete(&'a ActionKind),
    /// A float box of `shape` per environment (the batch `(n, *shape)`),
    /// cast as [`box_action`] says; `idle` is the action of a lane whose
    /// environment is resetting (ignored by it, but inside the box).
    Box { shape: &'a [usize], cast: Option<&'a Cast>, idle: Vec<f32> },
}

/// A vector env of `n` environments whose observations read as `kind`.
pub(crate) struct Vector<'a, 'py> {
    pub env: &'a Bound<'py, PyAny>,
    pub n: usize,
    pub kind: &'a ObsKind,
    /// Its auto-reset mode is `SAME_STEP` (else `NEXT_STEP`).
    pub same_step: bool,
    pub actions: VectorActions<'a>,
}

/// Trains `learner` for `episodes` episodes on `vector`, one lane per
/// environment; the returns in the order the episodes end (environments
/// in index order within a step). The first `reset` is seeded from `rng`
/// (environment `i` then gets that seed + `i`, as Gymnasium's vector envs
/// do). Ctrl-C is checked every `CHUNK` rounds.
pub(crate) fn train_vector(
    py: Python<'_>,
    learner: &mut Learner,
    rng: &mut Rng,
    vector: Vector<'_, '_>,
    episodes: usize,
    progress: bool,
) -> PyResult<Vec<f32>> {
    let Vector { env, n, kind, same_step, actions } = vector;
    ooi::nn::flush_subnormals();
    let bar = bar(episodes, progress);
    let mut lanes = learner.lanes(n, rng);
    let seed = rng.random::<u64>() >> 1;
    let kw = PyDict::new(py);
    kw.set_item("seed", seed)?;
    let r = env.call_method("reset", (), Some(&kw))?;
    let r = r.cast_into::<PyTuple>().map_err(|_| PyTypeError::new_err("env.reset must return (obs, info)"))?;
    let structured = matches!(kind, ObsKind::Space(_));
    let read = |lanes: &mut Lanes, obs: &Bound<'_, PyAny>, k: usize| -> PyResult<()> {
        let one = if structured { sub_observation(py, obs, k)? } else { obs.get_item(k)? };
        read_observation(py, kind, &one, lanes.observation_mut(k))
    };
    let obs = r.get_item(0)?;
    for k in 0..n {
        read(&mut lanes, &obs, k)?;
    }
    // Next-step auto-reset: lanes whose next step is their env's reset.
    let mut resetting = vec![false; n];
    let mut batch = Batch::new(actions, n);
    let mut returns = Vec::with_capacity(episodes);
    let mut rounds = 0usize;
    let fail = |e: LearnError| take_pending().unwrap_or_else(|| learn_error(e));
    while returns.len() < episodes {
        for k in 0..n {
            // A resetting lane's action is ignored: any valid one.
            match &mut batch {
                Batch::Discrete { kind, values } => {
                    let a = match resetting[k] {
                        true => 0,
                        false => learner.lane_act(&mut lanes, k).map_err(fail)?,
                    };
                    let width = kind.width();
                    kind.write_components(a, &mut values[k * width..(k + 1) * width]);
                }
                Batch::Box { idle, values, .. } => {
                    let row = &mut values[k * idle.len()..(k + 1) * idle.len()];
                    if resetting[k] {
                        row.copy_from_slice(idle);
                    } else {
                        learner.lane_act_continuous(&mut lanes, k).map_err(fail)?;
                        row.copy_from_slice(lanes.action(k));
                    }
                }
            }
        }
        let r = env.call_method1("step", (batch.to_python(py)?,))?;
        let r = step_result(r, "obs, rewards, terminated, truncated, infos")?;
        let obs = r.get_item(0)?;
        let rewards: Vec<f64> = as_array(py, &r.get_item(1)?, "float64")?;
        let terminated: Vec<bool> = as_array(py, &r.get_item(2)?, "bool")?;
        let truncated: Vec<bool> = as_array(py, &r.get_item(3)?, "bool")?;
        if rewards.len() != n || terminated.len() != n || truncated.len() != n {
            return Err(PyValueError::new_err(format!(
                "env: step returned {} rewards, {} terminated and {} truncated for {n} environments",
                rewards.len(),
                terminated.len(),
                truncated.len()
            )));
        }
        for k in 0..n {
            read(&mut lanes, &obs, k)?;
            if resetting[k] {
                resetting[k] = false;
                continue;
            }
            let done = terminated[k] || truncated[k];
            let ended = learner.lane_step(&mut lanes, k, rewards[k] as f32, done, rng).map_err(fail)?;
            if let Some(ep) = ended {
                returns.push(ep.ret);
                bar.inc(1);
                if returns.len() == episodes {
                    break;
                }
            }
            resetting[k] = done && !same_step;
        }
        rounds += 1;
        if rounds % CHUNK == 0 {
            if let Err(e) = py.check_signals() {
                bar.abandon();
                return Err(e);
            }
        }
    }
    bar.finish_and_clear();
    Ok(returns)
}

/// One round's actions, one row per environment.
enum Batch<'a> {
    Discrete {
        kind: &'a ActionKind,
        values: Vec<i64>,
    },
    /// `shape` is the batch's, `(n, *shape)`.
    Box {
        shape: Vec<usize>,
        cast: Option<&'a Cast>,
        idle: Vec<f32>,
        values: Vec<f32>,
    },
}

impl<'a> Batch<'a> {
    fn new(actions: VectorActions<'a>, n: usize) -> Batch<'a> {
        match actions {
            VectorActions::Discrete(kind) => Batch::Discrete { kind, values: vec![0; n * kind.width()] },
            VectorActions::Box { shape, cast, idle } => Batch::Box {
                shape: std::iter::once(n).chain(shape.iter().copied()).collect(),
                cast,
                values: vec![0.0; n * idle.len()],
                idle,
            },
        }
    }

    /// The batch as the vector env's `step` takes it: `(n,)` ints, `(n,
    /// components)` for a `MultiDiscrete`, `(n, *shape)` floats for a box.
    fn to_python<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match self {
            Batch::Discrete { kind, values } => {
                let batch = PyArray1::from_slice(py, values);
                match kind {
                    ActionKind::MultiDiscrete { .. } => {
                        Ok(batch.reshape([values.len() / kind.width(), kind.width()])?.into_any())
                    }
                    _ => Ok(batch.into_any()),
                }
            }
            Batch::Box { shape, cast, values, .. } => box_action(py, values, shape, *cast),
        }
    }
}

/// `x` as a NumPy array of `dtype`, read-only (through `numpy.asarray`,
/// which returns an array of that dtype as it is).
fn as_array<'py, T: numpy::Element + Copy>(py: Python<'py>, x: &Bound<'py, PyAny>, dtype: &str) -> PyResult<Vec<T>> {
    if let Ok(a) = x.cast::<PyArray1<T>>() {
        return Ok(a.readonly().as_slice()?.to_vec());
    }
    let kw = PyDict::new(py);
    kw.set_item("dtype", dtype)?;
    let a = py.import("numpy")?.getattr("asarray")?.call((x,), Some(&kw))?;
    let a = a
        .cast_into::<PyArray1<T>>()
        .map_err(|_| PyValueError::new_err("env: step must return one value per environment"))?;
    let v = a.readonly().as_slice()?.to_vec();
    Ok(v)
}

/// Environment `k`'s observation out of a vector env's batch: a `Dict` or
/// `Tuple` space is batched part by part (a dict of arrays, a tuple of
/// arrays), each with the environments along its first axis.
fn sub_observation<'py>(py: Python<'py>, batch: &Bound<'py, PyAny>, k: usize) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(d) = batch.cast::<PyDict>() {
        let out = PyDict::new(py);
        for (key, v) in d.iter() {
            out.set_item(key, sub_observation(py, &v, k)?)?;
        }
        return Ok(out.into_any());
    }
    if let Ok(t) = batch.cast::<PyTuple>() {
        let parts = t.iter().map(|v| sub_observation(py, &v, k)).collect::<PyResult<Vec<_>>>()?;
        return Ok(PyTuple::new(py, parts)?.into_any());
    }
    batch.get_item(k)
}
