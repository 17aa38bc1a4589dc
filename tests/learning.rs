//! Learning to the published levels on fixed seeds, with short budgets.

use ooi::env::EnvError;
use ooi::envs::{TreeMaze, TreeMazeConfig};
use ooi::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
use ooi::{option_sets, Environment, Learner, LearnerConfig, Observation, Rng, Step};
use rand::SeedableRng;

fn train(set: OptionSet, env: &mut dyn Environment, episodes: usize, seed: u64) -> Vec<f32> {
    let mut rng = Rng::seed_from_u64(seed);
    let mut learner = Learner::new(set, env.n_features(), LearnerConfig::default(), &mut rng);
    (0..episodes).map(|_| learner.run_episode(env, &mut rng).unwrap().ret).collect()
}

fn mean(xs: &[f32]) -> f32 {
    xs.iter().sum::<f32>() / xs.len() as f32
}

/// TreeMaze with 14 options and OOIs reaches the published 8.18 (optimum
/// 8.2); without OOIs it stays far below (published 0.79).
#[test]
fn treemaze_ooi_14_learns_the_optimum_and_no_ooi_does_not() {
    let config = TreeMazeConfig::default();
    let mut env = TreeMaze::new(config);
    let returns = train(option_sets::treemaze::fourteen(&config), &mut env, 12_000, 5);
    let last = mean(&returns[11_000..]);
    assert!(last >= 8.0, "ooi-14 reached {last}");
    let returns = train(option_sets::treemaze::fourteen(&config).without_oois(), &mut env, 12_000, 5);
    let last = mean(&returns[11_000..]);
    assert!(last <= 2.0, "no-ooi-14 reached {last}");
}

/// Emit letters A (0) or B (1) under a constant observation; each letter
/// that differs from the previous one earns +1 (the first always does), a
/// repeated letter ends the episode; truncated after 10 letters. The ABAB
/// task of the paper's Theorem 2: a memoryless policy over primitive actions
/// earns 2 on average at best, the optimum is 10.
struct Alternate {
    previous: Option<usize>,
    t: usize,
}

impl Environment for Alternate {
    fn name(&self) -> &'static str {
        "alternate"
    }
    fn n_features(&self) -> usize {
        1
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn n_observations(&self) -> Option<usize> {
        Some(1)
    }
    fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
        self.previous = None;
        self.t = 0;
        o.set_one_hot(0);
    }
    fn step(&mut self, a: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        self.t += 1;
        o.set_one_hot(0);
        if self.previous == Some(a) {
            return Ok(Step { reward: 0.0, terminated: true, truncated: false });
        }
        self.previous = Some(a);
        Ok(Step { reward: 1.0, terminated: false, truncated: self.t >= 10 })
    }
}

/// Two options whose policies and terminations are both learned, each of
/// which may only follow the other (OOIs): they must learn to emit different
/// letters and to end after every letter, since an option that goes on
/// repeats its letter (its policy is memoryless and the observation
/// constant). Nothing tells them which letter is whose.
#[test]
fn learned_option_policies_and_terminations_solve_abab() {
    let learned = |name: &str| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Learned { allowed: vec![true; 2] },
        termination: Termination::Learned,
    };
    let init = vec![InitiationSet::after(2, &[1]), InitiationSet::after(2, &[0])];
    let set = OptionSet::new(2, vec![learned("ω1"), learned("ω2")], init).unwrap();
    let mut env = Alternate { previous: None, t: 0 };
    let returns = train(set.clone(), &mut env, 10_000, 1);
    let last = mean(&returns[9_000..]);
    assert!(last >= 9.5, "with OOIs: {last} of 10");
    // The same options without OOIs cannot represent the alternation.
    let returns = train(set.without_oois(), &mut env, 4_000, 1);
    let last = mean(&returns[3_500..]);
    assert!(last < 5.0, "without OOIs: {last} of 10");
}
