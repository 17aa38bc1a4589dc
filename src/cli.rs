//! The `ooi` command line, as a library function: the `ooi` binary is
//! [`main`], and a user's own binary calls [`main_with`] with its own
//! environment kinds beside the built-in ones, to get `run`, `plot`,
//! `explain` and the rest over its own tasks:
//!
//! ```no_run
//! fn main() -> std::process::ExitCode {
//!     let kinds = ooi::TaskKinds::built_in(); // .with("my-kind", |params| …)
//!     ooi::cli::main_with(kinds)
//! }
//! ```
//!
//! A thin shell: every command is a library call, errors are one line on
//! stderr and exit status 2. `ooi run` exits 3 when a run stopped on a
//! non-finite value (the other runs finished and were written).

use crate as ooi;
use crate::experiment::{self, results, schema::BUILT_IN, Experiment, RunOptions};
use crate::TaskKinds;
use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `println!` to standard output that returns a write error instead of
/// panicking on it (see [`stdout_error`]).
macro_rules! outln {
    ($($arg:tt)*) => {
        out!("{}\n", format_args!($($arg)*))
    };
}

/// `print!` as [`outln!`], without the newline.
macro_rules! out {
    ($($arg:tt)*) => {
        std::io::Write::write_fmt(&mut std::io::stdout().lock(), format_args!($($arg)*)).map_err(stdout_error)?
    };
}

/// Standard output's reader went away (`ooi list | head`): what it read
/// was right, and nobody is left to tell.
#[derive(Debug)]
struct StdoutClosed;

impl std::fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("standard output closed")
    }
}

impl std::error::Error for StdoutClosed {}

/// A write to standard output failed: [`StdoutClosed`] for a broken pipe,
/// which ends the command quietly; any other error (a full disk behind a
/// redirection) is reported as one.
fn stdout_error(e: std::io::Error) -> anyhow::Error {
    match e.kind() {
        std::io::ErrorKind::BrokenPipe => StdoutClosed.into(),
        _ => anyhow::Error::new(e).context("writing to standard output"),
    }
}

/// Options with Option-Observation Initiation Sets (Steckelmacher et al.,
/// AAAI 2018): train the paper's agents and reproduce its experiments.
///
/// Start with `ooi run treemaze`: 20 runs of each TreeMaze agent, then the
/// plot in results/treemaze/plot.png. `ooi list` shows every experiment.
#[derive(Parser)]
#[command(version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Train every agent of an experiment and write results and plots.
    ///
    /// Each (agent, run) pair trains on its own thread with a seed derived
    /// from the experiment seed, the agent's name and the run index, so the
    /// results are the same whatever --jobs is. Finished runs are saved as
    /// they end; an interrupted experiment continues with --resume.
    ///
    /// Writes to the results directory: runs/<agent>/run-<k>.csv (episode,
    /// return, length), curves.csv (agent, episode, mean, std, sem),
    /// summary.json, plot.svg and plot.png.
    Run {
        /// A built-in experiment (see `ooi list`) or the path of a TOML file.
        experiment: String,
        /// Runs per agent [default: the file's; the paper's 20].
        #[arg(long)]
        runs: Option<usize>,
        /// Episodes per run [default: the file's; the paper's counts].
        #[arg(long)]
        episodes: Option<usize>,
        /// Experiment seed [default: the file's].
        #[arg(long)]
        seed: Option<u64>,
        /// Threads; 0 uses every core.
        #[arg(long, short, default_value_t = 0)]
        jobs: usize,
        /// Results directory [default: results/<experiment name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only these agents, comma-separated.
        #[arg(long, value_delimiter = ',')]
        agents: Option<Vec<String>>,
        /// Continue the experiment already in the results directory,
        /// skipping its finished runs.
        #[arg(long)]
        resume: bool,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
        /// Train only shard K of N of the (agent, run) pairs (1-based, e.g.
        /// 2/4), or `slurm`: the task of this Slurm array job
        /// (SLURM_ARRAY_TASK_ID of SLURM_ARRAY_TASK_COUNT, or of MIN..MAX).
        /// The results directory then holds this shard's runs; `ooi merge`
        /// joins shards.
        #[arg(long)]
        shard: Option<String>,
        /// Seconds after which another worker's claim on a run is taken
        /// over, whatever its host (a claim of a process gone from this host
        /// is taken over at once).
        #[arg(long, default_value_t = 48 * 3600)]
        stale_after: u64,
    },
    /// Join results directories of one experiment (shards of `ooi run
    /// --shard`) into one, and write curves.csv, summary.json and the plots
    /// over all runs.
    ///
    /// Every directory must hold the same experiment.toml and manifest.json,
    /// and together every run; a run in several directories must be
    /// byte-identical there. Otherwise exits 2, naming the missing or
    /// conflicting runs.
    Merge {
        /// Results directories written by `ooi run`.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged directory.
        #[arg(long)]
        out: PathBuf,
    },
    /// Reproduce the paper: every experiment at its published settings, then
    /// a report against the published levels.
    ///
    /// Runs treemaze, object-gathering, duplicated-input, abab and khepera
    /// (20 runs each by default) into <out>/<experiment>, then writes
    /// <out>/report.md and <out>/report.html (self-contained, plots
    /// embedded): for every agent its level, the published level, their
    /// difference in standard errors over runs, whether it is within the
    /// published tolerance, and the run time. `--runs 2` is a quick check of
    /// a few minutes' worth per experiment; the published levels are read at
    /// 20 runs.
    Reproduce {
        /// Runs per agent [default: the files' 20].
        #[arg(long)]
        runs: Option<usize>,
        /// Episodes per run, instead of the published counts: a smoke test
        /// only (the levels are then not comparable).
        #[arg(long)]
        episodes: Option<usize>,
        /// Only these experiments, comma-separated [default: all five].
        #[arg(long, value_delimiter = ',')]
        experiments: Option<Vec<String>>,
        /// Threads; 0 uses every core.
        #[arg(long, short, default_value_t = 0)]
        jobs: usize,
        /// Where the results directories and the report go.
        #[arg(long, default_value = "results/reproduce")]
        out: PathBuf,
        /// Continue an interrupted reproduction, keeping finished runs.
        #[arg(long)]
        resume: bool,
        /// No progress bars.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Redraw curves.csv, summary.json and the plots of a results directory.
    Plot {
        /// A directory written by `ooi run`.
        results: PathBuf,
    },
    /// List the built-in experiments, their agents and option sets.
    List,
    /// Finite state controllers: `ooi fsc reduce <fsc.toml>` prints the
    /// option set with OOIs of the paper's Theorem 1 reduction.
    Fsc {
        #[command(subcommand)]
        command: FscCommand,
    },
    /// Exact expected discounted return on an explicit POMDP, of an FSC and
    /// of its Theorem 1 reduction (`--fsc`: two lines, `fsc:` and
    /// `reduction:`), or of a trained memoryless agent (`--agent`: two
    /// lines, `exact:` and `monte-carlo: <mean> ± <standard error> (<n>
    /// episodes)`, which must agree).
    ///
    /// How each value was solved goes to stderr under its own label, so
    /// that `exact:`, `fsc:` and `reduction:` each begin one line only:
    /// `solver: dense LU on 380 unknowns, 1520 entries, residual 2.2e-16`
    /// (with `--agent`), `solver (fsc): …` and `solver (reduction): …`
    /// (with `--fsc`). Until issue 34 these lines began `exact:`, `fsc:` and
    /// `reduction:`.
    ///
    /// A trained agent's top level and options are read from its weights
    /// and run as the Markov chain over (state, observation, running
    /// option); the Monte-Carlo line replays its frozen policy at the same
    /// discount. Example: `ooi evaluate --pomdp tiger --agent results/tiger
    /// --agent-name random-oois`.
    ///
    /// An agent with no exact value (an LSTM's memory, continuous actions)
    /// is refused with the reason; `--monte-carlo` values it, or any agent,
    /// by the replayed episodes alone: one line, `monte-carlo: …`
    /// (`--greedy`: of its most probable choices).
    #[command(group(clap::ArgGroup::new("what").required(true).args(["fsc", "agent"])))]
    Evaluate {
        /// A `.pomdp` file, or a shipped one: tiger, load-unload, abab.
        #[arg(long)]
        pomdp: String,
        /// An FSC file (TOML: nodes, action, initial, successor).
        #[arg(long)]
        fsc: Option<String>,
        /// A results directory written by `ooi run` on a `.pomdp` experiment.
        #[arg(long, requires = "agent_name")]
        agent: Option<PathBuf>,
        /// The agent of that directory to value.
        #[arg(long)]
        agent_name: Option<String>,
        /// Which run of the agent.
        #[arg(long, default_value_t = 0)]
        run: usize,
        /// Episodes of the Monte-Carlo check.
        #[arg(long, default_value_t = 20_000)]
        episodes: usize,
        /// Seed of the Monte-Carlo check.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// With --agent: value by the Monte-Carlo check alone, for agents
        /// that have no exact value (an LSTM's memory, continuous actions).
        #[arg(long, requires = "agent")]
        monte_carlo: bool,
        /// With --monte-carlo: replay the policy's most probable choice at
        /// every decision instead of sampling it (the greedy policy).
        #[arg(long, requires = "monte_carlo")]
        greedy: bool,
        /// How to solve the chain: auto (dense LU up to 2,000 unknowns, value
        /// iteration above), dense or iterative.
        #[arg(long, default_value = "auto", value_parser = ["auto", "dense", "iterative"])]
        solver: String,
    },
    /// Bounds on the optimal value of an explicit POMDP: QMDP, the fast
    /// informed bound and the sawtooth bound above, Perseus and a search
    /// below, within --seconds.
    ///
    /// From the start distribution: upper bounds by QMDP and the fast
    /// informed bound, a lower bound by Perseus (point-based value iteration
    /// over beliefs reached from the start, given a quarter of the time),
    /// then HSVI's search (Smith & Simmons): trials from the start along the
    /// beliefs where the bounds disagree most, backing up the sawtooth upper
    /// bound (points over the belief simplex, started from the fast informed
    /// bound) and the lower bound's α-vectors, until the gap is at most
    /// --gap or --seconds have passed. Prints `upper: <value> (qmdp)`,
    /// `upper: <value> (fib)`, `upper: <value> (sawtooth, <n> points)` and
    /// `lower: <value> (perseus, <beliefs> beliefs, <iterations> iterations,
    /// then <k> search backups)`, then the same four after the first
    /// observation (`upper-x0:`, `lower-x0:`), the value to hold an `ooi`
    /// agent against, since its episodes begin with an observation, and
    /// last `gap: <value>` (the least upper bound at the start minus the
    /// lower). Progress goes to stderr when it is a terminal. Discounted as
    /// the file's `discount` says, unless `--gamma`; with --horizon there is
    /// no sawtooth line and the gap is FIB's. Example: `ooi bounds --pomdp
    /// tiger` (19.37, the published optimum, to 0.001 in under a second).
    Bounds {
        /// A `.pomdp` file, or a shipped one: tiger, load-unload, abab.
        #[arg(long)]
        pomdp: String,
        /// A finite horizon: that many steps (γ may then be 1).
        #[arg(long)]
        horizon: Option<usize>,
        /// A discount instead of the file's.
        #[arg(long)]
        gamma: Option<f64>,
        /// Beliefs of the lower bound's set.
        #[arg(long, default_value_t = 1000)]
        beliefs: usize,
        /// Most stages of the lower bound's value iteration.
        #[arg(long, default_value_t = 2000)]
        iterations: usize,
        /// Seed of the belief exploration.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Wall time for all the bounds, in seconds: the search stops there
        /// (the bounds stay bounds, the gap wider).
        #[arg(long, default_value_t = ooi::bounds::DEFAULT_SECONDS)]
        seconds: f64,
        /// Stop when upper − lower at the start (and after the first
        /// observation) is at most this.
        #[arg(long, default_value_t = 1e-3)]
        gap: f64,
        /// The most states a problem may have: larger ones are refused (one
        /// backup of the search grows with |S|·|A|·|Ω| and the points kept).
        #[arg(long, default_value_t = ooi::bounds::MAX_STATES)]
        max_states: usize,
    },
    /// A K-node finite state controller found from an explicit POMDP, and
    /// its Theorem 1 options with OOIs as an experiment file.
    ///
    /// The method: first the point-based policy's graph (Perseus's
    /// α-vectors; the K most visited beliefs of their greedy policy are the
    /// nodes, each acting greedily and moving to the node nearest its
    /// successor belief; a node's belief swapped for another while the exact
    /// value gains), then restarts of gradient ascent on the controller's
    /// exact value (the linear system `ooi evaluate --fsc` solves,
    /// differentiated through one more solve) from random logits, each
    /// rounded to a deterministic controller; every controller is improved
    /// one entry at a time (an action, a successor node), each candidate
    /// valued exactly, until --seconds; the best is kept. Why: it needs only
    /// the exact evaluation, the printed value is exact, and a deterministic
    /// controller is what options with OOIs in an experiment file express;
    /// gradient ascent alone stalls (on Tiger at "listen forever"), the
    /// point-based graph starts it near the optimum. Prints `value: <v>`
    /// (the controller's exact value, as `ooi evaluate --fsc` computes it:
    /// episodes begin with an observation) and writes
    /// DIR/controller.fsc.toml and DIR/experiment.toml: one one-step option
    /// per pair of nodes and per start node, and two agents, `ooi` (the
    /// reduction's OOIs, top level learned) and `controller` (the OOIs also
    /// filtered by observation, so that it follows the controller). `ooi run
    /// DIR/experiment.toml` trains them. Example: `ooi solve --pomdp tiger
    /// --nodes 5 --out tiger-5` (21.44, the optimum after the first
    /// observation; no deterministic 4-node controller of Tiger beats −14.82).
    Solve {
        /// A `.pomdp` file, or a shipped one: tiger, load-unload, abab.
        #[arg(long)]
        pomdp: String,
        /// Nodes of the controller.
        #[arg(long)]
        nodes: usize,
        /// The directory to write (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// Wall time of the search, in seconds.
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        /// Seed of the random starts.
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Show what a trained agent does: the top level's choice in each
    /// observation after each previous option, and each option's action and
    /// termination in each observation (discrete environments); for an agent
    /// over parametric options, each one's learned argument θ by
    /// observation.
    Explain {
        /// A directory written by `ooi run`.
        results: PathBuf,
        /// The agent to explain.
        #[arg(long)]
        agent: String,
        /// Which run.
        #[arg(long, default_value_t = 0)]
        run: usize,
        /// Write the option graph instead of the tables: nodes are the
        /// options (and ∅, the start), an edge ω → ω′ lists the observations
        /// where the top level starts ω′ after ω with their probability.
        /// `.dot` (Graphviz), `.svg` or `.png` (laid out and drawn by ooi).
        #[arg(long)]
        graph: Option<PathBuf>,
        /// Edge observations under this probability are left out (and the
        /// edges left empty counted in the DOT's header).
        #[arg(long, default_value_t = ooi::explain::graph::MIN_PROB)]
        min_prob: f64,
    },
    /// Draw one Khepera episode from above: the arena, the robot's path
    /// coloured by option, and every +2 and −2 (SVG and PNG; `--gif` also
    /// animates it).
    ///
    /// The episode is replayed: run K of the agent is trained again from its
    /// seed up to episode N, which is drawn; with a results directory, its
    /// return is checked against the run's CSV. Example:
    /// `ooi render results/khepera --agent ooi --episode 19999`.
    Render {
        /// A results directory written by `ooi run`, or a khepera experiment
        /// (built-in name or TOML file).
        source: String,
        /// The agent.
        #[arg(long)]
        agent: String,
        /// Which run.
        #[arg(long, default_value_t = 0)]
        run: usize,
        /// Which episode of the run, counted from 0.
        #[arg(long)]
        episode: usize,
        /// Also write an animated GIF of the episode.
        #[arg(long)]
        gif: bool,
        /// Output path without extension [default:
        /// <results>/render-<agent>-run<K>-episode<N>, or the same name in
        /// the current directory].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Measure training speed (episodes per second per thread).
    ///
    /// Trains the `ooi` agent of TreeMaze (`ooi-14`), object gathering,
    /// DuplicatedInput and Khepera, then each one's LSTM (`lstm-14`,
    /// `lstm`), then TreeMaze's `ooi-14` and `ppo-ooi-14` of
    /// experiments/ppo/treemaze-ppo.toml (the paper's learner against PPO, in
    /// the same run), Dial's `ooi` (parametric options under CACLA, over
    /// continuous actions) and khepera-continuous's `ooi` (the wheel-speed
    /// robot, a tenth of the episodes: against Khepera's line, the cost of
    /// continuous actions), from scratch on one thread, then on every thread
    /// at once (one run per thread), and prints episodes (and primitive
    /// steps) per second per thread. To compare two builds on the same machine, use
    /// `scripts/bench-compare.sh OLD NEW`, which alternates them.
    Bench {
        /// Episodes per measured run.
        #[arg(long, default_value_t = 20000)]
        episodes: usize,
    },
}

#[derive(Subcommand)]
enum FscCommand {
    /// Print the options, their OOIs and the top level μ that represent the FSC.
    Reduce {
        /// An FSC file (TOML: nodes, action, initial, successor).
        fsc: String,
    },
}

/// The `ooi` command over the built-in environments.
pub fn main() -> ExitCode {
    main_with(TaskKinds::built_in())
}

/// The `ooi` command over the environment kinds `kinds`: experiment files
/// may name any of them in `[environment] kind`.
pub fn main_with(kinds: TaskKinds) -> ExitCode {
    match real_main(&kinds) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.is::<StdoutClosed>() => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", one_line(&e));
            match e.downcast_ref::<experiment::RunError>() {
                Some(experiment::RunError::Failed(_)) => ExitCode::from(DIVERGED),
                _ => ExitCode::from(2),
            }
        }
    }
}

/// The exit status of `ooi run` when a run stopped on a non-finite value.
pub const DIVERGED: u8 = 3;

/// The error and its causes on one line, each cause once: an error whose
/// message already holds its cause's (an I/O error naming the path and the
/// OS error) does not repeat it.
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line.replace('\n', " ")
}

/// What `ooi run` says once of a user's file: its learner and the settings
/// that differ from the defaults, with the agents that differ from it.
fn learner_line(exp: &Experiment) -> String {
    let mut line = format!("learner: {}", exp.learner.describe());
    let others: Vec<String> = exp
        .agents
        .iter()
        .filter(|a| a.learner != exp.learner)
        .map(|a| format!("{}: {}", a.name, a.learner.describe()))
        .collect();
    if !others.is_empty() {
        line.push_str(&format!("; agents {}", others.join("; ")));
    }
    line
}

/// What `ooi run` prints after the runs: the summary, where it went, what
/// this worker did; runs that failed make it an error.
fn print_run(report: experiment::Report, shard: Option<experiment::Shard>, out: &std::path::Path) -> Result<()> {
    print_summary(&report.summary)?;
    outln!("results in {}: summary.json, curves.csv, plot.png, plot.svg", out.display());
    let of = match shard {
        Some(s) => format!("{} runs of shard {s}", report.runs),
        None => format!("{} runs", report.runs),
    };
    outln!(
        "trained {}, found finished {}, left to other workers {} (of {of})",
        report.trained,
        report.found,
        report.left
    );
    // Every failed run of the directory, this worker's or not.
    if !report.summary.failed.is_empty() {
        return Err(experiment::RunError::Failed(report.summary.failed).into());
    }
    Ok(())
}

/// `ooi plot`: the records and plots of a results directory, drawn again.
fn plot(dir: &std::path::Path) -> Result<()> {
    let loaded = results::Loaded::read(dir).map_err(anyhow::Error::msg)?;
    if loaded.runs.iter().all(|r| r.is_empty()) {
        bail!("{}: no finished run to plot yet", dir.display());
    }
    let summary = loaded.write(dir).map_err(anyhow::Error::msg)?;
    experiment::plot::write(&loaded, dir).map_err(anyhow::Error::msg)?;
    print_summary(&summary)?;
    outln!("wrote {}", dir.join("plot.png").display());
    Ok(())
}

/// `ooi list`: the built-in experiments and the environment kinds.
fn list(kinds: &TaskKinds) -> Result<()> {
    for (name, _) in BUILT_IN {
        let e = Experiment::load(name)?;
        outln!("{name}: {}", e.description);
        outln!("  {} runs × {} episodes, seed {}", e.runs, e.episodes, e.seed);
        let agents: Vec<&str> = e.agents.iter().map(|a| a.name.as_str()).collect();
        outln!("  agents: {}", agents.join(", "));
        let mut sets = e.task.option_set_names();
        sets.extend(e.task.continuous_option_set_names().into_iter().map(|s| format!("{s} (continuous)")));
        outln!("  option sets: {}", sets.join(", "));
    }
    outln!("environment kinds for experiment files: {}", kinds.names().join(", "));
    Ok(())
}

/// What `ooi evaluate` values.
enum Valued<'a> {
    Fsc(&'a str),
    Agent { dir: &'a Path, name: &'a str, run: usize, episodes: usize, seed: u64, exact: bool, greedy: bool },
}

/// `ooi evaluate`: an FSC's exact value and its Theorem 1 reduction's, or a
/// trained agent's exact value and its Monte-Carlo check.
fn evaluate(pomdp: &str, what: Valued, solver: &str, kinds: &TaskKinds) -> Result<()> {
    use ooi::evaluate::Solver;
    let model = ooi::pomdp::load(pomdp).map_err(anyhow::Error::msg)?;
    let solver = match solver {
        "dense" => Solver::DenseLu,
        "iterative" => Solver::ValueIteration,
        _ => Solver::Auto,
    };
    let fsc = match what {
        Valued::Fsc(fsc) => fsc,
        Valued::Agent { dir, name, run, episodes, seed, exact, greedy } => {
            return evaluate_agent(model, pomdp, (dir, name, run, exact, greedy), episodes, seed, solver, kinds)
        }
    };
    let controller = ooi::fsc::Fsc::load(fsc).map_err(anyhow::Error::msg)?;
    let v = ooi::evaluate::evaluate_fsc(&model, &controller, solver)
        .map_err(|e| anyhow::anyhow!("{fsc} on {pomdp}: {e}"))?;
    let r = ooi::evaluate::evaluate_options(&model, &controller.reduce(), solver).map_err(anyhow::Error::msg)?;
    outln!("fsc: {}", v.value);
    outln!("reduction: {}", r.value);
    // The method and residual on stderr, under their own label: stdout
    // stays two values, and no prefix names two things.
    eprintln!("solver (fsc): {v}");
    eprintln!("solver (reduction): {r}");
    Ok(())
}

/// `ooi evaluate --agent`: the exact value of run `run` of a trained agent
/// on `model` (unless `exact` is false), and the mean of its replayed
/// returns.
fn evaluate_agent(
    model: ooi::pomdp::Pomdp,
    pomdp: &str,
    (dir, name, run, exact, greedy): (&Path, &str, usize, bool, bool),
    episodes: usize,
    seed: u64,
    solver: ooi::evaluate::Solver,
    kinds: &TaskKinds,
) -> Result<()> {
    let mut trained = ooi::explain::Trained::load(dir, name, run, kinds)?;
    let kind = trained.env.name();
    if kind != "pomdp" {
        anyhow::bail!(
            "{}: agent `{name}` was trained on the `{kind}` environment, not on a `.pomdp` file: exact values need \
             an explicit POMDP",
            dir.display()
        );
    }
    let (na, no) = (trained.env.n_actions(), trained.env.n_observations().unwrap_or(0));
    if (model.actions.len(), model.observations.len()) != (na, no) {
        anyhow::bail!(
            "{pomdp} has {} actions and {} observations; agent `{name}` was trained on {na} and {no}",
            model.actions.len(),
            model.observations.len()
        );
    }
    let exact = if exact {
        let decisions = match trained.decisions() {
            Err(e @ ooi::explain::ExplainError::NotMemoryless { .. }) => {
                anyhow::bail!("{e}; give --monte-carlo to value it by replayed episodes alone")
            }
            other => other?,
        };
        let exact = ooi::evaluate::evaluate_decisions(&model, &decisions, solver)
            .map_err(|e| anyhow::anyhow!("agent `{name}` on {pomdp}: {e}"))?;
        Some(exact)
    } else {
        None
    };
    if episodes == 0 {
        anyhow::bail!("--episodes: the Monte-Carlo check needs at least 1 episode");
    }
    let (mean, se) = trained.monte_carlo(std::sync::Arc::new(model), episodes, seed, greedy)?;
    if let Some(exact) = &exact {
        outln!("exact: {}", exact.value);
    }
    outln!("monte-carlo: {mean} ± {se} ({episodes} episodes)");
    if let Some(exact) = exact {
        eprintln!("solver: {exact}");
    }
    Ok(())
}

/// `ooi explain --graph`: the option graph as DOT, SVG or PNG.
fn explain_graph(dir: &Path, agent: &str, run: usize, out: &Path, min_prob: f64, kinds: &TaskKinds) -> Result<()> {
    let ext = out.extension().and_then(|e| e.to_str()).unwrap_or_default().to_ascii_lowercase();
    if !matches!(ext.as_str(), "dot" | "svg" | "png") {
        anyhow::bail!("--graph {}: the file must end in .dot, .svg or .png", out.display());
    }
    if !(0.0..=1.0).contains(&min_prob) {
        anyhow::bail!("--min-prob {min_prob}: a probability in [0, 1]");
    }
    let graph = ooi::explain::Trained::load(dir, agent, run, kinds)?.graph(min_prob)?;
    match ext.as_str() {
        "dot" => std::fs::write(out, graph.dot()).map_err(|e| anyhow::anyhow!("{}: {e}", out.display()))?,
        other => ooi::explain::draw::draw(&graph, out, other == "png")?,
    }
    outln!(
        "wrote {} ({} options, {} edges, {} under --min-prob {min_prob} left out; probabilities from the {})",
        out.display(),
        graph.nodes.len() - 1,
        graph.edges.len(),
        graph.dropped,
        graph.source
    );
    Ok(())
}

/// `ooi bounds`: QMDP, FIB, Perseus and the sawtooth search, at b₀ and
/// after the first observation, then the gap.
fn bounds(
    pomdp: &str,
    horizon: Option<usize>,
    gamma: Option<f64>,
    s: ooi::bounds::SearchSettings,
    max_states: usize,
) -> Result<()> {
    use ooi::bounds;
    use std::io::IsTerminal;
    if !(s.seconds.is_finite() && s.seconds > 0.0) {
        anyhow::bail!("--seconds {}: the time for the bounds must be a positive number of seconds", s.seconds);
    }
    if !(s.gap.is_finite() && s.gap >= 0.0) {
        anyhow::bail!("--gap {}: the target gap must be a number ≥ 0", s.gap);
    }
    if s.perseus.beliefs == 0 {
        anyhow::bail!("--beliefs: the lower bound needs at least 1 belief");
    }
    let model = ooi::pomdp::load(pomdp).map_err(anyhow::Error::msg)?;
    let ns = model.states.len();
    if ns > max_states {
        anyhow::bail!(
            "{pomdp}: {ns} states, over the limit of {max_states} for the bounds' search (each backup costs |S|·|A|·|Ω| \
             and more per point kept, so --seconds {} would leave a wide gap): give --max-states {ns} to allow it",
            s.seconds
        );
    }
    let h = bounds::Horizon { gamma: gamma.unwrap_or(model.discount), steps: horizon };
    let terminal = std::io::stderr().is_terminal();
    let mut shown = false;
    let mut progress = |p: &bounds::Progress| {
        if terminal {
            eprint!(
                "\r{:.1} s: lower {:.6}, upper {:.6}, gap {:.6}, {} points   ",
                p.seconds,
                p.lower,
                p.upper,
                p.upper - p.lower,
                p.points
            );
            shown = true;
        }
    };
    let sol = bounds::search(&model, h, &s, &mut progress).map_err(|e| anyhow::anyhow!("{pomdp}: {e}"))?;
    if shown {
        eprintln!();
    }
    let l = &sol.perseus;
    let how =
        format!("perseus, {} beliefs, {} iterations, then {} search backups", l.beliefs, l.iterations, sol.backups);
    let saw = |v: f64| format!("{v} (sawtooth, {} points)", sol.points);
    outln!("upper: {} (qmdp)", sol.qmdp.start);
    outln!("upper: {} (fib)", sol.fib.start);
    if let Some(u) = sol.upper {
        outln!("upper: {}", saw(u.start));
    }
    outln!("lower: {} ({how})", sol.lower.start);
    outln!("upper-x0: {} (qmdp)", sol.qmdp.first_observation);
    outln!("upper-x0: {} (fib)", sol.fib.first_observation);
    if let Some(u) = sol.upper {
        outln!("upper-x0: {}", saw(u.first_observation));
    }
    outln!("lower-x0: {} ({how})", sol.lower.first_observation);
    outln!("gap: {}", sol.gap());
    let why = match sol.stop {
        bounds::Stop::Gap => format!("the gap reached --gap {}", s.gap),
        bounds::Stop::Time => format!("--seconds {} ran out", s.seconds),
        bounds::Stop::FiniteHorizon => "a finite horizon has no search".to_string(),
    };
    eprintln!("{:.2} s, {} trials, {} α-vectors; stopped: {why}", sol.seconds, sol.trials, sol.vectors);
    Ok(())
}

/// `ooi solve`: a K-node controller, its value and its experiment file.
fn solve(pomdp: &str, nodes: usize, out: &Path, seconds: f64, seed: u64) -> Result<()> {
    if nodes == 0 {
        anyhow::bail!("--nodes 0: a controller needs at least 1 node");
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        anyhow::bail!("--seconds {seconds}: the time for the search must be a positive number of seconds");
    }
    let model = ooi::pomdp::load(pomdp).map_err(anyhow::Error::msg)?;
    let s = ooi::solve::SolveSettings { nodes, seconds, seed, ..Default::default() };
    let solved = ooi::solve::solve(&model, &s).map_err(|e| anyhow::anyhow!("{pomdp}: --nodes {nodes}: {e}"))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // A file by the path that works from anywhere; a shipped name as it is.
    let file = match std::fs::canonicalize(pomdp) {
        Ok(p) => p.to_string_lossy().into_owned(),
        Err(_) => pomdp.to_string(),
    };
    let stem = Path::new(pomdp).file_stem().map_or("pomdp".into(), |s| s.to_string_lossy().into_owned());
    let name = format!("{}-{nodes}-nodes", stem.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "-"));
    let fsc_text = toml::to_string(&solved.fsc).context("writing the controller as TOML")?;
    let fsc_path = out.join("controller.fsc.toml");
    std::fs::write(&fsc_path, fsc_text).with_context(|| format!("writing {}", fsc_path.display()))?;
    let exp_path = out.join("experiment.toml");
    let exp = ooi::solve::experiment_toml(&model, &solved.fsc, &file, &name);
    std::fs::write(&exp_path, exp).with_context(|| format!("writing {}", exp_path.display()))?;
    outln!("value: {}", solved.value);
    eprintln!("{} restarts; wrote {} and {}", solved.restarts, fsc_path.display(), exp_path.display());
    Ok(())
}

fn real_main(kinds: &TaskKinds) -> Result<()> {
    match Cli::parse().command {
        Command::Run { experiment, runs, episodes, seed, jobs, out, agents, resume, quiet, shard, stale_after } => {
            let shard = shard.as_deref().map(experiment::Shard::parse).transpose().map_err(anyhow::Error::msg)?;
            let exp = Experiment::load_with(&experiment, kinds)?;
            for w in &exp.warnings {
                eprintln!("warning: {w}");
            }
            let out = out.unwrap_or_else(|| PathBuf::from("results").join(&exp.name));
            let options = RunOptions { runs, episodes, seed, jobs, out: out.clone(), agents, resume, progress: !quiet };
            let workers = experiment::Workers { shard, stale_after: std::time::Duration::from_secs(stale_after) };
            let report = experiment::run_shared(&exp, &options, &workers)?;
            // Said once, after a run that went through (an error, or runs
            // that failed, stay the one line on stderr).
            if report.summary.failed.is_empty() && !BUILT_IN.iter().any(|(name, _)| *name == experiment) {
                eprintln!("{}", learner_line(&exp));
            }
            print_run(report, shard, &out)
        }
        Command::Merge { dirs, out } => {
            let summary = experiment::merge(&dirs, &out)?;
            print_summary(&summary)?;
            outln!("merged {} directories into {}", dirs.len(), out.display());
            Ok(())
        }
        Command::Plot { results: dir } => plot(&dir),
        Command::List => list(kinds),
        Command::Bench { episodes } => bench(episodes),
        Command::Reproduce { runs, episodes, experiments, jobs, out, resume, quiet } => {
            use ooi::experiment::report;
            let options = report::ReproduceOptions {
                runs,
                episodes,
                experiments,
                jobs,
                out: out.clone(),
                resume,
                progress: !quiet,
            };
            let parts = report::reproduce(&options)?;
            out!("{}", report::markdown(&parts).replace("](", &format!("]({}/", out.display())));
            outln!("wrote {} and {}", out.join("report.md").display(), out.join("report.html").display());
            Ok(())
        }
        Command::Fsc { command: FscCommand::Reduce { fsc } } => {
            let fsc = ooi::fsc::Fsc::load(&fsc).map_err(anyhow::Error::msg)?;
            out!("{}", fsc.reduce().describe(&|x| format!("observation {x}")));
            Ok(())
        }
        Command::Bounds { pomdp, horizon, gamma, beliefs, iterations, seed, seconds, gap, max_states } => {
            let perseus = ooi::bounds::PerseusSettings { beliefs, max_iterations: iterations, seed };
            let s = ooi::bounds::SearchSettings { seconds, gap, perseus, ..Default::default() };
            bounds(&pomdp, horizon, gamma, s, max_states)
        }
        Command::Solve { pomdp, nodes, out, seconds, seed } => solve(&pomdp, nodes, &out, seconds, seed),
        Command::Evaluate { pomdp, fsc, agent, agent_name, run, episodes, seed, solver, monte_carlo, greedy } => {
            let what = match (&fsc, &agent) {
                (Some(fsc), _) => Valued::Fsc(fsc),
                (None, Some(dir)) => {
                    let name = agent_name.as_deref().unwrap_or_default();
                    Valued::Agent { dir, name, run, episodes, seed, exact: !monte_carlo, greedy }
                }
                (None, None) => unreachable!("clap requires --fsc or --agent"),
            };
            evaluate(&pomdp, what, &solver, kinds)
        }
        Command::Render { source, agent, run, episode, gif, out } => render(&source, &agent, run, episode, gif, out),
        Command::Explain { results: dir, agent, run, graph: None, .. } => {
            out!("{}", ooi::explain::explain_with(&dir, &agent, run, kinds)?);
            Ok(())
        }
        Command::Explain { results: dir, agent, run, graph: Some(out), min_prob } => {
            explain_graph(&dir, &agent, run, &out, min_prob, kinds)
        }
    }
}

fn render(source: &str, agent: &str, run: usize, episode: usize, gif: bool, out: Option<PathBuf>) -> Result<()> {
    use ooi::experiment::render;
    // Replaying trains every episode before it: bounded as a run is.
    if episode >= experiment::MAX_EPISODES {
        bail!("--episode must be below {} (a run's most episodes), found {episode}", experiment::MAX_EPISODES);
    }
    let src = render::Source::open(source).map_err(anyhow::Error::msg)?;
    let name = format!("render-{agent}-run{run}-episode{episode}");
    let prefix = out.unwrap_or_else(|| src.results.as_ref().map_or_else(|| PathBuf::from(&name), |d| d.join(&name)));
    if let Some(dir) = &src.results {
        render::check_weights(dir, &src.experiment, agent, run).map_err(anyhow::Error::msg)?;
    }
    let bar = indicatif::ProgressBar::new(episode as u64 + 1);
    bar.set_style(
        indicatif::ProgressStyle::with_template("replaying {wide_bar} {pos}/{len} episodes  ETA {eta}")
            .expect("valid template"),
    );
    let t = render::replay(&src.experiment, agent, run, src.seed, episode, &bar);
    bar.finish_and_clear();
    let t = t.map_err(anyhow::Error::msg)?;
    let ret: f32 = t.rewards.iter().sum();
    if let Some(dir) = &src.results {
        let csv = results::run_csv(dir, agent, run);
        if csv.exists() {
            let record = results::RunRecord::read(&csv).map_err(anyhow::Error::msg)?;
            match record.returns.get(episode) {
                Some(&r) if (r - ret).abs() <= 1e-3 * r.abs().max(1.0) => {}
                Some(&r) => bail!("{}: episode {episode} returned {r}, the replay {ret}: the replay differs from the run (was the binary or the experiment changed?)", csv.display()),
                None => eprintln!("note: run {run} has {} episodes; episode {episode} is past its end, replayed anyway", record.returns.len()),
            }
        }
    }
    let title = format!(
        "{} — {agent}, run {run}, episode {episode}: return {ret:.2}, {} steps",
        src.experiment.name,
        t.options.len()
    );
    let [svg, png] = render::write(&t, &title, &prefix).map_err(anyhow::Error::msg)?;
    outln!("{title}");
    outln!("wrote {} and {}", svg.display(), png.display());
    if gif {
        let path = render::write_gif(&t, &title, &prefix).map_err(anyhow::Error::msg)?;
        outln!("wrote {}", path.display());
    }
    Ok(())
}

fn print_summary(s: &results::Summary) -> Result<()> {
    outln!("{}: {} runs × {} episodes, seed {}", s.experiment, s.runs, s.episodes, s.seed);
    if let Some(p) = &s.partial {
        outln!("partial: {p} finished here");
    }
    outln!("{:<16} {:>10} {:>10} {:>14}", "agent", "final_mean", "final_std", "episodes/s");
    for a in &s.agents {
        outln!("{:<16} {:>10.3} {:>10.3} {:>14.0}", a.name, a.final_mean, a.final_std, a.episodes_per_second);
    }
    Ok(())
}

/// The experiments and agents `ooi bench` measures.
/// PPO's TreeMaze file, built in for `ooi bench`.
const TREEMAZE_PPO: &str = include_str!("../experiments/ppo/treemaze-ppo.toml");

const BENCHMARKS: [(&str, &str); 12] = [
    ("treemaze", "ooi-14"),
    ("object-gathering", "ooi"),
    ("duplicated-input", "ooi"),
    ("khepera", "ooi"),
    ("treemaze", "lstm-14"),
    ("object-gathering", "lstm"),
    ("duplicated-input", "lstm"),
    ("khepera", "lstm"),
    ("treemaze-ppo", "ooi-14"),
    ("treemaze-ppo", "ppo-ooi-14"),
    ("dial", "ooi"),
    // Against `khepera ooi`: the wheel-speed robot, every step an entry.
    ("khepera-continuous", "ooi"),
];

fn bench(episodes: usize) -> Result<()> {
    use rayon::prelude::*;
    // Bounded as a run's: the bench shows no progress until a line is done.
    if episodes == 0 || episodes > experiment::MAX_EPISODES {
        bail!("--episodes must be in 1..={}, found {episodes}", experiment::MAX_EPISODES);
    }
    let hidden = ooi::progress::NoProgress;
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    outln!("training from scratch, {episodes} episodes per run, {threads} cores");
    for (name, agent) in BENCHMARKS {
        let exp = match name {
            "treemaze-ppo" => Experiment::parse(TREEMAZE_PPO, "experiments/ppo/treemaze-ppo.toml")?,
            _ => Experiment::load(name)?,
        };
        let a = exp.agents.iter().position(|x| x.name == agent).context("benchmark agent exists")?;
        // About 60 episodes a second: a tenth of the count keeps the whole
        // bench within minutes; the line is a rate all the same.
        let episodes = if name == "khepera-continuous" { episodes.div_ceil(10) } else { episodes };
        let run = |seed: u64| {
            experiment::train_run(&exp, a, episodes, seed, &hidden)
                .map(|(r, s, _)| (episodes as f64 / s, r.lengths.iter().map(|&l| l as f64).sum::<f64>() / s))
        };
        let (single, steps) = run(1)?;
        let all: Vec<(f64, f64)> = (0..threads).into_par_iter().map(|k| run(k as u64 + 1)).collect::<Result<_, _>>()?;
        let per_thread = all.iter().map(|x| x.0).sum::<f64>() / all.len() as f64;
        outln!(
            "{name} {agent}: one thread {single:.0} episodes/s ({steps:.0} steps/s); \
             {threads} threads at once {per_thread:.0} episodes/s per thread ({:.2} of one thread alone)",
            per_thread / single
        );
    }
    Ok(())
}
