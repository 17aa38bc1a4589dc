//! Runs × agents on a thread pool, each run owning its RNG; a shard of them
//! ([`Shard`]), and workers sharing one directory through claims
//! ([`super::claim`]).

use super::behaviour::Behaviour;
use super::claim::{self, Outcome};
use super::results::{self, write_atomic, ArgumentWeights, FailedRun, Manifest, RunMeta, RunRecord, Summary, Weights};
use super::schema::{Experiment, MAX_EPISODES, MAX_RUNS};
use super::shard::Shard;
use crate::action::ContinuousEnvironment;
use crate::agent::Cacla;
use crate::progress::Progress;
use crate::{LearnError, Learner, Rng};
use rand::SeedableRng;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// How this worker shares the experiment with others: its shard, and when
/// another worker's claim on a run counts as abandoned.
#[derive(Clone, Debug)]
pub struct Workers {
    /// Train only this shard of the (agent, run) pairs.
    pub shard: Option<Shard>,
    /// A claim older than this is taken over, whatever its host.
    pub stale_after: Duration,
}

impl Default for Workers {
    /// Every run; claims stale after 48 hours.
    fn default() -> Workers {
        Workers { shard: None, stale_after: Duration::from_secs(48 * 3600) }
    }
}

/// What one `ooi run` did, beside the summary of the directory.
#[derive(Clone, Debug)]
pub struct Report {
    /// `summary.json` as written (over every finished run in the directory).
    pub summary: Summary,
    /// Runs of this shard (all runs without one).
    pub runs: usize,
    /// Runs this worker trained (failed ones included).
    pub trained: usize,
    /// Runs found finished (or failed) already.
    pub found: usize,
    /// Runs claimed by another live worker, left to it.
    pub left: usize,
    /// Runs that stopped on a non-finite value, this time.
    pub failed: Vec<FailedRun>,
}

/// What `ooi run` may change of an experiment, and where results go.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Runs per agent, instead of the file's.
    pub runs: Option<usize>,
    /// Episodes per run, instead of the file's.
    pub episodes: Option<usize>,
    /// Experiment seed, instead of the file's.
    pub seed: Option<u64>,
    /// Threads (0: one per core).
    pub jobs: usize,
    /// Results directory.
    pub out: PathBuf,
    /// Only these agents (by name).
    pub agents: Option<Vec<String>>,
    /// Continue an interrupted experiment in `out`.
    pub resume: bool,
    /// Draw a progress bar on stderr (with the `progress` feature; without
    /// it, there is none to draw).
    pub progress: bool,
}

/// Why a run could not be carried out.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Results already exist and `--resume` was not given.
    #[error("{0} already holds results; pass --resume to continue it, or --out to write elsewhere (finished results are never overwritten)")]
    Exists(PathBuf),
    /// `--resume` on a directory of another experiment or other settings.
    #[error("{path}: cannot resume: it was started with {found}, this run asks for {wanted}; use the same settings or another --out")]
    Mismatch {
        /// The directory.
        path: PathBuf,
        /// Its settings.
        found: String,
        /// The requested ones.
        wanted: String,
    },
    /// `--resume` with a setting changed that the directory's finished
    /// runs were trained with (runs and agents may only be added).
    #[error("{}: cannot resume: {what}; --resume may add runs and agents, not change or remove what was trained (use another --out, or a new agent under another name)", .path.display())]
    Changed {
        /// The directory.
        path: PathBuf,
        /// What changed, naming the agent, the key and both values.
        what: String,
    },
    /// `--agents` named an agent the experiment does not have.
    #[error("unknown agent `{0}`; the experiment has: {1}")]
    UnknownAgent(String, String),
    /// A bad command-line value.
    #[error("{0}")]
    Invalid(String),
    /// Runs stopped on a non-finite value; every other run finished and
    /// the results were written, listing them.
    #[error("{}", describe_failed(.0))]
    Failed(Vec<FailedRun>),
    /// Learning failed in one run.
    #[error("agent `{agent}`, run {run}: {source}")]
    Learn {
        /// Agent.
        agent: String,
        /// Run index.
        run: usize,
        /// The cause.
        source: LearnError,
    },
    /// Reading or writing results failed.
    #[error(transparent)]
    Io(#[from] results::IoError),
    /// A run could not be claimed (any error but "another worker has it"):
    /// the worker stops.
    #[error(transparent)]
    Claim(#[from] claim::ClaimError),
    /// Results could not be read back or aggregated.
    #[error(transparent)]
    Results(#[from] results::ResultsError),
    /// The plots could not be drawn.
    #[error(transparent)]
    Plot(#[from] super::plot::PlotError),
}

fn describe_failed(failed: &[FailedRun]) -> String {
    let each: Vec<String> = failed
        .iter()
        .map(|f| format!("agent `{}`, run {}, episode {}: {} is not finite", f.agent, f.run, f.episode, f.what))
        .collect();
    format!("{} run(s) stopped, training diverged (try a smaller learning_rate): {}", failed.len(), each.join("; "))
}

/// The seed of run `run` of agent `agent`: a function of the experiment seed,
/// the agent's name and the run index only (SplitMix64 over an FNV-1a hash
/// of the name), so it does not depend on thread count or agent order.
pub fn run_seed(seed: u64, agent: &str, run: usize) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in agent.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    mix(mix(mix(seed) ^ h) ^ run as u64)
}

/// What one run of an agent trains: the paper's learner over discrete
/// actions, or CACLA ([`Cacla`]: the paper's learner for the top level, an
/// actor for the arguments) over parametric options.
#[derive(Clone, Debug)]
pub enum AgentLearner {
    /// Over the environment's discrete actions.
    Discrete(Box<Learner>),
    /// Over the task's continuous actions.
    Continuous(Box<Cacla>),
}

impl AgentLearner {
    /// The paper's learner: the agent's own, or the top level of CACLA.
    pub fn top_level(&self) -> &Learner {
        match self {
            AgentLearner::Discrete(l) => l,
            AgentLearner::Continuous(c) => c.learner(),
        }
    }
    /// CACLA, for an agent over continuous options.
    pub fn cacla(&self) -> Option<&Cacla> {
        match self {
            AgentLearner::Discrete(_) => None,
            AgentLearner::Continuous(c) => Some(c),
        }
    }
    /// What the header of run `run`'s weights file of agent `agent` says
    /// (the networks' shapes), as [`train_run`] writes it and readers check
    /// it ([`results::read_weights`]).
    pub fn weights_shape(&self, exp: &Experiment, agent: usize, run: usize) -> results::WeightsShape {
        results::WeightsShape {
            agent: Some(exp.agents[agent].name.clone()),
            run: Some(run),
            network: exp.agents[agent].learner.network,
            top: self.top_level().actor_shape(),
            arguments: self.cacla().map(Cacla::actor_shape),
        }
    }
}

/// The learner of run seed `seed` of agent `agent` and the RNG the run goes
/// on with, over the task's discrete or continuous actions as the agent's
/// options are: the one place an agent's learner is built, so that training
/// ([`train_run`]), replays (`ooi render`), `ooi explain` and `ooi bench`
/// cannot drift apart ([`new_learner`] and [`new_cacla`] for each kind).
///
/// # Panics
/// As [`new_cacla`], for an agent over continuous options.
pub fn new_agent_learner(exp: &Experiment, agent: usize, seed: u64) -> (AgentLearner, Rng) {
    if exp.agents[agent].options.continuous().is_some() {
        let env = exp.task.continuous_environment().expect("an agent over continuous options has a continuous task");
        let (cacla, rng) = new_cacla(exp, agent, env.as_ref(), seed);
        return (AgentLearner::Continuous(Box::new(cacla)), rng);
    }
    let (learner, rng) = new_learner(exp, agent, exp.task.environment().as_ref(), seed);
    (AgentLearner::Discrete(Box::new(learner)), rng)
}

/// CACLA over the continuous options of agent `agent`, for run seed
/// `seed` (the top level built first from the run's RNG, then the argument
/// actor, as [`Cacla::new`]), and the RNG the run goes on with.
///
/// # Panics
/// If the agent's options are not continuous, or its learner settings were
/// changed after the file was read into ones CACLA refuses (a file's are
/// checked when it is read, [`crate::agent::CaclaConfig::check`]).
pub fn new_cacla(exp: &Experiment, agent: usize, env: &dyn ContinuousEnvironment, seed: u64) -> (Cacla, Rng) {
    let mut rng = Rng::seed_from_u64(seed);
    let a = &exp.agents[agent];
    let (options, config) = a.options.continuous().expect("an agent over continuous options");
    let cacla = Cacla::new(options.clone(), env.n_features(), a.learner, *config, &mut rng)
        .unwrap_or_else(|e| panic!("agent `{}`: {e}", a.name));
    (cacla, rng)
}

/// The learner of run seed `seed` of agent `agent` over discrete actions
/// and the RNG the run goes on with (for an agent over continuous options,
/// see [`new_cacla`]; this builds the paper's learner over their names and
/// OOIs alone, which cannot act).
pub fn new_learner(exp: &Experiment, agent: usize, env: &dyn crate::Environment, seed: u64) -> (Learner, Rng) {
    let mut rng = Rng::seed_from_u64(seed);
    let a = &exp.agents[agent];
    let options = a.options.build(&mut rng);
    let mut learner = Learner::new(options, env.n_features(), a.learner, &mut rng);
    if let Some(mu) = &a.top_level {
        learner = learner.with_fixed_top_level(mu.clone());
    }
    (learner, rng)
}

/// Trains one run: `episodes` episodes of a fresh learner (CACLA on the
/// task's continuous environment for an agent over continuous options).
pub fn train_run(
    exp: &Experiment,
    agent: usize,
    episodes: usize,
    seed: u64,
    progress: &dyn Progress,
) -> Result<(RunRecord, f64, AgentLearner), LearnError> {
    crate::nn::flush_subnormals();
    let start = Instant::now();
    // Reserved up to a million episodes; beyond, the record grows as it goes.
    let reserve = episodes.min(1 << 20);
    let mut record = RunRecord { returns: Vec::with_capacity(reserve), lengths: Vec::with_capacity(reserve) };
    const TICK: usize = 256;
    let mut push = |ep: crate::Episode| {
        let e = record.returns.len();
        if !ep.ret.is_finite() {
            return Err(LearnError::NonFinite { episode: e, what: "the episode's return" });
        }
        record.returns.push(ep.ret);
        record.lengths.push(ep.length as u32);
        if (e + 1) % TICK == 0 {
            progress.inc(TICK as u64);
        }
        Ok(())
    };
    if exp.agents[agent].options.continuous().is_some() {
        let mut env =
            exp.task.continuous_environment().expect("an agent over continuous options has a continuous task");
        let (mut cacla, mut rng) = new_cacla(exp, agent, env.as_ref(), seed);
        let lanes = exp.agents[agent].learner.ppo().envs;
        if lanes > 1 {
            // As for discrete agents: fresh environments of the task.
            let task = &exp.task;
            let mut envs: Vec<_> = (0..lanes).map(|_| task.continuous_environment().expect("continuous")).collect();
            let mut lanes = cacla.lanes(lanes, &mut rng);
            cacla.run_lanes(&mut lanes, &mut envs, episodes, &mut rng, &mut |_, ep| push(ep))?;
        } else {
            for _ in 0..episodes {
                push(cacla.run_episode(env.as_mut(), &mut rng)?)?;
            }
        }
        progress.inc((episodes % TICK) as u64);
        return Ok((record, start.elapsed().as_secs_f64(), AgentLearner::Continuous(Box::new(cacla))));
    }
    let mut env = exp.task.environment();
    let (mut learner, mut rng) = new_learner(exp, agent, env.as_ref(), seed);
    let lanes = exp.agents[agent].learner.ppo().envs;
    if lanes > 1 {
        // Each lane's environment is a fresh one of the task; its episodes
        // are the record's rows in the order they end.
        let mut envs: Vec<_> = (0..lanes).map(|_| exp.task.environment()).collect();
        let mut lanes = learner.lanes(lanes, &mut rng);
        learner.run_lanes(&mut lanes, &mut envs, episodes, &mut rng, &mut |_, ep| push(ep))?;
    } else {
        for _ in 0..episodes {
            push(learner.run_episode(env.as_mut(), &mut rng)?)?;
        }
    }
    progress.inc((episodes % TICK) as u64);
    Ok((record, start.elapsed().as_secs_f64(), AgentLearner::Discrete(Box::new(learner))))
}

/// Runs `exp` as `options` say, writes every result, and returns the summary.
/// A run that went non-finite is recorded and the others finish; then this
/// returns [`RunError::Failed`].
pub fn run(exp: &Experiment, options: &RunOptions) -> Result<Summary, RunError> {
    let report = run_shared(exp, options, &Workers::default())?;
    if !report.summary.failed.is_empty() {
        return Err(RunError::Failed(report.summary.failed));
    }
    Ok(report.summary)
}

/// [`run`] as one of several workers: only `workers.shard`'s runs, each run
/// claimed before it is trained so that workers sharing `options.out` never
/// train one twice. Failed runs are in the report, not an error.
pub fn run_shared(exp: &Experiment, options: &RunOptions, workers: &Workers) -> Result<Report, RunError> {
    let (runs, episodes, seed) = check_counts(exp, options)?;
    let all: Vec<String> = exp.agents.iter().map(|a| a.name.clone()).collect();
    let chosen: Vec<usize> = match &options.agents {
        None => (0..exp.agents.len()).collect(),
        Some(names) => names
            .iter()
            .map(|n| all.iter().position(|a| a == n).ok_or_else(|| RunError::UnknownAgent(n.clone(), all.join(", "))))
            .collect::<Result<_, _>>()?,
    };
    // --episodes overrides every agent; otherwise an agent may have its own.
    let episodes_of = |a: usize| options.episodes.or(exp.agents[a].episodes).unwrap_or(exp.episodes);
    let manifest = Manifest {
        experiment: exp.name.clone(),
        runs,
        episodes,
        seed,
        agents: chosen.iter().map(|&i| all[i].clone()).collect(),
        agent_episodes: chosen.iter().map(|&i| episodes_of(i)).collect(),
        optimum: exp.task.optimum(),
    };
    let out = &options.out;
    prepare(out, &manifest, exp, options.resume)?;

    let done = |a: usize, k: usize| {
        results::run_csv(out, &all[a], k).exists() || results::run_failed(out, &all[a], k).exists()
    };
    // The shard's pairs, numbered over every pair of the manifest.
    let mine: Vec<(usize, usize)> = chosen
        .iter()
        .flat_map(|&a| (0..runs).map(move |k| (a, k)))
        .enumerate()
        .filter(|(i, _)| workers.shard.is_none_or(|s| s.owns(*i)))
        .map(|(_, pair)| pair)
        .collect();
    let mut jobs: Vec<(usize, usize)> = mine.iter().copied().filter(|&(a, k)| !done(a, k)).collect();
    // Longest first, so that the last runs to finish are short ones and no
    // core idles long at the end. Only the order changes: every run has its
    // own seed.
    jobs.sort_by(|x, y| cost(exp, episodes_of(y.0), y.0).total_cmp(&cost(exp, episodes_of(x.0), x.0)));
    // A finished run's claim means nothing (the CSV is the done marker): a
    // worker killed between landing the CSV and releasing its claim left
    // it behind. Releasing is harmless if its worker is about to.
    for &(a, k) in mine.iter().filter(|&&(a, k)| done(a, k)) {
        let path = results::run_claim(out, &all[a], k);
        if path.exists() {
            claim::release(&path);
        }
    }
    let counts = Counts { found: AtomicUsize::new(mine.len() - jobs.len()), ..Counts::default() };
    let total: usize = jobs.iter().map(|&(a, _)| episodes_of(a)).sum();
    let bar = progress_bar(total, options.progress, jobs.len());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs)
        .build()
        .map_err(|e| RunError::Invalid(format!("could not start {} threads: {e}", options.jobs)))?;
    // Each thread takes the next job in that order until none is left (or
    // one failed).
    let next = AtomicUsize::new(0);
    let stop = std::sync::atomic::AtomicBool::new(false);
    let threads = pool.current_num_threads();
    let outcome: Result<(), RunError> = pool.install(|| {
        (0..threads).into_par_iter().try_for_each(|_| loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= jobs.len() || stop.load(Ordering::Relaxed) {
                return Ok(());
            }
            let (a, k) = jobs[i];
            let job = Job { exp, out, agent: a, name: &all[a], run: k, seed, episodes: episodes_of(a) };
            if let Err(e) = job.run(workers, &done, &counts, bar.as_ref()) {
                stop.store(true, Ordering::Relaxed);
                return Err(e);
            }
        })
    });
    bar.finish();
    outcome?;
    let loaded = results::Loaded::read(out)?;
    let summary = loaded.write(out)?;
    super::plot::write(&loaded, out)?;
    let mut failed = counts.failed.into_inner().expect("not poisoned");
    failed.sort_by(|x, y| (&x.agent, x.run).cmp(&(&y.agent, y.run)));
    Ok(Report {
        summary,
        runs: mine.len(),
        trained: counts.trained.into_inner(),
        found: counts.found.into_inner(),
        left: counts.left.into_inner(),
        failed,
    })
}

/// Runs, episodes and seed of the experiment as `options` override them,
/// within their limits.
fn check_counts(exp: &Experiment, options: &RunOptions) -> Result<(usize, usize, u64), RunError> {
    let runs = options.runs.unwrap_or(exp.runs);
    let episodes = options.episodes.unwrap_or(exp.episodes);
    let seed = options.seed.unwrap_or(exp.seed);
    if runs == 0 || episodes == 0 {
        return Err(RunError::Invalid("--runs and --episodes must be at least 1".into()));
    }
    if runs > MAX_RUNS {
        return Err(RunError::Invalid(format!("--runs must be at most {MAX_RUNS}, found {runs}")));
    }
    if episodes > MAX_EPISODES {
        return Err(RunError::Invalid(format!("--episodes must be at most {MAX_EPISODES}, found {episodes}")));
    }
    Ok((runs, episodes, seed))
}

/// A rough cost of a run of agent `a`: its episodes times a weight per
/// episode of its network and learning rule.
fn cost(exp: &Experiment, episodes: usize, a: usize) -> f64 {
    let l = &exp.agents[a].learner;
    let per_episode = match (l.network, l.lstm_input) {
        (crate::agent::Network::Mlp, _) => 1.0,
        (crate::agent::Network::Lstm, crate::agent::LstmInput::Recurrent) => 5.0,
        (crate::agent::Network::Lstm, crate::agent::LstmInput::Window) => 100.0,
    };
    // PPO's epochs over every rollout.
    let rule = if l.algorithm == crate::agent::Algorithm::Ppo { 5.0 } else { 1.0 };
    episodes as f64 * per_episode * rule
}

/// The bar over every episode to train (with the `progress` feature), or
/// none.
fn progress_bar(total: usize, show: bool, jobs: usize) -> Box<dyn Progress> {
    #[cfg(feature = "progress")]
    if show {
        let bar = indicatif::ProgressBar::new(total as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("valid template"),
        );
        bar.set_message(format!("{jobs} runs to do"));
        return Box::new(bar);
    }
    let _ = (total, show, jobs);
    Box::new(crate::progress::NoProgress)
}

/// What the workers of one `run_shared` counted.
#[derive(Default)]
struct Counts {
    found: AtomicUsize,
    trained: AtomicUsize,
    left: AtomicUsize,
    failed: Mutex<Vec<FailedRun>>,
}

/// Run `run` of one agent, as a worker takes it.
struct Job<'a> {
    exp: &'a Experiment,
    out: &'a Path,
    agent: usize,
    name: &'a str,
    run: usize,
    seed: u64,
    episodes: usize,
}

impl Job<'_> {
    /// Claims the run, trains it unless another worker has it or has
    /// finished it, and releases the claim.
    fn run(
        &self,
        workers: &Workers,
        done: &dyn Fn(usize, usize) -> bool,
        counts: &Counts,
        bar: &dyn Progress,
    ) -> Result<(), RunError> {
        let (a, k) = (self.agent, self.run);
        let claim_path = results::run_claim(self.out, self.name, k);
        let claimed = claim::try_claim(&claim_path, workers.stale_after)?;
        if claimed != Outcome::Claimed {
            counts.left.fetch_add(1, Ordering::Relaxed);
            bar.inc(self.episodes as u64);
            return Ok(());
        }
        // Finished by another worker between our look and our claim.
        if done(a, k) {
            claim::release(&claim_path);
            counts.found.fetch_add(1, Ordering::Relaxed);
            bar.inc(self.episodes as u64);
            return Ok(());
        }
        let result = train_and_write(self.exp, self.out, a, self.name, k, self.seed, self.episodes, bar);
        match result {
            Ok(None) => {}
            Ok(Some(f)) => counts.failed.lock().expect("not poisoned").push(f),
            Err(e) => {
                claim::release(&claim_path);
                return Err(e);
            }
        }
        claim::release(&claim_path);
        counts.trained.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }
}

/// Trains run `k` of agent `a` and writes its files, the CSV last; a run
/// that went non-finite writes its failure record instead, and returns it.
#[allow(clippy::too_many_arguments)]
fn train_and_write(
    exp: &Experiment,
    out: &Path,
    a: usize,
    name: &str,
    k: usize,
    seed: u64,
    episodes: usize,
    bar: &dyn Progress,
) -> Result<Option<FailedRun>, RunError> {
    let s = run_seed(seed, name, k);
    let (record, seconds, learner) = match train_run(exp, a, episodes, s, bar) {
        Ok(x) => x,
        Err(LearnError::NonFinite { episode, what }) => {
            let f = FailedRun { agent: name.into(), run: k, episode, what: what.into() };
            let json = serde_json::to_string_pretty(&f).expect("serialisable");
            write_atomic(&results::run_failed(out, name, k), json.as_bytes())?;
            return Ok(Some(f));
        }
        Err(source) => return Err(RunError::Learn { agent: name.into(), run: k, source }),
    };
    let top = learner.top_level();
    let (inputs, hidden, outputs) = top.actor_shape();
    let weights = Weights {
        format: results::WEIGHTS_FORMAT.into(),
        agent: name.into(),
        run: k,
        network: exp.agents[a].learner.network,
        inputs,
        hidden,
        outputs,
        actor: top.actor_params().to_vec(),
        critic: top.critic_params().to_vec(),
    };
    let arguments = learner.cacla().map(|c| {
        let (inputs, hidden, outputs) = c.actor_shape();
        ArgumentWeights { inputs, hidden, outputs, actor: c.actor_params().to_vec() }
    });
    let json = results::weights_json(&weights, arguments.as_ref());
    write_atomic(&results::run_weights(out, name, k), json.as_bytes())?;
    // What the trained policy does, for `ooi explain` by any reader.
    let behaviour = match &learner {
        AgentLearner::Discrete(l) => Behaviour::record(l, exp.task.environment().as_mut(), s),
        AgentLearner::Continuous(c) => {
            let mut env = exp.task.continuous_environment().expect("a continuous task");
            Behaviour::record_continuous(c, env.as_mut(), exp.task.environment().as_ref(), s)
        }
    }
    .map_err(|source| RunError::Learn { agent: name.into(), run: k, source })?;
    let json = serde_json::to_string(&behaviour).expect("serialisable");
    write_atomic(&results::run_behaviour(out, name, k), json.as_bytes())?;
    let meta = RunMeta { seed: s, episodes, seconds };
    write_atomic(&results::run_meta(out, name, k), serde_json::to_string(&meta).expect("serialisable").as_bytes())?;
    // Written last: its presence marks the run as finished.
    write_atomic(&results::run_csv(out, name, k), record.to_csv().as_bytes())?;
    Ok(None)
}

/// Checks that `wanted` (of experiment text `new`) only adds runs or agents
/// to the directory `out`'s `found` (of its stored text `old`): the same
/// experiment, seed and episodes; no fewer runs; every agent found still
/// there with its episodes; and every setting the found agents were trained
/// with unchanged, read from the two files' TOML (the agent's own table, the
/// tables every agent shares, the `[[options]]` entries by name).
fn check_growth(out: &Path, found: &Manifest, wanted: &Manifest, old: &str, new: &str) -> Result<(), RunError> {
    let changed = |what: String| RunError::Changed { path: out.to_path_buf(), what };
    if wanted.runs < found.runs {
        return Err(changed(format!("it has {} runs, this run asks for {}", found.runs, wanted.runs)));
    }
    for (i, agent) in found.agents.iter().enumerate() {
        let Some(j) = wanted.agents.iter().position(|a| a == agent) else {
            return Err(changed(format!(
                "agent `{agent}` is in it, not in this run (agents {})",
                wanted.agents.join(",")
            )));
        };
        let (was, now) = (found.agent_episodes.get(i), wanted.agent_episodes.get(j));
        if was != now {
            let show = |e: Option<&usize>| e.map_or("none".into(), |e| e.to_string());
            return Err(changed(format!("agent `{agent}`: episodes was {}, now {}", show(was), show(now))));
        }
    }
    let parse = |text: &str, what: &str| {
        text.parse::<toml::Table>().map_err(|e| changed(format!("{what} does not parse: {}", e.message())))
    };
    let (old, new) = (parse(old, "its experiment.toml")?, parse(new, "this run's experiment")?);
    // What every agent shares; runs, episodes and seed are the manifest's
    // (the command line may override them), agents and options by name below.
    let own = ["runs", "episodes", "seed", "description", "agents", "options"];
    let keys: std::collections::BTreeSet<&String> =
        old.keys().chain(new.keys()).filter(|k| !own.contains(&k.as_str())).collect();
    for key in keys {
        if let Some((at, was, now)) = first_difference(key, old.get(key), new.get(key)) {
            return Err(changed(format!(
                "`{at}` was {was}, now {now}, a setting of every agent (agents {})",
                found.agents.join(",")
            )));
        }
    }
    let named = |t: &toml::Table, list: &str| -> Vec<(String, toml::Value)> {
        let Some(toml::Value::Array(items)) = t.get(list) else { return vec![] };
        items
            .iter()
            .map(|v| (v.get("name").and_then(|n| n.as_str()).unwrap_or_default().to_string(), v.clone()))
            .collect()
    };
    let find =
        |items: &[(String, toml::Value)], name: &str| items.iter().find(|(n, _)| n == name).map(|(_, v)| v.clone());
    let (old_options, new_options) = (named(&old, "options"), named(&new, "options"));
    for (name, value) in &old_options {
        if let Some((at, was, now)) =
            first_difference(&format!("options.{name}"), Some(value), find(&new_options, name).as_ref())
        {
            return Err(changed(format!("`{at}` was {was}, now {now}, options agents may be trained with")));
        }
    }
    let (old_agents, new_agents) = (named(&old, "agents"), named(&new, "agents"));
    for agent in &found.agents {
        let was = find(&old_agents, agent);
        if let Some((at, was, now)) = first_difference("", was.as_ref(), find(&new_agents, agent).as_ref()) {
            let at = if at.is_empty() { "its table".to_string() } else { format!("`{}`", &at[1..]) };
            return Err(changed(format!("agent `{agent}`: {at} was {was}, now {now}")));
        }
    }
    // What the files do not show: the command line's --episodes and --seed,
    // and the task's optimum.
    let fixed = |m: &Manifest| (m.experiment.clone(), m.episodes, m.seed, m.optimum);
    if fixed(found) != fixed(wanted) {
        let describe = |m: &Manifest| {
            format!(
                "experiment {}, {} runs, {} episodes, seed {}, agents {}",
                m.experiment,
                m.runs,
                m.episodes,
                m.seed,
                m.agents.join(",")
            )
        };
        return Err(RunError::Mismatch { path: out.to_path_buf(), found: describe(found), wanted: describe(wanted) });
    }
    Ok(())
}

/// The first key under `at` where `a` and `b` differ (dotted), with both
/// values as TOML (`absent` where a side has none); tables are compared key
/// by key, in order.
fn first_difference(at: &str, a: Option<&toml::Value>, b: Option<&toml::Value>) -> Option<(String, String, String)> {
    if let (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) = (a, b) {
        let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
        return keys.into_iter().find_map(|k| first_difference(&format!("{at}.{k}"), x.get(k), y.get(k)));
    }
    if a == b {
        return None;
    }
    let show = |v: Option<&toml::Value>| v.map_or("absent".to_string(), |v| v.to_string());
    Some((at.to_string(), show(a), show(b)))
}

/// Creates `out` for `manifest`, or checks that it may be resumed.
fn prepare(out: &Path, manifest: &Manifest, exp: &Experiment, resume: bool) -> Result<(), RunError> {
    let path = out.join("manifest.json");
    // Another worker may be creating the directory at the same moment: its
    // manifest is written before any run, so `runs/` without a manifest,
    // looked at twice, is not ours to use.
    if !path.exists() && out.join("runs").exists() && !path.exists() {
        return Err(RunError::Exists(out.to_path_buf()));
    }
    if path.exists() {
        if !resume {
            return Err(RunError::Exists(out.to_path_buf()));
        }
        let text = std::fs::read_to_string(&path).map_err(|source| results::IoError {
            path: path.clone(),
            what: "could not read",
            source,
        })?;
        let found: Manifest =
            serde_json::from_str(&text).map_err(|source| results::ResultsError::Json { path: path.clone(), source })?;
        let stored = out.join("experiment.toml");
        let old = std::fs::read_to_string(&stored).map_err(|source| results::IoError {
            path: stored.clone(),
            what: "could not read",
            source,
        })?;
        check_growth(out, &found, manifest, &old, &exp.text)?;
        if found == *manifest {
            return Ok(());
        }
        // More runs or agents: the directory's experiment and manifest are
        // now this run's (the experiment file first: a manifest never names
        // an agent the stored file lacks).
        write_atomic(&stored, exp.text.as_bytes())?;
        write_atomic(&path, serde_json::to_string_pretty(manifest).expect("serialisable").as_bytes())?;
        return Ok(());
    }
    write_atomic(&out.join("experiment.toml"), exp.text.as_bytes())?;
    write_atomic(&path, serde_json::to_string_pretty(manifest).expect("serialisable").as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_depend_on_agent_and_run_only() {
        assert_eq!(run_seed(1, "ooi-14", 3), run_seed(1, "ooi-14", 3));
        assert_ne!(run_seed(1, "ooi-14", 3), run_seed(1, "ooi-14", 4));
        assert_ne!(run_seed(1, "ooi-14", 3), run_seed(1, "ooi-8", 3));
        assert_ne!(run_seed(1, "ooi-14", 3), run_seed(2, "ooi-14", 3));
    }
}
