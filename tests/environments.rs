//! The environment checker (`ooi::env::check`, as Gymnasium's) over every
//! kind of environment the crate has, and against environments broken on
//! purpose, so that each of its checks is seen to fail when it should.

use ooi::env::{check, EnvError};
use ooi::envs::object_gathering::Fill;
use ooi::envs::{
    DuplicatedInput, DuplicatedInputConfig, Khepera, KheperaConfig, ObjectGathering, ObjectGatheringConfig, TreeMaze,
    TreeMazeConfig,
};
use ooi::pomdp::PomdpEnv;
use ooi::{Environment, Observation, Rng, Step};
use rand::Rng as _;
use std::sync::Arc;

fn passes(env: &mut dyn Environment) {
    let report = check(env, 7).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.episodes, ooi::env::CHECK_EPISODES);
    assert!(report.steps >= report.episodes, "{report:?}");
}

#[test]
fn treemaze_passes_the_checker() {
    passes(&mut TreeMaze::new(TreeMazeConfig::default()));
    passes(&mut TreeMaze::new(TreeMazeConfig { corridor: 2, height: 4, max_steps: 50 }));
}

#[test]
fn object_gathering_passes_the_checker() {
    passes(&mut ObjectGathering::new(ObjectGatheringConfig::default()));
    passes(&mut ObjectGathering::new(ObjectGatheringConfig { fill: Fill::Independent, max_steps: 30 }));
}

#[test]
fn duplicated_input_passes_the_checker() {
    passes(&mut DuplicatedInput::new(DuplicatedInputConfig::default()));
}

#[test]
fn khepera_passes_the_checker() {
    // Its coarse labels (the QR digit) are checked over the indices met.
    passes(&mut Khepera::new(KheperaConfig { max_steps: 300, ..Default::default() }));
    let quiet = KheperaConfig { max_steps: 200, observation_noise: 0.0, motion_noise: 0.0, ..Default::default() };
    passes(&mut Khepera::new(quiet));
}

#[test]
fn every_shipped_pomdp_passes_the_checker() {
    for (name, _) in ooi::pomdp::BUILT_IN {
        let model = ooi::pomdp::load(name).unwrap();
        passes(&mut PomdpEnv::new(Arc::new(model), 25));
    }
}

/// A two-observation walk to the right, with one bug switched on at a time
/// (`calls` counts resets: the nondeterministic one moves by their parity).
#[derive(Clone, Copy, PartialEq, Debug)]
enum Bug {
    None,
    Nondeterministic,
    ForgetsNothingOnReset,
    WrongFeatureSize,
    IndexOutOfRange,
    StepsAfterTheEnd,
    AcceptsAnyAction,
    NeverEnds,
    NanReward,
    SharedLabel,
}

struct Walk {
    bug: Bug,
    position: usize,
    calls: u64,
}

impl Environment for Walk {
    fn name(&self) -> &'static str {
        "walk"
    }
    fn n_features(&self) -> usize {
        2
    }
    fn n_actions(&self) -> usize {
        2
    }
    fn n_observations(&self) -> Option<usize> {
        Some(2)
    }
    fn observation_label(&self, index: usize) -> String {
        if self.bug == Bug::SharedLabel {
            "cell".into()
        } else {
            ["start", "cell"][index].into()
        }
    }
    fn reset(&mut self, _rng: &mut Rng, observation: &mut Observation) {
        self.calls += 1;
        if self.bug != Bug::ForgetsNothingOnReset {
            self.position = 0;
        }
        observation.set_one_hot(0);
        if self.bug == Bug::WrongFeatureSize {
            observation.features.push(0.0);
        }
    }
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 2 && self.bug != Bug::AcceptsAnyAction {
            return Err(EnvError::ActionOutOfRange { env: "walk", action, n_actions: 2 });
        }
        if self.position >= 10 && self.bug != Bug::StepsAfterTheEnd {
            return Err(EnvError::EpisodeOver { env: "walk" });
        }
        let slip = rng.random_bool(0.1) as usize;
        let moved = if self.bug == Bug::Nondeterministic { (self.calls % 2) as usize } else { action ^ slip };
        if self.bug != Bug::NeverEnds {
            self.position += 1 + moved;
        }
        observation.set_one_hot(1);
        if self.bug == Bug::IndexOutOfRange {
            observation.index = Some(2);
        }
        let reward = if self.bug == Bug::NanReward { f32::NAN } else { -0.1 };
        Ok(Step { reward, terminated: self.position >= 10, truncated: false })
    }
}

#[test]
fn the_checker_catches_each_broken_contract() {
    let mut walk = Walk { bug: Bug::None, position: 0, calls: 0 };
    check(&mut walk, 0).unwrap();
    for (bug, expected) in [
        (Bug::Nondeterministic, "two plays of the same seed differ"),
        (Bug::ForgetsNothingOnReset, "was refused: walk: step called on a finished episode"),
        (Bug::WrongFeatureSize, "3 features, n_features() says 2"),
        (Bug::IndexOutOfRange, "observation index 2 ≥ n_observations() = 2"),
        (Bug::StepsAfterTheEnd, "step was accepted after the episode ended"),
        (Bug::AcceptsAnyAction, "action 2 was accepted"),
        (Bug::NeverEnds, "did not end within 100000 random steps"),
        (Bug::NanReward, "reward NaN"),
        (Bug::SharedLabel, "observations 0 and 1 share the label `cell`"),
    ] {
        let e = check(&mut Walk { bug, position: 0, calls: 0 }, 0).unwrap_err();
        assert!(e.to_string().starts_with("walk: "), "{e}");
        assert!(e.problem.contains(expected), "{bug:?}: {e}");
    }
}
