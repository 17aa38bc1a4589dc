//! Lanes: several environments stepped side by side in one run, every
//! lane's finished episodes feeding the one learner (`envs = N` under PPO;
//! Python's vector envs under either rule).
//!
//! A lane is what one environment's episode needs apart from the others':
//! its [`Hierarchy`] state (the running option, the previous one), its
//! episode's decisions so far (a [`Trace`] of one episode), its copy of the
//! actor (whose state, for an LSTM, runs through the lane's episode) and its
//! RNG, which draws the lane's samples (and its environment's randomness,
//! when the environment is Rust's). Lane `k`'s RNG is seeded by the `k`-th
//! `u64` drawn from the run's RNG when the lanes are made.
//!
//! Lanes move in rounds: every lane acts with the same weights, every
//! environment steps, then the lanes take their rewards in lane order. A
//! lane whose episode ended appends it whole to the learner's trace, which
//! thus holds each episode contiguously, in the order they ended (lanes in
//! fixed order within a round); the learner then learns from it as from a
//! single environment's episode: the paper's rule every `update_every`
//! episodes, PPO once the rollout (the decisions of the episodes ended since
//! the last update, over all lanes) holds `rollout`. After an update, each
//! lane's actor takes the new weights at its next decision, mid-episode or
//! not, so that an episode under way continues with the new policy: its
//! earlier decisions keep the probabilities they were sampled with, which is
//! what PPO's ratio asks (an LSTM's state, likewise, carries on).
//!
//! The paper's rule backpropagates through what the actor kept from acting;
//! a lane's actor is a copy, so the learner's actor re-runs the episode once
//! it joins the trace (keeping the masks acting saw, with the current
//! weights' sigmoids: those of acting if no update came in between). PPO
//! re-runs every minibatch anyway and keeps nothing from acting.

use super::network::Network;
use super::trace::{Trace, NO_SLOT};
use super::{Algorithm, Episode, Hierarchy, LearnError, Learner, Recording};
use crate::action::ContinuousEnvironment;
use crate::env::{Environment, Observation};
use crate::nn::sigmoid;
use crate::Rng;
use rand::{Rng as _, SeedableRng};

/// The environments of one run side by side; see the module docs.
#[derive(Clone, Debug)]
pub struct Lanes {
    lanes: Vec<Lane>,
}

/// One environment's episode under way.
#[derive(Clone, Debug)]
struct Lane {
    hierarchy: Hierarchy,
    trace: Trace,
    actor: Box<dyn Network>,
    rng: Rng,
    observation: Observation,
    episode: Episode,
    /// An episode is under way (else the next decision starts one).
    running: bool,
    /// The last decision was a fixed step folded into the one before it.
    folded: bool,
    /// The actor's weights are those after this many Adam steps.
    steps: i32,
    /// The running option's θ as the networks read it (argument heads).
    theta: Vec<f32>,
    /// The lane's continuous action, over a box.
    action: Vec<f32>,
    /// A reward the lane has not taken yet (and whether the episode ended
    /// with it): [`Learner::run_lanes`] stopped at its episode count.
    pending: Option<(f32, bool)>,
}

impl Lanes {
    /// Number of lanes.
    pub fn len(&self) -> usize {
        self.lanes.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.lanes.is_empty()
    }

    /// Lane `k`'s observation, for its environment to write (before
    /// [`Learner::lane_act`]).
    pub fn observation_mut(&mut self, k: usize) -> &mut Observation {
        &mut self.lanes[k].observation
    }

    /// Whether lane `k` has an episode under way (else its environment must
    /// be reset before its next decision).
    pub fn running(&self, k: usize) -> bool {
        self.lanes[k].running
    }

    /// Lane `k`'s last continuous action ([`Learner::lane_act_continuous`]).
    pub fn action(&self, k: usize) -> &[f32] {
        &self.lanes[k].action
    }
}

/// The environments of the lanes, whichever their actions.
enum LaneEnvs<'a> {
    Discrete(&'a mut [Box<dyn Environment>]),
    Continuous(&'a mut [Box<dyn ContinuousEnvironment>]),
}

impl LaneEnvs<'_> {
    fn len(&self) -> usize {
        match self {
            LaneEnvs::Discrete(envs) => envs.len(),
            LaneEnvs::Continuous(envs) => envs.len(),
        }
    }
}

impl Learner {
    /// `n` lanes for this learner, lane `k`'s RNG seeded by the `k`-th `u64`
    /// drawn from `rng`.
    pub fn lanes(&self, n: usize, rng: &mut Rng) -> Lanes {
        let mut hierarchy = self.hierarchy.clone();
        hierarchy.log_options(false);
        hierarchy.log_decisions(false);
        let mut actor = self.actor.clone();
        actor.end_batch();
        let lane = |rng: &mut Rng| Lane {
            hierarchy: hierarchy.clone(),
            trace: Trace::new(),
            actor: actor.clone(),
            rng: Rng::seed_from_u64(rng.random::<u64>()),
            observation: Observation { features: vec![0.0; self.n_features], index: None },
            episode: Episode { ret: 0.0, length: 0 },
            running: false,
            folded: false,
            steps: self.actor_adam.steps(),
            pending: None,
            theta: Vec::new(),
            action: self.action.clone(),
        };
        Lanes { lanes: (0..n).map(|_| lane(rng)).collect() }
    }

    /// Lane `k`'s next primitive action at its observation
    /// ([`Lanes::observation_mut`]), recorded in its episode; the first
    /// decision after an episode ended starts the lane's next one.
    pub fn lane_act(&mut self, lanes: &mut Lanes, k: usize) -> Result<usize, LearnError> {
        Ok(self.lane_decide(lanes, k)?.action)
    }

    /// As [`Learner::lane_act`] over continuous actions (a learner of
    /// [`Learner::new_continuous`]): lane `k`'s next action, read with
    /// [`Lanes::action`]; parametric options' arguments from the network's
    /// argument heads, or their boxes' centres.
    pub fn lane_act_continuous(&mut self, lanes: &mut Lanes, k: usize) -> Result<(), LearnError> {
        self.lane_decide(lanes, k).map(|_| ())
    }

    /// Lane `k`'s next step through its hierarchy, recorded in its episode.
    fn lane_decide(&mut self, lanes: &mut Lanes, k: usize) -> Result<super::Act, LearnError> {
        let lane = &mut lanes.lanes[k];
        if lane.steps != self.actor_adam.steps() {
            lane.actor.params_mut().copy_from_slice(self.actor.params());
            lane.steps = self.actor_adam.steps();
        }
        if !lane.running {
            lane.running = true;
            lane.trace.clear();
            lane.trace.episode_start.push(0);
            lane.actor.start_episode();
            lane.hierarchy.start_episode(self.episodes);
            lane.episode = Episode { ret: 0.0, length: 0 };
        }
        let mut recording = Recording {
            learned_oois: super::learned_oois(lane.hierarchy.options()),
            actor: lane.actor.as_mut(),
            trace: &mut lane.trace,
            input: &mut self.input,
            out: &mut self.out,
            n_features: self.n_features,
            config: &self.config,
            episode: self.episodes,
            folded: false,
            heads: &self.heads,
            theta: &mut lane.theta,
        };
        let act = if lane.hierarchy.continuous().is_some() {
            let (obs, action, rng) = (&lane.observation, &mut lane.action, &mut lane.rng);
            lane.hierarchy.act_continuous(obs, &mut recording, &mut super::Centre, action, rng)?
        } else {
            lane.hierarchy.act(&lane.observation, &mut recording, &mut lane.rng)?
        };
        lane.folded = recording.folded;
        Ok(act)
    }

    /// The reward of lane `k`'s last action, and whether its episode ended
    /// with it: then the episode joins the batch, the learner learns from
    /// it (an update with `rng`, when one is due), and it is returned.
    pub fn lane_step(
        &mut self,
        lanes: &mut Lanes,
        k: usize,
        reward: f32,
        done: bool,
        rng: &mut Rng,
    ) -> Result<Option<Episode>, LearnError> {
        let lane = &mut lanes.lanes[k];
        let t = &mut lane.trace;
        if lane.folded {
            let e = t.len() - 1;
            t.reward[e] += t.discount[e] * reward;
            t.discount[e] *= self.config.gamma;
        } else {
            t.reward.push(reward);
            t.discount.push(self.config.gamma);
        }
        lane.episode.ret += reward;
        lane.episode.length += 1;
        if !done {
            return Ok(None);
        }
        lane.running = false;
        lane.actor.end_batch();
        let first = self.trace.len();
        self.trace.append_episode(&lane.trace, self.mask.len());
        let episode = lane.episode;
        match self.config.algorithm {
            Algorithm::Reinforce => {
                if self.learns {
                    self.replay(first);
                }
                self.learn_from_episode(first, rng)?;
            }
            Algorithm::Ppo => self.ppo_after_episode(rng)?,
        }
        self.episodes += 1;
        Ok(Some(episode))
    }

    /// The actor's acting pass over the trace's last episode (from entry
    /// `first`), which the paper's rule backpropagates through; each sampled
    /// decision's masked sigmoids become the current weights'.
    fn replay(&mut self, first: usize) {
        let m = self.mask.len();
        let ln_sigma0 = self.config.gaussian_sigma().ln();
        self.actor.start_episode();
        for e in first..self.trace.len() {
            let slot = self.trace.slot[e];
            if slot == NO_SLOT {
                self.actor.act(&self.trace, e, None);
                continue;
            }
            self.actor.act(&self.trace, e, Some(&mut self.out));
            let yhat = &mut self.trace.yhat[slot as usize * m..(slot as usize + 1) * m];
            for (y, &z) in yhat.iter_mut().zip(&self.out) {
                if *y > 0.0 {
                    *y = sigmoid(z);
                }
            }
            // A Gaussian's draw keeps its x, from the current mean and σ.
            self.heads.refresh(&mut self.trace, slot as usize, &self.out, ln_sigma0);
        }
    }

    /// Runs `episodes` more episodes over `envs` (lane `k` on `envs[k]`,
    /// each drawing from its lane's RNG), in rounds; `on_episode(k, episode)`
    /// sees each as it ends, in the order they end. Rewards of the last round that
    /// come after the count is reached wait in their lanes for the next
    /// call, so that two calls of `n` episodes give the same episodes as one
    /// of `2n`.
    ///
    /// Sets this thread's floating-point mode first, as
    /// [`Learner::run_episode`] does.
    pub fn run_lanes(
        &mut self,
        lanes: &mut Lanes,
        envs: &mut [Box<dyn Environment>],
        episodes: usize,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(usize, Episode) -> Result<(), LearnError>,
    ) -> Result<(), LearnError> {
        self.run_lanes_in(lanes, LaneEnvs::Discrete(envs), episodes, rng, on_episode)
    }

    /// As [`Learner::run_lanes`], over environments with continuous actions
    /// (a learner of [`Learner::new_continuous`]).
    pub fn run_continuous_lanes(
        &mut self,
        lanes: &mut Lanes,
        envs: &mut [Box<dyn ContinuousEnvironment>],
        episodes: usize,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(usize, Episode) -> Result<(), LearnError>,
    ) -> Result<(), LearnError> {
        self.run_lanes_in(lanes, LaneEnvs::Continuous(envs), episodes, rng, on_episode)
    }

    /// The rounds of [`Learner::run_lanes`], whichever the actions.
    fn run_lanes_in(
        &mut self,
        lanes: &mut Lanes,
        mut envs: LaneEnvs,
        episodes: usize,
        rng: &mut Rng,
        on_episode: &mut dyn FnMut(usize, Episode) -> Result<(), LearnError>,
    ) -> Result<(), LearnError> {
        crate::nn::flush_subnormals();
        assert_eq!(lanes.len(), envs.len(), "one environment per lane");
        assert!(episodes == 0 || !lanes.is_empty(), "episodes need at least one lane");
        let mut ended = 0;
        loop {
            for k in 0..lanes.len() {
                if ended == episodes {
                    return Ok(());
                }
                if let Some((reward, done)) = lanes.lanes[k].pending.take() {
                    if let Some(episode) = self.lane_step(lanes, k, reward, done, rng)? {
                        on_episode(k, episode)?;
                        ended += 1;
                    }
                }
            }
            if ended == episodes {
                return Ok(());
            }
            for k in 0..lanes.len() {
                let step = match &mut envs {
                    LaneEnvs::Discrete(envs) => {
                        if !lanes.lanes[k].running {
                            let lane = &mut lanes.lanes[k];
                            envs[k].reset(&mut lane.rng, &mut lane.observation);
                        }
                        let action = self.lane_act(lanes, k)?;
                        let lane = &mut lanes.lanes[k];
                        envs[k].step(action, &mut lane.rng, &mut lane.observation)?
                    }
                    LaneEnvs::Continuous(envs) => {
                        if !lanes.lanes[k].running {
                            let lane = &mut lanes.lanes[k];
                            envs[k].reset(&mut lane.rng, &mut lane.observation);
                        }
                        self.lane_act_continuous(lanes, k)?;
                        let lane = &mut lanes.lanes[k];
                        envs[k].step(&lane.action, &mut lane.rng, &mut lane.observation)?
                    }
                };
                lanes.lanes[k].pending = Some((step.reward, step.done()));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::{FixedSteps, LearnerConfig};
    use super::*;
    use crate::action::{ActionError, Bounds};
    use crate::env::{EnvError, Step};
    use crate::envs::dial::Dial;
    use crate::options::parametric::{ContinuousOption, ContinuousOptions, GaussianEnds};
    use crate::options::{InitiationSet, OptionDef, OptionPolicy, OptionSet, Termination};
    use std::sync::{Arc, Mutex};

    /// Three places in a ring, the observation the place (one-hot and its
    /// index); action 1 moves on, 0 stays; the reward is the place plus half
    /// the action; five steps an episode. No randomness of its own.
    #[derive(Clone, Debug, Default)]
    struct Ring {
        place: usize,
        steps: usize,
    }

    impl Ring {
        fn observe(&self, o: &mut Observation) {
            o.features = (0..3).map(|i| (i == self.place) as u8 as f32).collect();
            o.index = Some(self.place);
        }
    }

    impl Environment for Ring {
        fn name(&self) -> &'static str {
            "ring"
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
            *self = Ring::default();
            self.observe(o);
        }
        fn step(&mut self, action: usize, _: &mut Rng, o: &mut Observation) -> Result<Step, EnvError> {
            let reward = self.place as f32 + 0.5 * action as f32;
            self.place = (self.place + action) % 3;
            self.steps += 1;
            self.observe(o);
            Ok(Step { reward, terminated: self.steps == 5, truncated: false })
        }
    }

    /// A learned option and a fixed option that runs to the episode's end
    /// (move on at places 0 and 2, stay at 1), whose steps are folded into
    /// the top-level choice before them; γ = 0.9, so that the folded steps'
    /// discounts show.
    fn learner(update_every: usize, learning_rate: f32) -> Learner {
        let fixed =
            OptionDef { name: "f".into(), policy: OptionPolicy::Fixed(vec![1, 0, 1]), termination: Termination::Never };
        let options = vec![OptionDef::learned("l", 2), fixed];
        let set = OptionSet::new(2, options, vec![InitiationSet::everywhere(2); 2]).expect("two options");
        let config = LearnerConfig {
            hidden: 6,
            gamma: 0.9,
            fixed_steps: FixedSteps::Skip,
            update_every,
            learning_rate,
            ..Default::default()
        };
        Learner::new(set, 3, config, &mut Rng::seed_from_u64(4))
    }

    /// Under the paper's rule, a lane's episode joins the learner's batch as
    /// the same episode run alone from the lane's seed would: the same
    /// decisions, rewards (a folded fixed step's reward added to the choice
    /// before it, discounted by that entry's discount, whose γ it then
    /// takes), returns and masked sigmoids, and the same actor gradient
    /// (the learner's actor re-ran the episode, so that it backpropagates
    /// through it as through one it acted).
    #[test]
    fn a_lane_episode_joins_the_batch_as_the_same_episode_run_alone() {
        let (mut l, mut alone) = (learner(1000, 0.01), learner(1000, 0.01));
        // No update in the six episodes (one comes when the count before
        // the episode is a multiple of 1000): the batch holds them all.
        (l.episodes, alone.episodes) = (1, 1);
        let mut rng = Rng::seed_from_u64(9);
        let seed = rng.clone().random::<u64>();
        let mut lanes = l.lanes(1, &mut rng);
        let mut envs: Vec<Box<dyn Environment>> = vec![Box::new(Ring::default())];
        let mut episodes = vec![];
        l.run_lanes(&mut lanes, &mut envs, 6, &mut rng, &mut |_, e| {
            episodes.push(e);
            Ok(())
        })
        .unwrap();
        let mut r = Rng::seed_from_u64(seed);
        let expected: Vec<Episode> = (0..6).map(|_| alone.run_episode(&mut Ring::default(), &mut r).unwrap()).collect();
        assert_eq!(episodes, expected);
        assert_eq!((l.episodes(), alone.episodes()), (7, 7));
        let (t, u) = (&l.trace, &alone.trace);
        // A choice of the fixed option two steps or more before the end:
        // its entry's discount is γ per folded step.
        assert!(t.discount.iter().any(|&d| d < 0.85), "folded steps: {:?}", t.discount);
        assert_eq!(t.episode_start, u.episode_start);
        assert_eq!(t.inputs, u.inputs);
        assert_eq!(t.chosen, u.chosen);
        assert_eq!(t.slot, u.slot);
        assert_eq!(t.reward, u.reward);
        assert_eq!(t.discount, u.discount);
        assert_eq!(t.ret, u.ret);
        assert_eq!(t.yhat, u.yhat);
        l.actor.zero_grad();
        alone.actor.zero_grad();
        assert_eq!(l.actor_gradient(), alone.actor_gradient());
        assert!(l.actor.grads().iter().any(|&g| g != 0.0));
        assert_eq!(l.actor.grads(), alone.actor.grads());
    }

    /// After an update, a lane's episode under way continues with the new
    /// weights, and once it joins the batch its masked sigmoids are those of
    /// the current weights, also at the decision sampled before the update
    /// (zeros where the mask was 0).
    #[test]
    fn a_lane_episode_is_replayed_with_the_weights_after_an_update() {
        let mut l = learner(2, 0.2);
        let mut rng = Rng::seed_from_u64(3);
        let mut lanes = l.lanes(2, &mut rng);
        let mut env = [Ring::default(), Ring::default()];
        let act = |l: &mut Learner, lanes: &mut Lanes, k: usize, env: &mut [Ring; 2], rng: &mut Rng, done: bool| {
            env[k].observe(lanes.observation_mut(k));
            let a = l.lane_act(lanes, k).unwrap();
            let step = env[k].step(a, rng, lanes.observation_mut(k)).unwrap();
            l.lane_step(lanes, k, step.reward, done, rng).unwrap()
        };
        assert!(act(&mut l, &mut lanes, 0, &mut env, &mut rng, false).is_none());
        let before = l.actor.params().to_vec();
        // Lane 1's one-step episode ends: the first episode, an update.
        assert!(act(&mut l, &mut lanes, 1, &mut env, &mut rng, true).is_some());
        assert_ne!(l.actor.params(), &before[..], "the update moved the weights");
        assert_eq!(l.trace.len(), 0, "the update emptied the batch");
        assert!(act(&mut l, &mut lanes, 0, &mut env, &mut rng, false).is_none());
        assert!(act(&mut l, &mut lanes, 0, &mut env, &mut rng, true).is_some());
        // Lane 0's episode, the second: no update, the batch holds it.
        let m = l.mask.len();
        let lane = &lanes.lanes[0].trace;
        let t = l.trace.clone();
        assert_eq!(t.slot, lane.slot);
        let mut out = vec![0.0; m];
        let (mut replayed, mut changed) = (0, 0);
        for e in 0..t.len() {
            if t.slot[e] == NO_SLOT {
                continue;
            }
            let s = t.slot[e] as usize;
            l.actor.inspect(t.input(e), &mut out);
            for (j, &z) in out.iter().enumerate() {
                let (kept, acted) = (t.yhat[s * m + j], lane.yhat[s * m + j]);
                if acted > 0.0 {
                    assert!((kept - sigmoid(z)).abs() < 1e-6, "entry {e}, output {j}: {kept}");
                    replayed += 1;
                    changed += (kept != acted) as usize;
                } else {
                    assert_eq!(kept, 0.0, "entry {e}, output {j}: masked");
                }
            }
        }
        assert!(replayed > 0 && changed > 0, "{replayed} sigmoids replayed, {changed} changed");
        // The decisions after the update were sampled with the new weights.
        let e = t.len() - 1;
        if t.slot[e] != NO_SLOT {
            let s = t.slot[e] as usize;
            assert_eq!(t.yhat[s * m..(s + 1) * m], lane.yhat[s * m..(s + 1) * m]);
        }
    }

    /// Dial, writing down its resets (−99) and the actions it is given.
    struct Logged(Dial, Arc<Mutex<Vec<f32>>>);

    impl ContinuousEnvironment for Logged {
        fn name(&self) -> &'static str {
            "logged dial"
        }
        fn n_features(&self) -> usize {
            self.0.n_features()
        }
        fn n_observations(&self) -> Option<usize> {
            self.0.n_observations()
        }
        fn action_bounds(&self) -> &Bounds {
            self.0.action_bounds()
        }
        fn reset(&mut self, rng: &mut Rng, o: &mut Observation) {
            self.1.lock().unwrap().push(-99.0);
            self.0.reset(rng, o);
        }
        fn step(&mut self, a: &[f32], rng: &mut Rng, o: &mut Observation) -> Result<Step, ActionError> {
            self.1.lock().unwrap().extend_from_slice(a);
            self.0.step(a, rng, o)
        }
    }

    /// Continuous lanes driven by hand through their accessors, as the
    /// Python crate drives them (reset a lane's environment when it is not
    /// [`Lanes::running`], step it with [`Lanes::action`]), act as
    /// `run_continuous_lanes` does from the same seeds: the same resets and
    /// actions, the same episodes, the same weights after.
    #[test]
    fn continuous_lanes_driven_by_hand_act_as_run_continuous_lanes() {
        let make = || {
            let options = vec![
                ContinuousOption::gaussian("a", GaussianEnds::Learned),
                ContinuousOption::gaussian("b", GaussianEnds::Never),
            ];
            let bounds = Dial::new().action_bounds().clone();
            let options = ContinuousOptions::new(bounds, options, vec![InitiationSet::everywhere(2); 2]).expect("two");
            let config = LearnerConfig { hidden: 6, update_every: 2, learning_rate: 0.05, ..Default::default() };
            Learner::new_continuous(options, 4, config, &mut Rng::seed_from_u64(6))
        };
        let (n, episodes) = (2, 9);
        let logs: Vec<Arc<Mutex<Vec<f32>>>> = (0..2 * n).map(|_| Arc::default()).collect();
        let (mut l, mut by_hand) = (make(), make());
        let mut rng = Rng::seed_from_u64(8);
        let mut hand_rng = rng.clone();
        let mut lanes = l.lanes(n, &mut rng);
        let mut envs: Vec<Box<dyn ContinuousEnvironment>> =
            (0..n).map(|k| Box::new(Logged(Dial::new(), logs[k].clone())) as _).collect();
        let mut ended = vec![];
        l.run_continuous_lanes(&mut lanes, &mut envs, episodes, &mut rng, &mut |k, e| {
            ended.push((k, e));
            Ok(())
        })
        .unwrap();
        let mut hand_lanes = by_hand.lanes(n, &mut hand_rng);
        let mut hand_envs: Vec<Logged> = (0..n).map(|k| Logged(Dial::new(), logs[n + k].clone())).collect();
        let mut hand_ended = vec![];
        // Rounds: every lane acts and its environment steps, then the lanes
        // take their rewards in order.
        'rounds: loop {
            let mut steps = vec![];
            for (k, env) in hand_envs.iter_mut().enumerate() {
                if !hand_lanes.running(k) {
                    let lane = &mut hand_lanes.lanes[k];
                    env.reset(&mut lane.rng, &mut lane.observation);
                }
                by_hand.lane_act_continuous(&mut hand_lanes, k).unwrap();
                let action = hand_lanes.action(k).to_vec();
                let lane = &mut hand_lanes.lanes[k];
                steps.push(env.step(&action, &mut lane.rng, &mut lane.observation).unwrap());
            }
            for (k, step) in steps.into_iter().enumerate() {
                if let Some(e) = by_hand.lane_step(&mut hand_lanes, k, step.reward, step.done(), &mut hand_rng).unwrap()
                {
                    hand_ended.push((k, e));
                    if hand_ended.len() == episodes {
                        break 'rounds;
                    }
                }
            }
        }
        assert_eq!(ended, hand_ended);
        assert!(ended.iter().all(|(_, e)| e.length == 2), "Dial's episodes are two steps");
        for k in 0..n {
            let (run, hand) = (logs[k].lock().unwrap().clone(), logs[n + k].lock().unwrap().clone());
            assert_eq!(run, hand, "lane {k}");
            // A reset, then the episode's two actions (the last episode
            // may be under way).
            let groups: Vec<&[f32]> = run.split(|&a| a == -99.0).skip(1).collect();
            assert!(run[0] == -99.0 && groups.len() >= 4, "lane {k}: {run:?}");
            let (last, whole) = groups.split_last().unwrap();
            assert!(whole.iter().all(|g| g.len() == 2) && (1..=2).contains(&last.len()), "lane {k}: {run:?}");
        }
        assert_eq!(l.actor_params(), by_hand.actor_params());
    }
}
