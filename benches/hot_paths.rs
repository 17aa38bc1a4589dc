//! The hot paths of training: acting (a forward pass on a one-hot input),
//! the update (Adam over a network), and a whole TreeMaze ooi-14 episode with
//! its share of updates. `forward_dense_input` is the baseline of
//! `forward_one_hot`: the same network multiplying the full input vector, as
//! a framework would; compare the two in the same run.
//!
//! The Khepera simulation: `khepera_step` is one primitive step (motion,
//! walls, camera over three markers, QR codes, noise) under a fixed action
//! cycle; its baseline `object_gathering_step` is the one-step abstraction
//! the published curves used. `khepera_go_to_green_step` adds the closed-loop
//! option's controller and mask, as training runs it.
//!
//! Khepera on wheel speeds: `khepera_expert_episode` and
//! `khepera_continuous_expert_episode` are whole episodes of object
//! gathering's expert top level over the closed-loop options, discrete
//! `khepera-12` and `khepera-continuous-12` at 0.2 m/s, from the same seeds
//! (no learner): their ratio is the continuous simulation's cost per
//! episode, in the same run.
//!
//! Explicit POMDPs: `pomdp_read_tiger` and `pomdp_read_tag` parse the text
//! of Tiger and of Pineau's Tag (870 states, `tests/data/pomdp/tag.pomdp`,
//! from `scripts/tag.py`); `pomdp_tiger_step` and `pomdp_tag_step` are one
//! environment step (sample s′, sample x, look R up) under a cycle of
//! actions.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ooi::action::ContinuousEnvironment;
use ooi::envs::{
    Khepera, KheperaActions, KheperaConfig, KheperaContinuous, ObjectGathering, ObjectGatheringConfig, TreeMaze,
    TreeMazeConfig,
};
use ooi::nn::lstm_reference::{self, StepCache};
use ooi::nn::{Adam, AdamConfig, LstmNet, Mlp, ZERO_STATE};
use ooi::{option_sets, Environment, Learner, LearnerConfig, Observation, Rng};
use rand::SeedableRng;

fn benches(c: &mut Criterion) {
    ooi::nn::flush_subnormals();
    let mut rng = Rng::seed_from_u64(1);
    // TreeMaze ooi-14: 40 observation features + 14 options, 100 hidden, 34 outputs.
    let net = Mlp::new(54, 100, 34, &mut rng);
    let mut h = vec![0.0; 100];
    let mut out = vec![0.0; 34];
    let one_hot = [(7u32, 1.0f32), (45, 1.0)];
    c.bench_function("forward_one_hot", |b| b.iter(|| net.forward(black_box(&one_hot), &mut h, &mut out)));
    let dense: Vec<(u32, f32)> = (0..54).map(|i| (i, if i == 7 || i == 45 { 1.0 } else { 0.0 })).collect();
    c.bench_function("forward_dense_input", |b| b.iter(|| net.forward(black_box(&dense), &mut h, &mut out)));

    let mut critic = Mlp::new(54, 100, 1, &mut rng);
    let mut adam = Adam::new(critic.params().len(), AdamConfig::default());
    let mut v = [0.0];
    let mut dh = vec![0.0; 100];
    c.bench_function("critic_minibatch_of_10", |b| {
        b.iter(|| {
            for i in 0..10u32 {
                let x = [(i, 1.0f32), (40 + i % 14, 1.0)];
                critic.forward(&x, &mut h, &mut v);
                critic.backward(&x, &h, &[0.2 * (v[0] - 1.0)], &mut dh);
            }
            let (params, grads) = critic.params_grads_mut();
            adam.step(params, grads);
        })
    });

    // LSTM over options, 20 units, TreeMaze-sized inputs and outputs. Each
    // bench has its `_reference` baseline: the plain implementation the
    // crate used before the tape (a cache allocated per step, libm's
    // activations), in the same run.
    let mut lstm = LstmNet::new(54, 20, 34, &mut rng);
    let mut tape = lstm.tape();
    let mut state = ZERO_STATE;
    c.bench_function("lstm20_act_step", |b| {
        b.iter(|| {
            // A batch of 1,000 decisions, then the tape starts again.
            if tape.len() == 1000 {
                tape.clear();
                state = ZERO_STATE;
            }
            state = lstm.push(&mut tape, black_box(&one_hot), state);
            lstm.output(tape.h(state), &mut out);
        })
    });
    let mut cache = StepCache::new(20);
    c.bench_function("lstm20_act_step_reference", |b| {
        b.iter(|| {
            let mut next = StepCache::new(20);
            next.h_prev.copy_from_slice(&cache.h);
            next.c_prev.copy_from_slice(&cache.c);
            lstm_reference::step(&lstm.lstm, lstm.params(), black_box(&one_hot), &mut next);
            lstm.output(&next.h, &mut out);
            cache = next;
        })
    });
    let inputs: Vec<[(u32, f32); 2]> = (0..50u32).map(|t| [(t % 40, 1.0), (40 + t % 14, 1.0)]).collect();
    let douts: Vec<Vec<f32>> = (0..50).map(|t| vec![0.01 * (t % 3) as f32; 34]).collect();
    let mut lstm_adam = Adam::new(lstm.params().len(), AdamConfig::default());
    c.bench_function("lstm20_update_50_steps", |b| {
        b.iter(|| {
            // Forward through the episode, output gradients at every step,
            // backpropagation through time, one Adam step.
            tape.clear();
            let mut t = ZERO_STATE;
            for (x, d) in inputs.iter().zip(&douts) {
                t = lstm.push(&mut tape, x, t);
                lstm.backward_output(&mut tape, t, d);
            }
            lstm.backward_to(&mut tape, 0);
            let (params, grads) = lstm.params_grads_mut();
            lstm_adam.step(params, grads);
        })
    });
    let mut dh = vec![0.0; 20];
    // The layers' shapes, apart from the parameters borrowed mutably below.
    let (layer, head) = (lstm.lstm, lstm.head);
    c.bench_function("lstm20_update_50_steps_reference", |b| {
        b.iter(|| {
            let (params, grads) = lstm.params_grads_mut();
            let caches = lstm_reference::run(&layer, params, inputs.iter().map(|x| x.as_slice()));
            let dhs: Vec<Vec<f32>> = caches
                .iter()
                .zip(&douts)
                .map(|(c, d)| {
                    head.backward_dense(params, grads, &c.h, d, &mut dh);
                    dh.clone()
                })
                .collect();
            let refs: Vec<&[(u32, f32)]> = inputs.iter().map(|x| x.as_slice()).collect();
            lstm_reference::backward_sequence(&layer, params, grads, &refs, &caches, &dhs);
            lstm_adam.step(params, grads);
        })
    });

    let config = TreeMazeConfig::default();
    let mut env = TreeMaze::new(config);
    let mut learner =
        Learner::new(option_sets::treemaze::fourteen(&config), env.n_features(), LearnerConfig::default(), &mut rng);
    c.bench_function("treemaze_ooi14_episode", |b| b.iter(|| learner.run_episode(&mut env, &mut rng).unwrap()));

    let mut og = ObjectGathering::new(ObjectGatheringConfig::default());
    let mut obs = Observation::for_env(&og);
    og.reset(&mut rng, &mut obs);
    let mut t = 0usize;
    c.bench_function("object_gathering_step", |b| {
        b.iter(|| {
            t += 1;
            if og.step(black_box(t % 3), &mut rng, &mut obs).unwrap().done() {
                og.reset(&mut rng, &mut obs);
            }
        })
    });
    let mut kh = Khepera::new(KheperaConfig::default());
    let mut obs = Observation::for_env(&kh);
    kh.reset(&mut rng, &mut obs);
    c.bench_function("khepera_step", |b| {
        b.iter(|| {
            t += 1;
            // Mostly forward, a turn every fourth step: it wanders and bumps.
            let a = [0, 0, 0, 1 + (t / 4) % 2][t % 4];
            if kh.step(black_box(a), &mut rng, &mut obs).unwrap().done() {
                kh.reset(&mut rng, &mut obs);
            }
        })
    });
    let set = option_sets::khepera::twelve();
    let mut mask = vec![0.0; set.n_outputs()];
    kh.reset(&mut rng, &mut obs);
    c.bench_function("khepera_go_to_green_step", |b| {
        b.iter(|| {
            // G1 (option 4) until it ends, then R1 (option 0) back, and again.
            t += 1;
            let option = if (t / 130) % 2 == 0 { 4 } else { 0 };
            set.option_mask_at(option, &obs, &mut mask);
            let k = mask.iter().position(|&m| m > 0.0).unwrap();
            let ooi::options::Choice::Action(a) = set.output(k).choice else { unreachable!() };
            if kh.step(a, &mut rng, &mut obs).unwrap().done() {
                kh.reset(&mut rng, &mut obs);
            }
        })
    });
}

fn pomdp_benches(c: &mut Criterion) {
    let tiger = ooi::pomdp::BUILT_IN[0].1;
    let tag = include_str!("../tests/data/pomdp/tag.pomdp");
    c.bench_function("pomdp_read_tiger", |b| b.iter(|| ooi::pomdp::Pomdp::parse(black_box(tiger)).unwrap()));
    for (name, text) in [("tiger", tiger), ("tag", tag)] {
        let model = match ooi::pomdp::Pomdp::parse(text) {
            Ok(m) => std::sync::Arc::new(m),
            Err(e) => {
                println!("pomdp {name}: not read ({e}); no read or step bench");
                continue;
            }
        };
        if name == "tag" {
            c.bench_function("pomdp_read_tag", |b| b.iter(|| ooi::pomdp::Pomdp::parse(black_box(text)).unwrap()));
        }
        let mut env = ooi::pomdp::PomdpEnv::new(model.clone(), usize::MAX);
        let mut rng = Rng::seed_from_u64(3);
        let mut obs = Observation::for_env(&env);
        env.reset(&mut rng, &mut obs);
        let n = model.actions.len();
        let mut t = 0usize;
        c.bench_function(&format!("pomdp_{name}_step"), |b| {
            b.iter(|| {
                t += 1;
                env.step(black_box(t % n), &mut rng, &mut obs).unwrap()
            })
        });
    }
}

/// Exact values and bounds on the largest file of the tests (Tag: 870
/// states, 5 actions, 30 observations): QMDP, FIB, Perseus over 100
/// beliefs, and the exact value of 4 options with a uniform top level and
/// uniform actions ending with probability ½ (104,400 unknowns: value
/// iteration), what `ooi evaluate --agent` solves for a random-4 agent.
fn value_benches(c: &mut Criterion) {
    use ooi::bounds::{fib, perseus, qmdp, Horizon, PerseusSettings};
    use ooi::evaluate::{evaluate_decisions, Decisions, Solver};
    let tag = ooi::pomdp::Pomdp::parse(include_str!("../tests/data/pomdp/tag.pomdp")).expect("tag reads");
    let h = Horizon { gamma: tag.discount, steps: None };
    let mut g = c.benchmark_group("values_tag");
    g.sample_size(10);
    g.bench_function("qmdp", |b| b.iter(|| qmdp(black_box(&tag), h).unwrap()));
    g.bench_function("fib", |b| b.iter(|| fib(black_box(&tag), h).unwrap()));
    let settings = PerseusSettings { beliefs: 100, ..Default::default() };
    g.bench_function("perseus_100_beliefs", |b| b.iter(|| perseus(black_box(&tag), h, settings).unwrap()));
    let (no, na, nw) = (tag.observations.len(), tag.actions.len(), 4);
    let uniform = Some(vec![1.0 / nw as f64; nw]);
    let d = Decisions {
        names: (0..nw).map(|w| format!("o{w}")).collect(),
        top: vec![vec![uniform; nw + 1]; no],
        step: vec![vec![(0..na).map(|a| (a, 1.0 / na as f64, 0.5)).collect(); no]; nw],
    };
    g.bench_function("exact_value_random_4", |b| {
        b.iter(|| evaluate_decisions(&tag, black_box(&d), Solver::Auto).unwrap())
    });
    g.finish();
    // The sawtooth search's time to the default gap 0.001 on the shipped
    // Tiger (QMDP, FIB, Perseus and the trials; ooi bounds' whole work).
    let tiger = ooi::pomdp::Pomdp::parse(include_str!("../pomdps/tiger.pomdp")).expect("tiger reads");
    let ht = Horizon { gamma: tiger.discount, steps: None };
    let s = ooi::bounds::SearchSettings { seconds: 60.0, gap: 1e-3, ..Default::default() };
    let mut g = c.benchmark_group("bounds_search");
    g.sample_size(10);
    g.bench_function("tiger_to_gap_0.001", |b| {
        b.iter(|| ooi::bounds::search(black_box(&tiger), ht, &s, &mut |_| {}).unwrap())
    });
    g.finish();
}

/// One episode of the expert over `khepera-12` from `seed`; its steps.
fn discrete_expert_episode(env: &mut Khepera, seed: u64) -> usize {
    let (set, mu) = option_sets::khepera::expert("khepera-12").unwrap();
    let mut rng = Rng::seed_from_u64(seed);
    let mut obs = Observation::for_env(env);
    let mut mask = vec![0.0; set.n_outputs()];
    env.reset(&mut rng, &mut obs);
    let (mut previous, mut running) = (None, None);
    for t in 1.. {
        let j = *running.get_or_insert_with(|| mu.choose(obs.index, previous).unwrap());
        set.option_mask_at(j, &obs, &mut mask);
        let k = mask.iter().position(|&m| m > 0.0).unwrap();
        let out = set.output(k);
        let ooi::options::Choice::Action(a) = out.choice else { unreachable!() };
        if out.end {
            previous = running.take();
        }
        if env.step(a, &mut rng, &mut obs).unwrap().done() {
            return t;
        }
    }
    unreachable!()
}

/// One episode of the expert over `khepera-continuous-12` at `speed` from
/// `seed`; its steps.
fn continuous_expert_episode(env: &mut KheperaContinuous, speed: f32, seed: u64) -> usize {
    use ooi::options::parametric::ContinuousController;
    let (set, mu) = option_sets::khepera_continuous::expert("khepera-continuous-12").unwrap();
    let mut rng = Rng::seed_from_u64(seed);
    let mut obs = Observation { features: vec![0.0; env.n_features()], index: None };
    env.reset(&mut rng, &mut obs);
    let (mut previous, mut running) = (None, None);
    let mut action = [0.0; 2];
    for t in 1.. {
        let j = *running.get_or_insert_with(|| mu.choose(obs.index, previous).unwrap());
        let drive = option_sets::khepera_continuous::DriveTo { colour: j / 4 };
        drive.act(&obs.features, &[speed], &mut action);
        set.actions().clip(&mut action);
        if drive.ends(&obs.features, &[speed]) {
            previous = running.take();
        }
        if env.step(&action, &mut rng, &mut obs).unwrap().done() {
            return t;
        }
    }
    unreachable!()
}

fn khepera_continuous_benches(c: &mut Criterion) {
    let mut discrete = Khepera::new(KheperaConfig::default());
    let config = KheperaConfig { actions: KheperaActions::Continuous, ..Default::default() };
    let mut continuous = KheperaContinuous::new(config);
    let (mut seed, mut steps) = (0u64, [0usize; 2]);
    c.bench_function("khepera_expert_episode", |b| {
        b.iter(|| {
            seed += 1;
            steps[0] += discrete_expert_episode(&mut discrete, seed % 64);
        })
    });
    seed = 0;
    c.bench_function("khepera_continuous_expert_episode", |b| {
        b.iter(|| {
            seed += 1;
            steps[1] += continuous_expert_episode(&mut continuous, 0.2, seed % 64);
        })
    });
    let continuous_mean =
        (0..64).map(|k| continuous_expert_episode(&mut continuous, 0.2, k)).sum::<usize>() as f64 / 64.0;
    let discrete_mean = (0..64).map(|k| discrete_expert_episode(&mut discrete, k)).sum::<usize>() as f64 / 64.0;
    println!("khepera expert episodes over seeds 0–63: discrete {discrete_mean:.0} steps, continuous {continuous_mean:.0} steps");
    black_box(steps);
}

criterion_group!(hot_paths, benches, pomdp_benches, value_benches, khepera_continuous_benches);
criterion_main!(hot_paths);
