//! The Khepera simulation end to end: the expert through the learner's own
//! acting code scores object gathering's 10, and a short seeded training run
//! shows OOIs learning what the same options without OOIs cannot.

use ooi::envs::khepera::{Khepera, KheperaConfig};
use ooi::experiment::{train_run, Experiment};
use ooi::{option_sets, Environment, Learner, LearnerConfig, Rng};
use rand::SeedableRng;

/// The expert's expected return is 10 (exact in the one-step simulator);
/// its closed-loop options here never miss a marker and never touch a wall,
/// so 600 seeded episodes average 10 within 4 standard errors (per-episode
/// standard deviation about 3.3), and each return is one the one-step
/// simulator allows: 2n − 2 per emptying, no collision costs.
#[test]
fn the_expert_scores_ten() {
    let (set, mu) = option_sets::khepera::expert("khepera-12").unwrap();
    let mut env = Khepera::new(KheperaConfig::default());
    let mut rng = Rng::seed_from_u64(3);
    let mut expert = Learner::new(set, env.n_features(), LearnerConfig::default(), &mut rng).with_fixed_top_level(mu);
    let mut returns = vec![];
    for _ in 0..600 {
        let ep = expert.run_episode(&mut env, &mut rng).unwrap();
        assert!(ep.length < 5_000, "the expert finishes within the step limit: {}", ep.length);
        assert_eq!(ep.ret, ep.ret.round(), "whole returns: no collision cost, {}", ep.ret);
        assert!(ep.ret >= 2.0 && ep.ret <= 18.0, "2–3 cycles of 2n − 2 with n in 2–4: {}", ep.ret);
        returns.push(ep.ret as f64);
    }
    let mean = returns.iter().sum::<f64>() / returns.len() as f64;
    let se = 3.3 / (returns.len() as f64).sqrt();
    assert!((mean - 10.0).abs() < 4.0 * se, "expert mean {mean:.3} (± {se:.3})");
}

fn tail_mean(returns: &[f32], n: usize) -> f32 {
    returns[returns.len() - n..].iter().sum::<f32>() / n as f32
}

/// 3,000 episodes of the experiment's `ooi` and `no-ooi`, run seeds 1 and
/// 2. Measured over seeds 1–6 (mean of the last 500): `ooi` 9.61 ± 0.13
/// (lowest 9.43), `no-ooi` 6.57 ± 0.18 (seeds 1–4). Learning nothing, the
/// same agents score 6.79 (`ooi`: random options within the OOIs already
/// gather) and 3.56 (`no-ooi`). So: each `ooi` run ≥ 9.0 (4.6 standard
/// deviations below the mean) and their mean ≥ 9.2, both far above 6.79;
/// `no-ooi` ≥ 5.8 (it learns: 4 standard deviations below its mean) and
/// ≤ 7.5, a regression check of its 20,000-episode level (7.26 ± 0.11,
/// README; no published curve exists for this simulation), not a bound.
#[test]
fn oois_learn_the_robot_task_and_no_oois_do_not() {
    let exp = Experiment::load("khepera").unwrap();
    let hidden = ooi::progress::NoProgress;
    let agent = |name: &str| exp.agents.iter().position(|a| a.name == name).unwrap();
    let level = |name: &str, seed: u64| {
        let (record, _, _) = train_run(&exp, agent(name), 3_000, seed, &hidden).unwrap();
        let m = tail_mean(&record.returns, 500);
        eprintln!("{name} seed {seed}: {m:.3} over the last 500 of 3,000 episodes");
        m
    };
    let ooi = [level("ooi", 1), level("ooi", 2)];
    let no_ooi = [level("no-ooi", 1), level("no-ooi", 2)];
    assert!(ooi.iter().all(|&x| x >= 9.0) && ooi[0] + ooi[1] >= 2.0 * 9.2, "ooi {ooi:?} (learning nothing: 6.79)");
    for x in no_ooi {
        assert!((5.8..=7.5).contains(&x), "no-ooi {x} (learning nothing: 3.56)");
    }
}
