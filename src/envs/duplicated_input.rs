//! Modified DuplicatedInput (section "Modified DuplicatedInput").
//!
//! **Description.** Copy an input tape to the output, removing the duplicate
//! of every B and D (`ABBCCEDD` → `ABCCED`; B and D always come in pairs),
//! seeing one input symbol at a time and not the position of the read head.
//!
//! **Actions.** 20 composite actions, index `a = (move · 2 + write) · 5 +
//! symbol`: `move` 0 left / 1 right, `write` 0 no / 1 yes, `symbol` A–E.
//! The action writes first (if it does), then moves the head.
//!
//! **Observations.** One-hot over 6: the symbol under the head (A–E, `0..5`)
//! or blank (`5`) when the head is off the tape. The head starts on the first
//! symbol and may wander off either end (as in Gym's algorithmic tapes).
//!
//! **Rewards.** +1 for each correct symbol written; a wrong one gives −0.5
//! and ends the episode; a step past the time limit gives −1 (instead of its
//! own reward) and ends it.
//!
//! **Start.** A new tape of `N` symbols. With `length = "curriculum"` (the
//! published code's, which used Gym's algorithmic-tape curriculum; default,
//! it reproduces the published curve) `N` is drawn from `m, m+1, m+2` (at
//! most 30), where `m` starts at 2 and grows by one, up to 30, each time the
//! worst of the last 10 episodes fell short of the whole output by at most 1
//! (so, in effect, after 10 perfect episodes in a row). With
//! `length = "random"` (the paper's text) `N` is uniform in 20–30.
//!
//! **End.** Terminated when the whole output is written or on a wrong write;
//! truncated at step `N + output length + 5`, the first past the limit
//! `N + output length + 4`.

use crate::env::{EnvError, Environment, Observation, Step};
use crate::Rng;
use rand::Rng as _;

/// How tape lengths are chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TapeLength {
    /// Start at 2, +1 after 10 consecutive complete episodes, up to 30.
    Curriculum,
    /// Uniform in 20–30 at every reset.
    Random,
}

/// DuplicatedInput parameters.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct DuplicatedInputConfig {
    /// Tape-length rule.
    pub length: TapeLength,
    /// The curriculum's first minimum length `m`.
    pub start_length: usize,
}

impl Default for DuplicatedInputConfig {
    fn default() -> Self {
        DuplicatedInputConfig { length: TapeLength::Curriculum, start_length: 2 }
    }
}

/// Symbols on the tape.
pub const SYMBOLS: usize = 5;
/// Observation index of the blank.
pub const BLANK: usize = 5;
const B: u8 = 1;
const D: u8 = 3;
const MAX_LENGTH: usize = 30;
/// Episodes looked at by the curriculum.
const PROMOTION_WINDOW: usize = 10;

/// The composite action that moves (`right`), writes (`write`) and names `symbol`.
pub fn action(right: bool, write: bool, symbol: usize) -> usize {
    ((right as usize) * 2 + write as usize) * SYMBOLS + symbol
}

/// (right, write, symbol) of a composite action.
pub fn decode_action(a: usize) -> (bool, bool, usize) {
    let symbol = a % SYMBOLS;
    let mw = a / SYMBOLS;
    (mw / 2 == 1, mw % 2 == 1, symbol)
}

/// The environment.
#[derive(Clone, Debug)]
pub struct DuplicatedInput {
    config: DuplicatedInputConfig,
    input: Vec<u8>,
    target: Vec<u8>,
    head: isize,
    written: usize,
    t: usize,
    done: bool,
    ret: f32,
    /// Curriculum state: the minimum length `m`, and by how much each of
    /// the last episodes fell short of the whole output.
    length: usize,
    shortfalls: std::collections::VecDeque<f32>,
}

impl DuplicatedInput {
    /// A new environment.
    pub fn new(config: DuplicatedInputConfig) -> DuplicatedInput {
        DuplicatedInput {
            config,
            input: vec![],
            target: vec![],
            head: 0,
            written: 0,
            t: 0,
            done: true,
            ret: 0.0,
            length: config.start_length.clamp(1, MAX_LENGTH),
            shortfalls: std::collections::VecDeque::with_capacity(PROMOTION_WINDOW + 1),
        }
    }

    /// The current input tape (symbols `0..5`).
    pub fn input(&self) -> &[u8] {
        &self.input
    }

    /// The output to write.
    pub fn target(&self) -> &[u8] {
        &self.target
    }

    /// The curriculum's current minimum tape length `m`.
    pub fn curriculum_length(&self) -> usize {
        self.length
    }

    /// Replaces the tape (for hand-worked tests); the episode restarts on it.
    pub fn set_input(&mut self, input: &[u8], observation: &mut Observation) {
        self.input = input.to_vec();
        self.target = dedup(&self.input);
        self.head = 0;
        self.written = 0;
        self.t = 0;
        self.ret = 0.0;
        self.done = false;
        self.observe(observation);
    }

    /// After an episode: promotes the curriculum when the worst of the last
    /// 10 episodes fell short of the whole output by at most 1.
    fn level_up(&mut self) {
        self.shortfalls.push_back(self.ret - self.target.len() as f32);
        if self.shortfalls.len() > PROMOTION_WINDOW {
            self.shortfalls.pop_front();
        }
        let worst = self.shortfalls.iter().copied().fold(f32::INFINITY, f32::min);
        if self.shortfalls.len() == PROMOTION_WINDOW && worst >= -1.0 && self.length < MAX_LENGTH {
            self.length += 1;
            self.shortfalls.clear();
        }
    }

    fn time_limit(&self) -> usize {
        self.input.len() + self.target.len() + 4
    }

    fn observe(&self, observation: &mut Observation) {
        let x = if self.head >= 0 && (self.head as usize) < self.input.len() {
            self.input[self.head as usize] as usize
        } else {
            BLANK
        };
        observation.set_one_hot(x);
    }
}

/// The input without the second symbol of each B or D pair.
fn dedup(input: &[u8]) -> Vec<u8> {
    let mut out = vec![];
    let mut i = 0;
    while i < input.len() {
        out.push(input[i]);
        i += if input[i] == B || input[i] == D { 2 } else { 1 };
    }
    out
}

/// A random tape of `n` symbols in which B and D come in pairs.
fn random_tape(n: usize, rng: &mut Rng) -> Vec<u8> {
    let mut tape = Vec::with_capacity(n);
    while tape.len() < n {
        let room_for_pair = n - tape.len() >= 2;
        let s: u8 =
            if room_for_pair { rng.random_range(0..SYMBOLS as u8) } else { [0u8, 2, 4][rng.random_range(0..3)] };
        tape.push(s);
        if s == B || s == D {
            tape.push(s);
        }
    }
    tape
}

impl Environment for DuplicatedInput {
    fn name(&self) -> &'static str {
        "duplicated-input"
    }
    fn n_features(&self) -> usize {
        SYMBOLS + 1
    }
    fn n_actions(&self) -> usize {
        4 * SYMBOLS
    }
    fn n_observations(&self) -> Option<usize> {
        Some(SYMBOLS + 1)
    }

    fn observation_label(&self, index: usize) -> String {
        ["A", "B", "C", "D", "E", "blank"].get(index).unwrap_or(&"?").to_string()
    }
    fn action_label(&self, a: usize) -> String {
        let (right, write, symbol) = decode_action(a);
        let dir = if right { "right" } else { "left" };
        // The symbol of a non-writing action changes nothing, but it is a
        // distinct action (an output of the network), so its label says it:
        // experiment files name actions by label.
        if write {
            format!("write {}, {dir}", self.observation_label(symbol))
        } else {
            format!("no write ({}), {dir}", self.observation_label(symbol))
        }
    }

    fn reset(&mut self, rng: &mut Rng, observation: &mut Observation) {
        let n = match self.config.length {
            TapeLength::Curriculum => self.length + rng.random_range(0..3),
            TapeLength::Random => rng.random_range(20..=MAX_LENGTH),
        };
        let tape = random_tape(n, rng);
        self.set_input(&tape, observation);
    }

    fn step(&mut self, action: usize, _rng: &mut Rng, observation: &mut Observation) -> Result<Step, EnvError> {
        if action >= 4 * SYMBOLS {
            return Err(EnvError::ActionOutOfRange { env: "duplicated-input", action, n_actions: 4 * SYMBOLS });
        }
        if self.done {
            return Err(EnvError::EpisodeOver { env: "duplicated-input" });
        }
        let (right, write, symbol) = decode_action(action);
        self.t += 1;
        let mut reward = 0.0;
        let mut terminated = false;
        if write {
            if self.target.get(self.written) == Some(&(symbol as u8)) {
                reward = 1.0;
                self.written += 1;
                terminated = self.written == self.target.len();
            } else {
                reward = -0.5;
                terminated = true;
            }
        }
        self.head += if right { 1 } else { -1 };
        let truncated = !terminated && self.t > self.time_limit();
        if truncated {
            reward = -1.0;
        }
        self.ret += reward;
        self.done = terminated || truncated;
        if self.done && self.config.length == TapeLength::Curriculum {
            self.level_up();
        }
        self.observe(observation);
        Ok(Step { reward, terminated, truncated })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    const A_: u8 = 0;
    const C_: u8 = 2;
    const E_: u8 = 4;

    /// ABBCCEDD → ABCCED, written by hand: copy A, copy B and skip its
    /// duplicate, copy C twice, copy E, copy D and stop (6 × +1).
    #[test]
    fn hand_worked_episode() {
        let mut env = DuplicatedInput::new(DuplicatedInputConfig::default());
        let mut obs = Observation::for_env(&env);
        let mut rng = Rng::seed_from_u64(0);
        env.set_input(&[A_, B, B, C_, C_, E_, D, D], &mut obs);
        assert_eq!(env.target(), [A_, B, C_, C_, E_, D]);
        let copy = |s: usize| action(true, true, s);
        let skip = action(true, false, 0);
        let plan = [copy(0), copy(1), skip, copy(2), copy(2), copy(4), copy(3)];
        let seen_before: Vec<usize> = vec![0, 1, 1, 2, 2, 4, 3];
        let mut total = 0.0;
        for (i, (&a, &x)) in plan.iter().zip(&seen_before).enumerate() {
            assert_eq!(obs.index, Some(x), "step {i}");
            let s = env.step(a, &mut rng, &mut obs).unwrap();
            total += s.reward;
            assert_eq!(s.terminated, i == 6);
        }
        assert_eq!(total, 6.0);
    }

    #[test]
    fn wrong_write_ends_and_time_limit_costs_one() {
        let mut env = DuplicatedInput::new(DuplicatedInputConfig::default());
        let mut obs = Observation::for_env(&env);
        let mut rng = Rng::seed_from_u64(0);
        env.set_input(&[C_, A_], &mut obs);
        let s = env.step(action(true, true, 1), &mut rng, &mut obs).unwrap();
        assert_eq!((s.reward, s.terminated), (-0.5, true));
        // Time limit 2 + 2 + 4 = 8: the ninth step ends the episode with −1.
        env.set_input(&[C_, A_], &mut obs);
        for i in 0..9 {
            let s = env.step(action(false, false, 0), &mut rng, &mut obs).unwrap();
            assert_eq!(obs.index, Some(BLANK), "off the left end, blank");
            assert_eq!((s.truncated, s.reward), (i == 8, if i == 8 { -1.0 } else { 0.0 }));
        }
        // The head may wander off: as many steps back to see the tape again.
        env.set_input(&[C_, A_], &mut obs);
        for _ in 0..3 {
            env.step(action(false, false, 0), &mut rng, &mut obs).unwrap();
        }
        for x in [BLANK, BLANK, 2] {
            env.step(action(true, false, 0), &mut rng, &mut obs).unwrap();
            assert_eq!(obs.index, Some(x));
        }
    }

    #[test]
    fn tapes_pair_b_and_d_and_the_curriculum_grows() {
        let mut rng = Rng::seed_from_u64(1);
        for n in 1..40 {
            let t = random_tape(n, &mut rng);
            assert_eq!(t.len(), n);
            let out = dedup(&t);
            let mut i = 0;
            for &s in &out {
                assert_eq!(t[i], s);
                i += if s == B || s == D {
                    assert_eq!(t[i + 1], s);
                    2
                } else {
                    1
                };
            }
        }
        let mut env = DuplicatedInput::new(DuplicatedInputConfig::default());
        let mut obs = Observation::for_env(&env);
        // Episodes by their shortfall: 0 (all written), 1.5 (all but the
        // last, then a wrong write), 2 (all but the last, then the time
        // limit). A shortfall of exactly 1 cannot happen (the last correct
        // write ends the episode), so 1.5 is the smallest that blocks.
        fn play(env: &mut DuplicatedInput, rng: &mut Rng, obs: &mut Observation, shortfall: f32) {
            env.reset(rng, obs);
            let target = env.target().to_vec();
            let keep = if shortfall == 0.0 { target.len() } else { target.len() - 1 };
            let mut ret = 0.0;
            for (i, &s) in target[..keep].iter().enumerate() {
                let step = env.step(action(true, true, s as usize), rng, obs).unwrap();
                ret += step.reward;
                assert_eq!(step.terminated, i + 1 == target.len(), "ends exactly at the last symbol");
                if (s == B || s == D) && !step.terminated {
                    ret += env.step(action(true, false, 0), rng, obs).unwrap().reward;
                }
            }
            if shortfall == 1.5 {
                let wrong = (target[keep] as usize + 1) % SYMBOLS;
                let step = env.step(action(true, true, wrong), rng, obs).unwrap();
                assert!(step.terminated);
                ret += step.reward;
            } else if shortfall == 2.0 {
                loop {
                    let step = env.step(action(false, false, 0), rng, obs).unwrap();
                    ret += step.reward;
                    if step.truncated {
                        break;
                    }
                }
            }
            assert_eq!(ret, target.len() as f32 - shortfall, "the whole tape: {:?}", env.input());
            assert!(env.step(action(true, false, 0), rng, obs).is_err(), "the episode is over");
        }
        // Nine perfect episodes: not yet; the tenth promotes.
        for _ in 0..9 {
            play(&mut env, &mut rng, &mut obs, 0.0);
            assert_eq!(env.curriculum_length(), 2);
        }
        play(&mut env, &mut rng, &mut obs, 0.0);
        assert_eq!(env.curriculum_length(), 3, "ten complete episodes add one symbol");
        env.reset(&mut rng, &mut obs);
        assert!((3..=5).contains(&env.input().len()), "tapes of m to m + 2 symbols: {}", env.input().len());
        // The window restarts after a promotion, and one episode 1.5 short
        // among ten blocks it until it leaves the window.
        for shortfall in [0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] {
            play(&mut env, &mut rng, &mut obs, shortfall);
            assert_eq!(env.curriculum_length(), 3);
        }
        // The 1.5 was the 4th of these twelve: the 13th episode pushes it out.
        play(&mut env, &mut rng, &mut obs, 0.0);
        assert_eq!(env.curriculum_length(), 3, "the 1.5 is still among the last ten");
        play(&mut env, &mut rng, &mut obs, 0.0);
        assert_eq!(env.curriculum_length(), 4, "ten complete in a row once the 1.5 has left the window");
        // A time-out (shortfall 2) blocks as well.
        for k in 0..10 {
            play(&mut env, &mut rng, &mut obs, if k == 9 { 2.0 } else { 0.0 });
        }
        assert_eq!(env.curriculum_length(), 4, "a time-out blocks promotion");
        // m grows up to 30 and no further.
        let mut long = DuplicatedInput::new(DuplicatedInputConfig { start_length: 29, ..Default::default() });
        for _ in 0..30 {
            play(&mut long, &mut rng, &mut obs, 0.0);
        }
        assert_eq!(long.curriculum_length(), 30);
        let mut random =
            DuplicatedInput::new(DuplicatedInputConfig { length: TapeLength::Random, ..Default::default() });
        for _ in 0..50 {
            random.reset(&mut rng, &mut obs);
            assert!((20..=30).contains(&random.input().len()));
        }
    }
}
