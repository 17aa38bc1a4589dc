//! `ooi solve`: a K-node finite state controller found from the model, and
//! its Theorem 1 options with OOIs as an experiment file.
//!
//! **The method.** Three steps, all valued by the exact evaluation of
//! [`crate::evaluate::fsc_value`]:
//!
//! 1. *The point-based policy's graph.* Perseus's α-vectors
//!    ([`crate::bounds::perseus_vectors`]) give a greedy policy on beliefs;
//!    the beliefs it reaches from the first observation's are weighed by
//!    their discounted visits, the K heaviest become nodes (each takes the
//!    greedy action at its belief and moves to the node nearest, in L1, to
//!    its successor belief), and one node's belief is swapped for another
//!    candidate while the exact value gains.
//! 2. *Gradient ascent on the exact value*, from random softmax logits of ψ,
//!    η and η⁰: `J = cᵀ V` with `V = r + P V` on (state, node), whose
//!    gradient costs one more solve, for the occupancy `w = (I − Pᵀ)⁻¹ c`:
//!    `∂J/∂ψ(n, a) = Σ_s w(s, n) [R(s, a) + γ Σ_{x, n'} η(n, x, n') G(s, a, x, n')]`,
//!    `∂J/∂η(n, x, n') = γ Σ_s w(s, n) Σ_a ψ(n, a) G(s, a, x, n')`,
//!    `∂J/∂η⁰(x, n) = Σ_s b₀(s) O(a₀, s, x) V(s, n)`, with
//!    `G(s, a, x, n') = Σ_{s'} T(s, a, s') O(a, s', x) V(s', n')` (Meuleau et
//!    al. 1999). Adam, then the most likely action and successors.
//! 3. *A local search* on each deterministic controller: one entry changed
//!    at a time (ψ(n), η(n, x), η⁰(x)), the change kept when the exact value
//!    gains. Restarts of 2–3 until the time is spent; the best is kept.
//!
//! **Why.** It needs nothing but the exact evaluation the crate already
//! has; the printed value is exact (what `ooi evaluate --fsc` computes); and
//! a deterministic controller is what an experiment file can write: one-step
//! options with an action per observation, and OOIs (from the option that
//! ended, and by observation) that leave exactly the controller's choice.
//! Gradient ascent alone stalls in local optima (on Tiger, "listen
//! forever", −20); the point-based graph starts near the optimum when K
//! covers the beliefs the optimal policy visits. Bounded policy iteration
//! (Poupart & Boutilier 2003) would need a linear-program solver, which the
//! crate has not.
//!
//! On Tiger (γ = 0.95) five nodes reach 21.4435, the optimum after the
//! first observation (the sawtooth bound closes on it); no deterministic
//! controller of four nodes beats −14.82 (all 85 million enumerated once:
//! both doors and the "undecided" belief need a node each, beside the two
//! leaning beliefs).

use crate::fsc::Fsc;
use crate::pomdp::Pomdp;
use crate::Rng;
use nalgebra::{DMatrix, DVector};
use rand::{Rng as _, SeedableRng};
use std::time::Instant;

/// Settings of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    /// Nodes of the controller.
    pub nodes: usize,
    /// Wall time, in seconds (a restart cut short still gives its rounded
    /// controller).
    pub seconds: f64,
    /// Seed of the random starts.
    pub seed: u64,
    /// Steps of gradient ascent per restart.
    pub steps: usize,
}

impl Default for SolveSettings {
    fn default() -> Self {
        SolveSettings { nodes: 4, seconds: 10.0, seed: 0, steps: 300 }
    }
}

/// The controller found, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Solved {
    /// The deterministic controller.
    pub fsc: Fsc,
    /// Its exact value ([`crate::evaluate::fsc_value`]).
    pub value: f64,
    /// Restarts run.
    pub restarts: usize,
}

/// Why no controller.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SolveError {
    /// `nodes` is 0.
    #[error("a controller needs at least 1 node")]
    NoNodes,
    /// The problem is too large for dense solves.
    #[error("{0}")]
    TooLarge(String),
    /// The exact evaluation failed.
    #[error(transparent)]
    Evaluate(#[from] crate::evaluate::EvaluateError),
}

/// The most unknowns (|S|·K) the dense solves of the gradient take.
pub const MAX_UNKNOWNS: usize = 2000;

/// The model read once: R(s, a), the outcomes `(s', x, T·O)` of (s, a), and
/// the first observation's weights `b₀(s) O(a₀, s, x)`.
struct Model {
    ns: usize,
    na: usize,
    no: usize,
    gamma: f64,
    reward: Vec<Vec<f64>>,
    outcomes: Vec<Vec<Vec<(usize, usize, f64)>>>,
    first: Vec<(usize, usize, f64)>,
}

impl Model {
    fn new(m: &Pomdp) -> Model {
        let (ns, na, no) = (m.states.len(), m.actions.len(), m.observations.len());
        let reward = (0..ns).map(|s| (0..na).map(|a| m.expected_reward(s, a)).collect()).collect();
        let outcomes = (0..ns).map(|s| (0..na).map(|a| m.outcomes(s, a).collect()).collect()).collect();
        let first = (0..ns)
            .flat_map(|s| m.observation_probabilities(0, s).map(move |(x, p)| (s, x, p)))
            .map(|(s, x, p)| (s, x, p * m.start[s]))
            .filter(|e| e.2 > 0.0)
            .collect();
        Model { ns, na, no, gamma: m.discount, reward, outcomes, first }
    }
}

fn softmax(logits: &[f64]) -> Vec<f64> {
    let top = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = logits.iter().map(|l| (l - top).exp()).collect();
    let s: f64 = e.iter().sum();
    e.iter().map(|v| v / s).collect()
}

/// Softmax logits of ψ[n], η[n][x], η⁰[x], laid out flat in that order.
struct Logits {
    k: usize,
    na: usize,
    no: usize,
    theta: Vec<f64>,
}

impl Logits {
    fn psi_at(&self, n: usize) -> std::ops::Range<usize> {
        n * self.na..(n + 1) * self.na
    }
    fn eta_at(&self, n: usize, x: usize) -> std::ops::Range<usize> {
        let o = self.k * self.na + (n * self.no + x) * self.k;
        o..o + self.k
    }
    fn init_at(&self, x: usize) -> std::ops::Range<usize> {
        let o = self.k * self.na + self.k * self.no * self.k + x * self.k;
        o..o + self.k
    }
    fn fsc(&self) -> Fsc {
        Fsc {
            nodes: self.k,
            action: (0..self.k).map(|n| softmax(&self.theta[self.psi_at(n)])).collect(),
            initial: (0..self.no).map(|x| softmax(&self.theta[self.init_at(x)])).collect(),
            successor: (0..self.k)
                .map(|n| (0..self.no).map(|x| softmax(&self.theta[self.eta_at(n, x)])).collect())
                .collect(),
        }
    }
}

/// J and ∂J over the distributions ψ, η, η⁰ (same layout as [`Logits`]).
fn value_and_gradient(model: &Model, f: &Fsc, layout: &Logits) -> Option<(f64, Vec<f64>)> {
    let (ns, na, no, k, g) = (model.ns, model.na, model.no, f.nodes, model.gamma);
    let n = ns * k;
    let idx = |s: usize, node: usize| s * k + node;
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut r = DVector::<f64>::zeros(n);
    let mut c = DVector::<f64>::zeros(n);
    for s in 0..ns {
        for node in 0..k {
            let i = idx(s, node);
            for act in 0..na {
                let pa = f.action[node][act];
                if pa == 0.0 {
                    continue;
                }
                r[i] += pa * model.reward[s][act];
                for &(s2, x, p) in &model.outcomes[s][act] {
                    for n2 in 0..k {
                        a[(i, idx(s2, n2))] -= g * pa * p * f.successor[node][x][n2];
                    }
                }
            }
        }
    }
    for &(s, x, p) in &model.first {
        for node in 0..k {
            c[idx(s, node)] += p * f.initial[x][node];
        }
    }
    let v = a.clone().lu().solve(&r)?;
    let w = a.transpose().lu().solve(&c)?;
    let value = c.dot(&v);
    let mut grad = vec![0.0; layout.theta.len()];
    // G(s, a, x, n') for one s at a time.
    let mut gx = vec![0.0; na * no * k];
    for s in 0..ns {
        gx.fill(0.0);
        for act in 0..na {
            for &(s2, x, p) in &model.outcomes[s][act] {
                for n2 in 0..k {
                    gx[(act * no + x) * k + n2] += p * v[idx(s2, n2)];
                }
            }
        }
        for node in 0..k {
            let ws = w[idx(s, node)];
            if ws == 0.0 {
                continue;
            }
            for act in 0..na {
                let mut q = model.reward[s][act];
                for x in 0..no {
                    for n2 in 0..k {
                        q += g * f.successor[node][x][n2] * gx[(act * no + x) * k + n2];
                    }
                }
                grad[layout.psi_at(node).start + act] += ws * q;
                let pa = f.action[node][act];
                if pa != 0.0 {
                    for x in 0..no {
                        let e = layout.eta_at(node, x).start;
                        for n2 in 0..k {
                            grad[e + n2] += ws * g * pa * gx[(act * no + x) * k + n2];
                        }
                    }
                }
            }
        }
    }
    for &(s, x, p) in &model.first {
        let e = layout.init_at(x).start;
        for node in 0..k {
            grad[e + node] += p * v[idx(s, node)];
        }
    }
    Some((value, grad))
}

/// Gradient ascent (Adam) on the logits from `theta`.
fn ascend(model: &Model, layout: &mut Logits, steps: usize, deadline: Instant) {
    let (lr, b1, b2) = (0.1, 0.9, 0.999);
    let mut m1 = vec![0.0; layout.theta.len()];
    let mut m2 = vec![0.0; layout.theta.len()];
    let groups: Vec<std::ops::Range<usize>> = (0..layout.k)
        .map(|n| layout.psi_at(n))
        .chain((0..layout.k).flat_map(|n| (0..layout.no).map(move |x| (n, x))).map(|(n, x)| layout.eta_at(n, x)))
        .chain((0..layout.no).map(|x| layout.init_at(x)))
        .collect();
    for t in 1..=steps {
        if Instant::now() >= deadline {
            return;
        }
        let f = layout.fsc();
        let Some((_, g)) = value_and_gradient(model, &f, layout) else { return };
        // Through each softmax: ∂J/∂θ_i = p_i (g_i − Σ_j p_j g_j).
        let mut d = vec![0.0; g.len()];
        for r in &groups {
            let p = softmax(&layout.theta[r.clone()]);
            let mean: f64 = p.iter().zip(&g[r.clone()]).map(|(p, g)| p * g).sum();
            for (j, i) in r.clone().enumerate() {
                d[i] = p[j] * (g[i] - mean);
            }
        }
        for i in 0..d.len() {
            m1[i] = b1 * m1[i] + (1.0 - b1) * d[i];
            m2[i] = b2 * m2[i] + (1.0 - b2) * d[i] * d[i];
            let mh = m1[i] / (1.0 - b1.powi(t as i32));
            let vh = m2[i] / (1.0 - b2.powi(t as i32));
            layout.theta[i] += lr * mh / (vh.sqrt() + 1e-8);
        }
    }
}

/// A deterministic controller: `action[n]`, `next[n][x]`, `first[x]`.
#[derive(Clone, Debug, PartialEq)]
struct Deterministic {
    action: Vec<usize>,
    next: Vec<Vec<usize>>,
    first: Vec<usize>,
}

fn one_hot(i: usize, n: usize) -> Vec<f64> {
    (0..n).map(|j| (j == i) as u8 as f64).collect()
}

fn argmax(v: &[f64]) -> usize {
    (0..v.len()).max_by(|&i, &j| v[i].total_cmp(&v[j])).expect("a non-empty row")
}

impl Deterministic {
    fn of(f: &Fsc) -> Deterministic {
        Deterministic {
            action: f.action.iter().map(|r| argmax(r)).collect(),
            next: f.successor.iter().map(|b| b.iter().map(|r| argmax(r)).collect()).collect(),
            first: f.initial.iter().map(|r| argmax(r)).collect(),
        }
    }
    fn fsc(&self, na: usize) -> Fsc {
        let k = self.action.len();
        Fsc {
            nodes: k,
            action: self.action.iter().map(|&a| one_hot(a, na)).collect(),
            initial: self.first.iter().map(|&n| one_hot(n, k)).collect(),
            successor: self.next.iter().map(|row| row.iter().map(|&n| one_hot(n, k)).collect()).collect(),
        }
    }
}

/// One entry changed at a time, the first that gains kept, until none
/// gains or the deadline.
fn local_search(m: &Pomdp, d: &mut Deterministic, value: &mut f64, deadline: Instant) -> Result<(), SolveError> {
    let (na, k, no) = (m.actions.len(), d.action.len(), d.first.len());
    let mut improved = true;
    while improved {
        improved = false;
        // Every single-entry change: (which table, index, new value).
        let mut moves: Vec<(u8, usize, usize, usize)> = vec![];
        for n in 0..k {
            moves.extend((0..na).filter(|&a| a != d.action[n]).map(|a| (0, n, 0, a)));
            for x in 0..no {
                moves.extend((0..k).filter(|&j| j != d.next[n][x]).map(|j| (1, n, x, j)));
            }
        }
        for x in 0..no {
            moves.extend((0..k).filter(|&j| j != d.first[x]).map(|j| (2, x, 0, j)));
        }
        for (table, i, x, new) in moves {
            if Instant::now() >= deadline {
                return Ok(());
            }
            let mut c = d.clone();
            match table {
                0 => c.action[i] = new,
                1 => c.next[i][x] = new,
                _ => c.first[i] = new,
            }
            let v = crate::evaluate::fsc_value(m, &c.fsc(na))?;
            if v > *value + 1e-10 {
                *d = c;
                *value = v;
                improved = true;
            }
        }
    }
    Ok(())
}

/// A belief the lower bound's greedy policy reaches after the first
/// observation, its action and its discounted weight.
struct Candidate {
    belief: Vec<f64>,
    action: usize,
    weight: f64,
}

/// The one-step greedy action on the α-vectors `vectors` at `b`, and the
/// unnormalised successors τ(b, a, x) of each action.
fn greedy(model: &Model, vectors: &[Vec<f64>], b: &[f64]) -> (usize, Vec<Vec<f64>>) {
    let lower = |t: &[f64]| {
        vectors.iter().map(|v| t.iter().zip(v).map(|(x, y)| x * y).sum::<f64>()).fold(f64::NEG_INFINITY, f64::max)
    };
    let mut best = (f64::NEG_INFINITY, 0, vec![]);
    for a in 0..model.na {
        let mut next = vec![vec![0.0; model.ns]; model.no];
        let mut q = 0.0;
        for (s, &p) in b.iter().enumerate() {
            if p == 0.0 {
                continue;
            }
            q += p * model.reward[s][a];
            for &(s2, x, w) in &model.outcomes[s][a] {
                next[x][s2] += p * w;
            }
        }
        q += model.gamma * next.iter().filter(|t| t.iter().any(|&v| v > 0.0)).map(|t| lower(t)).sum::<f64>();
        if q > best.0 {
            best = (q, a, next);
        }
    }
    (best.1, best.2)
}

fn l1(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum()
}

/// The beliefs the greedy policy on `vectors` reaches from the first
/// observation's, breadth first, merged within 1e-6, at most `max`.
fn candidates(model: &Model, vectors: &[Vec<f64>], firsts: &[(f64, Vec<f64>)], max: usize) -> Vec<Candidate> {
    let mut out: Vec<Candidate> = vec![];
    let mut queue: std::collections::VecDeque<(Vec<f64>, f64)> = firsts.iter().map(|(p, b)| (b.clone(), *p)).collect();
    while let Some((b, mass)) = queue.pop_front() {
        if let Some(c) = out.iter_mut().find(|c| l1(&c.belief, &b) < 1e-6) {
            c.weight += mass;
            continue;
        }
        if out.len() >= max {
            continue;
        }
        let (a, next) = greedy(model, vectors, &b);
        out.push(Candidate { belief: b, action: a, weight: mass });
        for t in next {
            let px: f64 = t.iter().sum();
            if px > 1e-12 && mass * px > 1e-9 {
                queue.push_back((t.iter().map(|v| v / px).collect(), mass * px * model.gamma));
            }
        }
    }
    out
}

/// The controller whose nodes are the candidates `chosen`: node n acts as
/// the greedy policy at its belief and moves to the node nearest (L1) to
/// its successor belief.
fn controller_of(
    model: &Model,
    vectors: &[Vec<f64>],
    cands: &[Candidate],
    chosen: &[usize],
    firsts: &[(usize, Vec<f64>)],
) -> Deterministic {
    let nearest = |b: &[f64]| {
        (0..chosen.len())
            .min_by(|&i, &j| l1(&cands[chosen[i]].belief, b).total_cmp(&l1(&cands[chosen[j]].belief, b)))
            .expect("a node")
    };
    let mut next = vec![vec![0; model.no]; chosen.len()];
    for (n, &c) in chosen.iter().enumerate() {
        let (_, succ) = greedy(model, vectors, &cands[c].belief);
        for (x, t) in succ.iter().enumerate() {
            let px: f64 = t.iter().sum();
            next[n][x] = if px > 0.0 { nearest(&t.iter().map(|v| v / px).collect::<Vec<_>>()) } else { n };
        }
    }
    let mut first = vec![0; model.no];
    for (x, b) in firsts {
        first[*x] = nearest(b);
    }
    Deterministic { action: chosen.iter().map(|&c| cands[c].action).collect(), next, first }
}

/// The controller read off the point-based policy: the K most weighted
/// beliefs as nodes, then one node's belief swapped for another candidate
/// while the exact value gains.
fn from_point_based(
    m: &Pomdp,
    model: &Model,
    k: usize,
    deadline: Instant,
) -> Result<Option<(f64, Deterministic)>, SolveError> {
    let h = crate::bounds::Horizon { gamma: m.discount, steps: None };
    let settings = crate::bounds::PerseusSettings { beliefs: 500, ..Default::default() };
    let Ok((_, vectors)) = crate::bounds::perseus_vectors(m, h, settings, Some(deadline)) else { return Ok(None) };
    let mut firsts: Vec<(usize, f64, Vec<f64>)> = vec![];
    for x in 0..model.no {
        let mut b = vec![0.0; model.ns];
        for &(s, x2, p) in &model.first {
            if x2 == x {
                b[s] += p;
            }
        }
        let px: f64 = b.iter().sum();
        if px > 0.0 {
            firsts.push((x, px, b.iter().map(|v| v / px).collect()));
        }
    }
    let weighted: Vec<(f64, Vec<f64>)> = firsts.iter().map(|(_, p, b)| (*p, b.clone())).collect();
    let by_x: Vec<(usize, Vec<f64>)> = firsts.iter().map(|(x, _, b)| (*x, b.clone())).collect();
    let mut cands = candidates(model, &vectors, &weighted, (4 * k).max(20));
    if cands.is_empty() {
        return Ok(None);
    }
    cands.sort_by(|a, b| b.weight.total_cmp(&a.weight));
    let mut chosen: Vec<usize> = (0..k).map(|i| i.min(cands.len() - 1)).collect();
    let value_of = |chosen: &[usize]| -> Result<(f64, Deterministic), SolveError> {
        let d = controller_of(model, &vectors, &cands, chosen, &by_x);
        Ok((crate::evaluate::fsc_value(m, &d.fsc(model.na))?, d))
    };
    let mut best = value_of(&chosen)?;
    let mut improved = true;
    while improved && Instant::now() < deadline {
        improved = false;
        for slot in 0..k {
            for c in 0..cands.len() {
                if chosen.contains(&c) || Instant::now() >= deadline {
                    continue;
                }
                let mut trial = chosen.clone();
                trial[slot] = c;
                let v = value_of(&trial)?;
                if v.0 > best.0 + 1e-10 {
                    best = v;
                    chosen = trial;
                    improved = true;
                }
            }
        }
    }
    Ok(Some(best))
}

/// A deterministic K-node controller for `m`, within `s.seconds` (past
/// them, one controller is still valued: the best found, or the rounding of
/// the first restart).
pub fn solve(m: &Pomdp, s: &SolveSettings) -> Result<Solved, SolveError> {
    let k = s.nodes;
    if k == 0 {
        return Err(SolveError::NoNodes);
    }
    let ns = m.states.len();
    if ns.checked_mul(k).is_none_or(|n| n > MAX_UNKNOWNS) {
        return Err(SolveError::TooLarge(format!(
            "{ns} states × {k} nodes are over the dense solver's {MAX_UNKNOWNS} unknowns: use fewer --nodes"
        )));
    }
    if m.discount >= 1.0 {
        return Err(crate::evaluate::EvaluateError::Discount(m.discount).into());
    }
    let model = Model::new(m);
    let (na, no) = (model.na, model.no);
    let started = Instant::now();
    let deadline = crate::bounds::after(started, s.seconds);
    let mut rng = Rng::seed_from_u64(s.seed);
    let mut best: Option<(f64, Deterministic)> = None;
    // First the point-based policy's graph, in a third of the time.
    let third = crate::bounds::after(started, s.seconds / 3.0);
    if let Some((mut v, mut d)) = from_point_based(m, &model, k, third)? {
        local_search(m, &mut d, &mut v, deadline)?;
        best = Some((v, d));
    }
    let mut restarts = 0;
    while restarts == 0 || Instant::now() < deadline {
        let until = deadline;
        let n_theta = k * na + k * no * k + no * k;
        let mut layout = Logits { k, na, no, theta: (0..n_theta).map(|_| rng.random_range(-1.0..1.0)).collect() };
        ascend(&model, &mut layout, s.steps, until);
        let mut d = Deterministic::of(&layout.fsc());
        let mut v = crate::evaluate::fsc_value(m, &d.fsc(na))?;
        local_search(m, &mut d, &mut v, until)?;
        restarts += 1;
        if best.as_ref().is_none_or(|(b, _)| v > *b) {
            best = Some((v, d));
        }
    }
    let (value, d) = best.expect("one restart at least");
    Ok(Solved { fsc: d.fsc(na), value, restarts })
}

/// Episodes of `ooi run` in the written experiment file.
pub const EPISODES: usize = 5000;

/// Runs per agent in the written experiment file.
pub const RUNS: usize = 2;

fn quoted(s: &str) -> String {
    toml::Value::String(s.to_string()).to_string()
}

fn list(items: &[&str]) -> String {
    format!("[{}]", items.iter().map(|s| quoted(s)).collect::<Vec<_>>().join(", "))
}

/// The experiment file of a deterministic controller's Theorem 1 options
/// ([`Fsc::reduce`]): each option as `[[options]]` (its node's action in
/// every observation, ending after one step), and two agents over them:
/// `ooi`, with the reduction's OOIs (which option may follow which, and which
/// may start an episode), learning its top level; and `controller`, the same
/// with each option's initiation set also filtered by observation to where
/// the controller's η (or η⁰) picks it, so that one option is left in every
/// situation and the agent follows the controller. `file` is written as
/// given (a path that works from where `ooi run` is started).
pub fn experiment_toml(m: &Pomdp, fsc: &Fsc, file: &str, name: &str) -> String {
    let r = fsc.reduce();
    let n = r.names.len();
    let steps = if m.discount > 0.0 { (0.05f64.ln() / m.discount.ln()).ceil() as usize } else { 10 };
    let mut t = format!(
        "# Written by `ooi solve`: the options with OOIs of a {k}-node controller of {file}\n\
         # (Theorem 1's reduction, `ooi fsc reduce`), over which `ooi` learns its top level\n\
         # and `controller` follows the controller.\n\
         name = {name}\nruns = {RUNS}\nepisodes = {EPISODES}\nseed = 1\n\n\
         [environment]\nkind = \"pomdp\"\nfile = {file_q}\nmax_steps = {steps}\n\n\
         [learner]\ngamma = {gamma}\n",
        k = fsc.nodes,
        name = quoted(name),
        file_q = quoted(file),
        steps = steps.clamp(10, 100),
        gamma = m.discount,
    );
    for o in 0..n {
        let a = argmax(&r.policy[o][0]);
        t += &format!(
            "\n[[options]]\nname = {}\npolicy = {{ \"*\" = {} }}\nends = \"always\"\n",
            quoted(&r.names[o]),
            quoted(&m.actions[a])
        );
    }
    // Where the controller's choice falls on each option.
    let picked: Vec<Vec<&str>> = (0..n)
        .map(|o| (0..m.observations.len()).filter(|&x| r.mu[x][o] > 0.0).map(|x| m.observations[x].as_str()).collect())
        .collect();
    for (agent, filtered) in [("ooi", false), ("controller", true)] {
        let used: Vec<usize> = (0..n).filter(|&o| !filtered || !picked[o].is_empty()).collect();
        let names: Vec<&str> = used.iter().map(|&o| r.names[o].as_str()).collect();
        let start: Vec<&str> =
            used.iter().filter(|&&o| r.initiation[o].at_start).map(|&o| r.names[o].as_str()).collect();
        t += &format!("\n[[agents]]\nname = \"{agent}\"\noptions = {}\nstart = {}\n", list(&names), list(&start));
        t += "[agents.after]\n";
        for &o in &used {
            let next: Vec<&str> =
                used.iter().filter(|&&o2| r.initiation[o2].after[o]).map(|&o2| r.names[o2].as_str()).collect();
            t += &format!("{} = {}\n", quoted(&r.names[o]), list(&next));
        }
        if filtered {
            t += "[agents.in]\n";
            for &o in &used {
                t += &format!("{} = {}\n", quoted(&r.names[o]), list(&picked[o]));
            }
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gradient against central finite differences of the exact value,
    /// on a random POMDP and random logits.
    #[test]
    fn gradient_matches_finite_differences() {
        let mut rng = Rng::seed_from_u64(4);
        let m = crate::evaluate::tests::random_pomdp(&mut rng);
        let model = Model::new(&m);
        let (na, no, k) = (model.na, model.no, 2);
        let n_theta = k * na + k * no * k + no * k;
        let mut layout = Logits { k, na, no, theta: (0..n_theta).map(|_| rng.random_range(-1.0..1.0)).collect() };
        let f = layout.fsc();
        let (v, g) = value_and_gradient(&model, &f, &layout).unwrap();
        assert!((v - crate::evaluate::fsc_value(&m, &f).unwrap()).abs() < 1e-9);
        // ∂J/∂θ through the softmax, by differences of J in θ.
        for i in 0..n_theta {
            let h = 1e-6;
            layout.theta[i] += h;
            let up = crate::evaluate::fsc_value(&m, &layout.fsc()).unwrap();
            layout.theta[i] -= 2.0 * h;
            let down = crate::evaluate::fsc_value(&m, &layout.fsc()).unwrap();
            layout.theta[i] += h;
            let numeric = (up - down) / (2.0 * h);
            // The analytic one, through the softmax of i's group.
            let group = (0..k)
                .map(|n| layout.psi_at(n))
                .chain((0..k).flat_map(|n| (0..no).map(move |x| (n, x))).map(|(n, x)| layout.eta_at(n, x)))
                .chain((0..no).map(|x| layout.init_at(x)))
                .find(|r| r.contains(&i))
                .unwrap();
            let p = softmax(&layout.theta[group.clone()]);
            let mean: f64 = p.iter().zip(&g[group.clone()]).map(|(p, g)| p * g).sum();
            let analytic = p[i - group.start] * (g[i] - mean);
            assert!((numeric - analytic).abs() < 1e-5 * (1.0 + numeric.abs()), "θ[{i}]: {numeric} vs {analytic}");
        }
    }
}
