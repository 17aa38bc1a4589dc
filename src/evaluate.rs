//! Exact expected discounted returns on an explicit [`Pomdp`], by solving
//! the linear system of the joint Markov chain of the POMDP and the
//! controller's memory.
//!
//! - **FSC**: unknowns `V(s, n)`,
//!   `V(s, n) = Σ_a ψ(n, a) [R(s, a) + γ Σ_{s'} T(s, a, s') Σ_x O(a, s', x) Σ_{n'} η(n, x, n') V(s', n')]`.
//! - **Options with OOIs and a memoryless top level** ([`OptionsPolicy`]):
//!   unknowns `V(s, x, ω)`, the value of acting in state `s` having observed
//!   `x` inside option ω; after the action ω ends with probability `β_ω(x)`,
//!   and then the top level picks ω' from `μ(x', ·)` over the options whose
//!   initiation set holds (x', ω).
//!
//! The value of the start is averaged over `s₀ ~ b₀` and the first
//! observation `x₀ ~ O(a₀, s₀, ·)`, a₀ the first action, as
//! [`crate::pomdp::PomdpEnv`] draws them. γ must be below 1.
//!
//! **Solvers.** Both systems are `V = b + P V` with P sub-stochastic times
//! γ, built sparse. Up to [`DENSE_MAX_UNKNOWNS`] unknowns they are solved by
//! dense LU (nalgebra), as exact as f64 allows; above, dense LU needs
//! n² numbers (Tag's reduction has 52,200 unknowns: 22 GB), so they are
//! solved by value iteration on the sparse chain, `V ← b + P V` from 0,
//! until the residual `‖b + P V − V‖∞` is at most [`ITERATIVE_RESIDUAL`];
//! the value is then within residual/(1 − γ) of the exact one, since
//! `V* − V = (I − P)⁻¹ r` and P's rows sum to γ. Value
//! iteration needs no new dependency and its error bound is elementary; a
//! sparse direct solver would be faster on slowly discounted problems.
//! [`Evaluation`] says which ran and the residual reached.

use crate::fsc::{Fsc, OptionsPolicy};
use crate::pomdp::Pomdp;
use nalgebra::{DMatrix, DVector};
use std::fmt;

/// The largest system solved by dense LU under [`Solver::Auto`]: 2,000
/// unknowns are 32 MB and about a second.
pub const DENSE_MAX_UNKNOWNS: usize = 2000;

/// The largest system dense LU is asked to solve even under
/// [`Solver::DenseLu`]: its matrix of 16,384² f64 is 2 GiB, a twelfth of
/// this project's machines.
pub const DENSE_LIMIT_UNKNOWNS: usize = 16_384;

/// The residual ‖b + P V − V‖∞ value iteration stops at.
pub const ITERATIVE_RESIDUAL: f64 = 1e-10;

/// Value iteration gives up after this many sweeps (γ = 0.999 needs about
/// 30,000 from a value of 100).
pub const MAX_SWEEPS: usize = 200_000;

/// How to solve the joint chain's linear system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Solver {
    /// Dense LU up to [`DENSE_MAX_UNKNOWNS`] unknowns, value iteration above.
    #[default]
    Auto,
    /// Dense LU whatever the size.
    DenseLu,
    /// Value iteration whatever the size.
    ValueIteration,
}

/// The method that ran.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Dense LU decomposition.
    DenseLu,
    /// Value iteration, with the number of sweeps.
    ValueIteration {
        /// Sweeps over the chain.
        sweeps: usize,
    },
}

/// A value and how it was obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// The expected discounted return from the start.
    pub value: f64,
    /// The solver that ran.
    pub method: Method,
    /// ‖b + P V − V‖∞ of the solution.
    pub residual: f64,
    /// Size of the linear system.
    pub unknowns: usize,
    /// Stored entries of P.
    pub entries: usize,
}

impl fmt::Display for Evaluation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.method {
            Method::DenseLu => write!(f, "dense LU")?,
            Method::ValueIteration { sweeps } => write!(f, "value iteration ({sweeps} sweeps)")?,
        }
        write!(f, " on {} unknowns, {} entries, residual {:.1e}", self.unknowns, self.entries, self.residual)
    }
}

/// Whether `n` unknowns are too many for the dense solver's matrix.
fn over_dense_limit(n: usize) -> bool {
    n > DENSE_LIMIT_UNKNOWNS
}

/// `V = b + P V`, P stored row by row (rows in order; a column may repeat
/// within a row, the entries then add up).
struct Chain {
    b: Vec<f64>,
    offsets: Vec<usize>,
    columns: Vec<u32>,
    coefficients: Vec<f64>,
}

impl Chain {
    fn new(n: usize) -> Chain {
        Chain { b: vec![0.0; n], offsets: vec![0], columns: vec![], coefficients: vec![] }
    }
    /// Adds `c · V[j]` to the row being built.
    fn push(&mut self, j: usize, c: f64) {
        // Zero coefficients change no sum, dense or sparse.
        if c != 0.0 {
            self.columns.push(j as u32);
            self.coefficients.push(c);
        }
    }
    fn end_row(&mut self) {
        self.offsets.push(self.columns.len());
    }
    fn n(&self) -> usize {
        self.b.len()
    }
    /// `b + P v` at row i.
    fn apply(&self, i: usize, v: &[f64]) -> f64 {
        let r = self.offsets[i]..self.offsets[i + 1];
        let mut acc = self.b[i];
        for (&j, &c) in self.columns[r.clone()].iter().zip(&self.coefficients[r]) {
            acc += c * v[j as usize];
        }
        acc
    }
    fn residual(&self, v: &[f64]) -> f64 {
        (0..self.n()).map(|i| (self.apply(i, v) - v[i]).abs()).fold(0.0, f64::max)
    }

    fn solve(&self, solver: Solver, gamma: f64) -> Result<(Vec<f64>, Method, f64), EvaluateError> {
        let n = self.n();
        let dense = match solver {
            Solver::Auto => n <= DENSE_MAX_UNKNOWNS,
            Solver::DenseLu => true,
            Solver::ValueIteration => false,
        };
        if dense && over_dense_limit(n) {
            return Err(EvaluateError::TooLarge(format!(
                "{n} unknowns are too large for the dense solver (its matrix would take {:.1} GB; the limit is \
                 {DENSE_LIMIT_UNKNOWNS} unknowns): use the iterative solver",
                (n * n * 8) as f64 / 1e9
            )));
        }
        if dense {
            // I − P, subtracting in the order the entries were built: the
            // same arithmetic as when the matrix was filled directly.
            let mut a = DMatrix::<f64>::identity(n, n);
            for i in 0..n {
                for k in self.offsets[i]..self.offsets[i + 1] {
                    a[(i, self.columns[k] as usize)] -= self.coefficients[k];
                }
            }
            let b = DVector::from_column_slice(&self.b);
            let v = a.lu().solve(&b).ok_or(EvaluateError::Singular)?;
            let v: Vec<f64> = v.iter().copied().collect();
            let r = self.residual(&v);
            return Ok((v, Method::DenseLu, r));
        }
        let mut v = vec![0.0; n];
        let mut next = vec![0.0; n];
        for sweep in 1..=MAX_SWEEPS {
            let mut change = 0.0f64;
            for (i, x) in next.iter_mut().enumerate() {
                *x = self.apply(i, &v);
                change = change.max((*x - v[i]).abs());
            }
            std::mem::swap(&mut v, &mut next);
            // The change of this sweep is the residual of the previous
            // iterate; the new one's is at most γ times it: check it.
            if change * gamma <= ITERATIVE_RESIDUAL {
                let r = self.residual(&v);
                if r <= ITERATIVE_RESIDUAL {
                    return Ok((v, Method::ValueIteration { sweeps: sweep }, r));
                }
            }
        }
        Err(EvaluateError::NotConverged { residual: ITERATIVE_RESIDUAL, sweeps: MAX_SWEEPS, gamma })
    }
}

/// Why a value could not be computed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum EvaluateError {
    /// The controller or the options do not fit the POMDP.
    #[error("{0}")]
    DoesNotFit(String),
    /// γ = 1: the discounted value is not finite in general.
    #[error("exact evaluation needs a discount below 1, the POMDP has {0}")]
    Discount(f64),
    /// The joint chain's system has no unique solution.
    #[error("the joint chain's linear system is singular")]
    Singular,
    /// The options leave a reachable situation where none may start.
    #[error("{0}")]
    NoOption(String),
    /// Exhaustive search over memoryless policies is too large.
    #[error("{0}")]
    TooLarge(String),
    /// Value iteration stopped before its residual.
    #[error("value iteration did not reach the residual {residual:e} in {sweeps} sweeps (γ = {gamma}); try the dense solver if the system has few unknowns")]
    NotConverged {
        /// The residual asked for.
        residual: f64,
        /// Sweeps made.
        sweeps: usize,
        /// The discount.
        gamma: f64,
    },
}

impl From<crate::fsc::FscError> for EvaluateError {
    fn from(e: crate::fsc::FscError) -> EvaluateError {
        EvaluateError::DoesNotFit(e.to_string())
    }
}

fn check_discount(m: &Pomdp) -> Result<f64, EvaluateError> {
    if m.discount >= 1.0 {
        return Err(EvaluateError::Discount(m.discount));
    }
    Ok(m.discount)
}

/// The exact value of `fsc` on `m` ([`Solver::Auto`]).
pub fn fsc_value(m: &Pomdp, fsc: &Fsc) -> Result<f64, EvaluateError> {
    evaluate_fsc(m, fsc, Solver::Auto).map(|e| e.value)
}

/// The value of `fsc` on `m`, and how it was solved.
pub fn evaluate_fsc(m: &Pomdp, fsc: &Fsc, solver: Solver) -> Result<Evaluation, EvaluateError> {
    fsc.check_fits(m.actions.len(), m.observations.len())?;
    let gamma = check_discount(m)?;
    let (ns, nn, na) = (m.states.len(), fsc.nodes, m.actions.len());
    let idx = |s: usize, n: usize| s * nn + n;
    let mut chain = Chain::new(ns * nn);
    for s in 0..ns {
        for n in 0..nn {
            let i = idx(s, n);
            for act in 0..na {
                let pa = fsc.action[n][act];
                if pa == 0.0 {
                    continue;
                }
                chain.b[i] += pa * m.expected_reward(s, act);
                for (s2, x, p) in m.outcomes(s, act) {
                    for n2 in 0..nn {
                        chain.push(idx(s2, n2), gamma * pa * p * fsc.successor[n][x][n2]);
                    }
                }
            }
            chain.end_row();
        }
    }
    let (v, method, residual) = chain.solve(solver, gamma)?;
    let mut total = 0.0;
    for (s, &b0) in m.start.iter().enumerate() {
        for (x, po) in m.observation_probabilities(0, s) {
            for n in 0..nn {
                total += b0 * po * fsc.initial[x][n] * v[idx(s, n)];
            }
        }
    }
    Ok(Evaluation { value: total, method, residual, unknowns: chain.n(), entries: chain.coefficients.len() })
}

/// The exact value of a memoryless top level over options with OOIs on `m`
/// ([`Solver::Auto`]).
pub fn options_value(m: &Pomdp, p: &OptionsPolicy) -> Result<f64, EvaluateError> {
    evaluate_options(m, p, Solver::Auto).map(|e| e.value)
}

/// The value of a memoryless top level over options with OOIs on `m`, and
/// how it was solved.
pub fn evaluate_options(m: &Pomdp, p: &OptionsPolicy, solver: Solver) -> Result<Evaluation, EvaluateError> {
    let (no, na) = (m.observations.len(), m.actions.len());
    if p.mu.len() != no || p.policy.iter().any(|rows| rows.len() != no || rows.iter().any(|r| r.len() != na)) {
        return Err(EvaluateError::DoesNotFit(format!(
            "the options do not fit the POMDP's {no} observations and {na} actions"
        )));
    }
    evaluate_decisions(m, &Decisions::of(p, no), solver)
}

/// Every decision of a memoryless top level over options with OOIs, as
/// distributions: what the joint chain is built from, whether the options
/// come from [`OptionsPolicy`] (β independent of the action) or from a
/// trained network (which draws "do a, then end" as one output, so P(end)
/// depends on a).
#[derive(Clone, Debug, PartialEq)]
pub struct Decisions {
    /// Option names.
    pub names: Vec<String>,
    /// `top[x][0]`: the top level's distribution over options in observation
    /// x at the start of an episode; `top[x][ω + 1]`: after ω ended. `None`
    /// where no option may start.
    pub top: Vec<Vec<Option<Vec<f64>>>>,
    /// `step[ω][x]`: the non-zero `(a, P(a), P(end after a))` of ω acting in
    /// x.
    pub step: Vec<Vec<Vec<(usize, f64, f64)>>>,
}

impl Decisions {
    /// The decisions of `p` over `n_observations` observations.
    pub fn of(p: &OptionsPolicy, n_observations: usize) -> Decisions {
        let nw = p.names.len();
        let top = (0..n_observations)
            .map(|x| std::iter::once(None).chain((0..nw).map(Some)).map(|prev| p.top_level(x, prev)).collect())
            .collect();
        let step = (0..nw)
            .map(|w| {
                (0..n_observations)
                    .map(|x| {
                        let beta = p.termination[w][x];
                        p.policy[w][x]
                            .iter()
                            .enumerate()
                            .filter(|(_, &pa)| pa != 0.0)
                            .map(|(a, &pa)| (a, pa, beta))
                            .collect()
                    })
                    .collect()
            })
            .collect();
        Decisions { names: p.names.clone(), top, step }
    }
}

/// The value of `d` on `m`, and how it was solved.
pub fn evaluate_decisions(m: &Pomdp, d: &Decisions, solver: Solver) -> Result<Evaluation, EvaluateError> {
    let gamma = check_discount(m)?;
    let (ns, no, na, nw) = (m.states.len(), m.observations.len(), m.actions.len(), d.names.len());
    if d.top.len() != no
        || d.top.iter().any(|row| row.len() != nw + 1)
        || d.step.len() != nw
        || d.step.iter().any(|rows| rows.len() != no || rows.iter().flatten().any(|&(a, _, _)| a >= na))
    {
        return Err(EvaluateError::DoesNotFit(format!(
            "the options do not fit the POMDP's {no} observations and {na} actions"
        )));
    }
    let idx = |s: usize, x: usize, w: usize| (s * no + x) * nw + w;
    let n = ns * no * nw;
    let no_option = |x: usize, prev: Option<usize>| {
        let after = prev.map_or("at the start".to_string(), |o| format!("after {}", d.names[o]));
        EvaluateError::NoOption(format!("no option may start {after} in observation {}", m.observations[x]))
    };
    // An option reached in an observation where it has no action (a fixed
    // table that does not cover it) would be a silent 0 in the chain.
    let covered = |w: usize, x: usize| {
        if d.step[w][x].is_empty() {
            Err(EvaluateError::NoOption(format!(
                "option {} may be running in observation {}, where it has no action",
                d.names[w], m.observations[x]
            )))
        } else {
            Ok(())
        }
    };
    let top = &d.top;
    let mut chain = Chain::new(n);
    for s in 0..ns {
        for x in 0..no {
            for w in 0..nw {
                let i = idx(s, x, w);
                for &(act, pa, beta) in &d.step[w][x] {
                    chain.b[i] += pa * m.expected_reward(s, act);
                    for (s2, x2, p) in m.outcomes(s, act) {
                        let q = gamma * pa * p;
                        if beta < 1.0 {
                            covered(w, x2)?;
                            chain.push(idx(s2, x2, w), q * (1.0 - beta));
                        }
                        if beta > 0.0 {
                            let d = top[x2][w + 1].as_ref().ok_or_else(|| no_option(x2, Some(w)))?;
                            for (w2, &pw) in d.iter().enumerate() {
                                if pw > 0.0 {
                                    covered(w2, x2)?;
                                    chain.push(idx(s2, x2, w2), q * beta * pw);
                                }
                            }
                        }
                    }
                }
                chain.end_row();
            }
        }
    }
    let (v, method, residual) = chain.solve(solver, gamma)?;
    let mut total = 0.0;
    for (s, &b0) in m.start.iter().enumerate() {
        for (x, po) in m.observation_probabilities(0, s) {
            let px = b0 * po;
            if px == 0.0 {
                continue;
            }
            let d = top[x][0].as_ref().ok_or_else(|| no_option(x, None))?;
            for (w, &pw) in d.iter().enumerate() {
                if pw > 0.0 {
                    covered(w, x)?;
                }
                total += px * pw * v[idx(s, x, w)];
            }
        }
    }
    Ok(Evaluation { value: total, method, residual, unknowns: n, entries: chain.coefficients.len() })
}

/// The best value of a deterministic memoryless top level over one-step
/// options without OOIs, by enumeration: with every initiation set
/// Ω × (O ∪ {∅}), such a policy picks the same option, hence the same
/// action distribution, whenever it sees the same observation, so it is a
/// deterministic map from observations to actions; all |A|^|Ω| of them are
/// evaluated exactly. Returns (value, the map).
pub fn best_without_oois(m: &Pomdp) -> Result<(f64, Vec<usize>), EvaluateError> {
    let (no, na) = (m.observations.len(), m.actions.len());
    let count = (na as u64)
        .checked_pow(no as u32)
        .filter(|&c| c <= 1 << 20)
        .ok_or_else(|| EvaluateError::TooLarge("too many policies to enumerate".into()))?;
    let mut best: Option<(f64, Vec<usize>)> = None;
    for code in 0..count {
        let mut c = code;
        let map: Vec<usize> = (0..no)
            .map(|_| {
                let a = (c % na as u64) as usize;
                c /= na as u64;
                a
            })
            .collect();
        // One one-step option per action, no OOIs, μ picking map[x].
        let policy = OptionsPolicy {
            names: m.actions.clone(),
            initiation: (0..na).map(|_| crate::options::InitiationSet::everywhere(na)).collect(),
            mu: (0..no).map(|x| (0..na).map(|o| (o == map[x]) as u8 as f64).collect()).collect(),
            policy: (0..na).map(|o| vec![(0..na).map(|a| (a == o) as u8 as f64).collect(); no]).collect(),
            termination: vec![vec![1.0; no]; na],
        };
        let v = options_value(m, &policy)?;
        if best.as_ref().is_none_or(|(b, _)| v > *b) {
            best = Some((v, map));
        }
    }
    best.ok_or_else(|| EvaluateError::TooLarge("no policy".into()))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::pomdp::{load, PomdpEnv};
    use crate::Rng;
    use rand::{Rng as _, SeedableRng};

    /// The solver's report names the method and the system, the residual
    /// in one significant digit.
    #[test]
    fn an_evaluation_reports_its_method_and_system() {
        let e = |method| Evaluation { value: 1.5, method, residual: 2.2e-16, unknowns: 380, entries: 1520 }.to_string();
        assert_eq!(e(Method::DenseLu), "dense LU on 380 unknowns, 1520 entries, residual 2.2e-16");
        assert_eq!(
            e(Method::ValueIteration { sweeps: 7 }),
            "value iteration (7 sweeps) on 380 unknowns, 1520 entries, residual 2.2e-16"
        );
    }

    /// The residual is ‖b + P v − v‖∞, and the solution's is within
    /// rounding of 0. One unknown, `V = 1 + 0.5 V`: V = 2; at v = 1 the
    /// residual is 0.5, at v = 3 it is 0.5 too.
    #[test]
    fn the_residual_is_the_largest_error_of_the_equations() {
        let mut c = Chain::new(2);
        c.b = vec![1.0, 0.0];
        c.push(0, 0.5);
        c.end_row();
        c.push(0, 1.0);
        c.end_row();
        assert_eq!(c.residual(&[1.0, 1.0]), 0.5);
        assert_eq!(c.residual(&[3.0, 3.0]), 0.5);
        assert_eq!(c.residual(&[2.0, 1.0]), 1.0);
        let (v, method, r) = c.solve(Solver::DenseLu, 0.5).unwrap();
        assert_eq!(method, Method::DenseLu);
        assert!((v[0] - 2.0).abs() < 1e-12 && (v[1] - 2.0).abs() < 1e-12, "{v:?}");
        assert!((0.0..1e-12).contains(&r), "{r}");
    }

    /// Value iteration stops at the first sweep whose bound on the new
    /// iterate's residual (γ times the sweep's change) is met and checked:
    /// on `V = 1 + 0.5 V` from 0 the k-th sweep changes V by 0.5^(k−1), so
    /// γ = 0.5 stops it at the first k with 0.5^k ≤ 1e-10, k = 34.
    #[test]
    fn value_iteration_stops_at_the_first_sweep_within_the_tolerance() {
        let mut c = Chain::new(1);
        c.b = vec![1.0];
        c.push(0, 0.5);
        c.end_row();
        let (v, method, r) = c.solve(Solver::ValueIteration, 0.5).unwrap();
        assert_eq!(method, Method::ValueIteration { sweeps: 34 });
        assert_eq!(r, 0.5f64.powi(34));
        assert!((v[0] - 2.0).abs() <= ITERATIVE_RESIDUAL * 2.0, "{v:?}");
    }

    /// Options that do not fit the POMDP are refused, each way alone: μ
    /// over the wrong number of observations, an option's policy over the
    /// wrong number of observations, or over the wrong number of actions.
    #[test]
    fn options_that_do_not_fit_are_refused_each_way_alone() {
        let m = load("tiger").unwrap();
        let (no, na) = (m.observations.len(), m.actions.len());
        let fits = OptionsPolicy {
            names: vec!["o".into()],
            initiation: vec![crate::options::InitiationSet::everywhere(1)],
            mu: vec![vec![1.0]; no],
            policy: vec![vec![vec![1.0 / na as f64; na]; no]],
            termination: vec![vec![1.0; no]],
        };
        assert!(options_value(&m, &fits).is_ok());
        let mut short_mu = fits.clone();
        short_mu.mu.pop();
        let mut short_policy = fits.clone();
        short_policy.policy[0].pop();
        let mut few_actions = fits.clone();
        few_actions.policy[0][1].pop();
        for p in [short_mu, short_policy, few_actions] {
            assert!(matches!(options_value(&m, &p), Err(EvaluateError::DoesNotFit(_))), "{p:?}");
        }
    }

    /// One state, reward 1 for action 0 and 0 for action 1, γ = 0.5, and
    /// `observations` observations, each seen with the same probability.
    fn two_actions(observations: usize) -> Pomdp {
        let o: String = (0..observations).map(|_| format!(" {}", 1.0 / observations as f64)).collect();
        Pomdp::parse(&format!(
            "discount: 0.5\nvalues: reward\nstates: 1\nactions: 2\nobservations: {observations}\n\
             T: * : 0 : 0 1.0\nO: * : 0{o}\nR: 0 : * : * : * 1.0\nR: 1 : * : * : * 0.0\n"
        ))
        .unwrap()
    }

    /// An option that may go on (β = 1/2) under a top level that splits
    /// after it, by hand: ω0 acts 0 (reward 1) and ends with P = 1/2, then ω0
    /// or ω1 each with P = 1/2; ω1 acts 1 (reward 0) and ends, then ω0. So
    /// V0 = 1 + γ (V0/2 + (V0/2 + V1/2)/2) and V1 = γ V0: with γ = 1/2,
    /// V0 = 1 + 7 V0 / 16, V0 = 16/9.
    #[test]
    fn an_option_that_may_go_on_by_hand() {
        let m = two_actions(1);
        let d = Decisions {
            names: vec!["ω0".into(), "ω1".into()],
            top: vec![vec![Some(vec![1.0, 0.0]), Some(vec![0.5, 0.5]), Some(vec![1.0, 0.0])]],
            step: vec![vec![vec![(0, 1.0, 0.5)]], vec![vec![(1, 1.0, 1.0)]]],
        };
        let e = evaluate_decisions(&m, &d, Solver::DenseLu).unwrap();
        assert!((e.value - 16.0 / 9.0).abs() < 1e-12, "{}", e.value);
        // An option that never ends needs no option to follow it: V = 1 / (1 − γ).
        let d = Decisions {
            names: vec!["ω0".into()],
            top: vec![vec![Some(vec![1.0]), None]],
            step: vec![vec![vec![(0, 1.0, 0.0)]]],
        };
        let e = evaluate_decisions(&m, &d, Solver::DenseLu).unwrap();
        assert!((e.value - 2.0).abs() < 1e-12, "{}", e.value);
    }

    /// An option needs an action only where it may be running: ω1 has none
    /// in observation 1, which is no fault while ω1 only starts in 0 and
    /// always ends; it is one once ω1 may start in 1, at the start or after
    /// ω0, or may go on into 1.
    #[test]
    fn an_option_needs_an_action_only_where_it_may_run() {
        let m = two_actions(2);
        let step = |beta1: f64| vec![vec![vec![(0, 1.0, 1.0)]; 2], vec![vec![(1, 1.0, beta1)], vec![]]];
        let top = |start1: f64, after0: f64| {
            vec![
                vec![Some(vec![0.5, 0.5]), Some(vec![0.5, 0.5]), Some(vec![1.0, 0.0])],
                vec![Some(vec![1.0 - start1, start1]), Some(vec![1.0 - after0, after0]), Some(vec![1.0, 0.0])],
            ]
        };
        let names = vec!["ω0".to_string(), "ω1".to_string()];
        let d = |start1, after0, beta1| Decisions { names: names.clone(), top: top(start1, after0), step: step(beta1) };
        assert!(evaluate_decisions(&m, &d(0.0, 0.0, 1.0), Solver::DenseLu).is_ok());
        for (start1, after0, beta1) in [(0.5, 0.0, 1.0), (0.0, 0.5, 1.0), (0.0, 0.0, 0.5)] {
            let e = evaluate_decisions(&m, &d(start1, after0, beta1), Solver::DenseLu).unwrap_err();
            assert!(matches!(e, EvaluateError::NoOption(_)), "{start1} {after0} {beta1}: {e}");
            assert!(e.to_string().contains("option ω1 may be running in observation"), "{e}");
        }
    }

    /// Decisions that do not fit the POMDP are refused, each way alone.
    #[test]
    fn decisions_that_do_not_fit_are_refused_each_way_alone() {
        let m = two_actions(2);
        let fits = Decisions {
            names: vec!["ω0".into()],
            top: vec![vec![Some(vec![1.0]); 2]; 2],
            step: vec![vec![vec![(0, 1.0, 1.0)]; 2]],
        };
        assert!(evaluate_decisions(&m, &fits, Solver::DenseLu).is_ok());
        let mut bad = vec![fits.clone(); 5];
        bad[0].top.pop();
        bad[1].top[1].pop();
        bad[2].step.push(vec![vec![(0, 1.0, 1.0)]; 2]);
        bad[3].step[0].pop();
        bad[4].step[0][1] = vec![(2, 1.0, 1.0)];
        for (k, d) in bad.iter().enumerate() {
            let e = evaluate_decisions(&m, d, Solver::DenseLu);
            assert!(matches!(e, Err(EvaluateError::DoesNotFit(_))), "case {k}: {e:?}");
        }
    }

    /// The best memoryless policy without OOIs, by enumeration: always the
    /// rewarding action, worth 1 / (1 − γ) = 2.
    #[test]
    fn the_best_policy_without_oois_by_hand() {
        let (v, map) = best_without_oois(&two_actions(2)).unwrap();
        assert_eq!(map, vec![0, 0]);
        assert!((v - 2.0).abs() < 1e-12, "{v}");
    }

    /// Where the best action depends on the observation, enumeration finds
    /// that map: two states, seen as observations 0 and 1, the action equal
    /// to the state paying 1, the state drawn anew each step; observation 2
    /// is never seen, so its action ties, and the first map of the
    /// enumeration (observation 0's action the fastest digit) is kept.
    #[test]
    fn the_best_policy_without_oois_follows_the_observation() {
        let m = Pomdp::parse(
            "discount: 0.5\nvalues: reward\nstates: 2\nactions: 2\nobservations: 3\n\
             T: * : 0 : 0 0.5\nT: * : 0 : 1 0.5\nT: * : 1 : 0 0.5\nT: * : 1 : 1 0.5\n\
             O: * : 0 : 0 1.0\nO: * : 1 : 1 1.0\nR: 0 : 0 : * : * 1.0\nR: 1 : 1 : * : * 1.0\n",
        )
        .unwrap();
        let (v, map) = best_without_oois(&m).unwrap();
        assert_eq!(map, vec![0, 1, 0]);
        assert!((v - 2.0).abs() < 1e-12, "{v}");
    }

    /// The dense solver takes up to DENSE_LIMIT_UNKNOWNS unknowns and
    /// refuses one more, before building anything.
    #[test]
    fn the_dense_solver_refuses_one_unknown_over_its_limit() {
        assert!(!over_dense_limit(DENSE_LIMIT_UNKNOWNS));
        assert!(over_dense_limit(DENSE_LIMIT_UNKNOWNS + 1));
        let mut c = Chain::new(DENSE_LIMIT_UNKNOWNS + 1);
        for _ in 0..c.n() {
            c.end_row();
        }
        assert!(matches!(c.solve(Solver::DenseLu, 0.9), Err(EvaluateError::TooLarge(_))));
    }

    /// Tiger with "listen, then open the door opposite the sound, then
    /// listen again": by hand, with γ = 0.95, listening pays −1 and the
    /// opening that follows pays 0.85·10 + 0.15·(−100) = −6.5 whatever the
    /// tiger (the problem resets after opening), so V_L = −1 + γ V_O and
    /// V_O = −6.5 + γ V_L: V_L = (−1 − 6.5γ) / (1 − γ²) = −7.175 / 0.0975.
    #[test]
    fn tiger_listen_then_open_by_hand() {
        let m = load("tiger").unwrap();
        // Nodes: 0 listen, 1 open-left, 2 open-right.
        let fsc = Fsc {
            nodes: 3,
            action: vec![vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0]],
            initial: vec![vec![1.0, 0.0, 0.0]; 2],
            successor: vec![
                vec![vec![0.0, 0.0, 1.0], vec![0.0, 1.0, 0.0]], // heard left → open right
                vec![vec![1.0, 0.0, 0.0]; 2],
                vec![vec![1.0, 0.0, 0.0]; 2],
            ],
        };
        let expected = (-1.0 - 6.5 * 0.95) / (1.0 - 0.95 * 0.95);
        let v = fsc_value(&m, &fsc).unwrap();
        assert!((v - expected).abs() < 1e-9, "{v} vs {expected}");
        let r = options_value(&m, &fsc.reduce()).unwrap();
        assert!((r - expected).abs() < 1e-9, "reduction {r} vs {expected}");
    }

    fn random_distribution(n: usize, rng: &mut Rng) -> Vec<f64> {
        // Some zeros, so that sparse structure is exercised too.
        let w: Vec<f64> = (0..n).map(|_| if rng.random::<f64>() < 0.2 { 0.0 } else { rng.random::<f64>() }).collect();
        let s: f64 = w.iter().sum();
        if s == 0.0 {
            let mut w = vec![0.0; n];
            w[rng.random_range(0..n)] = 1.0;
            return w;
        }
        w.iter().map(|v| v / s).collect()
    }

    /// A random POMDP, written as a `.pomdp` file in the full-matrix forms
    /// (`T: a` and `O: a` then a matrix, `R: a : s` then |S| × |Ω| values)
    /// and read back: Rust prints f64 so that it reads back exactly.
    pub(crate) fn random_pomdp(rng: &mut Rng) -> Pomdp {
        let ns = rng.random_range(1..=4);
        let na = rng.random_range(1..=3);
        let no = rng.random_range(1..=3);
        let mut text =
            format!("discount: {}\nstates: {ns}\nactions: {na}\nobservations: {no}\n", rng.random_range(0.5..0.95));
        let row = |v: &[f64]| v.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(" ") + "\n";
        for a in 0..na {
            text += &format!("T: {a}\n");
            for _ in 0..ns {
                text += &row(&random_distribution(ns, rng));
            }
            text += &format!("O: {a}\n");
            for _ in 0..ns {
                text += &row(&random_distribution(no, rng));
            }
            for s in 0..ns {
                text += &format!("R: {a} : {s}\n");
                for _ in 0..ns {
                    text += &row(&(0..no).map(|_| rng.random_range(-2.0..2.0)).collect::<Vec<_>>());
                }
            }
        }
        text += &format!("start: {}", row(&random_distribution(ns, rng)));
        Pomdp::parse(&text).unwrap_or_else(|e| panic!("{e}\n{text}"))
    }

    pub(crate) fn random_fsc(m: &Pomdp, rng: &mut Rng) -> Fsc {
        let n = rng.random_range(1..=3);
        let (na, no) = (m.actions.len(), m.observations.len());
        Fsc {
            nodes: n,
            action: (0..n).map(|_| random_distribution(na, rng)).collect(),
            initial: (0..no).map(|_| random_distribution(n, rng)).collect(),
            successor: (0..n).map(|_| (0..no).map(|_| random_distribution(n, rng)).collect()).collect(),
        }
    }

    /// Theorem 1 as a property: for 40 random POMDPs and random stochastic
    /// FSCs, the FSC and its reduction have the same exact value (to 1e-9),
    /// value iteration agrees with dense LU on both systems, and both
    /// values agree with Monte-Carlo estimates (2,000 episodes each, all 40
    /// cases) within 4.5 standard errors.
    #[test]
    fn reduction_has_the_fscs_value_on_random_pomdps() {
        let mut rng = Rng::seed_from_u64(2018);
        let mut checked = 0;
        for case in 0..40 {
            let m = random_pomdp(&mut rng);
            let fsc = random_fsc(&m, &mut rng);
            let v = fsc_value(&m, &fsc).unwrap();
            let reduction = fsc.reduce();
            let r = options_value(&m, &reduction).unwrap();
            assert!((v - r).abs() < 1e-9, "case {case}: FSC {v}, reduction {r}");
            let vi = evaluate_fsc(&m, &fsc, Solver::ValueIteration).unwrap();
            let ri = evaluate_options(&m, &reduction, Solver::ValueIteration).unwrap();
            assert!(matches!(vi.method, Method::ValueIteration { .. }) && vi.residual <= ITERATIVE_RESIDUAL);
            // The error bound of a residual: ‖V − V*‖∞ ≤ ‖r‖∞ / (1 − γ).
            let bound = ITERATIVE_RESIDUAL / (1.0 - m.discount) + 1e-12;
            assert!((vi.value - v).abs() <= bound, "case {case}: iterative {} vs dense {v}", vi.value);
            assert!((ri.value - r).abs() <= bound, "case {case}: iterative {} vs dense {r}", ri.value);
            let model = std::sync::Arc::new(m.clone());
            let steps = ((1e-6f64).ln() / m.discount.ln()).ceil() as usize;
            for which in 0..2 {
                let mut env = PomdpEnv::new(model.clone(), steps);
                let samples: Vec<f64> = (0..2000)
                    .map(|_| match which {
                        0 => fsc.run_episode(&mut env, m.discount, steps, &mut rng).unwrap(),
                        _ => reduction.run_episode(&mut env, m.discount, steps, &mut rng).unwrap(),
                    })
                    .collect();
                let mean = samples.iter().sum::<f64>() / samples.len() as f64;
                let var = samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (samples.len() - 1) as f64;
                let se = (var / samples.len() as f64).sqrt();
                assert!(
                    (mean - v).abs() <= 4.5 * se + 1e-4,
                    "case {case} ({which}): Monte Carlo {mean} ± {se}, exact {v}"
                );
                checked += 1;
            }
        }
        assert_eq!(checked, 80, "every case, the FSC and its reduction");
    }

    /// Theorem 2: on ABAB no deterministic memoryless policy over one-step
    /// options without OOIs reaches the two-node FSC's value; its reduction
    /// to options with OOIs does.
    #[test]
    fn theorem_2_on_abab() {
        let m = load("abab").unwrap();
        let fsc = Fsc::abab();
        let v = fsc_value(&m, &fsc).unwrap();
        assert!((v - 1.0 / (1.0 - 0.9)).abs() < 1e-9, "the FSC earns 1 at every step: {v}");
        let r = options_value(&m, &fsc.reduce()).unwrap();
        assert!((r - v).abs() < 1e-9);
        let (best, map) = best_without_oois(&m).unwrap();
        assert!((best - 1.0).abs() < 1e-9, "without OOIs the best is one letter forever: {best} ({map:?})");
        assert!(best < v - 8.0);
    }
}
