//! The point-based upper bound of HSVI2 and SARSOP, improved together with
//! the lower bound where they disagree most along beliefs reached from b₀.
//!
//! **The upper bound** is a set of beliefs with values known to be at least
//! V* there: the corners `e_s` (started from the fast informed bound's
//! `max_a Q(s, a)`) and interior points `(b_i, v_i)`. Since V* is convex,
//! for any belief b, with `λ = min_{s ∈ supp b_i} b(s) / b_i(s)`, b is
//! `λ b_i + (1 − λ) b'` for a belief b' and
//! `V*(b) ≤ λ v_i + (1 − λ) c(b') = c(b) + λ (v_i − c(b_i))`, `c` the
//! corners' linear interpolation: the **sawtooth** bound
//! `U(b) = c(b) + min(0, min_i λ_i(b) (v_i − c(b_i)))` (Hauskrecht 2000;
//! Smith & Simmons 2005), also held under the fast informed bound's
//! `max_a b·Q(·, a)`: the lesser of two upper bounds is one. U is positively
//! homogeneous, so it is read at unnormalised successors `τ(b, a, x)`,
//! whose weight is `P(x | b, a)`.
//!
//! **A point** is added at b with the Bellman backup of U,
//! `max_a R(b, a) + γ Σ_x U(τ(b, a, x))`, which is ≥ V*(b) because U ≥ V*
//! and the backup is monotone; a corner's value is lowered in place.
//! **The lower bound** is Perseus's α-vectors ([`super::perseus`], given a
//! share of the time), and at each belief the same search visits, the
//! point-based α backup ([`super::backup`]), kept when it gains there.
//!
//! **The search** (HSVI, Smith & Simmons 2004): a trial starts at b₀ (every
//! other trial at the first-observation belief with the largest weighted
//! gap, so that the `-x0` bound closes too), takes the action of the best
//! upper Q and the observation of the largest weighted excess gap
//! `P(x | b, a) (U − L)(τ) − ε γ^{-(t+1)}`, and stops where the gap is under
//! `ε γ^{-t}`; then both bounds are backed up along the path, deepest
//! first. ε is half the gap at the trial's root (at least the target gap),
//! so trials go deeper as the bounds close.
//!
//! Every corner `e_s` is backed up too, whenever the trials have made 2|S|
//! backups since the last sweep: trials seldom reach a known state, and the
//! corners' interpolation is under every point.
//!
//! **Stopping**: at the target gap (`upper − lower ≤ gap` at b₀ and after
//! the first observation), or at the deadline, checked at every step.

use super::PerseusSettings;
use super::{backup, check, dot, fib_until, perseus_on, qmdp_until, Bound, BoundsError, Horizon, Lower, Model};
use std::time::{Duration, Instant};

/// Settings of [`solve`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchSettings {
    /// Wall time for everything, in seconds.
    pub seconds: f64,
    /// Stop when `upper − lower` at b₀ (and after the first observation) is
    /// at most this.
    pub gap: f64,
    /// Perseus's settings (its belief set and stages).
    pub perseus: PerseusSettings,
    /// The share of `seconds` Perseus may take before the search starts.
    pub perseus_share: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        SearchSettings {
            seconds: super::DEFAULT_SECONDS,
            gap: 1e-3,
            perseus: PerseusSettings::default(),
            perseus_share: 0.25,
        }
    }
}

/// Why [`solve`] stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The gap reached the target.
    Gap,
    /// The time ran out.
    Time,
    /// A finite horizon: no sawtooth search (its bounds would need one
    /// value function per step).
    FiniteHorizon,
}

/// Every bound [`solve`] computed.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// QMDP.
    pub qmdp: Bound,
    /// The fast informed bound.
    pub fib: Bound,
    /// Perseus alone, before the search.
    pub perseus: Lower,
    /// The lower bound after the search (Perseus's vectors and the search's).
    pub lower: Bound,
    /// The sawtooth upper bound (`None` over a finite horizon).
    pub upper: Option<Bound>,
    /// Interior points of the sawtooth bound.
    pub points: usize,
    /// α-vectors of the lower bound.
    pub vectors: usize,
    /// Trials of the search.
    pub trials: usize,
    /// Beliefs backed up by the search.
    pub backups: usize,
    /// Wall time taken.
    pub seconds: f64,
    /// Why it stopped.
    pub stop: Stop,
}

impl Solution {
    /// The gap at b₀: the least upper bound minus the lower.
    pub fn gap(&self) -> f64 {
        self.upper.map_or(self.fib.start, |u| u.start).min(self.fib.start) - self.lower.start
    }
}

/// How far [`solve`] is, for a progress line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Seconds so far.
    pub seconds: f64,
    /// The lower bound at b₀.
    pub lower: f64,
    /// The sawtooth upper bound at b₀.
    pub upper: f64,
    /// Interior points.
    pub points: usize,
}

struct Point {
    support: Vec<u32>,
    p: Vec<f64>,
    value: f64,
    /// `value − c(b)` under the current corners.
    delta: f64,
}

struct Upper {
    corner: Vec<f64>,
    fib: Vec<Vec<f64>>,
    points: Vec<Point>,
}

impl Upper {
    /// U at `b` (dense, maybe unnormalised) whose non-zeros are `support`.
    fn value(&self, b: &[f64], support: &[usize]) -> f64 {
        let c: f64 = support.iter().map(|&s| b[s] * self.corner[s]).sum();
        let mut best = 0.0f64;
        for pt in &self.points {
            if pt.delta >= 0.0 {
                continue;
            }
            // λ only falls along the support and δ < 0: once λ δ is no
            // lower than the best, this point cannot beat it.
            let mut ratio = f64::INFINITY;
            for (&s, &p) in pt.support.iter().zip(&pt.p) {
                let r = b[s as usize] / p;
                if r < ratio {
                    ratio = r;
                    if ratio * pt.delta >= best {
                        break;
                    }
                }
            }
            best = best.min(ratio * pt.delta);
        }
        let fib = self
            .fib
            .iter()
            .map(|q| support.iter().map(|&s| q[s] * b[s]).sum::<f64>())
            .fold(f64::NEG_INFINITY, f64::max);
        (c + best).min(fib)
    }

    fn refresh(&mut self) {
        for pt in &mut self.points {
            let c: f64 = pt.support.iter().zip(&pt.p).map(|(&s, &p)| p * self.corner[s as usize]).sum();
            pt.delta = pt.value - c;
        }
    }

    /// Drops the points that the others (and the corners) already bound as
    /// low.
    fn prune(&mut self, ns: usize) {
        let mut dense = vec![0.0; ns];
        let mut keep = vec![true; self.points.len()];
        for i in 0..self.points.len() {
            let pt = &self.points[i];
            let support: Vec<usize> = pt.support.iter().map(|&s| s as usize).collect();
            for (&s, &p) in support.iter().zip(&pt.p) {
                dense[s] = p;
            }
            let c: f64 = support.iter().map(|&s| dense[s] * self.corner[s]).sum();
            let mut best = 0.0f64;
            for (j, other) in self.points.iter().enumerate() {
                if j == i || !keep[j] || other.delta >= 0.0 {
                    continue;
                }
                let mut ratio = f64::INFINITY;
                for (&s, &p) in other.support.iter().zip(&other.p) {
                    ratio = ratio.min(dense[s as usize] / p);
                }
                best = best.min(ratio * other.delta);
            }
            if c + best <= pt.value + 1e-12 {
                keep[i] = false;
            }
            for &s in &support {
                dense[s] = 0.0;
            }
        }
        let mut k = keep.iter();
        self.points.retain(|_| *k.next().expect("one flag a point"));
    }
}

/// The search's state.
struct Search<'a> {
    model: &'a Model<'a>,
    gamma: f64,
    upper: Upper,
    vectors: Vec<Vec<f64>>,
    /// Beliefs the α-vectors are kept for when they are pruned.
    kept_at: Vec<Vec<f64>>,
    tau: Vec<f64>,
    tau_support: Vec<usize>,
    backups: usize,
}

fn support_of(b: &[f64]) -> Vec<usize> {
    (0..b.len()).filter(|&s| b[s] != 0.0).collect()
}

impl Search<'_> {
    /// τ(b, a, x) unnormalised into `self.tau` (support in
    /// `self.tau_support`), and its weight P(x | b, a).
    fn successor(&mut self, b: &[f64], a: usize, x: usize) -> f64 {
        for &s in &self.tau_support {
            self.tau[s] = 0.0;
        }
        self.tau_support.clear();
        let mut px = 0.0;
        for &(s, s2, p) in &self.model.by_observation[a][x] {
            let (s, s2) = (s as usize, s2 as usize);
            if b[s] != 0.0 {
                if self.tau[s2] == 0.0 {
                    self.tau_support.push(s2);
                }
                self.tau[s2] += b[s] * p;
                px += b[s] * p;
            }
        }
        px
    }

    fn lower_at(&self, b: &[f64], support: &[usize]) -> f64 {
        self.vectors.iter().map(|v| support.iter().map(|&s| v[s] * b[s]).sum::<f64>()).fold(f64::NEG_INFINITY, f64::max)
    }

    fn gap_at(&self, b: &[f64]) -> f64 {
        let support = support_of(b);
        self.upper.value(b, &support) - self.lower_at(b, &support)
    }

    /// The upper bound's Q(b, a) for every action.
    fn q_upper(&mut self, b: &[f64]) -> Vec<f64> {
        let support = support_of(b);
        (0..self.model.na)
            .map(|a| {
                let mut q: f64 = support.iter().map(|&s| b[s] * self.model.reward[a][s]).sum();
                for x in 0..self.model.no {
                    if self.successor(b, a, x) > 0.0 {
                        q += self.gamma * self.upper.value(&self.tau, &self.tau_support);
                    }
                }
                q
            })
            .collect()
    }

    /// Backs up both bounds at `b`.
    fn update(&mut self, b: &[f64]) {
        self.backups += 1;
        let support = support_of(b);
        let v = self.q_upper(b).into_iter().fold(f64::NEG_INFINITY, f64::max);
        if v < self.upper.value(b, &support) - 1e-12 {
            if support.len() == 1 {
                let s = support[0];
                self.upper.corner[s] = self.upper.corner[s].min(v / b[s]);
                self.upper.refresh();
            } else {
                let c: f64 = support.iter().map(|&s| b[s] * self.upper.corner[s]).sum();
                let same = self.upper.points.iter_mut().find(|pt| {
                    pt.support.len() == support.len()
                        && pt.support.iter().zip(&pt.p).all(|(&s, &p)| (b[s as usize] - p).abs() < 1e-12)
                });
                match same {
                    Some(pt) => {
                        pt.value = pt.value.min(v);
                        pt.delta = pt.value - c;
                    }
                    None => self.upper.points.push(Point {
                        support: support.iter().map(|&s| s as u32).collect(),
                        p: support.iter().map(|&s| b[s]).collect(),
                        value: v,
                        delta: v - c,
                    }),
                }
            }
        }
        let alpha = backup(self.model, self.gamma, &self.vectors, b);
        if dot(&alpha, b) > self.lower_at(b, &support) + 1e-12 {
            self.vectors.push(alpha);
            self.kept_at.push(b.to_vec());
        }
    }

    /// Keeps the α-vectors best at some belief the search or Perseus kept.
    fn prune_vectors(&mut self) {
        let mut keep = vec![false; self.vectors.len()];
        for b in &self.kept_at {
            let k = (0..self.vectors.len())
                .max_by(|&i, &j| dot(&self.vectors[i], b).total_cmp(&dot(&self.vectors[j], b)))
                .expect("vectors");
            keep[k] = true;
        }
        let mut k = keep.iter();
        self.vectors.retain(|_| *k.next().expect("one flag a vector"));
    }

    /// One HSVI trial from `root` with excess-gap threshold `eps`.
    fn trial(&mut self, root: &[f64], eps: f64, deadline: Instant) {
        let mut path: Vec<Vec<f64>> = vec![];
        let mut b = root.to_vec();
        let mut threshold = eps;
        for _ in 0..MAX_DEPTH {
            if Instant::now() >= deadline {
                break;
            }
            let q = self.q_upper(&b);
            let support = support_of(&b);
            let u = q.iter().copied().fold(f64::NEG_INFINITY, f64::max).min(self.upper.value(&b, &support));
            if u - self.lower_at(&b, &support) <= threshold {
                // Closed here by the backup, which is still to be stored.
                path.push(b);
                break;
            }
            let a = (0..q.len()).max_by(|&i, &j| q[i].total_cmp(&q[j])).expect("an action");
            threshold /= self.gamma;
            let mut best: Option<(f64, Vec<f64>)> = None;
            for x in 0..self.model.no {
                let px = self.successor(&b, a, x);
                if px <= 0.0 {
                    continue;
                }
                let (t, ts) = (&self.tau, &self.tau_support);
                let excess = self.upper.value(t, ts) - self.lower_at(t, ts) - threshold * px;
                if best.as_ref().is_none_or(|(e, _)| excess > *e) {
                    let next: Vec<f64> = self.tau.iter().map(|v| v / px).collect();
                    best = Some((excess, next));
                }
            }
            path.push(b);
            match best {
                Some((e, next)) if e > 0.0 => b = next,
                _ => break,
            }
        }
        for b in path.iter().rev() {
            self.update(b);
        }
    }
}

/// `start + seconds`, for any `seconds`: not a number or ≤ 0 is now, and
/// past what an `Instant` holds (or a year) is a year on.
pub fn after(start: Instant, seconds: f64) -> Instant {
    let year = 365.0 * 86400.0;
    let s = if seconds.is_nan() { 0.0 } else { seconds.clamp(0.0, year) };
    start.checked_add(Duration::from_secs_f64(s)).unwrap_or(start)
}

/// Trials never go deeper than this (γ = 0.95 shrinks a gap of 10⁶ to 10⁻⁶
/// in 540 steps).
pub const MAX_DEPTH: usize = 1000;

/// QMDP, the fast informed bound, Perseus and then the sawtooth search, all
/// within `s.seconds`; `progress` is called about every quarter second.
pub fn search(
    m: &crate::pomdp::Pomdp,
    h: Horizon,
    s: &SearchSettings,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Solution, BoundsError> {
    check(h)?;
    let started = Instant::now();
    let deadline = after(started, s.seconds);
    let (qmdp, _) = qmdp_until(m, h, Some(deadline))?;
    let (fib, q_fib) = fib_until(m, h, Some(deadline))?;
    let model = Model::new(m);
    let perseus_deadline = after(started, s.seconds * s.perseus_share);
    let (perseus, vectors) = perseus_on(&model, h, s.perseus, Some(perseus_deadline));
    let done = |lower: Bound, upper, search: Option<&Search>, trials, stop| Solution {
        qmdp,
        fib,
        perseus,
        lower,
        upper,
        points: search.map_or(0, |x| x.upper.points.len()),
        vectors: search.map_or(perseus.vectors, |x| x.vectors.len()),
        trials,
        backups: search.map_or(0, |x| x.backups),
        seconds: started.elapsed().as_secs_f64(),
        stop,
    };
    if h.steps.is_some() {
        return Ok(done(perseus.bound, None, None, 0, Stop::FiniteHorizon));
    }
    let corner: Vec<f64> =
        (0..model.ns).map(|st| (0..model.na).map(|a| q_fib[a][st]).fold(f64::NEG_INFINITY, f64::max)).collect();
    let mut search = Search {
        model: &model,
        gamma: h.gamma,
        upper: Upper { corner, fib: q_fib, points: vec![] },
        kept_at: vec![],
        vectors,
        tau: vec![0.0; model.ns],
        tau_support: vec![],
        backups: 0,
    };
    // The α-vectors Perseus ended with are kept at its beliefs' roots.
    let firsts = model.first_beliefs();
    search.kept_at.push(m.start.clone());
    search.kept_at.extend(firsts.iter().map(|(_, b)| b.clone()));
    let bounds = |search: &Search| {
        let u = |b: &[f64]| search.upper.value(b, &support_of(b));
        let upper = Bound { start: u(&m.start), first_observation: firsts.iter().map(|(p, b)| p * u(b)).sum() };
        (model.bound(&search.vectors), upper)
    };
    let mut trials = 0;
    let mut last_report = started;
    let mut schedule = Schedule::new(search.vectors.len());
    loop {
        let (lower, upper) = bounds(&search);
        let gap = (upper.start - lower.start).max(upper.first_observation - lower.first_observation);
        if gap <= s.gap {
            return Ok(done(lower, Some(upper), Some(&search), trials, Stop::Gap));
        }
        if Instant::now() >= deadline {
            return Ok(done(lower, Some(upper), Some(&search), trials, Stop::Time));
        }
        if last_report.elapsed() >= Duration::from_millis(250) {
            last_report = Instant::now();
            progress(&Progress {
                seconds: started.elapsed().as_secs_f64(),
                lower: lower.start,
                upper: upper.start,
                points: search.upper.points.len(),
            });
        }
        let from_first = Schedule::from_first_observation(trials)
            .then(|| widest_first(&firsts, |b| search.gap_at(b), s.gap).map(<[f64]>::to_vec))
            .flatten();
        let root = from_first.unwrap_or_else(|| m.start.clone());
        let eps = (0.5 * search.gap_at(&root)).max(0.5 * s.gap);
        search.trial(&root, eps, deadline);
        trials += 1;
        if schedule.sweep_corners(search.backups, model.ns) {
            let mut e = vec![0.0; model.ns];
            for st in 0..model.ns {
                if Instant::now() >= deadline {
                    break;
                }
                e[st] = 1.0;
                search.update(&e);
                e[st] = 0.0;
            }
        }
        if schedule.prune_points.due(search.upper.points.len()) {
            search.upper.prune(model.ns);
            schedule.prune_points.pruned(search.upper.points.len());
        }
        if schedule.prune_vectors.due(search.vectors.len()) {
            search.prune_vectors();
            schedule.prune_vectors.pruned(search.vectors.len());
        }
    }
}

/// The first-observation belief to start a trial from: the one whose
/// weighted gap `P(x) (U − L)(b | x)` is largest, when that gap is still
/// open. The target is on the sum of the n weighted gaps, so one above
/// `target / n` is open: against the target itself, each of two beliefs
/// could stay at 0.6 of it, and the bound after x₀ never close.
fn widest_first(firsts: &[(f64, Vec<f64>)], gap_at: impl Fn(&[f64]) -> f64, target: f64) -> Option<&[f64]> {
    firsts
        .iter()
        .map(|(p, b)| (p * gap_at(b), b))
        .max_by(|x, y| x.0.total_cmp(&y.0))
        .filter(|(g, _)| *g > target / firsts.len() as f64)
        .map(|(_, b)| b.as_slice())
}

/// When the search does the work that is not a trial: the corner sweeps and
/// the pruning of both bounds, each spaced so that it takes a bounded share
/// of the time.
struct Schedule {
    /// The backup count at which the last corner sweep ended.
    swept_at: usize,
    prune_points: Doubling,
    prune_vectors: Doubling,
}

impl Schedule {
    /// Points are pruned at 64 and vectors at twice Perseus's count (128
    /// at least), then each time they have doubled.
    fn new(vectors: usize) -> Self {
        Schedule { swept_at: 0, prune_points: Doubling::after(0, 32), prune_vectors: Doubling::after(vectors, 64) }
    }

    /// Every other trial (the second, the fourth, …) starts after the first
    /// observation, so that the `-x0` bound closes too; the first from b₀.
    fn from_first_observation(trials: usize) -> bool {
        trials % 2 == 1
    }

    /// Whether to back up the `ns` corners now: once the trials have made
    /// `2 ns` backups since the last sweep ended, so that sweeps are a third
    /// of the backups at most. Trials seldom reach a known state, and c(b),
    /// under every point, is read from the corners.
    fn sweep_corners(&mut self, backups: usize, ns: usize) -> bool {
        let due = backups >= self.swept_at + 2 * ns;
        if due {
            self.swept_at = backups + ns;
        }
        due
    }
}

/// A size that is pruned when it doubles: due at `2 max(kept, floor)`,
/// where `kept` is what the last pruning left, so the pruning's cost is
/// spread over the growth it removes.
struct Doubling {
    at: usize,
    floor: usize,
}

impl Doubling {
    fn after(kept: usize, floor: usize) -> Self {
        Doubling { at: 2 * kept.max(floor), floor }
    }

    fn due(&self, len: usize) -> bool {
        len >= self.at
    }

    fn pruned(&mut self, kept: usize) {
        *self = Doubling::after(kept, self.floor);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::tests::{random_fsc, random_pomdp};
    use crate::Rng;
    use rand::{Rng as _, SeedableRng};

    fn infinite(m: &crate::pomdp::Pomdp) -> Horizon {
        Horizon { gamma: m.discount, steps: None }
    }

    fn quick(seconds: f64) -> SearchSettings {
        SearchSettings {
            seconds,
            gap: 1e-6,
            perseus: PerseusSettings { beliefs: 100, max_iterations: 300, seed: 3 },
            ..Default::default()
        }
    }

    fn point(p: &[f64], value: f64, corner: &[f64]) -> Point {
        let support: Vec<u32> = (0..p.len() as u32).filter(|&s| p[s as usize] > 0.0).collect();
        let c: f64 = support.iter().map(|&s| p[s as usize] * corner[s as usize]).sum();
        Point { p: support.iter().map(|&s| p[s as usize]).collect(), support, value, delta: value - c }
    }

    /// The sawtooth bound as defined: the corners' interpolation lowered by
    /// the best `λ_i (v_i − c(b_i))`, under the fast informed bound.
    fn sawtooth(u: &Upper, b: &[f64]) -> f64 {
        let c: f64 = b.iter().zip(&u.corner).map(|(x, y)| x * y).sum();
        let mut low = 0.0f64;
        for pt in &u.points {
            let lambda = pt.support.iter().zip(&pt.p).map(|(&s, &p)| b[s as usize] / p).fold(f64::INFINITY, f64::min);
            low = low.min(lambda * pt.delta);
        }
        let fib = u.fib.iter().map(|q| dot(q, b)).fold(f64::NEG_INFINITY, f64::max);
        (c + low).min(fib)
    }

    /// Three states: the first sweep is due at 6 backups, not 5; it makes
    /// 3 (6 → 9), so the next is due at 9 + 6 = 15, not 14. A sweep cut
    /// short by the deadline counts as made.
    #[test]
    fn the_corners_are_swept_every_2ns_backups_of_the_trials() {
        let mut schedule = Schedule::new(0);
        assert!(!schedule.sweep_corners(0, 3));
        assert!(!schedule.sweep_corners(5, 3));
        assert!(schedule.sweep_corners(6, 3));
        for backups in 9..15 {
            assert!(!schedule.sweep_corners(backups, 3), "at {backups}");
        }
        assert!(schedule.sweep_corners(15, 3));
        assert!(!schedule.sweep_corners(23, 3));
        assert!(schedule.sweep_corners(24, 3));
    }

    /// Points at 64 first; 50 kept: due again at 100; 10 kept: at 64 (the
    /// floor of 32). Vectors: Perseus's 100 give 200; its 10, 128.
    #[test]
    fn pruning_is_due_when_the_size_has_doubled() {
        let mut points = Schedule::new(0).prune_points;
        assert!(!points.due(63) && points.due(64));
        points.pruned(50);
        assert!(!points.due(99) && points.due(100));
        points.pruned(10);
        assert!(!points.due(63) && points.due(64));
        let vectors = Schedule::new(100).prune_vectors;
        assert!(!vectors.due(199) && vectors.due(200));
        let mut vectors = Schedule::new(10).prune_vectors;
        assert!(!vectors.due(127) && vectors.due(128));
        vectors.pruned(70);
        assert!(!vectors.due(139) && vectors.due(140));
    }

    #[test]
    fn trials_alternate_from_b0_and_after_the_first_observation() {
        let roots: Vec<bool> = (0..4).map(Schedule::from_first_observation).collect();
        assert_eq!(roots, [false, true, false, true]);
    }

    /// Weights 0.9 and 0.1, gaps 0.01 and 0.5: the weighted gaps are 0.009
    /// and 0.05, so the second (a sum p + gap would pick the first). Under
    /// a target of 0.1 (0.05 each) it is closed, open under 0.099.
    #[test]
    fn the_trial_after_the_first_observation_starts_at_the_widest_weighted_gap() {
        let firsts = vec![(0.9, vec![1.0, 0.0]), (0.1, vec![0.0, 1.0])];
        let gap = |b: &[f64]| if b[0] == 1.0 { 0.01 } else { 0.5 };
        assert_eq!(widest_first(&firsts, gap, 0.099), Some(&[0.0, 1.0][..]));
        assert_eq!(widest_first(&firsts, gap, 0.1), None);
        let even = |_: &[f64]| 0.5;
        assert_eq!(widest_first(&firsts, even, 0.1), Some(&[1.0, 0.0][..]));
    }

    /// Corners 10 and 20, points (½, ½) at 12 (15 − 3) and (¼, ¾) at 16
    /// (17.5 − 1.5), FIB's one vector (9, 25); by hand: 12 and 16 at the
    /// points; at (¾, ¼) 12.5 − ½·3 = 11 (λ = ½ for the first point, ⅓ for
    /// the second); 22 at twice that (U is homogeneous); at e₀ λ = 0 and FIB
    /// is lower: 9. A point above the corners (δ ≥ 0) lowers nothing.
    #[test]
    fn the_sawtooth_bound_by_hand() {
        let corner = vec![10.0, 20.0];
        let points = vec![point(&[0.5, 0.5], 12.0, &corner), point(&[0.25, 0.75], 16.0, &corner)];
        let mut u = Upper { corner, fib: vec![vec![9.0, 25.0]], points };
        let all = [0, 1];
        for (b, v) in [([0.5, 0.5], 12.0), ([0.25, 0.75], 16.0), ([0.75, 0.25], 11.0), ([1.5, 0.5], 22.0)] {
            assert!((u.value(&b, &all) - v).abs() < 1e-12, "{b:?}: {} not {v}", u.value(&b, &all));
        }
        assert_eq!(u.value(&[1.0, 0.0], &[0]), 9.0);
        let high = point(&[0.75, 0.25], 14.0, &u.corner);
        u.points.push(high);
        assert!((u.value(&[0.75, 0.25], &all) - 11.0).abs() < 1e-12);
        u.points = vec![point(&[0.75, 0.25], 14.0, &u.corner)];
        assert!((u.value(&[0.75, 0.25], &all) - 12.5).abs() < 1e-12);
    }

    /// Over random corners, points and beliefs of 4 states (some points and
    /// beliefs on fewer): `Upper::value`, which stops reading a point once it
    /// cannot win, is the sawtooth bound as defined.
    #[test]
    fn the_sawtooth_bound_is_its_definition_on_random_points() {
        let mut rng = Rng::seed_from_u64(5);
        let belief = |rng: &mut Rng| {
            let mut b: Vec<f64> =
                (0..4).map(|_| if rng.random_bool(0.7) { rng.random::<f64>() } else { 0.0 }).collect();
            let sum: f64 = b.iter().sum();
            if sum == 0.0 {
                b[0] = 1.0;
            } else {
                b.iter_mut().for_each(|p| *p /= sum);
            }
            b
        };
        for case in 0..200 {
            let corner: Vec<f64> = (0..4).map(|_| rng.random_range(0.0..10.0)).collect();
            let fib = (0..2).map(|_| (0..4).map(|_| rng.random_range(5.0..15.0)).collect()).collect();
            let points = (0..rng.random_range(1..6))
                .map(|_| {
                    let b = belief(&mut rng);
                    let c = dot(&b, &corner);
                    point(&b, c + rng.random_range(-5.0..1.0), &corner)
                })
                .collect();
            let u = Upper { corner, fib, points };
            for _ in 0..10 {
                let b = belief(&mut rng);
                let (v, want) = (u.value(&b, &support_of(&b)), sawtooth(&u, &b));
                assert!((v - want).abs() < 1e-12, "case {case}: {b:?}: {v} not {want}");
            }
        }
    }

    /// `refresh` re-reads every δ from the corners: corner 0 lowered from 10
    /// to 6, the point (½, ½) at 12 has δ = 12 − 13 = −1: U is 12 there and
    /// 9.5 − ½ at (¾, ¼).
    #[test]
    fn refreshed_points_follow_the_corners() {
        let corner = vec![10.0, 20.0];
        let points = vec![point(&[0.5, 0.5], 12.0, &corner)];
        let mut u = Upper { corner, fib: vec![vec![100.0, 100.0]], points };
        u.corner[0] = 6.0;
        u.refresh();
        assert_eq!(u.points[0].delta, -1.0);
        assert_eq!(u.value(&[0.5, 0.5], &[0, 1]), 12.0);
        assert_eq!(u.value(&[0.75, 0.25], &[0, 1]), 9.5 - 0.5);
    }

    /// Pruning drops the points that the others and the corners already
    /// bound as low, and only those: with corners 10 and 20, (½, ½) at 12
    /// bounds (¾, ¼) at 11 (dropped at 11.5, kept at 10.5) and (¼, ¾) at
    /// 16 (dropped at 16, kept at 15.5); a point above the corners goes; of
    /// two equal points one stays. U is unchanged everywhere.
    #[test]
    fn pruning_drops_exactly_the_points_already_implied() {
        let corner = vec![10.0, 20.0];
        let pts = [
            ([0.5, 0.5], 12.0, true),
            ([0.75, 0.25], 11.5, false),
            ([0.75, 0.25], 10.5, true),
            ([0.25, 0.75], 16.0, false),
            ([0.25, 0.75], 15.5, true),
            ([0.4, 0.6], 18.0, false),
            ([0.9, 0.1], 10.0, false),
            ([0.9, 0.1], 10.0, true),
        ];
        let points = pts.iter().map(|(b, v, _)| point(b, *v, &corner)).collect();
        let mut u = Upper { corner, fib: vec![vec![100.0, 100.0]], points };
        let grid: Vec<[f64; 2]> = (0..=20).map(|i| [i as f64 / 20.0, 1.0 - i as f64 / 20.0]).collect();
        let before: Vec<f64> = grid.iter().map(|b| u.value(b, &[0, 1])).collect();
        u.prune(2);
        let kept: Vec<(f64, f64)> = u.points.iter().map(|pt| (pt.p[0], pt.value)).collect();
        let want: Vec<(f64, f64)> = pts.iter().filter(|x| x.2).map(|(b, v, _)| (b[0], *v)).collect();
        assert_eq!(kept, want);
        for (b, v) in grid.iter().zip(before) {
            assert!((u.value(b, &[0, 1]) - v).abs() < 1e-12, "{b:?}");
        }
    }

    /// Two states that stay where they are, two observations that say
    /// nothing (each half the time), γ = ½; action 0 pays 1 in state 0,
    /// action 1 pays 1 in state 1. V*(b) = 2 max b(s); FIB: Q(·, 0) =
    /// (2, 1) and Q(·, 1) = (1, 2). Each successor is b/2 (weight ½), so
    /// U at the two is U(b). `two_stays_by(o)`: every reward o more, every
    /// value 2o more.
    fn two_stays() -> crate::pomdp::Pomdp {
        two_stays_by(0.0)
    }

    fn two_stays_by(o: f64) -> crate::pomdp::Pomdp {
        let text = format!(
            "discount: 0.5\nstates: 2\nactions: 2\nobservations: 2\nT: * identity\nO: * : * : 0 0.5\n\
             O: * : * : 1 0.5\nR: * : * : * : * {o}\nR: 0 : 0 : * : * {}\nR: 1 : 1 : * : * {}\n",
            1.0 + o,
            1.0 + o
        );
        crate::pomdp::Pomdp::parse(&text).unwrap()
    }

    fn a_search<'a>(model: &'a Model<'a>, corner: Vec<f64>, fib: Vec<Vec<f64>>, vectors: Vec<Vec<f64>>) -> Search<'a> {
        let upper = Upper { corner, fib, points: vec![] };
        let (tau, tau_support) = (vec![0.0; model.ns], vec![]);
        Search { model, gamma: 0.5, upper, vectors, kept_at: vec![], tau, tau_support, backups: 0 }
    }

    /// Backups at b = (½, ½) of `two_stays`, by hand: U(b) starts at FIB's
    /// 1.5; each backup gives ½ + ½ U(b) (1.25, 1.125), stored in one point
    /// at b (δ = v − 2); the lower bound gains (1, 0), then (1.5, 0); at
    /// another belief a second point. Where the lower vectors are V*'s, no
    /// vector is added.
    #[test]
    fn backups_by_hand() {
        let m = two_stays();
        let (_, fib) = super::super::fib(&m, infinite(&m)).unwrap();
        for (q, want) in fib.iter().zip([[2.0, 1.0], [1.0, 2.0]]) {
            assert!(q.iter().zip(want).all(|(x, y)| (x - y).abs() < 1e-7), "{fib:?}");
        }
        let model = Model::new(&m);
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![vec![0.0, 0.0]]);
        let b = [0.5, 0.5];
        assert_eq!(search.q_upper(&b), [1.25, 1.25]);
        for (i, (v, alpha)) in [(1.25, [1.0, 0.0]), (1.125, [1.5, 0.0])].into_iter().enumerate() {
            search.update(&b);
            assert_eq!(search.backups, i + 1);
            assert_eq!(search.upper.points.len(), 1);
            let pt = &search.upper.points[0];
            assert_eq!((pt.support.as_slice(), pt.p.as_slice(), pt.value, pt.delta), (&[0, 1][..], &b[..], v, v - 2.0));
            assert_eq!(search.vectors.len(), i + 2);
            assert_eq!(search.vectors[i + 1], alpha);
            assert_eq!(search.gap_at(&b), v - alpha[0] / 2.0);
        }
        assert_eq!(search.kept_at, [b, b]);
        search.update(&[0.75, 0.25]);
        assert_eq!(search.upper.points.len(), 2);
        assert_eq!(search.upper.points[0].value, 1.125);
        let mut search = a_search(&model, vec![2.0, 2.0], fib, vec![vec![2.0, 0.0], vec![0.0, 2.0]]);
        search.update(&b);
        assert_eq!(search.vectors.len(), 2);
    }

    /// A backup that does not lower U stores nothing: with V*'s point
    /// (½, ½) at 1 in `two_stays`, U is V* at (¾, ¼) too (2 − ½·1 = 1.5)
    /// and at e₀ (2), and the backups there give the same values.
    #[test]
    fn a_backup_that_lowers_nothing_stores_nothing() {
        let m = two_stays();
        let model = Model::new(&m);
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![vec![0.0, 0.0]]);
        search.upper.points.push(point(&[0.5, 0.5], 1.0, &[2.0, 2.0]));
        for b in [[0.75, 0.25], [1.0, 0.0]] {
            let q = search.q_upper(&b);
            assert_eq!(q.iter().copied().fold(f64::NEG_INFINITY, f64::max), 2.0 * b[0], "{b:?}: {q:?}");
            search.update(&b);
        }
        assert_eq!((search.upper.points.len(), search.upper.corner.as_slice()), (1, &[2.0, 2.0][..]));
    }

    /// One trial from b = (½, ½) of `two_stays` with ε = 0.1, by hand: the
    /// gap at b is 1.25 (min(max_a Q, U) − 0) and both successors are b/2,
    /// whose excess gap ½(1.5 − 0.1·2^(t+1)) stays positive for t < 3: the
    /// path is b four times, then backed up four times (1 + 2⁻², …,
    /// 1 + 2⁻⁵), the lower bound gaining (1, 0), (1.5, 0), (1.75, 0), (1.875, 0).
    /// Every reward 10 less, every value 20 less: the same trial (it reads
    /// only gaps).
    #[test]
    fn a_trial_by_hand() {
        for shift in [0.0, -20.0] {
            let m = two_stays_by(shift / 2.0);
            let model = Model::new(&m);
            let (c, f) = (2.0 + shift, vec![vec![2.0 + shift, 1.0 + shift], vec![1.0 + shift, 2.0 + shift]]);
            let mut search = a_search(&model, vec![c, c], f, vec![vec![shift, shift]]);
            search.trial(&[0.5, 0.5], 0.1, Instant::now() + Duration::from_secs(3600));
            assert_eq!(search.backups, 4);
            assert_eq!(search.upper.points.len(), 1);
            assert_eq!(search.upper.points[0].value, 1.03125 + shift);
            let firsts: Vec<f64> = search.vectors.iter().map(|v| v[0] - shift).collect();
            assert_eq!(firsts, [0.0, 1.0, 1.5, 1.75, 1.875], "{shift}");
        }
        // ε = 0.7: the excess ½(1.5 − 1.4) > 0 takes one step, where the gap
        // 1.25 ≤ 1.4 closes the trial: two backups.
        let m = two_stays();
        let model = Model::new(&m);
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![vec![0.0, 0.0]]);
        search.trial(&[0.5, 0.5], 0.7, Instant::now() + Duration::from_secs(3600));
        assert_eq!((search.backups, search.upper.points[0].value), (2, 1.125));
        // ε = 0.75: the excess is ½(1.5 − 1.5) = 0, not positive: no step.
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![vec![0.0, 0.0]]);
        search.trial(&[0.5, 0.5], 0.75, Instant::now() + Duration::from_secs(3600));
        assert_eq!(search.backups, 1);
    }

    /// Observations that tie keep the first: `two_stays` with observation 0
    /// heard ¾ of the time in state 0 and ¼ in state 1 (1 the other way).
    /// From (½, ½) the successors (⅜, ⅛) and (⅛, ⅜) have the same U, 0.875,
    /// and the trial (ε = 0.85) goes to (¾, ¼), where its gap 1.625 (Q of
    /// action 0: ¾ + ½(1.1875 + 0.5625)) is under 1.7: a point there at
    /// 1.625, then one at (½, ½) at ½ + ½(0.8125 + 0.875) = 1.34375.
    #[test]
    fn a_trial_follows_the_first_of_tied_observations() {
        let text = "discount: 0.5\nstates: 2\nactions: 2\nobservations: 2\nT: * identity\nO: *\n0.75 0.25\n0.25 0.75\n\
                    R: 0 : 0 : * : * 1\nR: 1 : 1 : * : * 1\n";
        let m = crate::pomdp::Pomdp::parse(text).unwrap();
        let model = Model::new(&m);
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 1.0], vec![1.0, 2.0]], vec![vec![0.0, 0.0]]);
        search.trial(&[0.5, 0.5], 0.85, Instant::now() + Duration::from_secs(3600));
        let points: Vec<(f64, f64)> = search.upper.points.iter().map(|pt| (pt.p[0], pt.value)).collect();
        assert_eq!(points, [(0.75, 1.625), (0.5, 1.34375)]);
    }

    /// A backup at a corner lowers the corner in place and refreshes the
    /// points: from corners and FIB at 4, at e₀ the backup is 1 + ½·4 = 3,
    /// and the point (½, ½) at 3.5 (δ = −0.5) is then at δ = 0.
    #[test]
    fn a_backup_at_a_corner_lowers_it() {
        let m = two_stays();
        let model = Model::new(&m);
        let mut search = a_search(&model, vec![4.0, 4.0], vec![vec![4.0, 4.0]], vec![vec![0.0, 0.0]]);
        search.upper.points.push(point(&[0.5, 0.5], 3.5, &[4.0, 4.0]));
        search.update(&[1.0, 0.0]);
        assert_eq!(search.upper.corner, [3.0, 4.0]);
        assert_eq!((search.upper.points.len(), search.upper.points[0].delta), (1, 0.0));
    }

    /// The α-vectors kept are those best at a belief kept: (1, 0) at
    /// (0.9, 0.1) and (0, 1) at (0.2, 0.8); (0.4, 0.4) goes.
    #[test]
    fn vectors_best_nowhere_kept_are_pruned() {
        let m = two_stays();
        let model = Model::new(&m);
        let vectors = vec![vec![1.0, 0.0], vec![0.4, 0.4], vec![0.0, 1.0]];
        let mut search = a_search(&model, vec![2.0, 2.0], vec![vec![2.0, 2.0]], vectors);
        search.kept_at = vec![vec![0.9, 0.1], vec![0.2, 0.8]];
        search.prune_vectors();
        assert_eq!(search.vectors, [[1.0, 0.0], [0.0, 1.0]]);
    }

    /// The gap at b₀ is the least upper bound there (the sawtooth's or
    /// FIB's) minus the lower: 8 − 5, 10 − 5 with the sawtooth above FIB,
    /// and FIB's 10 − 5 without a sawtooth bound.
    #[test]
    fn the_gap_is_the_least_upper_bound_minus_the_lower() {
        let b = |start| Bound { start, first_observation: 0.0 };
        let lower = Lower { bound: b(5.0), beliefs: 1, iterations: 1, vectors: 1 };
        let mut sol = Solution {
            qmdp: b(20.0),
            fib: b(10.0),
            perseus: lower,
            lower: b(5.0),
            upper: Some(b(8.0)),
            points: 0,
            vectors: 1,
            trials: 0,
            backups: 0,
            seconds: 0.0,
            stop: Stop::Gap,
        };
        assert_eq!(sol.gap(), 3.0);
        sol.upper = Some(b(12.0));
        assert_eq!(sol.gap(), 5.0);
        sol.upper = None;
        assert_eq!(sol.gap(), 5.0);
    }

    /// `after`: seconds added; not a number or ≤ 0 is now; past a year, a
    /// year.
    #[test]
    fn after_clamps_to_now_and_a_year() {
        let t = Instant::now();
        assert_eq!(after(t, 2.5), t + Duration::from_millis(2500));
        for s in [0.0, -3.0, f64::NAN, f64::NEG_INFINITY] {
            assert_eq!(after(t, s), t, "{s}");
        }
        for s in [1e300, f64::INFINITY] {
            assert_eq!(after(t, s), t + Duration::from_secs(365 * 86400), "{s}");
        }
    }

    /// Perseus's share of the time is a share: none of it, no stage, and
    /// the search starts from the blind policies (Tiger: always listening,
    /// −20 at b₀, before the search).
    #[test]
    fn perseus_takes_only_its_share_of_the_time() {
        let m = crate::pomdp::load("tiger").unwrap();
        let s = SearchSettings { gap: 0.01, perseus_share: 0.0, ..quick(5.0) };
        let sol = search(&m, infinite(&m), &s, &mut |_| {}).unwrap();
        assert_eq!(sol.perseus.iterations, 0, "{sol:?}");
        assert!((sol.perseus.bound.start + 20.0).abs() < 1e-6, "{sol:?}");
        assert_eq!(sol.stop, Stop::Gap, "{sol:?}");
    }

    /// Tiger closes to 0.01 in a fraction of its budget, around the
    /// published 19.37, and the sawtooth bound is far below FIB's 87.18.
    #[test]
    fn tiger_bounds_close_at_the_optimum() {
        let m = crate::pomdp::load("tiger").unwrap();
        let s = SearchSettings { gap: 0.01, ..quick(5.0) };
        let sol = search(&m, infinite(&m), &s, &mut |_| {}).unwrap();
        let u = sol.upper.unwrap();
        assert_eq!(sol.stop, Stop::Gap, "{sol:?}");
        assert!(u.start >= sol.lower.start && u.start - sol.lower.start <= 0.01, "{sol:?}");
        assert!((sol.lower.start - 19.37).abs() < 0.01 && u.start < sol.fib.start - 60.0, "{sol:?}");
        assert!(u.first_observation >= sol.lower.first_observation - 1e-9);
        // FIB's corners are far off: it took trials, each backing up.
        assert!(sol.trials > 0 && sol.backups >= sol.trials, "{sol:?}");
    }

    /// Over 30 random POMDPs: the sawtooth bound lies under FIB and above
    /// the lower bound, at b₀ and after x₀, and above the exact value of
    /// every controller tried after x₀ (random FSCs, the best memoryless
    /// policy found by enumeration, an independent Perseus run with more
    /// beliefs at b₀): all of them are at most the optimum.
    #[test]
    fn sawtooth_is_above_every_controller_on_random_pomdps() {
        let mut rng = Rng::seed_from_u64(32);
        let eps = 1e-7;
        for case in 0..30 {
            let m = random_pomdp(&mut rng);
            let sol = search(&m, infinite(&m), &quick(0.1), &mut |_| {}).unwrap();
            let u = sol.upper.unwrap();
            let l = sol.lower;
            assert!(l.start <= u.start + eps && u.start <= sol.fib.start + eps, "case {case}: {sol:?}");
            assert!(l.first_observation <= u.first_observation + eps, "case {case}: {sol:?}");
            assert!(u.first_observation <= sol.fib.first_observation + eps, "case {case}: {sol:?}");
            let other = super::super::perseus(
                &m,
                infinite(&m),
                PerseusSettings { beliefs: 400, max_iterations: 1000, seed: case },
            )
            .unwrap();
            assert!(other.bound.start <= u.start + eps, "case {case}: Perseus {other:?} above {u:?}");
            for _ in 0..5 {
                let v = crate::evaluate::fsc_value(&m, &random_fsc(&m, &mut rng)).unwrap();
                assert!(v <= u.first_observation + eps, "case {case}: FSC {v} above {u:?}");
            }
            if let Ok((v, _)) = crate::evaluate::best_without_oois(&m) {
                assert!(v <= u.first_observation + eps, "case {case}: memoryless {v} above {u:?}");
            }
        }
    }

    /// A fully observable POMDP (the observation is the next state): its
    /// optimum is the MDP's, which QMDP computes exactly, at every belief;
    /// the sawtooth bound comes down to it and meets the lower bound.
    #[test]
    fn bounds_meet_on_a_fully_observable_problem() {
        let mut rng = Rng::seed_from_u64(7);
        for case in 0..5 {
            let m = random_pomdp(&mut rng);
            let ns = m.states.len();
            let mut text =
                format!("discount: {}\nstates: {ns}\nactions: {}\nobservations: {ns}\n", m.discount, m.actions.len());
            for a in 0..m.actions.len() {
                for s in 0..ns {
                    for (s2, p) in m.transitions(s, a) {
                        text += &format!("T: {a} : {s} : {s2} {p}\n");
                    }
                    text += &format!("R: {a} : {s} : * : * {}\n", m.expected_reward(s, a));
                }
            }
            for s in 0..ns {
                text += &format!("O: * : {s} : {s} 1.0\n");
            }
            let start: Vec<String> = m.start.iter().map(|p| p.to_string()).collect();
            text += &format!("start: {}\n", start.join(" "));
            let full = crate::pomdp::Pomdp::parse(&text).unwrap();
            let sol = search(&full, infinite(&full), &SearchSettings { gap: 1e-6, ..quick(2.0) }, &mut |_| {}).unwrap();
            let u = sol.upper.unwrap();
            assert_eq!(sol.stop, Stop::Gap, "case {case}: {sol:?}");
            // After x₀ the state is known: QMDP is the optimum there.
            assert!((u.first_observation - sol.qmdp.first_observation).abs() < 1e-5, "case {case}: {sol:?}");
            assert!(u.first_observation - sol.lower.first_observation <= 1e-6, "case {case}: {sol:?}");
        }
    }

    /// The shipped controllers (Tiger's, ABAB's, Tag's uniform one) are
    /// under the sawtooth bound of their POMDP after x₀, and ABAB's
    /// two-node controller, optimal, meets it.
    #[test]
    fn shipped_fscs_are_under_the_sawtooth_bound() {
        let dir = env!("CARGO_MANIFEST_DIR");
        for (pomdp, fsc, seconds) in [
            ("tiger", "fscs/tiger-listen-open.toml", 1.0),
            ("abab", "fscs/abab.toml", 1.0),
            ("tests/data/pomdp/tag.pomdp", "tests/data/pomdp/tag-uniform.toml", 2.0),
        ] {
            let path = |p: &str| if p.contains('/') { format!("{dir}/{p}") } else { p.to_string() };
            let m = crate::pomdp::load(&path(pomdp)).unwrap();
            let v = crate::evaluate::fsc_value(&m, &crate::fsc::Fsc::load(&path(fsc)).unwrap()).unwrap();
            let s = SearchSettings { gap: 1e-4, ..quick(seconds) };
            let sol = search(&m, infinite(&m), &s, &mut |_| {}).unwrap();
            let u = sol.upper.unwrap();
            assert!(v <= u.first_observation + 1e-9, "{fsc}: {v} above {u:?}");
            assert!(u.first_observation <= sol.fib.first_observation + 1e-9, "{fsc}: {sol:?}");
            if pomdp == "abab" {
                assert!(u.first_observation - v < 1e-3, "{fsc}: {v} vs {u:?}");
            }
        }
    }

    /// Progress is reported a quarter second apart, not at every trial:
    /// Tiger searched for 0.6 s towards a gap it cannot reach (−1) makes
    /// many trials and at most 1 + 0.6/0.25 reports.
    #[test]
    fn progress_is_reported_every_quarter_second() {
        let m = crate::pomdp::load("tiger").unwrap();
        let mut reports: Vec<Progress> = vec![];
        let sol =
            search(&m, infinite(&m), &SearchSettings { gap: -1.0, ..quick(0.6) }, &mut |p| reports.push(*p)).unwrap();
        assert_eq!(sol.stop, Stop::Time);
        assert!(reports.len() as f64 <= 1.0 + sol.seconds / 0.25, "{} reports, {sol:?}", reports.len());
        for (i, r) in reports.iter().enumerate() {
            assert!(r.seconds >= 0.25 * (i + 1) as f64 && r.lower <= r.upper + 1e-9, "{reports:?}");
        }
        assert!(sol.trials > 10, "{sol:?}");
    }

    /// The bound after x₀ closes too, by the trials from the first-
    /// observation beliefs: Tiger with a first action `peek` (cost 2, the
    /// tiger heard right 70% of the time) whose observation is x₀'s, so the
    /// beliefs after x₀, (0.7, 0.3) and (0.3, 0.7), are none that trials
    /// from b₀ reach (they listen: odds (0.85/0.15)^k).
    #[test]
    fn the_bound_after_the_first_observation_closes_too() {
        let text = "discount: 0.95\nstates: left right\nactions: peek listen open-left open-right\n\
                    observations: hear-left hear-right\nT: peek identity\nT: listen identity\n\
                    T: open-left uniform\nT: open-right uniform\nO: peek\n0.7 0.3\n0.3 0.7\n\
                    O: listen\n0.85 0.15\n0.15 0.85\nO: open-left uniform\nO: open-right uniform\n\
                    R: peek : * : * : * -2\nR: listen : * : * : * -1\nR: open-left : left : * : * -100\n\
                    R: open-left : right : * : * 10\nR: open-right : left : * : * 10\n\
                    R: open-right : right : * : * -100\n";
        let m = crate::pomdp::Pomdp::parse(text).unwrap();
        let sol = search(&m, infinite(&m), &SearchSettings { gap: 0.01, ..quick(10.0) }, &mut |_| {}).unwrap();
        let u = sol.upper.unwrap();
        assert_eq!(sol.stop, Stop::Gap, "{sol:?}");
        assert!(u.first_observation - sol.lower.first_observation <= 0.01, "{sol:?}");
    }

    /// The time limit holds on Tag (870 states) even with a gap it cannot
    /// reach, and the bounds it leaves are still ordered.
    #[test]
    fn the_time_limit_holds() {
        let m = crate::pomdp::load(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/pomdp/tag.pomdp")).unwrap();
        let t = Instant::now();
        let mut reports: Vec<Progress> = vec![];
        let sol =
            search(&m, infinite(&m), &SearchSettings { gap: 0.0, ..quick(1.0) }, &mut |p| reports.push(*p)).unwrap();
        // Well past 1 s only if a step were unbounded (a shared machine may
        // stretch one step, so the margin is wide).
        assert!(t.elapsed().as_secs_f64() < 6.0, "{:?}", t.elapsed());
        for (i, r) in reports.iter().enumerate() {
            assert!(r.seconds >= 0.25 * (i + 1) as f64 && r.lower <= r.upper, "{reports:?}");
        }
        assert_eq!(sol.stop, Stop::Time);
        let u = sol.upper.unwrap();
        assert!(sol.lower.start <= u.start && u.start <= sol.fib.start + 1e-9, "{sol:?}");
    }
}
