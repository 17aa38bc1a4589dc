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
//! [`crate::pomdp::PomdpEnv`] draws them. Both systems are solved by LU
//! decomposition (nalgebra); γ must be below 1.

use crate::fsc::{Fsc, OptionsPolicy};
use crate::pomdp::Pomdp;
use nalgebra::{DMatrix, DVector};

fn solve(a: DMatrix<f64>, b: DVector<f64>) -> Result<DVector<f64>, String> {
    a.lu().solve(&b).ok_or_else(|| "the joint chain's linear system is singular".to_string())
}

fn check_discount(m: &Pomdp) -> Result<f64, String> {
    if m.discount >= 1.0 {
        return Err(format!("exact evaluation needs a discount below 1, the POMDP has {}", m.discount));
    }
    Ok(m.discount)
}

/// The exact value of `fsc` on `m`.
pub fn fsc_value(m: &Pomdp, fsc: &Fsc) -> Result<f64, String> {
    fsc.check_fits(m.actions.len(), m.observations.len())?;
    let gamma = check_discount(m)?;
    let (ns, nn, no, na) = (m.states.len(), fsc.nodes, m.observations.len(), m.actions.len());
    let idx = |s: usize, n: usize| s * nn + n;
    let mut a = DMatrix::<f64>::identity(ns * nn, ns * nn);
    let mut b = DVector::<f64>::zeros(ns * nn);
    for s in 0..ns {
        for n in 0..nn {
            let i = idx(s, n);
            for act in 0..na {
                let pa = fsc.action[n][act];
                if pa == 0.0 {
                    continue;
                }
                b[i] += pa * m.expected_reward(s, act);
                for (s2, x, p) in m.outcomes(s, act) {
                    for n2 in 0..nn {
                        a[(i, idx(s2, n2))] -= gamma * pa * p * fsc.successor[n][x][n2];
                    }
                }
            }
        }
    }
    let v = solve(a, b)?;
    let mut total = 0.0;
    for s in 0..ns {
        for x in 0..no {
            for n in 0..nn {
                total += m.start[s] * m.o[0][s][x] * fsc.initial[x][n] * v[idx(s, n)];
            }
        }
    }
    Ok(total)
}

/// The exact value of a memoryless top level over options with OOIs on `m`.
pub fn options_value(m: &Pomdp, p: &OptionsPolicy) -> Result<f64, String> {
    let gamma = check_discount(m)?;
    let (ns, no, na, nw) = (m.states.len(), m.observations.len(), m.actions.len(), p.names.len());
    if p.mu.len() != no || p.policy.iter().any(|rows| rows.len() != no || rows.iter().any(|r| r.len() != na)) {
        return Err(format!("the options do not fit the POMDP's {no} observations and {na} actions"));
    }
    let idx = |s: usize, x: usize, w: usize| (s * no + x) * nw + w;
    let n = ns * no * nw;
    let no_option = |x: usize, prev: Option<usize>| {
        let after = prev.map_or("at the start".to_string(), |o| format!("after {}", p.names[o]));
        format!("no option may start {after} in observation {}", m.observations[x])
    };
    // The top level's distributions, computed once.
    let mut top: Vec<Vec<Option<Vec<f64>>>> = vec![vec![None; nw + 1]; no];
    for (x, row) in top.iter_mut().enumerate() {
        row[0] = p.top_level(x, None);
        for w in 0..nw {
            row[w + 1] = p.top_level(x, Some(w));
        }
    }
    let mut a = DMatrix::<f64>::identity(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for s in 0..ns {
        for x in 0..no {
            for w in 0..nw {
                let i = idx(s, x, w);
                let beta = p.termination[w][x];
                for act in 0..na {
                    let pa = p.policy[w][x][act];
                    if pa == 0.0 {
                        continue;
                    }
                    b[i] += pa * m.expected_reward(s, act);
                    for (s2, x2, p) in m.outcomes(s, act) {
                        let q = gamma * pa * p;
                        if beta < 1.0 {
                            a[(i, idx(s2, x2, w))] -= q * (1.0 - beta);
                        }
                        if beta > 0.0 {
                            let d = top[x2][w + 1].as_ref().ok_or_else(|| no_option(x2, Some(w)))?;
                            for (w2, &pw) in d.iter().enumerate() {
                                if pw > 0.0 {
                                    a[(i, idx(s2, x2, w2))] -= q * beta * pw;
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    let v = solve(a, b)?;
    let mut total = 0.0;
    for s in 0..ns {
        for x in 0..no {
            let px = m.start[s] * m.o[0][s][x];
            if px == 0.0 {
                continue;
            }
            let d = top[x][0].as_ref().ok_or_else(|| no_option(x, None))?;
            for (w, &pw) in d.iter().enumerate() {
                total += px * pw * v[idx(s, x, w)];
            }
        }
    }
    Ok(total)
}

/// The best value of a deterministic memoryless top level over one-step
/// options without OOIs, by enumeration: with every initiation set
/// Ω × (O ∪ {∅}), such a policy picks the same option, hence the same
/// action distribution, whenever it sees the same observation, so it is a
/// deterministic map from observations to actions; all |A|^|Ω| of them are
/// evaluated exactly. Returns (value, the map).
pub fn best_without_oois(m: &Pomdp) -> Result<(f64, Vec<usize>), String> {
    let (no, na) = (m.observations.len(), m.actions.len());
    let count = (na as u64).checked_pow(no as u32).filter(|&c| c <= 1 << 20).ok_or("too many policies to enumerate")?;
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
    best.ok_or_else(|| "no policy".into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pomdp::{load, PomdpEnv};
    use crate::Rng;
    use rand::{Rng as _, SeedableRng};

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

    fn random_pomdp(rng: &mut Rng) -> Pomdp {
        let ns = rng.random_range(1..=4);
        let na = rng.random_range(1..=3);
        let no = rng.random_range(1..=3);
        Pomdp {
            states: (0..ns).map(|i| i.to_string()).collect(),
            actions: (0..na).map(|i| i.to_string()).collect(),
            observations: (0..no).map(|i| i.to_string()).collect(),
            discount: rng.random_range(0.5..0.95),
            t: (0..na).map(|_| (0..ns).map(|_| random_distribution(ns, rng)).collect()).collect(),
            o: (0..na).map(|_| (0..ns).map(|_| random_distribution(no, rng)).collect()).collect(),
            r: (0..na)
                .map(|_| {
                    (0..ns)
                        .map(|_| (0..ns).map(|_| (0..no).map(|_| rng.random_range(-2.0..2.0)).collect()).collect())
                        .collect()
                })
                .collect(),
            start: random_distribution(ns, rng),
        }
    }

    fn random_fsc(m: &Pomdp, rng: &mut Rng) -> Fsc {
        let n = rng.random_range(1..=3);
        let (na, no) = (m.actions.len(), m.observations.len());
        Fsc {
            nodes: n,
            action: (0..n).map(|_| random_distribution(na, rng)).collect(),
            initial: (0..no).map(|_| random_distribution(n, rng)).collect(),
            successor: (0..n).map(|_| (0..no).map(|_| random_distribution(n, rng)).collect()).collect(),
        }
    }

    /// Theorem 1 as a property: for random POMDPs and random stochastic
    /// FSCs, the FSC and its reduction have the same exact value (to 1e-9),
    /// and both agree with Monte-Carlo estimates within 4.5 standard errors.
    #[test]
    fn reduction_has_the_fscs_value_on_random_pomdps() {
        let mut rng = Rng::seed_from_u64(2018);
        for case in 0..40 {
            let m = random_pomdp(&mut rng);
            let fsc = random_fsc(&m, &mut rng);
            let v = fsc_value(&m, &fsc).unwrap();
            let reduction = fsc.reduce();
            let r = options_value(&m, &reduction).unwrap();
            assert!((v - r).abs() < 1e-9, "case {case}: FSC {v}, reduction {r}");
            if case % 4 == 0 {
                let model = std::sync::Arc::new(m.clone());
                let steps = ((1e-6f64).ln() / m.discount.ln()).ceil() as usize;
                for which in 0..2 {
                    let mut env = PomdpEnv::new(model.clone(), steps);
                    let samples: Vec<f64> = (0..4000)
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
                }
            }
        }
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
