//! Object gathering's 12 options and the paper's expert (section "Object
//! Gathering").
//!
//! ω_R1..R4 may only go to the root, ω_G1..G4 only to terminal A (green),
//! ω_B1..B4 only to terminal B (blue): their policies are fixed by their one
//! allowed action; their terminations are learned. OOIs: after R_i only G_i
//! or B_i; after any G only R1 or R2; after any B only R3 or R4; any option
//! may start an episode. The names say nothing of what the options mean: the
//! agent has to find out.
//!
//! The **expert** interprets them (the paper's words): R1..R4 go to the root
//! from a full green, empty green, full blue, empty blue terminal; G_i and B_i
//! go to a terminal from the root after R_i. It goes back to a terminal while
//! it was full and switches when it was empty, ending every option after one
//! journey; its expected return is 10.

use crate::envs::object_gathering::{ROOT, TERMINAL_A, TERMINAL_B};
use crate::options::{FixedTopLevel, InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};

/// Names of the built-in sets.
pub const NAMES: [&str; 1] = ["object-gathering-12"];

/// The built-in set called `name`.
pub fn by_name(name: &str) -> Option<OptionSet> {
    (name == NAMES[0]).then(twelve)
}

/// The expert for the set called `name`: the set with every option ending
/// after one journey, and the fixed top level.
pub fn expert(name: &str) -> Option<(OptionSet, FixedTopLevel)> {
    (name == NAMES[0]).then(|| {
        let set = twelve();
        let options =
            set.options().iter().map(|o| OptionDef { termination: Termination::Always, ..o.clone() }).collect();
        let set = OptionSet::new(3, options, set.initiation_sets().to_vec()).expect("consistent");
        (set, expert_top_level(2, 1))
    })
}

const R: [usize; 4] = [0, 1, 2, 3];
const G: [usize; 4] = [4, 5, 6, 7];
const B: [usize; 4] = [8, 9, 10, 11];

/// The 12 options with their OOIs.
pub fn twelve() -> OptionSet {
    let mut options = vec![];
    for (prefix, action) in [("R", ROOT), ("G", TERMINAL_A), ("B", TERMINAL_B)] {
        for i in 1..=4 {
            options.push(OptionDef {
                name: format!("{prefix}{i}"),
                policy: OptionPolicy::Fixed(vec![action; 2]),
                termination: Termination::Learned,
            });
        }
    }
    OptionSet::new(3, options, oois()).expect("the 12-option set is consistent")
}

/// The published OOIs of 12 options in the order R1..R4, G1..G4, B1..B4
/// (shared with [`crate::option_sets::khepera`]).
pub fn oois() -> Vec<InitiationSet> {
    let mut initiation: Vec<InitiationSet> = (0..12).map(|_| InitiationSet::after(12, &[])).collect();
    for i in 0..4 {
        initiation[G[i]].after[R[i]] = true;
        initiation[B[i]].after[R[i]] = true;
        for j in 0..4 {
            let r_after_green = if i < 2 { G[j] } else { B[j] };
            initiation[R[i]].after[r_after_green] = true;
        }
    }
    initiation
}

/// The expert's μ over (previous option, observation), for `n_observations`
/// observations of which `full` is "at a full terminal" (shared with
/// [`crate::option_sets::khepera`], whose index is its QR reading).
pub fn expert_top_level(n_observations: usize, full: usize) -> FixedTopLevel {
    let mut table = vec![vec![None; n_observations]; 13];
    let row = |o: Option<usize>| o.map_or(0, |j| j + 1);
    // Start: go to green.
    table[row(None)] = vec![Some(G[0]); n_observations];
    // At a terminal: the R option that says which terminal and whether it
    // was full or empty.
    for j in 0..4 {
        table[row(Some(G[j]))] = vec![Some(R[1]); n_observations];
        table[row(Some(G[j]))][full] = Some(R[0]);
        table[row(Some(B[j]))] = vec![Some(R[3]); n_observations];
        table[row(Some(B[j]))][full] = Some(R[2]);
    }
    // At the root: back to a full terminal, to the other one after an empty.
    table[row(Some(R[0]))] = vec![Some(G[0]); n_observations];
    table[row(Some(R[1]))] = vec![Some(B[1]); n_observations];
    table[row(Some(R[2]))] = vec![Some(B[2]); n_observations];
    table[row(Some(R[3]))] = vec![Some(G[3]); n_observations];
    FixedTopLevel { table }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::option_sets::followers;

    #[test]
    fn oois_are_the_published_ones() {
        let set = twelve();
        assert_eq!(set.n_outputs(), 30);
        assert_eq!(followers(&set, "R1"), ["G1", "B1"]);
        assert_eq!(followers(&set, "R4"), ["G4", "B4"]);
        for g in ["G1", "G2", "G3", "G4"] {
            assert_eq!(followers(&set, g), ["R1", "R2"]);
        }
        for b in ["B1", "B4"] {
            assert_eq!(followers(&set, b), ["R3", "R4"]);
        }
        assert!(set.check_successors(Some(2)).is_ok());
        // Inside G2: its one action, continue or end.
        let mut mask = vec![0.0; 30];
        assert_eq!(set.option_mask(5, Some(0), &mut mask), 2);
        assert_eq!((mask[12 + TERMINAL_A], mask[15 + 12 + TERMINAL_A]), (1.0, 1.0));
    }

    #[test]
    fn the_expert_respects_the_oois() {
        let (set, mu) = expert("object-gathering-12").unwrap();
        let mut mask = vec![0.0; set.n_outputs()];
        for previous in std::iter::once(None).chain((0..12).map(Some)) {
            for x in 0..2 {
                if let Some(o) = mu.choose(Some(x), previous) {
                    set.top_mask(Some(x), previous, &mut mask);
                    assert_eq!(mask[o], 1.0, "μ picks {o} after {previous:?} in {x}");
                }
            }
        }
        assert!(set.options().iter().all(|o| o.termination == Termination::Always));
    }
}
