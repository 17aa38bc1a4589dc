//! The hot paths of training: acting (a forward pass on a one-hot input),
//! the update (Adam over a network), and a whole TreeMaze ooi-14 episode with
//! its share of updates. `forward_dense_input` is the baseline of
//! `forward_one_hot`: the same network multiplying the full input vector, as
//! a framework would; compare the two in the same run.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use ooi::envs::{TreeMaze, TreeMazeConfig};
use ooi::nn::{Adam, AdamConfig, Mlp};
use ooi::{option_sets, Environment, Learner, LearnerConfig, Rng};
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
    let mut adam = Adam::new(critic.params.len(), AdamConfig::default());
    let mut v = [0.0];
    let mut dh = vec![0.0; 100];
    c.bench_function("critic_minibatch_of_10", |b| {
        b.iter(|| {
            for i in 0..10u32 {
                let x = [(i, 1.0f32), (40 + i % 14, 1.0)];
                critic.forward(&x, &mut h, &mut v);
                critic.backward(&x, &h, &[0.2 * (v[0] - 1.0)], &mut dh);
            }
            adam.step(&mut critic.params, &mut critic.grads);
        })
    });

    let config = TreeMazeConfig::default();
    let mut env = TreeMaze::new(config);
    let mut learner =
        Learner::new(option_sets::treemaze::fourteen(&config), env.n_features(), LearnerConfig::default(), &mut rng);
    c.bench_function("treemaze_ooi14_episode", |b| b.iter(|| learner.run_episode(&mut env, &mut rng).unwrap()));
}

criterion_group!(hot_paths, benches);
criterion_main!(hot_paths);
