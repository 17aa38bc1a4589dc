//! Object gathering: the expert's expected return of 10 (the paper's
//! footnote), and short seeded learning runs against the published levels.

use ooi::envs::object_gathering::{Fill, ObjectGathering, ObjectGatheringConfig};
use ooi::experiment::Experiment;
use ooi::{option_sets, Environment, Learner, LearnerConfig, Rng};
use rand::SeedableRng;

/// The expert's expected return, enumerated through the environment's own
/// `step`: every start the reset draws (both terminals alike with
/// `fill = "same"`, each its own with `"independent"`; 2–3 emptyings) and
/// every refill after an emptying (2–4, overwritten with each value in turn
/// after checking the one drawn), weighted by its probability, the expert's
/// top level and options choosing every action. By hand: E[emptyings] ×
/// E[2 n − 2] = 2.5 × 4 = 10 with `"same"`; with `"independent"` the first
/// terminal's count is what counts too, so 10 as well.
#[test]
fn expert_expected_return_is_ten_exactly() {
    use ooi::envs::object_gathering::{ROOT, TERMINAL_A};
    use ooi::OptionPolicy;
    let (set, mu) = option_sets::object_gathering::expert("object-gathering-12").unwrap();
    let action = |option: usize, observation: usize| match &set.options()[option].policy {
        OptionPolicy::Fixed(table) => table[observation],
        other => panic!("the expert's options are fixed: {other:?}"),
    };
    struct Walk<'a> {
        mu: &'a ooi::options::FixedTopLevel,
        action: &'a dyn Fn(usize, usize) -> usize,
        rng: Rng,
        total: f64,
        probability: f64,
        episodes: usize,
    }
    impl Walk<'_> {
        /// Adds p · (return from here) over every continuation.
        fn go(&mut self, env: ObjectGathering, observation: usize, previous: Option<usize>, p: f64, ret: f64) {
            let option = self.mu.choose(Some(observation), previous).expect("the expert has a choice");
            let a = (self.action)(option, observation);
            let mut env = env;
            let mut obs = ooi::Observation::for_env(&env);
            let s = env.step(a, &mut self.rng, &mut obs).unwrap();
            let ret = ret + s.reward as f64;
            assert!(!s.truncated, "the expert never needs 200 journeys");
            if s.terminated {
                self.total += p * ret;
                self.probability += p;
                self.episodes += 1;
                return;
            }
            let x = obs.index.unwrap();
            if s.reward < 0.0 {
                // An emptying: the other terminal was refilled with 2–4.
                let other = if a == TERMINAL_A { 1 } else { 0 };
                assert_ne!(a, ROOT);
                assert_eq!(env.objects()[1 - other], 0, "the emptied terminal stays empty");
                let drawn = env.objects()[other];
                assert!((2..=4).contains(&drawn), "refilled with {drawn}");
                for n in 2..=4 {
                    let mut branch = env.clone();
                    let mut objects = env.objects();
                    objects[other] = n;
                    branch.set_state(objects, env.emptyings_left());
                    self.go(branch, x, Some(option), p / 3.0, ret);
                }
            } else {
                self.go(env, x, Some(option), p, ret);
            }
        }
    }
    for fill in [Fill::Same, Fill::Independent] {
        let mut walk =
            Walk { mu: &mu, action: &action, rng: Rng::seed_from_u64(0), total: 0.0, probability: 0.0, episodes: 0 };
        let starts: Vec<[u32; 2]> = match fill {
            Fill::Same => (2..=4).map(|n| [n, n]).collect(),
            Fill::Independent => (2..=4).flat_map(|a| (2..=4).map(move |b| [a, b])).collect(),
        };
        // The starts the enumeration weighs are those reset draws.
        let mut env = ObjectGathering::new(ObjectGatheringConfig { fill, ..Default::default() });
        let mut obs = ooi::Observation::for_env(&env);
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..2_000 {
            env.reset(&mut walk.rng, &mut obs);
            seen.insert((env.objects(), env.emptyings_left()));
        }
        let expected: std::collections::BTreeSet<_> = starts.iter().flat_map(|&o| [(o, 2), (o, 3)]).collect();
        assert_eq!(seen, expected, "{fill:?}: the starts reset draws");
        let p = 1.0 / expected.len() as f64;
        for (objects, emptyings) in expected {
            env.reset(&mut walk.rng, &mut obs);
            env.set_state(objects, emptyings);
            walk.go(env.clone(), obs.index.unwrap(), None, p, 0.0);
        }
        assert!((walk.probability - 1.0).abs() < 1e-12, "{fill:?}: probabilities sum to {}", walk.probability);
        assert!((walk.total - 10.0).abs() < 1e-12, "{fill:?}: expected return {}", walk.total);
        // With "same": 3 counts × (3 refills with 2 emptyings + 9 with 3).
        if fill == Fill::Same {
            assert_eq!(walk.episodes, 3 * (3 + 9));
        }
    }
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

/// The built-in experiment's `ooi` or `no-ooi`, run seed `seed`: its mean
/// return over the last quarter of `episodes`.
fn learn(oois: bool, learning_rate: f32, episodes: usize, seed: u64) -> f32 {
    let mut exp = Experiment::load("object-gathering").unwrap();
    let name = if oois { "ooi" } else { "no-ooi" };
    let a = exp.agents.iter().position(|x| x.name == name).unwrap();
    exp.agents[a].learner.learning_rate = learning_rate;
    let hidden = ooi::progress::NoProgress;
    let (record, _, _) = ooi::experiment::train_run(&exp, a, episodes, seed, &hidden).unwrap();
    let tail = episodes / 4;
    let level = record.returns[episodes - tail..].iter().sum::<f32>() / tail as f32;
    eprintln!("{name} lr {learning_rate} seed {seed}: {level:.3} over the last {tail} of {episodes}");
    level
}

/// With OOIs the agent passes the published 9.4 within 10,000 episodes,
/// on the mean of three seeds (measured over seeds 1–8: 9.66 ± 0.12 per
/// run, lowest 9.51, so the mean of three has a standard error of 0.07 and
/// 9.4 is 3.7 of them below; no run may fall below 9.0, 5 standard
/// deviations). The same agent learning nothing scores 4.7–5.1.
#[test]
fn ooi_learns_near_the_expert() {
    let chance = learn(true, 0.0, 2_000, 1);
    assert!(chance < 6.0, "learning nothing: {chance}");
    let runs: Vec<f32> = (1..=3).map(|seed| learn(true, 0.001, 10_000, seed)).collect();
    let mean = runs.iter().sum::<f32>() / 3.0;
    assert!(mean >= 9.4 && runs.iter().all(|&r| r >= 9.0), "ooi: {runs:?}, chance {chance}");
}

/// Without OOIs the agent learns from 4.7–5.0 (learning nothing) to 7.01 ± 0.04
/// (seeds 1–4, 10,000 episodes): it must pass 6.5. The upper check is a
/// regression check of the published no-OOI level 7.2, which is also what
/// choosing a terminal uniformly at random scores (7.20): no memoryless
/// agent was seen above it, but 7.8 is not a proven bound.
#[test]
fn no_ooi_learns_to_the_published_level_and_stays_there() {
    let chance = learn(false, 0.0, 2_000, 1);
    let without = learn(false, 0.001, 10_000, 1);
    assert!(without >= 6.5 && without > chance + 1.0, "no-ooi: {without}, chance {chance}");
    assert!(without <= 7.8, "no-ooi: {without}, above the published 7.2");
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
