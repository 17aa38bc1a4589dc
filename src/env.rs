//! The environment interface: a POMDP as seen by an agent.
//!
//! Shaped like Gymnasium's `Env`: [`Environment::reset`] starts an episode
//! and [`Environment::step`] applies one primitive action. Two signals end an
//! episode and are kept apart, as Gymnasium does: `terminated` (the task
//! reached a terminal state; nothing follows) and `truncated` (a time limit or
//! other outside cut). An option's *termination* is a third, unrelated signal:
//! it belongs to the agent's hierarchy, never to the environment, which knows
//! nothing of options.
//!
//! Observations are written into a caller-owned [`Observation`] so that a step
//! allocates nothing; an observation carries its feature vector and, for a
//! discrete environment, its index, which initiation sets and fixed option
//! policies may name.

/// The random number generator of every run, which environments draw from:
/// PCG 64 (MCG variant), small, fast and reproducible across platforms and
/// `rand_pcg` versions.
pub type Rng = rand_pcg::Pcg64Mcg;

/// What the agent sees: a feature vector and, where the environment is
/// discrete, the observation's index in `0..n_observations`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Observation {
    /// Features given to the networks, of length [`Environment::n_features`].
    pub features: Vec<f32>,
    /// Index of the observation, for environments with finitely many; a
    /// continuous environment may give a coarse label instead (Khepera: its
    /// QR reading), which initiation sets and hand-written top levels can
    /// name, while its `n_observations` stays `None`.
    pub index: Option<usize>,
}

impl Observation {
    /// An observation buffer sized for `env`.
    pub fn for_env(env: &dyn Environment) -> Observation {
        Observation { features: vec![0.0; env.n_features()], index: None }
    }

    /// An observation buffer that receives only the index: for a caller of a
    /// discrete environment that writes its features only through
    /// [`Observation::set_one_hot`] (TreeMaze, DuplicatedInput, `.pomdp`
    /// files) and that needs only the index (the Python vector env). An
    /// environment that writes features directly panics on it.
    pub fn index_only() -> Observation {
        Observation { features: Vec::new(), index: None }
    }

    /// Sets the features (and the index, where the space has one) to those
    /// of the observation whose raw values are `values`, by `space`'s
    /// featuriser ([`ObservationSpace::featurise`](crate::space::ObservationSpace::featurise)).
    pub fn featurise(
        &mut self,
        space: &crate::space::ObservationSpace,
        values: &[f64],
    ) -> Result<(), crate::space::SpaceError> {
        self.index = space.featurise(values, &mut self.features)?;
        Ok(())
    }

    /// Sets the features to the one-hot encoding of `index` (and the index);
    /// on an [`Observation::index_only`] buffer, only the index.
    #[inline]
    pub fn set_one_hot(&mut self, index: usize) {
        if !self.features.is_empty() {
            self.features.fill(0.0);
            self.features[index] = 1.0;
        }
        self.index = Some(index);
    }
}

/// The outcome of one primitive action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// Reward of the transition.
    pub reward: f32,
    /// The episode reached a terminal state of the task.
    pub terminated: bool,
    /// The episode was cut short (time limit); the state was not terminal.
    pub truncated: bool,
}

impl Step {
    /// True if the episode is over for either reason.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// An error from an environment; the learner reports it instead of panicking.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EnvError {
    /// An action index outside `0..n_actions`.
    #[error("{env}: action {action} is out of range (the environment has {n_actions} actions)")]
    ActionOutOfRange {
        /// Environment name.
        env: &'static str,
        /// The offending action.
        action: usize,
        /// The number of actions.
        n_actions: usize,
    },
    /// `step` after the episode ended, or before `reset`.
    #[error("{env}: step called on a finished episode; call reset first")]
    EpisodeOver {
        /// Environment name.
        env: &'static str,
    },
}

/// A partially observable environment with discrete actions.
///
/// Implementations must be deterministic given the RNG: the same seed gives
/// the same episode (checked for every built-in environment by
/// `tests/environments.rs`).
pub trait Environment: Send {
    /// A short name used in messages, such as `"treemaze"`.
    fn name(&self) -> &'static str;
    /// Length of the feature vector.
    fn n_features(&self) -> usize;
    /// Number of primitive actions.
    fn n_actions(&self) -> usize;
    /// Number of distinct observations, for a discrete environment.
    fn n_observations(&self) -> Option<usize>;
    /// Starts a new episode and writes its first observation.
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation);
    /// A short human-readable name of observation `index` (for `ooi explain`).
    fn observation_label(&self, index: usize) -> String {
        format!("x{index}")
    }
    /// A short human-readable name of action `action`.
    fn action_label(&self, action: usize) -> String {
        format!("a{action}")
    }
    /// Applies `action` and writes the next observation.
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError>;
    /// The observation described as parts (a [`Part`](crate::space::Part)
    /// tree), for an environment that writes its observations through
    /// [`ObservationSpace::featurise`](crate::space::ObservationSpace::featurise):
    /// then its features are the ones Python's `ooi.Learner` gives the same
    /// Gymnasium space. `None` (the default) for an environment that writes
    /// its features itself; [`check`] holds the sizes to the space's.
    fn observation_space(&self) -> Option<&crate::space::ObservationSpace> {
        None
    }
    /// The environment as a picture from above, if it can be drawn (`ooi
    /// render`); `None` by default.
    fn scene(&self) -> Option<&dyn crate::scene::Scene> {
        None
    }
}

/// What [`check`] found wrong with an environment.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{env}: {problem}")]
pub struct CheckError {
    /// The environment's name.
    pub env: String,
    /// What is wrong, and where (seed, step).
    pub problem: String,
}

/// What [`check`] ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CheckReport {
    /// Episodes played (each twice, for determinism).
    pub episodes: usize,
    /// Primitive steps in one play of them.
    pub steps: usize,
}

/// Most primitive steps an episode of a built-in environment may be given
/// (`max_steps`): an episode's trace is held in memory until its update.
pub const MAX_EPISODE_STEPS: usize = 1_000_000;

/// A `max_steps` parameter outside `1..=`[`MAX_EPISODE_STEPS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("max_steps must be from 1 to {MAX_EPISODE_STEPS}, found {0}")]
pub struct MaxStepsError(pub usize);

impl From<MaxStepsError> for String {
    fn from(e: MaxStepsError) -> String {
        e.to_string()
    }
}

/// Checks an environment's time limit `max_steps`: from 1 to
/// [`MAX_EPISODE_STEPS`]. The one range check of every built-in
/// environment's parameters (and of a `.pomdp` task's).
pub fn check_max_steps(max_steps: usize) -> Result<(), MaxStepsError> {
    if (1..=MAX_EPISODE_STEPS).contains(&max_steps) {
        Ok(())
    } else {
        Err(MaxStepsError(max_steps))
    }
}

/// Episodes [`check`] plays, and the steps after which an episode that has
/// not ended is reported.
pub const CHECK_EPISODES: usize = 10;
/// See [`CHECK_EPISODES`].
pub const CHECK_MAX_STEPS: usize = 100_000;

/// One step's outcome as [`check`] compares them.
type Trace = Vec<(Vec<f32>, Option<usize>, f32, bool, bool)>;

/// What a per-step check found, before [`check`] says where (seed, step).
pub(crate) struct CheckProblem(pub(crate) String);

/// Checks that `env` keeps the [`Environment`] contract, as Gymnasium's env
/// checker does, over [`CHECK_EPISODES`] episodes of uniformly random
/// actions from seeds `seed`, `seed + 1`, …:
///
/// - the same seed gives the same episode (each is played twice on `env`
///   itself, so `reset` must forget the previous episode);
/// - observations have [`Environment::n_features`] finite features, and an
///   index below [`Environment::n_observations`] when the environment is
///   discrete (a continuous one may give a coarse index);
/// - rewards are finite; every episode ends, `terminated` or `truncated`,
///   within [`CHECK_MAX_STEPS`] steps;
/// - `step` is refused after the end and for an action out of range;
/// - the labels that experiment files name options by are usable: every
///   action's, and every observation's of a discrete environment (each
///   index met, otherwise), non-empty and distinct.
pub fn check(env: &mut dyn Environment, seed: u64) -> Result<CheckReport, CheckError> {
    check_has_actions(env)?;
    check_space(env)?;
    let (steps, seen) = check_same_seed_same_episode(env, seed)?;
    check_refuses_out_of_range_action(env, seed)?;
    check_labels_distinct(env, "action", (0..env.n_actions()).collect())?;
    let observations: Vec<usize> = match env.n_observations() {
        Some(n) => (0..n).collect(),
        None => seen.into_iter().collect(),
    };
    check_labels_distinct(env, "observation", observations)?;
    Ok(CheckReport { episodes: CHECK_EPISODES, steps })
}

fn problem(env: &dyn Environment, problem: String) -> CheckError {
    CheckError { env: env.name().to_string(), problem }
}

/// An environment has at least one action.
fn check_has_actions(env: &dyn Environment) -> Result<(), CheckError> {
    match env.n_actions() {
        0 => Err(problem(env, "n_actions() is 0".into())),
        _ => Ok(()),
    }
}

/// An environment that describes its observation as parts has the space's
/// sizes.
fn check_space(env: &dyn Environment) -> Result<(), CheckError> {
    let Some(space) = env.observation_space() else { return Ok(()) };
    if space.n_features() != env.n_features() {
        return Err(problem(
            env,
            format!("n_features() is {}, its observation_space() has {}", env.n_features(), space.n_features()),
        ));
    }
    if space.n_observations() != env.n_observations() {
        return Err(problem(
            env,
            format!(
                "n_observations() is {:?}, its observation_space() has {:?}",
                env.n_observations(),
                space.n_observations()
            ),
        ));
    }
    Ok(())
}

/// Each of [`CHECK_EPISODES`] seeds from `seed` gives the same episode when
/// played twice; returns the steps of one play of them all and the
/// observation indices met.
fn check_same_seed_same_episode(
    env: &mut dyn Environment,
    seed: u64,
) -> Result<(usize, std::collections::BTreeSet<usize>), CheckError> {
    let mut steps = 0;
    let mut seen = std::collections::BTreeSet::new();
    for k in 0..CHECK_EPISODES as u64 {
        let s = seed.wrapping_add(k);
        let first = play_checked(env, s)?;
        let second = play_checked(env, s)?;
        if let Some(t) = first.iter().zip(&second).position(|(a, b)| a != b) {
            return Err(problem(env, format!("seed {s}: two plays of the same seed differ at step {t}: is all randomness drawn from the rng, and does reset forget the last episode?")));
        }
        if first.len() != second.len() {
            return Err(problem(
                env,
                format!("seed {s}: two plays of the same seed have {} and {} steps", first.len() - 1, second.len() - 1),
            ));
        }
        steps += first.len() - 1;
        seen.extend(first.iter().filter_map(|o| o.1));
    }
    Ok((steps, seen))
}

/// One episode of uniformly random actions from `seed`, each step checked
/// ([`check_observation`], [`check_step`]); it must end within
/// [`CHECK_MAX_STEPS`] steps, and refuse a step after its end.
fn play_checked(env: &mut dyn Environment, seed: u64) -> Result<Trace, CheckError> {
    use rand::{Rng as _, SeedableRng};
    let mut rng = Rng::seed_from_u64(seed);
    let mut actions = Rng::seed_from_u64(seed ^ 0x636865636b);
    let mut obs = Observation::for_env(env);
    env.reset(&mut rng, &mut obs);
    let mut trace = vec![(obs.features.clone(), obs.index, 0.0, false, false)];
    for t in 0..CHECK_MAX_STEPS {
        let at = format!("seed {seed}, step {t}");
        check_observation(env, &obs).map_err(|p| problem(env, format!("{at}: {}", p.0)))?;
        let a = actions.random_range(0..env.n_actions());
        let step = check_step(env, a, &mut rng, &mut obs).map_err(|p| problem(env, format!("{at}: {}", p.0)))?;
        trace.push((obs.features.clone(), obs.index, step.reward, step.terminated, step.truncated));
        if step.done() {
            let mut after = obs.clone();
            if env.step(0, &mut rng, &mut after).is_ok() {
                return Err(problem(env, format!("{at}: step was accepted after the episode ended")));
            }
            return Ok(trace);
        }
    }
    Err(problem(
        env,
        format!("seed {seed}: the episode did not end within {CHECK_MAX_STEPS} random steps; give it a time limit (truncated)"),
    ))
}

/// An observation has [`Environment::n_features`] finite features, and an
/// index below [`Environment::n_observations`] if the environment is
/// discrete. The problem, if any, as [`check`] words it after the step.
fn check_observation(env: &dyn Environment, obs: &Observation) -> Result<(), CheckProblem> {
    check_observation_sizes(env.n_features(), env.n_observations(), obs)
}

/// [`check_observation`] for an environment of `n_features` features and
/// `n_observations` observations, of either kind of actions.
pub(crate) fn check_observation_sizes(
    n_features: usize,
    n_observations: Option<usize>,
    obs: &Observation,
) -> Result<(), CheckProblem> {
    if obs.features.len() != n_features {
        return Err(CheckProblem(format!("{} features, n_features() says {n_features}", obs.features.len())));
    }
    if let Some(i) = obs.features.iter().position(|v| !v.is_finite()) {
        return Err(CheckProblem(format!("feature {i} is {}", obs.features[i])));
    }
    match (n_observations, obs.index) {
        (Some(n), Some(x)) if x >= n => Err(CheckProblem(format!("observation index {x} ≥ n_observations() = {n}"))),
        (Some(_), None) => Err(CheckProblem("a discrete environment gave an observation without index".into())),
        _ => Ok(()),
    }
}

/// An action in range is accepted, and its reward is finite.
fn check_step(env: &mut dyn Environment, a: usize, rng: &mut Rng, obs: &mut Observation) -> Result<Step, CheckProblem> {
    let step = env.step(a, rng, obs).map_err(|e| CheckProblem(format!("action {a} was refused: {e}")))?;
    if !step.reward.is_finite() {
        return Err(CheckProblem(format!("reward {}", step.reward)));
    }
    Ok(step)
}

/// `step` refuses action `n_actions`.
fn check_refuses_out_of_range_action(env: &mut dyn Environment, seed: u64) -> Result<(), CheckError> {
    use rand::SeedableRng;
    let n_actions = env.n_actions();
    let mut rng = Rng::seed_from_u64(seed);
    let mut obs = Observation::for_env(env);
    env.reset(&mut rng, &mut obs);
    if env.step(n_actions, &mut rng, &mut obs).is_ok() {
        return Err(problem(env, format!("action {n_actions} was accepted, but n_actions() is {n_actions}")));
    }
    Ok(())
}

/// The labels of `indices` (of actions or observations, `what`) are
/// non-empty and distinct, so that experiment files can name them.
fn check_labels_distinct(env: &dyn Environment, what: &str, indices: Vec<usize>) -> Result<(), CheckError> {
    let label = |x: usize| if what == "action" { env.action_label(x) } else { env.observation_label(x) };
    let labels: Vec<(usize, String)> = indices.into_iter().map(|x| (x, label(x))).collect();
    for (i, (x, label)) in labels.iter().enumerate() {
        if label.trim().is_empty() {
            return Err(problem(env, format!("{what} {x} has an empty label")));
        }
        if let Some((y, _)) = labels[..i].iter().find(|(_, l)| l == label) {
            return Err(problem(
                env,
                format!("{what}s {y} and {x} share the label `{label}`: experiment files could not tell them apart"),
            ));
        }
    }
    Ok(())
}
