//! Options over continuous actions (the paper's future work): an option
//! that takes an argument θ ∈ [low, high]^d, chosen when it starts and held
//! while it runs, and whose policy maps (observation features, θ) to a
//! continuous action.
//!
//! An option's policy ([`ContinuousPolicy`]) is either a closed-loop
//! [`ContinuousController`] written in Rust (as the robot's discrete
//! options are, [`crate::options::Controller`]), which also gives its
//! termination, or a learned Gaussian over the environment's box, whose
//! mean and log σ the learner's network outputs at `x ++ ω` and whose
//! termination is learned or fixed ([`GaussianEnds`]). An option with
//! `d = 0` is a plain controller.
//!
//! The discrete side is unchanged: a [`ContinuousOptions`] holds an
//! [`OptionSet`] with the options' names and initiation sets (the OOIs), so
//! that the top level picks among options with the paper's masks. The
//! set's primitive-action layout has one placeholder action, "the running
//! option's action": a controller's step through the hierarchy is then one
//! fixed output ("act, then continue" or "act, then end"), never sampled, as
//! for a hand-written discrete option; its [`OptionDef`] holds empty
//! tables, so that the discrete path, which cannot run it, reports it
//! uncovered instead of acting. A Gaussian option's [`OptionDef`] is a
//! learned policy over the placeholder action, so that its mask holds
//! "continue" and "end" as its termination allows. What picks θ (CACLA) is
//! the learner's (`agent/cacla.rs`).

use crate::action::{Bounds, BoundsError};
use crate::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, OptionSetError, Termination};
use std::sync::Arc;

/// A closed-loop policy over continuous actions, given the option's
/// argument θ.
///
/// Implementations must be pure functions of `features` and `theta`, so that
/// runs stay reproducible and the option memoryless.
pub trait ContinuousController: Send + Sync + std::fmt::Debug {
    /// Writes the action for `features` under argument `theta` into
    /// `action` (the environment's box; the hierarchy clips it there).
    fn act(&self, features: &[f32], theta: &[f32], action: &mut [f32]);
    /// Whether the option ends after acting on `features`.
    fn ends(&self, features: &[f32], theta: &[f32]) -> bool;
}

/// One option over continuous actions: its name, the box of its argument
/// (empty: no argument) and its policy.
#[derive(Clone, Debug)]
pub struct ContinuousOption {
    /// Name, unique in its set.
    pub name: String,
    /// θ's box, chosen when the option starts.
    pub argument: Bounds,
    /// π_ω and β_ω.
    pub policy: ContinuousPolicy,
}

/// What an option over continuous actions acts, and when it ends.
#[derive(Clone, Debug)]
pub enum ContinuousPolicy {
    /// A controller of (features, θ), which also says when the option ends.
    Controller(Arc<dyn ContinuousController>),
    /// Learned: a Gaussian over the environment's box, whose mean and log σ
    /// are outputs of the learner's network at `x ++ ω` (as a learned
    /// discrete option's actions are), ending as [`GaussianEnds`] says.
    Gaussian(GaussianEnds),
}

/// When a learned Gaussian option ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaussianEnds {
    /// After every step: a one-step option.
    Always,
    /// When the episode ends.
    Never,
    /// Learned: the network's "end" output beside its action, sampled at
    /// every step (as a discrete option's learned termination).
    Learned,
}

impl ContinuousOption {
    /// An option named `name` with argument θ ∈ [low, high] (both empty for
    /// none); a bad box is an error naming the option and `argument`.
    pub fn new(
        name: &str,
        low: Vec<f32>,
        high: Vec<f32>,
        controller: Arc<dyn ContinuousController>,
    ) -> Result<ContinuousOption, BoundsError> {
        let argument = Bounds::new(&format!("option `{name}`: argument"), low, high)?;
        Ok(ContinuousOption { name: name.into(), argument, policy: ContinuousPolicy::Controller(controller) })
    }

    /// A learned Gaussian option named `name`, without argument, ending as
    /// `ends` says.
    pub fn gaussian(name: &str, ends: GaussianEnds) -> ContinuousOption {
        ContinuousOption { name: name.into(), argument: Bounds::empty(), policy: ContinuousPolicy::Gaussian(ends) }
    }

    /// Whether the option's policy is a learned Gaussian.
    pub fn is_gaussian(&self) -> bool {
        matches!(self.policy, ContinuousPolicy::Gaussian(_))
    }

    /// Whether the option takes an argument (`d > 0`).
    pub fn is_parametric(&self) -> bool {
        self.argument.dim() > 0
    }
}

/// Options over continuous actions with their initiation sets: the OOIs are
/// those of [`ContinuousOptions::set`], the controllers and arguments here.
#[derive(Clone, Debug)]
pub struct ContinuousOptions {
    set: OptionSet,
    options: Vec<ContinuousOption>,
    actions: Bounds,
}

impl ContinuousOptions {
    /// `options` over an environment whose actions are the box `actions`,
    /// with `initiation[j]` the initiation set of option `j`; checked as
    /// [`OptionSet::new`] checks (sizes, unique names).
    pub fn new(
        actions: Bounds,
        options: Vec<ContinuousOption>,
        initiation: Vec<InitiationSet>,
    ) -> Result<ContinuousOptions, OptionSetError> {
        // A controller's option has empty tables (the discrete path reports
        // it uncovered); a Gaussian one learns over the placeholder action,
        // so that its mask holds "continue" and "end" as its termination
        // allows.
        let defs = options
            .iter()
            .map(|o| match o.policy {
                ContinuousPolicy::Controller(_) => OptionDef {
                    name: o.name.clone(),
                    policy: OptionPolicy::Fixed(vec![]),
                    termination: Termination::Table(vec![]),
                },
                ContinuousPolicy::Gaussian(ends) => OptionDef {
                    name: o.name.clone(),
                    policy: OptionPolicy::Learned { allowed: vec![true] },
                    termination: match ends {
                        GaussianEnds::Always => Termination::Always,
                        GaussianEnds::Never => Termination::Never,
                        GaussianEnds::Learned => Termination::Learned,
                    },
                },
            })
            .collect();
        let set = OptionSet::new(1, defs, initiation)?;
        Ok(ContinuousOptions { set, options, actions })
    }

    /// The options' names and OOIs, as the discrete top level sees them.
    pub fn set(&self) -> &OptionSet {
        &self.set
    }
    /// The options.
    pub fn options(&self) -> &[ContinuousOption] {
        &self.options
    }
    /// The environment's box of actions.
    pub fn actions(&self) -> &Bounds {
        &self.actions
    }
    /// Entries of the action that a learned Gaussian draws: the box's
    /// dimension if any option is one, else 0 (the learner's network then
    /// has no Gaussian head).
    pub fn gaussian_dim(&self) -> usize {
        if self.options.iter().any(ContinuousOption::is_gaussian) {
            self.actions.dim()
        } else {
            0
        }
    }
}

/// Why [`ContinuousOptions::with_fixed_argument`] cannot fix an argument.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FixedArgumentError {
    /// θ has another number of entries than the option's argument.
    #[error("option `{option}`: argument: θ has {found} entries, the option takes {expected}")]
    Dim {
        /// The option.
        option: String,
        /// Entries of its argument.
        expected: usize,
        /// Entries given.
        found: usize,
    },
    /// An entry of θ outside the option's box.
    #[error("option `{option}`: argument: θ[{index}] = {value} is outside [{low}, {high}]")]
    Outside {
        /// The option.
        option: String,
        /// The entry.
        index: usize,
        /// Its value.
        value: f32,
        /// The box's bounds there.
        low: f32,
        /// The box's bounds there.
        high: f32,
    },
}

impl ContinuousOptions {
    /// The same options and OOIs with every parametric option's argument
    /// fixed at `theta` (its box shrunk to that point, so that whatever
    /// picks θ can only pick it): the "best fixed argument" an agent with
    /// learned arguments is compared against. Every parametric option must
    /// take `theta.len()` reals and hold `theta` in its box.
    pub fn with_fixed_argument(&self, theta: &[f32]) -> Result<ContinuousOptions, FixedArgumentError> {
        let mut fixed = self.clone();
        for o in fixed.options.iter_mut().filter(|o| o.is_parametric()) {
            let b = &o.argument;
            if b.dim() != theta.len() {
                return Err(FixedArgumentError::Dim { option: o.name.clone(), expected: b.dim(), found: theta.len() });
            }
            for (index, &value) in theta.iter().enumerate() {
                let (low, high) = (b.low()[index], b.high()[index]);
                // NaN is outside every box.
                if !(low <= value && value <= high) {
                    return Err(FixedArgumentError::Outside { option: o.name.clone(), index, value, low, high });
                }
            }
            o.argument = Bounds::new(&format!("option `{}`: argument", o.name), theta.to_vec(), theta.to_vec())
                .expect("a finite point inside a checked box");
        }
        Ok(fixed)
    }
}

/// The controller of a primitive Gaussian option: it acts its argument
/// (`action = θ`) for one step, then ends. With CACLA drawing θ around a
/// learned mean by observation, such an option is a Gaussian policy over the
/// environment's box of actions: an agent without options
/// ([`ContinuousOptions::primitive`]), or one option beside others.
#[derive(Clone, Copy, Debug, Default)]
pub struct ActArgument;

impl ContinuousController for ActArgument {
    fn act(&self, _: &[f32], theta: &[f32], action: &mut [f32]) {
        action.copy_from_slice(theta);
    }
    fn ends(&self, _: &[f32], _: &[f32]) -> bool {
        true
    }
}

impl ContinuousOption {
    /// An option named `name` whose argument is an action in `actions`,
    /// acted for one step ([`ActArgument`]).
    pub fn primitive(name: &str, actions: &Bounds) -> ContinuousOption {
        ContinuousOption {
            name: name.into(),
            argument: actions.clone(),
            policy: ContinuousPolicy::Controller(Arc::new(ActArgument)),
        }
    }
}

impl ContinuousOptions {
    /// No options: one option `gaussian`, available everywhere, whose
    /// argument is the action itself ([`ContinuousOption::primitive`]).
    /// Under CACLA the agent is then a memoryless Gaussian policy over the
    /// box, its mean learned by observation (van Hasselt & Wiering's CACLA
    /// over primitive actions).
    pub fn primitive(actions: Bounds) -> ContinuousOptions {
        let gaussian = ContinuousOption::primitive("gaussian", &actions);
        ContinuousOptions::new(actions, vec![gaussian], vec![InitiationSet::everywhere(1)])
            .expect("one option, one initiation set")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug)]
    struct Zero;
    impl ContinuousController for Zero {
        fn act(&self, _: &[f32], _: &[f32], action: &mut [f32]) {
            action.fill(0.0);
        }
        fn ends(&self, _: &[f32], _: &[f32]) -> bool {
            true
        }
    }

    /// An argument with `low > high` is refused, naming the option and the
    /// field; an empty box is an option without argument.
    #[test]
    fn a_bad_argument_names_the_option_and_the_field() {
        let e = ContinuousOption::new("set", vec![0.0, 3.0], vec![1.0, 1.0], Arc::new(Zero)).unwrap_err();
        assert_eq!(e.to_string(), "option `set`: argument: low[1] = 3 is above high[1] = 1");
        assert!(matches!(e, BoundsError::LowAboveHigh { index: 1, .. }));
        let plain = ContinuousOption::new("stop", vec![], vec![], Arc::new(Zero)).unwrap();
        assert!(!plain.is_parametric());
        // Names stay unique, as in any option set.
        let actions = Bounds::new("actions", vec![0.0], vec![1.0]).unwrap();
        let twice = vec![plain.clone(), plain];
        let e = ContinuousOptions::new(actions, twice, vec![InitiationSet::everywhere(2); 2]).unwrap_err();
        assert_eq!(e, OptionSetError::DuplicateName("stop".into()));
    }

    /// The primitive option acts its argument and ends after one step; its
    /// argument's box is the environment's.
    #[test]
    fn the_primitive_option_acts_its_argument() {
        let actions = Bounds::new("actions", vec![-1.0, 0.0], vec![1.0, 2.0]).unwrap();
        let set = ContinuousOptions::primitive(actions.clone());
        assert_eq!(set.options().len(), 1);
        let o = &set.options()[0];
        assert_eq!((o.name.as_str(), &o.argument), ("gaussian", &actions));
        let mut action = [0.0; 2];
        let ContinuousPolicy::Controller(c) = &o.policy else { panic!("a controller") };
        c.act(&[5.0], &[0.25, 1.5], &mut action);
        assert_eq!(action, [0.25, 1.5]);
        assert!(c.ends(&[5.0], &[0.25, 1.5]));
        assert_eq!(set.set().n_options(), 1);
    }

    /// Fixing the argument shrinks every parametric option's box to the
    /// point, leaves the others and the OOIs, and refuses a θ of the wrong
    /// size or outside a box, naming the option.
    #[test]
    fn a_fixed_argument_is_a_point_box() {
        let actions = Bounds::new("actions", vec![0.0], vec![4.0]).unwrap();
        let go = ContinuousOption::new("go", vec![0.0], vec![4.0], Arc::new(Zero)).unwrap();
        let stop = ContinuousOption::new("stop", vec![], vec![], Arc::new(Zero)).unwrap();
        let mut after = InitiationSet::everywhere(2);
        after.after[1] = false;
        let set = ContinuousOptions::new(actions, vec![go, stop], vec![after.clone(), after]).unwrap();
        let fixed = set.with_fixed_argument(&[1.5]).unwrap();
        assert_eq!((fixed.options()[0].argument.low(), fixed.options()[0].argument.high()), (&[1.5][..], &[1.5][..]));
        assert_eq!(fixed.options()[1].argument.dim(), 0);
        assert_eq!(fixed.set(), set.set());
        let e = set.with_fixed_argument(&[1.0, 2.0]).unwrap_err();
        assert_eq!(e.to_string(), "option `go`: argument: θ has 2 entries, the option takes 1");
        let e = set.with_fixed_argument(&[4.5]).unwrap_err();
        assert_eq!(e.to_string(), "option `go`: argument: θ[0] = 4.5 is outside [0, 4]");
        assert!(set.with_fixed_argument(&[f32::NAN]).is_err());
    }
}
