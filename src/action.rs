//! Action spaces: discrete (an index in `0..n`, what every environment of
//! [`crate::env::Environment`] takes) or a box of `k` reals, each within its
//! bounds (Gymnasium's `Discrete` and `Box`).
//!
//! An environment with continuous actions implements
//! [`ContinuousEnvironment`]: the same contract as
//! [`crate::env::Environment`] (a caller-owned [`Observation`], a [`Step`]
//! with `terminated` apart from `truncated`, determinism given the RNG), but
//! `step` takes a slice of reals within [`ContinuousEnvironment::action_bounds`].
//! It is a trait of its own so that the discrete trait, and every
//! environment implementing it, stays as it is.
//!
//! [`Bounds`] also bound a parametric option's argument θ
//! ([`crate::options::parametric`]); they are checked when built, with errors that
//! name the field.

use crate::env::{
    check_observation_sizes, CheckError, CheckReport, Environment, Observation, Rng, Step, CHECK_EPISODES,
    CHECK_MAX_STEPS,
};

/// `[low, high]` per dimension, `low ≤ high`, all finite; zero dimensions
/// is a valid (empty) box.
#[derive(Clone, Debug, PartialEq)]
pub struct Bounds {
    low: Vec<f32>,
    high: Vec<f32>,
}

/// Bounds that cannot be built; `field` says whose they are (an option's
/// argument, an environment's actions).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BoundsError {
    /// `low[i] > high[i]`.
    #[error("{field}: low[{index}] = {low} is above high[{index}] = {high}")]
    LowAboveHigh {
        /// Whose bounds.
        field: String,
        /// The dimension.
        index: usize,
        /// Its lower bound.
        low: f32,
        /// Its upper bound.
        high: f32,
    },
    /// `low` and `high` of different lengths.
    #[error("{field}: low has {low} entries and high has {high}; give one pair per dimension")]
    Lengths {
        /// Whose bounds.
        field: String,
        /// Entries of `low`.
        low: usize,
        /// Entries of `high`.
        high: usize,
    },
    /// A bound that is NaN or infinite.
    #[error("{field}: low[{index}] = {low} and high[{index}] = {high} must be finite")]
    NotFinite {
        /// Whose bounds.
        field: String,
        /// The dimension.
        index: usize,
        /// Its lower bound.
        low: f32,
        /// Its upper bound.
        high: f32,
    },
}

impl Bounds {
    /// The box `[low[i], high[i]]`; `field` names it in errors (`option
    /// `set`: argument`).
    pub fn new(field: &str, low: Vec<f32>, high: Vec<f32>) -> Result<Bounds, BoundsError> {
        if low.len() != high.len() {
            return Err(BoundsError::Lengths { field: field.into(), low: low.len(), high: high.len() });
        }
        for (index, (&l, &h)) in low.iter().zip(&high).enumerate() {
            if !(l.is_finite() && h.is_finite()) {
                return Err(BoundsError::NotFinite { field: field.into(), index, low: l, high: h });
            }
            if l > h {
                return Err(BoundsError::LowAboveHigh { field: field.into(), index, low: l, high: h });
            }
        }
        Ok(Bounds { low, high })
    }

    /// The box of no dimension (an option without argument).
    pub fn empty() -> Bounds {
        Bounds { low: vec![], high: vec![] }
    }

    /// Number of dimensions `k`.
    pub fn dim(&self) -> usize {
        self.low.len()
    }
    /// Lower bounds.
    pub fn low(&self) -> &[f32] {
        &self.low
    }
    /// Upper bounds.
    pub fn high(&self) -> &[f32] {
        &self.high
    }

    /// Clips every entry of `x` into its bounds (NaN becomes `low`).
    pub fn clip(&self, x: &mut [f32]) {
        for ((v, &l), &h) in x.iter_mut().zip(&self.low).zip(&self.high) {
            *v = if v.is_nan() { l } else { v.clamp(l, h) };
        }
    }

    /// Whether `x` has [`Bounds::dim`] entries, each within its bounds.
    pub fn contains(&self, x: &[f32]) -> bool {
        x.len() == self.dim() && x.iter().zip(&self.low).zip(&self.high).all(|((v, &l), &h)| (l..=h).contains(v))
    }
}

/// What an environment's actions are.
#[derive(Clone, Debug, PartialEq)]
pub enum ActionSpace {
    /// Actions `0..n` (every [`crate::env::Environment`]).
    Discrete(usize),
    /// A vector of reals within bounds (every [`ContinuousEnvironment`]).
    Box(Bounds),
}

impl ActionSpace {
    /// The action space of a discrete environment: [`ActionSpace::Discrete`]
    /// of its [`Environment::n_actions`] (an environment with continuous
    /// actions gives its own, [`ContinuousEnvironment::action_space`]).
    pub fn of(env: &dyn Environment) -> ActionSpace {
        ActionSpace::Discrete(env.n_actions())
    }
}

/// A continuous action that an environment refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ActionError {
    /// Of another length than the environment's box, or outside it.
    #[error("{env}: action {what}")]
    OutOfBounds {
        /// Environment name.
        env: &'static str,
        /// The action and the box, as `[4.5] is not in its box (low [0], high [4])`.
        what: String,
    },
    /// `step` after the episode ended, or before `reset`.
    #[error("{env}: step called on a finished episode; call reset first")]
    EpisodeOver {
        /// Environment name.
        env: &'static str,
    },
}

impl ActionError {
    /// The error for `action` outside `bounds` (worded, so that a
    /// [`crate::agent::LearnError`] stays small).
    pub fn out_of_bounds(env: &'static str, action: &[f32], bounds: &Bounds) -> ActionError {
        let what = format!("{action:?} is not in its box (low {:?}, high {:?})", bounds.low, bounds.high);
        ActionError::OutOfBounds { env, what }
    }
}

/// A partially observable environment whose actions are a box of reals.
///
/// The contract of [`crate::env::Environment`], but for `step`: it takes
/// [`ContinuousEnvironment::action_bounds`]`.dim()` reals, each within its
/// bounds, and refuses others ([`ActionError::OutOfBounds`]).
pub trait ContinuousEnvironment: Send {
    /// A short name used in messages.
    fn name(&self) -> &'static str;
    /// Length of the feature vector.
    fn n_features(&self) -> usize;
    /// Number of distinct observations, for a discrete observation space.
    fn n_observations(&self) -> Option<usize>;
    /// The box of actions.
    fn action_bounds(&self) -> &Bounds;
    /// The action space: [`ActionSpace::Box`] of [`Self::action_bounds`].
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Box(self.action_bounds().clone())
    }
    /// Starts a new episode and writes its first observation.
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation);
    /// Applies `action` and writes the next observation.
    fn step(&mut self, action: &[f32], rng: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError>;
    /// The environment as a picture from above, if it can be drawn (`ooi
    /// render`); `None` by default.
    fn scene(&self) -> Option<&dyn crate::scene::Scene> {
        None
    }
}

/// One step's outcome of a continuous environment, as
/// [`check`] compares them.
type ContinuousTrace = Vec<(Vec<f32>, Option<usize>, f32, bool, bool)>;

fn continuous_problem(env: &dyn ContinuousEnvironment, problem: String) -> CheckError {
    CheckError { env: env.name().to_string(), problem }
}

/// [`check`] for an environment with continuous actions
/// ([`ContinuousEnvironment`]), over [`CHECK_EPISODES`] episodes of actions
/// drawn uniformly in its box from seeds `seed`, `seed + 1`, …:
///
/// - the box has at least one dimension;
/// - the same seed gives the same episode (each played twice on `env`);
/// - observations have [`ContinuousEnvironment::n_features`] finite
///   features, and an index below `n_observations` when discrete;
/// - rewards are finite; every episode ends within [`CHECK_MAX_STEPS`]
///   steps, and a step after its end is refused;
/// - an action outside the box is refused, as are one of the wrong length
///   and one with a NaN, and the refusal leaves the episode as it was (the
///   next step in the box gives what it gives without the refusal).
pub fn check(env: &mut dyn ContinuousEnvironment, seed: u64) -> Result<CheckReport, CheckError> {
    if env.action_bounds().dim() == 0 {
        return Err(continuous_problem(env, "action_bounds() has no dimension".into()));
    }
    let mut steps = 0;
    for k in 0..CHECK_EPISODES as u64 {
        let s = seed.wrapping_add(k);
        let first = play_continuous(env, s, false)?;
        let second = play_continuous(env, s, false)?;
        if let Some(t) = first.iter().zip(&second).position(|(a, b)| a != b) {
            return Err(continuous_problem(env, format!("seed {s}: two plays of the same seed differ at step {t}: is all randomness drawn from the rng, and does reset forget the last episode?")));
        }
        if first.len() != second.len() {
            return Err(continuous_problem(
                env,
                format!("seed {s}: two plays of the same seed have {} and {} steps", first.len() - 1, second.len() - 1),
            ));
        }
        // The same play with bad actions tried before every step: refused,
        // and without effect.
        let refused = play_continuous(env, s, true)?;
        if refused != first {
            return Err(continuous_problem(env, format!("seed {s}: refused actions changed the episode")));
        }
        steps += first.len() - 1;
    }
    Ok(CheckReport { episodes: CHECK_EPISODES, steps })
}

/// Actions outside `bounds`: above the box in each dimension, NaN, one entry
/// short and one too many.
fn outside(bounds: &crate::action::Bounds) -> Vec<Vec<f32>> {
    let mut bad = vec![];
    for i in 0..bounds.dim() {
        let mut a = bounds.low().to_vec();
        a[i] = bounds.high()[i] + 1.0;
        bad.push(a.clone());
        a[i] = bounds.low()[i] - 1.0;
        bad.push(a.clone());
        a[i] = f32::NAN;
        bad.push(a);
    }
    bad.push(bounds.low()[1..].to_vec());
    bad.push([bounds.low(), &[bounds.low()[0]]].concat());
    bad
}

/// One episode of actions uniform in the box from `seed`, each step
/// checked; with `refuse`, every bad action of [`outside`] is tried before
/// each step and must be refused.
fn play_continuous(
    env: &mut dyn ContinuousEnvironment,
    seed: u64,
    refuse: bool,
) -> Result<ContinuousTrace, CheckError> {
    use rand::{Rng as _, SeedableRng};
    let mut rng = Rng::seed_from_u64(seed);
    let mut actions = Rng::seed_from_u64(seed ^ 0x636865636b);
    let mut obs = Observation { features: vec![0.0; env.n_features()], index: None };
    env.reset(&mut rng, &mut obs);
    let bounds = env.action_bounds().clone();
    let bad = if refuse { outside(&bounds) } else { vec![] };
    let mut trace = vec![(obs.features.clone(), obs.index, 0.0, false, false)];
    let mut a = vec![0.0; bounds.dim()];
    for t in 0..CHECK_MAX_STEPS {
        let at = format!("seed {seed}, step {t}");
        check_observation_sizes(env.n_features(), env.n_observations(), &obs)
            .map_err(|p| continuous_problem(env, format!("{at}: {}", p.0)))?;
        for b in &bad {
            let mut scratch = obs.clone();
            if env.step(b, &mut rng.clone(), &mut scratch).is_ok() {
                return Err(continuous_problem(env, format!("{at}: action {b:?} outside the box was accepted")));
            }
        }
        for (i, x) in a.iter_mut().enumerate() {
            let (lo, hi) = (bounds.low()[i], bounds.high()[i]);
            *x = if hi > lo { actions.random_range(lo..=hi) } else { lo };
        }
        let step = env
            .step(&a, &mut rng, &mut obs)
            .map_err(|e| continuous_problem(env, format!("{at}: action {a:?} was refused: {e}")))?;
        if !step.reward.is_finite() {
            return Err(continuous_problem(env, format!("{at}: reward {}", step.reward)));
        }
        trace.push((obs.features.clone(), obs.index, step.reward, step.terminated, step.truncated));
        if step.done() {
            let mut after = obs.clone();
            if env.step(bounds.low(), &mut rng, &mut after).is_ok() {
                return Err(continuous_problem(env, format!("{at}: step was accepted after the episode ended")));
            }
            return Ok(trace);
        }
    }
    Err(continuous_problem(
        env,
        format!("seed {seed}: the episode did not end within {CHECK_MAX_STEPS} random steps; give it a time limit (truncated)"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `low > high` is refused, naming the field and the dimension; so are
    /// mismatched lengths and NaN.
    #[test]
    fn bad_bounds_name_the_field() {
        let e = Bounds::new("option `set`: argument", vec![0.0, 3.0], vec![1.0, 2.0]).unwrap_err();
        assert_eq!(
            e,
            BoundsError::LowAboveHigh { field: "option `set`: argument".into(), index: 1, low: 3.0, high: 2.0 }
        );
        assert_eq!(e.to_string(), "option `set`: argument: low[1] = 3 is above high[1] = 2");
        let e = Bounds::new("actions", vec![0.0], vec![]).unwrap_err();
        assert_eq!(e.to_string(), "actions: low has 1 entries and high has 0; give one pair per dimension");
        assert!(matches!(Bounds::new("a", vec![f32::NAN], vec![1.0]), Err(BoundsError::NotFinite { index: 0, .. })));
        // low = high is a box of one point, not an error.
        assert_eq!(Bounds::new("a", vec![2.0], vec![2.0]).unwrap().dim(), 1);
    }

    #[test]
    fn clip_and_contains() {
        let b = Bounds::new("a", vec![0.0, -1.0], vec![4.0, 1.0]).unwrap();
        let mut x = [5.0, f32::NAN];
        b.clip(&mut x);
        assert_eq!(x, [4.0, -1.0]);
        assert!(b.contains(&x));
        assert!(!b.contains(&[4.1, 0.0]));
        assert!(!b.contains(&[1.0]));
        assert!(Bounds::empty().contains(&[]));
    }

    use crate::env::{CHECK_EPISODES, CHECK_MAX_STEPS};
    use crate::envs::{Dial, Khepera, KheperaConfig, KheperaContinuous};

    #[test]
    fn a_discrete_environment_says_its_action_space() {
        assert_eq!(ActionSpace::of(&Khepera::new(KheperaConfig::default())), ActionSpace::Discrete(4));
    }

    #[test]
    fn the_continuous_environments_pass_the_checker() {
        for env in [
            &mut Dial::new() as &mut dyn ContinuousEnvironment,
            &mut KheperaContinuous::new(KheperaConfig { max_steps: 300, ..Default::default() }),
        ] {
            let report = check(env, 7).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(report.episodes, CHECK_EPISODES);
            assert!(report.steps >= CHECK_EPISODES, "{report:?}");
        }
    }

    /// A one-real walk that ends when its position passes 3, with one bug at
    /// a time.
    #[derive(Clone, Copy, PartialEq, Debug)]
    enum Bug {
        None,
        /// Accepts any action.
        NoBox,
        /// Its start depends on how many resets it has seen.
        Nondeterministic,
        /// A refused action still moves it.
        RefusalMoves,
        /// Never ends.
        Endless,
        /// Writes one feature too many.
        Features,
    }

    struct Walk {
        bug: Bug,
        bounds: Bounds,
        x: f32,
        resets: u32,
        done: bool,
    }

    impl Walk {
        fn new(bug: Bug) -> Walk {
            Walk { bug, bounds: Bounds::new("walk", vec![0.0], vec![1.0]).unwrap(), x: 0.0, resets: 0, done: true }
        }
    }

    impl ContinuousEnvironment for Walk {
        fn name(&self) -> &'static str {
            "walk"
        }
        fn n_features(&self) -> usize {
            1
        }
        fn n_observations(&self) -> Option<usize> {
            None
        }
        fn action_bounds(&self) -> &Bounds {
            &self.bounds
        }
        fn reset(&mut self, _: &mut Rng, observation: &mut Observation) {
            self.resets += 1;
            self.x = if self.bug == Bug::Nondeterministic { (self.resets % 2) as f32 * 0.5 } else { 0.0 };
            self.done = false;
            observation.features = vec![self.x; if self.bug == Bug::Features { 2 } else { 1 }];
        }
        fn step(&mut self, action: &[f32], _: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError> {
            if self.bug == Bug::RefusalMoves {
                self.x += 0.1;
            }
            if self.bug != Bug::NoBox && !self.bounds.contains(action) {
                return Err(ActionError::out_of_bounds("walk", action, &self.bounds));
            }
            if self.done {
                return Err(ActionError::EpisodeOver { env: "walk" });
            }
            self.x += action.first().copied().unwrap_or(0.0).abs().min(1.0);
            let terminated = self.bug != Bug::Endless && self.x > 3.0;
            self.done = terminated;
            observation.features[0] = self.x;
            Ok(Step { reward: -1.0, terminated, truncated: false })
        }
    }

    /// A walk that counts the steps it accepted.
    struct Counting {
        walk: Walk,
        accepted: usize,
    }

    impl ContinuousEnvironment for Counting {
        fn name(&self) -> &'static str {
            self.walk.name()
        }
        fn n_features(&self) -> usize {
            self.walk.n_features()
        }
        fn n_observations(&self) -> Option<usize> {
            self.walk.n_observations()
        }
        fn action_bounds(&self) -> &Bounds {
            self.walk.action_bounds()
        }
        fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
            self.walk.reset(rng, observation)
        }
        fn step(&mut self, action: &[f32], rng: &mut Rng, observation: &mut Observation) -> Result<Step, ActionError> {
            let step = self.walk.step(action, rng, observation);
            self.accepted += step.is_ok() as usize;
            step
        }
    }

    /// The report's steps are the episodes' steps: each episode is played
    /// three times (twice, then with refused actions between its steps),
    /// so the walk accepts three times as many.
    #[test]
    fn the_report_counts_each_episodes_steps_once() {
        let mut env = Counting { walk: Walk::new(Bug::None), accepted: 0 };
        let report = check(&mut env, 3).unwrap();
        assert!(report.steps > CHECK_EPISODES, "{report:?}");
        assert_eq!(3 * report.steps, env.accepted);
    }

    /// Each bug is found, with its message.
    #[test]
    fn the_continuous_checker_finds_each_bug() {
        let error = |bug| check(&mut Walk::new(bug), 3).map(|_| ()).unwrap_err().to_string();
        assert!(check(&mut Walk::new(Bug::None), 3).is_ok());
        assert_eq!(error(Bug::NoBox), "walk: seed 3, step 0: action [2.0] outside the box was accepted");
        assert!(error(Bug::Nondeterministic).starts_with("walk: seed 3: two plays of the same seed differ at step 0"));
        assert_eq!(error(Bug::RefusalMoves), "walk: seed 3: refused actions changed the episode");
        assert_eq!(
            error(Bug::Endless),
            format!("walk: seed 3: the episode did not end within {CHECK_MAX_STEPS} random steps; give it a time limit (truncated)")
        );
        assert_eq!(error(Bug::Features), "walk: seed 3, step 0: 2 features, n_features() says 1");
        let mut empty = Walk::new(Bug::None);
        empty.bounds = Bounds::empty();
        assert_eq!(check(&mut empty, 3).unwrap_err().to_string(), "walk: action_bounds() has no dimension");
    }
}
