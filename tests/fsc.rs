//! Finite state controllers from the command line, and ABAB learned.

use ooi::experiment::{Experiment, RunOptions};
use std::process::{Command, Output};

fn ooi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ooi")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().unwrap()
}

/// The value derived by hand in `src/evaluate.rs`: (−1 − 6.5·0.95) / (1 − 0.95²).
#[test]
fn evaluate_prints_the_hand_derived_tiger_value_twice() {
    let o = ooi(&["evaluate", "--pomdp", "pomdps/tiger.pomdp", "--fsc", "fscs/tiger-listen-open.toml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    let expected = (-1.0 - 6.5 * 0.95) / (1.0 - 0.95f64 * 0.95);
    for (line, key) in lines.iter().zip(["fsc: ", "reduction: "]) {
        let v: f64 = line.strip_prefix(key).unwrap_or_else(|| panic!("{line}")).parse().unwrap();
        assert!((v - expected).abs() < 1e-9, "{line}");
    }
}

#[test]
fn reduce_lists_the_options_and_their_oois() {
    let o = ooi(&["fsc", "reduce", "fscs/abab.toml"]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("6 one-step options"), "{out}");
    assert!(out.contains("<1,0>    π = [1.000, 0.000]   may start after: <0,1>, <1,1>, <∅,1>"), "{out}");
}

#[test]
fn bad_files_are_one_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let bad_pomdp = dir.path().join("bad.pomdp");
    std::fs::write(&bad_pomdp, "discount: 0.9\nstates: 2\nactions: 2\nobservations: 2\nT: 0 : 0 : 7 1.0\n").unwrap();
    let o = ooi(&["evaluate", "--pomdp", bad_pomdp.to_str().unwrap(), "--fsc", "fscs/abab.toml"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.pomdp: line 5: expected state"), "{err}");
    let bad_fsc = dir.path().join("bad.toml");
    std::fs::write(&bad_fsc, "nodes = 1\naction = [[0.5, 0.6]]\ninitial = [[1.0]]\nsuccessor = [[[1.0]]]\n").unwrap();
    let o = ooi(&["fsc", "reduce", bad_fsc.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("`action[0]` sums to 1.1"), "{err}");
    assert!(!err.contains("panicked"));
}

/// `ooi run abab` in short: the two learned options with OOIs reach the
/// optimum (10). Chance: uniform letters earn 1 + 9 × ½ = 5.5 over the 10
/// steps (the untrained agents measured 5.41 and 5.55), and the best letter
/// distribution of a memoryless policy over primitive actions is that one.
/// Without OOIs the published agent ends at 5.60 ± 0.17: the `≤ 7.0` is a
/// regression check of that published level, not a separation from chance.
#[test]
fn abab_is_learned_with_oois_only() {
    let exp = Experiment::load("abab").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions {
        runs: Some(2),
        episodes: Some(15_000),
        seed: None,
        jobs: 0,
        out: dir.path().join("abab"),
        agents: None,
        resume: false,
        progress: false,
    };
    let summary = ooi::experiment::run(&exp, &options).unwrap();
    let ooi = &summary.agents[0];
    let no_ooi = &summary.agents[1];
    assert!(ooi.final_mean >= 9.5, "ooi {} (chance 5.5)", ooi.final_mean);
    assert!(no_ooi.final_mean <= 7.0, "no-ooi {} (published 5.60, chance 5.5)", no_ooi.final_mean);
}
