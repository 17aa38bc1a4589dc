//! The results directory, read by pandas as well as by `ooi plot`:
//!
//! ```text
//! <out>/experiment.toml          the experiment file as run
//! <out>/manifest.json            runs, episodes, seed, agents (checked by --resume)
//! <out>/runs/<agent>/run-<k>.csv episode,return,length (one row per episode)
//! <out>/runs/<agent>/run-<k>.json seed and training seconds of that run
//! <out>/runs/<agent>/run-<k>.failed.json a run stopped by a non-finite value
//! <out>/runs/<agent>/run-<k>.claim   the worker training it (see `claim`)
//! <out>/curves.csv               agent,episode,mean,std,sem over runs
//! <out>/summary.json             final levels and throughput per agent
//! <out>/plot.svg, plot.png       mean curves with a ±std band
//! ```
//!
//! Every file is written to a temporary name and renamed, so a file that
//! exists is complete; a run's CSV is written last, so its presence marks the
//! run as done. `std` is the sample standard deviation over runs (0 for one
//! run) and `sem = std / sqrt(runs)`.

use std::io::Write;
use std::path::{Path, PathBuf};

/// An I/O problem, with the path it concerns.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {what}: {source}")]
pub struct IoError {
    /// The file or directory.
    pub path: PathBuf,
    /// What was being done.
    pub what: &'static str,
    /// The cause.
    pub source: std::io::Error,
}

/// Why a results directory could not be read back, or its records written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ResultsError {
    /// `manifest.json` could not be read: not a results directory.
    #[error("{}: {source} (is this a results directory of `ooi run`?)", .path.display())]
    NoManifest {
        /// The manifest's path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file could not be read.
    #[error("{}: {source}", .path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A JSON file (manifest, run metadata, failed run) is not what it
    /// should be.
    #[error("{}: {source}", .path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        source: serde_json::Error,
    },
    /// A line of a run's CSV is not `episode,return,length`.
    #[error("{}: line {line}: expected `episode,return,length`, found {found:?}", .path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The line's number, from 1 (the header).
        line: usize,
        /// The line as found.
        found: String,
    },
    /// A record could not be written.
    #[error(transparent)]
    Write(#[from] IoError),
    /// The summary could not be written as JSON.
    #[error(transparent)]
    Serialise(serde_json::Error),
}

fn read_error(path: &Path) -> impl FnOnce(std::io::Error) -> ResultsError + '_ {
    move |source| ResultsError::Read { path: path.to_path_buf(), source }
}

fn json_error(path: &Path) -> impl FnOnce(serde_json::Error) -> ResultsError + '_ {
    move |source| ResultsError::Json { path: path.to_path_buf(), source }
}

/// Reads the JSON file `path` as a `T`.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, ResultsError> {
    let text = std::fs::read_to_string(path).map_err(read_error(path))?;
    serde_json::from_str(&text).map_err(json_error(path))
}

fn io<'a>(path: &'a Path, what: &'static str) -> impl FnOnce(std::io::Error) -> IoError + 'a {
    move |source| IoError { path: path.to_path_buf(), what, source }
}

/// Writes `bytes` to `path` atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// Writes what `fill` writes to `path` atomically, through a buffer: for
/// files too large to build in memory first (`curves.csv`).
pub fn write_atomic_with(path: &Path, fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> Result<(), IoError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(io(dir, "could not create the directory"))?;
    // The pid in the name: workers sharing a directory write its summary
    // at the same time.
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("");
    let tmp = path.with_extension(format!("{ext}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        fill(&mut f)?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(IoError { path: path.to_path_buf(), what: "could not write", source: e });
    }
    std::fs::rename(&tmp, path).map_err(io(path, "could not rename the finished file into place"))
}

/// One run's per-episode record.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunRecord {
    /// Return of each episode.
    pub returns: Vec<f32>,
    /// Primitive steps of each episode.
    pub lengths: Vec<u32>,
}

impl RunRecord {
    /// The CSV text: `episode,return,length`.
    pub fn to_csv(&self) -> String {
        let mut s = String::with_capacity(self.returns.len() * 16 + 32);
        s.push_str("episode,return,length\n");
        for (i, (r, l)) in self.returns.iter().zip(&self.lengths).enumerate() {
            use std::fmt::Write;
            let _ = writeln!(s, "{i},{r},{l}");
        }
        s
    }

    /// Reads a run CSV.
    pub fn read(path: &Path) -> Result<RunRecord, ResultsError> {
        let text = std::fs::read_to_string(path).map_err(read_error(path))?;
        let mut record = RunRecord::default();
        for (n, line) in text.lines().enumerate().skip(1) {
            let mut fields = line.split(',');
            let parsed = (|| {
                let _episode = fields.next()?;
                let r: f32 = fields.next()?.parse().ok()?;
                let l: u32 = fields.next()?.parse().ok()?;
                Some((r, l))
            })();
            let (r, l) = parsed.ok_or_else(|| ResultsError::Csv {
                path: path.to_path_buf(),
                line: n + 1,
                found: line.to_string(),
            })?;
            record.returns.push(r);
            record.lengths.push(l);
        }
        Ok(record)
    }

    /// Mean return over the last 10% of episodes (at least one; NaN for
    /// a run with none).
    pub fn final_mean(&self) -> f64 {
        let tail = &self.returns[self.returns.len() - self.returns.len().div_ceil(10)..];
        tail.iter().map(|&r| r as f64).sum::<f64>() / tail.len() as f64
    }
}

/// Mean and sample standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

/// Path of one of run `run`'s files: `<out>/runs/<agent>/run-<run><suffix>`.
/// The one place the layout is written; the helpers below name the suffixes.
pub fn run_file(out: &Path, agent: &str, run: usize, suffix: &str) -> PathBuf {
    out.join("runs").join(agent).join(format!("run-{run}{suffix}"))
}

/// Path of a run's CSV.
pub fn run_csv(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".csv")
}

/// Path of a run's metadata.
pub fn run_meta(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".json")
}

/// Path of a run's trained weights.
pub fn run_weights(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".weights.json")
}

/// Path of what a run's trained policy did ([`super::behaviour::Behaviour`]).
pub fn run_behaviour(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".behaviour.json")
}

/// Path of the record of a run that failed ([`FailedRun`]); like the CSV it
/// marks the run as done (it would fail again, from the same seed).
pub fn run_failed(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".failed.json")
}

/// Path of the claim of the worker training a run (see `claim.rs`).
pub fn run_claim(out: &Path, agent: &str, run: usize) -> PathBuf {
    run_file(out, agent, run, ".claim")
}

/// A run stopped because a value went non-finite (NaN or infinite).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FailedRun {
    /// Agent name.
    pub agent: String,
    /// Run index.
    pub run: usize,
    /// Episode at which it stopped, counted from 0.
    pub episode: usize,
    /// What went non-finite, or why the run stopped.
    pub what: String,
}

/// A run's trained networks, `runs/<agent>/run-<k>.weights.json`.
///
/// Both networks are [`crate::nn::Mlp`]s: `actor` and `critic` are their flat
/// parameter vectors, in the order W1 (`inputs` rows of `hidden`, row `i` the
/// weights leaving input `i`), b1 (`hidden`), W2 (`hidden` rows of `outputs`,
/// or of 1 for the critic), b2. Inputs are the observation's features then
/// the one-hot current option; outputs are laid out as
/// [`crate::options::OptionSet::output`] says.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Weights {
    /// `"ooi-weights-1"`.
    pub format: String,
    /// Agent name.
    pub agent: String,
    /// Run index.
    pub run: usize,
    /// `"mlp"`, or `"lstm"` (then `hidden` is the LSTM's units and the
    /// parameters are [`crate::nn::LstmNet`]'s: W, R, b of the gates
    /// input/forget/cell/output, then the head). Absent means `"mlp"`.
    #[serde(default)]
    pub network: crate::agent::Network,
    /// Network inputs (features + options).
    pub inputs: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Policy outputs, 2(|O| + |A|).
    pub outputs: usize,
    /// Policy parameters.
    pub actor: Vec<f32>,
    /// Value parameters.
    pub critic: Vec<f32>,
}

/// The argument actor of an agent over parametric options (CACLA,
/// [`crate::agent::Cacla`]): an [`crate::nn::Mlp`] from the observation's
/// features (no option input) to every parametric option's head in option
/// order, laid out as [`Weights`]' networks. A run's weights file holds it
/// as the key `arguments` beside [`Weights`]' keys ([`weights_json`]);
/// files of discrete agents have no such key.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ArgumentWeights {
    /// Network inputs (the features).
    pub inputs: usize,
    /// Hidden units.
    pub hidden: usize,
    /// Outputs: Σ over parametric options of their argument's dimensions.
    pub outputs: usize,
    /// The actor's parameters.
    pub actor: Vec<f32>,
}

/// The `arguments` key of a weights file, read beside [`Weights`].
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
pub struct WeightsArguments {
    /// The argument actor, for an agent over parametric options.
    #[serde(default)]
    pub arguments: Option<ArgumentWeights>,
}

/// The text of a weights file: `weights`' JSON, with `arguments` as one
/// more key where the agent has an argument actor (without, the bytes are
/// those of `weights` alone).
pub fn weights_json(weights: &Weights, arguments: Option<&ArgumentWeights>) -> String {
    #[derive(serde::Serialize)]
    struct WithArguments<'a> {
        #[serde(flatten)]
        weights: &'a Weights,
        arguments: &'a ArgumentWeights,
    }
    match arguments {
        None => serde_json::to_string(weights).expect("serialisable"),
        Some(arguments) => serde_json::to_string(&WithArguments { weights, arguments }).expect("serialisable"),
    }
}

/// The format tag of [`Weights`].
pub const WEIGHTS_FORMAT: &str = "ooi-weights-1";

/// What a weights file's header must say to load into an agent: the agent
/// as the experiment (or the Python learner) builds it. `None` fields are
/// not checked (Python's learner has no agent name or run).
#[derive(Clone, Debug, PartialEq)]
pub struct WeightsShape {
    /// The agent's name.
    pub agent: Option<String>,
    /// The run.
    pub run: Option<usize>,
    /// The hidden layer.
    pub network: crate::agent::Network,
    /// (inputs, hidden, outputs) of the policy network.
    pub top: (usize, usize, usize),
    /// (inputs, hidden, outputs) of the argument actor, for an agent over
    /// parametric options; `None` for one without.
    pub arguments: Option<(usize, usize, usize)>,
}

/// Why a weights file's text does not load into an agent. Each variant names
/// the field.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum WeightsError {
    /// The text is no JSON object.
    #[error("not a weights file: {message}")]
    Syntax {
        /// The parser's message.
        message: String,
    },
    /// A field is missing or of the wrong type.
    #[error("`{field}`: {message}")]
    Field {
        /// The field (`hidden`, `arguments.outputs`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A field contradicts the agent.
    #[error("`{field}` is {found} in the weights file, but the agent is built with {expected}")]
    Mismatch {
        /// The field (`hidden`, `arguments.outputs`).
        field: String,
        /// What the file says.
        found: String,
        /// What the agent has.
        expected: String,
    },
}

/// Reads the text of a weights file for an agent of shape `shape`: every
/// header field (format, agent, run, network, inputs, hidden, outputs, then
/// the argument actor's) is checked against `shape` before any parameter is
/// taken, so a file that contradicts its agent is refused naming the field
/// and both values. The parameters' counts are the loader's to check
/// ([`crate::Learner::load_weights`]).
pub fn read_weights(text: &str, shape: &WeightsShape) -> Result<(Weights, Option<ArgumentWeights>), WeightsError> {
    use serde_json::Value;
    let mut map: serde_json::Map<String, Value> = match serde_json::from_str(text) {
        Ok(Value::Object(m)) => m,
        Ok(_) => return Err(WeightsError::Syntax { message: "a JSON object was expected".into() }),
        Err(e) => return Err(WeightsError::Syntax { message: e.to_string() }),
    };
    fn field<T: serde::de::DeserializeOwned>(
        map: &mut serde_json::Map<String, Value>,
        prefix: &str,
        key: &str,
        default: Option<T>,
    ) -> Result<T, WeightsError> {
        let name = || format!("{prefix}{key}");
        match (map.remove(key), default) {
            (None, Some(d)) => Ok(d),
            (None, None) => Err(WeightsError::Field { field: name(), message: "missing".into() }),
            (Some(v), _) => {
                serde_json::from_value(v).map_err(|e| WeightsError::Field { field: name(), message: e.to_string() })
            }
        }
    }
    fn same<T: PartialEq + std::fmt::Display>(field: &str, found: T, expected: T) -> Result<(), WeightsError> {
        if found == expected {
            return Ok(());
        }
        Err(WeightsError::Mismatch { field: field.into(), found: found.to_string(), expected: expected.to_string() })
    }
    let quoted = |s: &str| format!("`{s}`");
    let format: String = field(&mut map, "", "format", None)?;
    same("format", quoted(&format), quoted(WEIGHTS_FORMAT))?;
    let agent: String = field(&mut map, "", "agent", None)?;
    if let Some(a) = &shape.agent {
        same("agent", quoted(&agent), quoted(a))?;
    }
    let run: usize = field(&mut map, "", "run", None)?;
    if let Some(r) = shape.run {
        same("run", run, r)?;
    }
    let network: crate::agent::Network = field(&mut map, "", "network", Some(crate::agent::Network::Mlp))?;
    let name = |n: crate::agent::Network| serde_json::to_string(&n).expect("serialisable");
    same("network", name(network), name(shape.network))?;
    // Whether the agent has an argument actor before any size: of the
    // agent's kind, it says the most.
    let arguments = match (map.remove("arguments"), shape.arguments) {
        (None | Some(Value::Null), None) => None,
        (None | Some(Value::Null), Some(_)) => {
            return Err(WeightsError::Mismatch {
                field: "arguments".into(),
                found: "absent".into(),
                expected: "an argument actor (its options are parametric)".into(),
            })
        }
        (Some(_), None) => {
            return Err(WeightsError::Mismatch {
                field: "arguments".into(),
                found: "an argument actor".into(),
                expected: "none (its options take no arguments)".into(),
            })
        }
        (Some(Value::Object(a)), Some(shape)) => Some((a, shape)),
        (Some(_), Some(_)) => {
            return Err(WeightsError::Field { field: "arguments".into(), message: "a JSON object was expected".into() })
        }
    };
    let (inputs, hidden, outputs) = shape.top;
    same("inputs", field::<usize>(&mut map, "", "inputs", None)?, inputs)?;
    same("hidden", field::<usize>(&mut map, "", "hidden", None)?, hidden)?;
    same("outputs", field::<usize>(&mut map, "", "outputs", None)?, outputs)?;
    let arguments = match arguments {
        None => None,
        Some((mut a, (inputs, hidden, outputs))) => {
            let p = "arguments.";
            same("arguments.inputs", field::<usize>(&mut a, p, "inputs", None)?, inputs)?;
            same("arguments.hidden", field::<usize>(&mut a, p, "hidden", None)?, hidden)?;
            same("arguments.outputs", field::<usize>(&mut a, p, "outputs", None)?, outputs)?;
            let actor = field(&mut a, p, "actor", None)?;
            Some(ArgumentWeights { inputs, hidden, outputs, actor })
        }
    };
    let weights = Weights {
        format,
        agent,
        run,
        network,
        inputs,
        hidden,
        outputs,
        actor: field(&mut map, "", "actor", None)?,
        critic: field(&mut map, "", "critic", None)?,
    };
    Ok((weights, arguments))
}

/// A run's metadata.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunMeta {
    /// The run's seed.
    pub seed: u64,
    /// Episodes run.
    pub episodes: usize,
    /// Wall-clock seconds of training on its thread.
    pub seconds: f64,
}

/// What `manifest.json` holds: enough to check that `--resume` continues the
/// same experiment.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// Experiment name.
    pub experiment: String,
    /// Runs per agent.
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Experiment seed.
    pub seed: u64,
    /// Agents, in order.
    pub agents: Vec<String>,
    /// Episodes per run of each agent (an agent may have its own count).
    #[serde(default)]
    pub agent_episodes: Vec<usize>,
    /// Optimum drawn on the plot, if known.
    pub optimum: Option<f32>,
}

/// One agent in `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AgentSummary {
    /// Agent name.
    pub name: String,
    /// Mean over runs of each run's mean return over its last 10% of episodes.
    pub final_mean: f64,
    /// Standard deviation over runs of that per-run figure.
    pub final_std: f64,
    /// Training episodes per second per thread.
    pub episodes_per_second: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub experiment: String,
    /// Runs per agent.
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Experiment seed.
    pub seed: u64,
    /// One entry per agent.
    pub agents: Vec<AgentSummary>,
    /// Present when runs are missing (a shard, an interrupted experiment, or
    /// runs left to other workers): "12 of 40 runs". Absent when complete.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partial: Option<String>,
    /// Runs stopped by a non-finite value (absent when none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<FailedRun>,
}

/// The runs of every agent, read back from a results directory.
pub struct Loaded {
    /// The manifest.
    pub manifest: Manifest,
    /// For each agent (manifest order), its runs.
    pub runs: Vec<Vec<RunRecord>>,
    /// For each agent, its runs' metadata.
    pub meta: Vec<Vec<RunMeta>>,
    /// Runs that stopped on a non-finite value.
    pub failed: Vec<FailedRun>,
}

impl Loaded {
    /// Reads the manifest and every finished run of `out`.
    pub fn read(out: &Path) -> Result<Loaded, ResultsError> {
        let path = out.join("manifest.json");
        let text =
            std::fs::read_to_string(&path).map_err(|source| ResultsError::NoManifest { path: path.clone(), source })?;
        let manifest: Manifest = serde_json::from_str(&text).map_err(json_error(&path))?;
        let mut runs = vec![];
        let mut meta = vec![];
        let mut failed = vec![];
        for agent in &manifest.agents {
            let mut rs = vec![];
            let mut ms = vec![];
            for k in 0..manifest.runs {
                let csv = run_csv(out, agent, k);
                if !csv.exists() {
                    let f = run_failed(out, agent, k);
                    if f.exists() {
                        failed.push(read_json(&f)?);
                    }
                    continue;
                }
                rs.push(RunRecord::read(&csv)?);
                ms.push(read_json(&run_meta(out, agent, k))?);
            }
            runs.push(rs);
            meta.push(ms);
        }
        Ok(Loaded { manifest, runs, meta, failed })
    }

    /// The summary of what is loaded.
    pub fn summary(&self) -> Summary {
        let agents = self
            .manifest
            .agents
            .iter()
            .zip(&self.runs)
            .zip(&self.meta)
            .map(|((name, runs), meta)| {
                let finals: Vec<f64> = runs.iter().map(RunRecord::final_mean).collect();
                let (final_mean, final_std) = mean_std(&finals);
                let episodes: f64 = meta.iter().map(|m| m.episodes as f64).sum();
                let seconds: f64 = meta.iter().map(|m| m.seconds).sum();
                AgentSummary {
                    name: name.clone(),
                    final_mean,
                    final_std,
                    episodes_per_second: if seconds > 0.0 { episodes / seconds } else { 0.0 },
                }
            })
            .collect();
        Summary {
            experiment: self.manifest.experiment.clone(),
            runs: self.manifest.runs,
            episodes: self.manifest.episodes,
            seed: self.manifest.seed,
            agents,
            partial: self.partial(),
            failed: self.failed.clone(),
        }
    }

    /// "12 of 40 runs" when some run of the manifest has no CSV (a shard,
    /// an interrupted experiment, failed runs), `None` when all are here.
    pub fn partial(&self) -> Option<String> {
        let wanted = self.manifest.runs * self.manifest.agents.len();
        let present: usize = self.runs.iter().map(Vec::len).sum();
        (present < wanted).then(|| format!("{present} of {wanted} runs"))
    }

    /// `curves.csv`: per agent and episode, mean, std and sem of the return
    /// over runs.
    pub fn curves_csv(&self) -> String {
        let mut bytes = Vec::new();
        self.write_curves(&mut bytes).expect("writing to memory");
        String::from_utf8(bytes).expect("ASCII")
    }

    /// Writes [`Loaded::curves_csv`] to `w`, row by row.
    pub fn write_curves(&self, w: &mut dyn Write) -> std::io::Result<()> {
        w.write_all(b"agent,episode,mean,std,sem\n")?;
        let mut column = vec![];
        for (name, runs) in self.manifest.agents.iter().zip(&self.runs) {
            let n = runs.iter().map(|r| r.returns.len()).min().unwrap_or(0);
            for e in 0..n {
                column.clear();
                column.extend(runs.iter().map(|r| r.returns[e] as f64));
                let (m, sd) = mean_std(&column);
                writeln!(w, "{name},{e},{m:.6},{sd:.6},{:.6}", sd / (runs.len() as f64).sqrt())?;
            }
        }
        Ok(())
    }

    /// Writes `curves.csv` and `summary.json`, the records drawn from the
    /// runs; the plots are drawn from them by [`super::plot::write`].
    pub fn write(&self, out: &Path) -> Result<Summary, ResultsError> {
        let summary = self.summary();
        write_atomic_with(&out.join("curves.csv"), |w| self.write_curves(w))?;
        let json = serde_json::to_string_pretty(&summary).map_err(ResultsError::Serialise)?;
        write_atomic(&out.join("summary.json"), json.as_bytes())?;
        Ok(summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A weights file of agent `a`, run 1, an MLP of (3, 4, 2), and the
    /// argument actor (3, 5, 1) if `arguments`.
    fn weights_text(arguments: bool) -> (String, WeightsShape) {
        let w = Weights {
            format: WEIGHTS_FORMAT.into(),
            agent: "a".into(),
            run: 1,
            network: crate::agent::Network::Mlp,
            inputs: 3,
            hidden: 4,
            outputs: 2,
            actor: vec![0.5; 3],
            critic: vec![0.25; 2],
        };
        let args = ArgumentWeights { inputs: 3, hidden: 5, outputs: 1, actor: vec![1.5] };
        let shape = WeightsShape {
            agent: Some("a".into()),
            run: Some(1),
            network: crate::agent::Network::Mlp,
            top: (3, 4, 2),
            arguments: arguments.then_some((3, 5, 1)),
        };
        (weights_json(&w, arguments.then_some(&args)), shape)
    }

    /// Each header field set to a value the agent does not have is refused
    /// naming the field and both values (issue 34), in the order the
    /// header reads; a file that agrees loads whole.
    #[test]
    fn a_weights_header_that_contradicts_its_agent_is_refused_naming_the_field() {
        for arguments in [false, true] {
            let (text, shape) = weights_text(arguments);
            let (w, a) = read_weights(&text, &shape).unwrap();
            assert_eq!((w.actor, w.critic), (vec![0.5; 3], vec![0.25; 2]));
            assert_eq!(a.map(|a| a.actor), arguments.then(|| vec![1.5]));
        }
        let mismatch = |field: &str, found: &str, expected: &str| WeightsError::Mismatch {
            field: field.into(),
            found: found.into(),
            expected: expected.into(),
        };
        let (text, shape) = weights_text(true);
        let cases = [
            (
                "\"format\":\"ooi-weights-1\"",
                "\"format\":\"ooi-weights-2\"",
                mismatch("format", "`ooi-weights-2`", "`ooi-weights-1`"),
            ),
            ("\"agent\":\"a\"", "\"agent\":\"b\"", mismatch("agent", "`b`", "`a`")),
            ("\"run\":1", "\"run\":0", mismatch("run", "0", "1")),
            ("\"network\":\"mlp\"", "\"network\":\"lstm\"", mismatch("network", "\"lstm\"", "\"mlp\"")),
            ("\"inputs\":3,\"hidden\":4", "\"inputs\":30,\"hidden\":4", mismatch("inputs", "30", "3")),
            ("\"hidden\":4", "\"hidden\":1000000000000", mismatch("hidden", "1000000000000", "4")),
            ("\"outputs\":2", "\"outputs\":7", mismatch("outputs", "7", "2")),
            ("\"inputs\":3,\"hidden\":5", "\"inputs\":4,\"hidden\":5", mismatch("arguments.inputs", "4", "3")),
            ("\"hidden\":5", "\"hidden\":6", mismatch("arguments.hidden", "6", "5")),
            ("\"hidden\":5,\"outputs\":1", "\"hidden\":5,\"outputs\":2", mismatch("arguments.outputs", "2", "1")),
        ];
        for (from, to, expected) in cases {
            assert_eq!(text.matches(from).count(), 1, "{from} in {text}");
            let hostile = text.replace(from, to);
            assert_eq!(read_weights(&hostile, &shape).unwrap_err(), expected, "{to}");
        }
        let e = read_weights(&text.replace("\"hidden\":4", "\"hidden\":-4"), &shape).unwrap_err();
        assert!(matches!(&e, WeightsError::Field { field, .. } if field == "hidden"), "{e}");
        assert!(e.to_string().starts_with("`hidden`: invalid value: integer `-4`"), "{e}");
        let e = read_weights(&text.replace("\"critic\"", "\"kritic\""), &shape).unwrap_err();
        assert_eq!(e, WeightsError::Field { field: "critic".into(), message: "missing".into() });
        assert!(matches!(read_weights("[1]", &shape), Err(WeightsError::Syntax { .. })));
        assert!(matches!(read_weights("{", &shape), Err(WeightsError::Syntax { .. })));
        // An argument actor where the agent has none, and none where it has one.
        let (plain, plain_shape) = weights_text(false);
        assert_eq!(
            read_weights(&text, &plain_shape).unwrap_err().to_string(),
            "`arguments` is an argument actor in the weights file, but the agent is built with none (its options \
             take no arguments)"
        );
        assert!(
            matches!(read_weights(&plain, &shape), Err(WeightsError::Mismatch { field, .. }) if field == "arguments")
        );
        // `network` absent reads as "mlp" (files before LSTM); a file that
        // names no agent or run is still checked on its shape by a reader
        // that knows neither (Python's learner).
        let old = plain.replace("\"network\":\"mlp\",", "");
        assert_ne!(old, plain);
        read_weights(&old, &plain_shape).unwrap();
        let anyone = WeightsShape { agent: None, run: None, ..plain_shape.clone() };
        read_weights(&plain.replace("\"agent\":\"a\"", "\"agent\":\"python\""), &anyone).unwrap();
        assert_eq!(
            read_weights(&plain.replace("\"hidden\":4", "\"hidden\":5"), &anyone).unwrap_err(),
            mismatch("hidden", "5", "4")
        );
    }

    #[test]
    fn csv_round_trips_and_final_mean_is_last_tenth() {
        let record = RunRecord { returns: (0..20).map(|i| i as f32 * 0.5).collect(), lengths: (0..20).collect() };
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a/run-0.csv");
        write_atomic(&p, record.to_csv().as_bytes()).unwrap();
        let back = RunRecord::read(&p).unwrap();
        assert_eq!(back, record);
        // Last 10% of 20 episodes: episodes 18 and 19, returns 9 and 9.5.
        assert_eq!(back.final_mean(), 9.25);
        assert!(!dir.path().join("a/run-0.csv.tmp").exists());
    }

    #[test]
    fn mean_std_is_the_sample_std() {
        let (m, s) = mean_std(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(mean_std(&[7.0]), (7.0, 0.0));
    }

    #[test]
    fn malformed_csv_names_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv");
        std::fs::write(&p, "episode,return,length\n0,1.5,3\n1,x,3\n").unwrap();
        let e = RunRecord::read(&p).unwrap_err();
        assert!(matches!(e, ResultsError::Csv { line: 3, .. }), "{e}");
        assert!(e.to_string().ends_with(": line 3: expected `episode,return,length`, found \"1,x,3\""), "{e}");
    }
}
