//! The Khepera simulation end to end: the expert through the learner's own
//! acting code scores object gathering's 10, and a short seeded training run
//! shows OOIs learning what the same options without OOIs cannot.

use ooi::envs::khepera::{Khepera, KheperaConfig};
use ooi::experiment::{train_run_for_bench as train_run, Experiment};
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

/// 3,000 episodes of the experiment's `ooi` and `no-ooi` (seeded; measured
/// 9.81 and 6.69 over the last 500): OOIs are near the expert's 10 and well
/// above the 7.5 that no-ooi reaches in 20,000 episodes; no-ooi stays below.
#[test]
fn oois_learn_the_robot_task_and_no_oois_do_not() {
    let exp = Experiment::load("khepera").unwrap();
    let hidden = indicatif::ProgressBar::hidden();
    let agent = |name: &str| exp.agents.iter().position(|a| a.name == name).unwrap();
    let (ooi, _, _) = train_run(&exp, agent("ooi"), 3_000, 11, &hidden).unwrap();
    let (no_ooi, _, _) = train_run(&exp, agent("no-ooi"), 3_000, 11, &hidden).unwrap();
    let (ooi, no_ooi) = (tail_mean(&ooi.returns, 500), tail_mean(&no_ooi.returns, 500));
    eprintln!("last 500 of 3,000 episodes: ooi {ooi:.2}, no-ooi {no_ooi:.2}");
    assert!(ooi >= 8.5, "ooi {ooi}");
    assert!(no_ooi <= 7.5 && no_ooi < ooi - 1.5, "no-ooi {no_ooi}, ooi {ooi}");
}
