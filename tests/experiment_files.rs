//! Every experiment file shipped in `experiments/` (the built-ins and the
//! comparisons under `experiments/lstm/`) loads, with no warning.

use std::path::{Path, PathBuf};

fn toml_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            toml_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "toml") {
            out.push(path);
        }
    }
}

#[test]
fn every_shipped_experiment_file_loads_without_warnings() {
    let mut files = vec![];
    toml_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments"), &mut files);
    assert!(files.len() >= 8, "found {files:?}");
    for f in &files {
        let exp =
            ooi::experiment::Experiment::load(f.to_str().unwrap()).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(exp.warnings.is_empty(), "{}: {:?}", f.display(), exp.warnings);
        assert!(!exp.agents.is_empty(), "{}", f.display());
    }
}
