//! Issue 13: shards, `ooi merge`, workers sharing one directory, and the
//! shipped Slurm array script on a real (one-node) Slurm.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod common;
use common::{ooi, run_files, write, SMALL};

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn assert_same_runs(a: &Path, b: &Path) {
    let (fa, fb) = (run_files(a), run_files(b));
    assert_eq!(fa, fb, "the same run files");
    for f in &fa {
        assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{} differs", f.display());
    }
}

/// `summary.json` without its timing field.
fn finals(out: &Path) -> Vec<(String, String, String)> {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["agents"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| (a["name"].to_string(), a["final_mean"].to_string(), a["final_std"].to_string()))
        .collect()
}

#[test]
fn two_shards_merged_are_the_single_machine_run() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let d = |n: &str| dir.path().join(n);
    let s = |p: PathBuf| p.to_str().unwrap().to_string();
    let o = ooi(&["run", &file, "-q", "--out", &s(d("full"))]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("trained 6,"), "{}", text(&o));
    for k in ["1", "2"] {
        let o = ooi(&["run", &file, "-q", "--shard", &format!("{k}/2"), "--jobs", k, "--out", &s(d(k))]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("trained 3,"), "{}", text(&o));
        let summary = std::fs::read_to_string(d(k).join("summary.json")).unwrap();
        assert!(summary.contains("\"partial\": \"3 of 6 runs\""), "{summary}");
        assert!(std::fs::read_to_string(d(k).join("plot.svg")).unwrap().contains("partial"));
    }
    // Shard 1 holds pairs 0, 2, 4 of (ooi 0, ooi 1, ooi 2, flat 0, flat 1, flat 2).
    assert!(d("1").join("runs/ooi/run-0.csv").exists() && !d("1").join("runs/ooi/run-1.csv").exists());
    let o = ooi(&["merge", &s(d("1")), &s(d("2")), "--out", &s(d("merged"))]);
    assert!(o.status.success(), "{}", text(&o));
    assert_same_runs(&d("full"), &d("merged"));
    assert_eq!(finals(&d("full")), finals(&d("merged")));
    let summary = std::fs::read_to_string(d("merged").join("summary.json")).unwrap();
    assert!(!summary.contains("partial"), "{summary}");
    assert_eq!(
        std::fs::read(d("full").join("curves.csv")).unwrap(),
        std::fs::read(d("merged").join("curves.csv")).unwrap()
    );

    // One shard alone: exit 2, naming the missing runs.
    let o = ooi(&["merge", &s(d("1")), "--out", &s(d("m2"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("3 run(s) missing from every directory: ooi/run-1, flat/run-0, flat/run-2"),
        "{}",
        text(&o)
    );
    // A run found twice that differs: exit 2, naming it.
    let csv = d("2").join("runs/ooi/run-1.csv");
    std::fs::create_dir_all(d("1").join("runs/ooi")).unwrap();
    let mut changed = std::fs::read_to_string(&csv).unwrap();
    changed.push_str("40,0,1\n");
    std::fs::write(d("1").join("runs/ooi/run-1.csv"), changed).unwrap();
    std::fs::copy(d("2").join("runs/ooi/run-1.json"), d("1").join("runs/ooi/run-1.json")).unwrap();
    let o = ooi(&["merge", &s(d("1")), &s(d("2")), "--out", &s(d("m3"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("ooi/run-1: the run CSV differs between"), "{}", text(&o));
    // Another experiment: refused.
    let other = write(dir.path(), "other.toml", &SMALL.replace("seed = 9", "seed = 10"));
    let o = ooi(&["run", &other, "-q", "--shard", "2/2", "--out", &s(d("other"))]);
    assert!(o.status.success(), "{}", text(&o));
    let o = ooi(&["merge", &s(d("2")), &s(d("other")), "--out", &s(d("m4"))]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("differs"), "{}", text(&o));
    // Bad --shard values are one line, exit 2.
    for bad in ["0/2", "3/2", "x"] {
        let o = ooi(&["run", &file, "-q", "--shard", bad, "--out", &s(d("bad"))]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("--shard"), "{}", text(&o));
    }
    let o = Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["run", &file, "-q", "--shard", "slurm", "--out", &s(d("bad"))])
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("SLURM_ARRAY_TASK_ID is not set"), "{}", text(&o));
}

/// The issue's case: two `ooi run --resume` on one directory (object
/// gathering, 4 runs). Each run is trained by exactly one of them.
#[test]
fn two_workers_on_one_directory_train_each_run_once() {
    let args = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ooi"));
        c.args(["run", "object-gathering", "--agents", "ooi", "--runs", "4", "--episodes", "1500", "--jobs", "1"]);
        c.args(["-q", "--resume", "--out", out.to_str().unwrap()]);
        c
    };
    let dir2 = tempfile::tempdir().unwrap();
    let out2 = dir2.path().join("shared");
    let spawn = |out: &Path| {
        args(out).stdout(std::process::Stdio::piped()).stderr(std::process::Stdio::piped()).spawn().unwrap()
    };
    let (a, b) = (spawn(&out2), spawn(&out2));
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success() && b.status.success(), "{}{}", text(&a), text(&b));
    let count = |o: &Output, what: &str| -> usize {
        let t = String::from_utf8_lossy(&o.stdout).into_owned();
        let line = t.lines().find(|l| l.starts_with("trained ")).unwrap_or_else(|| panic!("no counts in {t}"));
        let at = line.find(what).unwrap_or_else(|| panic!("{what} in {line}")) + what.len();
        line[at..].trim_start().split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()
    };
    let trained = count(&a, "trained") + count(&b, "trained");
    assert_eq!(trained, 4, "each run trained once:\n{}\n{}", text(&a), text(&b));
    for o in [&a, &b] {
        assert_eq!(
            count(o, "trained") + count(o, "found finished") + count(o, "left to other workers"),
            4,
            "{}",
            text(o)
        );
    }
    for k in 0..4 {
        assert!(out2.join(format!("runs/ooi/run-{k}.csv")).exists());
        assert!(!out2.join(format!("runs/ooi/run-{k}.claim")).exists(), "claim removed");
    }
    // And the same files as one worker alone.
    let alone = dir2.path().join("alone");
    let o = args(&alone).output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_same_runs(&alone, &out2);
}

/// The shipped array script on a real Slurm: `scripts/slurm/submit.sh
/// --wait` (an array of 2 shards, then the merge job after them), compared
/// with a local run. Needs a running cluster: `scripts/ci/slurm.sh` starts
/// one (`scripts/slurm/local-cluster.sh`) and runs this test; without one
/// it fails, saying so.
#[test]
#[ignore = "needs a Slurm cluster: run scripts/ci/slurm.sh"]
fn slurm_array_then_merge_is_the_local_run() {
    let sinfo = Command::new("sinfo").args(["-h", "-o", "%t"]).output();
    match &sinfo {
        Ok(o) if o.status.success() && String::from_utf8_lossy(&o.stdout).contains("idle") => {}
        Ok(o) => panic!(
            "Slurm is not usable here (sinfo: {}); start a cluster with scripts/slurm/local-cluster.sh start and export SLURM_CONF",
            text(o).trim()
        ),
        Err(e) => panic!("Slurm is not installed here (sinfo: {e}); apt-get install slurm-wlm munge, then scripts/slurm/local-cluster.sh start"),
    }
    // On the shared /tmp: the job runs on this machine, maybe as another cwd.
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("slurm");
    let submit = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm/submit.sh");
    let start = std::time::Instant::now();
    let o = Command::new(&submit)
        .args(["--wait", "2", &file, out.to_str().unwrap()])
        .env("OOI", env!("CARGO_BIN_EXE_ooi"))
        .env("SBATCH_ARGS", "--cpus-per-task=1")
        .output()
        .unwrap();
    let logs = || {
        let mut s = String::new();
        for f in std::fs::read_dir(&out).into_iter().flatten().flatten() {
            if f.file_name().to_string_lossy().starts_with("slurm-") {
                s += &format!("{}:\n{}\n", f.path().display(), std::fs::read_to_string(f.path()).unwrap_or_default());
            }
        }
        s
    };
    assert!(o.status.success(), "submit.sh failed: {}\n{}", text(&o), logs());
    eprintln!("Slurm array of 2 shards and merge: {:.1} s", start.elapsed().as_secs_f64());
    let local = dir.path().join("local");
    let l = ooi(&["run", &file, "-q", "--out", local.to_str().unwrap()]);
    assert!(l.status.success(), "{}", text(&l));
    assert_same_runs(&local, &out);
    assert_eq!(finals(&local), finals(&out));
    assert!(logs().contains("of shard 2/2"), "{}", logs());
}

/// A claim that cannot be read (here a directory in its place) stops the
/// worker with exit 2 naming the path and the OS error, instead of leaving
/// the run as taken by another worker (issue 34); the other runs it had
/// finished stay.
#[test]
fn a_claim_that_cannot_be_read_stops_the_worker() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "small.toml", SMALL);
    let out = dir.path().join("r");
    let run = |out: &Path| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ooi"));
        c.args(["run", &file, "--agents", "ooi", "--runs", "2", "--episodes", "5", "--jobs", "1", "-q", "--resume"]);
        c.args(["--out", out.to_str().unwrap()]).output().unwrap()
    };
    let o = run(&out);
    assert!(o.status.success(), "{}", text(&o));
    // Run 1 unfinished, and its claim unreadable.
    let csv = out.join("runs/ooi/run-1.csv");
    let finished = std::fs::read(&csv).unwrap();
    std::fs::remove_file(&csv).unwrap();
    let claim = out.join("runs/ooi/run-1.claim");
    std::fs::create_dir(&claim).unwrap();
    let o = run(&out);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(e.contains(&format!("{}: could not read the claim: Is a directory", claim.display())), "{e}");
    std::fs::remove_dir(&claim).unwrap();
    let o = run(&out);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read(&csv).unwrap(), finished, "trained again, the same");
}
