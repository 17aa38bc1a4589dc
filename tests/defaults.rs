//! The learner's defaults learn a user's problem (issue 22, §3).
//!
//! The case: POPGym's RepeatFirst, written out here. A card's suit is shown
//! at the first step; then, for 50 steps, the agent must name it (+1/50 when
//! right, −1/50 when wrong), seeing nothing. Four one-step options `say-k`
//! (action k, then end) with OOIs that let `say-k` follow only itself: an
//! exact solution, one decision to learn (the first). Every later top-level
//! decision has one option left. Under the published code's quirks (the
//! batch-wide normalisation, those lone decisions sampled and trained) the
//! learner stayed at the random level (−0.5); the defaults learn it.

use ooi::env::EnvError;
use ooi::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
use ooi::{Environment, Learner, LearnerConfig, Observation, Rng, Step};
use rand::{Rng as _, SeedableRng};

const SAYS: usize = 50;

/// Observations 0–3: the suit, at the first step; 4: nothing.
struct RepeatFirst {
    suit: usize,
    t: usize,
}

impl Environment for RepeatFirst {
    fn name(&self) -> &'static str {
        "repeat-first"
    }
    fn n_features(&self) -> usize {
        5
    }
    fn n_actions(&self) -> usize {
        4
    }
    fn n_observations(&self) -> Option<usize> {
        Some(5)
    }
    fn reset(&mut self, rng: &mut Rng, o: &mut Observation) {
        self.suit = rng.random_range(0..4);
        self.t = 0;
        o.set_one_hot(self.suit);
    }
    fn step(&mut self, action: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        self.t += 1;
        o.set_one_hot(4);
        let reward = if action == self.suit { 1.0 } else { -1.0 } / SAYS as f32;
        Ok(Step { reward, terminated: self.t == SAYS, truncated: false })
    }
}

/// `say-k` says k once; after it, only `say-k` may start.
fn says() -> OptionSet {
    let options = (0..4)
        .map(|k| OptionDef {
            name: format!("say-{k}"),
            policy: OptionPolicy::Fixed(vec![k; 5]),
            termination: Termination::Always,
        })
        .collect();
    let initiation = (0..4).map(|k| InitiationSet::after(4, &[k])).collect();
    OptionSet::new(4, options, initiation).unwrap()
}

/// Mean return of the last 200 of `episodes` episodes.
fn final_level(config: LearnerConfig, episodes: usize, seed: u64) -> f32 {
    let mut rng = Rng::seed_from_u64(seed);
    let mut env = RepeatFirst { suit: 0, t: 0 };
    let mut learner = Learner::new(says(), 5, config, &mut rng);
    let returns: Vec<f32> = (0..episodes).map(|_| learner.run_episode(&mut env, &mut rng).unwrap().ret).collect();
    returns[episodes - 200..].iter().sum::<f32>() / 200.0
}

/// Measured (last 200 episodes, seeds 1–4): 0.36–0.56 after 2,000
/// episodes, 0.89–0.95 after 4,000, 0.96–0.99 after 8,000; the random level
/// is −0.5.
#[test]
fn the_defaults_learn_repeat_first() {
    for seed in [1, 2, 3] {
        let level = final_level(LearnerConfig::default(), 4000, seed);
        assert!(level > 0.85, "seed {seed}: the defaults reached {level}, of the optimum 1");
    }
}

/// What the defaults fix, measured on the same task: the published pair
/// stays near the random level −0.5.
#[test]
fn the_published_quirks_do_not_learn_repeat_first() {
    use ooi::agent::{Normalisation, SingleOption};
    let published =
        LearnerConfig { normalisation: Normalisation::Batch, single_option: SingleOption::Train, ..Default::default() };
    let level = final_level(published, 3000, 1);
    assert!(level < 0.0, "the published quirks reached {level}");
}

/// PPO's defaults learn it too. Measured (seeds 1–4): 0.84–0.94 after
/// 2,000 episodes, 0.85–0.93 after 4,000, 0.89–0.95 after 8,000.
#[test]
fn ppo_learns_repeat_first() {
    let ppo = LearnerConfig { algorithm: ooi::agent::Algorithm::Ppo, ..Default::default() };
    for seed in [1, 2] {
        let level = final_level(ppo, 2000, seed);
        assert!(level > 0.75, "seed {seed}: PPO reached {level}");
    }
}
