//! Option sets for explicit POMDPs, whatever their actions.
//!
//! - `alternate-2`: two options that learn their policies (over every
//!   action) and terminations, each of which may only follow the other
//!   (either may start an episode): the `ooi` agent of the ABAB experiment
//!   (Theorem 2), where they must learn to emit one letter each and to end
//!   after it.

use crate::options::{InitiationSet, OptionDef, OptionSet};

/// Names of the built-in sets.
pub const NAMES: [&str; 1] = ["alternate-2"];

/// The built-in set called `name`.
pub fn by_name(name: &str, n_actions: usize) -> Option<OptionSet> {
    (name == NAMES[0]).then(|| alternate(n_actions))
}

/// Two learned options, each only after the other.
pub fn alternate(n_actions: usize) -> OptionSet {
    let init = vec![InitiationSet::after(2, &[1]), InitiationSet::after(2, &[0])];
    OptionSet::new(n_actions, vec![OptionDef::learned("ω1", n_actions), OptionDef::learned("ω2", n_actions)], init)
        .expect("consistent")
}
