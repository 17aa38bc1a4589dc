//! Experiments from Python: `ooi.run` is `ooi run`.

use ooi::experiment::{run, RunError, RunOptions};
use ooi::Experiment;
use pyo3::exceptions::{PyFileExistsError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

/// Runs the experiment `experiment` (a built-in name or a TOML path) as
/// `ooi run` does, and returns its summary as JSON.
#[pyfunction]
#[pyo3(signature = (experiment, out, runs=None, episodes=None, seed=None, agents=None, jobs=0, resume=false, progress=true))]
#[allow(clippy::too_many_arguments)]
pub fn run_experiment(
    py: Python<'_>,
    experiment: &str,
    out: PathBuf,
    runs: Option<usize>,
    episodes: Option<usize>,
    seed: Option<u64>,
    agents: Option<Vec<String>>,
    jobs: usize,
    resume: bool,
    progress: bool,
) -> PyResult<String> {
    let exp = Experiment::load(experiment).map_err(|e| PyValueError::new_err(format!("experiment: {e}")))?;
    let options = RunOptions { runs, episodes, seed, jobs, out, agents, resume, progress };
    let summary = crate::guard("run", || {
        py.detach(|| run(&exp, &options)).map_err(|e| match e {
            RunError::Exists(_) => PyFileExistsError::new_err(format!("out: {e}")),
            RunError::Mismatch { .. } => PyValueError::new_err(format!("resume: {e}")),
            RunError::UnknownAgent(..) => PyValueError::new_err(format!("agents: {e}")),
            RunError::Invalid(_) => PyValueError::new_err(format!("runs/episodes: {e}")),
            other => PyRuntimeError::new_err(other.to_string()),
        })
    })?;
    Ok(serde_json::to_string(&summary).expect("serialisable"))
}
