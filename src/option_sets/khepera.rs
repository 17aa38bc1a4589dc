//! The robot's options in [`crate::envs::Khepera`]: closed-loop controllers
//! that drive to the red, green or blue marker and end when its QR code is
//! readable (section "Object Gathering": "Fixed options allow the robot to
//! move towards the largest red, green or blue blob in its field of view. The
//! options terminate as soon as a QR-code is in front of the camera and close
//! enough to be read.").
//!
//! `khepera-12` has the 12 options of object gathering, ω_R1..R4, ω_G1..G4
//! and ω_B1..B4, with the same OOIs
//! ([`crate::option_sets::object_gathering::oois`]), and the same expert;
//! each option is now about a hundred primitive steps. `khepera-primitive`
//! has one one-step option per primitive action, for agents without options
//! (the top level then picks every action).
//!
//! [`GoTo`], the controller, is memoryless, as the paper's options are:
//! - its QR code readable and its colour large (size > 0.2): stop, and end;
//! - its colour in view: turn towards it until it is within the middle fifth
//!   of the image (x in 0.4–0.6), then drive forwards;
//! - otherwise: turn left to search.
//!
//! Like the robot's, it only knows what it sees: from the other terminal's
//! bay, behind the centre wall, its marker never comes into view and it turns
//! on the spot until the episode's step limit. That is what the paper's
//! options are ("towards the largest … blob in its field of view"), and what
//! makes the task partially observable: a terminal cannot be reached from
//! the other one directly, only through the root, where nothing shows where
//! the robot came from. (A first version headed for the root when its
//! colour was out of view. Then a memoryless agent without OOIs solved the
//! task by alternating terminals, choosing "go to blue" at the green terminal:
//! 9.89 against the expert's 9.95 in 4 runs.)

use crate::envs::khepera::{FORWARD, LEFT, QR, RIGHT, STOP};
use crate::option_sets::object_gathering;
use crate::options::{
    Controller, ControllerRef, FixedTopLevel, InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination,
};
use std::sync::Arc;

/// Names of the built-in sets.
pub const NAMES: [&str; 2] = ["khepera-12", "khepera-primitive"];

/// The built-in set called `name`.
pub fn by_name(name: &str) -> Option<OptionSet> {
    match name {
        "khepera-12" => Some(twelve()),
        "khepera-primitive" => Some(primitive()),
        _ => None,
    }
}

/// The expert for `khepera-12`: object gathering's, reading the QR digit
/// (index 2 is "QR 1": a full terminal).
pub fn expert(name: &str) -> Option<(OptionSet, FixedTopLevel)> {
    (name == NAMES[0]).then(|| (twelve(), object_gathering::expert_top_level(11, 2)))
}

/// Size above which a marker counts as reached (with its QR code readable).
const REACHED: f32 = 0.2;
/// The middle of the image, where a blob counts as centred.
const CENTRED: (f32, f32) = (0.4, 0.6);

/// Drives to the marker of colour `colour` (0 red, 1 green, 2 blue).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GoTo {
    /// Colour index.
    pub colour: usize,
}

impl GoTo {
    fn steer(x: f32) -> usize {
        if x < CENTRED.0 {
            LEFT
        } else if x > CENTRED.1 {
            RIGHT
        } else {
            FORWARD
        }
    }
}

impl Controller for GoTo {
    fn act(&self, f: &[f32]) -> usize {
        let (x, size) = (f[3 * self.colour], f[3 * self.colour + 2]);
        if self.ends(f) {
            STOP
        } else if size > 0.0 {
            GoTo::steer(x)
        } else {
            LEFT
        }
    }

    fn ends(&self, f: &[f32]) -> bool {
        f[3 * self.colour + 2] > REACHED && qr_readable(f)
    }
}

fn qr_readable(f: &[f32]) -> bool {
    f[QR..QR + 10].iter().any(|&q| q > 0.0)
}

/// The 12 options with object gathering's OOIs.
pub fn twelve() -> OptionSet {
    let mut options = vec![];
    for (colour, prefix) in ["R", "G", "B"].iter().enumerate() {
        let go = ControllerRef(Arc::new(GoTo { colour }));
        for i in 1..=4 {
            options.push(OptionDef {
                name: format!("{prefix}{i}"),
                policy: OptionPolicy::Controller(go.clone()),
                termination: Termination::Controller(go.clone()),
            });
        }
    }
    OptionSet::new(4, options, object_gathering::oois()).expect("the 12-option set is consistent")
}

/// One one-step option per primitive action, each may follow any.
pub fn primitive() -> OptionSet {
    let options = ["forward", "left", "right", "stop"]
        .iter()
        .enumerate()
        .map(|(a, name)| OptionDef {
            name: name.to_string(),
            policy: OptionPolicy::Fixed(vec![a; 11]),
            termination: Termination::Always,
        })
        .collect();
    OptionSet::new(4, options, vec![InitiationSet::everywhere(4); 4]).expect("consistent")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::envs::khepera::{Khepera, KheperaConfig, Pose, MARKERS, QR_RANGE};
    use crate::{Environment, Observation, Rng};
    use rand::{Rng as _, SeedableRng};

    #[test]
    fn the_controller_follows_its_rules() {
        let go = GoTo { colour: 1 };
        let mut f = [0.0f32; 19];
        assert_eq!(go.act(&f), LEFT, "nothing in view: search");
        f[0..3].copy_from_slice(&[0.5, 0.3, 0.01]);
        assert_eq!(go.act(&f), LEFT, "only red in view: search on");
        f[3..6].copy_from_slice(&[0.5, 0.4, 0.01]);
        assert_eq!(go.act(&f), FORWARD, "green centred");
        f[3] = 0.2;
        assert_eq!(go.act(&f), LEFT);
        f[3] = 0.9;
        assert_eq!(go.act(&f), RIGHT);
        f[QR + 1] = 1.0;
        assert!(!go.ends(&f), "a QR code, but green is small: not here");
        f[5] = 0.5;
        assert!(go.ends(&f));
        assert_eq!(go.act(&f), STOP);
    }

    #[test]
    fn oois_and_expert_are_object_gatherings() {
        let set = twelve();
        let og = object_gathering::twelve();
        assert_eq!(set.initiation_sets(), og.initiation_sets());
        let (_, mu) = expert("khepera-12").unwrap();
        let mut mask = vec![0.0; set.n_outputs()];
        for previous in std::iter::once(None).chain((0..12).map(Some)) {
            for x in 0..11 {
                let o = mu.choose(Some(x), previous).unwrap();
                set.top_mask(Some(x), previous, &mut mask);
                assert_eq!(mask[o], 1.0, "μ picks {o} after {previous:?} in {x}");
            }
        }
        // After G1 at a full terminal (QR 1, index 2): R1; empty (QR 2): R2.
        assert_eq!(mu.choose(Some(2), Some(4)), Some(0));
        assert_eq!(mu.choose(Some(3), Some(4)), Some(1));
        assert!(set.check_successors(None).is_ok());
    }

    /// Runs option `option` of `twelve()` from `pose` until it ends;
    /// returns the primitive steps, or `None` after 1,000.
    pub(crate) fn journey(env: &mut Khepera, pose: Pose, colour: usize, rng: &mut Rng) -> Option<usize> {
        let set = twelve();
        let option = 4 * colour;
        let mut obs = Observation::for_env(env);
        env.set_state(pose, [4, 4], 3, &mut obs);
        let mut mask = vec![0.0; set.n_outputs()];
        for t in 1..=1000 {
            assert_eq!(set.option_mask_at(option, &obs, &mut mask), 1);
            let k = mask.iter().position(|&m| m > 0.0).unwrap();
            let out = set.output(k);
            let crate::options::Choice::Action(a) = out.choice else { unreachable!() };
            env.step(a, rng, &mut obs).unwrap();
            if out.end {
                return Some(t);
            }
        }
        None
    }

    /// The sweep: every option from 300 random free poses that can
    /// see its marker (some heading shows it: no wall in the way, in front of
    /// its panel), with the default noise, reaches it and ends, with its QR
    /// code readable and within range.
    #[test]
    fn every_option_reaches_its_marker_from_anywhere() {
        let mut rng = Rng::seed_from_u64(7);
        let mut env = Khepera::new(KheperaConfig::default());
        let mut steps = vec![];
        let mut failures = vec![];
        for (colour, marker) in MARKERS.iter().enumerate() {
            for _ in 0..300 {
                let pose = loop {
                    let (x, y) = (rng.random_range(0.0..4.0), rng.random_range(0.0..3.0));
                    if Khepera::is_free(x, y) && Khepera::in_sight((x, y), colour) {
                        break Pose { x, y, theta: rng.random_range(-std::f32::consts::PI..std::f32::consts::PI) };
                    }
                };
                match journey(&mut env, pose, colour, &mut rng) {
                    Some(t) => {
                        let p = env.pose();
                        let c = marker.centre;
                        let d = ((p.x - c.0).powi(2) + (p.y - c.1).powi(2)).sqrt();
                        assert!(d <= QR_RANGE + 1e-4, "ended {d} m from its marker, from {pose:?}");
                        steps.push(t);
                    }
                    None => failures.push((colour, pose)),
                }
            }
        }
        assert!(
            failures.len() <= 9,
            "{} of 900 journeys failed (≥ 99% must succeed), the first: {:?}",
            failures.len(),
            &failures[..failures.len().min(5)]
        );
        steps.sort_unstable();
        let median = steps[steps.len() / 2];
        eprintln!(
            "sweep: {} of 900 ended; steps min {} p10 {} median {median} p90 {} max {}",
            steps.len(),
            steps[0],
            steps[steps.len() / 10],
            steps[steps.len() * 9 / 10],
            steps[steps.len() - 1]
        );
        eprintln!("failed from: {failures:?}");
        assert!((50..=150).contains(&median), "median {median} steps");
    }

    /// The task's journeys, root → terminal → root, through the learner's
    /// episode loop's start poses: every one ends, in 50–150 steps.
    #[test]
    fn task_journeys_take_about_a_hundred_steps() {
        let mut rng = Rng::seed_from_u64(8);
        let mut env = Khepera::new(KheperaConfig::default());
        let mut steps = vec![];
        for _ in 0..100 {
            for terminal in [1, 2] {
                // From the root (as reset places the robot) to the terminal.
                let mut obs = Observation::for_env(&env);
                env.reset(&mut rng, &mut obs);
                let start = env.pose();
                let there = journey(&mut env, start, terminal, &mut rng).expect("reaches the terminal");
                let start = env.pose();
                let back = journey(&mut env, start, 0, &mut rng).expect("returns to the root");
                steps.extend([there, back]);
            }
        }
        steps.sort_unstable();
        let (min, median, max) = (steps[0], steps[steps.len() / 2], steps[steps.len() - 1]);
        eprintln!("task journeys: min {min} median {median} max {max}");
        assert!((50..=150).contains(&median) && max < 200, "min {min} median {median} max {max}");
    }
}
