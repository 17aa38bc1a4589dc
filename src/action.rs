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

use crate::env::{Observation, Rng, Step};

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
}
