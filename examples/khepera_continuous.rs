//! A measuring harness for Khepera on continuous wheel speeds (issue 24,
//! docs/khepera-continuous.md), until the runner takes CACLA:
//!
//! ```text
//! cargo run --profile ci --example khepera_continuous -- speed [--episodes 200] [--max-steps 5000]
//! cargo run --profile ci --example khepera_continuous -- margin [--episodes 200] [--max-steps 5000]
//! cargo run --profile ci --example khepera_continuous -- train [--runs 4] [--episodes 3000]
//!     [--max-steps 5000] [--agents ooi,no-ooi,fixed:0.25,primitive] [--threads 2] [--seed 1]
//!     [--actor-lr 0.0001]
//! ```
//!
//! - `speed`: training episodes per second of CACLA over
//!   `khepera-continuous-12` against the paper's learner over discrete
//!   `khepera-12` (both `fixed_steps = "keep"`), one thread, the same run.
//! - `margin`: the expert top level with the cruising speed fixed by colour,
//!   over a grid: the best single speed against the best speed per marker,
//!   the margin a learned argument can win by.
//! - `train`: CACLA agents, each run seeded `seed + run`: `ooi` (learned
//!   argument, OOIs), `no-ooi`, `fixed:θ` (OOIs, the argument fixed at θ:
//!   `fixed:grid` is every θ of the grid) and `primitive` (a Gaussian policy
//!   over the wheels). Prints each agent's mean ± std over runs of the mean
//!   return of its last 10% of episodes, the learned speeds by colour, and
//!   the return of the expert top level with them (greedy arguments, the
//!   margin's 100 episodes: 5.37 at a fixed 0.2, 5.93 at the best per
//!   marker).

use ooi::action::ContinuousEnvironment;
use ooi::agent::{Cacla, CaclaConfig, FixedSteps, LearnerConfig, Network, Normalisation, SingleOption};
use ooi::envs::{Khepera, KheperaActions, KheperaConfig, KheperaContinuous};
use ooi::option_sets::khepera_continuous::{self as kc, DriveTo};
use ooi::options::parametric::{ContinuousController, ContinuousOptions};
use ooi::{option_sets, Environment, Learner, Observation, Rng};
use rand::SeedableRng;
use rayon::prelude::*;
use std::time::Instant;

/// The θ grid of the best fixed argument (m/s).
const GRID: [f32; 9] = [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5];

/// khepera.toml's learner, with the fixed steps kept (CACLA needs them).
fn learner() -> LearnerConfig {
    LearnerConfig {
        fixed_steps: FixedSteps::Keep,
        normalisation: Normalisation::Decision,
        single_option: SingleOption::Train,
        network: Network::Mlp,
        ..Default::default()
    }
}

fn config(max_steps: usize) -> KheperaConfig {
    KheperaConfig { max_steps, actions: KheperaActions::Continuous, ..Default::default() }
}

struct Args {
    mode: String,
    runs: usize,
    episodes: usize,
    max_steps: usize,
    agents: Vec<String>,
    threads: usize,
    seed: u64,
    /// CACLA's actor learning rate.
    actor_lr: f32,
}

fn args() -> Args {
    let mut a = Args {
        mode: String::new(),
        runs: 4,
        episodes: 3000,
        max_steps: 5000,
        agents: ["ooi", "no-ooi", "fixed:grid", "primitive"].map(String::from).to_vec(),
        threads: 2,
        seed: 1,
        actor_lr: CaclaConfig::default().learning_rate,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut value = || it.next().unwrap_or_else(|| fail(&format!("{k} needs a value")));
        let number = |v: String| v.parse::<usize>().unwrap_or_else(|_| fail(&format!("{k}: not a count: {v}")));
        match k.as_str() {
            "--runs" => a.runs = number(value()),
            "--episodes" => a.episodes = number(value()),
            "--max-steps" => a.max_steps = number(value()),
            "--threads" => a.threads = number(value()),
            "--seed" => a.seed = number(value()) as u64,
            "--agents" => a.agents = value().split(',').map(String::from).collect(),
            "--actor-lr" => {
                let v = value();
                a.actor_lr = v.parse().unwrap_or_else(|_| fail(&format!("--actor-lr: not a number: {v}")));
            }
            m if a.mode.is_empty() && !m.starts_with('-') => a.mode = m.into(),
            other => fail(&format!("unknown argument {other}")),
        }
    }
    a
}

fn fail(message: &str) -> ! {
    eprintln!("khepera_continuous: {message}");
    std::process::exit(2)
}

fn main() {
    let a = args();
    if let Err(e) = config(a.max_steps).check() {
        fail(&e.to_string());
    }
    rayon::ThreadPoolBuilder::new().num_threads(a.threads).build_global().expect("one global pool");
    match a.mode.as_str() {
        "speed" => speed(&a),
        "margin" => margin(&a),
        "train" => train(&a),
        _ => fail("the mode is speed, margin or train"),
    }
}

/// Episodes per second of both learners, one after the other on one thread.
fn speed(a: &Args) {
    let mut rng = Rng::seed_from_u64(a.seed);
    let mut env = KheperaContinuous::new(config(a.max_steps));
    let mut c = Cacla::new(kc::twelve(), kc_features(), learner(), CaclaConfig::default(), &mut rng).unwrap();
    let (mut steps, t) = (0, Instant::now());
    for _ in 0..a.episodes {
        steps += c.run_episode(&mut env, &mut rng).unwrap().length;
    }
    let continuous = a.episodes as f64 / t.elapsed().as_secs_f64();
    println!(
        "continuous ooi (CACLA, keep): {continuous:.1} episodes/s, {:.0} steps/episode",
        steps as f64 / a.episodes as f64
    );
    let discrete_config = KheperaConfig { max_steps: a.max_steps, ..Default::default() };
    let mut env = Khepera::new(discrete_config);
    let mut l = Learner::new(option_sets::khepera::twelve(), env.n_features(), learner(), &mut rng);
    let (mut steps, t) = (0, Instant::now());
    for _ in 0..a.episodes {
        steps += l.run_episode(&mut env, &mut rng).unwrap().length;
    }
    let discrete = a.episodes as f64 / t.elapsed().as_secs_f64();
    println!(
        "discrete ooi (REINFORCE, keep): {discrete:.1} episodes/s, {:.0} steps/episode",
        steps as f64 / a.episodes as f64
    );
    // The simulations alone, under the expert, from the same seeds.
    let mut env = KheperaContinuous::new(config(a.max_steps));
    let (mut steps, t) = (0, Instant::now());
    for e in 0..a.episodes {
        steps += expert_episode(&mut env, [0.2; 3], &mut Rng::seed_from_u64(e as u64)).1;
    }
    let (c_rate, c_steps) = (a.episodes as f64 / t.elapsed().as_secs_f64(), steps as f64 / a.episodes as f64);
    let mut env = Khepera::new(discrete_config);
    let (mut steps, t) = (0, Instant::now());
    for e in 0..a.episodes {
        steps += discrete_expert_episode(&mut env, &mut Rng::seed_from_u64(e as u64));
    }
    let (d_rate, d_steps) = (a.episodes as f64 / t.elapsed().as_secs_f64(), steps as f64 / a.episodes as f64);
    println!(
        "expert, simulations only: continuous at 0.2 m/s {c_rate:.0} episodes/s ({c_steps:.0} steps), discrete {d_rate:.0} episodes/s ({d_steps:.0} steps); ratio {:.2}",
        c_rate / d_rate
    );
}

/// One episode of the expert over discrete `khepera-12`; its steps.
fn discrete_expert_episode(env: &mut Khepera, rng: &mut Rng) -> usize {
    let (set, mu) = option_sets::khepera::expert("khepera-12").unwrap();
    let mut obs = Observation::for_env(env);
    let mut mask = vec![0.0; set.n_outputs()];
    env.reset(rng, &mut obs);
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
        if env.step(a, rng, &mut obs).unwrap().done() {
            return t;
        }
    }
    unreachable!()
}

fn kc_features() -> usize {
    ooi::envs::khepera_continuous::N_FEATURES
}

/// One episode of the expert top level with speed `theta[colour]`; the
/// return and the steps.
fn expert_episode(env: &mut KheperaContinuous, theta: [f32; 3], rng: &mut Rng) -> (f32, usize) {
    let (set, mu) = kc::expert("khepera-continuous-12").unwrap();
    let mut obs = Observation { features: vec![0.0; kc_features()], index: None };
    env.reset(rng, &mut obs);
    let (mut previous, mut running) = (None, None);
    let (mut ret, mut steps) = (0.0, 0);
    let mut action = [0.0; 2];
    loop {
        let j = *running.get_or_insert_with(|| mu.choose(obs.index, previous).expect("the expert always chooses"));
        let drive = DriveTo { colour: j / 4 };
        let speed = [theta[j / 4]];
        drive.act(&obs.features, &speed, &mut action);
        set.actions().clip(&mut action);
        let end = drive.ends(&obs.features, &speed);
        let s = env.step(&action, rng, &mut obs).unwrap();
        ret += s.reward;
        steps += 1;
        if end {
            previous = running.take();
        }
        if s.done() {
            return (ret, steps);
        }
    }
}

/// The expert's mean return with speeds `theta` over `episodes` episodes
/// (the same seeds for every `theta`).
fn expert_return(a: &Args, theta: [f32; 3]) -> (f64, f64) {
    let results: Vec<(f32, usize)> = (0..a.episodes)
        .into_par_iter()
        .map(|e| {
            let mut rng = Rng::seed_from_u64(a.seed * 1_000_003 + e as u64);
            expert_episode(&mut KheperaContinuous::new(config(a.max_steps)), theta, &mut rng)
        })
        .collect();
    let n = results.len() as f64;
    (results.iter().map(|r| r.0 as f64).sum::<f64>() / n, results.iter().map(|r| r.1 as f64).sum::<f64>() / n)
}

fn margin(a: &Args) {
    let t = Instant::now();
    println!("expert top level, {} episodes per cell, max_steps {}", a.episodes, a.max_steps);
    let mut single = (f64::MIN, 0.0);
    for &s in &GRID {
        let (r, steps) = expert_return(a, [s; 3]);
        println!("  one speed {s:.2}: return {r:.3}, {steps:.0} steps");
        if r > single.0 {
            single = (r, s);
        }
    }
    // Red and green share a floor; blue's bay is slippery.
    let mut pair = (f64::MIN, 0.0, 0.0);
    println!("  red = green speed (rows) × blue speed (columns):");
    for &rg in &GRID {
        let mut row = format!("  {rg:.2}:");
        for &b in &GRID {
            let (r, _) = expert_return(a, [rg, rg, b]);
            row += &format!(" {r:7.3}");
            if r > pair.0 {
                pair = (r, rg, b);
            }
        }
        println!("{row}");
    }
    println!(
        "best single speed {:.2}: {:.3}; best per marker (red/green {:.2}, blue {:.2}): {:.3}; margin {:.3} ({:.0} s)",
        single.1,
        single.0,
        pair.1,
        pair.2,
        pair.0,
        pair.0 - single.0,
        t.elapsed().as_secs_f64()
    );
}

/// An agent's options.
fn options_of(agent: &str) -> ContinuousOptions {
    match agent {
        "ooi" => kc::twelve(),
        "no-ooi" => kc::without_oois(&kc::twelve()),
        "primitive" => kc::primitive(),
        fixed => {
            let theta: f32 = fixed
                .strip_prefix("fixed:")
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| fail(&format!("unknown agent {fixed}")));
            kc::twelve().with_fixed_argument(&[theta]).unwrap_or_else(|e| fail(&e.to_string()))
        }
    }
}

struct RunResult {
    agent: String,
    last: f64,
    episodes_per_second: f64,
    /// Learned mean speed by colour, at the starts of the expert's options.
    speeds: [f32; 3],
    /// The expert top level's return with the learned mean arguments
    /// (greedy: no exploration), over the margin's 100 episodes.
    greedy: f64,
}

fn run(a: &Args, agent: &str, run: usize) -> RunResult {
    let mut rng = Rng::seed_from_u64(a.seed + run as u64);
    let mut env = KheperaContinuous::new(config(a.max_steps));
    let cacla = CaclaConfig { learning_rate: a.actor_lr, ..Default::default() };
    let mut c = Cacla::new(options_of(agent), kc_features(), learner(), cacla, &mut rng)
        .unwrap_or_else(|e| fail(&e.to_string()));
    let t = Instant::now();
    let tail = (a.episodes / 10).max(1);
    let mut sum = 0.0;
    for e in 0..a.episodes {
        let ep = c.run_episode(&mut env, &mut rng).unwrap_or_else(|e| fail(&e.to_string()));
        if e >= a.episodes - tail {
            sum += ep.ret as f64;
        }
    }
    let episodes_per_second = a.episodes as f64 / t.elapsed().as_secs_f64();
    let (speeds, greedy) = speeds(&mut c, a);
    RunResult { agent: agent.into(), last: sum / tail as f64, episodes_per_second, speeds, greedy }
}

/// The learned speed by colour (the actor's mean argument where the
/// expert's options start) and the expert's return with the mean
/// arguments, over the 100 episodes of `margin`'s seeds (NaN and 0 for an
/// agent without those options).
fn speeds(c: &mut Cacla, a: &Args) -> ([f32; 3], f64) {
    if c.options().options().len() != 12 {
        return ([f32::NAN; 3], 0.0);
    }
    let (_, mu) = kc::expert("khepera-continuous-12").unwrap();
    let mut env = KheperaContinuous::new(config(a.max_steps));
    let (mut sum, mut count) = ([0.0f32; 3], [0usize; 3]);
    let mut total = 0.0;
    for e in 0..100 {
        let mut rng = Rng::seed_from_u64(a.seed * 1_000_003 + e);
        let mut obs = Observation { features: vec![0.0; kc_features()], index: None };
        env.reset(&mut rng, &mut obs);
        let (mut previous, mut running) = (None, None);
        let (mut theta, mut action) = ([0.0], [0.0; 2]);
        loop {
            if running.is_none() {
                let j = mu.choose(obs.index, previous).unwrap();
                c.mean(&obs, j, &mut theta);
                sum[j / 4] += theta[0];
                count[j / 4] += 1;
                running = Some((j, theta));
            }
            let (j, theta) = running.unwrap();
            let drive = DriveTo { colour: j / 4 };
            drive.act(&obs.features, &theta, &mut action);
            c.options().actions().clip(&mut action);
            let end = drive.ends(&obs.features, &theta);
            let s = env.step(&action, &mut rng, &mut obs).unwrap();
            total += s.reward as f64;
            if s.done() {
                break;
            }
            if end {
                previous = Some(j);
                running = None;
            }
        }
    }
    ([0, 1, 2].map(|k| if count[k] > 0 { sum[k] / count[k] as f32 } else { f32::NAN }), total / 100.0)
}

fn train(a: &Args) {
    let agents: Vec<String> =
        a.agents
            .iter()
            .flat_map(|g| {
                if g == "fixed:grid" {
                    GRID.iter().map(|t| format!("fixed:{t}")).collect()
                } else {
                    vec![g.clone()]
                }
            })
            .collect();
    for g in &agents {
        options_of(g);
    }
    println!(
        "{} runs × {} episodes, max_steps {}, seed {}, actor learning rate {}",
        a.runs, a.episodes, a.max_steps, a.seed, a.actor_lr
    );
    let t = Instant::now();
    let jobs: Vec<(String, usize)> = agents.iter().flat_map(|g| (0..a.runs).map(move |r| (g.clone(), r))).collect();
    let results: Vec<RunResult> = jobs.par_iter().map(|(g, r)| run(a, g, *r)).collect();
    for g in &agents {
        let mine: Vec<&RunResult> = results.iter().filter(|r| &r.agent == g).collect();
        let n = mine.len() as f64;
        let mean = mine.iter().map(|r| r.last).sum::<f64>() / n;
        let std = (mine.iter().map(|r| (r.last - mean).powi(2)).sum::<f64>() / n).sqrt();
        let eps = mine.iter().map(|r| r.episodes_per_second).sum::<f64>() / n;
        let runs: Vec<String> = mine.iter().map(|r| format!("{:.2}", r.last)).collect();
        let greedy = mine.iter().map(|r| r.greedy).sum::<f64>() / n;
        let speeds: Vec<String> =
            (0..3).map(|k| format!("{:.3}", mine.iter().map(|r| r.speeds[k] as f64).sum::<f64>() / n)).collect();
        println!(
            "{g:>12}: last 10% {mean:7.3} ± {std:.3} (runs {}), speeds R/G/B {}, expert with these speeds {greedy:.3}, {eps:.1} episodes/s per run",
            runs.join(" "),
            speeds.join("/")
        );
    }
    println!("{:.0} s", t.elapsed().as_secs_f64());
}
