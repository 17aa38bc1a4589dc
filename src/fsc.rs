//! Finite state controllers and the paper's Theorem 1 (section "OOIs Make
//! Options as Expressive as FSCs").
//!
//! An FSC ⟨N, ψ, η, η⁰⟩: at the first step the agent observes x₁ and enters
//! node `n₁ ~ η⁰(x₁, ·)`; in node `n` it takes `a ~ ψ(n, ·)`; on observing `x`
//! it moves to `n' ~ η(n, x, ·)`.
//!
//! [`Fsc::reduce`] is the proof's reduction to options with OOIs: one option
//! ⟨n', n⟩ per ordered pair of nodes and one ⟨∅, n⟩ per node, each running
//! `ψ(n, ·)` for a single step; ⟨n', n⟩ may start only after an option ⟨·, n'⟩
//! ended, ⟨∅, n⟩ only at the start; the memoryless top level weighs ⟨n', n⟩
//! by `η(n', x, n)` (and ⟨∅, n⟩ by `η⁰(x, n)`), normalised over the options
//! the OOIs allow, which is where the node memory went.
//!
//! FSC files are TOML with exactly these keys (0-based indices; observations
//! and actions in the POMDP's order; every row a probability distribution):
//!
//! ```toml
//! nodes = 2
//! action = [[1.0, 0.0], [0.0, 1.0]]          # ψ[node][action]
//! initial = [[0.5, 0.5]]                       # η⁰[observation][node]
//! successor = [[[0.0, 1.0]], [[1.0, 0.0]]]     # η[previous node][observation][node]
//! ```

use crate::env::{EnvError, Environment, Observation};
use crate::options::InitiationSet;
use crate::pomdp::sample_index;
use crate::Rng;
use std::fmt::Write;

/// A finite state controller.
#[derive(Clone, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Fsc {
    /// |N|.
    pub nodes: usize,
    /// `ψ[node][action]`.
    pub action: Vec<Vec<f64>>,
    /// `η⁰[observation][node]`.
    pub initial: Vec<Vec<f64>>,
    /// `η[previous node][observation][node]`.
    pub successor: Vec<Vec<Vec<f64>>>,
}

/// A problem with an FSC: where, and what to change.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FscError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Unreadable {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML, or not the FSC's keys (the message gives line and column).
    #[error("{0}")]
    Syntax(String),
    /// A key's shape, or a row that is not a distribution (the message names
    /// the key and row, as `successor[1][0]`).
    #[error("{0}")]
    Invalid(String),
    /// The FSC does not fit the POMDP's actions or observations.
    #[error("{0}")]
    DoesNotFit(String),
    /// One of the above, in the file `path`.
    #[error("{path}: {error}")]
    InFile {
        /// The path.
        path: String,
        /// What is wrong in it.
        error: Box<FscError>,
    },
}

fn check_row(row: &[f64], len: usize, what: &str) -> Result<(), FscError> {
    if row.len() != len {
        return Err(FscError::Invalid(format!("{what} has {} entries, expected {len}", row.len())));
    }
    if let Some(p) = row.iter().find(|p| !(p.is_finite() && **p >= 0.0)) {
        return Err(FscError::Invalid(format!("{what} has the entry {p}; probabilities are finite and ≥ 0")));
    }
    let sum: f64 = row.iter().sum();
    if (sum - 1.0).abs() > 1e-9 {
        return Err(FscError::Invalid(format!("{what} sums to {sum}, not 1")));
    }
    Ok(())
}

impl Fsc {
    /// Reads and checks an FSC file's text; errors name the key and row.
    pub fn parse(text: &str) -> Result<Fsc, FscError> {
        let fsc: Fsc =
            toml::from_str(text).map_err(|e| FscError::Syntax(crate::experiment::schema::toml_error(&e, text)))?;
        fsc.check()?;
        Ok(fsc)
    }

    /// Reads an FSC file.
    pub fn load(path: &str) -> Result<Fsc, FscError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| FscError::Unreadable { path: path.into(), source })?;
        Fsc::parse(&text).map_err(|e| FscError::InFile { path: path.into(), error: Box::new(e) })
    }

    /// Number of actions ψ ranges over.
    pub fn n_actions(&self) -> usize {
        self.action.first().map_or(0, |r| r.len())
    }

    /// Number of observations η⁰ and η range over.
    pub fn n_observations(&self) -> usize {
        self.initial.len()
    }

    /// Checks shapes and that every row is a distribution.
    pub fn check(&self) -> Result<(), FscError> {
        let invalid = |m: String| Err(FscError::Invalid(m));
        let n = self.nodes;
        if n == 0 {
            return invalid("`nodes` must be at least 1".into());
        }
        if self.action.len() != n {
            return invalid(format!("`action` has {} rows, expected one per node ({n})", self.action.len()));
        }
        let na = self.n_actions();
        if na == 0 {
            return invalid("`action` rows are empty".into());
        }
        for (i, row) in self.action.iter().enumerate() {
            check_row(row, na, &format!("`action[{i}]`"))?;
        }
        let no = self.n_observations();
        if no == 0 {
            return invalid("`initial` needs one row per observation".into());
        }
        for (x, row) in self.initial.iter().enumerate() {
            check_row(row, n, &format!("`initial[{x}]`"))?;
        }
        if self.successor.len() != n {
            return invalid(format!("`successor` has {} blocks, expected one per node ({n})", self.successor.len()));
        }
        for (i, block) in self.successor.iter().enumerate() {
            if block.len() != no {
                return invalid(format!(
                    "`successor[{i}]` has {} rows, expected one per observation ({no})",
                    block.len()
                ));
            }
            for (x, row) in block.iter().enumerate() {
                check_row(row, n, &format!("`successor[{i}][{x}]`"))?;
            }
        }
        Ok(())
    }

    /// Checks that the FSC fits an environment's actions and observations.
    pub fn check_fits(&self, n_actions: usize, n_observations: usize) -> Result<(), FscError> {
        if self.n_actions() != n_actions {
            return Err(FscError::DoesNotFit(format!(
                "the FSC's ψ ranges over {} actions, the POMDP has {n_actions}",
                self.n_actions()
            )));
        }
        if self.n_observations() != n_observations {
            return Err(FscError::DoesNotFit(format!(
                "the FSC's η⁰ and η range over {} observations, the POMDP has {n_observations}",
                self.n_observations()
            )));
        }
        Ok(())
    }

    /// The two-node controller of the paper's Theorem 2 figure: node 0 emits
    /// A, node 1 emits B, and they alternate whatever the (single)
    /// observation; it starts in node 0.
    pub fn abab() -> Fsc {
        Fsc {
            nodes: 2,
            action: vec![vec![1.0, 0.0], vec![0.0, 1.0]],
            initial: vec![vec![1.0, 0.0]],
            successor: vec![vec![vec![0.0, 1.0]], vec![vec![1.0, 0.0]]],
        }
    }

    /// Runs one episode on `env` and returns its discounted return over at
    /// most `steps` steps.
    pub fn run_episode(
        &self,
        env: &mut dyn Environment,
        gamma: f64,
        steps: usize,
        rng: &mut Rng,
    ) -> Result<f64, EnvError> {
        let mut obs = Observation::for_env(env);
        env.reset(rng, &mut obs);
        let mut node = sample_index(&self.initial[obs.index.unwrap_or(0)], rng);
        let mut total = 0.0;
        let mut discount = 1.0;
        for _ in 0..steps {
            let a = sample_index(&self.action[node], rng);
            let step = env.step(a, rng, &mut obs)?;
            total += discount * step.reward as f64;
            discount *= gamma;
            if step.done() {
                break;
            }
            node = sample_index(&self.successor[node][obs.index.unwrap_or(0)], rng);
        }
        Ok(total)
    }

    /// Theorem 1: the equivalent options with OOIs and memoryless top level.
    pub fn reduce(&self) -> OptionsPolicy {
        let n = self.nodes;
        let no = self.n_observations();
        // Options ⟨n', n⟩ at index n'·N + n, then ⟨∅, n⟩ at N² + n.
        let pair = |from: usize, to: usize| from * n + to;
        let initial = |to: usize| n * n + to;
        let n_options = n * n + n;
        let mut names = vec![String::new(); n_options];
        let mut initiation =
            vec![InitiationSet { at_start: false, after: vec![false; n_options], observations: None }; n_options];
        let mut policy = vec![vec![]; n_options];
        let mut mu = vec![vec![0.0; n_options]; no];
        for to in 0..n {
            for from in 0..n {
                let o = pair(from, to);
                names[o] = format!("<{from},{to}>");
                policy[o] = vec![self.action[to].clone(); no];
                // ⟨from, to⟩ may follow any option that ended in node `from`.
                for prev_from in 0..n {
                    initiation[o].after[pair(prev_from, from)] = true;
                }
                initiation[o].after[initial(from)] = true;
                for (row, succ) in mu.iter_mut().zip(&self.successor[from]) {
                    row[o] = succ[to];
                }
            }
            let o = initial(to);
            names[o] = format!("<∅,{to}>");
            policy[o] = vec![self.action[to].clone(); no];
            initiation[o].at_start = true;
            for (row, init) in mu.iter_mut().zip(&self.initial) {
                row[o] = init[to];
            }
        }
        OptionsPolicy { names, initiation, mu, policy, termination: vec![vec![1.0; no]; n_options] }
    }
}

/// Why [`OptionsPolicy::run_episode`] stopped.
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OptionsPolicyError {
    /// No option's initiation set holds (observation, previous option).
    #[error("no option may start in observation {observation} after {previous:?}")]
    NoOption {
        /// The observation.
        observation: usize,
        /// The option that ended, or `None` at the start.
        previous: Option<usize>,
    },
    /// The environment refused a step.
    #[error(transparent)]
    Env(#[from] EnvError),
}

/// A memoryless top-level policy over options with OOIs, all fixed:
/// what [`Fsc::reduce`] produces and what [`crate::evaluate`] evaluates.
///
/// The top level's distribution in observation `x` after `previous` is
/// `mu[x][ω]` over the options whose initiation set holds (x, previous),
/// normalised, as the learner's network output is; `policy[ω][x][a]` is
/// π_ω, and `termination[ω][x]` the probability that ω ends after acting in
/// `x` (the learner's "do this, then end").
#[derive(Clone, Debug, PartialEq)]
pub struct OptionsPolicy {
    /// Option names.
    pub names: Vec<String>,
    /// I_ω.
    pub initiation: Vec<InitiationSet>,
    /// `μ[x][ω]` (weights, normalised over the allowed options).
    pub mu: Vec<Vec<f64>>,
    /// `π[ω][x][a]`.
    pub policy: Vec<Vec<Vec<f64>>>,
    /// `β[ω][x]`.
    pub termination: Vec<Vec<f64>>,
}

impl OptionsPolicy {
    /// The top level's distribution over options in `x` after `previous`,
    /// or `None` if no allowed option has weight.
    pub fn top_level(&self, x: usize, previous: Option<usize>) -> Option<Vec<f64>> {
        let w: Vec<f64> = (0..self.names.len())
            .map(|o| if self.initiation[o].contains(Some(x), previous) { self.mu[x][o] } else { 0.0 })
            .collect();
        let s: f64 = w.iter().sum();
        (s > 0.0).then(|| w.iter().map(|v| v / s).collect())
    }

    /// Runs one episode and returns its discounted return over at most
    /// `steps` steps.
    pub fn run_episode(
        &self,
        env: &mut dyn Environment,
        gamma: f64,
        steps: usize,
        rng: &mut Rng,
    ) -> Result<f64, OptionsPolicyError> {
        let mut obs = Observation::for_env(env);
        env.reset(rng, &mut obs);
        let x0 = obs.index.unwrap_or(0);
        let no_option =
            |observation: usize, previous: Option<usize>| OptionsPolicyError::NoOption { observation, previous };
        let mut option = sample_index(&self.top_level(x0, None).ok_or_else(|| no_option(x0, None))?, rng);
        let mut total = 0.0;
        let mut discount = 1.0;
        for _ in 0..steps {
            let x = obs.index.unwrap_or(0);
            let a = sample_index(&self.policy[option][x], rng);
            let ends = rand::Rng::random::<f64>(rng) < self.termination[option][x];
            let step = env.step(a, rng, &mut obs)?;
            total += discount * step.reward as f64;
            discount *= gamma;
            if step.done() {
                break;
            }
            if ends {
                let x = obs.index.unwrap_or(0);
                let d = self.top_level(x, Some(option)).ok_or_else(|| no_option(x, Some(option)))?;
                option = sample_index(&d, rng);
            }
        }
        Ok(total)
    }

    /// The option set and OOIs as text, for `ooi fsc reduce`.
    pub fn describe(&self, observation_label: &dyn Fn(usize) -> String) -> String {
        let mut s = String::new();
        let n = self.names.len();
        let _ = writeln!(s, "{n} one-step options (β = 1):");
        for o in 0..n {
            let i = &self.initiation[o];
            let mut after: Vec<&str> = (0..n).filter(|&j| i.after[j]).map(|j| self.names[j].as_str()).collect();
            if i.at_start {
                after.insert(0, "∅");
            }
            let pi = &self.policy[o][0];
            let pi: Vec<String> = pi.iter().map(|p| format!("{p:.3}")).collect();
            let _ =
                writeln!(s, "  {:<8} π = [{}]   may start after: {}", self.names[o], pi.join(", "), after.join(", "));
        }
        let _ = writeln!(s, "top level μ(x, ω) (normalised over the options the OOIs allow):");
        for (x, row) in self.mu.iter().enumerate() {
            let w: Vec<String> = row
                .iter()
                .enumerate()
                .filter(|(_, w)| **w > 0.0)
                .map(|(o, w)| format!("{} {w:.3}", self.names[o]))
                .collect();
            let _ = writeln!(s, "  {:<12} {}", observation_label(x), w.join(", "));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_issue_example_parses_and_bad_rows_are_named() {
        let text = "nodes = 2\naction = [[1.0, 0.0], [0.0, 1.0]]\ninitial = [[0.5, 0.5]]\nsuccessor = [[[0.0, 1.0]], [[1.0, 0.0]]]\n";
        let f = Fsc::parse(text).unwrap();
        assert_eq!((f.nodes, f.n_actions(), f.n_observations()), (2, 2, 1));
        let e = Fsc::parse(&text.replace("[[0.5, 0.5]]", "[[0.5, 0.4]]")).unwrap_err().to_string();
        assert!(e.contains("`initial[0]` sums to 0.9"), "{e}");
        let e = Fsc::parse(&text.replace("[[[0.0, 1.0]], [[1.0, 0.0]]]", "[[[0.0, 1.0]]]")).unwrap_err().to_string();
        assert!(e.contains("`successor` has 1 blocks"), "{e}");
        let e = Fsc::parse(&text.replace("nodes = 2", "nodes = 2\nedges = 3")).unwrap_err().to_string();
        assert!(e.contains("unknown field `edges`"), "{e}");
        let e = Fsc::parse(&text.replace("[0.0, 1.0]]\n", "[-0.5, 1.5]]\n")).unwrap_err().to_string();
        assert!(e.contains("≥ 0"), "{e}");
        assert!(matches!(f.check_fits(3, 1), Err(FscError::DoesNotFit(m)) if m.contains("the POMDP has 3")));
        assert!(matches!(Fsc::parse("nodes = "), Err(FscError::Syntax(_))));
        assert!(matches!(Fsc::load("/nonexistent/f.toml"), Err(FscError::Unreadable { .. })));
    }

    /// The reduction's OOIs and μ are the proof's, entry by entry.
    #[test]
    fn reduction_is_the_proofs() {
        let f = Fsc::abab();
        let r = f.reduce();
        assert_eq!(r.names, ["<0,0>", "<0,1>", "<1,0>", "<1,1>", "<∅,0>", "<∅,1>"]);
        // At the start only ⟨∅, n⟩, weighted by η⁰: node 0 surely.
        assert_eq!(r.top_level(0, None).unwrap(), [0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        // After ⟨∅, 0⟩ (in node 0): ⟨0, n⟩ by η(0, x, n) = node 1.
        assert_eq!(r.top_level(0, Some(4)).unwrap(), [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        // After ⟨0, 1⟩ (in node 1): ⟨1, 0⟩.
        assert_eq!(r.top_level(0, Some(1)).unwrap(), [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        assert_eq!(r.policy[1][0], [0.0, 1.0]);
        assert!(r.initiation[3].after[1] && r.initiation[3].after[3] && !r.initiation[3].after[0]);
        assert!(r.termination.iter().flatten().all(|&b| b == 1.0));
    }
}
