//! `ooi explain`: what a trained agent does, as tables a reader can check.
//!
//! For the top level: in each observation, after each previous option (or ∅
//! at the start), the option it most likely starts, with its probability.
//! For each option: in each observation, its most likely output (action,
//! then continue or end), with its probability. Only discrete environments
//! can be explained this way. Everything is rebuilt from the results
//! directory: the experiment file, the run's seed (which also redraws random
//! OOIs) and its saved weights.

use crate::experiment::results::{self, RunMeta, Weights, WEIGHTS_FORMAT};
use crate::experiment::Experiment;
use crate::options::Choice;
use crate::{Learner, Observation, Rng};
use rand::SeedableRng;
use std::fmt::Write;
use std::path::Path;

fn read<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The explanation of run `run` of `agent` in the results directory `dir`.
pub fn explain(dir: &Path, agent: &str, run: usize) -> Result<String, String> {
    let file = dir.join("experiment.toml");
    let text = std::fs::read_to_string(&file)
        .map_err(|e| format!("{}: {e} (is this a results directory of `ooi run`?)", file.display()))?;
    let exp = Experiment::parse(&text, &file.display().to_string()).map_err(|e| e.to_string())?;
    let a = exp.agents.iter().position(|x| x.name == agent).ok_or_else(|| {
        let names: Vec<&str> = exp.agents.iter().map(|x| x.name.as_str()).collect();
        format!("unknown agent `{agent}`; the experiment has: {}", names.join(", "))
    })?;
    let meta: RunMeta = read(&results::run_meta(dir, agent, run))?;
    let weights: Weights = read(&results::run_weights(dir, agent, run))?;
    if weights.format != WEIGHTS_FORMAT {
        return Err(format!("weights of format `{}`; this version reads `{WEIGHTS_FORMAT}`", weights.format));
    }
    // The same first draws as training: random OOIs come from the run's seed.
    let mut rng = Rng::seed_from_u64(meta.seed);
    let options = exp.agents[a].options.build(&mut rng);
    let env = exp.environment.build();
    let n_obs = env.n_observations().ok_or("only environments with discrete observations can be explained")?;
    let mut learner = Learner::new(options.clone(), env.n_features(), exp.learner, &mut rng);
    learner.load_weights(&weights.actor, &weights.critic)?;
    // Observation x as the environment shows it: its one-hot features.
    let observation = |x: usize| {
        let mut o = Observation { features: vec![0.0; env.n_features()], index: Some(x) };
        if env.n_features() == n_obs {
            o.features[x] = 1.0;
        } else {
            o.features[0] = x as f32;
        }
        o
    };
    let names: Vec<&str> = options.options().iter().map(|o| o.name.as_str()).collect();
    let mut p = vec![0.0; options.n_outputs()];
    let mut s = String::new();
    let _ = writeln!(s, "{} / {agent} / run {run} ({} episodes)", exp.name, meta.episodes);
    let _ = writeln!(s, "\ntop level: the option most likely started, by observation, after each previous option");
    let label_width = (0..n_obs).map(|x| env.observation_label(x).len()).max().unwrap_or(1).max(11);
    let _ = write!(s, "{:<label_width$}", "observation");
    let previous: Vec<Option<usize>> = std::iter::once(None).chain((0..names.len()).map(Some)).collect();
    for p in &previous {
        let _ = write!(s, " | after {:<9}", p.map_or("∅", |j| names[j]));
    }
    let _ = writeln!(s);
    for x in 0..n_obs {
        let _ = write!(s, "{:<label_width$}", env.observation_label(x));
        for &prev in &previous {
            let mut mask = vec![0.0; options.n_outputs()];
            if options.top_mask(Some(x), prev, &mut mask) == 0 {
                let _ = write!(s, " | {:<15}", "(none allowed)");
                continue;
            }
            learner.policy(&observation(x), None, prev, &mut p);
            let (k, &pk) = p.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("outputs");
            let name = match options.output(k).choice {
                Choice::Option(o) => names[o],
                Choice::Action(_) => "?",
            };
            let _ = write!(s, " | {:<9} {pk:.2}", name);
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(s, "\noptions: the most likely action, and the probability of ending after it, by observation");
    for (o, name) in names.iter().enumerate() {
        let _ = writeln!(s, "{name}:");
        for x in 0..n_obs {
            let mut mask = vec![0.0; options.n_outputs()];
            if options.option_mask(o, Some(x), &mut mask) == 0 {
                continue;
            }
            learner.policy(&observation(x), Some(o), None, &mut p);
            // P(action) sums its "continue" and "end" outputs.
            let half = p.len() / 2;
            let n_options = options.n_options();
            let (a, pa) = (0..options.n_actions())
                .map(|a| (a, p[n_options + a] + p[half + n_options + a]))
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .expect("actions");
            let end: f32 = p[half..].iter().sum();
            let _ = writeln!(
                s,
                "  {:<label_width$}  {:<22} P = {pa:.2}   then ends with P = {end:.2}",
                env.observation_label(x),
                env.action_label(a),
            );
        }
    }
    Ok(s)
}
