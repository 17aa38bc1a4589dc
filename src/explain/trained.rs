//! A trained agent read back from a results directory: the experiment file,
//! the run's seed (which also redraws random OOIs), its saved weights, and
//! the agent's learner built by the runner's own [`new_learner`], so that
//! what is shown or valued of an agent cannot drift from how it trained.

use super::error::{read, ExplainError};
use super::graph::OptionGraph;
use crate::agent::Cacla;
use crate::evaluate::Decisions;
use crate::experiment::behaviour::Behaviour;
use crate::experiment::results::{self, read_weights, RunMeta, WeightsShape};
use crate::experiment::{new_cacla, new_learner, Experiment};
use crate::pomdp::{Pomdp, PomdpEnv};
use crate::{Environment, Learner, Observation, Rng, TaskKinds};
use rand::SeedableRng;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Most steps [`Trained::monte_carlo`] runs (episodes × the horizon where
/// γ^t < 10⁻⁹). Measured on Tiger (γ = 0.95, 405 steps an episode) on two
/// cores under a load of 12: 200,000 episodes, 81 million steps, in 123 s,
/// so the limit is about 25 minutes there and less on an idle core;
/// `ooi evaluate --agent`'s default of 20,000 episodes stays below it up to
/// 50,000 steps an episode (γ ≈ 0.9996).
pub const MAX_MONTE_CARLO_STEPS: u64 = 1_000_000_000;

/// Run `run` of one agent of a results directory, its weights loaded.
pub struct Trained {
    /// The experiment, as the results directory stores it.
    pub experiment: Experiment,
    /// The agent's index in [`Experiment::agents`].
    pub agent: usize,
    /// The run.
    pub run: usize,
    /// The run's seed and length.
    pub meta: RunMeta,
    /// The learner, its weights those the run saved (for an agent over
    /// continuous options, CACLA's top level).
    pub learner: Learner,
    /// CACLA, its weights and argument actor those the run saved, for an
    /// agent over continuous options.
    pub cacla: Option<Cacla>,
    /// A fresh environment of the experiment's task (over continuous
    /// actions, the task's [`crate::task::Task::environment`]: the
    /// observations' labels).
    pub env: Box<dyn Environment>,
    /// Where the run's behaviour record is (it may not exist).
    pub recorded: PathBuf,
}

impl Trained {
    /// Reads run `run` of `agent` from the results directory `dir`, of an
    /// experiment whose environment is one of `kinds`.
    pub fn load(dir: &Path, agent: &str, run: usize, kinds: &TaskKinds) -> Result<Trained, ExplainError> {
        let file = dir.join("experiment.toml");
        let text = std::fs::read_to_string(&file).map_err(|e| ExplainError::Read {
            path: file.clone(),
            message: format!("{e} (is this a results directory of `ooi run`?)"),
        })?;
        let experiment = Experiment::parse_with(&text, &file.display().to_string(), kinds)?;
        let a = experiment.agents.iter().position(|x| x.name == agent).ok_or_else(|| ExplainError::UnknownAgent {
            agent: agent.into(),
            known: experiment.agents.iter().map(|x| x.name.as_str()).collect::<Vec<_>>().join(", "),
        })?;
        let meta: RunMeta = read(&results::run_meta(dir, agent, run))?;
        let weights_path = results::run_weights(dir, agent, run);
        let text = std::fs::read_to_string(&weights_path)
            .map_err(|e| ExplainError::Read { path: weights_path.clone(), message: e.to_string() })?;
        let bad_weights = |message: String| ExplainError::Weights { path: weights_path.clone(), message };
        let header = |source| ExplainError::Header { path: weights_path.clone(), source };
        let network = experiment.agents[a].learner.network;
        let env = experiment.task.environment();
        let recorded = results::run_behaviour(dir, agent, run);
        if experiment.agents[a].options.continuous().is_some() {
            let continuous = experiment.task.continuous_environment().expect("a continuous agent's task");
            let (mut cacla, _) = new_cacla(&experiment, a, continuous.as_ref(), meta.seed);
            let shape = WeightsShape {
                agent: Some(agent.into()),
                run: Some(run),
                network,
                top: cacla.learner().actor_shape(),
                arguments: Some(cacla.actor_shape()),
            };
            let (weights, arguments) = read_weights(&text, &shape).map_err(header)?;
            let arguments = arguments.expect("checked against the shape");
            cacla
                .load_weights(&weights.actor, &weights.critic, &arguments.actor)
                .map_err(|e| bad_weights(e.to_string()))?;
            let learner = cacla.learner().clone();
            return Ok(Trained { experiment, agent: a, run, meta, learner, cacla: Some(cacla), env, recorded });
        }
        let (mut learner, _) = new_learner(&experiment, a, env.as_ref(), meta.seed);
        let shape = WeightsShape {
            agent: Some(agent.into()),
            run: Some(run),
            network,
            top: learner.actor_shape(),
            arguments: None,
        };
        let (weights, _) = read_weights(&text, &shape).map_err(header)?;
        learner.load_weights(&weights.actor, &weights.critic).map_err(|e| bad_weights(e.to_string()))?;
        Ok(Trained { experiment, agent: a, run, meta, learner, cacla: None, env, recorded })
    }

    /// The agent's name.
    pub fn name(&self) -> &str {
        &self.experiment.agents[self.agent].name
    }

    /// Whether its network is memoryless (an MLP) and sees one observation
    /// (no `history`): its choices then depend on (observation, option,
    /// previous option) alone.
    pub fn memoryless(&self) -> bool {
        self.experiment.agents[self.agent].learner.network == crate::agent::Network::Mlp && self.history().is_none()
    }

    /// The steps its environment shows it (`history` of `[environment]`),
    /// if more than the last observation.
    pub fn history(&self) -> Option<usize> {
        let h = self.experiment.environment.get("history")?;
        crate::envs::history::check_history(h).ok()
    }

    /// Observation `x` as the environment shows it: its one-hot features
    /// (or, for an environment with one feature, the index itself).
    pub fn observation(&self, x: usize) -> Observation {
        let n = self.env.n_features();
        let mut o = Observation { features: vec![0.0; n], index: Some(x) };
        if n == self.env.n_observations().unwrap_or(0) {
            o.features[x] = 1.0;
        } else if n > 0 {
            o.features[0] = x as f32;
        }
        o
    }

    /// The run's recorded behaviour, or the same replay where it has none.
    pub fn behaviour(&mut self) -> Result<Behaviour, ExplainError> {
        if self.recorded.exists() {
            return read(&self.recorded);
        }
        let replayed = match &self.cacla {
            Some(cacla) => {
                let mut env = self.experiment.task.continuous_environment().expect("a continuous agent's task");
                Behaviour::record_continuous(cacla, env.as_mut(), self.env.as_ref(), self.meta.seed)
            }
            None => Behaviour::record(&self.learner, self.env.as_mut(), self.meta.seed),
        };
        replayed.map_err(|source| ExplainError::Replay { agent: self.name().to_string(), run: self.run, source })
    }

    /// The option graph of the situations the agent meets: the policy's
    /// probabilities where it has [`Trained::decisions`], its behaviour's
    /// frequencies otherwise; observations of an edge under `min_prob` are
    /// left out.
    pub fn graph(&mut self, min_prob: f64) -> Result<OptionGraph, ExplainError> {
        let behaviour = self.behaviour()?;
        let decisions = self.decisions().ok();
        let title = format!("{} / {} / run {}", self.experiment.name, self.name(), self.run);
        Ok(OptionGraph::new(title, &behaviour, decisions.as_ref(), min_prob))
    }

    /// The discounted return of `episodes` episodes of the trained, frozen
    /// policy on `model` at its discount (mean, standard error; with
    /// `greedy`, of its most probable choice at every decision), each run
    /// until γ^t < 10⁻⁹, where what is left of any return is below 10⁻⁹ of
    /// its largest reward over 1 − γ: a sample of the exact value.
    /// At most [`MAX_MONTE_CARLO_STEPS`] steps (episodes times that
    /// horizon) are run: more is refused before the first.
    pub fn monte_carlo(
        &mut self,
        model: Arc<Pomdp>,
        episodes: usize,
        seed: u64,
        greedy: bool,
    ) -> Result<(f64, f64), ExplainError> {
        let gamma = model.discount;
        let horizon = if gamma > 0.0 && gamma < 1.0 { (1e-9f64.ln() / gamma.ln()).ceil() as usize } else { 1 };
        let steps = (episodes as u128) * (horizon.max(1) as u128);
        if steps > MAX_MONTE_CARLO_STEPS as u128 {
            return Err(ExplainError::TooLong {
                episodes,
                horizon: horizon.max(1),
                gamma,
                limit: MAX_MONTE_CARLO_STEPS,
            });
        }
        let pomdp: Box<dyn Environment> = Box::new(PomdpEnv::new(model, horizon.max(1)));
        // The agent sees what it saw in training: its window, if it had one.
        let mut env = match self.history() {
            Some(k) => Box::new(crate::envs::history::History::new(pomdp, k)) as Box<dyn Environment>,
            None => pomdp,
        };
        let mut rng = Rng::seed_from_u64(seed);
        let mut obs = Observation::for_env(env.as_ref());
        let mut hierarchy = self.learner.hierarchy().clone();
        let (mut sum, mut sum_sq) = (0.0f64, 0.0f64);
        let replay = |source| ExplainError::Replay {
            agent: self.experiment.agents[self.agent].name.clone(),
            run: self.run,
            source,
        };
        for e in 0..episodes {
            hierarchy.start_episode(e);
            self.learner.reset_policy();
            env.reset(&mut rng, &mut obs);
            let (mut ret, mut discount) = (0.0f64, 1.0f64);
            loop {
                let act = self.learner.act(&mut hierarchy, &obs, greedy, &mut rng).map_err(replay)?;
                let step = env.step(act.action, &mut rng, &mut obs).map_err(|e| replay(e.into()))?;
                ret += discount * step.reward as f64;
                discount *= gamma;
                if step.done() {
                    break;
                }
            }
            sum += ret;
            sum_sq += ret * ret;
        }
        let n = episodes as f64;
        let mean = sum / n;
        let var = if episodes > 1 { (sum_sq - n * mean * mean).max(0.0) / (n - 1.0) } else { 0.0 };
        Ok((mean, (var / n).sqrt()))
    }

    /// Every decision of the agent as distributions read from its network,
    /// for the exact value ([`crate::evaluate::evaluate_decisions`]) and the
    /// option graph: a memoryless agent with a learned top level in a
    /// discrete environment. Otherwise the reason it has none.
    pub fn decisions(&mut self) -> Result<Decisions, ExplainError> {
        let not = |reason: String| ExplainError::NotMemoryless { agent: self.name().to_string(), reason };
        if let Some(k) = self.history() {
            return Err(not(format!(
                "it sees the last {k} steps (`history` in [environment]), so its choices depend on more than \
                 (observation, option): it is no Markov chain over (state, observation, option)"
            )));
        }
        if !self.memoryless() {
            return Err(not("its LSTM's memory is not finite: its choices depend on the whole history, so it is \
                            no Markov chain over (state, observation, option)"
                .into()));
        }
        if self.cacla.is_some() {
            return Err(not("its options act over continuous actions, through controllers and arguments: they are \
                            no distributions over discrete actions"
                .into()));
        }
        if self.learner.hierarchy().fixed_top_level() {
            return Err(not("its top level is fixed by the experiment file, not read from weights".into()));
        }
        let Some(n_obs) = self.env.n_observations() else {
            return Err(not("its observations are continuous".into()));
        };
        let options = self.learner.options().clone();
        let (nw, na) = (options.n_options(), options.n_actions());
        let half = nw + na;
        let mut mask = vec![0.0; options.n_outputs()];
        let mut p = vec![0.0; options.n_outputs()];
        let mut top = Vec::with_capacity(n_obs);
        for x in 0..n_obs {
            let obs = self.observation(x);
            let row = std::iter::once(None)
                .chain((0..nw).map(Some))
                .map(|prev| {
                    if options.top_mask(Some(x), prev, &mut mask) == 0 {
                        return None;
                    }
                    self.learner.policy(&obs, None, prev, &mut p);
                    Some(p[..nw].iter().map(|&q| q as f64).collect())
                })
                .collect();
            top.push(row);
        }
        let mut step = vec![Vec::with_capacity(n_obs); nw];
        for (w, rows) in step.iter_mut().enumerate() {
            for x in 0..n_obs {
                let obs = self.observation(x);
                if options.option_mask_at(w, &obs, &mut mask) == 0 {
                    // Never reached where the option may not act: an
                    // uncovered observation is an error in training.
                    rows.push(vec![]);
                    continue;
                }
                self.learner.policy(&obs, Some(w), None, &mut p);
                let row = (0..na)
                    .filter_map(|a| {
                        let (cont, end) = (p[nw + a] as f64, p[half + nw + a] as f64);
                        let pa = cont + end;
                        (pa > 0.0).then(|| (a, pa, end / pa))
                    })
                    .collect();
                rows.push(row);
            }
        }
        Ok(Decisions { names: options.options().iter().map(|o| o.name.clone()).collect(), top, step })
    }
}
