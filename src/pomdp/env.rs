//! A [`Pomdp`] run as an [`Environment`]: b₀, then `s' ~ T`, `x' ~ O` and
//! `R(a, s, s', x')` at each step, truncated after `max_steps`.

use super::model::{sample_index, Pomdp};
use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;

/// A [`Pomdp`] as an environment.
#[derive(Clone, Debug)]
pub struct PomdpEnv {
    model: std::sync::Arc<Pomdp>,
    max_steps: usize,
    state: usize,
    t: usize,
}

impl PomdpEnv {
    /// Runs `model`, truncating episodes after `max_steps` steps.
    pub fn new(model: std::sync::Arc<Pomdp>, max_steps: usize) -> PomdpEnv {
        PomdpEnv { model, max_steps, state: 0, t: 0 }
    }
    /// The model.
    pub fn model(&self) -> &Pomdp {
        &self.model
    }
}

impl Environment for PomdpEnv {
    fn name(&self) -> &'static str {
        "pomdp"
    }
    fn n_features(&self) -> usize {
        self.model.observations.len()
    }
    fn n_actions(&self) -> usize {
        self.model.actions.len()
    }
    fn n_observations(&self) -> Option<usize> {
        Some(self.model.observations.len())
    }
    fn observation_label(&self, index: usize) -> String {
        self.model.observations.get(index).cloned().unwrap_or_else(|| "?".into())
    }
    fn action_label(&self, action: usize) -> String {
        self.model.actions.get(action).cloned().unwrap_or_else(|| "?".into())
    }
    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.state = sample_index(&self.model.start, rng);
        self.t = 0;
        let x = self.model.o.sample(self.state, rng);
        observation.set_one_hot(x);
    }
    fn step(&mut self, action: usize, rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        let n = self.model.actions.len();
        if action >= n {
            return Err(EnvError::ActionOutOfRange { env: "pomdp", action, n_actions: n });
        }
        if self.t >= self.max_steps {
            return Err(EnvError::EpisodeOver { env: "pomdp" });
        }
        let m = &self.model;
        let ns = m.states.len();
        let next = m.t.sample(action * ns + self.state, rng);
        let x = m.o.sample(action * ns + next, rng);
        let reward = m.r.get(action, self.state, next, x) as f32;
        self.state = next;
        self.t += 1;
        observation.set_one_hot(x);
        Ok(Step { reward, terminated: false, truncated: self.t >= self.max_steps })
    }
}
