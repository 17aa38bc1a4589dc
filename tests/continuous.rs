//! Parametric options over continuous actions, end to end through the
//! binary: the built-in Dial experiment trained with CACLA, its records
//! (weights with the argument actor, behaviour with the arguments), `ooi
//! explain`'s learned arguments, determinism over threads, shards and
//! `--resume`, and every error of the files' new keys (exit 2, one line
//! naming the field).

mod common;
use common::{ooi, run_files, stderr, write};
use std::path::Path;

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn assert_same_runs(a: &Path, b: &Path) {
    let files = run_files(a);
    assert_eq!(files, run_files(b), "the same run files");
    assert!(!files.is_empty());
    for f in &files {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{} differs", f.display());
    }
}

/// The θ of `option` in `observation` as `ooi explain` prints it by policy
/// (`  knob-0       θ = [0.986]    n = 41`).
fn explained_theta(text: &str, option: &str, observation: &str) -> (f32, u64) {
    let section = text.split("\narguments:").nth(1).expect("an arguments section");
    let block = section.split(&format!("\n{option}: ")).nth(1).unwrap_or_else(|| panic!("{option}: {text}"));
    let line = block
        .lines()
        .find(|l| l.trim_start().starts_with(&format!("{observation} ")))
        .unwrap_or_else(|| panic!("{option} / {observation}: {text}"));
    let theta = line.split("θ = [").nth(1).unwrap().split(']').next().unwrap().parse().unwrap();
    let n = line.split("n = ").nth(1).unwrap().trim().parse().unwrap();
    (theta, n)
}

/// One run of the built-in Dial experiment's `ooi` and `best-fixed` at its
/// 30,000 episodes: the weights file holds the argument actor beside the
/// top level's networks, the behaviour record the arguments, and `ooi
/// explain` reads the learned dial of each setter by knob from the actor:
/// within 5% of θ*(x, y) = 1 + 1.5x + 0.8y for the ooi agent (set-k follows
/// report-k), 2.15 everywhere for the fixed one; the record's mean θ is the
/// actor's (the replay acts the mean), and its counts are explain's n.
#[test]
fn dial_trains_with_cacla_and_explain_shows_the_learned_arguments() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("dial");
    let o = ooi(&["run", "dial", "--runs", "1", "--agents", "ooi,best-fixed", "-q", "--out", &s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let weights: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs/ooi/run-0.weights.json")).unwrap()).unwrap();
    let a = &weights["arguments"];
    // 4 features, CACLA's 20 hidden units, one output per setter.
    assert_eq!((a["inputs"].as_u64(), a["hidden"].as_u64(), a["outputs"].as_u64()), (Some(4), Some(20), Some(2)));
    assert_eq!(a["actor"].as_array().unwrap().len(), 4 * 20 + 20 + 20 * 2 + 2);
    // The top level's networks as for a discrete agent: 4 features + 4 options in.
    assert_eq!(weights["inputs"].as_u64(), Some(8));
    let behaviour: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs/ooi/run-0.behaviour.json")).unwrap()).unwrap();
    assert_eq!(behaviour["actions"], serde_json::json!(["controller"]));
    let recorded = behaviour["arguments"].as_array().unwrap();
    assert_eq!(recorded.len(), 4, "each setter after its report, under each knob: {recorded:?}");

    let o = ooi(&["explain", &s(&out), "--agent", "ooi"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("report-0: no argument"), "{text}");
    let labels = ["cue-0", "cue-1", "knob-0", "knob-1"];
    let mut started = 0;
    for (k, option) in ["set-0", "set-1"].iter().enumerate() {
        for y in 0..2 {
            let best = 1.0 + 1.5 * k as f32 + 0.8 * y as f32;
            let (theta, n) = explained_theta(&text, option, labels[2 + y]);
            assert!((theta - best).abs() < 0.05 * best, "{option}, knob {y}: θ = {theta}, θ* = {best}\n{text}");
            let row = recorded.iter().find(|r| r["option"] == 2 + k && r["row"] == 3 + y).expect("recorded");
            let mean = row["mean"][0].as_f64().unwrap() as f32;
            assert!((mean - theta).abs() < 5e-4, "the record's θ {mean} is the actor's {theta}");
            assert_eq!(row["n"].as_u64(), Some(n));
            started += n;
        }
    }
    // Every one of the 200 replayed episodes starts one setter, after reporting the cue.
    assert_eq!(started, 200, "{text}");
    assert!(text.contains("report-0  1.00") && text.contains("set-1     1.00"), "{text}");

    let o = ooi(&["explain", &s(&out), "--agent", "best-fixed"]);
    let text = stdout(&o);
    for option in ["set-0", "set-1"] {
        for knob in ["knob-0", "knob-1"] {
            assert_eq!(explained_theta(&text, option, knob).0, 2.15, "{text}");
        }
    }
    assert!(text.contains("set-0: θ from [2.150] to [2.150]"), "{text}");
}

const SMALL: &str = r#"
name = "dial-small"
runs = 2
episodes = 1500
seed = 3
[environment]
kind = "dial"
[learner]
hidden = 8
[cacla]
hidden = 6
learning_rate = 0.001
[[options]]
name = "low"
policy = "controller:report-low"
[[options]]
name = "high"
policy = "controller:report-high"
[[options]]
name = "set"
policy = "controller:act-argument"
argument = { low = [0.0], high = [4.0] }
[[agents]]
name = "ooi"
options = "dial-4"
[[agents]]
name = "mine"
options = ["low", "high", "set"]
start = ["low", "high"]
[agents.after]
low = ["set"]
high = ["set"]
set = ["low", "high"]
[agents.cacla]
sigma = 0.2
"#;

/// Same seed, same bytes: jobs 1 and 2, a run in two shards merged, and a
/// run resumed after losing one of its runs give the same CSVs, weights
/// and behaviour records.
#[test]
fn continuous_runs_are_the_same_whatever_the_threads_shards_or_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let d = |n: &str| dir.path().join(n);
    let o = ooi(&["run", &file, "-q", "--jobs", "1", "--out", &s(&d("one"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = ooi(&["run", &file, "-q", "--jobs", "2", "--out", &s(&d("two"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same_runs(&d("one"), &d("two"));
    assert_eq!(run_files(&d("one")).len(), 2 * 2 * 3);
    // The file's own parametric option has an argument actor of its one head.
    let w = std::fs::read_to_string(d("one").join("runs/mine/run-1.weights.json")).unwrap();
    let w: serde_json::Value = serde_json::from_str(&w).unwrap();
    assert_eq!((w["arguments"]["hidden"].as_u64(), w["arguments"]["outputs"].as_u64()), (Some(6), Some(1)));

    for k in ["1", "2"] {
        let o = ooi(&["run", &file, "-q", "--shard", &format!("{k}/2"), "--out", &s(&d(k))]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = ooi(&["merge", &s(&d("1")), &s(&d("2")), "--out", &s(&d("merged"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_same_runs(&d("one"), &d("merged"));

    for f in ["run-1.csv", "run-1.weights.json", "run-1.behaviour.json", "run-1.json"] {
        std::fs::remove_file(d("two").join("runs/mine").join(f)).unwrap();
    }
    let o = ooi(&["run", &file, "-q", "--resume", "--out", &s(&d("two"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("trained 1, found finished 3"), "{}", stdout(&o));
    assert_same_runs(&d("one"), &d("two"));
}

/// Each bad use of the new keys exits 2 with one line naming the field.
#[test]
fn bad_continuous_files_name_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let dial = "name = \"t\"\nepisodes = 10\nruns = 1\n[environment]\nkind = \"dial\"\n";
    let tiger =
        "name = \"t\"\nepisodes = 10\nruns = 1\n[environment]\nkind = \"pomdp\"\nfile = \"tiger\"\nmax_steps = 10\n";
    let set = "[[options]]\nname = \"set\"\npolicy = \"controller:act-argument\"\n";
    let agent = "[[agents]]\nname = \"a\"\noptions = \"dial-4\"\n";
    let cases = [
        (
            format!("{dial}{set}argument = {{ low = [0.0, 3.0], high = [4.0, 1.0] }}\n[[agents]]\nname = \"a\"\noptions = [\"set\"]\n"),
            "`options[0].argument`: low[1] = 3 is above high[1] = 1",
        ),
        (
            format!("{dial}[[options]]\nname = \"go\"\npolicy = \"controller:turn\"\n[[agents]]\nname = \"a\"\noptions = [\"go\"]\n"),
            "`options[0].policy`: no controller is named `turn`; the task registers: act-argument, report-low, report-high",
        ),
        (
            format!("{tiger}[[options]]\nname = \"listen\"\npolicy = {{ \"*\" = \"listen\" }}\nargument = {{ low = [0.0], high = [1.0] }}\n[[agents]]\nname = \"a\"\noptions = [\"listen\"]\n"),
            "`options[0].argument`: an option with an argument (a parametric option) needs continuous actions and a controller (policy = \"controller:NAME\"); the `pomdp` environment's actions are discrete, and a table or learned policy acts without argument",
        ),
        (
            format!("{tiger}{set}[[agents]]\nname = \"a\"\noptions = [\"set\"]\n"),
            "`options[0].policy`: `controller:act-argument`: controllers act over continuous actions; the `pomdp` environment's actions are discrete",
        ),
        (
            format!("{dial}{set}ends = \"always\"\n[[agents]]\nname = \"a\"\noptions = [\"set\"]\n"),
            "`options[0].ends`: an option with a controller ends when its controller says; remove `ends`",
        ),
        (
            format!("{dial}{agent}network = \"lstm\"\n"),
            "`agents[0].network`: parametric options need network = \"mlp\" (the critic reads V(x, ω) at the option's start)",
        ),
        (
            format!("{dial}[learner]\nfixed_steps = \"skip\"\n{agent}"),
            "`agents[0].fixed_steps`: parametric options need fixed_steps = \"keep\"",
        ),
        (format!("{dial}{agent}[agents.cacla]\nsigma = 0\n"), "`agents[0].cacla`: sigma must be a positive number, found 0"),
        (format!("{dial}[cacla]\nhidden = 0\n{agent}"), "`cacla`: hidden must be at least 1, found 0"),
        (format!("{dial}[cacla]\nsigmaa = 0.1\n{agent}"), "`cacla`: unknown field `sigmaa`, expected one of `hidden`, `learning_rate`, `sigma`"),
        (
            format!("{dial}{agent}argument = [4.5]\n"),
            "`agents[0].argument`: option `set-0`: argument: θ[0] = 4.5 is outside [0, 4]",
        ),
        (
            format!("{dial}{agent}argument = [1.0, 2.0]\n"),
            "`agents[0].argument`: option `set-0`: argument: θ has 2 entries, the option takes 1",
        ),
        (
            format!("{dial}[[agents]]\nname = \"a\"\noptions = \"random-4\"\n"),
            "`agents[0].options`: the `dial` environment's actions are continuous only: give the agent one of its option sets over them (dial-4, dial-primitive) or [[options]] with policy = \"controller:NAME\"",
        ),
        (
            format!("{dial}[[agents]]\nname = \"a\"\noptions = \"dial-5\"\n"),
            "`agents[0].options`: unknown option set `dial-5`; this environment has: dial-4, dial-primitive",
        ),
        (
            format!("{tiger}[[agents]]\nname = \"a\"\noptions = \"alternate-2\"\nargument = [1.0]\n"),
            "`agents[0].argument`: only parametric options take an argument; this agent's options act over discrete actions",
        ),
        (
            format!("{tiger}[[agents]]\nname = \"a\"\noptions = \"alternate-2\"\n[agents.cacla]\nsigma = 0.2\n"),
            "`agents[0].cacla`: only agents over options with continuous actions train with CACLA",
        ),
        (
            format!("{dial}{agent}top_level = \"expert\"\n"),
            "`agents[0].top_level`: options over continuous actions have no built-in expert",
        ),
        (
            format!("{dial}[[options]]\nname = \"r\"\npolicy = {{ \"*\" = 0 }}\n[[agents]]\nname = \"a\"\noptions = [\"r\"]\n"),
            "`options[0].policy`: the `dial` environment's actions are continuous only: an option is a controller",
        ),
        (
            format!("{dial}{agent}learner = {{ algorithm = \"ppo\", envs = 2 }}\n"),
            "`agents[0].learner`: CACLA's argument actor trains on one environment at a time, found envs = 2; learn θ with the network (cacla = { rule = \"policy\" }) to train side by side",
        ),
        // Learned Gaussian options.
        (
            format!("{dial}[learner]\ngaussian_sigma = 0\n[[options]]\nname = \"g\"\npolicy = \"gaussian\"\n[[agents]]\nname = \"a\"\noptions = [\"g\"]\n"),
            "`learner`: gaussian_sigma must be a positive number, found 0",
        ),
        (
            format!("{dial}[[options]]\nname = \"g\"\npolicy = \"gaussian\"\nends = [\"x\"]\n[[agents]]\nname = \"a\"\noptions = [\"g\"]\n"),
            "`options[0].ends`: a learned Gaussian option ends \"learned\", \"always\" or \"never\"",
        ),
        (
            format!("{dial}[[options]]\nname = \"g\"\npolicy = \"gaussian\"\nargument = {{ low = [0.0], high = [1.0] }}\n[[agents]]\nname = \"a\"\noptions = [\"g\"]\n"),
            "`options[0].argument`: a learned Gaussian option takes no argument",
        ),
        (
            format!("{tiger}[[options]]\nname = \"g\"\npolicy = \"gaussian\"\n[[agents]]\nname = \"a\"\noptions = [\"g\"]\n"),
            "`options[0].policy`: \"gaussian\" is a learned Gaussian over continuous actions; the `pomdp` environment's actions are discrete",
        ),
    ];
    for (i, (text, says)) in cases.iter().enumerate() {
        let file = write(dir.path(), &format!("bad-{i}.toml"), text);
        let o = ooi(&["run", &file, "-q", "--out", &s(&dir.path().join(format!("out-{i}")))]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{says}: {e}");
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.starts_with(&format!("error: {file}: {says}")), "expected `{says}`, found {e}");
    }
}

/// Learned Gaussian options from a file: `policy = "gaussian"` (or
/// `"learned"`, the actions being continuous only) with learned
/// terminations. Two of them carry Dial's cue into its second step (an
/// option that runs on reads its own one-hot); one one-step Gaussian has no
/// memory and stays near Dial's memoryless best, −0.5625. Measured at 6,000
/// episodes, 2 runs: −0.21 against −0.59. An LSTM over one Gaussian trains
/// too.
#[test]
fn learned_gaussian_options_train_from_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let text = "name = \"dial-gaussian\"\nruns = 2\nepisodes = 6000\n[environment]\nkind = \"dial\"\n\
        [learner]\nhidden = 16\nlearning_rate = 0.003\n\
        [[options]]\nname = \"a\"\npolicy = \"gaussian\"\n\
        [[options]]\nname = \"b\"\npolicy = \"learned\"\nends = \"learned\"\n\
        [[options]]\nname = \"one\"\npolicy = \"gaussian\"\nends = \"always\"\n\
        [[agents]]\nname = \"two\"\noptions = [\"a\", \"b\"]\n\
        [[agents]]\nname = \"one\"\noptions = [\"one\"]\n\
        [[agents]]\nname = \"lstm\"\noptions = [\"one\"]\nnetwork = \"lstm\"\nalgorithm = \"ppo\"\n\
        [[agents]]\nname = \"lanes\"\noptions = \"dial-4\"\nalgorithm = \"ppo\"\nlearner = { envs = 3 }\ncacla = { rule = \"policy\" }\n";
    let file = write(dir.path(), "dial-gaussian.toml", text);
    let out = dir.path().join("out");
    let o = ooi(&["run", &file, "-q", "--jobs", "2", "--out", &s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let level = |name: &str| {
        let agents = summary["agents"].as_array().unwrap();
        agents.iter().find(|a| a["name"] == name).unwrap()["final_mean"].as_f64().unwrap()
    };
    let (two, one) = (level("two"), level("one"));
    assert!(two > one + 0.2 && one < -0.5, "two Gaussian options {two}, one {one}");
    assert!(level("lstm").is_finite());
    // θ from the network under PPO, three environments side by side: 3 × 2 runs' rows.
    assert!(level("lanes").is_finite());
    let rows = std::fs::read_to_string(out.join("runs/lanes/run-1.csv")).unwrap().lines().count();
    assert_eq!(rows, 6001, "a header and every episode of the three lanes");
}
