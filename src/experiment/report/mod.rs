//! `ooi reproduce`: every experiment of the paper at its published settings,
//! then a report that sets each agent's level beside the published one.
//!
//! The report (`report.md`, and `report.html` with the plots embedded as
//! SVG, so that it is one self-contained file) gives for every agent: its
//! level (the mean over runs of each run's mean return over the last 10% of
//! its episodes, or of the 10% before the published level's `at`), the
//! published level, their difference in standard errors over runs, whether
//! it is within the published level's tolerance, and the CPU time of its
//! runs; and for every experiment its wall time.
//!
//! The rooms: the statistics of a results directory (`stats.rs`), the
//! table both writers print (`table.rs`), the writers (`markdown.rs`,
//! `html.rs`), and here the reproduction that runs the experiments and
//! writes the report.

use super::results;
use super::runner::{run, RunError, RunOptions};
use super::schema::{Experiment, ExperimentError};
use std::path::{Path, PathBuf};
use std::time::Instant;

mod html;
mod markdown;
mod stats;
mod table;

pub use html::html;
pub use markdown::markdown;
pub use stats::{part, smoothed_at, smoothed_peak, subset_peaks, AgentLine, ExperimentPart, Spread};

/// The paper's experiments, in its order, and the robot task's simulation.
pub const PAPER: [&str; 5] = ["treemaze", "object-gathering", "duplicated-input", "abab", "khepera"];

/// What `ooi reproduce` may change.
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// Runs per agent instead of the files' (20).
    pub runs: Option<usize>,
    /// Episodes per run instead of the files': for a quick smoke test only,
    /// since the published levels are read at the published counts.
    pub episodes: Option<usize>,
    /// Only these experiments (default: [`PAPER`]).
    pub experiments: Option<Vec<String>>,
    /// Threads (0: one per core).
    pub jobs: usize,
    /// The directory of the results directories and the report.
    pub out: PathBuf,
    /// Continue an interrupted reproduction.
    pub resume: bool,
    /// Progress bars.
    pub progress: bool,
}

/// Why a reproduction stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// An experiment file is not valid.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// An experiment could not be run.
    #[error("{experiment}: {source}")]
    Run {
        /// The experiment.
        experiment: String,
        /// Why.
        source: RunError,
    },
    /// Its results could not be read back.
    #[error(transparent)]
    Results(#[from] results::ResultsError),
    /// The wall time spent on an experiment could not be written.
    #[error("{}: could not write the wall time: {source}", .path.display())]
    WallTime {
        /// `reproduce-seconds.txt` in the experiment's directory.
        path: std::path::PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The report could not be written.
    #[error(transparent)]
    Io(#[from] results::IoError),
}

/// Runs every experiment and writes `report.md` and `report.html` in
/// `options.out`; returns the parts.
pub fn reproduce(options: &ReproduceOptions) -> Result<Vec<ExperimentPart>, ReproduceError> {
    let names: Vec<String> =
        options.experiments.clone().unwrap_or_else(|| PAPER.iter().map(|s| s.to_string()).collect());
    let mut parts = Vec::new();
    for name in &names {
        let exp = Experiment::load(name)?;
        let dir = options.out.join(&exp.name);
        let run_options = RunOptions {
            runs: options.runs,
            episodes: options.episodes,
            seed: None,
            jobs: options.jobs,
            out: dir.clone(),
            agents: None,
            resume: options.resume,
            progress: options.progress,
        };
        if options.progress {
            eprintln!("{}: {}", exp.name, exp.description);
        }
        // Wall time adds up over the invocations that resumed this
        // experiment, so that the report tells what it cost in all.
        let spent_file = dir.join("reproduce-seconds.txt");
        let before: f64 = match options.resume {
            true => std::fs::read_to_string(&spent_file).ok().and_then(|t| t.trim().parse().ok()).unwrap_or(0.0),
            false => 0.0,
        };
        let start = Instant::now();
        run(&exp, &run_options).map_err(|source| ReproduceError::Run { experiment: exp.name.clone(), source })?;
        let wall = before + start.elapsed().as_secs_f64();
        std::fs::write(&spent_file, format!("{wall:.1}\n"))
            .map_err(|source| ReproduceError::WallTime { path: spent_file.clone(), source })?;
        let part = part(&exp, &dir, wall)?;
        parts.push(part);
        // Written after every experiment, so an interrupted reproduction
        // still has the report of what finished.
        write(&parts, &options.out)?;
    }
    Ok(parts)
}

/// Writes `report.md` and `report.html` into `out`.
pub fn write(parts: &[ExperimentPart], out: &Path) -> Result<(), results::IoError> {
    results::write_atomic(&out.join("report.md"), markdown(parts).as_bytes())?;
    results::write_atomic(&out.join("report.html"), html(parts, out).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::stats::tests::line;
    use super::*;

    #[test]
    fn the_report_marks_what_is_not_reproduced_and_escapes_html() {
        let part = ExperimentPart {
            name: "t".into(),
            description: "a <b> & c".into(),
            wall_seconds: 125.0,
            agents: vec![line((8.0, 0.5), 20, Some((8.18, Some(0.3)))), line((1.0, 0.5), 20, Some((2.0, Some(0.3))))],
        };
        let md = markdown(std::slice::from_ref(&part));
        assert!(md.contains("| a | 100 | 8.00 ± 0.50 (20 runs) | 8.00 | 8.18 ± 0.3 | -1.6 | yes | 1 s |"), "{md}");
        assert!(md.contains("| **no** |"), "{md}");
        assert!(md.contains("wall time 2.1 min"), "{md}");
        let dir = tempfile::tempdir().unwrap();
        let h = html(std::slice::from_ref(&part), dir.path());
        assert!(h.contains("a &lt;b&gt; &amp; c") && h.contains("<td class=\"no\">no</td>"), "{h}");
        assert!(h.contains("(no plot:"), "{h}");
        assert!(!md.contains("along the published curve"), "no curve given, no line");
        // A published curve gets a line: its points beside this one's.
        let mut b = line((8.0, 0.5), 20, Some((8.18, Some(0.3))));
        b.published.as_mut().unwrap().curve = vec![(30000, 13.3), (200000, 20.0)];
        b.curve = vec![Some(4.671), None];
        let part = ExperimentPart { agents: vec![b], ..part };
        let md = markdown(std::slice::from_ref(&part));
        assert!(md.contains("a along the published curve, both smoothed as the authors' plots: 30K 13.3 (here 4.67), 200K 20 (here –)"), "{md}");
        assert!(html(&[part], dir.path()).contains("30K 13.3 (here 4.67)"));
    }
}
