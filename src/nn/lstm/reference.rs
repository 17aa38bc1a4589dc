//! The LSTM written for clarity, one step and one cache at a time, with
//! libm's `exp` and `tanh`: the oracle the tests check [`super::Tape`]
//! against, and the baseline `cargo bench` measures it against.
//!
//! This was the crate's LSTM until the tape replaced it; it allocates a
//! cache per step and calls libm for each of its `5U` activations, which
//! took most of an acting step.

use super::super::{axpy, dot, sigmoid, SparseInput};
use super::{Gate, Lstm};

/// The gates' activation.
fn gate(layer: &Lstm, x: f32) -> f32 {
    match layer.gate {
        Gate::Sigmoid => sigmoid(x),
        Gate::HardSigmoid => (0.2 * x + 0.5).clamp(0.0, 1.0),
    }
}

/// Its derivative, from its value `y`.
fn gate_slope(layer: &Lstm, y: f32) -> f32 {
    match layer.gate {
        Gate::Sigmoid => y * (1.0 - y),
        Gate::HardSigmoid if y > 0.0 && y < 1.0 => 0.2,
        Gate::HardSigmoid => 0.0,
    }
}

/// What one step keeps for the backward pass.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepCache {
    /// The state before the step.
    pub h_prev: Vec<f32>,
    /// The cell before the step.
    pub c_prev: Vec<f32>,
    /// Activated gates `[i, f, g, o]` (`4U`).
    pub gates: Vec<f32>,
    /// `tanh(c')`.
    pub tanh_c: Vec<f32>,
    /// The cell after the step.
    pub c: Vec<f32>,
    /// The output `h'`.
    pub h: Vec<f32>,
}

impl StepCache {
    /// A zero cache for `units` units.
    pub fn new(units: usize) -> StepCache {
        StepCache {
            h_prev: vec![0.0; units],
            c_prev: vec![0.0; units],
            gates: vec![0.0; 4 * units],
            tanh_c: vec![0.0; units],
            c: vec![0.0; units],
            h: vec![0.0; units],
        }
    }
}

/// One step from `(cache.h_prev, cache.c_prev)` on input `x`.
pub fn step(layer: &Lstm, params: &[f32], x: &SparseInput, cache: &mut StepCache) {
    let u = layer.units;
    let g4 = 4 * u;
    let z = &mut cache.gates;
    z.copy_from_slice(&params[layer.b()]);
    let w = &params[layer.w()];
    for &(i, v) in x {
        axpy(v, &w[i as usize * g4..(i as usize + 1) * g4], z);
    }
    let r = &params[layer.r()];
    for (j, &hj) in cache.h_prev.iter().enumerate() {
        axpy(hj, &r[j * g4..(j + 1) * g4], z);
    }
    for k in 0..u {
        let (i, f, g, o) = (gate(layer, z[k]), gate(layer, z[u + k]), z[2 * u + k].tanh(), gate(layer, z[3 * u + k]));
        (z[k], z[u + k], z[2 * u + k], z[3 * u + k]) = (i, f, g, o);
        cache.c[k] = f * cache.c_prev[k] + i * g;
        cache.tanh_c[k] = cache.c[k].tanh();
        cache.h[k] = o * cache.tanh_c[k];
    }
}

/// Runs from the zero state over `inputs`, one new cache per step.
pub fn run<'x>(layer: &Lstm, params: &[f32], inputs: impl IntoIterator<Item = &'x SparseInput>) -> Vec<StepCache> {
    let mut caches: Vec<StepCache> = Vec::new();
    for x in inputs {
        let mut c = StepCache::new(layer.units);
        if let Some(prev) = caches.last() {
            c.h_prev.copy_from_slice(&prev.h);
            c.c_prev.copy_from_slice(&prev.c);
        }
        step(layer, params, x, &mut c);
        caches.push(c);
    }
    caches
}

/// Backpropagation through time over one sequence from the zero state:
/// `dh[t]` is the loss gradient with respect to `caches[t].h` from above.
/// Accumulates into `grads`.
pub fn backward_sequence(
    layer: &Lstm,
    params: &[f32],
    grads: &mut [f32],
    inputs: &[&SparseInput],
    caches: &[StepCache],
    dh: &[Vec<f32>],
) {
    let u = layer.units;
    let g4 = 4 * u;
    let (mut dh_next, mut dc_next, mut dz) = (vec![0.0; u], vec![0.0; u], vec![0.0; g4]);
    let r = &params[layer.r()];
    for t in (0..caches.len()).rev() {
        let c = &caches[t];
        for k in 0..u {
            let (i, f, g, o) = (c.gates[k], c.gates[u + k], c.gates[2 * u + k], c.gates[3 * u + k]);
            let dhk = dh[t][k] + dh_next[k];
            let dc = dhk * o * (1.0 - c.tanh_c[k] * c.tanh_c[k]) + dc_next[k];
            dz[k] = dc * g * gate_slope(layer, i);
            dz[u + k] = dc * c.c_prev[k] * gate_slope(layer, f);
            dz[2 * u + k] = dc * i * (1.0 - g * g);
            dz[3 * u + k] = dhk * c.tanh_c[k] * gate_slope(layer, o);
            dc_next[k] = dc * f;
        }
        for (gb, d) in grads[layer.b()].iter_mut().zip(&dz) {
            *gb += d;
        }
        let w = layer.w();
        for &(i, v) in inputs[t] {
            axpy(v, &dz, &mut grads[w.start + i as usize * g4..w.start + (i as usize + 1) * g4]);
        }
        let rr = layer.r();
        for (j, &hj) in c.h_prev.iter().enumerate() {
            axpy(hj, &dz, &mut grads[rr.start + j * g4..rr.start + (j + 1) * g4]);
            dh_next[j] = dot(&r[j * g4..(j + 1) * g4], &dz);
        }
    }
}
