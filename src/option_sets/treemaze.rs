//! TreeMaze's option sets (section "TreeMaze"), as the published code builds
//! them.
//!
//! - **14 options** ([`fourteen`]): 6 partial-knowledge options `0--`, `1--`,
//!   `00-` … `11-` go right one cell and end; 8 full-knowledge options `000` …
//!   `111` go to their leaf and never end. OOIs: a partial option may only be
//!   followed by its two children (`0--` → `00-`, `01-`; `00-` → `000`,
//!   `001`), a full option only by itself. The paper's text allows instead
//!   "itself, or one where a single 0 or − has been flipped to 1"; the code's
//!   rule is what reproduced the published curve.
//! - **8 options** ([`eight`]): the full-knowledge ones, ending after each of
//!   their first `height − 1` steps in the root corridor (so the top level
//!   sees the second and third bits), then going to their leaf. OOIs: itself,
//!   or one with a single 0 after its last 1 flipped to 1
//!   (`000` → `000`, `001`, `010`, `100`; `010` → `010`, `011`; odd ones →
//!   themselves).
//! - **4 options** ([`four`]): those of the 8 whose last bit is 0, with the
//!   same OOIs restricted to them; half the goals cannot be reached.
//!
//! Every option may start an episode. Each function generalises to any
//! corridor length and height.

use crate::envs::treemaze::{TreeMaze, TreeMazeConfig, DOWN, RIGHT, UP};
use crate::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};

/// Names of the built-in sets, for `--help` and error messages.
pub const NAMES: [&str; 3] = ["treemaze-14", "treemaze-8", "treemaze-4"];

/// The built-in set called `name`, or `None`.
pub fn by_name(name: &str, config: &TreeMazeConfig) -> Option<OptionSet> {
    match name {
        "treemaze-14" => Some(fourteen(config)),
        "treemaze-8" => Some(eight(config)),
        "treemaze-4" => Some(four(config)),
        _ => None,
    }
}

/// Name of a memory state: `bits` (most significant first) of which the
/// first `known` are known, as `01-`.
fn name(bits: usize, known: usize, height: usize) -> String {
    (0..height)
        .map(|i| {
            if i < known {
                if (bits >> (known - 1 - i)) & 1 == 1 {
                    '1'
                } else {
                    '0'
                }
            } else {
                '-'
            }
        })
        .collect()
}

/// The policy of the full-knowledge option for leaf `leaf`: right along a
/// corridor; at the junction of depth `d`, up if bit `d` is 0, down if 1.
fn to_leaf(config: &TreeMazeConfig, leaf: usize) -> Vec<usize> {
    let h = config.height;
    (0..config.n_observations())
        .map(|x| {
            let (depth, distance, _) = TreeMaze::decode_observation(config, x);
            if distance > 0 || depth == h {
                RIGHT
            } else if (leaf >> (h - 1 - depth)) & 1 == 0 {
                UP
            } else {
                DOWN
            }
        })
        .collect()
}

/// The 14-option set (for height 3; `2^height − 2` partial and `2^height`
/// full options in general).
pub fn fourteen(config: &TreeMazeConfig) -> OptionSet {
    let h = config.height;
    let n_obs = config.n_observations();
    // (known bits, bits) for every partial then every full memory state.
    let mut states = vec![];
    for known in 1..=h {
        for bits in 0..1usize << known {
            states.push((known, bits));
        }
    }
    let options = states
        .iter()
        .map(|&(known, bits)| OptionDef {
            name: name(bits, known, h),
            policy: if known < h {
                OptionPolicy::Fixed(vec![RIGHT; n_obs])
            } else {
                OptionPolicy::Fixed(to_leaf(config, bits))
            },
            termination: if known < h { Termination::Always } else { Termination::Never },
        })
        .collect::<Vec<_>>();
    let n = states.len();
    let initiation = states
        .iter()
        .map(|&(known, bits)| {
            let previous: Vec<usize> = states
                .iter()
                .enumerate()
                .filter(|(_, &(pk, pb))| (pk + 1 == known && pb == bits >> 1) || (known == h && pk == h && pb == bits))
                .map(|(j, _)| j)
                .collect();
            InitiationSet::after(n, &previous)
        })
        .collect();
    OptionSet::new(3, options, initiation).expect("the 14-option set is consistent")
}

/// Whether `next` may follow `previous` in the 8-option set: the same leaf,
/// or a single 0 after the last 1 of `previous` flipped to 1.
fn may_follow(previous: usize, next: usize, height: usize) -> bool {
    if previous == next {
        return true;
    }
    let flipped = previous ^ next;
    let single = flipped.count_ones() == 1 && next & flipped != 0;
    // Positions below the lowest set bit of `previous` (all, if it is 0).
    let below_last_one = if previous == 0 { (1 << height) - 1 } else { (previous & previous.wrapping_neg()) - 1 };
    single && flipped & below_last_one != 0
}

fn full_with_early_end(config: &TreeMazeConfig, leaves: &[usize]) -> OptionSet {
    let h = config.height;
    let end_early: Vec<bool> = (0..config.n_observations())
        .map(|x| {
            let (depth, distance, _) = TreeMaze::decode_observation(config, x);
            let position = config.corridor - 1 - distance;
            depth == 0 && position + 1 < h
        })
        .collect();
    let options = leaves
        .iter()
        .map(|&leaf| OptionDef {
            name: name(leaf, h, h),
            policy: OptionPolicy::Fixed(to_leaf(config, leaf)),
            termination: Termination::Table(end_early.clone()),
        })
        .collect::<Vec<_>>();
    let n = leaves.len();
    let initiation = leaves
        .iter()
        .map(|&next| {
            let previous: Vec<usize> = (0..n).filter(|&j| may_follow(leaves[j], next, h)).collect();
            InitiationSet::after(n, &previous)
        })
        .collect();
    OptionSet::new(3, options, initiation).expect("the 8-option set is consistent")
}

/// The 8-option set.
pub fn eight(config: &TreeMazeConfig) -> OptionSet {
    let leaves: Vec<usize> = (0..1 << config.height).collect();
    full_with_early_end(config, &leaves)
}

/// The 4-option set: the even leaves of the 8-option set.
pub fn four(config: &TreeMazeConfig) -> OptionSet {
    let leaves: Vec<usize> = (0..1 << config.height).filter(|l| l % 2 == 0).collect();
    full_with_early_end(config, &leaves)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::option_sets::followers;

    #[test]
    fn fourteen_matches_the_published_oois() {
        let set = fourteen(&TreeMazeConfig::default());
        assert_eq!(set.n_options(), 14);
        assert_eq!(set.n_outputs(), 34);
        assert_eq!(followers(&set, "0--"), ["00-", "01-"]);
        assert_eq!(followers(&set, "1--"), ["10-", "11-"]);
        assert_eq!(followers(&set, "10-"), ["100", "101"]);
        assert_eq!(followers(&set, "011"), ["011"]);
        let mut mask = vec![0.0; 34];
        assert_eq!(set.top_mask(Some(0), None, &mut mask), 14, "any option may start an episode");
        assert!(set.check_successors(Some(40)).is_ok());
    }

    #[test]
    fn eight_and_four_match_the_published_oois() {
        let set = eight(&TreeMazeConfig::default());
        assert_eq!(set.n_options(), 8);
        assert_eq!(followers(&set, "000"), ["000", "001", "010", "100"]);
        assert_eq!(followers(&set, "010"), ["010", "011"]);
        assert_eq!(followers(&set, "100"), ["100", "101", "110"]);
        assert_eq!(followers(&set, "110"), ["110", "111"]);
        for odd in ["001", "011", "101", "111"] {
            assert_eq!(followers(&set, odd), [odd]);
        }
        let set = four(&TreeMazeConfig::default());
        let names: Vec<_> = set.options().iter().map(|o| o.name.as_str()).collect();
        assert_eq!(names, ["000", "010", "100", "110"]);
        assert_eq!(followers(&set, "000"), ["000", "010", "100"]);
        assert_eq!(followers(&set, "100"), ["100", "110"]);
        assert_eq!(followers(&set, "010"), ["010"]);
    }

    /// The 8-set ends after its steps from cells 0 and 1 of the root
    /// corridor, so the top level decides at cells 0, 1 and 2.
    #[test]
    fn eight_ends_in_the_first_two_cells() {
        let c = TreeMazeConfig::default();
        let set = eight(&c);
        let mut mask = vec![0.0; set.n_outputs()];
        let half = 11;
        for (position, ends) in [(0, true), (1, true), (2, false), (3, false), (4, false)] {
            let x = TreeMaze::observation_index(&c, 0, 4 - position, 0);
            assert_eq!(set.option_mask(0, Some(x), &mut mask), 1);
            assert_eq!(mask[half + 8 + RIGHT] == 1.0, ends, "position {position}");
        }
    }
}
