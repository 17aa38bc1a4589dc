//! Object gathering: the expert's expected return of 10 (the paper's
//! footnote), and short seeded learning runs against the published levels.

use ooi::envs::object_gathering::{Fill, ObjectGathering, ObjectGatheringConfig};
use ooi::experiment::Experiment;
use ooi::{option_sets, Environment, Learner, LearnerConfig, Rng};
use rand::SeedableRng;

/// E[return] = E[emptyings] × E[2 n − 2] over emptyings ∈ {2, 3} and
/// counts n ∈ {2, 3, 4} per cycle, enumerated exactly:
/// (2+3)/2 × (−2 + (2+4)/2 × 2) = 10.
#[test]
fn expert_expected_return_is_ten_exactly() {
    let mut total = 0.0;
    let mut cases = 0.0;
    for emptyings in [2, 3] {
        for n1 in 2..=4 {
            for n2 in 2..=4 {
                for n3 in 2..=4 {
                    let counts = [n1, n2, n3];
                    total += counts[..emptyings].iter().map(|&n| 2.0 * n as f64 - 2.0).sum::<f64>();
                    cases += 1.0;
                }
            }
        }
    }
    assert_eq!(total / cases, 10.0);
}

fn expert_returns(fill: Fill, episodes: usize, seed: u64) -> Vec<f32> {
    let (set, mu) = option_sets::object_gathering::expert("object-gathering-12").unwrap();
    let mut env = ObjectGathering::new(ObjectGatheringConfig { fill, ..Default::default() });
    let mut rng = Rng::seed_from_u64(seed);
    let mut expert = Learner::new(set, 1, LearnerConfig::default(), &mut rng).with_fixed_top_level(mu);
    (0..episodes).map(|_| expert.run_episode(&mut env, &mut rng).unwrap().ret).collect()
}

/// The expert agent, run on the simulator through the learner's own acting
/// code, averages 10 ± 0.1 over 20,000 seeded episodes, with either fill;
/// every return is one the enumeration above allows.
#[test]
fn expert_agent_averages_ten() {
    for fill in [Fill::Same, Fill::Independent] {
        let returns = expert_returns(fill, 20_000, 3);
        let mean = returns.iter().map(|&r| r as f64).sum::<f64>() / returns.len() as f64;
        assert!((mean - 10.0).abs() < 0.1, "{fill:?}: expert mean {mean}");
        // 2 cycles: 4..=12; 3 cycles: 6..=18; always even.
        assert!(returns.iter().all(|&r| (4.0..=18.0).contains(&r) && r % 2.0 == 0.0));
    }
}

/// The built-in experiment has the agents and episode count.
#[test]
fn built_in_experiment_is_the_papers() {
    let e = Experiment::load("object-gathering").unwrap();
    let names: Vec<_> = e.agents.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["ooi", "no-ooi", "expert", "lstm"]);
    assert_eq!((e.runs, e.episodes), (20, 35_000));
    assert!(e.agents[2].top_level.is_some());
}

fn learn(oois: bool, episodes: usize, seed: u64) -> f32 {
    let set = option_sets::object_gathering::twelve();
    let set = if oois { set } else { set.without_oois() };
    let mut env = ObjectGathering::new(ObjectGatheringConfig::default());
    let mut rng = Rng::seed_from_u64(seed);
    let mut l = Learner::new(set, env.n_features(), LearnerConfig::default(), &mut rng);
    let returns: Vec<f32> = (0..episodes).map(|_| l.run_episode(&mut env, &mut rng).unwrap().ret).collect();
    returns[episodes - 2500..].iter().sum::<f32>() / 2500.0
}

/// With OOIs the agent passes 9 within 10,000 episodes (published: 9.4 at
/// 35K); without, it stays near the published 7.2.
#[test]
fn ooi_learns_near_the_expert_and_no_ooi_does_not() {
    let with = learn(true, 10_000, 7);
    assert!(with >= 9.0, "ooi: {with}");
    let without = learn(false, 10_000, 7);
    assert!(without <= 7.8, "no-ooi: {without}");
    assert!(without < with);
}

/// A better policy than the expert exists (with both terminals filled alike):
/// alternate the terminals until one is found empty, then stay at the
/// refilled one until it is empty, and so on. By hand: 2n + m objects and
/// two −2 with two emptyings, 2n + m + m′ and three with three, so
/// E = ½ (2·9 − 4) + ½ (2·12 − 6) = 16. This is why no optimum is drawn on
/// the object-gathering and Khepera plots.
#[test]
fn alternating_first_beats_the_expert() {
    use ooi::envs::object_gathering::{TERMINAL_A, TERMINAL_B};
    let mut env = ObjectGathering::new(ObjectGatheringConfig::default());
    let mut rng = Rng::seed_from_u64(4);
    let mut obs = ooi::Observation::for_env(&env);
    let episodes = 20_000;
    let mut total = 0.0f64;
    for _ in 0..episodes {
        env.reset(&mut rng, &mut obs);
        let (mut here, mut alternating) = (TERMINAL_A, true);
        loop {
            let s = env.step(here, &mut rng, &mut obs).unwrap();
            total += s.reward as f64;
            if s.done() {
                break;
            }
            let empty = s.reward < 0.0;
            alternating &= !empty;
            if alternating || empty {
                here = if here == TERMINAL_A { TERMINAL_B } else { TERMINAL_A };
            }
        }
    }
    let mean = total / episodes as f64;
    assert!((mean - 16.0).abs() < 0.1, "mean {mean}");
}
