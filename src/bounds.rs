//! Bounds on the optimal value of an explicit [`Pomdp`]: how far a trained
//! agent is from the best any controller could do.
//!
//! - **Upper bounds** assume more information than the agent has.
//!   **QMDP** values each action as if the state became known after it:
//!   `Q(s, a) = R(s, a) + γ Σ_{s'} T(s, a, s') max_{a'} Q(s', a')`. The
//!   **fast informed bound** (FIB; Hauskrecht 2000) lets the agent know the
//!   next observation but not the state:
//!   `Q(s, a) = R(s, a) + γ Σ_x max_{a'} Σ_{s'} T(s, a, s') O(a, s', x) Q(s', a')`,
//!   never above QMDP. Both bound `V*(b) ≤ max_a Σ_s b(s) Q(s, a)`.
//! - **The lower bound** is the value of a policy: Perseus (Spaan & Vlassis
//!   2005), point-based value iteration over a set of beliefs reached from
//!   b₀ by random actions, started from the values of the blind policies
//!   ("always a", iterated up from the worst reward forever, `min R / (1 −
//!   γ)`). Each backup keeps a set of α-vectors, each the value of a policy
//!   tree, so `max_α b·α` never exceeds `V*(b)`.
//!
//! Every bound is given at b₀ (the literature's convention, whose values
//! papers publish) and after the first observation, `Σ_x P(x) V(b₀ | x)`
//! with x ~ O(a₀, s₀, ·): how `ooi`'s agents start an episode (they see an
//! observation before they act, [`crate::pomdp::PomdpEnv`]), so the value
//! to hold an agent's exact value against ([`crate::evaluate`]).
//!
//! Over a finite horizon H (`horizon`), every iteration starts from 0 and
//! runs H times: then γ may be 1.

use crate::pomdp::Pomdp;
use crate::Rng;
use rand::{Rng as _, SeedableRng};
use std::time::Instant;

mod sawtooth;
pub use sawtooth::{after, search, Progress, SearchSettings, Solution, Stop};

/// Iterations stop when no value moves by more than this.
pub const TOLERANCE: f64 = 1e-9;

/// Perseus stops when no belief of its set would gain more than this.
pub const PERSEUS_TOLERANCE: f64 = 1e-7;

/// `ooi bounds --seconds`'s default: every file of the classic collection
/// within a minute, with room to spare on a shared machine.
pub const DEFAULT_SECONDS: f64 = 30.0;

/// `ooi bounds --max-states`'s default.
pub const MAX_STATES: usize = 2000;

/// Iterations never exceed this many sweeps.
pub const MAX_ITERATIONS: usize = 100_000;

/// Which problem the bounds are for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Horizon {
    /// γ (the file's `discount`, or a value given instead).
    pub gamma: f64,
    /// `None`: infinite horizon (γ < 1); `Some(h)`: h steps.
    pub steps: Option<usize>,
}

/// Settings of the point-based lower bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PerseusSettings {
    /// Beliefs collected by random exploration from b₀.
    pub beliefs: usize,
    /// Most value-iteration stages (infinite horizon).
    pub max_iterations: usize,
    /// Seed of the exploration and of the order of backups.
    pub seed: u64,
}

impl Default for PerseusSettings {
    fn default() -> Self {
        PerseusSettings { beliefs: 1000, max_iterations: 2000, seed: 0 }
    }
}

/// A bound, at b₀ and after the first observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// At the start distribution b₀.
    pub start: f64,
    /// `Σ_x P(x) V(b₀ | x)`, the first observation seen.
    pub first_observation: f64,
}

/// The lower bound and how it was obtained.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lower {
    /// The bound.
    pub bound: Bound,
    /// Beliefs in the set.
    pub beliefs: usize,
    /// Stages of value iteration run.
    pub iterations: usize,
    /// α-vectors of the final value function.
    pub vectors: usize,
}

/// Why no bound.
#[derive(Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BoundsError {
    /// γ ≥ 1 without a finite horizon.
    #[error("an infinite-horizon bound needs a discount below 1 (it is {0}): give a horizon")]
    Discount(f64),
    /// A discount outside [0, 1].
    #[error("the discount must be in [0, 1], found {0}")]
    BadDiscount(f64),
    /// Value iteration did not settle.
    #[error("{what} did not converge in {iterations} iterations (γ = {gamma})")]
    NotConverged {
        /// Which bound.
        what: &'static str,
        /// Iterations run.
        iterations: usize,
        /// γ.
        gamma: f64,
    },
}

/// The model as the bounds read it: R(s, a) and, per action, the outcomes
/// `(s, s', x, T·O)`.
struct Model<'a> {
    m: &'a Pomdp,
    ns: usize,
    na: usize,
    no: usize,
    /// `reward[a][s]`.
    reward: Vec<Vec<f64>>,
    /// `by_observation[a][x]`: the `(s, s', T(s, a, s') O(a, s', x))`.
    by_observation: Vec<Vec<Vec<(u32, u32, f64)>>>,
}

impl<'a> Model<'a> {
    fn new(m: &'a Pomdp) -> Model<'a> {
        let (ns, na, no) = (m.states.len(), m.actions.len(), m.observations.len());
        let reward = (0..na).map(|a| (0..ns).map(|s| m.expected_reward(s, a)).collect()).collect();
        let mut by_observation = vec![vec![vec![]; no]; na];
        for (a, rows) in by_observation.iter_mut().enumerate() {
            for s in 0..ns {
                for (s2, x, p) in m.outcomes(s, a) {
                    if p > 0.0 {
                        rows[x].push((s as u32, s2 as u32, p));
                    }
                }
            }
        }
        Model { m, ns, na, no, reward, by_observation }
    }

    /// The beliefs after the first observation, with their probabilities.
    fn first_beliefs(&self) -> Vec<(f64, Vec<f64>)> {
        let mut out = vec![];
        for x in 0..self.no {
            let mut b: Vec<f64> = (0..self.ns).map(|s| self.m.start[s] * self.m.observation(0, s, x)).collect();
            let p: f64 = b.iter().sum();
            if p > 0.0 {
                b.iter_mut().for_each(|v| *v /= p);
                out.push((p, b));
            }
        }
        out
    }

    /// `max_v b·v` over `vectors`.
    fn value(vectors: &[Vec<f64>], b: &[f64]) -> f64 {
        vectors.iter().map(|v| dot(v, b)).fold(f64::NEG_INFINITY, f64::max)
    }

    fn bound(&self, vectors: &[Vec<f64>]) -> Bound {
        let first = self.first_beliefs().iter().map(|(p, b)| p * Model::value(vectors, b)).sum();
        Bound { start: Model::value(vectors, &self.m.start), first_observation: first }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn check(h: Horizon) -> Result<(), BoundsError> {
    if !(0.0..=1.0).contains(&h.gamma) {
        return Err(BoundsError::BadDiscount(h.gamma));
    }
    if h.steps.is_none() && h.gamma >= 1.0 {
        return Err(BoundsError::Discount(h.gamma));
    }
    Ok(())
}

/// Iterates `sweep` from `q` until no value moves by more than
/// [`TOLERANCE`], or `h.steps` times. An infinite-horizon iteration from 0
/// stops short of the fixed point Q*, by at most γ/(1 − γ) times the last
/// change (the operator is a γ-contraction): that much is added, so that
/// the bound stays one.
///
/// Past `deadline` (infinite horizon) it stops where it is and adds the same
/// slack, which bounds the distance to Q* after any sweep, not only the last.
fn iterate(
    what: &'static str,
    h: Horizon,
    q: &mut Vec<Vec<f64>>,
    deadline: Option<Instant>,
    mut sweep: impl FnMut(&[Vec<f64>], &mut Vec<Vec<f64>>),
) -> Result<usize, BoundsError> {
    let mut next = q.clone();
    let limit = h.steps.unwrap_or(MAX_ITERATIONS);
    for i in 1..=limit {
        sweep(q, &mut next);
        let change = q.iter().flatten().zip(next.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        std::mem::swap(q, &mut next);
        let late = deadline.is_some_and(|d| Instant::now() >= d);
        if h.steps.is_none() && (change <= TOLERANCE || late) {
            let slack = change * h.gamma / (1.0 - h.gamma);
            q.iter_mut().flatten().for_each(|v| *v += slack);
            return Ok(i);
        }
    }
    match h.steps {
        Some(n) => Ok(n),
        None => Err(BoundsError::NotConverged { what, iterations: limit, gamma: h.gamma }),
    }
}

/// The QMDP upper bound, and its vectors `Q(·, a)`.
pub fn qmdp(m: &Pomdp, h: Horizon) -> Result<(Bound, Vec<Vec<f64>>), BoundsError> {
    qmdp_until(m, h, None)
}

/// [`qmdp`], stopped at `deadline` (still a bound, looser).
pub fn qmdp_until(m: &Pomdp, h: Horizon, deadline: Option<Instant>) -> Result<(Bound, Vec<Vec<f64>>), BoundsError> {
    check(h)?;
    let model = Model::new(m);
    let mut q = vec![vec![0.0; model.ns]; model.na];
    iterate("QMDP", h, &mut q, deadline, |q, next| {
        let best: Vec<f64> =
            (0..model.ns).map(|s| (0..model.na).map(|a| q[a][s]).fold(f64::NEG_INFINITY, f64::max)).collect();
        for (a, row) in next.iter_mut().enumerate() {
            for (s, v) in row.iter_mut().enumerate() {
                *v = model.reward[a][s] + h.gamma * m.transitions(s, a).map(|(s2, p)| p * best[s2]).sum::<f64>();
            }
        }
    })?;
    Ok((model.bound(&q), q))
}

/// The fast informed upper bound, and its vectors `Q(·, a)`.
pub fn fib(m: &Pomdp, h: Horizon) -> Result<(Bound, Vec<Vec<f64>>), BoundsError> {
    fib_until(m, h, None)
}

/// [`fib`], stopped at `deadline` (still a bound, looser).
pub fn fib_until(m: &Pomdp, h: Horizon, deadline: Option<Instant>) -> Result<(Bound, Vec<Vec<f64>>), BoundsError> {
    check(h)?;
    let model = Model::new(m);
    let (ns, na) = (model.ns, model.na);
    let mut q = vec![vec![0.0; ns]; na];
    // acc[s][a']: Σ_{s'} T O Q(s', a') for one (a, x), over the states
    // `touched` that have an entry (few: a file of 5,000 states and 5,000
    // observations sets some 60,000).
    let mut acc = vec![vec![0.0; na]; ns];
    let mut seen = vec![false; ns];
    let mut touched: Vec<usize> = vec![];
    iterate("the fast informed bound", h, &mut q, deadline, |q, next| {
        for (a, row) in next.iter_mut().enumerate() {
            row.copy_from_slice(&model.reward[a]);
            for entries in &model.by_observation[a] {
                for &(s, s2, p) in entries {
                    let (s, s2) = (s as usize, s2 as usize);
                    if !seen[s] {
                        seen[s] = true;
                        touched.push(s);
                    }
                    for (a2, v) in acc[s].iter_mut().enumerate() {
                        *v += p * q[a2][s2];
                    }
                }
                // In the order states were first met: the same sums on
                // every machine.
                for &s in &touched {
                    row[s] += h.gamma * acc[s].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    acc[s].fill(0.0);
                    seen[s] = false;
                }
                touched.clear();
            }
        }
    })?;
    Ok((model.bound(&q), q))
}

/// Beliefs reached from b₀ (and from b₀ after each first observation) by
/// uniformly random actions, restarting every `1 / (1 − γ)` steps (at most
/// 100), distinct to 1e-9, `n` at most.
fn explore(model: &Model, h: Horizon, n: usize, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut set: Vec<Vec<f64>> = vec![model.m.start.clone()];
    set.extend(model.first_beliefs().into_iter().map(|(_, b)| b));
    let restart = match h.steps {
        Some(s) => s.max(1),
        None => ((1.0 / (1.0 - h.gamma)).ceil() as usize).clamp(1, 100),
    };
    let starts = set.len();
    let mut b = set[0].clone();
    let mut next = vec![0.0; model.ns];
    let mut support: Vec<usize> = vec![];
    let mut attempts = 0;
    while set.len() < n && attempts < 20 * n {
        attempts += 1;
        if attempts % restart == 0 {
            b = set[rng.random_range(0..starts)].clone();
        }
        let a = rng.random_range(0..model.na);
        // x with probability P(x | b, a), then b' ∝ Σ_s b(s) T O, built on
        // its support only.
        let u: f64 = rng.random();
        let mut acc = 0.0;
        let mut chosen = None;
        for (x, entries) in model.by_observation[a].iter().enumerate() {
            for &s2 in &support {
                next[s2] = 0.0;
            }
            support.clear();
            let mut px = 0.0;
            for &(s, s2, p) in entries {
                let (s, s2) = (s as usize, s2 as usize);
                if b[s] != 0.0 {
                    if next[s2] == 0.0 {
                        support.push(s2);
                    }
                    next[s2] += b[s] * p;
                    px += b[s] * p;
                }
            }
            acc += px;
            if px > 0.0 && (u < acc || x + 1 == model.no) {
                chosen = Some(px);
                break;
            }
        }
        let Some(px) = chosen else { continue };
        b.fill(0.0);
        for &s2 in &support {
            b[s2] = next[s2] / px;
        }
        if !set.iter().any(|c| c.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9)) {
            set.push(b.clone());
        }
    }
    set
}

/// The point-based backup at `b` of the value function `vectors`: the best
/// action's `R(·, a) + γ Σ_x g_{a,x}`, `g_{a,x}(s) = Σ_{s'} T O α(s')` of the
/// α best at b's successor after (a, x).
fn backup(model: &Model, gamma: f64, vectors: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let mut best: Option<(f64, Vec<f64>)> = None;
    let mut tau = vec![0.0; model.ns];
    // τ's non-zero states: successors are few, states many (Tag: 870).
    let mut support: Vec<usize> = vec![];
    for a in 0..model.na {
        let mut alpha = model.reward[a].clone();
        for entries in &model.by_observation[a] {
            if entries.is_empty() {
                continue;
            }
            // τ(b, a, x), unnormalised: argmax_α α·τ is the α of b'.
            for &s2 in &support {
                tau[s2] = 0.0;
            }
            support.clear();
            for &(s, s2, p) in entries {
                let (s, s2) = (s as usize, s2 as usize);
                if b[s] != 0.0 {
                    if tau[s2] == 0.0 {
                        support.push(s2);
                    }
                    tau[s2] += b[s] * p;
                }
            }
            // Every (a, x) adds some α's g, even one b cannot reach: the
            // new vector must be a plan's value in every state to bound.
            let k = (0..vectors.len())
                .map(|k| (k, support.iter().map(|&j| vectors[k][j] * tau[j]).sum::<f64>()))
                .fold((0, f64::NEG_INFINITY), |acc, (k, v)| if v > acc.1 { (k, v) } else { acc });
            let v = &vectors[k.0];
            for &(s, s2, p) in entries {
                alpha[s as usize] += gamma * p * v[s2 as usize];
            }
        }
        let value = dot(&alpha, b);
        if best.as_ref().is_none_or(|(v, _)| value > *v) {
            best = Some((value, alpha));
        }
    }
    best.expect("at least one action").1
}

/// The values of the blind policies, "always a" for each action a
/// (Hauskrecht 2000): α_a = R(·, a) + γ T_a α_a, iterated up from `start`
/// (the worst reward forever), so that every iterate stays below the
/// policy's value, hence below V*. Where γ is near 1 they start Perseus far
/// above `start` (after 2,000 stages from `start` alone, 0.999²⁰⁰⁰ = 13.5%
/// of it would be left).
fn blind(model: &Model, m: &Pomdp, gamma: f64, start: f64) -> Vec<Vec<f64>> {
    (0..model.na)
        .map(|a| {
            let mut v = vec![start; model.ns];
            for _ in 0..MAX_ITERATIONS {
                let next: Vec<f64> = (0..model.ns)
                    .map(|s| model.reward[a][s] + gamma * m.transitions(s, a).map(|(s2, p)| p * v[s2]).sum::<f64>())
                    .collect();
                let change = next.iter().zip(&v).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
                v = next;
                if change <= TOLERANCE {
                    break;
                }
            }
            v
        })
        .collect()
}

/// Perseus's lower bound.
pub fn perseus(m: &Pomdp, h: Horizon, settings: PerseusSettings) -> Result<Lower, BoundsError> {
    check(h)?;
    let model = Model::new(m);
    Ok(perseus_on(&model, h, settings, None).0)
}

/// Perseus's lower bound and its α-vectors, stopped at `deadline`.
pub fn perseus_vectors(
    m: &Pomdp,
    h: Horizon,
    settings: PerseusSettings,
    deadline: Option<Instant>,
) -> Result<(Lower, Vec<Vec<f64>>), BoundsError> {
    check(h)?;
    Ok(perseus_on(&Model::new(m), h, settings, deadline))
}

/// Perseus on `model`, and its α-vectors. Past `deadline` (infinite
/// horizon) it stops within a stage, keeping the vectors of the stage before
/// and those of the stage begun: each is a policy's value.
fn perseus_on(
    model: &Model,
    h: Horizon,
    settings: PerseusSettings,
    deadline: Option<Instant>,
) -> (Lower, Vec<Vec<f64>>) {
    let m = model.m;
    let mut rng = Rng::seed_from_u64(settings.seed);
    let beliefs = explore(model, h, settings.beliefs.max(1), &mut rng);
    // The worst reward forever (infinite horizon) or nothing yet (finite).
    let start = match h.steps {
        Some(_) => 0.0,
        None => model.reward.iter().flatten().copied().fold(f64::INFINITY, f64::min) / (1.0 - h.gamma),
    };
    let mut vectors = match h.steps {
        Some(_) => vec![vec![start; model.ns]],
        None => blind(model, m, h.gamma, start),
    };
    let stages = h.steps.unwrap_or(settings.max_iterations);
    let mut values: Vec<f64> = beliefs.iter().map(|b| Model::value(&vectors, b)).collect();
    let mut iterations = 0;
    let late = || h.steps.is_none() && deadline.is_some_and(|d| Instant::now() >= d);
    for _ in 0..stages {
        if late() {
            break;
        }
        iterations += 1;
        let mut next: Vec<Vec<f64>> = vec![];
        let mut next_values = vec![f64::NEG_INFINITY; beliefs.len()];
        // Beliefs whose value the new function does not yet reach.
        let mut open: Vec<usize> = (0..beliefs.len()).collect();
        while !open.is_empty() {
            if late() {
                // The stage cut short: its vectors beside the previous ones.
                next.append(&mut vectors);
                next_values = beliefs.iter().map(|b| Model::value(&next, b)).collect();
                break;
            }
            let i = open[rng.random_range(0..open.len())];
            let mut alpha = backup(model, h.gamma, &vectors, &beliefs[i]);
            // Finite horizon: every belief is backed up (exact stages).
            if h.steps.is_none() && dot(&alpha, &beliefs[i]) < values[i] {
                let k = (0..vectors.len())
                    .max_by(|&x, &y| dot(&vectors[x], &beliefs[i]).total_cmp(&dot(&vectors[y], &beliefs[i])))
                    .expect("vectors");
                alpha = vectors[k].clone();
            }
            for (j, b) in beliefs.iter().enumerate() {
                next_values[j] = next_values[j].max(dot(&alpha, b));
            }
            next.push(alpha);
            open.retain(|&j| j != i && (h.steps.is_some() || next_values[j] < values[j]));
        }
        let change = next_values.iter().zip(&values).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        vectors = next;
        values = next_values;
        // A stage may improve no belief by chance (Perseus backs up only
        // until each is reached): it stops only when no belief's backup
        // would gain more than the tolerance, its Bellman residual on B.
        if h.steps.is_none() && change <= PERSEUS_TOLERANCE {
            let gain = beliefs
                .iter()
                .zip(&values)
                .map(|(b, &v)| dot(&backup(model, h.gamma, &vectors, b), b) - v)
                .fold(0.0, f64::max);
            if gain <= PERSEUS_TOLERANCE {
                break;
            }
        }
    }
    let lower = Lower { bound: model.bound(&vectors), beliefs: beliefs.len(), iterations, vectors: vectors.len() };
    (lower, vectors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::tests::{random_fsc, random_pomdp};

    fn infinite(m: &Pomdp) -> Horizon {
        Horizon { gamma: m.discount, steps: None }
    }

    /// Tiger at γ = 0.95 from the uniform belief: the optimum published for
    /// `tiger.95.pomdp` is 19.37; the lower bound is within 1% of it, and
    /// below both upper bounds.
    #[test]
    fn tiger_lower_bound_is_within_one_percent_of_the_optimum() {
        let m = crate::pomdp::load("tiger").unwrap();
        let l = perseus(&m, infinite(&m), PerseusSettings::default()).unwrap();
        assert!((l.bound.start - 19.37).abs() <= 0.01 * 19.37, "{l:?}");
        let (q, _) = qmdp(&m, infinite(&m)).unwrap();
        let (f, _) = fib(&m, infinite(&m)).unwrap();
        assert!(l.bound.start <= f.start && f.start <= q.start, "{l:?} {f:?} {q:?}");
    }

    /// Tiger's optimum pinned without the literature: a fine grid over the
    /// belief segment, values between grid points interpolated linearly,
    /// iterated from the best reward forever, stays above V* (V* is convex,
    /// so a chord lies above it, and the backup keeps an upper bound one);
    /// at the uniform belief it meets Perseus's lower bound to 0.01.
    #[test]
    fn tiger_optimum_is_pinned_between_perseus_and_a_belief_grid() {
        let m = crate::pomdp::load("tiger").unwrap();
        let (g, n) = (m.discount, 2000usize);
        let r_max = (0..2)
            .flat_map(|s| (0..3).map(move |a| (s, a)))
            .map(|(s, a)| m.expected_reward(s, a))
            .fold(f64::MIN, f64::max);
        let mut u = vec![r_max / (1.0 - g); n + 1];
        let interp = |u: &[f64], p: f64| {
            let x = p * n as f64;
            let i = (x.floor() as usize).min(n - 1);
            let t = x - i as f64;
            u[i] * (1.0 - t) + u[i + 1] * t
        };
        for _ in 0..2000 {
            let next: Vec<f64> = (0..=n)
                .map(|i| {
                    let b = [i as f64 / n as f64, 1.0 - i as f64 / n as f64];
                    (0..3)
                        .map(|a| {
                            let mut v = b[0] * m.expected_reward(0, a) + b[1] * m.expected_reward(1, a);
                            for x in 0..2 {
                                // b'(s') ∝ Σ_s b(s) T(s, a, s') O(a, s', x).
                                let w: Vec<f64> = (0..2)
                                    .map(|s2| {
                                        (0..2).map(|s| b[s] * m.transition(s, a, s2)).sum::<f64>()
                                            * m.observation(a, s2, x)
                                    })
                                    .collect();
                                let px = w[0] + w[1];
                                if px > 0.0 {
                                    v += g * px * interp(&u, w[0] / px);
                                }
                            }
                            v
                        })
                        .fold(f64::MIN, f64::max)
                })
                .collect();
            let change = next.iter().zip(&u).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            u = next;
            if change < 1e-10 {
                break;
            }
        }
        let upper = u[n / 2];
        let lower = perseus(&m, infinite(&m), PerseusSettings::default()).unwrap().bound.start;
        assert!(lower <= upper + 1e-9 && upper - lower < 0.01, "lower {lower}, grid upper {upper}");
        assert!((lower - 19.37).abs() < 0.01, "{lower}");
    }

    /// Two steps of Tiger undiscounted, worked by hand. Optimum −2: listen
    /// twice (listening then opening the door not heard is −1 + 0.85·10 −
    /// 0.15·100 = −7.5; opening first is −45). QMDP: listen, then the state
    /// is known and the right door pays 10: 9. FIB: after listening the
    /// state stays and one observation follows each, so it is QMDP's 9
    /// (opening first: −100 or 10, then an uninformed −1 at best: −46).
    #[test]
    fn two_steps_of_tiger_as_worked_by_hand() {
        let m = crate::pomdp::load("tiger").unwrap();
        let h = Horizon { gamma: 1.0, steps: Some(2) };
        let (q, _) = qmdp(&m, h).unwrap();
        let (f, _) = fib(&m, h).unwrap();
        let l = perseus(&m, h, PerseusSettings::default()).unwrap();
        assert!((q.start - 9.0).abs() < 1e-12, "{q:?}");
        assert!((f.start - 9.0).abs() < 1e-12, "{f:?}");
        assert!((l.bound.start + 2.0).abs() < 1e-12, "{l:?}");
        assert_eq!(l.iterations, 2);
        // One step: the best immediate reward, listening's −1, for all three.
        let h = Horizon { gamma: 1.0, steps: Some(1) };
        assert!((qmdp(&m, h).unwrap().0.start + 1.0).abs() < 1e-12);
        assert!((perseus(&m, h, PerseusSettings::default()).unwrap().bound.start + 1.0).abs() < 1e-12);
    }

    /// ABAB's optimum (alternate forever: every step pays 1) is reached by
    /// the lower bound and equals the upper ones.
    #[test]
    fn abab_bounds_meet_at_the_optimum() {
        let m = crate::pomdp::load("abab").unwrap();
        let (q, _) = qmdp(&m, infinite(&m)).unwrap();
        let l = perseus(&m, infinite(&m), PerseusSettings::default()).unwrap();
        assert!((q.start - l.bound.start).abs() < 1e-5, "{q:?} {l:?}");
    }

    /// Over 40 random POMDPs: lower ≤ FIB ≤ QMDP at b₀ and after the first
    /// observation, and every random FSC's exact value (and so its
    /// Theorem 1 reduction's) is at most the upper bounds after the first
    /// observation, how an FSC's episode starts, and is no proof against
    /// the lower bound (which is the value of one policy among many).
    #[test]
    fn bounds_are_ordered_and_hold_every_fsc_on_random_pomdps() {
        let mut rng = Rng::seed_from_u64(25);
        for case in 0..40 {
            let m = random_pomdp(&mut rng);
            let h = infinite(&m);
            let (q, _) = qmdp(&m, h).unwrap();
            let (f, _) = fib(&m, h).unwrap();
            let l = perseus(&m, h, PerseusSettings { beliefs: 200, ..Default::default() }).unwrap().bound;
            let eps = 1e-7;
            for (lo, fi, qm) in
                [(l.start, f.start, q.start), (l.first_observation, f.first_observation, q.first_observation)]
            {
                assert!(lo <= fi + eps && fi <= qm + eps, "case {case}: {lo} {fi} {qm}");
            }
            for _ in 0..5 {
                let fsc = random_fsc(&m, &mut rng);
                let v = crate::evaluate::fsc_value(&m, &fsc).unwrap();
                assert!(v <= f.first_observation + eps, "case {case}: FSC {v} above FIB {}", f.first_observation);
                assert!(v <= q.first_observation + eps, "case {case}: FSC {v} above QMDP {}", q.first_observation);
            }
        }
    }

    /// The shipped FSCs, and Tag's uniform controller, under the upper
    /// bounds of their POMDPs.
    #[test]
    fn shipped_fscs_are_under_the_upper_bounds() {
        let dir = env!("CARGO_MANIFEST_DIR");
        for (pomdp, fsc) in [
            ("tiger", "fscs/tiger-listen-open.toml"),
            ("abab", "fscs/abab.toml"),
            ("tests/data/pomdp/tag.pomdp", "tests/data/pomdp/tag-uniform.toml"),
        ] {
            let path = |p: &str| if p.contains('/') { format!("{dir}/{p}") } else { p.to_string() };
            let m = crate::pomdp::load(&path(pomdp)).unwrap();
            let v = crate::evaluate::fsc_value(&m, &crate::fsc::Fsc::load(&path(fsc)).unwrap()).unwrap();
            let (q, _) = qmdp(&m, infinite(&m)).unwrap();
            let (f, _) = fib(&m, infinite(&m)).unwrap();
            assert!(
                v <= f.first_observation + 1e-9 && f.first_observation <= q.first_observation + 1e-9,
                "{fsc}: {v} {f:?} {q:?}"
            );
        }
    }

    /// lower ≤ FIB ≤ QMDP on every `.pomdp` file of the crate and its tests
    /// (5,000 states and observations in `large-sparse.pomdp`).
    #[test]
    fn bounds_are_ordered_on_every_file() {
        let dir = env!("CARGO_MANIFEST_DIR");
        let mut files: Vec<std::path::PathBuf> = vec![];
        for d in ["pomdps", "tests/data", "tests/data/pomdp"] {
            for e in std::fs::read_dir(format!("{dir}/{d}")).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "pomdp") {
                    files.push(p);
                }
            }
        }
        files.sort();
        assert!(files.len() >= 12, "{files:?}");
        for f in &files {
            let m = crate::pomdp::load(f.to_str().unwrap()).unwrap();
            let h = infinite(&m);
            let (q, _) = qmdp(&m, h).unwrap();
            let (fi, _) = fib(&m, h).unwrap();
            let l = perseus(&m, h, PerseusSettings { beliefs: 100, max_iterations: 300, seed: 1 }).unwrap().bound;
            for (lo, f2, qm) in
                [(l.start, fi.start, q.start), (l.first_observation, fi.first_observation, q.first_observation)]
            {
                assert!(lo <= f2 + 1e-9 && f2 <= qm + 1e-9, "{}: {lo} {f2} {qm}", f.display());
            }
        }
    }

    /// Stopped at a deadline already past, QMDP and FIB keep their first
    /// sweep, `Q = R`, and add the contraction's slack for a last change of
    /// 100 (Tiger's largest |R|): 100·γ/(1 − γ) = 1,900, so listening's
    /// −1 + 1,900 at b₀ and after x₀, above the converged 189 and 87.18.
    #[test]
    fn a_bound_stopped_at_its_deadline_adds_the_slack_of_its_last_sweep() {
        let m = crate::pomdp::load("tiger").unwrap();
        let now = Some(Instant::now());
        for (b, q) in [qmdp_until(&m, infinite(&m), now).unwrap(), fib_until(&m, infinite(&m), now).unwrap()] {
            let slack = 100.0 * 0.95 / (1.0 - 0.95);
            for v in [b.start, b.first_observation] {
                assert!((v - (slack - 1.0)).abs() < 1e-9, "{b:?}");
            }
            assert!((q[1][0] - (slack - 100.0)).abs() < 1e-9 && (q[1][1] - (slack + 10.0)).abs() < 1e-9, "{q:?}");
        }
    }

    /// A chain of 30 states walked by its one action, observation 0 always
    /// (1 never): the beliefs explored are b₀ = e₀ (twice: b₀ and b₀ after
    /// x₀) and e₁ … e_k, each walk k steps from b₀, k = 1/(1 − γ) (4 at
    /// γ = 0.75) or the horizon H.
    #[test]
    fn exploration_restarts_every_one_over_one_minus_gamma_steps() {
        let mut text =
            "discount: 0.75\nstates: 30\nactions: 1\nobservations: 2\nstart: 0\nO: * : * : 0 1.0\n".to_string();
        for s in 0..30 {
            text += &format!("T: 0 : {s} : {} 1.0\nR: 0 : {s} : * : * 0\n", (s + 1).min(29));
        }
        let m = Pomdp::parse(&text).unwrap();
        let model = Model::new(&m);
        for (h, k) in [(infinite(&m), 4), (Horizon { gamma: 1.0, steps: Some(6) }, 6)] {
            let set = explore(&model, h, 100, &mut Rng::seed_from_u64(0));
            // Each belief a corner e_i, given by its i.
            let at: Vec<usize> = set.iter().map(|b| b.iter().position(|&p| p == 1.0).unwrap()).collect();
            assert!(set.iter().all(|b| b.iter().sum::<f64>() == 1.0), "{set:?}");
            assert_eq!(at, [0].into_iter().chain(0..=k).collect::<Vec<_>>(), "{h:?}");
        }
    }

    /// Tiger's beliefs explored are Bayes' rule's: each sums to 1, and its
    /// odds are (0.85/0.15)^k for an integer k (k listens heard more on
    /// the left than on the right since the last door opened).
    #[test]
    fn tiger_beliefs_explored_follow_bayes_rule() {
        let m = crate::pomdp::load("tiger").unwrap();
        let set = explore(&Model::new(&m), infinite(&m), 30, &mut Rng::seed_from_u64(0));
        // Deeper than b₀, b₀ after x₀ and one listen more (5 beliefs).
        assert!(set.len() > 5, "{set:?}");
        for b in &set {
            let k = (b[0] / b[1]).ln() / (0.85f64 / 0.15).ln();
            assert!((b[0] + b[1] - 1.0).abs() < 1e-12 && (k - k.round()).abs() < 1e-6, "{b:?}");
        }
    }

    /// Exploration stops at n beliefs, or after 20 n attempts. Of 40
    /// actions one walks a chain of 50 states and 39 stay: each attempt
    /// draws its action and then the u of its observation, and only the
    /// walking action finds a new belief. With n = 10 the set holds b₀ twice
    /// and one belief per walking step in the first 200 draws, for a seed
    /// where those steps are fewer than 8 and the 201st draw would walk.
    #[test]
    fn exploration_stops_at_n_beliefs_or_twenty_n_attempts() {
        let na = 40;
        let mut text = format!("discount: 1\nstates: 50\nactions: {na}\nobservations: 1\nstart: 0\nO: * : * : 0 1.0\n");
        for s in 0..50 {
            text += &format!("T: 0 : {s} : {} 1.0\n", (s + 1).min(49));
            for a in 1..na {
                text += &format!("T: {a} : {s} : {s} 1.0\n");
            }
        }
        let m = Pomdp::parse(&text).unwrap();
        let model = Model::new(&m);
        // No restart within the attempts (it would draw a start).
        let h = Horizon { gamma: 1.0, steps: Some(1000) };
        let walks = |seed: u64, attempts: usize| {
            let mut rng = Rng::seed_from_u64(seed);
            (0..attempts)
                .filter(|_| {
                    let a = rng.random_range(0..na);
                    let _u: f64 = rng.random();
                    a == 0
                })
                .count()
        };
        let n = 10;
        let seed = (0..).find(|&s| walks(s, 20 * n) + 2 < n && walks(s, 20 * n + 1) > walks(s, 20 * n)).unwrap();
        let set = explore(&model, h, n, &mut Rng::seed_from_u64(seed));
        assert_eq!(set.len(), 2 + walks(seed, 20 * n), "seed {seed}");
        assert!(walks(seed, n + 20) < walks(seed, 20 * n), "seed {seed}: the budget matters");
        // Enough walking: n beliefs exactly.
        let seed = (0..).find(|&s| walks(s, 20 * n) + 2 > n).unwrap();
        assert_eq!(explore(&model, h, n, &mut Rng::seed_from_u64(seed)).len(), n, "seed {seed}");
    }

    /// The point-based backup at e₀ of two states that stay where they are,
    /// γ = 1/2: from the vectors (0, 0) and (0, 2), which tie at e₀, each
    /// action adds the first's, so action 0 (rewards 1, 0) gives (1, 0) and
    /// action 1 (rewards 1, 4) gives (1, 4); they tie at e₀ too, and the
    /// first action's vector is the backup: ties are kept first.
    #[test]
    fn a_backup_keeps_the_first_of_tying_vectors_and_actions() {
        let text = "discount: 0.5\nstates: 2\nactions: 2\nobservations: 1\nstart: 0\nT: * identity\n\
                    O: * : * : 0 1.0\nR: * : 0 : * : * 1\nR: 1 : 1 : * : * 4\n";
        let m = Pomdp::parse(text).unwrap();
        let alpha = backup(&Model::new(&m), 0.5, &[vec![0.0, 0.0], vec![0.0, 2.0]], &[1.0, 0.0]);
        assert_eq!(alpha, [1.0, 0.0]);
    }

    /// Perseus stopped before its first stage keeps the blind policies'
    /// values. Tiger's, by hand: always listening −1/(1 − γ) = −20; always
    /// opening the left door −100 or 10 now, then the door's average −45
    /// forever after the reset: −900 on average, so −955 and −845.
    #[test]
    fn perseus_stopped_at_once_keeps_the_blind_policies() {
        let m = crate::pomdp::load("tiger").unwrap();
        let (l, v) = perseus_vectors(&m, infinite(&m), PerseusSettings::default(), Some(Instant::now())).unwrap();
        assert_eq!((l.iterations, l.vectors), (0, 3));
        for (v, want) in v.iter().zip([[-20.0, -20.0], [-955.0, -845.0], [-845.0, -955.0]]) {
            assert!(v.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-6), "{v:?}");
        }
        assert!((l.bound.start + 20.0).abs() < 1e-6, "{l:?}");
    }

    /// At γ = 1 − 10⁻⁵ the blind iteration stops at its limit short of the
    /// values; iterated up from the worst reward forever, −1/(1 − γ), it
    /// stays below them. One state, action 0 paying 0 (value 0, reached
    /// as −10⁵·γ^k after k = 100,000 sweeps: −10⁵/e), action 1 paying −1
    /// (value −10⁵, its start).
    #[test]
    fn blind_values_stay_below_the_policies_when_the_iteration_is_cut() {
        let text = "discount: 0.99999\nstates: 1\nactions: 2\nobservations: 1\nT: * identity\nO: * : * : 0 1.0\n\
                    R: 1 : * : * : * -1\n";
        let m = Pomdp::parse(text).unwrap();
        let (_, v) = perseus_vectors(&m, infinite(&m), PerseusSettings::default(), Some(Instant::now())).unwrap();
        let cut = -1e5 * 0.99999f64.powi(MAX_ITERATIONS as i32);
        assert!((cut + 1e5 / std::f64::consts::E).abs() < 1.0 && (v[0][0] - cut).abs() < 1e-3, "{v:?}");
        assert!((v[1][0] + 1e5).abs() < 1e-6, "{v:?}");
    }

    /// Perseus's invariant: no belief of its set loses value from one stage
    /// to the next (a backup that would lose at its belief is replaced by
    /// the old vector best there). Over Tiger, `rounding.pomdp` and 20
    /// random POMDPs, the value after k stages at each belief of the set
    /// (the same set: the same seed explores first) never falls as k grows.
    #[test]
    fn perseus_never_lowers_a_belief_of_its_set() {
        let mut rng = Rng::seed_from_u64(41);
        let rounding = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pomdp/rounding.pomdp");
        let models: Vec<Pomdp> = ["tiger", rounding]
            .into_iter()
            .map(|f| crate::pomdp::load(f).unwrap())
            .chain((0..20).map(|_| random_pomdp(&mut rng)))
            .collect();
        for (case, m) in models.iter().enumerate() {
            let h = infinite(m);
            let settings = |k| PerseusSettings { beliefs: 200, max_iterations: k, seed: 2 };
            let set = explore(&Model::new(m), h, 200, &mut Rng::seed_from_u64(2));
            let mut before = vec![f64::NEG_INFINITY; set.len()];
            for k in 0..20 {
                let (_, v) = perseus_vectors(m, h, settings(k), None).unwrap();
                for (j, b) in set.iter().enumerate() {
                    let now = Model::value(&v, b);
                    assert!(now >= before[j] - 1e-12, "case {case}, stage {k}, belief {j}: {now} < {}", before[j]);
                    before[j] = now;
                }
            }
        }
    }

    /// One state paying 1 at γ = ½: the blind policy's value, 2, is V*.
    /// Perseus's first stage reaches both beliefs of its set (b₀ and b₀
    /// after x₀, the same) with one backup, which ties (2 = 1 + ½·2, so a
    /// tie counts as reached), changes nothing and would gain nothing
    /// anywhere: it stops there, one stage, one vector.
    #[test]
    fn perseus_stops_at_the_first_stage_that_gains_nothing() {
        let text = "discount: 0.5\nstates: 1\nactions: 1\nobservations: 1\nT: * identity\nO: * : * : 0 1.0\n\
                    R: * : * : * : * 1\n";
        let m = Pomdp::parse(text).unwrap();
        let l = perseus(&m, infinite(&m), PerseusSettings::default()).unwrap();
        assert_eq!((l.bound.start, l.bound.first_observation), (2.0, 2.0));
        assert_eq!((l.beliefs, l.iterations, l.vectors), (2, 1, 1), "{l:?}");
    }

    /// A backup that ties with the value at its belief is kept (Spaan &
    /// Vlassis: the old vector replaces it only if it loses there). Two
    /// states that stay, one observation, γ = 0, action 0 paying 1 in state
    /// 0 and action 1 in state 1: the blind vectors (1, 0) and (0, 1) tie
    /// at b₀ = (½, ½), the backup there is action 0's (1, 0), tying too,
    /// and it is the one vector Perseus ends with.
    #[test]
    fn a_backup_that_ties_at_its_belief_is_kept() {
        let text = "discount: 0\nstates: 2\nactions: 2\nobservations: 1\nT: * identity\nO: * : * : 0 1.0\n\
                    R: 0 : 0 : * : * 1\nR: 1 : 1 : * : * 1\n";
        let m = Pomdp::parse(text).unwrap();
        let (l, v) = perseus_vectors(&m, infinite(&m), PerseusSettings::default(), None).unwrap();
        assert_eq!((l.bound.start, l.iterations), (0.5, 1), "{l:?}");
        assert_eq!(v, [[1.0, 0.0]]);
    }

    /// Over a horizon every stage is run, even once the values stop
    /// changing: 1 in state 0 and then nothing in state 1, forever; the
    /// value is 1 for every horizon H, after H stages.
    #[test]
    fn perseus_runs_every_stage_of_a_horizon() {
        let text = "discount: 1\nstates: 2\nactions: 1\nobservations: 1\nstart: 0\nT: * : * : 1 1.0\n\
                    O: * : * : 0 1.0\nR: * : 0 : * : * 1\n";
        let m = Pomdp::parse(text).unwrap();
        for steps in [1, 2, 5] {
            let l = perseus(&m, Horizon { gamma: 1.0, steps: Some(steps) }, PerseusSettings::default()).unwrap();
            assert_eq!((l.bound.start, l.iterations), (1.0, steps), "{l:?}");
        }
    }

    #[test]
    fn bad_discounts_are_refused() {
        let m = crate::pomdp::load("tiger").unwrap();
        let h = Horizon { gamma: 1.0, steps: None };
        assert_eq!(qmdp(&m, h).unwrap_err(), BoundsError::Discount(1.0));
        let h = Horizon { gamma: 1.5, steps: Some(3) };
        assert_eq!(fib(&m, h).unwrap_err(), BoundsError::BadDiscount(1.5));
    }
}
