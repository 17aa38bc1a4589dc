//! DuplicatedInput's designed option set (section "Modified DuplicatedInput"):
//! two options, ω1 and ω2, whose policies (over all 20 actions) and
//! terminations are learned; OOIs: ω2 may not follow itself, ω1 may follow
//! anything, either may start an episode. Nothing says what each should do;
//! the agent finds that one copies and the other skips.
//!
//! Random OOIs for the same task are [`OptionSet::random_oois`], drawn anew
//! for every run (option set names `random-N`).

use crate::options::{InitiationSet, OptionDef, OptionSet};

/// Names of the built-in sets.
pub const NAMES: [&str; 1] = ["duplicated-input-2"];

/// The built-in set called `name`.
pub fn by_name(name: &str, n_actions: usize) -> Option<OptionSet> {
    (name == NAMES[0]).then(|| two(n_actions))
}

/// The two options with their OOIs.
pub fn two(n_actions: usize) -> OptionSet {
    let init = vec![InitiationSet::after(2, &[0, 1]), InitiationSet::after(2, &[0])];
    OptionSet::new(n_actions, vec![OptionDef::learned("ω1", n_actions), OptionDef::learned("ω2", n_actions)], init)
        .expect("consistent")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omega_2_may_not_follow_itself() {
        let set = two(20);
        let mut mask = vec![0.0; set.n_outputs()];
        assert_eq!(set.n_outputs(), 44);
        assert_eq!(set.top_mask(Some(0), Some(1), &mut mask), 1);
        assert_eq!(mask[0], 1.0);
        assert_eq!(set.top_mask(Some(0), Some(0), &mut mask), 2);
        assert_eq!(set.top_mask(Some(0), None, &mut mask), 2);
        assert_eq!(set.option_mask(1, Some(3), &mut mask), 40);
    }
}
