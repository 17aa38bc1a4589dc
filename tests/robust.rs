//! Issue 13: inputs that can no longer crash the process. Sizes bounded at
//! validation, the loader over a generated corpus, a diverging run reported
//! while the others finish, `kill -9` then `--resume`, and a full disk.

use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{ooi, run_files, stderr, write};

const HEAD: &str = "name = \"t\"\nruns = 1\nepisodes = 5\n";

/// Each aborted with `memory allocation of … bytes failed` and status 134
/// before (the issue's four, then the other sizes of that kind): now one
/// line, exit 2, naming the field and the limit.
#[test]
fn oversized_inputs_exit_2_naming_the_field_and_the_limit() {
    let tm = "[environment]\nkind = \"treemaze\"\n";
    let agent = "[[agents]]\nname = \"a\"\noptions = \"treemaze-4\"\n";
    let cases: Vec<(String, &str, &str)> = vec![
        (format!("{HEAD}{tm}[learner]\nhidden = 100000000000\n{agent}"), "hidden", "10000"),
        (format!("{HEAD}{tm}{agent}network = \"lstm\"\nlstm_units = 100000000\n"), "lstm_units", "1000"),
        (format!("{HEAD}[environment]\nkind = \"treemaze\"\ncorridor = 100000000000\n{agent}"), "corridor", "1000"),
        (
            format!("{HEAD}[environment]\nkind = \"pomdp\"\nfile = \"tiger\"\nmax_steps = 100000000000000\n[[agents]]\nname = \"a\"\noptions = \"random-2\"\n"),
            "max_steps",
            "1000000",
        ),
        (format!("{HEAD}{tm}[learner]\nlstm_window = 100000000000\n{agent}"), "lstm_window", "10000"),
        (format!("{HEAD}{tm}[learner]\nupdate_every = 100000000000\n{agent}"), "update_every", "100000"),
        (format!("{HEAD}{tm}[learner]\ncritic_batch = 100000000000\n{agent}"), "critic_batch", "1000000"),
        (format!("name = \"t\"\nruns = 100000000000\nepisodes = 5\n{tm}{agent}"), "runs", "100000"),
        (format!("name = \"t\"\nruns = 1\nepisodes = 100000000000\n{tm}{agent}"), "episodes", "10000000,"),
        (format!("{HEAD}{tm}{agent}episodes = 100000000000\n"), "episodes", "10000000,"),
        (format!("{HEAD}{tm}[[agents]]\nname = \"a\"\noptions = \"random-100000000000\"\n"), "options", "1000"),
        (format!("{HEAD}[environment]\nkind = \"treemaze\"\ncorridor = 1000\nheight = 16\n{agent}"), "corridor", "16777216"),
        (
            format!("{HEAD}[environment]\nkind = \"treemaze\"\ncorridor = 1000\n[learner]\nhidden = 10000\n{agent}"),
            "options",
            "33554432",
        ),
        (format!("{HEAD}[environment]\nkind = \"object-gathering\"\nmax_steps = 100000000000\n[[agents]]\nname = \"a\"\noptions = \"object-gathering-12\"\n"), "max_steps", "1000000"),
        (format!("{HEAD}[environment]\nkind = \"khepera\"\nmax_steps = 100000000000\n[[agents]]\nname = \"a\"\noptions = \"khepera-12\"\n"), "max_steps", "1000000"),
        (format!("{HEAD}[environment]\nkind = \"pomdp\"\nfile = \"/dev/zero\"\nmax_steps = 10\n[[agents]]\nname = \"a\"\noptions = \"random-2\"\n"), "file", "regular file"),
        // Learned OOIs (issue 31): out of range, and beside what cannot take them.
        (format!("{HEAD}{tm}[[agents]]\nname = \"a\"\noptions = \"learned-100000000000\"\n"), "agents[0].options", "2 to 1000"),
        (format!("{HEAD}{tm}[[agents]]\nname = \"a\"\noptions = \"learned-4\"\noois = \"none\"\n"), "agents[0].oois", "learns its OOIs"),
        (format!("{HEAD}{tm}{agent}oois = \"learned\"\n[agents.after]\n\"000\" = [\"010\"]\n"), "agents[0].after", "oois = \"learned\""),
        (format!("{HEAD}[environment]\nkind = \"object-gathering\"\n[[agents]]\nname = \"a\"\noptions = \"object-gathering-12\"\noois = \"learned\"\ntop_level = \"expert\"\n"), "agents[0].top_level", "designed OOIs"),
        (format!("{HEAD}[environment]\nkind = \"dial\"\n[[agents]]\nname = \"a\"\noptions = \"dial-4\"\noois = \"learned\"\n"), "agents[0].oois", "discrete actions"),
    ];
    let dir = tempfile::tempdir().unwrap();
    for (i, (text, field, limit)) in cases.iter().enumerate() {
        let file = write(dir.path(), &format!("case-{i}.toml"), text);
        let o = ooi(&["run", &file, "-q", "--out", dir.path().join(format!("out-{i}")).to_str().unwrap()]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "case {i} ({field}): {e}");
        assert_eq!(e.trim_end().lines().count(), 1, "case {i}: one line: {e}");
        assert!(e.contains(field) && e.contains(limit), "case {i}: names {field} and {limit}: {e}");
        assert!(!e.contains("panicked") && !e.contains("memory allocation"), "{e}");
    }
    // The command line's overrides too.
    let file = write(dir.path(), "ok.toml", &format!("{HEAD}{tm}{agent}"));
    let o = ooi(&["run", &file, "-q", "--episodes", "100000000000", "--out", dir.path().join("x").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--episodes must be at most 10000000,"), "{}", stderr(&o));
}

/// A small deterministic mutator over the fuzz seeds: the loader (parse,
/// validate, build the environment, option sets and learners) must return
/// for every file. `OOI_LOADER_CORPUS=1000000` runs the long version.
#[test]
fn generated_experiment_files_never_crash_the_loader() {
    let n: usize = std::env::var("OOI_LOADER_CORPUS").ok().and_then(|v| v.parse().ok()).unwrap_or(3000);
    let seeds_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/experiment_loader");
    let mut seeds: Vec<String> =
        std::fs::read_dir(&seeds_dir).unwrap().map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap()).collect();
    seeds.sort();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(13);
    let (mut valid, mut built) = (0usize, 0usize);
    let start = std::time::Instant::now();
    for i in 0..n {
        let text = mutate(&seeds[rng.random_range(0..seeds.len())], &mut rng);
        let outcome = std::panic::catch_unwind(|| load_and_build(&text));
        match outcome {
            Ok(Some(agents)) => {
                valid += 1;
                built += agents;
            }
            Ok(None) => {}
            Err(_) => panic!("input {i} panicked the loader:\n{text}"),
        }
    }
    eprintln!("{n} generated files: {valid} valid, {built} learners built, {:.1} s", start.elapsed().as_secs_f64());
    assert!(valid > n / 20, "the mutator should keep some files valid ({valid} of {n})");
}

fn load_and_build(text: &str) -> Option<usize> {
    let exp = ooi::Experiment::parse(text, "gen.toml").ok()?;
    let env = exp.task.environment();
    for a in 0..exp.agents.len() {
        let (learner, _) = ooi::experiment::new_learner(&exp, a, env.as_ref(), 1);
        assert!(learner.actor_params().iter().all(|p| p.is_finite()));
    }
    Some(exp.agents.len())
}

const EXTREMES: [&str; 16] = [
    "0",
    "1",
    "-1",
    "2",
    "1000",
    "4294967296",
    "100000000000",
    "100000000000000",
    "18446744073709551615",
    "9223372036854775807",
    "1e30",
    "nan",
    "inf",
    "-0.0",
    "1e-300",
    "\"\"",
];

const KEYS: [&str; 22] = [
    "hidden",
    "lstm_units",
    "lstm_window",
    "update_every",
    "critic_epochs",
    "critic_batch",
    "learning_rate",
    "gamma",
    "corridor",
    "height",
    "max_steps",
    "runs",
    "episodes",
    "seed",
    "start_length",
    "observation_noise",
    "motion_noise",
    "collision_reward",
    "network = \"lstm\" #",
    "lstm_input = \"window\" #",
    "options = \"random-",
    "fixed_steps = \"skip\" #",
];

fn mutate(seed: &str, rng: &mut impl Rng) -> String {
    let mut lines: Vec<String> = seed.lines().map(String::from).collect();
    for _ in 0..rng.random_range(1..=4) {
        if lines.is_empty() {
            break;
        }
        let at = rng.random_range(0..lines.len());
        match rng.random_range(0..6) {
            // A number replaced by an extreme one.
            0 | 1 => {
                let line = &lines[at];
                let digits: Vec<usize> =
                    line.char_indices().filter(|(_, c)| c.is_ascii_digit()).map(|(i, _)| i).collect();
                if let Some(&d) = digits.get(rng.random_range(0..digits.len().max(1))) {
                    let end = line[d..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e'))
                        .map_or(line.len(), |e| d + e);
                    let x = EXTREMES[rng.random_range(0..EXTREMES.len())];
                    lines[at] = format!("{}{x}{}", &line[..d], &line[end..]);
                }
            }
            // A size key inserted with an extreme value.
            2 => {
                let key = KEYS[rng.random_range(0..KEYS.len())];
                let x = EXTREMES[rng.random_range(0..EXTREMES.len())];
                let line = if key.ends_with("random-") {
                    format!("{key}{x}\"")
                } else if key.ends_with('#') {
                    key.to_string()
                } else {
                    format!("{key} = {x}")
                };
                lines.insert(at, line);
            }
            3 => {
                lines.remove(at);
            }
            4 => {
                let l = lines[at].clone();
                lines.insert(rng.random_range(0..lines.len()), l);
            }
            _ => {
                let b = rng.random_range(0..lines.len());
                lines.swap(at, b);
            }
        }
    }
    lines.join("\n")
}

/// A learning rate so large that every run of the LSTM agent goes
/// non-finite in its first update (the critic's ten epochs of Adam steps of
/// 1e38 overflow), while the expert, which learns nothing, finishes.
const DIVERGING: &str = r#"
name = "div"
runs = 2
episodes = 60
seed = 1
[environment]
kind = "object-gathering"
[learner]
learning_rate = 1e38
[[agents]]
name = "expert"
options = "object-gathering-12"
top_level = "expert"
[[agents]]
name = "lstm"
options = "object-gathering-12"
oois = "none"
network = "lstm"
lstm_units = 4
"#;

#[test]
fn a_diverging_run_is_reported_and_the_others_finish() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "div.toml", DIVERGING);
    let out = dir.path().join("r");
    let o = ooi(&["run", &file, "-q", "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("2 run(s) stopped")
            && e.contains("agent `lstm`, run 0, episode 0: the value network is not finite")
            && e.contains("agent `lstm`, run 1, episode 0: the value network is not finite"),
        "{e}"
    );
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("trained 4,"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["failed"],
        serde_json::json!([
            {"agent": "lstm", "run": 0, "episode": 0, "what": "the value network"},
            {"agent": "lstm", "run": 1, "episode": 0, "what": "the value network"}
        ])
    );
    assert_eq!(summary["partial"], "2 of 4 runs");
    for k in 0..2 {
        assert!(out.join(format!("runs/expert/run-{k}.csv")).exists(), "expert {k}");
        assert!(!out.join(format!("runs/lstm/run-{k}.csv")).exists());
        assert!(out.join(format!("runs/lstm/run-{k}.failed.json")).exists());
    }
    assert!(summary["agents"][0]["final_mean"].as_f64().unwrap().is_finite());
    // Resumed: nothing is trained again (a failed run would fail again), and
    // the status still says that a run failed.
    let o = ooi(&["run", &file, "-q", "--resume", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("trained 0, found finished 4"));
}

/// Files that must not change when a run is interrupted and resumed.
fn result_files(out: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<(PathBuf, Vec<u8>)> =
        run_files(out).into_iter().map(|p| (p.clone(), std::fs::read(out.join(p)).unwrap())).collect();
    files.push(("curves.csv".into(), std::fs::read(out.join("curves.csv")).unwrap()));
    // The summary without its timing field.
    let mut s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for a in s["agents"].as_array_mut().unwrap() {
        a["episodes_per_second"] = serde_json::Value::Null;
    }
    files.push(("summary.json".into(), s.to_string().into_bytes()));
    files.sort();
    files
}

#[test]
fn kill_9_at_any_point_then_resume_gives_the_uninterrupted_results() {
    let dir = tempfile::tempdir().unwrap();
    let args = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ooi"));
        c.args(["run", "object-gathering", "--agents", "ooi,no-ooi", "--runs", "2", "--episodes", "6000"]);
        c.args(["--jobs", "1", "-q", "--resume", "--out", out.to_str().unwrap()]);
        c.stdout(std::process::Stdio::null()).stderr(std::process::Stdio::null());
        c
    };
    let reference = dir.path().join("reference");
    assert!(args(&reference).status().unwrap().success());
    let out = dir.path().join("killed");
    let csvs = |out: &Path| {
        ["ooi", "no-ooi"]
            .iter()
            .flat_map(|a| (0..2).map(move |k| (a, k)))
            .filter(|(a, k)| out.join(format!("runs/{a}/run-{k}.csv")).exists())
            .count()
    };
    // Kill points: early (20 ms in), mid-run (once the first run landed),
    // and once every run landed (while the summary and plots are written).
    let mut hits = vec![];
    for (what, csvs_before_kill) in [("early", 0usize), ("mid-run", 1), ("summary", 4)] {
        let mut child = args(&out).spawn().unwrap();
        let start = std::time::Instant::now();
        loop {
            let ready = match csvs_before_kill {
                0 => start.elapsed() > std::time::Duration::from_millis(20),
                n => csvs(&out) >= n,
            };
            if ready || child.try_wait().unwrap().is_some() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
        // SIGKILL, as kill -9.
        let _ = child.kill();
        let status = child.wait().unwrap();
        hits.push(format!(
            "{what}: killed={} with {} runs and summary {}",
            status.code().is_none(),
            csvs(&out),
            if out.join("summary.json").exists() { "present" } else { "absent" }
        ));
    }
    eprintln!("{}", hits.join("; "));
    assert!(args(&out).status().unwrap().success(), "resumed run fails");
    let (a, b) = (result_files(&reference), result_files(&out));
    assert_eq!(a.len(), b.len());
    for ((pa, x), (pb, y)) in a.iter().zip(&b) {
        assert_eq!(pa, pb);
        assert!(x == y, "{} differs after kill -9 and --resume ({})", pa.display(), hits.join("; "));
    }
    let left: Vec<_> = walk(&out).into_iter().filter(|p| p.to_string_lossy().ends_with(".claim")).collect();
    assert!(left.is_empty(), "claims left: {left:?}");
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut all = vec![];
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            all.extend(walk(&p));
        } else {
            all.push(p);
        }
    }
    all
}

/// On a 300 KB tmpfs the run stops with one line that names the full disk
/// once, exit 2, and keeps the runs that finished. Needs `mount` (root):
/// skipped with a printed reason where it is not permitted.
#[test]
fn a_full_disk_is_one_line_exit_2_and_keeps_finished_runs() {
    let dir = tempfile::tempdir().unwrap();
    let mnt = dir.path().join("tmpfs");
    std::fs::create_dir(&mnt).unwrap();
    let m = Command::new("mount").args(["-t", "tmpfs", "-o", "size=300k", "tmpfs", mnt.to_str().unwrap()]).output();
    match m {
        Ok(o) if o.status.success() => {}
        Ok(o) => {
            eprintln!("SKIPPED a_full_disk…: cannot mount a tmpfs here: {}", stderr(&o).trim());
            return;
        }
        Err(e) => {
            eprintln!("SKIPPED a_full_disk…: no mount command: {e}");
            return;
        }
    }
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    let out = mnt.join("r");
    let o =
        ooi(&["run", "treemaze", "--agents", "ooi-14", "--runs", "8", "--episodes", "300", "-j", "1", "-q", "--out"]
            .iter()
            .copied()
            .chain([out.to_str().unwrap()])
            .collect::<Vec<_>>());
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert_eq!(e.matches("No space left on device").count(), 1, "said once: {e}");
    let finished: Vec<_> = walk(&out).into_iter().filter(|p| p.extension().is_some_and(|x| x == "csv")).collect();
    assert!(!finished.is_empty(), "finished runs kept: {e}");
    for csv in finished {
        assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 301, "{} complete", csv.display());
    }
}
