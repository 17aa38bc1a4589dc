//! `history = K` in `[environment]`: the agent sees the last K steps, not
//! the last observation alone (frame stacking, Gymnasium's
//! `FrameStackObservation` with the actions kept).
//!
//! A memoryless policy over a window of the history is the plainest agent
//! with memory: no recurrence to train through time, and a critic that sees
//! what the actor sees, so its advantages are nearly those of a Markov
//! state wherever K steps hold what matters (Tiger's last few hearings since
//! a door was opened). Measured in docs/defaults.md: PPO over a window of 8
//! learns Tiger where recurrent PPO stays near "listen forever".
//!
//! The features are K slots, the newest first, each the one-hot of the
//! action that led to the observation (one more place for "the episode
//! started here") followed by that observation's features; slots before the
//! episode's start are zeros. The observation index is the newest
//! observation's, so initiation sets and `[[options]]` labels still name
//! observations; but a policy over the window is no policy over
//! (observation, option), so `ooi evaluate --agent` values it by replay
//! (`--monte-carlo`) only.

use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;

/// Largest `history`: the network's input grows with it (K slots of the
/// actions and features).
pub const MAX_HISTORY: usize = 64;

/// An environment seen through its last `k` steps.
pub struct History {
    env: Box<dyn Environment>,
    k: usize,
    /// The newest step's observation, as `env` wrote it.
    newest: Observation,
    /// The window, newest slot first (the features it shows).
    window: Vec<f32>,
}

impl History {
    /// `env` seen through its last `k` steps (`1..=MAX_HISTORY`, checked by
    /// the caller: [`check_history`]).
    pub fn new(env: Box<dyn Environment>, k: usize) -> History {
        let newest = Observation::for_env(env.as_ref());
        let width = env.n_actions() + 1 + env.n_features();
        History { env, k, newest, window: vec![0.0; k * width] }
    }

    /// The steps seen.
    pub fn k(&self) -> usize {
        self.k
    }

    /// Shifts the window one slot older, writes the newest step (reached by
    /// `action`, `None` at the start) in front and shows it in
    /// `observation`.
    fn push(&mut self, action: Option<usize>, observation: &mut Observation) {
        let na = self.env.n_actions();
        let width = self.window.len() / self.k;
        self.window.copy_within(..(self.k - 1) * width, width);
        let slot = &mut self.window[..width];
        slot.fill(0.0);
        slot[action.unwrap_or(na)] = 1.0;
        slot[na + 1..].copy_from_slice(&self.newest.features);
        observation.features.clear();
        observation.features.extend_from_slice(&self.window);
        observation.index = self.newest.index;
    }
}

/// `history` of `[environment]`: an integer from 1 to [`MAX_HISTORY`].
pub fn check_history(value: &toml::Value) -> Result<usize, String> {
    match value.as_integer() {
        Some(k) if (1..=MAX_HISTORY as i64).contains(&k) => Ok(k as usize),
        _ => Err(format!(
            "`history` must be an integer from 1 to {MAX_HISTORY} (the last steps the agent sees), found {value}"
        )),
    }
}

impl Environment for History {
    fn name(&self) -> &'static str {
        self.env.name()
    }
    fn n_features(&self) -> usize {
        self.k * (self.env.n_actions() + 1 + self.env.n_features())
    }
    fn n_actions(&self) -> usize {
        self.env.n_actions()
    }
    fn n_observations(&self) -> Option<usize> {
        self.env.n_observations()
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.env.reset(rng, &mut self.newest);
        self.window.fill(0.0);
        self.push(None, observation);
    }
    fn observation_label(&self, index: usize) -> String {
        self.env.observation_label(index)
    }
    fn action_label(&self, action: usize) -> String {
        self.env.action_label(action)
    }
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        let step = self.env.step(action, rng, &mut self.newest)?;
        self.push(Some(action), observation);
        Ok(step)
    }
    fn scene(&self) -> Option<&dyn crate::scene::Scene> {
        self.env.scene()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Observation t of an episode is t (mod 3), one-hot; two actions.
    struct Counter {
        t: usize,
    }

    impl Environment for Counter {
        fn name(&self) -> &'static str {
            "counter"
        }
        fn n_features(&self) -> usize {
            3
        }
        fn n_actions(&self) -> usize {
            2
        }
        fn n_observations(&self) -> Option<usize> {
            Some(3)
        }
        fn reset(&mut self, _: &mut Rng, o: &mut Observation) {
            self.t = 0;
            o.features = vec![1.0, 0.0, 0.0];
            o.index = Some(0);
        }
        fn step(&mut self, _: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
            self.t += 1;
            o.features = vec![0.0; 3];
            o.features[self.t % 3] = 1.0;
            o.index = Some(self.t % 3);
            Ok(Step { reward: 0.0, terminated: false, truncated: false })
        }
    }

    /// A slot by hand: `[a0, a1, start, x0, x1, x2]`.
    fn slot(action: Option<usize>, x: usize) -> Vec<f32> {
        let mut s = vec![0.0; 6];
        s[action.unwrap_or(2)] = 1.0;
        s[3 + x] = 1.0;
        s
    }

    /// The window of a hand-worked episode: newest first, zeros before the
    /// start, the oldest dropped past k, the index the newest one's; and a
    /// second episode starts from zeros again.
    #[test]
    fn the_window_holds_the_last_k_steps_newest_first() {
        let mut h = History::new(Box::new(Counter { t: 0 }), 3);
        let mut rng = Rng::seed_from_u64(1);
        let mut o = Observation::for_env(&h);
        assert_eq!((h.n_features(), h.n_actions(), h.n_observations()), (18, 2, Some(3)));
        assert_eq!(
            (h.name(), h.k(), h.observation_label(2), h.action_label(1)),
            ("counter", 3, "x2".into(), "a1".into())
        );
        let zeros = vec![0.0; 6];
        let window = |slots: &[&Vec<f32>]| slots.iter().flat_map(|s| s.iter().copied()).collect::<Vec<f32>>();
        h.reset(&mut rng, &mut o);
        assert_eq!(o.features, window(&[&slot(None, 0), &zeros, &zeros]));
        assert_eq!(o.index, Some(0));
        h.step(1, &mut rng, &mut o).unwrap();
        assert_eq!(o.features, window(&[&slot(Some(1), 1), &slot(None, 0), &zeros]));
        h.step(0, &mut rng, &mut o).unwrap();
        h.step(0, &mut rng, &mut o).unwrap();
        assert_eq!(o.features, window(&[&slot(Some(0), 0), &slot(Some(0), 2), &slot(Some(1), 1)]));
        assert_eq!(o.index, Some(0));
        h.step(1, &mut rng, &mut o).unwrap();
        assert_eq!(o.features, window(&[&slot(Some(1), 1), &slot(Some(0), 0), &slot(Some(0), 2)]));
        assert_eq!(o.index, Some(1));
        h.reset(&mut rng, &mut o);
        assert_eq!(o.features, window(&[&slot(None, 0), &zeros, &zeros]));
    }

    /// `ooi render` draws the world under the window: the scene is the
    /// environment's.
    #[test]
    fn the_scene_is_the_environments() {
        let env = crate::envs::Khepera::new(crate::envs::KheperaConfig::default());
        assert!(History::new(Box::new(env), 2).scene().is_some());
        assert!(History::new(Box::new(Counter { t: 0 }), 2).scene().is_none());
    }

    #[test]
    fn history_is_an_integer_from_1_to_the_limit() {
        assert_eq!(check_history(&toml::Value::Integer(1)), Ok(1));
        assert_eq!(check_history(&toml::Value::Integer(64)), Ok(64));
        for bad in [toml::Value::Integer(0), toml::Value::Integer(65), toml::Value::String("8".into())] {
            let e = check_history(&bad).unwrap_err();
            assert!(e.starts_with("`history` must be an integer from 1 to 64"), "{e}");
        }
    }
}
