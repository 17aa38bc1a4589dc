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

use super::results::{self, mean_std, RunRecord};
use super::runner::{run, RunError, RunOptions};
use super::schema::{Experiment, ExperimentError, Published};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// One agent's line of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct AgentLine {
    /// Agent.
    pub name: String,
    /// Runs found.
    pub runs: usize,
    /// Episodes per run.
    pub episodes: usize,
    /// Mean and standard deviation over runs of its level.
    pub level: (f64, f64),
    /// The published level, if the experiment file gives one.
    pub published: Option<Published>,
    /// The highest point of the mean curve over runs, smoothed as the
    /// authors' plots (see [`smoothed_peak`]); `None` under 64 episodes.
    pub peak: Option<f64>,
    /// The peaks of the means over as many runs as the published curve
    /// averaged, where it averaged fewer than were run here.
    pub subset_peaks: Option<Spread>,
    /// At each point of the published curve, this reproduction's mean
    /// curve smoothed the same way (`None` past its end).
    pub curve: Vec<Option<f64>>,
    /// CPU seconds of its runs.
    pub seconds: f64,
}

/// How a statistic spreads over subsets of `k` runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spread {
    /// Runs per subset.
    pub k: usize,
    /// Median over the subsets.
    pub median: f64,
    /// 10th percentile.
    pub low: f64,
    /// 90th percentile.
    pub high: f64,
}

impl AgentLine {
    /// The published level, where the runs reach the episode it was read at.
    fn comparable(&self) -> Option<&Published> {
        self.published.as_ref().filter(|p| p.at.is_none_or(|at| at <= self.episodes))
    }

    /// (mean − published) / the standard error of that difference,
    /// √(σ²/runs + σₚ²/published runs), σₚ the published runs' standard
    /// deviation or, unknown, this one's; just σ/√runs when the file does
    /// not say how many runs were published.
    pub fn difference_in_se(&self) -> Option<f64> {
        let p = self.comparable()?;
        let published = p.runs.map_or(0.0, |k| p.std.unwrap_or(self.level.1).powi(2) / k as f64);
        let se = (self.level.1.powi(2) / self.runs as f64 + published).sqrt();
        (se > 0.0).then(|| (self.level.0 - p.level) / se)
    }

    /// The peak to set beside the published one: the median peak over
    /// subsets of as many runs as were published, else the peak of all.
    fn comparable_peak(&self) -> Option<f64> {
        self.subset_peaks.map(|s| s.median).or(self.peak)
    }

    /// Whether the level (and the peak, where one was published) is within
    /// the published tolerance.
    pub fn within(&self) -> Option<bool> {
        let p = self.comparable()?;
        let tolerance = p.tolerance?;
        let peak =
            p.peak.is_none_or(|peak| self.comparable_peak().is_some_and(|ours| (ours - peak).abs() <= tolerance));
        Some((self.level.0 - p.level).abs() <= tolerance && peak)
    }
}

/// One experiment's part of the report.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentPart {
    /// Name (and results subdirectory).
    pub name: String,
    /// One line.
    pub description: String,
    /// Wall seconds spent on it, summed over the reproductions that resumed it.
    pub wall_seconds: f64,
    /// Its agents.
    pub agents: Vec<AgentLine>,
}

/// A run's level: the mean over the 10% of its episodes before `at` (its
/// end by default), as `final_mean`.
fn level(record: &RunRecord, at: Option<usize>) -> f64 {
    match at {
        Some(at) if at < record.returns.len() => {
            let window = &record.returns[at - (at / 10).max(1)..at];
            window.iter().map(|&r| r as f64).sum::<f64>() / window.len() as f64
        }
        _ => record.final_mean(),
    }
}

/// A run's returns as the authors' plotting script (`avg_stats.py`) read
/// them: every 64th line of the run's file (episodes 63, 127, … counted
/// from 0), a return below −3 read as 0; over its first `n` episodes.
fn sampled(record: &RunRecord, n: usize) -> Vec<f64> {
    record.returns[..n].iter().skip(63).step_by(64).map(|&r| if r < -3.0 { 0.0 } else { r as f64 }).collect()
}

/// The mean of `series` smoothed by an exponential moving average of 0.9,
/// started at the first mean, as the authors' script.
fn smoothed_mean(series: &[&[f64]]) -> Vec<f64> {
    let n = series.first().map_or(0, |s| s.len());
    let mut ema: Option<f64> = None;
    (0..n)
        .map(|i| {
            let mean = series.iter().map(|s| s[i]).sum::<f64>() / series.len() as f64;
            let e = ema.map_or(mean, |e| 0.9 * e + 0.1 * mean);
            ema = Some(e);
            e
        })
        .collect()
}

/// The highest point of [`smoothed_mean`]; `None` for empty series.
fn peak_of_mean(series: &[&[f64]]) -> Option<f64> {
    smoothed_mean(series).into_iter().reduce(f64::max)
}

/// The mean curve over runs (over the episodes all of them have), smoothed
/// as the authors' plots: [`sampled`], then [`smoothed_mean`].
fn smoothed_curve(runs: &[RunRecord]) -> Vec<f64> {
    let series = sampled_runs(runs);
    smoothed_mean(&series.iter().map(Vec::as_slice).collect::<Vec<_>>())
}

/// Each run [`sampled`] over the episodes all of them have.
fn sampled_runs(runs: &[RunRecord]) -> Vec<Vec<f64>> {
    let n = runs.iter().map(|r| r.returns.len()).min().unwrap_or(0);
    runs.iter().map(|r| sampled(r, n)).collect()
}

/// The highest point of [`smoothed_curve`], as the authors' plots drew it;
/// `None` when the runs are shorter than 64 episodes.
pub fn smoothed_peak(runs: &[RunRecord]) -> Option<f64> {
    smoothed_curve(runs).into_iter().reduce(f64::max)
}

/// [`smoothed_curve`] read at each of `episodes`: the last point at or
/// before it, `None` before the first point or past the runs' end.
pub fn smoothed_at(runs: &[RunRecord], episodes: &[usize]) -> Vec<Option<f64>> {
    let curve = smoothed_curve(runs);
    // Point i is episode 64(i + 1) counted from 1, as the script prints it.
    episodes.iter().map(|&e| (e / 64).checked_sub(1).and_then(|i| curve.get(i).copied())).collect()
}

/// Subsets of a report's runs looked at: all of them when there are at
/// most this many, else this many drawn with a fixed seed.
const SUBSETS: usize = 1000;

/// The spread of [`smoothed_peak`] over subsets of `k` of the runs: what a
/// curve averaging `k` runs would have shown. `None` unless `0 < k <` runs.
pub fn subset_peaks(runs: &[RunRecord], k: usize) -> Option<Spread> {
    use rand::{Rng as _, SeedableRng};
    let n = runs.len();
    if k == 0 || k >= n {
        return None;
    }
    let series = sampled_runs(runs);
    let mut peaks = Vec::new();
    let mut peak = |subset: &[usize]| {
        if let Some(p) = peak_of_mean(&subset.iter().map(|&i| series[i].as_slice()).collect::<Vec<_>>()) {
            peaks.push(p);
        }
    };
    // C(n, k), capped: whether every subset can be looked at.
    let mut count = 1.0f64;
    for i in 0..k {
        count = count * (n - i) as f64 / (i + 1) as f64;
    }
    if count <= SUBSETS as f64 {
        // Every subset, in lexicographic order.
        let mut subset: Vec<usize> = (0..k).collect();
        loop {
            peak(&subset);
            let Some(i) = (0..k).rev().find(|&i| subset[i] < n - k + i) else { break };
            subset[i] += 1;
            for j in i + 1..k {
                subset[j] = subset[j - 1] + 1;
            }
        }
    } else {
        let mut rng = crate::Rng::seed_from_u64(0);
        let mut order: Vec<usize> = (0..n).collect();
        for _ in 0..SUBSETS {
            // The first k of a partial Fisher–Yates shuffle.
            for i in 0..k {
                let j = rng.random_range(i..n);
                order.swap(i, j);
            }
            peak(&order[..k]);
        }
    }
    if peaks.is_empty() {
        return None;
    }
    peaks.sort_by(f64::total_cmp);
    let quantile = |f: f64| peaks[(f * (peaks.len() - 1) as f64).round() as usize];
    Some(Spread { k, median: quantile(0.5), low: quantile(0.1), high: quantile(0.9) })
}

/// The report's part for the results directory `dir` of `exp`.
pub fn part(exp: &Experiment, dir: &Path, wall_seconds: f64) -> Result<ExperimentPart, results::ResultsError> {
    let loaded = results::Loaded::read(dir)?;
    let agents = loaded
        .manifest
        .agents
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let published = exp.agents.iter().find(|a| &a.name == name).and_then(|a| a.published.clone());
            let at = published.as_ref().and_then(|p| p.at);
            let levels: Vec<f64> = loaded.runs[i].iter().map(|r| level(r, at)).collect();
            AgentLine {
                name: name.clone(),
                runs: levels.len(),
                episodes: loaded.manifest.agent_episodes.get(i).copied().unwrap_or(loaded.manifest.episodes),
                level: mean_std(&levels),
                peak: smoothed_peak(&loaded.runs[i]),
                curve: published.as_ref().map_or(vec![], |p| {
                    smoothed_at(&loaded.runs[i], &p.curve.iter().map(|&(e, _)| e).collect::<Vec<_>>())
                }),
                subset_peaks: published
                    .as_ref()
                    .filter(|p| p.peak.is_some())
                    .and_then(|p| subset_peaks(&loaded.runs[i], p.runs?)),
                published,
                seconds: loaded.meta[i].iter().map(|m| m.seconds).sum(),
            }
        })
        .collect();
    Ok(ExperimentPart { name: exp.name.clone(), description: exp.description.clone(), wall_seconds, agents })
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

fn minutes(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else {
        format!("{:.1} min", seconds / 60.0)
    }
}

/// The table rows of one part: (agent, episodes, level, peak, published,
/// Δ/SE, within, CPU).
fn rows(part: &ExperimentPart) -> Vec<[String; 8]> {
    part.agents
        .iter()
        .map(|a| {
            let published = a.published.as_ref().map_or("–".to_string(), |p| {
                let at = match p.at {
                    Some(at) if at > a.episodes => format!(" at {at} (not reached)"),
                    Some(at) => format!(" at {at}"),
                    None => String::new(),
                };
                let tol = p.tolerance.map_or(String::new(), |t| format!(" ± {t}"));
                let peak = p.peak.map_or(String::new(), |peak| format!("; peak {peak}"));
                let runs = match (p.runs, p.std) {
                    (Some(k), Some(std)) => format!(" (std {std}, {k} runs)"),
                    (Some(k), None) => format!(" ({k} runs)"),
                    _ => String::new(),
                };
                format!("{}{tol}{at}{peak}{runs}", p.level)
            });
            let se = a.difference_in_se().map_or("–".to_string(), |d| format!("{d:+.1}"));
            let within = match a.within() {
                Some(true) => "yes".to_string(),
                Some(false) => "**no**".to_string(),
                None => "–".to_string(),
            };
            [
                a.name.clone(),
                a.episodes.to_string(),
                format!("{:.2} ± {:.2} ({} runs)", a.level.0, a.level.1, a.runs),
                match (a.peak, a.subset_peaks) {
                    (None, _) => "–".to_string(),
                    (Some(peak), None) => format!("{peak:.2}"),
                    (Some(peak), Some(s)) => {
                        format!("{peak:.2}; means of {} runs: {:.2} ({:.2}–{:.2})", s.k, s.median, s.low, s.high)
                    }
                },
                published,
                se,
                within,
                minutes(a.seconds),
            ]
        })
        .collect()
}

const HEADER: [&str; 8] = ["agent", "episodes", "level ± std", "peak", "published", "Δ / SE", "within", "CPU"];

/// One line per agent with a published curve: its points beside this
/// reproduction's curve.
fn curve_lines(part: &ExperimentPart) -> Vec<String> {
    part.agents
        .iter()
        .filter_map(|a| {
            let p = a.published.as_ref().filter(|p| !p.curve.is_empty())?;
            let points: Vec<String> = p
                .curve
                .iter()
                .zip(&a.curve)
                .map(|(&(e, level), ours)| {
                    let ours = ours.map_or("–".to_string(), |o| format!("{o:.2}"));
                    format!("{}K {level} (here {ours})", e as f64 / 1000.0)
                })
                .collect();
            Some(format!(
                "{} along the published curve, both smoothed as the authors' plots: {}",
                a.name,
                points.join(", ")
            ))
        })
        .collect()
}

/// `report.md`.
pub fn markdown(parts: &[ExperimentPart]) -> String {
    let mut s = String::from("# Reproduction of Steckelmacher et al., AAAI 2018\n\n");
    let total: f64 = parts.iter().map(|p| p.wall_seconds).sum();
    let _ = writeln!(
        s,
        "{} experiments, {} of wall time. Level: mean over runs of each run's mean return over the last 10% of \
         its episodes (or of the 10% before the published level's episode); peak: the highest point of the mean \
         curve, smoothed as the authors' plots (every 64th episode, a return below −3 read as 0, moving average \
         0.9), and where the published curve averaged fewer runs, the median (10th–90th percentile) of the peaks \
         of means over that many of these runs, which is what is compared; Δ / SE: the difference of the level \
         from the published level in standard errors of that difference (over these runs, and over the published \
         runs where their number is known); within: the level (and the peak, where one was published) inside \
         the published tolerance.\n",
        parts.len(),
        minutes(total)
    );
    for part in parts {
        let _ = writeln!(s, "## {}\n\n{}\n\nwall time {}\n", part.name, part.description, minutes(part.wall_seconds));
        let _ = writeln!(s, "| {} |", HEADER.join(" | "));
        let _ = writeln!(s, "|{}", "---|".repeat(HEADER.len()));
        for row in rows(part) {
            let _ = writeln!(s, "| {} |", row.join(" | "));
        }
        for line in curve_lines(part) {
            let _ = writeln!(s, "\n{line}");
        }
        let _ = writeln!(s, "\n![{}]({}/plot.png)\n", part.name, part.name);
    }
    s
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `report.html`: the same tables, the plots embedded as SVG read from each
/// results directory under `out`.
pub fn html(parts: &[ExperimentPart], out: &Path) -> String {
    let mut s = String::from(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>ooi reproduction</title>\n<style>\
         body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
         table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:4px 8px;text-align:left}\
         th{background:#f3f3f3}.no{color:#b00;font-weight:bold}svg{max-width:100%;height:auto}</style></head><body>\n\
         <h1>Reproduction of Steckelmacher et al., AAAI 2018</h1>\n",
    );
    let total: f64 = parts.iter().map(|p| p.wall_seconds).sum();
    let _ = writeln!(s, "<p>{} experiments, {} of wall time.</p>", parts.len(), minutes(total));
    for part in parts {
        let _ = writeln!(
            s,
            "<h2>{}</h2>\n<p>{} — wall time {}</p>\n<table><tr>{}</tr>",
            escape(&part.name),
            escape(&part.description),
            minutes(part.wall_seconds),
            HEADER.iter().map(|h| format!("<th>{}</th>", escape(h))).collect::<String>()
        );
        for row in rows(part) {
            let cells: String = row
                .iter()
                .map(|c| match c.strip_prefix("**").and_then(|c| c.strip_suffix("**")) {
                    Some(c) => format!("<td class=\"no\">{}</td>", escape(c)),
                    None => format!("<td>{}</td>", escape(c)),
                })
                .collect();
            let _ = writeln!(s, "<tr>{cells}</tr>");
        }
        let _ = writeln!(s, "</table>");
        for line in curve_lines(part) {
            let _ = writeln!(s, "<p>{}</p>", escape(&line));
        }
        match std::fs::read_to_string(out.join(&part.name).join("plot.svg")) {
            // The SVG is drawn by this crate: no script, no external reference.
            Ok(svg) => s.push_str(svg.find("<svg").map_or("", |i| &svg[i..])),
            Err(e) => {
                let _ = writeln!(s, "<p>(no plot: {})</p>", escape(&e.to_string()));
            }
        }
        s.push('\n');
    }
    s.push_str("</body></html>\n");
    s
}

/// Writes `report.md` and `report.html` into `out`.
pub fn write(parts: &[ExperimentPart], out: &Path) -> Result<(), results::IoError> {
    results::write_atomic(&out.join("report.md"), markdown(parts).as_bytes())?;
    results::write_atomic(&out.join("report.html"), html(parts, out).as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(n: usize, f: impl Fn(usize) -> f32) -> RunRecord {
        RunRecord { returns: (0..n).map(f).collect(), lengths: vec![1; n] }
    }

    /// The peak of the smoothed mean, as the authors' `avg_stats.py`, by hand.
    #[test]
    fn smoothed_peak_follows_the_authors_smoothing() {
        // Two runs; the script reads episodes 63, 127, 191 (every 64th line).
        // Their means there are 0, 10, 0; episode 0's 50 is never read.
        let first = record(192, |i| match i {
            0 => 50.0,
            127 => 20.0,
            _ => 0.0,
        });
        let runs = [first, record(192, |_| 0.0)];
        // EMA: 0, 0.9·0 + 0.1·10 = 1, 0.9·1 + 0 = 0.9.
        assert!((smoothed_peak(&runs).unwrap() - 1.0).abs() < 1e-12);
        // A return below −3 is read as 0 (−3 itself is kept): means 0, 0, −1.5.
        let low = [
            record(192, |i| match i {
                127 => -10.0,
                191 => -3.0,
                _ => 0.0,
            }),
            record(192, |_| 0.0),
        ];
        assert_eq!(sampled(&low[0], 192), [0.0, 0.0, -3.0]);
        assert!((smoothed_peak(&low).unwrap() - 0.0).abs() < 1e-12);
        assert_eq!(smoothed_peak(&[record(63, |_| 1.0)]), None, "under 64 episodes no point is read");
    }

    /// Every subset when there are few, by hand: three runs whose sampled
    /// curves are constant 0, 3 and 6; pairs average 1.5, 3 and 4.5.
    #[test]
    fn subset_peaks_are_the_peaks_of_means_over_k_runs() {
        let runs: Vec<RunRecord> = [0.0, 3.0, 6.0].iter().map(|&v| record(640, move |_| v)).collect();
        let pairs = subset_peaks(&runs, 2).unwrap();
        assert_eq!(pairs.k, 2);
        assert!((pairs.median - 3.0).abs() < 1e-12 && (pairs.low - 1.5).abs() < 1e-12, "{pairs:?}");
        assert!((pairs.high - 4.5).abs() < 1e-12, "{pairs:?}");
        let single = subset_peaks(&runs, 1).unwrap();
        assert_eq!((single.low, single.median, single.high), (0.0, 3.0, 6.0));
        assert_eq!(subset_peaks(&runs, 3), None, "not fewer runs than were run");
        assert_eq!(subset_peaks(&runs, 0), None);
        // Many subsets (C(20, 6) = 38,760): drawn with a fixed seed, so the
        // same each time. Run r scores 20 at the sampled episode 2r + 1 only,
        // so a mean over 6 runs rises to 20/6 at 6 of the 20 spikes where the
        // mean of all rises to 1 at each: its smoothed peak is higher.
        let spread: Vec<RunRecord> =
            (0..20).map(|r| record(64 * 41, move |i| if i == 63 + 64 * (2 * r + 1) { 20.0 } else { 0.0 })).collect();
        let a = subset_peaks(&spread, 6).unwrap();
        assert_eq!(Some(a), subset_peaks(&spread, 6));
        let all = smoothed_peak(&spread).unwrap();
        // All: x ← 0.81 x + 0.1 over 20 spikes, just under 0.1 / 0.19.
        assert!(all > 0.5 && all < 0.1 / 0.19, "{all}");
        assert!(a.median > all, "{a:?} against {all}");
        // At least one spike of 20/6, at most six in a row.
        let one = 0.1 * 20.0 / 6.0;
        assert!(a.low >= one - 1e-12, "{a:?}");
        assert!(a.high <= one * (1.0 - 0.81f64.powi(6)) / 0.19 + 1e-12, "{a:?}");
    }

    fn line(level: (f64, f64), runs: usize, published: Option<(f64, Option<f64>)>) -> AgentLine {
        AgentLine {
            name: "a".into(),
            runs,
            episodes: 100,
            level,
            published: published.map(|(level, tolerance)| Published { tolerance, ..Published::level(level) }),
            peak: Some(level.0),
            subset_peaks: None,
            curve: vec![],
            seconds: 1.0,
        }
    }

    #[test]
    fn difference_in_standard_errors_and_tolerance() {
        // 20 runs, std 0.5: SE = 0.5 / √20 ≈ 0.1118; 8.0 against 8.18 is −1.61 SE.
        let a = line((8.0, 0.5), 20, Some((8.18, Some(0.3))));
        assert!((a.difference_in_se().unwrap() - (8.0 - 8.18) / (0.5 / 20f64.sqrt())).abs() < 1e-12);
        assert_eq!(a.within(), Some(true));
        assert_eq!(line((7.8, 0.5), 20, Some((8.18, Some(0.3)))).within(), Some(false));
        assert_eq!(line((7.8, 0.5), 20, Some((8.18, None))).within(), None);
        // A published peak must be met too.
        let mut b = line((6.0, 1.0), 20, Some((6.7, Some(2.0))));
        b.published.as_mut().unwrap().peak = Some(11.7);
        b.peak = Some(9.0);
        assert_eq!(b.within(), Some(false), "peak 9.0 against 11.7 ± 2");
        b.peak = Some(10.0);
        assert_eq!(b.within(), Some(true));
        b.peak = None;
        assert_eq!(b.within(), Some(false), "no peak to compare");
        // Where the published curve averaged 6 runs, the median peak of
        // 6-run means is what is compared.
        b.peak = Some(9.0);
        b.subset_peaks = Some(Spread { k: 6, median: 10.6, low: 8.7, high: 12.7 });
        assert_eq!(b.within(), Some(true), "10.6 against 11.7 ± 2");
        b.subset_peaks = Some(Spread { k: 6, median: 9.6, low: 8.7, high: 12.7 });
        assert_eq!(b.within(), Some(false), "9.6 against 11.7 ± 2");
        // The published mean's error counts when its runs are known:
        // SE = 1.0 · √(1/20 + 1/8).
        b.published.as_mut().unwrap().runs = Some(8);
        let se = (1.0f64 / 20.0 + 1.0 / 8.0).sqrt();
        assert!((b.difference_in_se().unwrap() - (6.0 - 6.7) / se).abs() < 1e-12);
        // And their own spread where it is known: √(1/20 + 2²/8).
        b.published.as_mut().unwrap().std = Some(2.0);
        let se = (1.0f64 / 20.0 + 4.0 / 8.0).sqrt();
        assert!((b.difference_in_se().unwrap() - (6.0 - 6.7) / se).abs() < 1e-12);
        assert_eq!(line((7.8, 0.0), 20, Some((8.18, None))).difference_in_se(), None);
        assert_eq!(line((7.8, 0.5), 20, None).difference_in_se(), None);
    }

    #[test]
    fn level_at_reads_the_tenth_before_it() {
        let r = RunRecord { returns: (0..100).map(|i| i as f32).collect(), lengths: vec![1; 100] };
        // The 10% before episode 50: episodes 45..50, mean 47.
        assert_eq!(level(&r, Some(50)), 47.0);
        // Past the run's end: its final level, episodes 90..100.
        assert_eq!(level(&r, Some(500)), 94.5);
        assert_eq!(level(&r, None), 94.5);
    }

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

    /// The smoothed curve at given episodes, by hand: points at episodes
    /// 64, 128, 192 (counted from 1) of means 0, 10, 0 smooth to 0, 1, 0.9.
    #[test]
    fn smoothed_at_reads_the_last_point_before() {
        let runs = [record(192, |i| if i == 127 { 20.0 } else { 0.0 }), record(192, |_| 0.0)];
        let at = smoothed_at(&runs, &[10, 64, 127, 128, 191, 192, 1000]);
        let want = [None, Some(0.0), Some(0.0), Some(1.0), Some(1.0), Some(0.9), None];
        for (a, w) in at.iter().zip(want) {
            assert_eq!(a.map(|v| (v * 1e9).round()), w.map(|v: f64| (v * 1e9).round()), "{at:?}");
        }
    }
}
