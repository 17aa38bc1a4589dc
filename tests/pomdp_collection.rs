//! The forms of `.pomdp` file found in the classic collection, each in a
//! file of our own under `tests/data/pomdp/` (issue 16): rounding, plural
//! `values`, a colon before values, rewards by (a, s), (a, s, s′) and
//! (a, s, s′, o), a large sparse model, and Pineau's Tag (870 states, from
//! `scripts/tag.py`) loaded, run and evaluated.

use ooi::evaluate::{evaluate_fsc, evaluate_options, Method, Solver, ITERATIVE_RESIDUAL};
use ooi::fsc::Fsc;
use ooi::pomdp::{load, Pomdp, PomdpEnv};
use ooi::Rng;
use rand::SeedableRng;
use std::sync::Arc;

fn data(name: &str) -> String {
    format!("{}/tests/data/pomdp/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn read(name: &str) -> Pomdp {
    load(&data(name)).unwrap_or_else(|e| panic!("{e}"))
}

fn text(name: &str) -> String {
    std::fs::read_to_string(data(name)).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-15
}

fn state(m: &Pomdp, name: &str) -> usize {
    m.states.iter().position(|s| s == name).unwrap_or_else(|| panic!("no state {name}"))
}

/// Each row of T and O and b₀ sums to 1 (to rounding) once read.
fn assert_distributions(m: &Pomdp) {
    assert!((m.start.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    for a in 0..m.actions.len() {
        for s in 0..m.states.len() {
            let t: f64 = m.transitions(s, a).map(|e| e.1).sum();
            let o: f64 = m.observation_probabilities(a, s).map(|e| e.1).sum();
            assert!((t - 1.0).abs() < 1e-12 && (o - 1.0).abs() < 1e-12, "action {a}, state {s}: {t}, {o}");
        }
    }
}

#[test]
fn six_decimal_rounding_is_renormalised() {
    let m = read("rounding.pomdp");
    assert_distributions(&m);
    // start: 4 × 0.250002 = 1.000008.
    assert!(m.start.iter().all(|&p| close(p, 0.25)), "{:?}", m.start);
    // T: move : 0 sums to 0.999999; : 1 to 1.000001.
    for s2 in 0..3 {
        assert!(close(m.transition(0, 1, s2), 1.0 / 3.0), "{}", m.transition(0, 1, s2));
    }
    assert_eq!(m.transition(0, 1, 3), 0.0);
    // Divided by the sum as f64 adds it, in the row's order.
    let sum = 0.333334 + 0.333334 + 0.333333;
    assert_eq!(m.transition(1, 1, 1), 0.333334 / sum);
    assert_eq!(m.transition(1, 1, 3), 0.333333 / sum);
    // O sums to 1.000004 for state 0, 0.999999 for state 1; 0.5 0.5 is kept.
    assert_eq!(m.observation(0, 0, 0), 0.900001 / (0.900001 + 0.100003));
    assert_eq!(m.observation(1, 1, 1), 0.899999 / (0.1 + 0.899999));
    assert_eq!(m.observation(1, 2, 0), 0.5);
    // One more digit off and the file is refused, with the tolerance named.
    let e = Pomdp::parse(&text("rounding.pomdp").replace("0.100003", "0.100013")).unwrap_err();
    assert_eq!(e.line, 15);
    assert!(e.message.starts_with("O: action `stay`, end state `0`: the probabilities sum to 1.000014"), "{e}");
    assert!(e.message.ends_with("not 1 (within 1e-5; is an entry missing?)"), "{e}");
}

#[test]
fn plural_values_are_read() {
    let m = read("rewards-plural.pomdp");
    assert_eq!(m.reward(0, 0, 1, 1), 2.0);
    assert_eq!(m.reward(1, 1, 1, 1), -1.0);
    assert_eq!(m.transition(0, 0, 1), 1.0);
    let costs = Pomdp::parse(&text("rewards-plural.pomdp").replace("rewards", "costs")).unwrap();
    assert_eq!(costs.reward(0, 0, 1, 1), -2.0);
}

/// The colon-before-value file is Tiger, entry for entry.
#[test]
fn a_colon_before_the_value_is_read() {
    let m = read("trailing-colon.pomdp");
    assert_eq!(m, load("tiger").unwrap());
    assert_eq!(m.observation(0, 1, 1), 0.85);
    assert_eq!(m.reward(1, 0, 1, 0), -100.0);
}

#[test]
fn rewards_by_action_and_state() {
    let m = read("reward-by-action-state.pomdp");
    let (step, rest) = (0, 1);
    for s2 in 0..3 {
        for x in 0..2 {
            assert_eq!(m.reward(step, 2, s2, x), 3.0);
            assert_eq!(m.reward(step, 0, s2, x), -1.0);
            assert_eq!(m.reward(rest, 1, s2, x), 0.5);
            assert_eq!(m.reward(rest, 2, s2, x), -1.0);
        }
    }
    assert_eq!(m.expected_reward(2, step), 3.0);
    // One number per (a, s) pair.
    assert_eq!(m.tables().2.n_entries(), 6);
}

#[test]
fn rewards_by_end_state() {
    let m = read("reward-by-end-state.pomdp");
    let (try_, reset) = (0, 1);
    let (s0, s1, s2) = (0, 1, 2);
    for x in 0..2 {
        assert_eq!(m.reward(try_, s0, s1, x), 10.0);
        assert_eq!(m.reward(try_, s0, s2, x), -5.0);
        assert_eq!(m.reward(try_, s0, s0, x), 0.0);
        assert_eq!(m.reward(try_, s1, s1, x), 0.0);
        assert_eq!(m.reward(reset, s1, s0, x), -1.0);
        assert_eq!(m.reward(reset, s1, s1, x), 0.0);
    }
    assert_eq!(m.reward(reset, s2, s0, 0), -2.0);
    assert_eq!(m.reward(reset, s2, s0, 1), -3.0);
    assert!(close(m.expected_reward(s0, try_), 0.4 * 10.0 - 0.6 * 5.0));
    assert!(close(m.expected_reward(s2, reset), -2.5));
}

#[test]
fn rewards_by_observation() {
    let m = read("reward-by-observation.pomdp");
    let (guess_a, guess_b) = (0, 1);
    let (x, y) = (0, 1);
    for s in 0..2 {
        for s2 in 0..2 {
            assert_eq!(m.reward(guess_a, s, s2, 0), 1.0);
            assert_eq!(m.reward(guess_a, s, s2, 1), -1.0);
            // The matrix form for s = x.
            assert_eq!(m.reward(guess_b, x, s2, 0), -1.0);
            assert_eq!(m.reward(guess_b, x, s2, 1), 1.0);
        }
    }
    assert_eq!(m.reward(guess_b, y, y, 1), 2.0);
    assert_eq!(m.reward(guess_b, y, y, 0), 0.0);
    assert_eq!(m.reward(guess_b, y, x, 1), 0.0);
    // From x: s′ is x or y with 1/2; guess-a pays P(a) − P(b).
    assert!(close(m.expected_reward(x, guess_a), 0.5 * (0.9 - 0.1) + 0.5 * (0.2 - 0.8)));
}

/// 5,000 states and observations: 5·10¹¹ dense reward entries, about
/// 60,000 stored; evaluated by value iteration (5,000 unknowns).
#[test]
fn a_large_sparse_model_loads_runs_and_evaluates() {
    let m = read("large-sparse.pomdp");
    assert_eq!((m.states.len(), m.actions.len(), m.observations.len()), (5000, 4, 5000));
    assert_distributions(&m);
    assert!(m.n_entries() < 70_000, "{}", m.n_entries());
    let (next, stay, jump, back) = (0, 1, 2, 3);
    assert_eq!(m.transition(0, next, 1), 1.0);
    assert_eq!(m.transition(0, next, 0), 0.0);
    assert_eq!(m.transition(1, next, 2), 1.0);
    assert_eq!(m.transition(2, next, 0), 1.0);
    assert_eq!(m.transition(77, stay, 77), 1.0);
    assert_eq!(m.transition(77, jump, 0), 1.0);
    assert_eq!(m.transition(77, back, 4999), 1.0);
    assert_eq!(m.observation(next, 1, 1), 1.0);
    assert_eq!(m.observation(next, 2, 0), 1.0);
    assert_eq!(m.reward(jump, 4999, 0, 0), 100.0);
    assert_eq!(m.reward(next, 1, 2, 1), 7.0);
    assert_eq!(m.reward(next, 1, 2, 0), -1.0);
    // back, then jump, forever: −1, then 100 and −1 in turns from 4999.
    let fsc = Fsc {
        nodes: 2,
        action: vec![vec![0.0, 0.0, 0.0, 1.0], vec![0.0, 0.0, 1.0, 0.0]],
        initial: vec![vec![1.0, 0.0]; 5000],
        successor: vec![vec![vec![0.0, 1.0]; 5000], vec![vec![1.0, 0.0]; 5000]],
    };
    let e = evaluate_fsc(&m, &fsc, Solver::Auto).unwrap();
    assert!(matches!(e.method, Method::ValueIteration { .. }), "{e}");
    assert!(e.residual <= ITERATIVE_RESIDUAL);
    let g: f64 = 0.99;
    let exact = (-1.0 + 100.0 * g) / (1.0 - g * g);
    assert!((e.value - exact).abs() < 1e-7, "{} vs {exact}", e.value);
    // And as an environment: the same returns, episode for episode.
    let mut env = PomdpEnv::new(Arc::new(m), 50);
    let mut rng = Rng::seed_from_u64(5);
    let ret = fsc.run_episode(&mut env, 1.0, 50, &mut rng).unwrap();
    assert_eq!(ret, 25.0 * 99.0);
}

fn tag_uniform() -> Fsc {
    Fsc::load(&data("tag-uniform.toml")).unwrap()
}

#[test]
fn tag_loads_with_its_entries() {
    let t0 = std::time::Instant::now();
    let m = read("tag.pomdp");
    eprintln!("Tag read in {:?}", t0.elapsed());
    assert_eq!((m.states.len(), m.actions.len(), m.observations.len()), (870, 5, 30));
    assert_distributions(&m);
    // Dense R would be 113,535,000 numbers; sparse everything is < 20,000.
    assert!(m.n_entries() < 20_000, "{}", m.n_entries());
    let north = 0;
    let tag = 4;
    // Robot in cell 0, opponent in 5 (bottom row): the robot goes north to
    // 10; the opponent stays (0.2) or moves east to 6 or north to 15 (0.4).
    let s = state(&m, "r0-o5");
    let next: Vec<(String, f64)> = m.transitions(s, north).map(|(s2, p)| (m.states[s2].clone(), p)).collect();
    assert_eq!(next, [("r10-o5".into(), 0.2), ("r10-o6".into(), 0.4), ("r10-o15".into(), 0.4)]);
    // Opponent in 15, above 5: away from cell 0 are east (16) and north
    // (20, the block's first cell); `tag` leaves the robot where it is.
    let s = state(&m, "r0-o15");
    let to: Vec<usize> = m.transitions(s, tag).map(|e| e.0).collect();
    assert_eq!(to, [state(&m, "r0-o15"), state(&m, "r0-o16"), state(&m, "r0-o20")]);
    // Robot in 6, opponent in 24 (straight above, in the block): away are
    // west (23), east (25) and north (27), 0.266667 each, so the row sums
    // to 1.000001 and is divided by that sum.
    let s = state(&m, "r6-o24");
    let row: Vec<(usize, f64)> = m.transitions(s, tag).collect();
    let sum = 0.266667 + 0.2 + 0.266667 + 0.266667;
    let cells = ["r6-o23", "r6-o24", "r6-o25", "r6-o27"].map(|n| state(&m, n));
    let p = [0.266667 / sum, 0.2 / sum, 0.266667 / sum, 0.266667 / sum];
    assert_eq!(row, cells.into_iter().zip(p).collect::<Vec<_>>());
    // Tagging in the opponent's cell: tagged, +10; elsewhere −10; moves −1.
    let same = state(&m, "r3-o3");
    assert_eq!(m.transitions(same, tag).collect::<Vec<_>>(), [(state(&m, "r3-tagged"), 1.0)]);
    assert_eq!(m.reward(tag, same, state(&m, "r3-tagged"), 29), 10.0);
    assert_eq!(m.expected_reward(state(&m, "r3-o4"), tag), -10.0);
    assert_eq!(m.expected_reward(state(&m, "r3-o4"), north), -1.0);
    assert_eq!(m.expected_reward(state(&m, "r3-tagged"), north), 0.0);
    // The robot's cell is seen, and the opponent when they share it.
    assert_eq!(m.observation(north, state(&m, "r3-o4"), 3), 1.0);
    assert_eq!(m.observation(north, same, 29), 1.0);
    assert_eq!(m.start.iter().filter(|&&p| p > 0.0).count(), 841);
}

/// The one-node uniform FSC on Tag: its 870-unknown system by dense LU and
/// by value iteration agree; the reduction's 52,200 unknowns (870 states ×
/// 30 observations × 2 options) take value iteration and give the same
/// value; 20 simulated episodes per seed are reproducible.
#[test]
fn tag_evaluates_and_runs() {
    let m = read("tag.pomdp");
    let fsc = tag_uniform();
    let dense = evaluate_fsc(&m, &fsc, Solver::DenseLu).unwrap();
    let auto = evaluate_fsc(&m, &fsc, Solver::Auto).unwrap();
    assert_eq!(auto, dense, "870 unknowns are below the dense limit");
    let vi = evaluate_fsc(&m, &fsc, Solver::ValueIteration).unwrap();
    assert!(dense.residual < 1e-10, "{dense}");
    assert!(vi.residual <= ITERATIVE_RESIDUAL, "{vi}");
    // ‖V − V*‖∞ ≤ residual / (1 − γ).
    let bound = ITERATIVE_RESIDUAL / 0.05;
    assert!((vi.value - dense.value).abs() <= bound, "{} vs {}", vi.value, dense.value);
    let reduction = evaluate_options(&m, &fsc.reduce(), Solver::Auto).unwrap();
    assert!(matches!(reduction.method, Method::ValueIteration { .. }), "{reduction}");
    assert_eq!(reduction.unknowns, 870 * 30 * 2);
    assert!((reduction.value - dense.value).abs() <= 2.0 * bound, "{reduction} vs {dense}");
    // A step pays at least 0.8 · (−1) + 0.2 · (−10) in expectation under
    // the uniform walker, and at most 0 until it tags: V ∈ [−2.8 / 0.05, 0).
    assert!(dense.value < 0.0 && dense.value >= -56.0, "{dense}");

    let model = Arc::new(m);
    let episodes = |seed: u64| -> Vec<f64> {
        let mut env = PomdpEnv::new(model.clone(), 100);
        let mut rng = Rng::seed_from_u64(seed);
        (0..20).map(|_| fsc.run_episode(&mut env, 0.95, 100, &mut rng).unwrap()).collect()
    };
    let a = episodes(1);
    assert_eq!(a, episodes(1));
    assert_ne!(a, episodes(2));
    // A step pays between −10 and +10 (one tag, then 0).
    assert!(a.iter().all(|r| *r >= -200.0 && *r <= 10.0), "{a:?}");
}

/// `ooi evaluate` on Tag prints the two values and, on stderr, which solver
/// ran and its residual.
#[test]
fn ooi_evaluate_reports_the_method_and_residual() {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ooi"))
        .args(["evaluate", "--pomdp", &data("tag.pomdp"), "--fsc", &data("tag-uniform.toml")])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let out = String::from_utf8_lossy(&o.stdout);
    let values: Vec<f64> = out.lines().map(|l| l.split(": ").nth(1).unwrap().parse().unwrap()).collect();
    assert_eq!(values.len(), 2, "{out}");
    assert!((values[0] - values[1]).abs() < 1e-8, "{out}");
    assert!(err.contains("solver (fsc): dense LU on 870 unknowns"), "{err}");
    assert!(err.contains("solver (reduction): value iteration ("), "{err}");
    assert!(err.contains("on 52200 unknowns"), "{err}");
}
