//! End-to-end tests of the `ooi` command on temporary directories, with tiny
//! budgets.

use std::path::Path;

mod common;
use common::{ooi, run_files, stderr, write, SMALL};

/// Every run's CSV and weights file, in a fixed order.
fn read_runs(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files = vec![];
    for agent in ["ooi", "flat", "ppo"] {
        for k in 0..3 {
            for name in [format!("run-{k}.csv"), format!("run-{k}.weights.json")] {
                let p = out.join("runs").join(agent).join(name);
                files.push((p.display().to_string(), std::fs::read(&p).unwrap()));
            }
        }
    }
    files
}

/// A PPO agent over 4 environments side by side (`envs = 4`): the same
/// bytes at any `--jobs`, and each run as many rows as episodes.
#[test]
fn lanes_give_identical_runs_at_jobs_1_and_2() {
    let dir = tempfile::tempdir().unwrap();
    let ppo = "\n[[agents]]\nname = \"ppo\"\noptions = \"treemaze-14\"\nalgorithm = \"ppo\"\n[agents.learner]\nrollout = 64\nenvs = 4\n";
    let file = write(dir.path(), "small.toml", &format!("{SMALL}{ppo}"));
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    for (jobs, out) in [("1", &a), ("2", &b)] {
        let o = ooi(&["run", &file, "--jobs", jobs, "-q", "--agents", "ppo", "--out", out.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    for k in 0..3 {
        for name in [format!("run-{k}.csv"), format!("run-{k}.weights.json"), format!("run-{k}.behaviour.json")] {
            let p = |out: &Path| std::fs::read(out.join("runs").join("ppo").join(&name)).unwrap();
            assert_eq!(p(&a), p(&b), "{name} differs between --jobs 1 and --jobs 2");
            if name.ends_with(".csv") {
                assert_eq!(String::from_utf8_lossy(&p(&a)).lines().count(), 41, "header + 40 episodes");
            }
        }
    }
}

#[test]
fn jobs_1_and_2_give_identical_runs() {
    let dir = tempfile::tempdir().unwrap();
    // With a PPO agent too, whose updates come every 64 decisions.
    let ppo = "\n[[agents]]\nname = \"ppo\"\noptions = \"treemaze-14\"\nalgorithm = \"ppo\"\n[agents.learner]\nrollout = 64\n";
    let file = write(dir.path(), "small.toml", &format!("{SMALL}{ppo}"));
    let a = dir.path().join("a");
    let b = dir.path().join("b");
    let o = ooi(&["run", &file, "--jobs", "1", "-q", "--out", a.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ooi(&["run", &file, "--jobs", "2", "-q", "--out", b.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (ra, rb) = (read_runs(&a), read_runs(&b));
    assert_eq!(ra.len(), 18);
    for ((pa, x), (_, y)) in ra.iter().zip(&rb) {
        assert_eq!(x, y, "{pa} differs between --jobs 1 and --jobs 2");
        if pa.ends_with(".csv") {
            assert_eq!(String::from_utf8_lossy(x).lines().count(), 41, "header + 40 episodes");
        } else {
            let w: serde_json::Value = serde_json::from_slice(x).unwrap();
            assert!(w["actor"].as_array().is_some_and(|a| !a.is_empty()), "{pa}: weights");
        }
    }
    // Different runs of one agent have different seeds, so different
    // episodes and weights.
    assert_ne!(ra[0].1, ra[2].1);
    assert_ne!(ra[1].1, ra[3].1);
    for f in ["curves.csv", "summary.json", "plot.svg", "plot.png", "manifest.json", "experiment.toml"] {
        assert!(a.join(f).exists(), "{f} missing");
    }
    let png = std::fs::read(a.join("plot.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let svg = std::fs::read_to_string(a.join("plot.svg")).unwrap();
    assert!(svg.contains("episode") && svg.contains("ooi") && svg.contains("flat"));
}

#[test]
fn summary_json_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("r");
    let o = ooi(&["run", &file, "-q", "--runs", "2", "--episodes", "30", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["experiment"], "small");
    assert_eq!(s["runs"], 2);
    assert_eq!(s["episodes"], 30);
    assert_eq!(s["seed"], 9);
    let agents = s["agents"].as_array().unwrap();
    assert_eq!(agents.len(), 2);
    // final_mean is the mean over runs of the mean of the last 3 episodes
    // (10% of 30), final_std their sample standard deviation; for every agent.
    for (a, name) in agents.iter().zip(["ooi", "flat"]) {
        assert_eq!(a["name"], name);
        let mut finals = vec![];
        for k in 0..2 {
            let text = std::fs::read_to_string(out.join(format!("runs/{name}/run-{k}.csv"))).unwrap();
            let returns: Vec<f64> =
                text.lines().skip(1).map(|l| l.split(',').nth(1).unwrap().parse().unwrap()).collect();
            assert_eq!(returns.len(), 30);
            finals.push(returns[27..].iter().sum::<f64>() / 3.0);
        }
        let mean = (finals[0] + finals[1]) / 2.0;
        let std = ((finals[0] - mean).powi(2) + (finals[1] - mean).powi(2)).sqrt();
        assert!((a["final_mean"].as_f64().unwrap() - mean).abs() < 1e-4, "{name}: {} against {mean}", a["final_mean"]);
        let reported = a["final_std"].as_f64().unwrap();
        assert!((reported - std).abs() < 1e-4, "{name}: final_std {reported} against the sample std {std}");
        assert!(a["episodes_per_second"].as_f64().unwrap() > 0.0);
    }
    let curves = std::fs::read_to_string(out.join("curves.csv")).unwrap();
    assert_eq!(curves.lines().next(), Some("agent,episode,mean,std,sem"));
    assert_eq!(curves.lines().count(), 1 + 2 * 30);
}

#[test]
fn results_are_never_overwritten_and_resume_skips_finished_runs() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("r");
    let o_str = out.to_str().unwrap();
    let o = ooi(&["run", &file, "-q", "--agents", "ooi", "--out", o_str]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = std::fs::read(out.join("runs/ooi/run-1.csv")).unwrap();
    // Again without --resume: refused, exit 2, nothing touched.
    let o = ooi(&["run", &file, "-q", "--agents", "ooi", "--out", o_str]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    // Simulate an interruption: run 1 lost, run 0 kept but made recognisable.
    std::fs::remove_file(out.join("runs/ooi/run-1.csv")).unwrap();
    let marker = "episode,return,length\n0,123,1\n";
    std::fs::write(out.join("runs/ooi/run-0.csv"), marker).unwrap();
    let o = ooi(&["run", &file, "-q", "--agents", "ooi", "--resume", "--out", o_str]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(out.join("runs/ooi/run-0.csv")).unwrap(), marker, "a finished run was redone");
    assert_eq!(std::fs::read(out.join("runs/ooi/run-1.csv")).unwrap(), before, "the redone run differs");
    // Resume with other settings is refused.
    let o = ooi(&["run", &file, "-q", "--agents", "ooi", "--resume", "--episodes", "41", "--out", o_str]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot resume"), "{}", stderr(&o));
    // `ooi plot` redraws from the runs.
    std::fs::remove_file(out.join("plot.png")).unwrap();
    let o = ooi(&["plot", o_str]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("plot.png").exists());
}

/// Each bad input exits with status 2 and one line that names the problem,
/// never a panic or a backtrace.
#[test]
fn bad_input_is_one_clear_error_with_status_2() {
    let dir = tempfile::tempdir().unwrap();
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        ("unknown-field.toml", SMALL.replace("seed = 9", "seed = 9\nsede = 3"), vec![], "unknown field `sede`"),
        ("bad-toml.toml", SMALL.replace("runs = 3", "runs = = 3"), vec![], "line 3"),
        ("unknown-set.toml", SMALL.replace("treemaze-14", "treemaze-15"), vec![], "agents[0].options"),
        ("bad-kind.toml", SMALL.replace("kind = \"treemaze\"", "kind = \"tmaze\""), vec![], "tmaze"),
        (
            "missing-option.toml",
            SMALL.replace(
                "options = \"treemaze-14\"",
                "options = \"treemaze-4\"\n[agents.after]\n\"00\" = [\"00\", \"11\"]\n\"10\" = [\"10\"]\n",
            ),
            vec![],
            "no option is named `11`",
        ),
        (
            "no-successor.toml",
            SMALL.replace(
                "options = \"treemaze-14\"",
                "options = \"treemaze-4\"\n[agents.after]\n\"00\" = []\n\"10\" = [\"10\"]\n",
            ),
            vec![],
            "no option may start after option `00` ends",
        ),
        ("unknown-agent.toml", SMALL.to_string(), vec!["--agents", "ooi,lstm"], "unknown agent `lstm`"),
        ("zero-runs.toml", SMALL.replace("runs = 3", "runs = 0"), vec![], "`runs`"),
    ];
    let mut multi_line = vec![];
    for (name, text, extra, expected) in cases {
        let file = write(dir.path(), name, &text);
        let out = dir.path().join(format!("out-{name}"));
        let mut args = vec!["run", file.as_str(), "-q", "--out", out.to_str().unwrap()];
        args.extend(extra);
        let o = ooi(&args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(expected), "{name}: expected {expected:?} in {err:?}");
        assert!(err.starts_with("error: "), "{name}: {err}");
        // The toml crate's parse errors span 5 lines today (a caret
        // diagram): see `toml_errors_are_one_line`, ignored until fixed.
        if err.lines().count() != 1 {
            multi_line.push(name);
        }
        assert!(err.ends_with('\n') && o.stdout.is_empty(), "{name}: {err:?}");
        assert!(!err.contains("panicked") && !err.contains("backtrace"), "{name}: {err}");
        if !matches!(name, "unknown-agent.toml") {
            assert!(err.contains(name), "{name}: the message should name the file: {err}");
        }
    }
    assert_eq!(multi_line, TOML_DIAGRAMS, "only the toml crate's errors span several lines");
    let o = ooi(&["run", "no-such-experiment"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("treemaze"), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1, "one line: {:?}", stderr(&o));
}

/// The cases of `bad_input_is_one_clear_error_with_status_2` whose message
/// spans several lines (the toml crate draws a caret diagram): none since `schema::toml_error` writes them as `line L, column C: what`.
const TOML_DIAGRAMS: [&str; 0] = [];

/// "Errors are one line" (README) also for a file that is not valid TOML
/// or has an unknown field or variant, whose toml message draws a caret
/// diagram over 4 more lines unless flattened.
#[test]
fn toml_errors_are_one_line() {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in [
        ("unknown-field.toml", SMALL.replace("seed = 9", "seed = 9\nsede = 3")),
        ("bad-toml.toml", SMALL.replace("runs = 3", "runs = = 3")),
        ("bad-kind.toml", SMALL.replace("kind = \"treemaze\"", "kind = \"tmaze\"")),
    ] {
        let file = write(dir.path(), name, &text);
        let o = ooi(&["run", &file, "-q", "--out", dir.path().join("out").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert_eq!(stderr(&o).lines().count(), 1, "{name}: {:?}", stderr(&o));
    }
}

#[test]
fn list_shows_the_built_in_experiments() {
    let o = ooi(&["list"]);
    assert!(o.status.success());
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains("treemaze") && s.contains("ooi-14") && s.contains("no-ooi-4"), "{s}");
}

/// `--resume` adds runs and agents to a finished experiment (issue 34): a
/// 2-run experiment resumed as 4 runs with one more agent keeps every file
/// it had byte for byte, and its new runs are those of a fresh 4-run
/// experiment; a changed setting of an agent it trained, or fewer runs, is
/// refused naming what changed, and nothing is touched.
#[test]
fn resume_adds_runs_and_agents_and_refuses_a_changed_setting() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let two = write(d, "two.toml", &SMALL.replace("runs = 3", "runs = 2"));
    let extra = "\n[[agents]]\nname = \"extra\"\noptions = \"random-4\"\n";
    let four = write(d, "four.toml", &(SMALL.replace("runs = 3", "runs = 4") + extra));
    let (out, fresh) = (d.join("grown"), d.join("fresh"));
    let run = |file: &str, out: &Path, more: &[&str]| {
        let mut args = vec!["run", file, "-q", "--jobs", "2", "--out", out.to_str().unwrap()];
        args.extend_from_slice(more);
        ooi(&args)
    };
    let o = run(&two, &out, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let every = |out: &Path| -> std::collections::BTreeMap<std::path::PathBuf, Vec<u8>> {
        let mut files = std::collections::BTreeMap::new();
        for agent in std::fs::read_dir(out.join("runs")).unwrap() {
            for f in std::fs::read_dir(agent.unwrap().path()).unwrap() {
                let p = f.unwrap().path();
                files.insert(p.strip_prefix(out).unwrap().to_path_buf(), std::fs::read(&p).unwrap());
            }
        }
        files
    };
    let before = every(&out);
    assert_eq!(before.len(), 2 * 2 * 4, "csv, json, weights, behaviour of 2 agents × 2 runs");
    let o = run(&four, &out, &["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("trained 8"), "{}", String::from_utf8_lossy(&o.stdout));
    let after = every(&out);
    for (path, bytes) in &before {
        assert!(after[path] == *bytes, "{} changed", path.display());
    }
    let o = run(&four, &fresh, &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let files = run_files(&fresh);
    assert_eq!(files.len(), 3 * 4 * 3);
    assert_eq!(run_files(&out), files);
    for f in &files {
        assert!(std::fs::read(out.join(f)).unwrap() == std::fs::read(fresh.join(f)).unwrap(), "{}", f.display());
    }
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!((manifest["runs"].as_u64(), manifest["agents"].as_array().unwrap().len()), (Some(4), 3));
    assert_eq!(std::fs::read_to_string(out.join("experiment.toml")).unwrap(), std::fs::read_to_string(&four).unwrap());
    // Refused, exit 2, one line naming the agent or key and both values.
    let grown = every(&out);
    let refused = |text: String, more: &[&str], needle: &str| {
        let file = write(d, "changed.toml", &text);
        let o = run(&file, &out, &[&["--resume"], more].concat());
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.contains("cannot resume: ") && e.contains(needle), "{needle}: {e}");
        assert!(every(&out) == grown, "files touched by a refused resume");
    };
    let base = SMALL.replace("runs = 3", "runs = 4") + extra;
    refused(
        base.replace("hidden = 16", "hidden = 12"),
        &[],
        "`learner.hidden` was 16, now 12, a setting of every agent",
    );
    refused(
        base.replace("\"treemaze-8\"", "\"treemaze-14\""),
        &[],
        "agent `flat`: `options` was \"treemaze-8\", now \"treemaze-14\"",
    );
    refused(base.replace("random-4", "random-2"), &[], "agent `extra`: `options` was \"random-4\", now \"random-2\"");
    refused(base.replace("corridor = 3", "corridor = 4"), &[], "`environment.corridor` was 3, now 4");
    refused(base.clone(), &["--runs", "3"], "it has 4 runs, this run asks for 3");
    refused(base.replace(extra, ""), &[], "agent `extra` is in it, not in this run");
}

/// `ooi explain` rebuilds a trained agent from its results directory and
/// prints the top level's choices and each option's behaviour.
#[test]
fn explain_prints_the_top_level_and_the_options() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
name = "di"
runs = 1
episodes = 30
[environment]
kind = "duplicated-input"
[learner]
hidden = 8
[[agents]]
name = "ooi"
options = "duplicated-input-2"
[[agents]]
name = "rnd"
options = "random-4"
"#;
    let file = write(dir.path(), "di.toml", text);
    let out = dir.path().join("r");
    let o = ooi(&["run", &file, "-q", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let weights: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs/ooi/run-0.weights.json")).unwrap()).unwrap();
    assert_eq!(weights["format"], "ooi-weights-1");
    assert_eq!(weights["inputs"], 6 + 2);
    assert_eq!(weights["outputs"], 2 * (2 + 20));
    assert_eq!(weights["actor"].as_array().unwrap().len(), 8 * 8 + 8 + 8 * 44 + 44);
    for agent in ["ooi", "rnd"] {
        let o = ooi(&["explain", out.to_str().unwrap(), "--agent", agent]);
        assert!(o.status.success(), "{}", stderr(&o));
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(s.contains("after ∅") && s.contains("blank") && s.contains("write"), "{s}");
        assert!(s.contains("ω1:") && s.contains("ω2:"), "{s}");
    }
    let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "nobody"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("unknown agent `nobody`"));
}

/// `ooi render` replays a Khepera run from its results directory: the
/// episode it draws has the return the run's CSV recorded; it refuses to
/// overwrite its pictures and to render another environment.
#[test]
fn render_replays_the_recorded_episode() {
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
name = "kh"
runs = 1
episodes = 4
seed = 5
[environment]
kind = "khepera"
[learner]
hidden = 8
fixed_steps = "skip"
[[agents]]
name = "ooi"
options = "khepera-12"
"#;
    let file = write(dir.path(), "kh.toml", text);
    let out = dir.path().join("r");
    let o = ooi(&["run", &file, "-q", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("runs/ooi/run-0.csv")).unwrap();
    let ret: f32 = csv.lines().nth(4).unwrap().split(',').nth(1).unwrap().parse().unwrap();
    let o = ooi(&["render", out.to_str().unwrap(), "--agent", "ooi", "--episode", "3", "--gif"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let gif = std::fs::read(out.join("render-ooi-run0-episode3.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a"), "an animated GIF");
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.contains(&format!("return {ret:.2}")), "the CSV says {ret}: {s}");
    let svg = std::fs::read_to_string(out.join("render-ooi-run0-episode3.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("episode 3"), "titled with its episode");
    assert!(out.join("render-ooi-run0-episode3.png").exists());
    let o = ooi(&["render", out.to_str().unwrap(), "--agent", "ooi", "--episode", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("never overwritten"), "{}", stderr(&o));
    // Weights that are not of this experiment's agent: refused before the
    // replay, naming the field (issue 34).
    let weights = out.join("runs/ooi/run-0.weights.json");
    let good = std::fs::read_to_string(&weights).unwrap();
    std::fs::write(&weights, good.replace("\"hidden\":8,", "\"hidden\":9,")).unwrap();
    let o = ooi(&["render", out.to_str().unwrap(), "--agent", "ooi", "--episode", "2"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("run-0.weights.json: `hidden` is 9 in the weights file, but the agent is built with 8"), "{e}");
    assert!(!out.join("render-ooi-run0-episode2.svg").exists());
    std::fs::write(&weights, good).unwrap();
    let o = ooi(&["render", "treemaze", "--agent", "ooi-14", "--episode", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("not a khepera experiment"), "{}", stderr(&o));
    let bad = write(dir.path(), "bad.toml", &text.replace("[learner]", "observation_noise = -1\n[learner]"));
    let o = ooi(&["run", &bad, "-q", "--out", dir.path().join("b").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("observation_noise must be in [0, 1]"), "{}", stderr(&o));
}

/// A shipped POMDP's name is not a path: run from a directory holding an
/// `abab` entry (as `ooi reproduce --resume` from its output directory, where
/// the results directory `abab` is), the built-in `abab` still loads.
#[test]
fn shipped_pomdp_names_ignore_the_working_directory() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("abab")).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["run", "abab", "-q", "--runs", "1", "--episodes", "3", "--out", "r"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.path().join("r/runs/ooi/run-0.csv").exists());
}

/// `ooi list | head -1`: the reader closes the pipe before `ooi` writes
/// (the subshell waits first), and `ooi` ends quietly with status 0
/// instead of panicking on the broken pipe. The status and stderr of
/// `ooi` come back on the shell's stderr, since a pipeline's status is
/// its last command's.
#[cfg(unix)]
#[test]
fn a_closed_output_pipe_ends_quietly() {
    let o = std::process::Command::new("sh")
        .args(["-c", r#"( sleep 0.5; "$0" list; echo "status $?" >&2 ) | true"#, env!("CARGO_BIN_EXE_ooi")])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(err.contains("status 0"), "{err}");
    assert!(!err.contains("panicked") && !err.contains("error"), "{err}");
}

/// Any other failed write to standard output (a full disk behind a
/// redirection, here `/dev/full`) is an error that says so, status 2: only
/// a reader that went away ends quietly.
#[cfg(target_os = "linux")]
#[test]
fn a_full_output_is_an_error() {
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ooi")).arg("list").stdout(full).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("error: writing to standard output: No space left on device"), "{}", stderr(&o));
}

/// A user's file: `ooi run` says once which learner and which settings
/// other than the defaults it used, and an agent's own.
#[test]
fn a_users_file_is_told_its_learner() {
    let dir = tempfile::tempdir().unwrap();
    let text = SMALL.replace("oois = \"none\"", "oois = \"none\"\nalgorithm = \"ppo\"\n[agents.learner]\nrollout = 64");
    let file = write(dir.path(), "small.toml", &text);
    let out = dir.path().join("out");
    let o = ooi(&["run", file.as_str(), "-q", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let lines: Vec<String> = stderr(&o).lines().filter(|l| l.starts_with("learner:")).map(String::from).collect();
    assert_eq!(
        lines,
        ["learner: reinforce (hidden = 16); agents flat: ppo (hidden = 16, rollout = 64)"],
        "{}",
        stderr(&o)
    );
}

/// Bad PPO settings: status 2 and one line naming the field and what is
/// allowed.
#[test]
fn bad_ppo_settings_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("algorithm = \"sarsa\"", "learner.algorithm: unknown variant `sarsa`, expected `reinforce` or `ppo`"),
        ("clip = 0.1", "clip is a PPO setting, but the algorithm is \"reinforce\""),
        ("algorithm = \"ppo\"\nminibatch = 100\nrollout = 50", "minibatch must be at most rollout (50), found 100"),
        ("algorithm = \"ppo\"\nclip = 0", "clip must be a positive number, found 0"),
        ("envs = 4", "envs is a PPO setting, but the algorithm is \"reinforce\""),
        ("algorithm = \"ppo\"\nenvs = 0", "envs must be from 1 to 4096, found 0"),
    ];
    for (i, (keys, expected)) in cases.into_iter().enumerate() {
        let text = SMALL.replace("hidden = 16", &format!("hidden = 16\n{keys}"));
        let file = write(dir.path(), &format!("bad-{i}.toml"), &text);
        let out = dir.path().join(format!("out-{i}"));
        let o = ooi(&["run", file.as_str(), "-q", "--out", out.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{keys}: {err}");
        assert_eq!(err.lines().count(), 1, "{keys}: {err}");
        assert!(err.contains(expected), "{keys}: expected {expected:?} in {err:?}");
    }
}
