//! A user's own problem through the whole pipeline: a `.pomdp` file written
//! for this test, options defined in its experiment file by the file's
//! labels, trained by `ooi run`, read by `ooi plot` and `ooi explain`.

use std::path::Path;

mod common;
use common::{ooi, stderr};

fn pomdp() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cue-corridor.pomdp").display().to_string()
}

/// The cue's colour is carried by the option that just ended: `go-up` and
/// `go-down` walk east alike, and only `turn-up` may follow `go-up`.
fn experiment(file: &str) -> String {
    format!(
        r#"
name = "cue-corridor"
runs = 2
episodes = 1500
seed = 5

[environment]
kind = "pomdp"
file = "{file}"
max_steps = 40

[[options]]
name = "go-up"
policy = {{ "*" = "east" }}
ends = ["near"]

[[options]]
name = "go-down"
policy = {{ "*" = "east" }}
ends = ["near"]

[[options]]
name = "turn-up"
policy = {{ "*" = "north" }}
ends = "always"

[[options]]
name = "turn-down"
policy = {{ "*" = "south" }}
ends = "always"

[[options]]
name = "unused"
policy = "learned"

[[agents]]
name = "ooi"
options = ["go-up", "go-down", "turn-up", "turn-down"]
start = ["go-up", "go-down"]
[agents.after]
go-up = ["turn-up"]
go-down = ["turn-down"]
turn-up = ["go-up", "go-down"]
turn-down = ["go-up", "go-down"]

[[agents]]
name = "no-ooi"
options = ["go-up", "go-down", "turn-up", "turn-down"]
"#
    )
}

fn final_mean(summary: &serde_json::Value, agent: &str) -> f64 {
    summary["agents"].as_array().unwrap().iter().find(|a| a["name"] == agent).unwrap()["final_mean"].as_f64().unwrap()
}

#[test]
fn a_pomdp_file_with_options_in_its_experiment_file_learns_with_oois_only() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cue.toml");
    std::fs::write(&file, experiment(&pomdp())).unwrap();
    let out = dir.path().join("r");
    let o = ooi(&["run", file.to_str().unwrap(), "-q", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // An option that no agent uses is a warning, not an error.
    assert!(stderr(&o).contains("warning: ") && stderr(&o).contains("option `unused`"), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // 10 trips of ±1 in 40 steps: 10 with the cue remembered, 0 by chance,
    // and a memoryless top level can do no better than chance.
    let (ooi_level, flat) = (final_mean(&summary, "ooi"), final_mean(&summary, "no-ooi"));
    assert!(ooi_level > 8.0, "ooi {ooi_level}");
    assert!(flat.abs() < 1.5, "no-ooi {flat}");

    let o = ooi(&["plot", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "ooi"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    // The policy tables use the file's labels: at cue-up after ∅ the agent
    // starts go-up; go-up walks east in the hall.
    let cue_up = s.lines().find(|l| l.starts_with("cue-up")).unwrap_or_else(|| panic!("{s}"));
    assert!(cue_up.split('|').nth(1).unwrap().contains("go-up"), "{s}");
    assert!(s.lines().any(|l| l.trim_start().starts_with("hall") && l.contains("east")), "{s}");
}

#[test]
fn bad_options_exit_2_with_one_line_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let base = experiment(&pomdp());
    for (from, to, field, says) in [
        (
            "\"*\" = \"north\"",
            "\"*\" = \"up\"",
            "`options[2].policy`",
            "unknown action `up`; the actions are: east, north, south",
        ),
        (
            "\"*\" = \"south\"",
            "junction = \"south\"",
            "`options[3].policy`",
            "misses observations `cue-up`, `cue-down`, `hall`, `near`",
        ),
        (
            "ends = [\"near\"]",
            "ends = [\"far\"]",
            "`options[0].ends`",
            "the observations are: cue-up, cue-down, hall, near, junction",
        ),
        (
            "name = \"no-ooi\"\noptions = [\"go-up\", \"go-down\", \"turn-up\", \"turn-down\"]",
            "name = \"no-ooi\"\noptions = [\"go-up\", \"alternate-2\"]",
            "`agents[1].options`",
            "`alternate-2` is a built-in option set",
        ),
        (
            "turn-down = [\"go-up\", \"go-down\"]\n",
            "turn-down = [\"go-up\", \"go-down\"]\n[agents.in]\ngo-up = [\"cue\"]\n",
            "`agents[0].in.go-up`",
            "unknown observation `cue`",
        ),
    ] {
        assert!(base.contains(from), "{from}");
        let file = dir.path().join("bad.toml");
        std::fs::write(&file, base.replacen(from, to, 1)).unwrap();
        let o = ooi(&["run", file.to_str().unwrap(), "-q", "--out", dir.path().join("x").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let e = stderr(&o);
        assert_eq!(e.lines().count(), 1, "one line: {e}");
        assert!(e.contains(field) && e.contains(says), "{e}");
    }
}

/// `ooi explain` on a recurrent agent explains it by behaviour, since its
/// choice depends on the history; it never fails on the weights' size.
#[test]
fn explain_on_an_lstm_agent_tabulates_its_behaviour() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let o = ooi(&[
        "run",
        "treemaze",
        "--runs",
        "1",
        "--episodes",
        "30",
        "--agents",
        "lstm-14",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "lstm-14"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("by behaviour over 200 episodes"), "{s}");
    // The top-level table counts the situations met: at the start (after ∅)
    // in the first cell, whose bit is shown.
    assert!(s.lines().any(|l| l.starts_with("d0 k0 b") && l.contains("n=")), "{s}");
    assert!(s.contains("0--:") && s.contains("then ended"), "{s}");
}
