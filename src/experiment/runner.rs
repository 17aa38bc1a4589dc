//! Runs × agents on a thread pool, each run owning its RNG.

use super::results::{self, write_atomic, Manifest, RunMeta, RunRecord, Summary, Weights};
use super::schema::Experiment;
use crate::{LearnError, Learner, Rng};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    /// Draw a progress bar on stderr.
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
    /// `--agents` named an agent the experiment does not have.
    #[error("unknown agent `{0}`; the experiment has: {1}")]
    UnknownAgent(String, String),
    /// A bad command-line value.
    #[error("{0}")]
    Invalid(String),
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
    /// Results could not be read back or aggregated.
    #[error("{0}")]
    Results(String),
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

/// The learner of run seed `seed` of agent `agent` and the RNG the run goes
/// on with: the one place an agent's learner is built, so that training
/// ([`train_run`]), replays (`ooi render`), `ooi explain` and `ooi bench`
/// cannot drift apart.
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

/// Trains one run: `episodes` episodes of a fresh learner.
pub fn train_run(
    exp: &Experiment,
    agent: usize,
    episodes: usize,
    seed: u64,
    progress: &ProgressBar,
) -> Result<(RunRecord, f64, Learner), LearnError> {
    crate::nn::flush_subnormals();
    let start = Instant::now();
    let mut env = exp.task.environment();
    let (mut learner, mut rng) = new_learner(exp, agent, env.as_ref(), seed);
    let mut record = RunRecord { returns: Vec::with_capacity(episodes), lengths: Vec::with_capacity(episodes) };
    const TICK: usize = 256;
    for e in 0..episodes {
        let ep = learner.run_episode(env.as_mut(), &mut rng)?;
        if !ep.ret.is_finite() {
            return Err(LearnError::NonFinite { episode: e, what: "the episode's return" });
        }
        record.returns.push(ep.ret);
        record.lengths.push(ep.length as u32);
        if (e + 1) % TICK == 0 {
            progress.inc(TICK as u64);
        }
    }
    progress.inc((episodes % TICK) as u64);
    Ok((record, start.elapsed().as_secs_f64(), learner))
}

/// Runs `exp` as `options` say, writes every result, and returns the summary.
pub fn run(exp: &Experiment, options: &RunOptions) -> Result<Summary, RunError> {
    let runs = options.runs.unwrap_or(exp.runs);
    let episodes = options.episodes.unwrap_or(exp.episodes);
    let seed = options.seed.unwrap_or(exp.seed);
    if runs == 0 || episodes == 0 {
        return Err(RunError::Invalid("--runs and --episodes must be at least 1".into()));
    }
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

    let jobs: Vec<(usize, usize)> = chosen
        .iter()
        .flat_map(|&a| (0..runs).map(move |k| (a, k)))
        .filter(|&(a, k)| !results::run_csv(out, &all[a], k).exists())
        .collect();
    let total: usize = jobs.iter().map(|&(a, _)| episodes_of(a)).sum();
    let bar = if options.progress { ProgressBar::new(total as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} episodes  {per_sec}  ETA {eta}  {msg}",
        )
        .expect("valid template"),
    );
    bar.set_message(format!("{} runs to do", jobs.len()));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(options.jobs)
        .build()
        .map_err(|e| RunError::Invalid(format!("could not start {} threads: {e}", options.jobs)))?;
    let outcome: Result<(), RunError> = pool.install(|| {
        jobs.par_iter().try_for_each(|&(a, k)| {
            let name = &all[a];
            let s = run_seed(seed, name, k);
            let episodes = episodes_of(a);
            let (record, seconds, learner) = train_run(exp, a, episodes, s, &bar)
                .map_err(|source| RunError::Learn { agent: name.clone(), run: k, source })?;
            let (inputs, hidden, outputs) = learner.actor_shape();
            let weights = Weights {
                format: results::WEIGHTS_FORMAT.into(),
                agent: name.clone(),
                run: k,
                network: exp.agents[a].learner.network,
                inputs,
                hidden,
                outputs,
                actor: learner.actor_params().to_vec(),
                critic: learner.critic_params().to_vec(),
            };
            let json = serde_json::to_string(&weights).expect("serialisable");
            write_atomic(&results::run_weights(out, name, k), json.as_bytes())?;
            // What the trained policy does, for `ooi explain` by any reader.
            let behaviour = crate::explain::Behaviour::record(&learner, exp.task.environment().as_mut(), s)
                .map_err(|source| RunError::Learn { agent: name.clone(), run: k, source })?;
            let json = serde_json::to_string(&behaviour).expect("serialisable");
            write_atomic(&results::run_behaviour(out, name, k), json.as_bytes())?;
            let meta = RunMeta { seed: s, episodes, seconds };
            write_atomic(
                &results::run_meta(out, name, k),
                serde_json::to_string(&meta).expect("serialisable").as_bytes(),
            )?;
            // Written last: its presence marks the run as finished.
            write_atomic(&results::run_csv(out, name, k), record.to_csv().as_bytes())?;
            Ok(())
        })
    });
    bar.finish_and_clear();
    outcome?;
    let loaded = results::load(out).map_err(RunError::Results)?;
    loaded.write_all(out).map_err(RunError::Results)
}

/// Creates `out` for `manifest`, or checks that it may be resumed.
fn prepare(out: &Path, manifest: &Manifest, exp: &Experiment, resume: bool) -> Result<(), RunError> {
    let path = out.join("manifest.json");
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
            serde_json::from_str(&text).map_err(|e| RunError::Results(format!("{}: {e}", path.display())))?;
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
        if found != *manifest {
            return Err(RunError::Mismatch {
                path: out.to_path_buf(),
                found: describe(&found),
                wanted: describe(manifest),
            });
        }
        return Ok(());
    }
    if out.join("runs").exists() {
        return Err(RunError::Exists(out.to_path_buf()));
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
