//! Learning to the published levels on fixed seeds, with short budgets.

use ooi::agent::Normalisation;
use ooi::env::EnvError;
use ooi::envs::{TreeMaze, TreeMazeConfig};
use ooi::experiment::{train_run, Experiment};
use ooi::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
use ooi::{option_sets, Environment, Learner, LearnerConfig, Observation, Rng, Step};
use rand::SeedableRng;

/// The seed of `learned_oois_solve_abab`.
const SEED: u64 = 1;

fn train(set: OptionSet, env: &mut dyn Environment, episodes: usize, seed: u64) -> Vec<f32> {
    train_with(set, env, LearnerConfig::paper(), episodes, seed)
}

fn train_with(
    set: OptionSet,
    env: &mut dyn Environment,
    config: LearnerConfig,
    episodes: usize,
    seed: u64,
) -> Vec<f32> {
    let mut rng = Rng::seed_from_u64(seed);
    let mut learner = Learner::new(set, env.n_features(), config, &mut rng);
    (0..episodes).map(|_| learner.run_episode(env, &mut rng).unwrap().ret).collect()
}

fn mean(xs: &[f32]) -> f32 {
    xs.iter().sum::<f32>() / xs.len() as f32
}

/// Mean return over the last `tail` of `episodes` episodes of the built-in
/// experiment's `agent`, run seed `seed`; `learning_rate` 0 gives the level
/// of the same agent learning nothing (its initial, near-uniform policy).
fn level(
    experiment: &str,
    agent: &str,
    change: impl Fn(&mut LearnerConfig),
    episodes: usize,
    tail: usize,
    seed: u64,
) -> f32 {
    let mut exp = Experiment::load(experiment).unwrap();
    let a = exp.agents.iter().position(|x| x.name == agent).unwrap();
    change(&mut exp.agents[a].learner);
    let hidden = ooi::progress::NoProgress;
    let (record, _, _) = train_run(&exp, a, episodes, seed, &hidden).unwrap();
    let m = mean(&record.returns[episodes - tail..]);
    eprintln!("{experiment} {agent} seed {seed}: {m:.3} over the last {tail} of {episodes} episodes");
    m
}

fn untrained(c: &mut LearnerConfig) {
    c.learning_rate = 0.0;
}

fn as_configured(_: &mut LearnerConfig) {}

fn per_decision(c: &mut LearnerConfig) {
    c.normalisation = Normalisation::Decision;
}

/// TreeMaze with 14 options and OOIs reaches the published 8.18 (optimum
/// 8.2) with either normalisation (decision: 8.11 ± 0.03 over seeds 1–4 at
/// 12,000 episodes). Chance: the same agent learning nothing scores −0.62.
#[test]
fn treemaze_ooi_14_learns_the_optimum_with_either_normalisation() {
    let config = TreeMazeConfig::default();
    let mut env = TreeMaze::new(config);
    let returns = train(option_sets::treemaze::fourteen(&config), &mut env, 12_000, 5);
    let last = mean(&returns[11_000..]);
    assert!(last >= 8.0, "ooi-14 reached {last}");
    let chance = level("treemaze", "ooi-14", untrained, 1_000, 500, 1);
    assert!(chance < 0.0, "learning nothing: {chance}");
    let decision = level("treemaze", "ooi-14", per_decision, 12_000, 1_000, 1);
    assert!(decision >= 8.0, "ooi-14, per-decision normalisation: {decision} (chance {chance})");
}

/// A regression check of the published no-OOI curve (0.79 at 20K; measured
/// 0.58 ± 0.21 over seeds 1–4 at 12K), not a bound: a memoryless top level
/// over the 14 options could earn 3.2 (step right when the shown bit is 1,
/// otherwise commit to a leaf). It must also learn something: the same agent
/// learning nothing scores −0.59 ± 0.07.
#[test]
fn treemaze_no_ooi_14_follows_the_published_curve() {
    let chance = level("treemaze", "no-ooi-14", untrained, 1_000, 500, 1);
    let last = level("treemaze", "no-ooi-14", as_configured, 12_000, 1_000, 1);
    assert!(last <= 2.0, "no-ooi-14 reached {last}, far above the published 0.79");
    assert!(last >= -0.2 && last > chance + 0.4, "no-ooi-14 {last}: learned nothing (chance {chance})");
}

/// TreeMaze with 8 options: with the published code's batch normalisation
/// it lands between (published 5.34; measured 5.72 ± 0.44, seeds 1–6, at
/// 12K), with the paper's per-decision normalisation near the optimum
/// (7.93 ± 0.03): the two normalisations are different learners. Chance
/// (learning nothing): −0.49.
#[test]
fn treemaze_ooi_8_learns_and_the_normalisations_differ() {
    let chance = level("treemaze", "ooi-8", untrained, 1_000, 500, 1);
    let batch = level("treemaze", "ooi-8", as_configured, 12_000, 1_000, 1);
    let decision = level("treemaze", "ooi-8", per_decision, 12_000, 1_000, 1);
    assert!(batch >= 4.0, "ooi-8 (batch): {batch}, chance {chance}");
    assert!(decision >= 7.5, "ooi-8 (decision): {decision}, chance {chance}");
    assert!(decision >= batch + 1.0, "decision {decision} against batch {batch}");
}

/// TreeMaze with 4 options reaches only half the goals: its ceiling is 3.2
/// (published 1.87; measured 2.10 ± 0.35, seeds 1–6, at 12K). The upper
/// check is that structural ceiling plus 3 standard errors of a 1,000-episode
/// mean (returns are 8.2 or below 0, σ ≈ 5); chance is −0.69.
#[test]
fn treemaze_ooi_4_learns_up_to_its_ceiling() {
    let chance = level("treemaze", "ooi-4", untrained, 1_000, 500, 1);
    let last = level("treemaze", "ooi-4", as_configured, 12_000, 1_000, 1);
    assert!(last >= 0.7, "ooi-4: {last}, chance {chance}");
    assert!(last <= 3.2 + 0.5, "ooi-4: {last} above its ceiling 3.2");
}

/// Emit letters A (0) or B (1) under a constant observation; each letter
/// that differs from the previous one earns +1 (the first always does), a
/// repeated letter ends the episode; truncated after 10 letters. The ABAB
/// task of the paper's Theorem 2: a memoryless policy over primitive actions
/// earns at best what uniform letters earn, 1 + ½ + … + ½⁹ = 1.998; the
/// optimum is 10.
struct Alternate {
    previous: Option<usize>,
    t: usize,
}

/// ABAB as `pomdps/abab.pomdp` writes it: a repeated letter earns 0 and the
/// episode goes on, 10 steps.
struct Abab(Alternate);

impl Environment for Abab {
    fn name(&self) -> &'static str {
        "abab"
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
    fn reset(&mut self, rng: &mut Rng, o: &mut Observation) {
        self.0.reset(rng, o)
    }
    fn step(&mut self, a: usize, rng: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        let s = self.0.step(a, rng, o)?;
        self.0.previous = Some(a);
        Ok(Step { terminated: false, truncated: self.0.t >= 10, ..s })
    }
}

impl Environment for Alternate {
    fn name(&self) -> &'static str {
        "alternate"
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
        self.previous = None;
        self.t = 0;
        o.set_one_hot(0);
    }
    fn step(&mut self, a: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
        self.t += 1;
        o.set_one_hot(0);
        if self.previous == Some(a) {
            return Ok(Step { reward: 0.0, terminated: true, truncated: false });
        }
        self.previous = Some(a);
        Ok(Step { reward: 1.0, terminated: false, truncated: self.t >= 10 })
    }
}

/// Two options whose policies and terminations are both learned, each of
/// which may only follow the other (OOIs): they must learn to emit different
/// letters and to end after every letter, since an option that goes on
/// repeats its letter (its policy is memoryless and the observation
/// constant). Nothing tells them which letter is whose.
#[test]
fn learned_option_policies_and_terminations_solve_abab() {
    let learned = |name: &str| OptionDef {
        name: name.into(),
        policy: OptionPolicy::Learned { allowed: vec![true; 2] },
        termination: Termination::Learned,
    };
    let init = vec![InitiationSet::after(2, &[1]), InitiationSet::after(2, &[0])];
    let set = OptionSet::new(2, vec![learned("ω1"), learned("ω2")], init).unwrap();
    let mut env = Alternate { previous: None, t: 0 };
    // Chance (uniform letters, what the untrained agent plays): 1.998.
    let returns = train(set.clone(), &mut env, 10_000, 1);
    let last = mean(&returns[9_000..]);
    assert!(last >= 9.5, "with OOIs: {last} of 10 (chance 2.0)");
    // A regression check, not a separation from chance: the same options
    // without OOIs stay near chance (measured 1.86), as the published
    // no-OOI agent of `ooi run abab` does; 5.0 is half way to the optimum.
    let returns = train(set.without_oois(), &mut env, 4_000, 1);
    let last = mean(&returns[3_500..]);
    eprintln!("abab without OOIs: {last:.3}");
    assert!(last < 5.0, "without OOIs: {last} of 10 (chance 2.0)");
}

/// Learned OOIs (issue 31): four one-step options (the default agent's),
/// each allowed after any, with a top level that sees which one just ended,
/// learn to alternate on their own: which option follows which is learned,
/// not designed. (Measured over 8 runs × 4,000 episodes of `ooi run`: four
/// options reached 9.7–9.9 in every run, two 7.5–9.9.) Their only memory is the previous option's one-hot in the top
/// level's input; without it (the same options without OOIs) the agent
/// stays near chance. PPO, as learned OOIs train by default (docs/defaults.md); the
/// paper's rule, one Adam step every 10 episodes, had moved the
/// probabilities from 0.50 to 0.52–0.56 by 5,000 episodes.
#[test]
fn learned_oois_solve_abab() {
    let mut env = Abab(Alternate { previous: None, t: 0 });
    let config = LearnerConfig { algorithm: ooi::agent::Algorithm::Ppo, ..LearnerConfig::paper() };
    let set = OptionSet::learned_controller(4, 2);
    let returns = train_with(set.clone(), &mut env, config, 4_000, SEED);
    let last = mean(&returns[3_500..]);
    assert!(last >= 9.0, "learned OOIs: {last} of 10 (chance 2.0)");
}

/// DuplicatedInput: with OOIs the two options learn the whole task (≈ 20
/// at the longest tapes), without OOIs the same options only copy (≈ 3.5;
/// published ≈ 3.8). By 35,000 episodes seeds 1, 2, 4, 5 and 7 of 1–8 had
/// learned it (21.6, 19.8, 21.6, 19.5, 21.6), 8 was on its way (10.8), 3
/// and 6 had not (3.7, 3.6): the published curve is at 13–18 over 30–40K.
/// (With `single_option = "skip"`, the rule before, only 2 of seeds 1–4 had
/// by 50,000.) So this is a regression check on a seed known to learn, not
/// a success rate. Chance (learning nothing): −0.22 with OOIs, −0.20
/// without.
#[test]
fn duplicated_input_ooi_learns_what_no_ooi_cannot() {
    let chance = level("duplicated-input", "ooi", untrained, 2_000, 500, 1);
    let ooi = level("duplicated-input", "ooi", as_configured, 35_000, 2_500, 1);
    let no_ooi = level("duplicated-input", "no-ooi", as_configured, 35_000, 2_500, 1);
    assert!(ooi >= 15.0, "ooi {ooi} (chance {chance})");
    assert!((2.0..=5.0).contains(&no_ooi), "no-ooi {no_ooi}: copies (≈ 3.5), no more (chance −0.20)");
}

/// Random OOIs (4 options, each followed by 2 drawn for the run): seed 4
/// learns the whole task by 35,000 episodes (19.56; 1 of seeds 1–4 had by
/// 50,000, published 16.3 at 150,000 with 16 options). Chance: −0.25. A
/// regression check on a seed known to learn, as above; it also shows that
/// the random OOIs drawn from the run's seed are the same on every machine.
#[test]
fn random_oois_learn_duplicated_input() {
    let chance = level("duplicated-input", "random-ooi-4", untrained, 2_000, 500, 4);
    let last = level("duplicated-input", "random-ooi-4", as_configured, 35_000, 2_500, 4);
    assert!(last >= 15.0, "random-ooi-4 {last} (chance {chance})");
}

/// PPO over 4 TreeMazes side by side (`envs = 4`, the agent `ppo-ooi-14` of
/// experiments/ppo/treemaze-ppo.toml otherwise) learns TreeMaze with OOIs
/// as it does over one. Measured over the last 1,000 of 10,000 episodes,
/// seeds 1–3: 6.90, 8.04, 8.09 (one environment: 8.19, 8.14, 8.05; the
/// optimum 8.2). Chance: the same agent learning nothing scores −0.24.
#[test]
fn treemaze_ppo_ooi_14_learns_over_four_lanes() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments/ppo/treemaze-ppo.toml");
    let lanes = |c: &mut LearnerConfig| c.envs = Some(4);
    let untrained_lanes = |c: &mut LearnerConfig| {
        c.learning_rate = 0.0;
        c.envs = Some(4);
    };
    let chance = level(file, "ppo-ooi-14", untrained_lanes, 1_000, 500, 1);
    assert!(chance < 0.5, "learning nothing: {chance}");
    for seed in [2, 3] {
        let four = level(file, "ppo-ooi-14", lanes, 10_000, 1_000, seed);
        assert!(four >= 7.5, "seed {seed}: ppo-ooi-14 over 4 lanes: {four} (chance {chance})");
    }
}
