//! `ooi explain`: what a trained agent does, as tables a reader can check.
//!
//! Everything is rebuilt from the results directory: the experiment file,
//! the run's seed (which also redraws random OOIs), its saved weights, and
//! the agent's learner built by the runner's own
//! [`crate::experiment::new_learner`] ([`Trained`]), so that explaining
//! cannot drift from training.
//!
//! - **By policy**, for a memoryless (MLP) agent in a discrete environment:
//!   for the top level, in each observation after each previous option (or ∅
//!   at the start), the option it most likely starts and its probability;
//!   for each option, in each observation, its most likely action and the
//!   probability of ending after it.
//! - **By behaviour**, for a recurrent (LSTM) agent, whose choice depends on
//!   the whole history and not on (observation, previous option) alone, for
//!   a continuous environment, and for an environment kind this program does
//!   not know (a user's own, trained by their binary): [`BEHAVIOUR_EPISODES`]
//!   episodes of the trained, frozen policy, and the same tables give how
//!   often each choice was made in each situation met. `ooi run` records
//!   this [`Behaviour`] at the end of every run
//!   (`runs/<agent>/run-<k>.behaviour.json`), where the environment is at
//!   hand, so any reader of the directory can show it.
//! - **Arguments**, for an agent over parametric options (CACLA): the top
//!   level as above, then each parametric option's learned argument, the
//!   actor's mean μ(x), by observation: read from the actor in each
//!   observation where the option may start, for discrete observations
//!   (with how often the recorded behaviour started it there); otherwise
//!   as the behaviour record gathered it (mean, least and largest θ by the
//!   observation's coarse label).

pub use crate::experiment::behaviour::{Behaviour, BEHAVIOUR_EPISODES, BEHAVIOUR_FORMAT};
#[cfg(feature = "plots")]
pub mod draw;
mod error;
pub mod graph;
mod trained;

use error::read;
pub use error::ExplainError;
pub use graph::OptionGraph;
pub use trained::{Trained, MAX_MONTE_CARLO_STEPS};

use crate::experiment::results::{self, RunMeta};
use crate::options::Choice;
use crate::{Environment, Observation, TaskKinds};
use std::fmt::Write;
use std::path::Path;

/// The explanation of run `run` of `agent` in the results directory `dir`.
pub fn explain(dir: &Path, agent: &str, run: usize) -> Result<String, ExplainError> {
    explain_with(dir, agent, run, &TaskKinds::built_in())
}

/// [`explain`] for results of the environment kinds `kinds`.
pub fn explain_with(dir: &Path, agent: &str, run: usize, kinds: &TaskKinds) -> Result<String, ExplainError> {
    let mut t = match Trained::load(dir, agent, run, kinds) {
        Ok(t) => t,
        // A kind this program does not know (a user's own, trained by their
        // binary): what the run recorded can still be shown.
        Err(ExplainError::Experiment(e))
            if e.field == "environment"
                && e.message.starts_with("unknown kind")
                && results::run_behaviour(dir, agent, run).exists() =>
        {
            return recorded_only(dir, agent, run);
        }
        Err(e) => return Err(e),
    };
    let mut s = String::new();
    let _ = writeln!(s, "{} / {agent} / run {run} ({} episodes)", t.experiment.name, t.meta.episodes);
    let memoryless = t.memoryless();
    match t.env.n_observations() {
        Some(n_obs) if t.cacla.is_some() => {
            top_level_by_policy(&mut s, &mut t, n_obs);
            arguments_by_policy(&mut s, &mut t, n_obs)?;
        }
        Some(n_obs) if memoryless => by_policy(&mut s, &mut t, n_obs),
        _ => {
            let why = if memoryless {
                "the observations are continuous: shown by the coarse label the environment gives"
            } else if t.history().is_some() {
                "a policy over the last steps (`history`) depends on more than (observation, previous option)"
            } else {
                "a recurrent policy depends on the whole history, not on (observation, previous option) alone"
            };
            let behaviour = t.behaviour()?;
            let _ = writeln!(s, "\nby behaviour over {} episodes of the trained policy ({why})", behaviour.episodes);
            s.push_str(&behaviour.tables());
        }
    }
    Ok(s)
}

/// The explanation of a run whose environment kind this program does not
/// know: its recorded behaviour.
fn recorded_only(dir: &Path, agent: &str, run: usize) -> Result<String, ExplainError> {
    let meta: RunMeta = read(&results::run_meta(dir, agent, run))?;
    let behaviour: Behaviour = read(&results::run_behaviour(dir, agent, run))?;
    let text = std::fs::read_to_string(dir.join("experiment.toml")).unwrap_or_default();
    let name = toml::from_str::<toml::Table>(&text)
        .ok()
        .and_then(|t| t.get("name").and_then(|n| n.as_str().map(String::from)))
        .unwrap_or_default();
    Ok(format!(
        "{name} / {agent} / run {run} ({} episodes)\n\nby behaviour over {} episodes, as recorded by the run \
         (its environment kind is not built into this program)\n{}",
        meta.episodes,
        behaviour.episodes,
        behaviour.tables()
    ))
}

fn label_width(env: &dyn Environment, n_obs: usize) -> usize {
    (0..n_obs).map(|x| env.observation_label(x).chars().count()).max().unwrap_or(1).max(11)
}

fn by_policy(s: &mut String, t: &mut Trained, n_obs: usize) {
    top_level_by_policy(s, t, n_obs);
    options_by_policy(s, t, n_obs);
}

/// The top level's most likely option by observation and previous option.
fn top_level_by_policy(s: &mut String, t: &mut Trained, n_obs: usize) {
    let options = t.learner.options().clone();
    let observations: Vec<Observation> = (0..n_obs).map(|x| t.observation(x)).collect();
    let (env, learner) = (t.env.as_ref(), &mut t.learner);
    let names: Vec<&str> = options.options().iter().map(|o| o.name.as_str()).collect();
    let mut p = vec![0.0; options.n_outputs()];
    let _ = writeln!(s, "\ntop level: the option most likely started, by observation, after each previous option");
    let label_width = label_width(env, n_obs);
    let _ = write!(s, "{:<label_width$}", "observation");
    let previous: Vec<Option<usize>> = std::iter::once(None).chain((0..names.len()).map(Some)).collect();
    for p in &previous {
        let _ = write!(s, " | after {:<9}", p.map_or("∅", |j| names[j]));
    }
    let _ = writeln!(s);
    let mut mask = vec![0.0; options.n_outputs()];
    for (x, observation) in observations.iter().enumerate() {
        let _ = write!(s, "{:<label_width$}", env.observation_label(x));
        for &prev in &previous {
            if options.top_mask(Some(x), prev, &mut mask) == 0 {
                let _ = write!(s, " | {:<15}", "(none allowed)");
                continue;
            }
            learner.policy(observation, None, prev, &mut p);
            let (k, &pk) = p.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).expect("outputs");
            let name = match options.output(k).choice {
                Choice::Option(o) => names[o],
                Choice::Action(_) => "?",
            };
            let _ = write!(s, " | {:<9} {pk:.2}", name);
        }
        let _ = writeln!(s);
    }
}

/// Each option's most likely action and its probability of ending, by
/// observation.
fn options_by_policy(s: &mut String, t: &mut Trained, n_obs: usize) {
    let options = t.learner.options().clone();
    let observations: Vec<Observation> = (0..n_obs).map(|x| t.observation(x)).collect();
    let (env, learner) = (t.env.as_ref(), &mut t.learner);
    let names: Vec<&str> = options.options().iter().map(|o| o.name.as_str()).collect();
    let mut p = vec![0.0; options.n_outputs()];
    let label_width = label_width(env, n_obs);
    let mut mask = vec![0.0; options.n_outputs()];
    let _ = writeln!(s, "\noptions: the most likely action, and the probability of ending after it, by observation");
    for (o, name) in names.iter().enumerate() {
        let _ = writeln!(s, "{name}:");
        for (x, observation) in observations.iter().enumerate() {
            if options.option_mask(o, Some(x), &mut mask) == 0 {
                continue;
            }
            learner.policy(observation, Some(o), None, &mut p);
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
}

/// Each parametric option's learned argument, the actor's mean μ(x), in
/// every observation where the option may start (after some previous
/// option, or at the start), with how often the behaviour record started it
/// there.
fn arguments_by_policy(s: &mut String, t: &mut Trained, n_obs: usize) -> Result<(), ExplainError> {
    let behaviour = t.behaviour()?;
    let mut started = vec![vec![0u64; n_obs + 1]; behaviour.options.len()];
    for a in &behaviour.arguments {
        if let Some(n) = started.get_mut(a.option).and_then(|r| r.get_mut(a.row)) {
            *n += a.n;
        }
    }
    let observations: Vec<Observation> = (0..n_obs).map(|x| t.observation(x)).collect();
    let cacla = t.cacla.as_mut().expect("an agent over continuous options");
    let options = cacla.options().clone();
    let set = options.set();
    let n = set.n_options();
    let label_width = label_width(t.env.as_ref(), n_obs);
    let _ = writeln!(
        s,
        "\narguments: each parametric option's learned θ (the actor's mean), by observation where it may start \
         (n: times started in {} episodes of the recorded behaviour)",
        behaviour.episodes
    );
    let mut mask = vec![0.0; set.n_outputs()];
    for (o, option) in options.options().iter().enumerate() {
        if !option.is_parametric() {
            let _ = writeln!(s, "{}: no argument", option.name);
            continue;
        }
        let b = &option.argument;
        let _ = writeln!(s, "{}: θ from {} to {}", option.name, list(b.low()), list(b.high()));
        let mut theta = vec![0.0; b.dim()];
        for (x, observation) in observations.iter().enumerate() {
            let may_start = std::iter::once(None)
                .chain((0..n).map(Some))
                .any(|prev| set.top_mask(Some(x), prev, &mut mask) > 0 && mask[o] > 0.0);
            if !may_start {
                continue;
            }
            cacla.mean(observation, o, &mut theta);
            let _ = writeln!(
                s,
                "  {:<label_width$}  θ = {:<24} n = {}",
                t.env.observation_label(x),
                list(&theta),
                started[o][x + 1]
            );
        }
    }
    Ok(())
}

/// `[a, b]` with 3 decimals.
fn list(values: &[f32]) -> String {
    format!("[{}]", values.iter().map(|v| format!("{v:.3}")).collect::<Vec<_>>().join(", "))
}

impl Behaviour {
    /// The tables, as `ooi explain` prints them.
    pub fn tables(&self) -> String {
        let mut s = String::new();
        let n = self.options.len();
        let rows = self.observations.len();
        let width = self.observations.iter().map(|l| l.chars().count()).max().unwrap_or(1).max(11);
        // top[row][previous][option], steps[option][row][action], ends[option][row].
        let mut top = vec![vec![vec![0u64; n]; n + 1]; rows];
        let mut steps = vec![vec![vec![0u64; self.actions.len()]; rows]; n];
        let mut ends = vec![vec![0u64; rows]; n];
        for &(r, p, o, c) in &self.top {
            top[r][p][o] += c;
        }
        for &(o, r, a, c, e) in &self.steps {
            steps[o][r][a] += c;
            ends[o][r] += e;
        }
        let _ = writeln!(
            s,
            "\ntop level: the option started most often, by observation, after each previous option (its share of n)"
        );
        let _ = write!(s, "{:<width$}", "observation");
        for p in 0..=n {
            let _ = write!(s, " | after {:<16}", if p == 0 { "∅" } else { self.options[p - 1].as_str() });
        }
        let _ = writeln!(s);
        for (r, by_previous) in top.iter().enumerate() {
            if by_previous.iter().all(|c| c.iter().all(|&c| c == 0)) {
                continue;
            }
            let _ = write!(s, "{:<width$}", self.observations[r]);
            for counts in by_previous {
                match most(counts) {
                    Some((o, share, total)) => {
                        let _ = write!(s, " | {:<9} {share:.2} n={total:<5}", self.options[o]);
                    }
                    None => {
                        let _ = write!(s, " | {:<22}", "–");
                    }
                }
            }
            let _ = writeln!(s);
        }
        let _ = writeln!(
            s,
            "\noptions: the action taken most often, and how often the option ended after it, by observation"
        );
        for (o, name) in self.options.iter().enumerate() {
            let _ = writeln!(s, "{name}:");
            for r in 0..rows {
                let Some((a, share, total)) = most(&steps[o][r]) else { continue };
                let end = ends[o][r] as f64 / total as f64;
                let _ = writeln!(
                    s,
                    "  {:<width$}  {:<22} {share:.2}   then ended {end:.2}   (n = {total})",
                    self.observations[r], self.actions[a],
                );
            }
        }
        if !self.arguments.is_empty() {
            let _ = writeln!(
                s,
                "\narguments: the θ each parametric option started with (the actor's mean), by observation: mean, least, largest"
            );
            for (o, name) in self.options.iter().enumerate() {
                let rows: Vec<_> = self.arguments.iter().filter(|a| a.option == o).collect();
                if rows.is_empty() {
                    continue;
                }
                let _ = writeln!(s, "{name}:");
                for a in rows {
                    let label = self.observations.get(a.row).map_or("?", |l| l.as_str());
                    let _ = writeln!(
                        s,
                        "  {label:<width$}  θ = {:<24} least {:<16} largest {:<16} (n = {})",
                        list(&a.mean),
                        list(&a.min),
                        list(&a.max),
                        a.n
                    );
                }
            }
        }
        s
    }
}

/// The most frequent of `counts`: its index, its share and the total.
fn most(counts: &[u64]) -> Option<(usize, f64, u64)> {
    let total: u64 = counts.iter().sum();
    let (k, &c) = counts.iter().enumerate().max_by_key(|&(k, &c)| (c, std::cmp::Reverse(k)))?;
    (total > 0).then(|| (k, c as f64 / total as f64, total))
}
