//! `ooi reproduce`, tiny: every paper experiment for 1 run of 20 episodes,
//! then its report. (The full reproduction is `ooi reproduce`, 20 runs.)

use std::process::Command;

#[test]
fn reproduce_runs_every_experiment_and_reports_against_the_published_levels() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("repro");
    let o = Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["reproduce", "--runs", "1", "--episodes", "20", "-q", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for name in ["treemaze", "object-gathering", "duplicated-input", "abab", "khepera"] {
        assert!(md.contains(&format!("## {name}\n")), "{name}: {md}");
        assert!(out.join(name).join("summary.json").exists(), "{name}");
    }
    // Every agent with a published level has it beside its own, with its
    // tolerance; after 20 episodes none is reproduced.
    assert!(md.contains("| ooi-14 | 20 | ") && md.contains("| 8.14 ± 0.3 (std 0.02, 8 runs) |"), "{md}");
    assert!(md.contains("| 0.63 ± 2 at 29280 (not reached) (std 1.61, 8 runs) | – | – |"), "{md}");
    assert!(md.contains("| 20.7 ± 1 (8 runs) |"), "{md}");
    assert!(md.contains("| **no** |"), "{md}");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 5, "every plot embedded");
    assert!(!html.contains("src=\"http"), "self-contained");
    // The plots draw each published level, with a legend entry.
    let svg = std::fs::read_to_string(out.join("treemaze/plot.svg")).unwrap();
    assert!(svg.contains("ooi-14 published 8.14"), "{svg}");
    // And a published peak, which the report compares too.
    let svg = std::fs::read_to_string(out.join("duplicated-input/plot.svg")).unwrap();
    assert!(svg.contains("lstm published peak 11.7") && svg.contains("lstm published 6.7"), "{svg}");
    assert!(md.contains("| 6.7 ± 2; peak 11.7 (6 runs) |"), "{md}");
    assert!(out.join("treemaze/reproduce-seconds.txt").exists());
    // Resuming finds everything finished and rewrites the same report.
    let o = Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["reproduce", "--runs", "1", "--episodes", "20", "-q", "--resume", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = std::fs::read_to_string(out.join("report.md")).unwrap();
    let tables = |s: &str| {
        s.lines()
            .filter(|l| l.starts_with("| ") && !l.contains(" s |") && !l.contains(" min |"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(tables(&again).len(), tables(&md).len());
}
