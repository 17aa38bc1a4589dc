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
