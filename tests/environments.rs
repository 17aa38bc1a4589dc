//! One checker over every built-in environment (as Gymnasium's env checker):
//! the same seed gives the same episode, observations have the declared size
//! and index range, and out-of-range actions are refused.

use ooi::envs::object_gathering::Fill;
use ooi::envs::{Khepera, KheperaConfig, ObjectGathering, ObjectGatheringConfig, TreeMaze, TreeMazeConfig};
use ooi::{Environment, Observation, Rng};
use rand::{Rng as _, SeedableRng};

/// (features, index, reward, terminated, truncated) after each step.
type Trace = Vec<(Vec<f32>, Option<usize>, f32, bool, bool)>;

fn episode(env: &mut dyn Environment, seed: u64) -> Trace {
    let mut rng = Rng::seed_from_u64(seed);
    let mut actions = Rng::seed_from_u64(seed ^ 0xa5a5);
    let mut obs = Observation::for_env(env);
    env.reset(&mut rng, &mut obs);
    let mut trace = vec![(obs.features.clone(), obs.index, 0.0, false, false)];
    for _ in 0..2000 {
        let a = actions.random_range(0..env.n_actions());
        let s = env.step(a, &mut rng, &mut obs).expect("an in-range action");
        trace.push((obs.features.clone(), obs.index, s.reward, s.terminated, s.truncated));
        if s.done() {
            break;
        }
    }
    trace
}

fn check(make: &dyn Fn() -> Box<dyn Environment>) {
    let mut env = make();
    let name = env.name();
    for seed in 0..20 {
        let a = episode(env.as_mut(), seed);
        let b = episode(make().as_mut(), seed);
        assert_eq!(a, b, "{name}: seed {seed} gave two different episodes");
        let last = a.last().unwrap();
        assert!(last.3 || last.4, "{name}: episode did not end");
        for (features, index, reward, ..) in &a {
            assert_eq!(features.len(), env.n_features(), "{name}: feature vector size");
            assert!(reward.is_finite());
            match (env.n_observations(), index) {
                (Some(n), Some(i)) => assert!(*i < n, "{name}: observation index {i} ≥ {n}"),
                // A continuous environment may label its observations coarsely.
                (None, _) => {}
                other => panic!("{name}: discrete-ness and index disagree: {other:?}"),
            }
        }
    }
    let mut rng = Rng::seed_from_u64(0);
    let mut obs = Observation::for_env(env.as_ref());
    env.reset(&mut rng, &mut obs);
    let n = env.n_actions();
    assert!(env.step(n, &mut rng, &mut obs).is_err(), "{name}: action {n} accepted");
}

#[test]
fn treemaze_passes_the_checker() {
    check(&|| Box::new(TreeMaze::new(TreeMazeConfig::default())));
    check(&|| Box::new(TreeMaze::new(TreeMazeConfig { corridor: 2, height: 4, max_steps: 50 })));
}

#[test]
fn object_gathering_passes_the_checker() {
    check(&|| Box::new(ObjectGathering::new(ObjectGatheringConfig::default())));
    let independent = ObjectGatheringConfig { fill: Fill::Independent, max_steps: 30 };
    check(&|| Box::new(ObjectGathering::new(independent)));
}

#[test]
fn khepera_passes_the_checker() {
    check(&|| Box::new(Khepera::new(KheperaConfig { max_steps: 300, ..Default::default() })));
    let quiet = KheperaConfig { max_steps: 200, observation_noise: 0.0, motion_noise: 0.0, ..Default::default() };
    check(&|| Box::new(Khepera::new(quiet)));
}
