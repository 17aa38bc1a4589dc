//! Learned Gaussian options over a box of actions: the gradient of both
//! rules against its definition, and learning Dial's interior optimum.

use super::super::*;
use super::{actor_mlp, assert_gradients_match, critic_mlp, mlp_f64, numeric_gradient_f64};
use crate::action::ContinuousEnvironment;
use crate::envs::dial::{best_dial, Dial};
use crate::options::parametric::{ContinuousOption, ContinuousOptions, GaussianEnds};
use crate::options::InitiationSet;
use rand::SeedableRng;

/// Two learned Gaussian options over Dial's box [0, 4], available
/// everywhere, ending as `ends` says.
fn two_gaussians(ends: GaussianEnds) -> ContinuousOptions {
    let options = vec![ContinuousOption::gaussian("a", ends), ContinuousOption::gaussian("b", ends)];
    ContinuousOptions::new(Dial::new().action_bounds().clone(), options, vec![InitiationSet::everywhere(2); 2])
        .expect("two options, two initiation sets")
}

/// The gradient of the paper's rule with Gaussian options, against
/// central differences of its loss recomputed from the trace:
/// `−1/(N·M) Σ_e A_e [log(y_e[k_e] + 1e-8) + log N(x_e; μ_e, σ_e)]`, the
/// Gaussian term at the options' steps only, with μ and log σ = ln σ₀ + z
/// the head's outputs. The head's weights are perturbed off their zero
/// start, so that μ and σ depend on the input.
#[test]
fn gaussian_actor_gradient_matches_finite_differences() {
    let mut rng = Rng::seed_from_u64(3);
    let config = LearnerConfig { hidden: 6, update_every: 1000, gaussian_sigma: Some(0.4), ..Default::default() };
    let mut l = Learner::new_continuous(two_gaussians(GaussianEnds::Learned), 4, config, &mut rng);
    for w in l.actor.params_mut() {
        *w += rng.random_range(-0.3..0.3f32);
    }
    l.episodes = 1;
    let mut env = Dial::new();
    for _ in 0..4 {
        l.run_continuous_episode(&mut env, &mut rng).unwrap();
    }
    let (n, m, d) = (l.trace.len(), l.mask.len(), l.heads.stride);
    assert_eq!((m, d), (2 * (2 + 1), 1), "two options and the placeholder action; a box of one");
    let learned: Vec<usize> = (0..n).filter(|&e| l.trace.slot[e] != NO_SLOT).collect();
    let drew: Vec<bool> = (0..n)
        .map(|e| l.trace.slot[e] != NO_SLOT && l.trace.gaussian_head[l.trace.slot[e] as usize] != NO_SLOT)
        .collect();
    let gaussian = |e: usize| drew[e];
    assert!(learned.iter().filter(|&&e| gaussian(e)).count() >= 4, "the options' steps draw from the head");
    assert!(learned.iter().any(|&e| !gaussian(e)), "the top level's choices do not");
    check_gaussian_gradient(&mut l, 6, 0.4f64.ln(), "actor with a Gaussian head");
}

/// The actor's gradient of the batch in `l` (a memoryless network of
/// `hidden` units, σ₀ = e^`ln_sigma0`) against central differences of
/// `−1/(N·M) Σ_e A_e [log(y_e[k_e] + 1e-8) + log N(x_e; μ_e, σ_e)]`
/// recomputed from the trace, the Gaussian term where the decision drew
/// from a head (whichever), μ and log σ = ln σ₀ + z that head's outputs.
fn check_gaussian_gradient(l: &mut Learner, hidden: usize, ln_sigma0: f64, what: &str) {
    let (n, m, stride) = (l.trace.len(), l.mask.len(), l.heads.stride);
    let learned: Vec<usize> = (0..n).filter(|&e| l.trace.slot[e] != NO_SLOT).collect();
    let heads: Vec<u32> = learned.iter().map(|&e| l.trace.gaussian_head[l.trace.slot[e] as usize]).collect();
    let critic = critic_mlp(l);
    let advantages: Vec<f64> = learned
        .iter()
        .map(|&e| {
            let (mut h, mut v) = (vec![0.0; hidden], [0.0]);
            critic.forward(l.trace.input(e), &mut h, &mut v);
            (l.trace.ret[e] - v[0]) as f64
        })
        .collect();
    l.actor.zero_grad();
    let stats = l.actor_gradient();
    assert_eq!(stats.learned, learned.len());
    let analytic = l.actor.grads().to_vec();
    let actor = actor_mlp(l);
    let (l, list) = (&*l, l.heads.list.clone());
    let loss = |params: &[f64]| -> f64 {
        let mut total = 0.0;
        for (i, &e) in learned.iter().enumerate() {
            let z = mlp_f64(&actor, params, l.trace.input(e));
            let s = l.trace.slot[e] as usize;
            let mask: Vec<f64> = l.trace.yhat[s * m..(s + 1) * m].iter().map(|&y| (y > 0.0) as u8 as f64).collect();
            let yhat: Vec<f64> = (0..m).map(|j| mask[j] / (1.0 + (-z[j]).exp())).collect();
            let k = l.trace.chosen[e] as usize;
            let mut log_p = (yhat[k] / yhat.iter().sum::<f64>() + 1e-8).ln();
            if heads[i] != NO_SLOT {
                let h = list[heads[i] as usize];
                for j in 0..h.dim {
                    let x = l.trace.gaussian[3 * stride * s + j] as f64;
                    let (mu, ls) = (z[h.offset + j], ln_sigma0 + z[h.offset + h.dim + j]);
                    log_p += -0.5 * ((x - mu) / ls.exp()).powi(2) - ls - 0.5 * (2.0 * std::f64::consts::PI).ln();
                }
            }
            total -= advantages[i] * log_p;
        }
        total / (n * m) as f64
    };
    let numeric = numeric_gradient_f64(&actor.params, loss);
    assert_gradients_match(what, &analytic, &numeric, 1e-3, 1e-5);
}

/// A learned Gaussian option's step: the trace keeps the draw `x` with the
/// mean and log σ it came from, and the environment gets `c + h x` clipped
/// to the box; at the start every mean is the box's centre and σ is
/// `gaussian_sigma` (the head's weights are zero).
#[test]
fn a_gaussian_step_draws_around_the_head_and_maps_to_the_box() {
    let mut rng = Rng::seed_from_u64(5);
    let config = LearnerConfig { gaussian_sigma: Some(0.25), update_every: 100_000, ..Default::default() };
    let mut l = Learner::new_continuous(two_gaussians(GaussianEnds::Always), 4, config, &mut rng);
    l.episodes = 1;
    let mut env = Dial::new();
    let mut draws = vec![];
    for _ in 0..400 {
        l.run_continuous_episode(&mut env, &mut rng).unwrap();
        let t = &l.trace;
        for s in (0..t.gaussian_head.len()).filter(|&s| t.gaussian_head[s] != NO_SLOT) {
            let (x, mu, ls) = (t.gaussian[3 * s], t.gaussian[3 * s + 1], t.gaussian[3 * s + 2]);
            assert_eq!((mu, ls), (0.0, 0.25f32.ln()), "the untrained head");
            draws.push(x);
        }
        l.forget_batch();
    }
    let n = draws.len() as f32;
    let mean = draws.iter().sum::<f32>() / n;
    let sd = (draws.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / n).sqrt();
    assert!(n >= 800.0 && mean.abs() < 0.03 && (sd - 0.25).abs() < 0.02, "{n} draws: mean {mean}, sd {sd}");
    // One-step options over one-step choices: the trace alternates.
    let mut hierarchy = l.hierarchy().clone();
    let mut obs = Observation { features: vec![0.0; 4], index: None };
    let mut frozen = l.frozen();
    let mut action = [0.0];
    hierarchy.start_episode(0);
    env.reset(&mut rng, &mut obs);
    let act = frozen.act_continuous(&mut hierarchy, &obs, true, &mut action, &mut rng).unwrap();
    assert!(act.end && act.sampled);
    assert_eq!(action, [2.0], "greedy: the mean, the box's centre");
}

/// Trains on Dial with `options`: the mean return of the last 10% of
/// `episodes`.
fn dial_level(options: ContinuousOptions, algorithm: Algorithm, seed: u64, episodes: usize) -> f32 {
    let mut rng = Rng::seed_from_u64(seed);
    let config = LearnerConfig { algorithm, hidden: 16, learning_rate: 0.003, ..Default::default() };
    let mut l = Learner::new_continuous(options, 4, config, &mut rng);
    let mut env = Dial::new();
    let mut tail = vec![];
    for i in 0..episodes {
        let e = l.run_continuous_episode(&mut env, &mut rng).unwrap();
        if i >= episodes - episodes / 10 {
            tail.push(e.ret);
        }
    }
    tail.iter().sum::<f32>() / tail.len() as f32
}

/// Dial's second step needs the cue of its first. Two learned Gaussian
/// options with learned terminations carry it (an option that runs on
/// from the cue reads its own one-hot beside the knob) and set the dial
/// to θ*(x, y) under both rules; one memoryless Gaussian cannot do better
/// than the dial's mean over the cues, 0.75 off: −0.5625 at best. Measured
/// at 20,000 episodes, seed 1: REINFORCE −0.013, PPO −0.009; the one
/// Gaussian (REINFORCE) −0.59.
#[test]
fn learned_gaussian_options_learn_dial() {
    for algorithm in [Algorithm::Reinforce, Algorithm::Ppo] {
        let level = dial_level(two_gaussians(GaussianEnds::Learned), algorithm, 1, 20_000);
        eprintln!("two Gaussian options, {algorithm:?}: {level}");
        assert!(level > -0.05, "{algorithm:?}: {level}");
    }
    let one = vec![ContinuousOption::gaussian("gaussian", GaussianEnds::Always)];
    let memoryless =
        ContinuousOptions::new(Dial::new().action_bounds().clone(), one, vec![InitiationSet::everywhere(1)])
            .expect("one option");
    let level = dial_level(memoryless, Algorithm::Reinforce, 1, 20_000);
    eprintln!("one memoryless Gaussian: {level}");
    assert!(level < -0.5, "one memoryless Gaussian: {level}");
    assert_eq!(best_dial(1, 1) - best_dial(0, 1), 1.5, "the cue moves θ* by 1.5: 0.75 off its mean");
}

/// Dial's options with θ drawn from argument heads of the network
/// (`rule = "policy"`): the learner's own rule, REINFORCE here.
fn policy_learner(seed: u64, config: LearnerConfig) -> (Learner, Rng) {
    let mut rng = Rng::seed_from_u64(seed);
    let options = std::sync::Arc::new(crate::option_sets::dial::options(true));
    let l = Learner::continuous(options, 4, config, true, &mut rng);
    (l, rng)
}

/// The gradient of the paper's rule at top-level decisions that draw θ
/// from an argument head (set-0 and set-1 each have their own, after the
/// masks' 2(4 + 1) outputs), against central differences of the loss
/// recomputed from the trace, whose inputs carry θ while a setter runs.
#[test]
fn argument_head_gradient_matches_finite_differences() {
    let config = LearnerConfig { hidden: 6, update_every: 1000, gaussian_sigma: Some(0.3), ..Default::default() };
    let (mut l, mut rng) = policy_learner(4, config);
    assert_eq!(l.heads.list.len(), 2, "set-0's and set-1's");
    assert_eq!((l.heads.theta_inputs, l.heads.theta_offset), (1, 4 + 4));
    for w in l.actor.params_mut() {
        *w += rng.random_range(-0.3..0.3f32);
    }
    l.episodes = 1;
    let mut env = Dial::new();
    for _ in 0..6 {
        l.run_continuous_episode(&mut env, &mut rng).unwrap();
    }
    let n = l.trace.len();
    let learned: Vec<usize> = (0..n).filter(|&e| l.trace.slot[e] != NO_SLOT).collect();
    let head = |e: usize| l.trace.gaussian_head[l.trace.slot[e] as usize];
    let heads: Vec<u32> = learned.iter().map(|&e| head(e)).collect();
    assert!(heads.iter().filter(|&&h| h != NO_SLOT).count() >= 6, "the setters' choices draw θ: {heads:?}");
    assert!((0..n).any(|e| l.trace.input(e).iter().any(|&(i, _)| i == 8)), "θ is an input while a setter runs");
    check_gaussian_gradient(&mut l, 6, 0.3f64.ln(), "actor with argument heads");
}

/// θ as the top level's output learns Dial's four interior optima
/// θ*(x, y) under the paper's rule (the setter's argument head sees the
/// knob; the OOIs make set-k follow report-k). Measured, seed 1, 30,000
/// episodes: the last 10% return −0.0008, the four means within 0.4–1.8% of
/// θ* (CACLA's 20-run test: within 2.8%); the box's centre, where they
/// start, is off by 100%, 11%, 20% and 39%.
#[test]
fn argument_heads_learn_dial() {
    let config = LearnerConfig { hidden: 16, learning_rate: 0.003, ..Default::default() };
    let (mut l, mut rng) = policy_learner(1, config);
    let mut env = Dial::new();
    let mut tail = 0.0;
    for i in 0..30_000 {
        let e = l.run_continuous_episode(&mut env, &mut rng).unwrap();
        if i >= 27_000 {
            tail += e.ret / 3000.0;
        }
    }
    let bounds = crate::action::Bounds::new("θ", vec![0.0], vec![4.0]).unwrap();
    let mut errors = vec![];
    for (x, set) in [(0, 2), (1, 3)] {
        for y in 0..2 {
            let mut knob = Observation { features: vec![0.0; 4], index: None };
            knob.set_one_hot(2 + y);
            let mut theta = [0.0];
            l.argument_mean(&knob, set, &bounds, &mut theta);
            errors.push((theta[0] - best_dial(x, y)) / best_dial(x, y));
        }
    }
    eprintln!("argument heads on Dial: last 10% {tail}, relative errors of the means {errors:?}");
    assert!(tail > -0.1 && errors.iter().all(|e| e.abs() < 0.1), "last 10% {tail}, errors {errors:?}");
}

/// Four Dial environments side by side in lanes (`envs = 4` under PPO):
/// the two learned Gaussian options learn the task as from one environment,
/// well above a memoryless agent's best (−0.5625), and the same seed gives
/// the same episodes. Measured at 20,000 episodes: here (seed 1) −0.097;
/// through `ooi run`, 4 runs, four lanes −0.083 ± 0.016 against one
/// environment −0.138 ± 0.139.
#[test]
fn continuous_lanes_learn_dial_side_by_side() {
    let run = |episodes: usize| {
        let mut rng = Rng::seed_from_u64(1);
        let config = LearnerConfig {
            algorithm: Algorithm::Ppo,
            hidden: 16,
            learning_rate: 0.003,
            envs: Some(4),
            ..Default::default()
        };
        let mut l = Learner::new_continuous(two_gaussians(GaussianEnds::Learned), 4, config, &mut rng);
        let mut envs: Vec<Box<dyn ContinuousEnvironment>> = (0..4).map(|_| Box::new(Dial::new()) as _).collect();
        let mut lanes = l.lanes(4, &mut rng);
        let mut returns = vec![];
        l.run_continuous_lanes(&mut lanes, &mut envs, episodes, &mut rng, &mut |_, e| {
            returns.push(e.ret);
            Ok(())
        })
        .unwrap();
        returns
    };
    assert_eq!(run(300), run(300), "same seed, same episodes");
    let returns = run(20_000);
    let level = returns[18_000..].iter().sum::<f32>() / 2000.0;
    eprintln!("four lanes, PPO: {level}");
    assert!(level > -0.2, "four lanes, PPO: {level}");
}
