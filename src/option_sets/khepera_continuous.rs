//! Parametric options for [`crate::envs::KheperaContinuous`]: "drive to the
//! marker of colour c at cruising speed θ", the continuous counterpart of
//! [`crate::option_sets::khepera`]'s [`GoTo`](crate::option_sets::khepera::GoTo).
//!
//! `khepera-continuous-12` has object gathering's 12 options, ω_R1..R4,
//! ω_G1..G4 and ω_B1..B4, with its OOIs
//! ([`crate::option_sets::object_gathering::oois`]); each takes one
//! argument, its cruising speed θ ∈ [`SPEED`] = [0.05, 0.5] m/s, chosen when
//! it starts and held while it runs. `khepera-continuous-primitive` is
//! [`ContinuousOptions::primitive`] over the wheel box: one one-step option
//! whose argument is the wheel speeds (a Gaussian policy under CACLA).
//! [`without_oois`] gives a set's options with every initiation set
//! everywhere (the `no-ooi` agent).
//!
//! [`DriveTo`], the controller, is memoryless, a pure function of the
//! features and θ:
//! - its QR code readable and its colour large (size > 0.2): stop, and end
//!   (as [`GoTo`](crate::option_sets::khepera::GoTo) ends; the code is read
//!   only below 0.1 m/s, so the option ends once the robot has slowed down);
//! - its colour in view: steer towards it (turning rate [`STEER`] × its
//!   bearing), driving forward at the cruising speed θ, slowed down as the
//!   bearing grows (none beyond [`TURN_ONLY`]), and at most [`APPROACH`]
//!   (0.08 m/s, sharp) once the marker is within [`BRAKE`] = 0.85 m (its
//!   distance read from its elevation in the image, [`marker_distance`]):
//!   the braking point; backing away at that speed within [`BACK_OFF`] =
//!   0.2 m (it came in at a bad angle, or too fast to stop);
//! - otherwise: turn left in place to search, at [`SEARCH`] rad/s.
//!
//! The argument is the trade-off of the environment's docs: a faster cruise
//! saves time, but above the speed from which the robot stops within the
//! 0.85 m it brakes over it hits the wall under the marker.

use crate::envs::khepera::{marker_distance, FOV, QR};
use crate::envs::khepera_continuous::{wheel_bounds, AXLE, WHEELS, WHEEL_SPEED};
use crate::option_sets::object_gathering;
use crate::options::parametric::{ContinuousController, ContinuousOption, ContinuousOptions};
use crate::options::{FixedTopLevel, InitiationSet};
use std::sync::Arc;

/// Names of the built-in sets.
pub const NAMES: [&str; 2] = ["khepera-continuous-12", "khepera-continuous-primitive"];

/// The built-in set called `name`, with its designed OOIs.
pub fn by_name(name: &str) -> Option<ContinuousOptions> {
    match name {
        "khepera-continuous-12" => Some(twelve()),
        "khepera-continuous-primitive" => Some(primitive()),
        _ => None,
    }
}

/// The expert top level over `khepera-continuous-12`: object gathering's,
/// reading the QR digit (index 2 is "QR 1", a full terminal), as
/// `khepera-12`'s. Its arguments are for the caller to give (fixed, or
/// learned).
pub fn expert(name: &str) -> Option<(ContinuousOptions, FixedTopLevel)> {
    (name == NAMES[0]).then(|| (twelve(), object_gathering::expert_top_level(11, 2)))
}

/// θ's box: the cruising speed (m/s).
pub const SPEED: (f32, f32) = (0.05, 0.5);
/// Size above which a marker counts as reached (with its QR code readable).
const REACHED: f32 = 0.2;
/// Distance (m) from which the robot brakes to [`APPROACH`], as the marker's
/// elevation in the image tells it ([`marker_distance`]).
pub const BRAKE: f32 = 0.85;
/// Distance (m) under which the robot backs away at [`APPROACH`] if the
/// code is not read: arriving at a good angle it is read from 0.3 m.
pub const BACK_OFF: f32 = 0.2;
/// Forward speed once braking (m/s): below the blur limit.
pub const APPROACH: f32 = 0.08;
/// Turning rate per radian of bearing (1/s).
pub const STEER: f32 = 1.5;
/// Turning rate per rad/s of the wheels' present turning rate.
pub const DAMPING: f32 = 0.6;
/// Bearing (rad) from which the robot turns without driving forward.
pub const TURN_ONLY: f32 = 0.35;
/// Turning rate of the search (rad/s).
pub const SEARCH: f32 = 0.5;

/// Drives to the marker of colour `colour` (0 red, 1 green, 2 blue) at the
/// cruising speed θ[0].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DriveTo {
    /// Colour index.
    pub colour: usize,
}

/// Wheel speeds `[left, right]` for forward speed `v` and turning rate `omega`.
fn wheels(v: f32, omega: f32, action: &mut [f32]) {
    action[0] = v - 0.5 * omega * AXLE;
    action[1] = v + 0.5 * omega * AXLE;
}

impl ContinuousController for DriveTo {
    fn act(&self, f: &[f32], theta: &[f32], action: &mut [f32]) {
        let (x, y, size) = (f[3 * self.colour], f[3 * self.colour + 1], f[3 * self.colour + 2]);
        if self.ends(f, theta) {
            wheels(0.0, 0.0, action);
        } else if size > 0.0 {
            // Positive bearing: the marker is left of the axis.
            let bearing = (0.5 - x) * FOV.0;
            let distance = marker_distance(y);
            let cruise = if distance < BACK_OFF {
                // Too close to read the code (off its axis, or still fast
                // after hitting the wall): back away.
                -APPROACH
            } else if distance < BRAKE {
                theta[0].min(APPROACH)
            } else {
                theta[0]
            };
            let v = cruise * (1.0 - bearing.abs() / TURN_ONLY).max(0.0);
            // The bearing falls at the turning rate: damping by the wheels'
            // rate, which lags the command, keeps the turn from overshooting.
            let turning = (f[WHEELS + 1] - f[WHEELS]) * WHEEL_SPEED / AXLE;
            wheels(v, STEER * bearing - DAMPING * turning, action);
        } else {
            wheels(0.0, SEARCH, action);
        }
    }

    fn ends(&self, f: &[f32], _: &[f32]) -> bool {
        f[3 * self.colour + 2] > REACHED && f[QR..QR + 10].iter().any(|&q| q > 0.0)
    }
}

/// The 12 options with object gathering's OOIs, each with its speed θ.
pub fn twelve() -> ContinuousOptions {
    let mut options = vec![];
    for (colour, prefix) in ["R", "G", "B"].iter().enumerate() {
        let drive: Arc<dyn ContinuousController> = Arc::new(DriveTo { colour });
        for i in 1..=4 {
            let name = format!("{prefix}{i}");
            let o = ContinuousOption::new(&name, vec![SPEED.0], vec![SPEED.1], drive.clone()).expect("0.05 ≤ 0.5");
            options.push(o);
        }
    }
    ContinuousOptions::new(wheel_bounds(), options, object_gathering::oois()).expect("the 12-option set is consistent")
}

/// One one-step option acting its argument, the wheel speeds.
pub fn primitive() -> ContinuousOptions {
    ContinuousOptions::primitive(wheel_bounds())
}

/// `set`'s options and argument boxes, every option available everywhere:
/// the top level chooses among all of them after any option (`oois =
/// "none"`).
pub fn without_oois(set: &ContinuousOptions) -> ContinuousOptions {
    let n = set.options().len();
    ContinuousOptions::new(set.actions().clone(), set.options().to_vec(), vec![InitiationSet::everywhere(n); n])
        .expect("the same options, one initiation set each")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::option_sets::khepera;

    fn act(colour: usize, f: &[f32], theta: f32) -> [f32; 2] {
        let mut a = [9.0; 2];
        DriveTo { colour }.act(f, &[theta], &mut a);
        a
    }

    /// Each rule by hand: search, steer, cruise, brake, back off, stop.
    #[test]
    fn the_controller_follows_its_rules() {
        let mut f = [0.0f32; 21];
        // Nothing in view: turn left in place at 0.5 rad/s (wheels ∓0.0225).
        let a = act(1, &f, 0.3);
        assert!((a[0] + 0.0225).abs() < 1e-6 && (a[1] - 0.0225).abs() < 1e-6, "{a:?}");
        f[0..3].copy_from_slice(&[0.5, 0.3, 0.01]);
        assert_eq!(act(1, &f, 0.3), a, "only red in view: search on");
        // Green centred, far (y = 0.4: 0.07 / tan(0.1 · 45°) = 0.89 m away):
        // straight at the cruising speed.
        f[3..6].copy_from_slice(&[0.5, 0.4, 0.05]);
        assert!((marker_distance(0.4) - 0.8896).abs() < 1e-3);
        assert_eq!(act(1, &f, 0.3), [0.3, 0.3]);
        assert_eq!(act(1, &f, 0.45), [0.45, 0.45], "θ is the speed");
        // Green 0.1 of the image left of centre: bearing 0.1·60° = 0.1047
        // rad; forward 0.3·(1 − 0.1047/0.35), turning 1.5·0.1047 rad/s.
        f[3] = 0.4;
        let bearing = 0.1 * FOV.0;
        let v = 0.3 * (1.0 - bearing / TURN_ONLY);
        let half = 0.5 * STEER * bearing * AXLE;
        let a = act(1, &f, 0.3);
        assert!((a[0] - (v - half)).abs() < 1e-6 && (a[1] - (v + half)).abs() < 1e-6, "{a:?}");
        // Already turning left at (0.1 − 0.05) / 0.09 = 0.556 rad/s: 0.6 of it
        // is taken off the turn.
        f[WHEELS..].copy_from_slice(&[0.1, 0.2]);
        let half = 0.5 * (STEER * bearing - DAMPING * 0.05 / AXLE) * AXLE;
        let a = act(1, &f, 0.3);
        assert!((a[0] - (v - half)).abs() < 1e-6 && (a[1] - (v + half)).abs() < 1e-6, "{a:?}");
        f[WHEELS..].copy_from_slice(&[0.0, 0.0]);
        // Far right: turn right in place.
        f[3] = 0.9;
        let a = act(1, &f, 0.3);
        assert!((a[0] + a[1]).abs() < 1e-6 && a[0] > 0.0, "{a:?}");
        // Within 0.85 m (y = 0.3: 0.44 m): at most 0.08 m/s, whatever θ; a
        // slower θ stays.
        f[3..5].copy_from_slice(&[0.5, 0.3]);
        assert!(marker_distance(0.3) < BRAKE);
        assert_eq!(act(1, &f, 0.4), [APPROACH, APPROACH]);
        assert_eq!(act(1, &f, 0.06), [0.06, 0.06]);
        // Within 0.2 m (y = 0: 0.169 m) without its code: back away.
        f[4] = 0.0;
        assert_eq!(act(1, &f, 0.4), [-APPROACH, -APPROACH]);
        // A QR code but green small: not there; large: stop and end.
        f[QR + 1] = 1.0;
        assert!(!DriveTo { colour: 1 }.ends(&f, &[0.3]));
        f[5] = 0.5;
        assert!(DriveTo { colour: 1 }.ends(&f, &[0.3]));
        assert_eq!(act(1, &f, 0.3), [0.0, 0.0]);
        // Blue ignores green.
        assert_eq!(act(2, &f, 0.3), act(2, &[0.0; 21], 0.3));
    }

    /// Names and OOIs are khepera-12's; every option takes one speed in
    /// [0.05, 0.5]; without OOIs every option may follow every other.
    #[test]
    fn oois_are_khepera_12s() {
        let set = twelve();
        let discrete = khepera::twelve();
        assert_eq!(set.set().initiation_sets(), discrete.initiation_sets());
        let names: Vec<_> = set.options().iter().map(|o| o.name.clone()).collect();
        let discrete_names: Vec<_> = discrete.options().iter().map(|o| o.name.clone()).collect();
        assert_eq!(names, discrete_names);
        for o in set.options() {
            assert_eq!((o.argument.low(), o.argument.high()), (&[0.05][..], &[0.5][..]), "{}", o.name);
        }
        assert_eq!(set.actions(), &wheel_bounds());
        let free = without_oois(&set);
        assert!(free.set().initiation_sets().iter().all(|i| *i == InitiationSet::everywhere(12)));
        assert_eq!(free.options().len(), 12);
        assert_eq!(by_name("khepera-continuous-primitive").unwrap().options()[0].argument, wheel_bounds());
        assert!(by_name("khepera-12").is_none());
        let (_, mu) = expert("khepera-continuous-12").unwrap();
        assert_eq!(mu, khepera::expert("khepera-12").unwrap().1);
    }

    /// The task's journeys at 0.2 m/s, from the start pose (the root) to
    /// each terminal and back, with the default noise: every one ends at its
    /// marker, with its code read, in 60–300 steps (median about 120).
    #[test]
    fn journeys_end_at_their_markers() {
        use crate::action::ContinuousEnvironment;
        use crate::envs::khepera::{KheperaConfig, MARKERS, QR_RANGE};
        use crate::envs::khepera_continuous::N_FEATURES;
        use crate::envs::{KheperaActions, KheperaContinuous};
        use crate::{Observation, Rng};
        use rand::SeedableRng;
        let config = KheperaConfig { actions: KheperaActions::Continuous, ..Default::default() };
        let mut env = KheperaContinuous::new(config);
        let mut rng = Rng::seed_from_u64(4);
        let mut obs = Observation { features: vec![0.0; N_FEATURES], index: None };
        let mut steps = vec![];
        for k in 0..40 {
            env.reset(&mut rng, &mut obs);
            for colour in [1 + k % 2, 0] {
                let drive = DriveTo { colour };
                let mut action = [0.0; 2];
                let t = (1..=1000)
                    .find(|_| {
                        drive.act(&obs.features, &[0.2], &mut action);
                        let end = drive.ends(&obs.features, &[0.2]);
                        env.step(&action, &mut rng, &mut obs).unwrap();
                        end
                    })
                    .unwrap_or_else(|| panic!("journey {k} to colour {colour} did not end"));
                let p = crate::scene::Scene::pose(&env);
                let c = MARKERS[colour].centre;
                assert!((p.x - c.0).hypot(p.y - c.1) <= QR_RANGE + 1e-3, "journey {k} ended at {p:?}");
                steps.push(t);
            }
        }
        steps.sort_unstable();
        let (min, median, max) = (steps[0], steps[steps.len() / 2], steps[steps.len() - 1]);
        assert!(min >= 60 && max <= 300 && (90..=150).contains(&median), "min {min} median {median} max {max}");
    }
}
