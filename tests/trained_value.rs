//! `ooi evaluate --agent`: the exact value of a trained agent, read from its
//! weights and solved as a Markov chain, against the Monte-Carlo mean of its
//! replayed policy; and the agents that have no exact value.

mod common;
use common::{ooi, stderr, write};
use std::path::Path;

/// A `.pomdp` file of our own: a cue seen at the start (left or right),
/// then a corridor of two blank cells, then a choice that pays +1 on the
/// cued side and −1 on the other. Three actions (`go`, `left`, `right`) and
/// three observations; `go` in the corridor moves on.
const CUE: &str = "discount: 0.9\nvalues: reward\nstates: l0 l1 l2 r0 r1 r2 done\nactions: go left right\n\
observations: cue-l cue-r blank\nstart include: l0 r0\n\
T: go : l0 : l1 1.0\nT: go : l1 : l2 1.0\nT: go : l2 : l2 1.0\nT: go : r0 : r1 1.0\nT: go : r1 : r2 1.0\n\
T: go : r2 : r2 1.0\nT: go : done : done 1.0\n\
T: left : * : done 1.0\nT: right : * : done 1.0\n\
O: * : l0 : cue-l 1.0\nO: * : r0 : cue-r 1.0\nO: * : l1 : blank 1.0\nO: * : l2 : blank 1.0\nO: * : r1 : blank 1.0\n\
O: * : r2 : blank 1.0\nO: * : done : blank 1.0\n\
R: left : l2 : * : * 1.0\nR: right : l2 : * : * -1.0\nR: right : r2 : * : * 1.0\nR: left : r2 : * : * -1.0\n\
R: left : l0 : * : * -0.5\nR: right : r0 : * : * -0.5\n";

fn experiment(dir: &Path, name: &str, pomdp: &str, max_steps: usize, agents: &str) -> String {
    write(
        dir,
        &format!("{name}.toml"),
        &format!(
            "name = \"{name}\"\nruns = 1\nepisodes = 1500\nseed = 3\n[environment]\nkind = \"pomdp\"\nfile = \"{pomdp}\"\n\
             max_steps = {max_steps}\n{agents}"
        ),
    )
}

fn train(exp: &str, out: &Path) {
    let o = ooi(&["run", exp, "--out", out.to_str().unwrap(), "--quiet", "--jobs", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// (exact, mean, standard error) of `evaluate --agent`.
fn values(pomdp: &str, out: &Path, agent: &str) -> (f64, f64, f64) {
    let o = ooi(&[
        "evaluate",
        "--pomdp",
        pomdp,
        "--agent",
        out.to_str().unwrap(),
        "--agent-name",
        agent,
        "--episodes",
        "20000",
    ]);
    assert!(o.status.success(), "{agent}: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    let exact: f64 = lines[0].strip_prefix("exact: ").expect("exact line").parse().unwrap();
    // One line begins `exact:` (issue 34); the solver's report is labelled
    // `solver:`, on stderr.
    let err = stderr(&o);
    assert!(!err.lines().any(|l| l.starts_with("exact")), "{err}");
    let solver: Vec<&str> = err.lines().filter_map(|l| l.strip_prefix("solver: ")).collect();
    assert_eq!(solver.len(), 1, "{err}");
    assert!(solver[0].starts_with("dense LU on ") && solver[0].contains(" unknowns, "), "{err}");
    let mc = lines[1].strip_prefix("monte-carlo: ").expect("monte-carlo line");
    let (mean, rest) = mc.split_once(" ± ").unwrap();
    let (se, n) = rest.split_once(' ').unwrap();
    assert_eq!(n, "(20000 episodes)");
    (exact, mean.parse().unwrap(), se.parse().unwrap())
}

/// `evaluate --agent --monte-carlo` with `extra` arguments: (mean, standard
/// error, the line after `monte-carlo: `), checking it prints that one line
/// and no solver.
fn replayed(pomdp: &str, out: &Path, agent: &str, extra: &[&str]) -> (f64, f64, String) {
    let args = ["evaluate", "--pomdp", pomdp, "--agent", out.to_str().unwrap(), "--agent-name", agent, "--monte-carlo"];
    let o = ooi(&[&args[..], extra].concat());
    assert!(o.status.success(), "{agent}: {}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(text.lines().count(), 1, "{text}");
    assert!(!stderr(&o).contains("solver"), "{}", stderr(&o));
    let line = text.trim_end().strip_prefix("monte-carlo: ").expect("monte-carlo line").to_string();
    let (mean, rest) = line.split_once(" ± ").unwrap();
    let se: f64 = rest.split_once(' ').unwrap().0.parse().unwrap();
    (mean.parse().unwrap(), se, line)
}

/// The exact value agrees with 20,000 replayed episodes within 3 standard
/// errors, for learned and random OOIs on Tiger, Load/Unload, ABAB and the
/// cue corridor above (whose options end after some actions only, so
/// P(end) depends on the action: the joint output the network draws).
#[test]
fn exact_values_of_trained_agents_agree_with_monte_carlo() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cue = write(d, "cue.pomdp", CUE);
    let random = "[[agents]]\nname = \"random\"\noptions = \"random-4\"\n[[agents]]\nname = \"flat\"\n\
                  options = \"random-4\"\noois = \"none\"\n";
    let cases = [
        ("tiger", "tiger".to_string(), 20, random.to_string()),
        ("load-unload", "load-unload".to_string(), 30, random.to_string()),
        ("abab", "abab".to_string(), 10, "[[agents]]\nname = \"ooi\"\noptions = \"alternate-2\"\n".to_string()),
        ("cue", cue.clone(), 8, random.replace("random-4", "random-3")),
    ];
    let mut checked = 0;
    for (name, pomdp, steps, agents) in cases {
        let exp = experiment(d, name, &pomdp, steps, &agents);
        let out = d.join(name);
        train(&exp, &out);
        for agent in ["random", "flat", "ooi"] {
            if !out.join("runs").join(agent).exists() {
                continue;
            }
            let (exact, mean, se) = values(&pomdp, &out, agent);
            assert!(se > 0.0, "{name}/{agent}: a standard error of 0 checks nothing");
            assert!((exact - mean).abs() <= 3.0 * se, "{name}/{agent}: exact {exact}, monte-carlo {mean} ± {se}");
            checked += 1;
        }
    }
    assert_eq!(checked, 7);
}

/// `--monte-carlo` values an agent by its replayed episodes alone: an LSTM
/// on the cue corridor, which no memoryless agent can value above 0 (the
/// blank cells look alike, so a late choice is a coin and an early one
/// costs 0.5), is valued near the 0.81 of choosing right after two steps,
/// so the replay carries its memory through each episode and resets it
/// between them; a memoryless agent gets the same estimate as beside its
/// exact value.
#[test]
fn monte_carlo_values_an_lstm_that_has_no_exact_value() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cue = write(d, "cue.pomdp", CUE);
    let agents =
        "[[agents]]\nname = \"lstm\"\n[[agents]]\nname = \"mlp\"\noptions = \"primitive\"\nnetwork = \"mlp\"\n";
    let exp = experiment(d, "cue", &cue, 8, agents);
    let out = d.join("cue");
    train(&exp, &out);
    let mc = |agent: &str| {
        let (mean, se, line) = replayed(&cue, &out, agent, &["--episodes", "5000"]);
        assert!(line.ends_with(" (5000 episodes)"), "{line}");
        (mean, se, line)
    };
    let (lstm, se, _) = mc("lstm");
    assert!(lstm > 0.5 && lstm <= 0.81 + 3.0 * se, "the LSTM is valued at {lstm} ± {se}");
    // Its most probable choices are the optimal policy: go, go, then the cued
    // side, worth 0.9² in every episode.
    let (greedy, _, line) = replayed(&cue, &out, "lstm", &["--greedy", "--episodes", "500"]);
    assert!((greedy - 0.81).abs() < 1e-6, "{line}");
    let o = ooi(&["evaluate", "--pomdp", &cue, "--agent", out.to_str().unwrap(), "--agent-name", "lstm", "--greedy"]);
    assert_eq!(o.status.code(), Some(2), "--greedy needs --monte-carlo: {}", stderr(&o));
    let (mlp, _, line) = mc("mlp");
    assert!(mlp <= 0.0 + 0.02, "a memoryless agent cannot pass 0 here: {mlp}");
    let o = ooi(&[
        "evaluate",
        "--pomdp",
        &cue,
        "--agent",
        out.to_str().unwrap(),
        "--agent-name",
        "mlp",
        "--episodes",
        "5000",
    ]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(text.lines().nth(1), Some(format!("monte-carlo: {line}").as_str()), "{text}");
}

/// `history = 3` in `[environment]`: a memoryless MLP that sees the last 3
/// steps learns the cue corridor, which no agent seeing one observation can
/// value above 0; its value comes from the replay alone (`--monte-carlo`,
/// the replay seeing the same window), and the exact value is refused with
/// the reason.
#[test]
fn a_window_of_the_history_lets_a_memoryless_agent_learn_the_cue() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cue = write(d, "cue.pomdp", CUE);
    let agents = "[[agents]]\nname = \"window\"\noptions = \"primitive\"\nnetwork = \"mlp\"\nalgorithm = \"ppo\"\n";
    let exp = experiment(d, "cue", &cue, 8, agents);
    let text = std::fs::read_to_string(&exp).unwrap().replace("max_steps = 8\n", "max_steps = 8\nhistory = 3\n");
    let exp = write(d, "cue-history.toml", &text);
    let out = d.join("cue");
    train(&exp, &out);
    let dir_s = out.to_str().unwrap();
    let args = ["evaluate", "--pomdp", &cue, "--agent", dir_s, "--agent-name", "window", "--episodes", "5000"];
    let o = ooi(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("it sees the last 3 steps (`history` in [environment])") && e.contains("give --monte-carlo"),
        "{e}"
    );
    let (mean, _, line) = replayed(&cue, &out, "window", &["--episodes", "5000"]);
    assert!(mean > 0.5, "the window agent is valued at {line}");
    // The same agent without the window cannot pass 0.
    let flat = write(d, "cue-flat.toml", &std::fs::read_to_string(d.join("cue.toml")).unwrap());
    let out = d.join("flat");
    train(&flat, &out);
    let o = ooi(&["evaluate", "--pomdp", &cue, "--agent", out.to_str().unwrap(), "--agent-name", "window"]);
    let exact: f64 =
        String::from_utf8_lossy(&o.stdout).lines().next().unwrap().strip_prefix("exact: ").unwrap().parse().unwrap();
    assert!(exact <= 0.0, "{exact}");
}

/// Tiger (tiger.95), learned: PPO over a window of the last 8 steps opens
/// the right door. After 6,000 episodes of 59 steps (seed 1) its sampled
/// policy is worth more than 5 (measured 10.7; listening forever is −20,
/// and recurrent PPO ended between −20 and 9 after 20,000 episodes in
/// docs/defaults.md); the same agent reaches 20.1 of the optimum's 21.44
/// after 60,000 (the command there), too long for a test.
#[test]
fn a_window_of_8_steps_learns_tiger() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let agents = "[learner]\ngamma = 0.95\n[[agents]]\nname = \"window\"\noptions = \"primitive\"\nnetwork = \"mlp\"\n\
                  algorithm = \"ppo\"\nlearner = { minibatch = 512 }\n";
    let exp = experiment(d, "tiger", "tiger", 59, agents);
    let text = std::fs::read_to_string(&exp)
        .unwrap()
        .replace("episodes = 1500\nseed = 3", "episodes = 6000\nseed = 1")
        .replace("max_steps = 59\n", "max_steps = 59\nhistory = 8\n");
    let exp = write(d, "tiger-window.toml", &text);
    let out = d.join("tiger");
    train(&exp, &out);
    let (mean, _, line) = replayed("tiger", &out, "window", &["--episodes", "2000"]);
    assert!(mean > 5.0, "{line}");
}

/// `history` out of range, or on an environment with continuous actions,
/// exits 2 naming `environment`.
#[test]
fn a_bad_history_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (env, needle) in [
        ("kind = \"pomdp\"\nfile = \"tiger\"\nhistory = 0", "`history` must be an integer from 1 to 64"),
        ("kind = \"pomdp\"\nfile = \"tiger\"\nhistory = \"8\"", "`history` must be an integer from 1 to 64"),
        ("kind = \"dial\"\nhistory = 2", "`history` applies to environments with discrete actions"),
    ] {
        let exp = write(
            d,
            "bad.toml",
            &format!("name = \"bad\"\nepisodes = 2\n[environment]\n{env}\n[[agents]]\nname = \"a\"\n"),
        );
        let o = ooi(&["run", &exp, "--out", d.join("out").to_str().unwrap(), "--quiet"]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{env}: {e}");
        assert!(e.contains("environment") && e.contains(needle), "{env}: {e}");
        assert!(!d.join("out").exists(), "{env}: a refused file writes nothing");
    }
}

/// What has no exact value says why, on one line, with exit 2.
#[test]
fn agents_without_an_exact_value_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp = experiment(
        d,
        "tiger",
        "tiger",
        20,
        "[[agents]]\nname = \"mlp\"\noptions = \"random-2\"\n[[agents]]\nname = \"lstm\"\noptions = \"random-2\"\n\
         network = \"lstm\"\n",
    );
    let exp = std::fs::read_to_string(&exp).unwrap().replace("episodes = 1500", "episodes = 20");
    let exp = write(d, "short.toml", &exp);
    let out = d.join("tiger");
    train(&exp, &out);
    let dir_s = out.to_str().unwrap();
    let refused = |args: &[&str], needle: &str| {
        let o = ooi(args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "{e}");
        assert!(e.contains(needle), "{args:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
    };
    let agent = |name: &'static str| ["evaluate", "--pomdp", "tiger", "--agent", dir_s, "--agent-name", name];
    refused(&agent("lstm"), "its LSTM's memory is not finite");
    refused(&agent("lstm"), "; give --monte-carlo to value it by replayed episodes alone");
    // The Monte-Carlo check is bounded (issue 34): 10⁷ episodes of Tiger's
    // 405 steps at γ = 0.95 are past 10⁹ steps.
    refused(
        &["evaluate", "--pomdp", "tiger", "--agent", dir_s, "--agent-name", "mlp", "--episodes", "10000000"],
        "--episodes: 10000000 episodes of up to 405 steps (γ = 0.95) are more than the limit of 1000000000 steps; \
         use at most 2469135 episodes",
    );
    refused(&agent("nobody"), "unknown agent `nobody`; the experiment has: mlp, lstm");
    refused(&["evaluate", "--pomdp", "abab", "--agent", dir_s, "--agent-name", "mlp"], "abab has 2 actions");
    // The weights file of another agent, put in this one's place.
    let runs = out.join("runs");
    std::fs::copy(runs.join("lstm/run-0.weights.json"), runs.join("mlp/run-0.weights.json")).unwrap();
    refused(&agent("mlp"), "`agent` is `lstm` in the weights file, but the agent is built with `mlp`");
    // A non-POMDP experiment.
    let small = write(d, "small.toml", common::SMALL);
    let tm = d.join("small");
    train(&small, &tm);
    refused(
        &["evaluate", "--pomdp", "tiger", "--agent", tm.to_str().unwrap(), "--agent-name", "ooi"],
        "not on a `.pomdp` file",
    );
    // The dense solver on a chain too large for it.
    let big = write(d, "big.pomdp", &big_pomdp(4200));
    let exp = experiment(d, "big", &big, 5, "[[agents]]\nname = \"a\"\noptions = \"random-2\"\n");
    let exp = std::fs::read_to_string(&exp).unwrap().replace("episodes = 1500", "episodes = 2");
    let exp = write(d, "big-short.toml", &exp);
    let b = d.join("big");
    train(&exp, &b);
    refused(
        &["evaluate", "--pomdp", &big, "--agent", b.to_str().unwrap(), "--agent-name", "a", "--solver", "dense"],
        "too large for the dense solver",
    );
}

/// A weights file whose header contradicts the agent the experiment builds
/// (issue 34) is refused by `ooi explain` and `ooi evaluate --agent` with
/// exit 2, on one line naming the file, the field and both values; the
/// file as written loads.
#[test]
fn hostile_weights_headers_are_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp = experiment(d, "tiger", "tiger", 20, "[[agents]]\nname = \"mlp\"\noptions = \"random-2\"\n");
    let exp = std::fs::read_to_string(&exp).unwrap().replace("episodes = 1500", "episodes = 20");
    let exp = write(d, "short.toml", &exp);
    let out = d.join("tiger");
    train(&exp, &out);
    let path = out.join("runs/mlp/run-0.weights.json");
    let good = std::fs::read_to_string(&path).unwrap();
    let dir_s = out.to_str().unwrap();
    let explain = ["explain", dir_s, "--agent", "mlp"];
    let evaluate = ["evaluate", "--pomdp", "tiger", "--agent", dir_s, "--agent-name", "mlp", "--episodes", "10"];
    for args in [&explain[..], &evaluate[..]] {
        let o = ooi(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    }
    let header: serde_json::Value = serde_json::from_str(&good).unwrap();
    let (inputs, hidden, outputs) = (&header["inputs"], &header["hidden"], &header["outputs"]);
    let cases = [
        (
            "\"hidden\":",
            "1000000000000",
            format!("`hidden` is 1000000000000 in the weights file, but the agent is built with {hidden}"),
        ),
        (
            "\"network\":",
            "\"lstm\"",
            "`network` is \"lstm\" in the weights file, but the agent is built with \"mlp\"".into(),
        ),
        ("\"inputs\":", "99", format!("`inputs` is 99 in the weights file, but the agent is built with {inputs}")),
        ("\"outputs\":", "3", format!("`outputs` is 3 in the weights file, but the agent is built with {outputs}")),
        (
            "\"format\":",
            "\"ooi-weights-0\"",
            "`format` is `ooi-weights-0` in the weights file, but the agent is built with `ooi-weights-1`".into(),
        ),
        ("\"agent\":", "\"other\"", "`agent` is `other` in the weights file, but the agent is built with `mlp`".into()),
    ];
    for (key, value, needle) in cases {
        let at = good.find(key).unwrap() + key.len();
        let end = at + good[at..].find([',', '}']).unwrap();
        std::fs::write(&path, format!("{}{value}{}", &good[..at], &good[end..])).unwrap();
        for args in [&explain[..], &evaluate[..]] {
            let o = ooi(args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(2), "{key}{value} {args:?}: {e}");
            assert_eq!(e.trim_end().lines().count(), 1, "{e}");
            assert!(e.contains(&format!("{}: {needle}", path.display())), "{key}{value} {args:?}: {e}");
        }
    }
}

/// A ring of `n` states, two actions, two observations: 4,200 states × 2
/// observations × 2 options = 16,800 unknowns, past the dense solver's
/// limit.
fn big_pomdp(n: usize) -> String {
    let mut s = format!("discount: 0.9\nvalues: reward\nstates: {n}\nactions: 2\nobservations: 2\n");
    for i in 0..n {
        s += &format!("T: 0 : {i} : {} 1.0\nT: 1 : {i} : {i} 1.0\n", (i + 1) % n);
        s += &format!("O: * : {i} : {} 1.0\n", i % 2);
    }
    s += "R: 0 : 0 : * : * 1.0\n";
    s
}

/// `ooi bounds` prints its nine lines, lower below the sawtooth bound below
/// FIB below QMDP, and on Tiger the gap closes to the default 0.001 around
/// the published 19.37.
#[test]
fn bounds_prints_upper_and_lower_lines() {
    let o = ooi(&["bounds", "--pomdp", "tiger"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 9, "{text}");
    let value = |line: &str, key: &str| -> f64 {
        line.strip_prefix(key).and_then(|r| r.split(' ').next()).unwrap_or_else(|| panic!("{line}")).parse().unwrap()
    };
    let (q, f, saw, l) = (
        value(lines[0], "upper: "),
        value(lines[1], "upper: "),
        value(lines[2], "upper: "),
        value(lines[3], "lower: "),
    );
    assert!(lines[0].ends_with("(qmdp)") && lines[1].ends_with("(fib)"), "{text}");
    assert!(lines[2].contains("(sawtooth, ") && lines[2].ends_with(" points)"), "{text}");
    assert!(
        lines[3].contains("(perseus, ") && lines[3].contains(" beliefs, ") && lines[3].ends_with(" search backups)")
    );
    assert!(l <= saw && saw <= f && f <= q, "{text}");
    assert!((l - 19.37).abs() < 0.01, "{text}");
    for (i, key) in [(4, "upper-x0: "), (5, "upper-x0: "), (6, "upper-x0: "), (7, "lower-x0: ")] {
        value(lines[i], key);
    }
    assert!(value(lines[7], "lower-x0: ") <= value(lines[6], "upper-x0: "), "{text}");
    let gap = value(lines[8], "gap: ");
    assert!((gap - (saw - l)).abs() < 1e-12 && (0.0..=1e-3).contains(&gap), "{text}");
    let o = ooi(&["bounds", "--pomdp", "tiger", "--gamma", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("needs a discount below 1"), "{}", stderr(&o));
}

/// Bad input to `ooi bounds` and `ooi solve` exits 2 with one line naming
/// the flag: a time that is not positive, no nodes, a problem over the size
/// limit (5,000 states), with the flag that allows it.
#[test]
fn bounds_and_solve_refuse_bad_input_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("out");
    let d = d.to_str().unwrap();
    let large = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pomdp/large-sparse.pomdp");
    for (args, flag) in [
        (vec!["bounds", "--pomdp", "tiger", "--seconds", "0"], "--seconds 0"),
        (vec!["bounds", "--pomdp", "tiger", "--seconds=-1"], "--seconds -1"),
        (vec!["bounds", "--pomdp", "tiger", "--gap=-1"], "--gap -1"),
        (vec!["bounds", "--pomdp", large], "--max-states 5000"),
        (vec!["solve", "--pomdp", "tiger", "--nodes", "0", "--out", d], "--nodes 0"),
        (vec!["solve", "--pomdp", "tiger", "--nodes", "2", "--out", d, "--seconds", "0"], "--seconds 0"),
    ] {
        let o = ooi(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(flag) && e.trim().lines().count() == 1, "{args:?}: {e}");
    }
    assert!(!Path::new(d).exists(), "nothing written on bad input");
}

/// `ooi solve` on Tiger: five nodes reach the optimum after the first
/// observation (21.44 ≥ 19.30), and the files it writes are read back:
/// `ooi evaluate --fsc` gives the same value, `ooi run` trains the
/// experiment from its own directory, and its `controller` agent, valued
/// exactly, is the controller.
#[test]
fn solve_writes_a_controller_and_its_options_that_are_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().join("tiger-5");
    let pomdp = write(
        dir.path(),
        "tiger.pomdp",
        &std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/pomdps/tiger.pomdp")).unwrap(),
    );
    let o = ooi(&["solve", "--pomdp", &pomdp, "--nodes", "5", "--out", d.to_str().unwrap(), "--seconds", "1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let value: f64 = text.trim().strip_prefix("value: ").unwrap_or_else(|| panic!("{text}")).parse().unwrap();
    assert!(value >= 21.44, "{text}");
    let fsc = d.join("controller.fsc.toml");
    let o = ooi(&["evaluate", "--pomdp", &pomdp, "--fsc", fsc.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let fsc_value: f64 = out.lines().next().and_then(|l| l.strip_prefix("fsc: ")).unwrap().parse().unwrap();
    assert!((fsc_value - value).abs() < 1e-9, "{out} vs {value}");
    // From the written directory itself: the .pomdp path works from there.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["run", "experiment.toml", "--runs", "1", "--episodes", "30", "--out", "results", "--quiet"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let results = d.join("results");
    let o = ooi(&[
        "evaluate",
        "--pomdp",
        &pomdp,
        "--agent",
        results.to_str().unwrap(),
        "--agent-name",
        "controller",
        "--episodes",
        "100",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    let exact: f64 = out.lines().next().and_then(|l| l.strip_prefix("exact: ")).unwrap().parse().unwrap();
    assert!((exact - value).abs() < 1e-9, "the controller agent {exact}, the controller {value}");
}

/// `ooi explain --graph` writes DOT, SVG and PNG; Graphviz's `dot` (which
/// CI installs from Debian) draws the DOT.
#[test]
fn explain_writes_the_option_graph() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let exp = write(d, "small.toml", common::SMALL);
    let out = d.join("small");
    train(&exp, &out);
    for ext in ["dot", "svg", "png"] {
        let file = d.join(format!("graph.{ext}"));
        let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "ooi", "--graph", file.to_str().unwrap()]);
        assert!(o.status.success(), "{}", stderr(&o));
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(said.starts_with(&format!("wrote {}", file.display())) && said.contains("6 options"), "{said}");
        assert!(said.contains("probabilities from the policy"), "{said}");
    }
    let dot = std::fs::read_to_string(d.join("graph.dot")).unwrap();
    assert!(dot.contains("digraph options {") && dot.contains("n0 -> n"), "{dot}");
    assert_eq!(&std::fs::read(d.join("graph.png")).unwrap()[..4], b"\x89PNG");
    if let Ok(o) = std::process::Command::new("dot").args(["-Tsvg", d.join("graph.dot").to_str().unwrap()]).output() {
        assert!(o.status.success(), "dot -Tsvg: {}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("<svg"));
    } else {
        // CI installs Graphviz and asks for this check (.ci/run).
        assert!(std::env::var_os("OOI_REQUIRE_DOT").is_none(), "OOI_REQUIRE_DOT is set but Graphviz's dot is missing");
        eprintln!("Graphviz's dot is not installed: the DOT was read by layout-rs only");
    }
    let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "ooi", "--graph", "g.txt"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("must end in .dot, .svg or .png"), "{}", stderr(&o));
    let o = ooi(&["explain", out.to_str().unwrap(), "--agent", "ooi", "--graph", "g.dot", "--min-prob", "2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--min-prob 2: a probability in [0, 1]"), "{}", stderr(&o));
}
