//! `ooi merge`: the union of shards' results directories, as one.
//!
//! Every directory must hold the same experiment (byte-identical
//! `experiment.toml` and `manifest.json`), and together every run of the
//! manifest. A run found in several directories must be the same run: its
//! CSV, weights, behaviour and failure record byte-identical (its metadata
//! differs only by training seconds, and the first directory's is kept).
//! The run files are copied into the output, CSV last, and `curves.csv`,
//! `summary.json` and the plots are written over the union: the files a
//! single machine would have written, but for the timing fields.

use super::plot::PlotError;
use super::results::{self, write_atomic, IoError, Loaded, Manifest, ResultsError, Summary};
use std::path::{Path, PathBuf};

/// Why shards could not be merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// Nothing to merge.
    #[error("merge: give at least one results directory")]
    NoInput,
    /// A directory of another experiment or other settings.
    #[error("{path}: {file} differs from {first}'s: the directories hold different experiments or settings")]
    Different {
        /// The directory that differs.
        path: PathBuf,
        /// `experiment.toml` or `manifest.json`.
        file: &'static str,
        /// The first directory.
        first: PathBuf,
    },
    /// Runs absent from every directory, or different in two.
    #[error("{}", describe(.missing, .conflicting))]
    Runs {
        /// `agent/run-k` of each missing run.
        missing: Vec<String>,
        /// `agent/run-k: file differs between A and B` for each conflict.
        conflicting: Vec<String>,
    },
    /// A directory's files could not be read, or the union's records.
    #[error(transparent)]
    Results(#[from] ResultsError),
    /// Writing failed.
    #[error(transparent)]
    Write(#[from] IoError),
    /// The union's plots could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

fn read_error(path: &Path, source: std::io::Error) -> MergeError {
    MergeError::Results(ResultsError::Read { path: path.to_path_buf(), source })
}

fn describe(missing: &[String], conflicting: &[String]) -> String {
    let mut parts = vec![];
    if !missing.is_empty() {
        parts.push(format!("{} run(s) missing from every directory: {}", missing.len(), missing.join(", ")));
    }
    if !conflicting.is_empty() {
        parts.push(format!("{} run(s) conflicting: {}", conflicting.len(), conflicting.join("; ")));
    }
    format!("merge: {}", parts.join("; "))
}

fn read(path: &Path) -> Result<Vec<u8>, MergeError> {
    std::fs::read(path).map_err(|e| read_error(path, e))
}

fn read_opt(path: &Path) -> Result<Option<Vec<u8>>, MergeError> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(read_error(path, e)),
    }
}

/// The files of one run, as found in a directory (all but the metadata must
/// agree between directories).
type RunFiles = [Option<Vec<u8>>; 4];
const COMPARED: [&str; 4] = ["run CSV", "weights", "behaviour", "failure record"];

fn run_files(dir: &Path, agent: &str, k: usize) -> Result<Option<RunFiles>, MergeError> {
    let csv = read_opt(&results::run_csv(dir, agent, k))?;
    let failed = read_opt(&results::run_failed(dir, agent, k))?;
    if csv.is_none() && failed.is_none() {
        return Ok(None);
    }
    let (weights, behaviour) = if csv.is_some() {
        (read_opt(&results::run_weights(dir, agent, k))?, read_opt(&results::run_behaviour(dir, agent, k))?)
    } else {
        (None, None)
    };
    Ok(Some([csv, weights, behaviour, failed]))
}

/// Merges `dirs` into `out` (which may be one of them, or hold some of the
/// runs already) and returns the summary written there.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Summary, MergeError> {
    let first = dirs.first().ok_or(MergeError::NoInput)?;
    let experiment = read(&first.join("experiment.toml"))?;
    let manifest_bytes = read(&first.join("manifest.json"))?;
    let manifest: Manifest = serde_json::from_slice(&manifest_bytes)
        .map_err(|source| ResultsError::Json { path: first.join("manifest.json"), source })?;
    for d in &dirs[1..] {
        if read(&d.join("experiment.toml"))? != experiment {
            return Err(MergeError::Different { path: d.clone(), file: "experiment.toml", first: first.clone() });
        }
        if read(&d.join("manifest.json"))? != manifest_bytes {
            return Err(MergeError::Different { path: d.clone(), file: "manifest.json", first: first.clone() });
        }
    }
    // An output that is not an input must be empty or the same experiment.
    let inputs_include_out = dirs.iter().any(|d| same_dir(d, out));
    let mut sources: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    if !inputs_include_out && out.join("manifest.json").exists() {
        if read(&out.join("manifest.json"))? != manifest_bytes {
            return Err(MergeError::Different { path: out.into(), file: "manifest.json", first: first.clone() });
        }
        sources.push(out);
    }
    let (mut missing, mut conflicting) = (vec![], vec![]);
    let mut chosen = vec![];
    for agent in &manifest.agents {
        for k in 0..manifest.runs {
            let mut found: Option<(&Path, RunFiles)> = None;
            for &d in &sources {
                let Some(files) = run_files(d, agent, k)? else { continue };
                match &found {
                    None => found = Some((d, files)),
                    Some((d0, f0)) => {
                        if let Some(i) = (0..4).find(|&i| f0[i] != files[i]) {
                            conflicting.push(format!(
                                "{agent}/run-{k}: the {} differs between {} and {}",
                                COMPARED[i],
                                d0.display(),
                                d.display()
                            ));
                            break;
                        }
                    }
                }
            }
            match found {
                None => missing.push(format!("{agent}/run-{k}")),
                Some((d, _)) => chosen.push((agent.clone(), k, d)),
            }
        }
    }
    if !missing.is_empty() || !conflicting.is_empty() {
        return Err(MergeError::Runs { missing, conflicting });
    }
    write_atomic(&out.join("experiment.toml"), &experiment)?;
    write_atomic(&out.join("manifest.json"), &manifest_bytes)?;
    for (agent, k, d) in chosen {
        if same_dir(d, out) {
            continue;
        }
        let csv = results::run_csv(d, &agent, k);
        if !csv.exists() {
            let f = results::run_failed(d, &agent, k);
            write_atomic(&results::run_failed(out, &agent, k), &read(&f)?)?;
            continue;
        }
        for path in [results::run_weights, results::run_behaviour, results::run_meta] {
            if let Some(bytes) = read_opt(&path(d, &agent, k))? {
                write_atomic(&path(out, &agent, k), &bytes)?;
            }
        }
        // Last, as in `ooi run`: the CSV marks the run finished.
        write_atomic(&results::run_csv(out, &agent, k), &read(&csv)?)?;
    }
    let loaded = Loaded::read(out)?;
    let summary = loaded.write(out)?;
    super::plot::write(&loaded, out)?;
    Ok(summary)
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}
