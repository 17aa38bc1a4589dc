//! The Python extension `ooi._core`: the Rust side of the `ooi` package.
//!
//! The package's public API is Python (`python/ooi/`); this module is what it
//! is built on, one concept per file:
//!
//! - [`env`]: a built-in environment behind a Gymnasium env (`EnvCore`), and N
//!   of them stepped in one call with the GIL released (`VecEnvCore`).
//! - [`pyenv`]: the other way round, a Python Gymnasium env (and Python option
//!   policies and terminations) as an `ooi::Environment` (and
//!   `ooi::options::Controller`), with exceptions carried back to Python.
//! - [`optionset`]: option sets from the experiment files' `[[options]]`
//!   vocabulary, built-in ones by name, random OOIs, and their masks.
//! - [`spaces`]: Gymnasium observation spaces as the crate's
//!   `ObservationSpace`, read part by part; `MultiDiscrete` actions as one
//!   flat index.
//! - [`learner`]: the paper's learner, trained over either kind of env.
//! - [`vector_train`]: training over a Gymnasium vector env, one lane per
//!   sub-environment, whichever the action kind.
//! - [`continuous`]: `Box` action spaces: parametric options with Python
//!   policies of (observation, θ), and CACLA over a Python env.
//! - [`run`]: experiments through `ooi::experiment::run`.
//!
//! Every call into the library runs under `catch_unwind`-free code paths that
//! return typed errors; the few panics the library could still raise are
//! turned by PyO3 into `PanicException`, and [`guard`] turns them into
//! `RuntimeError` so that no Rust panic reaches Python as such.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;

pub mod continuous;
pub mod env;
pub mod learner;
pub mod optionset;
pub mod pyenv;
pub mod run;
pub mod spaces;
pub mod vec_env;
pub mod vector_train;

/// Runs `f`, turning a Rust panic into a Python `RuntimeError` that names
/// what was being done (a bug in ooi, to be reported).
pub fn guard<T>(what: &str, f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            Err(PyRuntimeError::new_err(format!("{what}: internal error in ooi (please report it): {msg}")))
        }
    }
}

/// A TOML table from the JSON text of a Python dict (the package passes
/// keyword arguments that way, so that they reach the crate's own parsers).
pub fn toml_table(json: &str, argument: &str) -> PyResult<toml::Table> {
    serde_json::from_str::<toml::Table>(json)
        .map_err(|e| pyo3::exceptions::PyValueError::new_err(format!("{argument}: {e}")))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::EnvCore>()?;
    m.add_class::<vec_env::VecEnvCore>()?;
    m.add_class::<optionset::OptionSetCore>()?;
    m.add_class::<learner::LearnerCore>()?;
    m.add_class::<continuous::ContinuousOptionsCore>()?;
    m.add_class::<continuous::ContinuousLearnerCore>()?;
    m.add_function(wrap_pyfunction!(continuous::check_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(continuous::cacla_defaults, m)?)?;
    m.add_class::<spaces::SpaceCore>()?;
    m.add_function(wrap_pyfunction!(spaces::action_of, m)?)?;
    m.add_function(wrap_pyfunction!(env::reference_episode, m)?)?;
    m.add_function(wrap_pyfunction!(env::kinds, m)?)?;
    m.add_function(wrap_pyfunction!(pyenv::step_python_env, m)?)?;
    m.add_function(wrap_pyfunction!(run::run_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(learner::learner_defaults, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The default agent (an experiment file's agent without `options`), for
    // `ooi.Learner(None, …)`: its options and its learner settings.
    m.add("DEFAULT_OPTIONS", ooi::experiment::DEFAULT_OPTIONS)?;
    let learner: std::collections::BTreeMap<&str, &str> = ooi::agent::DEFAULT_AGENT_LEARNER.into_iter().collect();
    m.add("DEFAULT_AGENT_LEARNER", learner)?;
    Ok(())
}
