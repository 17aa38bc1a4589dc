//! The report's statistics: each agent's level, its smoothed peak as the
//! authors' plots drew it, the spread of that peak over subsets of runs,
//! and the comparison with the published level; [`part`] reads them from a
//! results directory.

use crate::experiment::results::{self, mean_std, RunRecord};
use crate::experiment::schema::{Experiment, Published};
use std::path::Path;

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

#[cfg(test)]
pub(super) mod tests {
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

    pub(crate) fn line(level: (f64, f64), runs: usize, published: Option<(f64, Option<f64>)>) -> AgentLine {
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
