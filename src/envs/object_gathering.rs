//! Object gathering, the paper's robotic task as its published "Terminals"
//! simulator (sections "Motivating Example" and "Object Gathering").
//!
//! **Description.** A robot fetches objects one by one from two terminals,
//! green (A) and blue (B), and brings them to the root. Every action is a
//! whole journey. Whether a terminal is full is seen only at the terminal.
//!
//! **Actions.** `0` go to the root, `1` go to terminal A, `2` go to terminal B.
//!
//! **Observations.** One feature, also the index: `1` at a terminal that was
//! full on arrival, `0` at the root or at an empty terminal.
//!
//! **Rewards.** +2 at a full terminal (one object is taken); −2 at an empty
//! one, which counts one emptying and refills the *other* terminal with 2–4
//! objects; 0 at the root.
//!
//! **Start.** At the root; terminals filled with 2–4 objects: both with the
//! same count (`fill = "same"`, the published code's, default: it reproduces
//! the published curve) or each its own (`fill = "independent"`, the paper's
//! text); 2 or 3 emptyings to go, uniformly.
//!
//! **End.** Terminated at the last emptying; truncated after `max_steps`
//! journeys (default 200; the expert needs about 20).

use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;
use rand::Rng as _;

/// How the terminals are filled at reset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Fill {
    /// Both terminals get the same random count (published code).
    Same,
    /// Each terminal gets its own random count (paper's text).
    Independent,
}

/// Object-gathering parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectGatheringConfig {
    /// How the terminals are filled at reset.
    pub fill: Fill,
    /// Journeys after which the episode is truncated.
    pub max_steps: usize,
}

impl Default for ObjectGatheringConfig {
    fn default() -> Self {
        ObjectGatheringConfig { fill: Fill::Same, max_steps: 200 }
    }
}

impl ObjectGatheringConfig {
    /// Checks the parameters.
    pub fn check(&self) -> Result<(), crate::env::MaxStepsError> {
        crate::env::check_max_steps(self.max_steps)
    }
}

/// Go to the root.
pub const ROOT: usize = 0;
/// Go to terminal A (green).
pub const TERMINAL_A: usize = 1;
/// Go to terminal B (blue).
pub const TERMINAL_B: usize = 2;

/// The object-gathering environment.
#[derive(Clone, Debug)]
pub struct ObjectGathering {
    config: ObjectGatheringConfig,
    /// Objects left in terminals A and B.
    objects: [u32; 2],
    emptyings_left: u32,
    t: usize,
    done: bool,
}

impl ObjectGathering {
    /// A new environment.
    pub fn new(config: ObjectGatheringConfig) -> ObjectGathering {
        ObjectGathering { config, objects: [0, 0], emptyings_left: 0, t: 0, done: true }
    }

    /// Objects left in (A, B).
    pub fn objects(&self) -> [u32; 2] {
        self.objects
    }

    /// Emptyings before the end.
    pub fn emptyings_left(&self) -> u32 {
        self.emptyings_left
    }

    /// Sets the state (for hand-worked tests).
    pub fn set_state(&mut self, objects: [u32; 2], emptyings_left: u32) {
        self.objects = objects;
        self.emptyings_left = emptyings_left;
    }
}

impl Environment for ObjectGathering {
    fn name(&self) -> &'static str {
        "object-gathering"
    }
    fn n_features(&self) -> usize {
        1
    }
    fn n_actions(&self) -> usize {
        3
    }
    fn n_observations(&self) -> Option<usize> {
        Some(2)
    }

    fn observation_label(&self, index: usize) -> String {
        ["root/empty", "full"].get(index).unwrap_or(&"?").to_string()
    }
    fn action_label(&self, action: usize) -> String {
        ["root", "terminal A", "terminal B"].get(action).unwrap_or(&"?").to_string()
    }

    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        let a = rng.random_range(2..=4);
        let b = match self.config.fill {
            Fill::Same => a,
            Fill::Independent => rng.random_range(2..=4),
        };
        self.objects = [a, b];
        self.emptyings_left = rng.random_range(2..=3);
        self.t = 0;
        self.done = false;
        observation.features[0] = 0.0;
        observation.index = Some(0);
    }

    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 3 {
            return Err(EnvError::ActionOutOfRange { env: "object-gathering", action, n_actions: 3 });
        }
        if self.done {
            return Err(EnvError::EpisodeOver { env: "object-gathering" });
        }
        self.t += 1;
        let (reward, seen, terminated) = if action == ROOT {
            (0.0, 0, false)
        } else {
            let here = action - 1;
            if self.objects[here] > 0 {
                self.objects[here] -= 1;
                (2.0, 1, false)
            } else {
                self.objects[1 - here] = rng.random_range(2..=4);
                self.emptyings_left = self.emptyings_left.saturating_sub(1);
                (-2.0, 0, self.emptyings_left == 0)
            }
        };
        let truncated = !terminated && self.t >= self.config.max_steps;
        self.done = terminated || truncated;
        observation.features[0] = seen as f32;
        observation.index = Some(seen);
        Ok(Step { reward, terminated, truncated })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A: 2 objects, B: 2, two emptyings to go. Worked by hand:
    /// A +2 (obs 1), root 0, A +2 (obs 1), root, A −2 (empty: B refilled),
    /// B +2 …, then B emptied: −2 and the end.
    #[test]
    fn hand_worked_episode() {
        let mut env = ObjectGathering::new(ObjectGatheringConfig::default());
        let mut obs = Observation::for_env(&env);
        let mut rng = Rng::seed_from_u64(1);
        env.reset(&mut rng, &mut obs);
        assert_eq!(obs.index, Some(0));
        env.set_state([2, 2], 2);
        let s = env.step(TERMINAL_A, &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, obs.index, s.done()), (2.0, Some(1), false));
        let s = env.step(ROOT, &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, obs.index), (0.0, Some(0)));
        let s = env.step(TERMINAL_A, &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, obs.index), (2.0, Some(1)));
        env.step(ROOT, &mut rng, &mut obs).unwrap();
        let s = env.step(TERMINAL_A, &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, obs.index, s.terminated), (-2.0, Some(0), false));
        let refilled = env.objects()[1];
        assert!((2..=4).contains(&refilled), "B refilled with 2–4, found {refilled}");
        assert_eq!(env.objects()[0], 0);
        assert_eq!(env.emptyings_left(), 1);
        let mut total = 2.0;
        for _ in 0..refilled {
            env.step(ROOT, &mut rng, &mut obs).unwrap();
            let s = env.step(TERMINAL_B, &mut rng, &mut obs).unwrap();
            assert_eq!((s.reward, obs.index), (2.0, Some(1)));
            total += 2.0;
        }
        let s = env.step(TERMINAL_B, &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, obs.index, s.terminated), (-2.0, Some(0), true));
        assert!((2..=4).contains(&env.objects()[0]), "A refilled at the last emptying too");
        assert!(env.step(ROOT, &mut rng, &mut obs).is_err());
        assert_eq!(total, 2.0 + 2.0 * refilled as f32);
    }

    #[test]
    fn fills_are_same_or_independent() {
        let mut rng = Rng::seed_from_u64(2);
        let mut same = ObjectGathering::new(ObjectGatheringConfig::default());
        let mut ind = ObjectGathering::new(ObjectGatheringConfig { fill: Fill::Independent, ..Default::default() });
        let mut obs = Observation::for_env(&same);
        let mut differ = 0;
        for _ in 0..200 {
            same.reset(&mut rng, &mut obs);
            assert_eq!(same.objects()[0], same.objects()[1]);
            assert!((2..=3).contains(&same.emptyings_left()));
            ind.reset(&mut rng, &mut obs);
            differ += (ind.objects()[0] != ind.objects()[1]) as usize;
        }
        assert!(differ > 100, "independent fills differ about 2/3 of the time: {differ}/200");
    }

    #[test]
    fn truncated_after_max_steps() {
        let mut env = ObjectGathering::new(ObjectGatheringConfig { max_steps: 3, ..Default::default() });
        let mut obs = Observation::for_env(&env);
        let mut rng = Rng::seed_from_u64(0);
        env.reset(&mut rng, &mut obs);
        for i in 0..3 {
            let s = env.step(ROOT, &mut rng, &mut obs).unwrap();
            assert_eq!(s.truncated, i == 2);
        }
    }
}
