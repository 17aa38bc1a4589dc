//! What both writers print: the table of one experiment (a header, a row
//! per agent), the lines along a published curve, times in words.

use super::stats::ExperimentPart;

pub(super) fn minutes(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else {
        format!("{:.1} min", seconds / 60.0)
    }
}

/// The table rows of one part: (agent, episodes, level, peak, published,
/// Δ/SE, within, CPU).
pub(super) fn rows(part: &ExperimentPart) -> Vec<[String; 8]> {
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

pub(super) const HEADER: [&str; 8] =
    ["agent", "episodes", "level ± std", "peak", "published", "Δ / SE", "within", "CPU"];

/// One line per agent with a published curve: its points beside this
/// reproduction's curve.
pub(super) fn curve_lines(part: &ExperimentPart) -> Vec<String> {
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
