//! What the end-to-end tests share: the `ooi` binary, its output, files
//! written for a test, and a small experiment. Each test file takes what it
//! needs (`mod common;`), so the rest is unused there.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// Runs the `ooi` binary built for these tests.
pub fn ooi(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ooi")).args(args).output().expect("the ooi binary runs")
}

/// Its standard error.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// A TreeMaze experiment of 2 agents × 3 runs × 40 episodes (a second).
pub const SMALL: &str = r#"
name = "small"
runs = 3
episodes = 40
seed = 9

[environment]
kind = "treemaze"
corridor = 3
height = 2
max_steps = 60

[learner]
hidden = 16

[[agents]]
name = "ooi"
options = "treemaze-14"

[[agents]]
name = "flat"
options = "treemaze-8"
oois = "none"
"#;

/// Every file of every run that must be byte-identical wherever and however
/// it was trained: CSV, weights, behaviour (the metadata holds training
/// seconds), relative to `out`, sorted.
pub fn run_files(out: &Path) -> Vec<std::path::PathBuf> {
    let mut files = vec![];
    for agent in std::fs::read_dir(out.join("runs")).unwrap() {
        for f in std::fs::read_dir(agent.unwrap().path()).unwrap() {
            let p = f.unwrap().path();
            let name = p.file_name().unwrap().to_str().unwrap().to_string();
            if name.ends_with(".csv") || name.ends_with(".weights.json") || name.ends_with(".behaviour.json") {
                files.push(p.strip_prefix(out).unwrap().to_path_buf());
            }
        }
    }
    files.sort();
    files
}
