//! What a trained agent does, as a record: [`Behaviour`] counts the
//! decisions of [`BEHAVIOUR_EPISODES`] episodes of its frozen policy, by
//! situation, with the labels to show them. The runner records one at the
//! end of every run (`runs/<agent>/run-<k>.behaviour.json`), where the
//! environment is at hand; `ooi explain` ([`crate::explain`]) reads it and
//! prints its tables ([`Behaviour::tables`]).

use crate::action::ContinuousEnvironment;
use crate::agent::Cacla;
use crate::{Decision, Environment, LearnError, Learner, Observation, Rng};
use rand::SeedableRng;
use std::collections::BTreeMap;

/// Episodes replayed to explain an agent by its behaviour.
pub const BEHAVIOUR_EPISODES: usize = 200;

/// What a trained agent did over [`BEHAVIOUR_EPISODES`] episodes of its
/// frozen policy: counts by situation, with the labels to show them.
///
/// Observation rows are `observation index + 1`, and row 0 holds
/// observations without an index.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Behaviour {
    /// `"ooi-behaviour-1"`.
    pub format: String,
    /// Episodes replayed.
    pub episodes: usize,
    /// The options' names.
    pub options: Vec<String>,
    /// The actions' labels.
    pub actions: Vec<String>,
    /// `observations[row]`: the label of an observation row.
    pub observations: Vec<String>,
    /// (row, previous option + 1 or 0 for ∅, option started, count).
    pub top: Vec<(usize, usize, usize, u64)>,
    /// (option, row, action, count, of which then ended).
    pub steps: Vec<(usize, usize, usize, u64, u64)>,
    /// The arguments parametric options started with (agents over
    /// continuous actions; absent otherwise), by observation row.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub arguments: Vec<ArgumentRow>,
}

/// The arguments θ one parametric option started with in one observation
/// row, over a [`Behaviour`]'s episodes: the actor's mean μ(x) there (one
/// value for a discrete observation; a spread where the row gathers
/// observations of other features).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ArgumentRow {
    /// The observation row.
    pub row: usize,
    /// The option.
    pub option: usize,
    /// Times it started there.
    pub n: u64,
    /// The mean θ, per dimension.
    pub mean: Vec<f32>,
    /// The least θ, per dimension.
    pub min: Vec<f32>,
    /// The largest θ, per dimension.
    pub max: Vec<f32>,
}

/// The format tag of [`Behaviour`] files.
pub const BEHAVIOUR_FORMAT: &str = "ooi-behaviour-1";

impl Behaviour {
    /// Replays [`BEHAVIOUR_EPISODES`] episodes of `learner`'s frozen policy
    /// on `env` from `seed` (the run's own), and counts its decisions.
    pub fn record(learner: &Learner, env: &mut dyn Environment, seed: u64) -> Result<Behaviour, LearnError> {
        // The replay's own stream, apart from training's.
        let mut rng = Rng::seed_from_u64(seed ^ 0x0065_7870_6c61_696e);
        let mut frozen = learner.frozen();
        frozen.log_decisions(true);
        for _ in 0..BEHAVIOUR_EPISODES {
            frozen.run_episode(env, &mut rng)?;
        }
        let log = frozen.take_decision_log();
        let actions = (0..learner.options().n_actions()).map(|a| env.action_label(a)).collect();
        Ok(Behaviour::of_log(&log, learner.options(), actions, env, 1, vec![]))
    }

    /// [`Behaviour::record`] for CACLA over continuous options, on its
    /// continuous environment `env` (`labels` labels the observations: the
    /// task's [`crate::task::Task::environment`]): the top level sampled from
    /// its policy, each parametric option's argument the actor's mean μ(x),
    /// recorded by observation row ([`Behaviour::arguments`]). An option's
    /// steps are counted under the one action `controller`.
    pub fn record_continuous(
        cacla: &Cacla,
        env: &mut dyn ContinuousEnvironment,
        labels: &dyn Environment,
        seed: u64,
    ) -> Result<Behaviour, LearnError> {
        let mut rng = Rng::seed_from_u64(seed ^ 0x0065_7870_6c61_696e);
        let mut frozen = cacla.frozen();
        let mut hierarchy = frozen.learner().hierarchy().clone();
        hierarchy.log_decisions(true);
        let mut obs = Observation { features: vec![0.0; env.n_features()], index: None };
        let mut action = vec![0.0; env.action_bounds().dim()];
        // (row, option) → (n, Σθ, min, max).
        let mut thetas = BTreeMap::<(usize, usize), (u64, Vec<f64>, Vec<f32>, Vec<f32>)>::new();
        let mut rows = 1;
        for e in 0..BEHAVIOUR_EPISODES {
            hierarchy.start_episode(e);
            env.reset(&mut rng, &mut obs);
            loop {
                let r = row(obs.index);
                frozen.act(&mut hierarchy, &obs, false, &mut action, &mut rng)?;
                if let Some((option, theta)) = frozen.started() {
                    rows = rows.max(r + 1);
                    let d = theta.len();
                    let (n, sum, min, max) = thetas
                        .entry((r, option))
                        .or_insert_with(|| (0, vec![0.0; d], vec![f32::INFINITY; d], vec![f32::NEG_INFINITY; d]));
                    *n += 1;
                    for (i, &t) in theta.iter().enumerate() {
                        sum[i] += t as f64;
                        min[i] = min[i].min(t);
                        max[i] = max[i].max(t);
                    }
                }
                if env.step(&action, &mut rng, &mut obs)?.done() {
                    break;
                }
            }
        }
        let arguments = thetas
            .into_iter()
            .map(|((row, option), (n, sum, min, max))| ArgumentRow {
                row,
                option,
                n,
                mean: sum.iter().map(|s| (s / n as f64) as f32).collect(),
                min,
                max,
            })
            .collect();
        let log = hierarchy.take_decision_log();
        Ok(Behaviour::of_log(&log, frozen.learner().options(), vec!["controller".into()], labels, rows, arguments))
    }

    /// The record of the decisions `log` of a replay, over `options`, with
    /// the observations' labels from `labels` (at least `rows` rows).
    fn of_log(
        log: &[Decision],
        options: &crate::OptionSet,
        actions: Vec<String>,
        labels: &dyn Environment,
        rows: usize,
        arguments: Vec<ArgumentRow>,
    ) -> Behaviour {
        let mut top = BTreeMap::new();
        let mut steps = BTreeMap::<_, (u64, u64)>::new();
        let mut rows = rows;
        for d in log {
            match *d {
                Decision::Top { observation, previous, option } => {
                    *top.entry((row(observation), previous.map_or(0, |p| p + 1), option)).or_insert(0) += 1;
                    rows = rows.max(row(observation) + 1);
                }
                Decision::Step { option, observation, action, end } => {
                    let c = steps.entry((option, row(observation), action)).or_default();
                    c.0 += 1;
                    c.1 += end as u64;
                    rows = rows.max(row(observation) + 1);
                }
            }
        }
        Behaviour {
            format: BEHAVIOUR_FORMAT.into(),
            episodes: BEHAVIOUR_EPISODES,
            options: options.options().iter().map(|o| o.name.clone()).collect(),
            actions,
            observations: (0..rows)
                .map(|r| if r == 0 { "–".into() } else { labels.observation_label(r - 1) })
                .collect(),
            top: top.into_iter().map(|((r, p, o), c)| (r, p, o, c)).collect(),
            steps: steps.into_iter().map(|((o, r, a), (c, e))| (o, r, a, c, e)).collect(),
            arguments,
        }
    }
}

/// An observation's row: its index + 1, or 0 without one.
fn row(x: Option<usize>) -> usize {
    x.map_or(0, |x| x + 1)
}
