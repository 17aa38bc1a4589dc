//! `report.md`.

use super::stats::ExperimentPart;
use super::table::{curve_lines, minutes, rows, HEADER};
use std::fmt::Write;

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
