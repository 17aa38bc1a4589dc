//! TreeMaze, the paper's generalisation of the T-maze to a binary tree of
//! corridors (section "TreeMaze").
//!
//! **Description.** The agent starts at the first cell of the root corridor.
//! Each corridor has `corridor` cells; at the end of a non-leaf corridor a T
//! junction leads to two child corridors. After `height` junctions the agent
//! is in one of `2^height` leaf corridors, and the episode ends when it reaches
//! a leaf's last cell. One leaf, drawn uniformly at each reset, is the goal.
//!
//! **Actions.** `0` up, `1` down, `2` right. Up and down only act at a
//! junction (the last cell of a non-leaf corridor), taking the agent to the
//! first cell of the upper or lower child corridor; right only acts before
//! the last cell. An action that cannot act leaves the agent in place.
//!
//! **Observations.** A one-hot vector over
//! (corridor depth `0..=height`) × (distance to the corridor's end
//! `0..corridor`) × (bit `0..2`), index `(depth·corridor + distance)·2 + bit`.
//! The goal's bits, most significant first (bit `d` says whether to go down
//! at the junction of depth `d`), are shown one at a time in the first
//! `height` observations (at reset and after steps `1 … height−1`); the bit is
//! 0 afterwards, so a shown 0 and no bit look the same.
//!
//! **Rewards.** −0.1 per step, except the step that reaches a leaf: +10 if it
//! is the goal, 0 otherwise.
//!
//! **Start.** Root corridor, first cell; goal uniform over the leaves.
//!
//! **End.** Terminated at any leaf; truncated after `max_steps` steps.
//! The optimum with the defaults is 19 steps and a return of 8.2.
//!
//! **Parameters.** `corridor` (default 5), `height` (default 3),
//! `max_steps` (default 1000).

use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;
use rand::Rng as _;

/// TreeMaze parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TreeMazeConfig {
    /// Cells per corridor (at least 2).
    pub corridor: usize,
    /// Number of junctions between the root and a leaf (1 to 16).
    pub height: usize,
    /// Steps after which the episode is truncated.
    pub max_steps: usize,
}

impl Default for TreeMazeConfig {
    fn default() -> Self {
        TreeMazeConfig { corridor: 5, height: 3, max_steps: 1000 }
    }
}

/// Up at a junction.
pub const UP: usize = 0;
/// Down at a junction.
pub const DOWN: usize = 1;
/// Right along a corridor.
pub const RIGHT: usize = 2;

/// The TreeMaze environment.
#[derive(Clone, Debug)]
pub struct TreeMaze {
    config: TreeMazeConfig,
    depth: usize,
    /// Cell in the current corridor, `0..corridor`.
    position: usize,
    /// Which corridor of this depth, as the bits of the turns taken so far.
    node: usize,
    goal: usize,
    t: usize,
    done: bool,
}

impl TreeMaze {
    /// A TreeMaze; `config` must have been checked by [`TreeMazeConfig::check`].
    pub fn new(config: TreeMazeConfig) -> TreeMaze {
        TreeMaze { config, depth: 0, position: 0, node: 0, goal: 0, t: 0, done: true }
    }

    /// The goal leaf of the current episode (its bits, most significant first).
    pub fn goal(&self) -> usize {
        self.goal
    }

    /// Sets the goal of the current episode (for hand-worked tests).
    pub fn set_goal(&mut self, goal: usize) {
        self.goal = goal % (1 << self.config.height);
    }

    /// Index of the observation (depth, distance, bit).
    pub fn observation_index(config: &TreeMazeConfig, depth: usize, distance: usize, bit: usize) -> usize {
        (depth * config.corridor + distance) * 2 + bit
    }

    /// The inverse of [`TreeMaze::observation_index`]: (depth, distance, bit).
    pub fn decode_observation(config: &TreeMazeConfig, index: usize) -> (usize, usize, usize) {
        let bit = index % 2;
        let cell = index / 2;
        (cell / config.corridor, cell % config.corridor, bit)
    }

    #[inline]
    fn observe(&self, observation: &mut Observation) {
        let h = self.config.height;
        let bit = if self.t < h { (self.goal >> (h - 1 - self.t)) & 1 } else { 0 };
        let distance = self.config.corridor - 1 - self.position;
        observation.set_one_hot(Self::observation_index(&self.config, self.depth, distance, bit));
    }
}

/// A [`TreeMazeConfig`] parameter out of range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TreeMazeConfigError {
    /// `corridor` outside 2 to 1,000.
    #[error("corridor must be from 2 to {MAX_CORRIDOR}, found {0}")]
    Corridor(usize),
    /// `height` outside `1..=16`.
    #[error("height must be from 1 to 16, found {0}")]
    Height(usize),
    /// The built-in option sets would be too large.
    #[error("corridor = {corridor} with height = {height}: the option sets would hold {entries} table entries, more than the limit of {MAX_TABLE}; use a shorter corridor or a smaller height")]
    TooLarge {
        /// `corridor`.
        corridor: usize,
        /// `height`.
        height: usize,
        /// Table entries the option sets would hold.
        entries: usize,
    },
    /// `max_steps` out of range.
    #[error(transparent)]
    MaxSteps(#[from] crate::env::MaxStepsError),
}

/// Longest corridor: observations grow with the corridor, and the
/// network's inputs with them.
const MAX_CORRIDOR: usize = 1_000;
/// Most table entries of the built-in option sets, which hold up to
/// 2^(height+1) options, each a table over every observation.
const MAX_TABLE: usize = 1 << 24;

impl TreeMazeConfig {
    /// Checks the parameters, naming the first one out of range.
    pub fn check(&self) -> Result<(), TreeMazeConfigError> {
        if !(2..=MAX_CORRIDOR).contains(&self.corridor) {
            return Err(TreeMazeConfigError::Corridor(self.corridor));
        }
        if !(1..=16).contains(&self.height) {
            return Err(TreeMazeConfigError::Height(self.height));
        }
        let entries = self.n_observations() << (self.height + 1);
        if entries > MAX_TABLE {
            return Err(TreeMazeConfigError::TooLarge { corridor: self.corridor, height: self.height, entries });
        }
        crate::env::check_max_steps(self.max_steps)?;
        Ok(())
    }

    /// Number of distinct observations.
    pub fn n_observations(&self) -> usize {
        (self.height + 1) * self.corridor * 2
    }

    /// Steps of the shortest path from the root to a leaf.
    pub fn optimal_length(&self) -> usize {
        (self.height + 1) * (self.corridor - 1) + self.height
    }

    /// Return of the optimal policy.
    pub fn optimal_return(&self) -> f32 {
        10.0 - 0.1 * (self.optimal_length() - 1) as f32
    }
}

impl Environment for TreeMaze {
    fn name(&self) -> &'static str {
        "treemaze"
    }
    fn n_features(&self) -> usize {
        self.config.n_observations()
    }
    fn n_actions(&self) -> usize {
        3
    }
    fn n_observations(&self) -> Option<usize> {
        Some(self.config.n_observations())
    }

    fn observation_label(&self, index: usize) -> String {
        let (depth, distance, bit) = Self::decode_observation(&self.config, index);
        format!("d{depth} k{distance} b{bit}")
    }
    fn action_label(&self, action: usize) -> String {
        ["up", "down", "right"].get(action).unwrap_or(&"?").to_string()
    }

    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        self.depth = 0;
        self.position = 0;
        self.node = 0;
        self.t = 0;
        self.done = false;
        self.goal = rng.random_range(0..1usize << self.config.height);
        self.observe(observation);
    }

    // Inlinable across crates, for the Python vector env's loop over
    // TreeMazes (calls through `dyn Environment` are not affected).
    #[inline]
    fn step(&mut self, action: usize, _rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 3 {
            return Err(EnvError::ActionOutOfRange { env: "treemaze", action, n_actions: 3 });
        }
        if self.done {
            return Err(EnvError::EpisodeOver { env: "treemaze" });
        }
        let last = self.config.corridor - 1;
        // Written without branches (the moves as 0/1 factors, the reward
        // from a table): with random actions a branch per case mispredicts
        // often, and the Python vector env steps a thousand mazes per call.
        // Right acts before the last cell; up or down at a junction.
        let right = (action == RIGHT && self.position < last) as usize;
        let turn = (action != RIGHT && self.position == last && self.depth < self.config.height) as usize;
        self.position = (self.position + right) * (1 - turn);
        self.depth += turn;
        // node · 2 + down, on a turn.
        self.node += turn * (self.node + (action == DOWN) as usize);
        self.t += 1;
        let at_leaf = self.depth == self.config.height && self.position == last;
        // −0.1 per step; reaching a leaf: 10 if it is the goal, else 0.
        const REWARD: [f32; 4] = [-0.1, -0.1, 0.0, 10.0];
        let reward = REWARD[(at_leaf as usize) << 1 | (self.node == self.goal) as usize];
        let truncated = !at_leaf && self.t >= self.config.max_steps;
        self.done = at_leaf || truncated;
        self.observe(observation);
        Ok(Step { reward, terminated: at_leaf, truncated })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn maze() -> (TreeMaze, Rng, Observation) {
        let env = TreeMaze::new(TreeMazeConfig::default());
        let obs = Observation::for_env(&env);
        (env, Rng::seed_from_u64(3), obs)
    }

    /// The optimal episode worked by hand for goal 101 (down, up, down):
    /// 4 rights, down, 4 rights, up, 4 rights, down, 4 rights = 19 steps,
    /// 18 × −0.1 + 10 = 8.2.
    #[test]
    fn hand_worked_optimal_episode() {
        let (mut env, mut rng, mut obs) = maze();
        env.reset(&mut rng, &mut obs);
        env.set_goal(0b101);
        let c = env.config;
        // The bits are shown at t = 0, 1, 2 (after reset, we re-observe with the set goal).
        env.observe(&mut obs);
        assert_eq!(obs.index, Some(TreeMaze::observation_index(&c, 0, 4, 1)));
        let plan = [2, 2, 2, 2, DOWN, 2, 2, 2, 2, UP, 2, 2, 2, 2, DOWN, 2, 2, 2, 2];
        let mut total = 0.0;
        let mut seen = vec![];
        for (i, &a) in plan.iter().enumerate() {
            let s = env.step(a, &mut rng, &mut obs).unwrap();
            total += s.reward;
            seen.push(TreeMaze::decode_observation(&c, obs.index.unwrap()));
            assert_eq!(obs.features.iter().sum::<f32>(), 1.0);
            assert_eq!(s.terminated, i == 18, "step {i}");
            assert!(!s.truncated);
        }
        assert!((total - 8.2).abs() < 1e-5, "return {total}");
        assert_eq!(c.optimal_length(), 19);
        assert!((c.optimal_return() - 8.2).abs() < 1e-6);
        // Bits 0 then 1 after steps 1 and 2, none afterwards.
        assert_eq!(seen[0], (0, 3, 0));
        assert_eq!(seen[1], (0, 2, 1));
        assert_eq!(seen[2], (0, 1, 0));
        assert_eq!(seen[3], (0, 0, 0));
        assert_eq!(seen[4], (1, 4, 0));
        assert_eq!(seen[18], (3, 0, 0));
        assert_eq!(env.step(RIGHT, &mut rng, &mut obs), Err(EnvError::EpisodeOver { env: "treemaze" }));
    }

    #[test]
    fn wrong_leaf_ends_with_zero_and_walls_hold() {
        let (mut env, mut rng, mut obs) = maze();
        env.reset(&mut rng, &mut obs);
        env.set_goal(0);
        // Up in mid-corridor does nothing but costs a step.
        let s = env.step(UP, &mut rng, &mut obs).unwrap();
        assert_eq!(s.reward, -0.1);
        assert_eq!(TreeMaze::decode_observation(&env.config, obs.index.unwrap()).1, 4);
        let plan = [2, 2, 2, 2, 2, DOWN, 2, 2, 2, 2, DOWN, 2, 2, 2, 2, DOWN, 2, 2, 2, 2];
        let mut total = s.reward;
        for &a in &plan {
            let s = env.step(a, &mut rng, &mut obs).unwrap();
            total += s.reward;
            if s.terminated {
                assert_eq!(s.reward, 0.0);
            }
        }
        // 21 steps, 20 of them −0.1 (including the wasted up and the right into the wall).
        assert!((total + 2.0).abs() < 1e-5, "return {total}");
    }

    #[test]
    fn truncated_at_time_limit() {
        let mut env = TreeMaze::new(TreeMazeConfig { max_steps: 7, ..Default::default() });
        let mut obs = Observation::for_env(&env);
        let mut rng = Rng::seed_from_u64(0);
        env.reset(&mut rng, &mut obs);
        for i in 0..7 {
            let s = env.step(UP, &mut rng, &mut obs).unwrap();
            assert_eq!(s.truncated, i == 6);
            assert!(!s.terminated);
        }
        assert!(env.step(UP, &mut rng, &mut obs).is_err());
        assert!(matches!(env.step(3, &mut rng, &mut obs), Err(EnvError::ActionOutOfRange { .. })));
    }
}
