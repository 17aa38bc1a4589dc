//! What a trained agent does, as a record: [`Behaviour`] counts the
//! decisions of [`BEHAVIOUR_EPISODES`] episodes of its frozen policy, by
//! situation, with the labels to show them. The runner records one at the
//! end of every run (`runs/<agent>/run-<k>.behaviour.json`), where the
//! environment is at hand; `ooi explain` ([`crate::explain`]) reads it and
//! prints its tables ([`Behaviour::tables`]).

use crate::{Decision, Environment, LearnError, Learner, Rng};
use rand::SeedableRng;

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
        let row = |x: Option<usize>| x.map_or(0, |x| x + 1);
        let mut top = std::collections::BTreeMap::new();
        let mut steps = std::collections::BTreeMap::<_, (u64, u64)>::new();
        let mut rows = 1;
        for d in &log {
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
        let options = learner.options();
        Ok(Behaviour {
            format: BEHAVIOUR_FORMAT.into(),
            episodes: BEHAVIOUR_EPISODES,
            options: options.options().iter().map(|o| o.name.clone()).collect(),
            actions: (0..options.n_actions()).map(|a| env.action_label(a)).collect(),
            observations: (0..rows).map(|r| if r == 0 { "–".into() } else { env.observation_label(r - 1) }).collect(),
            top: top.into_iter().map(|((r, p, o), c)| (r, p, o, c)).collect(),
            steps: steps.into_iter().map(|((o, r, a), (c, e))| (o, r, a, c, e)).collect(),
        })
    }
}
