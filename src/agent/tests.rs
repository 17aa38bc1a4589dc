//! The learner's tests: returns, the policy, sampling, gradients against
//! finite differences, a bandit learned.
#![allow(clippy::needless_range_loop)]

use super::*;
use crate::env::EnvError;
use crate::envs::{TreeMaze, TreeMazeConfig};
use crate::nn::{lstm_reference, SparseInput};
use crate::options::{Choice, InitiationSet, OptionDef, OptionPolicy, Output, Termination};
use crate::{Environment, Observation, Step};
use rand::SeedableRng;

mod gaussian;

/// One observation, one action; the reward of step t is t; ends after 3
/// (also the rollout of `ppo.rs`'s tests).
pub(super) struct Chain(pub(super) usize);
impl Environment for Chain {
    fn name(&self) -> &'static str {
        "chain"
    }
    fn n_features(&self) -> usize {
        1
    }
    fn n_actions(&self) -> usize {
        1
    }
    fn n_observations(&self) -> Option<usize> {
        Some(1)
    }
    fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
        self.0 = 0;
        o.set_one_hot(0);
    }
    fn step(&mut self, _: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        self.0 += 1;
        o.set_one_hot(0);
        Ok(Step { reward: self.0 as f32, terminated: self.0 == 3, truncated: false })
    }
}

fn one_step_option() -> OptionSet {
    let o = OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
    OptionSet::new(1, vec![o], vec![InitiationSet::everywhere(1)]).unwrap()
}

#[test]
fn returns_sum_later_rewards_and_discount_per_primitive_step() {
    for (gamma, expected) in [(1.0, [6.0, 6.0, 5.0, 5.0, 3.0, 3.0]), (0.5, [2.75, 2.75, 3.5, 3.5, 3.0, 3.0])] {
        let mut rng = Rng::seed_from_u64(0);
        let config =
            LearnerConfig { gamma, update_every: 1000, single_option: SingleOption::Train, ..Default::default() };
        let mut l = Learner::new(one_step_option(), 1, config, &mut rng);
        l.episodes = 1; // no update after this episode
        l.learns = true; // nothing is learned here, but keep the trace to look at
        let ep = l.run_episode(&mut Chain(0), &mut rng).unwrap();
        assert_eq!(ep, Episode { ret: 6.0, length: 3 });
        assert_eq!(l.trace.discount, [1.0, gamma, 1.0, gamma, 1.0, gamma]);
        assert_eq!(l.trace.reward, [0.0, 1.0, 0.0, 2.0, 0.0, 3.0]);
        assert_eq!(l.trace.ret, expected, "gamma {gamma}");
        // Every decision here had one allowed output: the option's steps
        // are not sampled; the top level's, with one option left, are
        // under `single_option = "train"` (the published code), not under
        // the default "skip".
        let sampled: Vec<bool> = l.trace.slot.iter().map(|&s| s != NO_SLOT).collect();
        assert_eq!(sampled, [true, false, true, false, true, false]);
        let config = LearnerConfig { single_option: SingleOption::Skip, ..config };
        let mut l = Learner::new(one_step_option(), 1, config, &mut rng);
        l.episodes = 1;
        l.learns = true;
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        assert!(l.trace.slot.iter().all(|&s| s == NO_SLOT));
    }
}

/// `fixed_steps = "skip"` keeps only the top-level choices, with the same
/// returns there as when every step is kept.
#[test]
fn skipped_fixed_steps_fold_into_the_decision_before_them() {
    // A three-step option: a fixed action, ending at the third step.
    #[derive(Debug)]
    struct Count;
    impl crate::options::Controller for Count {
        fn act(&self, _: &[f32]) -> usize {
            0
        }
        fn ends(&self, f: &[f32]) -> bool {
            f[0] == 1.0
        }
    }
    struct Steps(usize);
    impl Environment for Steps {
        fn name(&self) -> &'static str {
            "steps"
        }
        fn n_features(&self) -> usize {
            1
        }
        fn n_actions(&self) -> usize {
            1
        }
        fn n_observations(&self) -> Option<usize> {
            None
        }
        fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
            self.0 = 0;
            o.features[0] = 0.0;
        }
        fn step(&mut self, _: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
            self.0 += 1;
            // Ends the option on the third step of each block of three.
            o.features[0] = if self.0 % 3 == 2 { 1.0 } else { 0.0 };
            Ok(Step { reward: self.0 as f32, terminated: self.0 == 6, truncated: false })
        }
    }
    let c = crate::options::ControllerRef(std::sync::Arc::new(Count));
    let o = OptionDef {
        name: "c".into(),
        policy: OptionPolicy::Controller(c.clone()),
        termination: Termination::Controller(c),
    };
    let set = OptionSet::new(1, vec![o], vec![InitiationSet::everywhere(1)]).unwrap();
    for gamma in [1.0f32, 0.5] {
        let mut ret = [vec![], vec![]];
        for (i, fixed_steps) in [FixedSteps::Keep, FixedSteps::Skip].into_iter().enumerate() {
            let mut rng = Rng::seed_from_u64(0);
            let config = LearnerConfig { gamma, update_every: 1000, fixed_steps, ..Default::default() };
            let mut l = Learner::new(set.clone(), 1, config, &mut rng);
            l.episodes = 1;
            l.learns = true;
            let ep = l.run_episode(&mut Steps(0), &mut rng).unwrap();
            assert_eq!(ep, Episode { ret: 21.0, length: 6 });
            ret[i] = l.trace.ret.clone();
            if fixed_steps == FixedSteps::Skip {
                // Two options of three steps: two choices, three rewards each.
                let g2 = gamma * gamma;
                assert_eq!(l.trace.reward, [1.0 + gamma * 2.0 + g2 * 3.0, 4.0 + gamma * 5.0 + g2 * 6.0]);
                assert_eq!(l.trace.discount, [g2 * gamma, g2 * gamma]);
            }
        }
        assert_eq!(ret[0].len(), 8);
        assert_eq!([ret[0][0], ret[0][4]], [ret[1][0], ret[1][1]], "gamma {gamma}");
    }
    // What the top level reads after the first option ended (feature 0
    // is 0 there): an LSTM that skips reads the option's one-hot (input
    // 1), a memoryless network nothing.
    for (network, expected) in [(Network::Lstm, vec![(1, 1.0)]), (Network::Mlp, vec![])] {
        let mut rng = Rng::seed_from_u64(0);
        let config = LearnerConfig { update_every: 1000, fixed_steps: FixedSteps::Skip, network, ..Default::default() };
        let mut l = Learner::new(set.clone(), 1, config, &mut rng);
        l.episodes = 1;
        l.learns = true;
        l.run_episode(&mut Steps(0), &mut rng).unwrap();
        assert_eq!(l.trace.input(0), &[], "{network:?}: nothing ended before the first choice");
        assert_eq!(l.trace.input(1), expected.as_slice(), "{network:?}");
    }
}

/// Learned OOIs: every option may start anywhere, and the top level's
/// input carries the option that just ended in a block of its own, after
/// the running option's one-hot (none at the episode's start); an option's
/// own steps read only the running option. `policy(x, None, previous)` is
/// the network at that same input.
#[test]
fn learned_oois_give_the_top_level_the_previous_option() {
    let mut rng = Rng::seed_from_u64(3);
    let set = OptionSet::random_oois(4, 3, &mut rng).with_learned_oois();
    assert!(set.learned_oois());
    assert!(!set.without_oois().learned_oois(), "without OOIs, no memory");
    assert_eq!(OptionSet::learned_controller(4, 3).without_oois().n_option_inputs(), 4);
    let mut mask = vec![0.0; set.n_outputs()];
    for previous in [None, Some(0), Some(3)] {
        assert_eq!(set.top_mask(Some(5), previous, &mut mask), 4, "every option after {previous:?}");
    }
    let config = LearnerConfig { hidden: 8, update_every: 1000, ..Default::default() };
    let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 40, ..Default::default() });
    let nf = env.n_features() as u32;
    let mut l = Learner::new(set.clone(), env.n_features(), config, &mut rng);
    assert_eq!(l.actor_shape().0, env.n_features() + 8, "features, running option, previous option");
    l.episodes = 1;
    l.learns = true;
    l.run_episode(&mut env, &mut rng).unwrap();
    let (mut previous, mut running, mut tops) = (None, None, 0);
    for e in 0..l.trace.len() {
        let options: Vec<u32> = l.trace.input(e).iter().map(|&(i, _)| i).filter(|&i| i >= nf).collect();
        match set.output(l.trace.chosen[e] as usize) {
            Output { choice: Choice::Option(o), .. } => {
                let expected: Vec<u32> = previous.map(|p: usize| nf + 4 + p as u32).into_iter().collect();
                assert_eq!(options, expected, "entry {e}: the top level after {previous:?}");
                running = Some(o);
                tops += 1;
            }
            Output { end, .. } => {
                assert_eq!(options, [nf + running.unwrap() as u32], "entry {e}: inside the running option");
                if end {
                    previous = running;
                }
            }
        }
    }
    assert!(tops >= 3, "several options ran ({tops})");
    // The policy at (x, after ω3) is the network's at x ++ 0 ++ one-hot(ω3).
    let mut obs = Observation { features: vec![0.0; env.n_features()], index: Some(7) };
    obs.features[7] = 1.0;
    let m = set.n_outputs();
    let (mut p, mut q) = (vec![0.0; m], vec![0.0; m]);
    l.policy(&obs, None, Some(2), &mut p);
    l.policy(&obs, None, Some(1), &mut q);
    assert_ne!(p, q, "the previous option changes the top level's choice");
    let (mut h, mut z) = (vec![0.0; 8], vec![0.0; m]);
    actor_mlp(&l).forward(&[(7, 1.0), (nf + 4 + 2, 1.0)], &mut h, &mut z);
    let yhat: Vec<f64> = z[..4].iter().map(|&z| 1.0 / (1.0 + (-z as f64).exp())).collect();
    let s: f64 = yhat.iter().sum();
    for j in 0..4 {
        assert!((p[j] as f64 - yhat[j] / s).abs() < 1e-6, "output {j}");
    }
}

/// `reward_scaling = "returns"` divides the rewards by the running standard
/// deviation of the returns: a task whose rewards are 100 times larger then
/// trains the same policy and the same critic (up to rounding), with either
/// rule. Without it the critic fits values 100 times larger (Adam makes the
/// policy's step nearly independent of the unit, not the critic's fit).
#[test]
fn reward_scaling_makes_the_reward_unit_irrelevant() {
    struct Scaled(Chain, f32);
    impl Environment for Scaled {
        fn name(&self) -> &'static str {
            "scaled-chain"
        }
        fn n_features(&self) -> usize {
            1
        }
        fn n_actions(&self) -> usize {
            1
        }
        fn n_observations(&self) -> Option<usize> {
            Some(1)
        }
        fn reset(&mut self, rng: &mut Rng, o: &mut Observation) {
            self.0.reset(rng, o)
        }
        fn step(&mut self, a: usize, rng: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
            let s = self.0.step(a, rng, o)?;
            Ok(Step { reward: s.reward * self.1, ..s })
        }
    }
    let mut rng = Rng::seed_from_u64(0);
    let set = OptionSet::random_oois(2, 1, &mut rng);
    for algorithm in [Algorithm::Reinforce, Algorithm::Ppo] {
        let (rollout, minibatch) = match algorithm {
            Algorithm::Ppo => (Some(16), Some(8)),
            Algorithm::Reinforce => (None, None),
        };
        let config = |scaling| LearnerConfig {
            hidden: 4,
            update_every: 2,
            algorithm,
            rollout,
            minibatch,
            reward_scaling: scaling,
            ..Default::default()
        };
        let train = |scale: f32, scaling| {
            let mut rng = Rng::seed_from_u64(1);
            let mut l = Learner::new(set.clone(), 1, config(scaling), &mut rng);
            let mut env = Scaled(Chain(0), scale);
            for _ in 0..40 {
                l.run_episode(&mut env, &mut rng).unwrap();
            }
            let obs = Observation { features: vec![1.0], index: Some(0) };
            [l.actor_params().to_vec(), l.critic_params().to_vec(), vec![l.value(&obs, None)]]
        };
        let gap = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        let (a, b) = (train(1.0, Some(RewardScaling::Returns)), train(100.0, Some(RewardScaling::Returns)));
        for (net, (x, y)) in ["policy", "critic"].iter().zip(a.iter().zip(&b)) {
            let worst = gap(x, y);
            assert!(worst < 1e-3, "{algorithm:?}: the unit changed the {net} by {worst}");
        }
        // Without it, the critic's value in the task's unit lags behind
        // returns 100 times larger.
        let (c, d) = (train(1.0, None), train(100.0, None));
        let (v1, v100) = (c[2][0], d[2][0] / 100.0);
        assert!((v1 - v100).abs() > 0.1 * v1.abs(), "{algorithm:?}: V {v1} against {v100} (in units of 100)");
    }
}

fn learner_with_learned_options(seed: u64) -> (Learner, TreeMaze, Rng) {
    let mut rng = Rng::seed_from_u64(seed);
    let set = OptionSet::random_oois(4, 3, &mut rng);
    let config = LearnerConfig { hidden: 8, update_every: 1000, ..Default::default() };
    let env = TreeMaze::new(TreeMazeConfig { max_steps: 12, ..Default::default() });
    let l = Learner::new(set, env.n_features(), config, &mut rng);
    (l, env, rng)
}

/// The policy is σ(z) ∘ mask / Σ, computed here from the network's
/// logits and the option set's mask, independently of `policy`.
#[test]
fn policy_is_the_masked_normalised_sigmoid() {
    let (mut l, _, _) = learner_with_learned_options(3);
    let mut obs = Observation { features: vec![0.0; 40], index: Some(7) };
    obs.features[7] = 1.0;
    let m = l.options().n_outputs();
    let mut p = vec![0.0; m];
    for (option, previous) in [(None, None), (None, Some(2)), (Some(1), None)] {
        l.policy(&obs, option, previous, &mut p);
        let mut mask = vec![0.0; m];
        match option {
            None => l.options().top_mask(Some(7), previous, &mut mask),
            Some(o) => l.options().option_mask(o, Some(7), &mut mask),
        };
        let mut input = vec![(7u32, 1.0f32)];
        if let Some(o) = option {
            input.push((40 + o as u32, 1.0));
        }
        let mut h = vec![0.0; 8];
        let mut z = vec![0.0; m];
        actor_mlp(&l).forward(&input, &mut h, &mut z);
        let yhat: Vec<f64> = z.iter().zip(&mask).map(|(z, m)| *m as f64 / (1.0 + (-*z as f64).exp())).collect();
        let s: f64 = yhat.iter().sum();
        for j in 0..m {
            assert!((p[j] as f64 - yhat[j] / s).abs() < 1e-6, "output {j}");
            if mask[j] == 0.0 {
                assert_eq!(p[j], 0.0);
            }
        }
        assert!((p.iter().sum::<f32>() - 1.0).abs() < 1e-5);
        if option.is_none() {
            // The top level picks only options and never ends.
            assert!(p[4..].iter().all(|&x| x == 0.0));
        }
    }
}

/// An LSTM's `policy` reads each call as the next decision: the same
/// call twice answers from two states, and `reset_policy` starts over.
#[test]
fn lstm_policy_is_stateful_until_reset() {
    for lstm_input in [LstmInput::Recurrent, LstmInput::Window] {
        let mut rng = Rng::seed_from_u64(3);
        let set = OptionSet::random_oois(4, 3, &mut rng);
        let config = LearnerConfig { network: Network::Lstm, lstm_units: 6, lstm_input, ..Default::default() };
        let mut l = Learner::new(set, 40, config, &mut rng);
        let mut obs = Observation { features: vec![0.0; 40], index: Some(7) };
        obs.features[7] = 1.0;
        let m = l.options().n_outputs();
        let (mut first, mut second, mut again) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        l.policy(&obs, Some(1), None, &mut first);
        l.policy(&obs, Some(1), None, &mut second);
        l.reset_policy();
        l.policy(&obs, Some(1), None, &mut again);
        assert_ne!(first, second, "{lstm_input:?}: the second call reads the state the first left");
        assert_eq!(first, again, "{lstm_input:?}: reset_policy starts from the zero state");
    }
}

/// Decisions are sampled with the policy's probabilities.
#[test]
fn sampling_follows_the_policy() {
    let (mut l, _, mut rng) = learner_with_learned_options(4);
    let mut obs = Observation { features: vec![0.0; 40], index: Some(3) };
    obs.features[3] = 1.0;
    let m = l.options().n_outputs();
    let mut p = vec![0.0; m];
    l.policy(&obs, Some(0), None, &mut p);
    let mut counts = vec![0usize; m];
    let n = 60_000;
    let mut mask = vec![0.0; m];
    assert!(l.options().option_mask(0, Some(3), &mut mask) > 1);
    for _ in 0..n {
        let mut recording = Recording {
            learned_oois: super::learned_oois(l.hierarchy.options()),
            actor: l.actor.as_mut(),
            trace: &mut l.trace,
            input: &mut l.input,
            out: &mut l.out,
            n_features: l.n_features,
            config: &l.config,
            episode: 0,
            folded: false,
            heads: &l.heads,
            theta: &mut l.theta,
        };
        let k = recording.sample(&obs, At { option: Some(0), previous: None }, &mask, &mut rng).unwrap();
        counts[k] += 1;
    }
    for j in 0..m {
        let f = counts[j] as f32 / n as f32;
        // 4.5 standard deviations of a binomial frequency.
        let tol = 4.5 * (p[j] * (1.0 - p[j]) / n as f32).sqrt() + 1e-6;
        assert!((f - p[j]).abs() <= tol, "output {j}: frequency {f}, probability {}", p[j]);
    }
}

/// The actor's gradient against central differences of the loss
/// −1/(N·M) Σ_e A_e log(y_e[k_e] + 1e-8) recomputed from scratch, over a
/// batch with learned top-level and option decisions.
#[test]
fn actor_gradient_matches_finite_differences() {
    for normalisation in [Normalisation::Decision, Normalisation::Batch] {
        check_actor_gradient(normalisation);
    }
}

fn check_actor_gradient(normalisation: Normalisation) {
    let (mut l, mut env, mut rng) = learner_with_learned_options(11);
    l.config.normalisation = normalisation;
    l.episodes = 1;
    for _ in 0..3 {
        l.run_episode(&mut env, &mut rng).unwrap();
    }
    let n = l.trace.len();
    let m = l.options().n_outputs();
    let learned: Vec<usize> = (0..n).filter(|&e| l.trace.slot[e] != NO_SLOT).collect();
    assert!(learned.len() > 5);
    let is_action = |e: usize| matches!(l.options().output(l.trace.chosen[e] as usize).choice, Choice::Action(_));
    assert!(learned.iter().any(|&e| is_action(e)), "option decisions are learned too");
    // Advantages from the critic, and masks from the stored decisions.
    let critic = critic_mlp(&l);
    let advantages: Vec<f64> = learned
        .iter()
        .map(|&e| {
            let mut h = vec![0.0; 8];
            let mut v = [0.0];
            critic.forward(l.trace.input(e), &mut h, &mut v);
            (l.trace.ret[e] - v[0]) as f64
        })
        .collect();
    let masks: Vec<Vec<f32>> = learned
        .iter()
        .map(|&e| {
            let s = l.trace.slot[e] as usize;
            l.trace.yhat[s * m..(s + 1) * m].iter().map(|&y| if y > 0.0 { 1.0 } else { 0.0 }).collect()
        })
        .collect();
    l.actor.zero_grad();
    l.actor_gradient();
    let analytic = l.actor.grads().to_vec();
    let actor = actor_mlp(&l);
    // Decision: y = ŷ / Σ_j ŷ_j per decision. Batch: y = ŷ / Σ_{e,j} ŷ_ej.
    let loss = |params: &[f64]| -> f64 {
        let yhats: Vec<Vec<f64>> = learned
            .iter()
            .enumerate()
            .map(|(i, &e)| {
                let z = mlp_f64(&actor, params, l.trace.input(e));
                z.iter().zip(&masks[i]).map(|(z, m)| *m as f64 / (1.0 + (-z).exp())).collect()
            })
            .collect();
        let batch: f64 = yhats.iter().flatten().sum();
        let mut total = 0.0;
        for (i, &e) in learned.iter().enumerate() {
            let s: f64 = match normalisation {
                Normalisation::Decision => yhats[i].iter().sum(),
                Normalisation::Batch => batch,
            };
            let k = l.trace.chosen[e] as usize;
            total -= advantages[i] * (yhats[i][k] / s + 1e-8).ln();
        }
        total / (n * m) as f64
    };
    let numeric = numeric_gradient_f64(&actor.params, loss);
    assert_gradients_match(&format!("actor, {normalisation:?}"), &analytic, &numeric, 1e-3, 1e-5);
}

/// A copy of the learner's memoryless policy network.
fn actor_mlp(l: &Learner) -> Mlp {
    let (n_in, hidden, n_out) = l.actor_shape();
    let mut net = Mlp::new(n_in, hidden, n_out, &mut Rng::seed_from_u64(0));
    net.params.copy_from_slice(l.actor_params());
    net
}

/// A copy of the learner's memoryless value network.
fn critic_mlp(l: &Learner) -> Mlp {
    let (n_in, hidden, _) = l.actor_shape();
    let mut net = Mlp::new(n_in, hidden, 1, &mut Rng::seed_from_u64(0));
    net.params.copy_from_slice(l.critic_params());
    net
}

/// `net`'s outputs at `x` in f64 with parameters `params` (the layout of
/// [`Mlp`]: input-major `W1`, `b1`, `W2`, `b2`), with libm's tanh.
fn mlp_f64(net: &Mlp, params: &[f64], x: &SparseInput) -> Vec<f64> {
    let (hd, od) = (net.hidden, net.output);
    let w1 = &params[hd.offset..hd.offset + hd.n_in * hd.n_out];
    let mut h = params[hd.offset + hd.n_in * hd.n_out..][..hd.n_out].to_vec();
    for &(i, v) in x {
        for j in 0..hd.n_out {
            h[j] += v as f64 * w1[i as usize * hd.n_out + j];
        }
    }
    h.iter_mut().for_each(|v| *v = v.tanh());
    let w2 = &params[od.offset..od.offset + od.n_in * od.n_out];
    let mut out = params[od.offset + od.n_in * od.n_out..][..od.n_out].to_vec();
    for i in 0..od.n_in {
        for k in 0..od.n_out {
            out[k] += h[i] * w2[i * od.n_out + k];
        }
    }
    out
}

/// Central differences in f64 (ε = 1e-6) of `loss` at `params`.
fn numeric_gradient_f64(params: &[f32], loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    numeric_gradient(params, 1e-6, loss)
}

/// Central differences of `loss` at `params` with step `eps`.
fn numeric_gradient(params: &[f32], eps: f64, loss: impl Fn(&[f64]) -> f64) -> Vec<f64> {
    let mut p: Vec<f64> = params.iter().map(|&x| x as f64).collect();
    (0..p.len())
        .map(|i| {
            let keep = p[i];
            p[i] = keep + eps;
            let up = loss(&p);
            p[i] = keep - eps;
            let down = loss(&p);
            p[i] = keep;
            (up - down) / (2.0 * eps)
        })
        .collect()
}

/// Every parameter's analytic gradient within `rtol` of the numeric
/// one, relative to the parameter's own gradient, with an absolute floor
/// of `floor` times the largest gradient (below which an f32
/// accumulation cannot be told from zero). A wrong sign fails wherever
/// the gradient is above twice the floor; returns how many are, and
/// requires them to be most of the non-zero gradients.
fn assert_gradients_match(what: &str, analytic: &[f32], numeric: &[f64], rtol: f64, floor: f64) -> usize {
    let scale = numeric.iter().fold(0.0f64, |a, g| a.max(g.abs()));
    assert!(scale > 0.0, "{what}: the gradient is zero");
    let atol = floor * scale;
    let (mut checked, mut relative) = (0, 0);
    for (i, (&a, &n)) in analytic.iter().zip(numeric).enumerate() {
        let err = (a as f64 - n).abs();
        assert!(
            err <= rtol * n.abs() + atol,
            "{what}: param {i}: analytic {a}, numeric {n} (relative error {:.2e})",
            err / n.abs()
        );
        checked += (n.abs() > 2.0 * atol) as usize;
        relative += (n.abs() * rtol >= atol) as usize;
    }
    // Most exact zeros are the weights of inputs the batch never saw.
    let nonzero = numeric.iter().filter(|&&n| n != 0.0).count();
    eprintln!("{what}: of {nonzero} non-zero gradients, {checked} above the floor, {relative} checked to {rtol:e}");
    assert!(checked * 2 > nonzero, "{what}: only {checked} of {nonzero} non-zero gradients above the floor");
    checked
}

/// The gradient the critic's `fit` applied, read back from its step:
/// with β1 = β2 = 0, ε = lr = 1, one Adam step moves each parameter by
/// −g / (|g| + 1). `l.config` must make the fit one step.
fn critic_fit_gradient(l: &mut Learner, rng: &mut Rng) -> Vec<f32> {
    let sgd = AdamConfig { learning_rate: 1.0, beta1: 0.0, beta2: 0.0, epsilon: 1.0 };
    l.critic_adam = Adam::new(l.critic_params().len(), sgd);
    let before = l.critic_params().to_vec();
    let trace = l.trace.clone();
    l.critic.fit(&trace, &l.config, &mut l.critic_adam, rng);
    before
        .iter()
        .zip(l.critic_params())
        .map(|(b, a)| {
            let step = (*a as f64 - *b as f64) as f32;
            -step / (1.0 - step.abs())
        })
        .collect()
}

/// The critic's gradient of the value loss (mean squared error to the
/// returns over a minibatch) against central differences in f64. With
/// β1 = β2 = 0, ε = lr = 1, one Adam step moves each parameter by
/// −g / (|g| + 1), which gives back the gradient `train_critic` used.
#[test]
fn critic_gradient_matches_finite_differences() {
    let (mut l, mut env, mut rng) = learner_with_learned_options(12);
    l.episodes = 1;
    for _ in 0..3 {
        l.run_episode(&mut env, &mut rng).unwrap();
    }
    let n = l.trace.len();
    assert!(n > 10);
    l.config.critic_epochs = 1;
    l.config.critic_batch = n;
    let before = critic_mlp(&l);
    let returns = l.trace.ret.clone();
    let inputs: Vec<Vec<(u32, f32)>> = (0..n).map(|e| l.trace.input(e).to_vec()).collect();
    let analytic = critic_fit_gradient(&mut l, &mut rng);
    let loss = |params: &[f64]| -> f64 {
        let se: f64 = (0..n).map(|e| (mlp_f64(&before, params, &inputs[e])[0] - returns[e] as f64).powi(2)).sum();
        se / n as f64
    };
    let numeric = numeric_gradient_f64(&before.params, loss);
    // The step is read back from f32 parameters of order 0.1–1, so its
    // absolute precision is about 1e-7: a relative floor of 1e-4.
    assert_gradients_match("critic", &analytic, &numeric, 1e-3, 1e-4);
}

/// The recurrent actor's gradient (backpropagation through each episode)
/// against central differences of the loss recomputed from scratch.
#[test]
fn recurrent_actor_gradient_matches_finite_differences() {
    let cases = [
        (Normalisation::Decision, LstmInput::Recurrent, Gate::Sigmoid),
        (Normalisation::Batch, LstmInput::Recurrent, Gate::Sigmoid),
        (Normalisation::Decision, LstmInput::Window, Gate::Sigmoid),
        (Normalisation::Batch, LstmInput::Window, Gate::Sigmoid),
        (Normalisation::Batch, LstmInput::Recurrent, Gate::HardSigmoid),
        (Normalisation::Batch, LstmInput::Window, Gate::HardSigmoid),
    ];
    for (normalisation, lstm_input, lstm_gate) in cases {
        let mut rng = Rng::seed_from_u64(13);
        let set = OptionSet::random_oois(3, 3, &mut rng);
        let config = LearnerConfig {
            network: Network::Lstm,
            lstm_units: 5,
            lstm_input,
            lstm_window: 4,
            lstm_gate,
            lstm_recurrent_init: RecurrentInit::Orthogonal,
            normalisation,
            update_every: 1000,
            ..Default::default()
        };
        let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 8, ..Default::default() });
        let mut l = Learner::new(set, env.n_features(), config, &mut rng);
        l.episodes = 1;
        for _ in 0..3 {
            l.run_episode(&mut env, &mut rng).unwrap();
        }
        let n = l.trace.len();
        let m = l.options().n_outputs();
        let (n_in, units, _) = l.actor_shape();
        let layer = Lstm { gate: lstm_gate, ..Lstm::new(n_in, units, 0) };
        let actor = LstmNet::with_layer(layer, m, &mut rng);
        let mut critic = LstmNet::with_layer(layer, 1, &mut rng);
        critic.params.copy_from_slice(l.critic_params());
        let actor_params = l.actor_params().to_vec();
        l.actor_gradient();
        let analytic = l.actor.grads().to_vec();
        let episodes: Vec<_> = l.trace.episodes().collect();
        assert_eq!(episodes.len(), 3);
        // The state at each entry through the reference LSTM (libm's
        // activations): over each episode, or each entry's padded window.
        let states = |net: &LstmNet, params: &[f32]| -> Vec<Vec<f32>> {
            let mut hs = vec![vec![]; n];
            for range in &episodes {
                let caches = lstm_reference::run(&net.lstm, params, range.clone().map(|e| l.trace.input(e)));
                for (e, c) in range.clone().zip(&caches) {
                    hs[e] = match lstm_input {
                        LstmInput::Recurrent => c.h.clone(),
                        LstmInput::Window => {
                            let first = range.start.max((e + 1).saturating_sub(4));
                            let pad = 4 - (e + 1 - first);
                            let empty: &SparseInput = &[];
                            let inputs = std::iter::repeat_n(empty, pad).chain((first..=e).map(|x| l.trace.input(x)));
                            lstm_reference::run(&net.lstm, params, inputs).pop().unwrap().h
                        }
                    };
                }
            }
            hs
        };
        let values: Vec<f64> = states(&critic, &critic.params)
            .iter()
            .map(|h| {
                let mut v = [0.0];
                critic.output(h, &mut v);
                v[0] as f64
            })
            .collect();
        let masks: Vec<Vec<f32>> = (0..n)
            .map(|e| match l.trace.slot[e] {
                NO_SLOT => vec![],
                s => {
                    l.trace.yhat[s as usize * m..(s as usize + 1) * m].iter().map(|&y| (y > 0.0) as u8 as f32).collect()
                }
            })
            .collect();
        let loss = |params: &[f32]| -> f64 {
            let mut net = actor.clone();
            net.params.copy_from_slice(params);
            let mut yhats: Vec<(usize, Vec<f64>)> = vec![];
            for (e, h) in states(&net, params).iter().enumerate() {
                if l.trace.slot[e] == NO_SLOT {
                    continue;
                }
                let mut z = vec![0.0; m];
                net.output(h, &mut z);
                yhats.push((e, z.iter().zip(&masks[e]).map(|(z, k)| *k as f64 / (1.0 + (-*z as f64).exp())).collect()));
            }
            let batch: f64 = yhats.iter().flat_map(|(_, y)| y).sum();
            let mut total = 0.0;
            for (e, y) in &yhats {
                let s = if normalisation == Normalisation::Batch { batch } else { y.iter().sum() };
                let k = l.trace.chosen[*e] as usize;
                total -= (l.trace.ret[*e] as f64 - values[*e]) * (y[k] / s + 1e-8).ln();
            }
            total / (n * m) as f64
        };
        let numeric =
            numeric_gradient(&actor_params, 2e-3, |p: &[f64]| loss(&p.iter().map(|&x| x as f32).collect::<Vec<f32>>()));
        // The LSTM runs in f32 here: differences of f32 losses over
        // 2ε = 4e-3 have a noise floor near 1e-4 of the largest gradient.
        let what = format!("{normalisation:?} {lstm_input:?} {lstm_gate:?}");
        assert_gradients_match(&what, &analytic, &numeric, 2e-2, 1e-3);
    }
}

/// The LSTM critics' fit: one Adam step (as in
/// `critic_gradient_matches_finite_differences`) over one minibatch of
/// every window of the batch (the padding chain shared), or over the
/// one episode of the batch, against central differences of the mean
/// squared error recomputed through the reference LSTM.
#[test]
fn lstm_critic_fit_matches_finite_differences() {
    for (lstm_input, episodes) in [(LstmInput::Window, 3), (LstmInput::Recurrent, 1)] {
        let mut rng = Rng::seed_from_u64(21);
        let set = OptionSet::random_oois(3, 3, &mut rng);
        let config = LearnerConfig {
            network: Network::Lstm,
            lstm_units: 4,
            lstm_input,
            lstm_window: 5,
            critic_epochs: 1,
            update_every: 1000,
            ..Default::default()
        };
        let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 9, ..Default::default() });
        let mut l = Learner::new(set, env.n_features(), config, &mut rng);
        l.episodes = 1;
        for _ in 0..episodes {
            l.run_episode(&mut env, &mut rng).unwrap();
        }
        let n = l.trace.len();
        l.config.critic_batch = n;
        let before = l.critic_params().to_vec();
        let (n_in, units, _) = l.actor_shape();
        let layer = Lstm::new(n_in, units, 0);
        let head = crate::nn::Dense::new(units, 1, layer.size());
        let trace = l.trace.clone();
        let analytic = critic_fit_gradient(&mut l, &mut rng);
        let loss = |params: &[f64]| -> f64 {
            let p: Vec<f32> = params.iter().map(|&x| x as f32).collect();
            let value = |inputs: Vec<&SparseInput>| {
                let h = lstm_reference::run(&layer, &p, inputs).pop().unwrap().h;
                let mut v = [0.0];
                head.forward_dense(&p, &h, &mut v);
                v[0] as f64
            };
            let se: f64 = (0..n)
                .map(|e| {
                    let start = trace.episode_of(e);
                    let first = match lstm_input {
                        LstmInput::Window => start.max((e + 1).saturating_sub(5)),
                        LstmInput::Recurrent => start,
                    };
                    let pad = if lstm_input == LstmInput::Window { 5 - (e + 1 - first) } else { 0 };
                    let empty: &SparseInput = &[];
                    let inputs = std::iter::repeat_n(empty, pad).chain((first..=e).map(|x| trace.input(x))).collect();
                    (value(inputs) - trace.ret[e] as f64).powi(2)
                })
                .sum();
            se / n as f64
        };
        // f32 forward passes: a wider step and looser tolerances than
        // the memoryless critic's f64 check.
        let numeric = numeric_gradient(&before, 2e-3, loss);
        assert_gradients_match(&format!("critic {lstm_input:?}"), &analytic, &numeric, 2e-2, 3e-4);
    }
}

/// One observation, two actions: action 0 earns 1, action 1 nothing.
struct Bandit;
impl Environment for Bandit {
    fn name(&self) -> &'static str {
        "bandit"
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
        o.set_one_hot(0);
    }
    fn step(&mut self, a: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        o.set_one_hot(0);
        Ok(Step { reward: if a == 0 { 1.0 } else { 0.0 }, terminated: true, truncated: false })
    }
}

/// A one-step bandit: option `a` earns 1, option `b` earns 0. The policy
/// must come to prefer `a` and the baseline must predict its return.
#[test]
fn learns_a_bandit_and_its_baseline() {
    let fixed = |name: &str, a| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Fixed(vec![a]),
        termination: Termination::Always,
    };
    let set = OptionSet::new(2, vec![fixed("a", 0), fixed("b", 1)], vec![InitiationSet::everywhere(2); 2]).unwrap();
    let mut rng = Rng::seed_from_u64(2);
    let mut l = Learner::new(set, 1, LearnerConfig { update_every: 1, ..Default::default() }, &mut rng);
    let mut env = Bandit;
    for _ in 0..1500 {
        l.run_episode(&mut env, &mut rng).unwrap();
    }
    let obs = Observation { features: vec![1.0], index: Some(0) };
    let mut p = vec![0.0; 8];
    l.policy(&obs, None, None, &mut p);
    assert!(p[0] > 0.9, "P(a) = {}", p[0]);
    let v = l.value(&obs, None);
    assert!((v - p[0]).abs() < 0.1, "V(top) = {v} for an expected return of {}", p[0]);
}

/// A learner sets the thread's floating-point mode itself: a subnormal
/// result is flushed to zero after `run_episode`, on a fresh thread that
/// did not flush before (as in a library user's own thread).
#[test]
fn run_episode_flushes_subnormals_on_its_thread() {
    std::thread::spawn(|| {
        let tiny = || std::hint::black_box(1e-30f32) * std::hint::black_box(1e-10f32);
        assert!(tiny() > 0.0, "a new thread keeps subnormals");
        let mut rng = Rng::seed_from_u64(0);
        let mut l = Learner::new(one_step_option(), 1, LearnerConfig::default(), &mut rng);
        l.run_episode(&mut Chain(0), &mut rng).unwrap();
        #[cfg(target_arch = "x86_64")]
        assert_eq!(tiny(), 0.0, "after run_episode subnormals are flushed");
    })
    .join()
    .unwrap();
}

#[test]
fn no_option_available_is_an_error_not_a_panic() {
    let o = OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![0]), termination: Termination::Always };
    let init = InitiationSet { at_start: true, after: vec![false], observations: None };
    let set = OptionSet::new(1, vec![o], vec![init]).unwrap();
    let mut rng = Rng::seed_from_u64(0);
    let mut l = Learner::new(set, 1, LearnerConfig::default(), &mut rng);
    let e = l.run_episode(&mut Chain(0), &mut rng).unwrap_err();
    assert!(e.to_string().contains("no option may start after option `o` ends"), "{e}");
}

/// PPO's advantages on a hand-worked episode: six decisions (choice, step,
/// choice, step, choice, step), rewards 1, 2, 3 at the steps. A choice
/// followed by its option's step is no time step (λ = 1 there); each
/// advantage is the explicit sum `Σ_l (Π_{i<l} d_{e+i} λ_{e+i}) δ_{e+l}`.
#[test]
fn gae_advantages_are_the_discounted_sum_of_td_errors() {
    let (gamma, lambda) = (0.9f32, 0.8f32);
    let mut rng = Rng::seed_from_u64(0);
    let config = LearnerConfig {
        gamma,
        algorithm: Algorithm::Ppo,
        gae_lambda: Some(lambda),
        rollout: Some(1000),
        ..Default::default()
    };
    let mut l = Learner::new(one_step_option(), 1, config, &mut rng);
    l.learns = true; // one fixed option learns nothing, but keep the trace to look at
    l.run_episode(&mut Chain(0), &mut rng).unwrap();
    assert_eq!(l.trace.len(), 6, "the rollout is not full: no update yet");
    let mut values = [0.0f32; 6];
    l.critic.evaluate(&l.trace, &mut |e, v| values[e] = v[0]);
    assert!(values.iter().all(|&v| v != 0.0));
    let (mut advantages, mut targets) = (vec![0.0; 6], vec![0.0; 6]);
    l.gae(&mut advantages, &mut targets);
    let reward = [0.0f64, 1.0, 0.0, 2.0, 0.0, 3.0];
    let d = [1.0, gamma, 1.0, gamma, 1.0, gamma];
    let lam = [1.0, lambda, 1.0, lambda, 1.0, lambda];
    let value = |e: usize| if e < 6 { values[e] as f64 } else { 0.0 };
    let delta = |e: usize| reward[e] + d[e] as f64 * value(e + 1) - value(e);
    for e in 0..6 {
        let (mut expected, mut weight) = (0.0f64, 1.0f64);
        for l in e..6 {
            expected += weight * delta(l);
            weight *= (d[l] * lam[l]) as f64;
        }
        assert!((advantages[e] as f64 - expected).abs() < 1e-5, "entry {e}: {} against {expected}", advantages[e]);
        assert!((targets[e] as f64 - expected - value(e)).abs() < 1e-5, "entry {e}: the target is A + V");
    }
}

/// PPO is deterministic (same seed, same weights) and learns the bandit:
/// option `a` earns 1, `b` nothing.
#[test]
fn ppo_learns_a_bandit_and_repeats_itself() {
    let fixed = |name: &str, a| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Fixed(vec![a]),
        termination: Termination::Always,
    };
    let set = OptionSet::new(2, vec![fixed("a", 0), fixed("b", 1)], vec![InitiationSet::everywhere(2); 2]).unwrap();
    let config = LearnerConfig {
        algorithm: Algorithm::Ppo,
        rollout: Some(64),
        minibatch: Some(16),
        epochs: Some(4),
        ..Default::default()
    };
    let train = || {
        let mut rng = Rng::seed_from_u64(2);
        let mut l = Learner::new(set.clone(), 1, config, &mut rng);
        for _ in 0..600 {
            l.run_episode(&mut Bandit, &mut rng).unwrap();
        }
        l
    };
    let (mut l, again) = (train(), train());
    assert_eq!(l.actor_params(), again.actor_params());
    assert_eq!(l.critic_params(), again.critic_params());
    let stats = l.last_update();
    assert!(stats.decisions >= 64 && stats.learned * 2 == stats.decisions, "{stats:?}");
    let obs = Observation { features: vec![1.0], index: Some(0) };
    let mut p = vec![0.0; 8];
    l.policy(&obs, None, None, &mut p);
    assert!(p[0] > 0.9, "P(a) = {}", p[0]);
}

/// Lanes change nothing of what the policy does: with a learning rate of 0
/// (the updates run, the weights stay), the episodes of lane `k` are, in
/// order, those of one environment run alone by the frozen policy from lane
/// `k`'s seed (the `k`-th `u64` drawn from the run's RNG), for either rule
/// and for an LSTM, whose state each lane carries on its own (one state
/// shared by the lanes would mix their episodes). Chunks of a run give the
/// episodes of the whole.
#[test]
fn lanes_run_the_episodes_of_single_runs_from_the_lanes_seeds() {
    for (algorithm, network) in
        [(Algorithm::Reinforce, Network::Mlp), (Algorithm::Ppo, Network::Mlp), (Algorithm::Ppo, Network::Lstm)]
    {
        let mut rng = Rng::seed_from_u64(11);
        let set = OptionSet::random_oois(4, 3, &mut rng);
        let ppo = algorithm == Algorithm::Ppo;
        let config = LearnerConfig {
            algorithm,
            network,
            learning_rate: 0.0,
            hidden: 8,
            lstm_units: 4,
            update_every: 3,
            rollout: ppo.then_some(40),
            minibatch: ppo.then_some(8),
            epochs: ppo.then_some(2),
            ..Default::default()
        };
        let make_env = || TreeMaze::new(TreeMazeConfig { max_steps: 12, ..Default::default() });
        let mut l = Learner::new(set, make_env().n_features(), config, &mut rng);
        let frozen = l.frozen();
        let n = 3;
        let seeds: Vec<u64> = {
            let mut r = rng.clone();
            (0..n).map(|_| r.random::<u64>()).collect()
        };
        let mut lanes = l.lanes(n, &mut rng);
        let mut envs: Vec<Box<dyn Environment>> = (0..n).map(|_| Box::new(make_env()) as _).collect();
        let mut by_lane = vec![vec![]; n];
        for chunk in [7, 1, 52] {
            l.run_lanes(&mut lanes, &mut envs, chunk, &mut rng, &mut |k, ep| {
                by_lane[k].push(ep);
                Ok(())
            })
            .unwrap();
        }
        assert_eq!(l.episodes(), 60);
        assert!(l.actor_adam.steps() > 0, "{algorithm:?}: updates ran");
        for (k, episodes) in by_lane.iter().enumerate() {
            assert!(episodes.len() >= 10, "{algorithm:?}: lane {k} ended {} episodes", episodes.len());
            let mut alone = frozen.clone();
            let (mut env, mut r) = (make_env(), Rng::seed_from_u64(seeds[k]));
            let expected: Vec<Episode> =
                (0..episodes.len()).map(|_| alone.run_episode(&mut env, &mut r).unwrap()).collect();
            assert_eq!(episodes, &expected, "{algorithm:?} {network:?}, lane {k}");
        }
    }
}

/// Lanes driven through their public accessors, as the Python crate's
/// vector envs drive them: a lane runs no episode until its first action,
/// then runs one until a step ends it; each lane acts on the observation
/// written into it (a fixed option acting by the observation's index: the
/// action is the index written into that lane, not another lane's).
#[test]
fn lanes_act_on_the_observation_written_into_them() {
    let o =
        OptionDef { name: "o".into(), policy: OptionPolicy::Fixed(vec![2, 0, 1]), termination: Termination::Always };
    let set = OptionSet::new(3, vec![o], vec![InitiationSet::everywhere(1)]).unwrap();
    let mut rng = Rng::seed_from_u64(5);
    let mut l = Learner::new(set, 3, LearnerConfig::default(), &mut rng);
    assert!(l.lanes(0, &mut rng).is_empty());
    let mut lanes = l.lanes(2, &mut rng);
    assert!(!lanes.is_empty());
    assert_eq!(lanes.len(), 2);
    for round in 0..3 {
        for k in 0..2 {
            let index = (k + round) % 3;
            let obs = lanes.observation_mut(k);
            obs.features = (0..3).map(|i| (i == index) as u8 as f32).collect();
            obs.index = Some(index);
            assert_eq!(lanes.running(k), round > 0, "round {round}, lane {k}");
            assert_eq!(l.lane_act(&mut lanes, k).unwrap(), [2, 0, 1][index], "round {round}, lane {k}");
            assert!(lanes.running(k));
        }
        for k in 0..2 {
            let ended = l.lane_step(&mut lanes, k, 1.0, round == 2, &mut rng).unwrap();
            assert_eq!(ended.is_some(), round == 2);
            assert_eq!(lanes.running(k), round < 2);
        }
    }
}
