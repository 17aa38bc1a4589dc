//! An LSTM layer (Hochreiter & Schmidhuber 1997) as a view into a flat
//! parameter vector, stepped one input at a time and trained by
//! backpropagation through time.
//!
//! With `U` units and gates in the order input, forget, cell, output:
//! `z = W x + R h + b` (`4U`), `i = σ(z_i)`, `f = σ(z_f)`, `g = tanh(z_g)`,
//! `o = σ(z_o)`, `c' = f ∘ c + i ∘ g`, `h' = o ∘ tanh(c')`.
//!
//! Shapes: `W` input-major (`n_in` rows of `4U`, so a one-hot input adds one
//! row), `R` (`U` rows of `4U`), `b` (`4U`, the forget gate's initialised to
//! 1 as Keras' `unit_forget_bias`). A [`StepCache`] keeps what one step's
//! backward pass needs; [`Lstm::backward_sequence`] runs through a whole
//! sequence of them.

use super::simd::multiversion;
use super::{axpy, dot, sigmoid, SparseInput};
use crate::Rng;
use rand::Rng as _;

/// An LSTM layer occupying `params[offset .. offset + size()]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Lstm {
    /// Inputs.
    pub n_in: usize,
    /// Units `U`.
    pub units: usize,
    /// Where its parameters start.
    pub offset: usize,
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
    /// A cache for `units` units.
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

impl Lstm {
    /// A layer whose parameters start at `offset`.
    pub fn new(n_in: usize, units: usize, offset: usize) -> Lstm {
        Lstm { n_in, units, offset }
    }

    /// Number of parameters.
    pub fn size(&self) -> usize {
        (self.n_in + self.units + 1) * 4 * self.units
    }

    fn w(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.n_in * 4 * self.units
    }
    fn r(&self) -> std::ops::Range<usize> {
        let s = self.w().end;
        s..s + self.units * 4 * self.units
    }
    fn b(&self) -> std::ops::Range<usize> {
        let s = self.r().end;
        s..s + 4 * self.units
    }

    /// Glorot-uniform input and recurrent weights, zero biases but the
    /// forget gate's, which start at 1.
    pub fn init(&self, params: &mut [f32], rng: &mut Rng) {
        let g = 4 * self.units;
        let limit_w = (6.0 / (self.n_in + g) as f32).sqrt();
        let limit_r = (6.0 / (self.units + g) as f32).sqrt();
        for p in &mut params[self.w()] {
            *p = rng.random_range(-limit_w..limit_w);
        }
        for p in &mut params[self.r()] {
            *p = rng.random_range(-limit_r..limit_r);
        }
        let b = self.b();
        params[b.clone()].fill(0.0);
        params[b.start + self.units..b.start + 2 * self.units].fill(1.0);
    }

    /// One step from `(cache.h_prev, cache.c_prev)` on input `x`; fills the
    /// rest of `cache`, the new state being `cache.h`, `cache.c`.
    pub fn step(&self, params: &[f32], x: &SparseInput, cache: &mut StepCache) {
        step(self, params, x, cache);
    }

    /// Backpropagation through time: `caches[t]` and `inputs[t]` are the
    /// steps of one sequence from its start, `dh[t]` the loss gradient with
    /// respect to `caches[t].h` from the layers above. Accumulates into
    /// `grads`; `scratch` is `6U` floats.
    pub fn backward_sequence(
        &self,
        params: &[f32],
        grads: &mut [f32],
        inputs: &[&SparseInput],
        caches: &[StepCache],
        dh: &[Vec<f32>],
        scratch: &mut Vec<f32>,
    ) {
        backward_sequence(self, params, grads, inputs, caches, dh, scratch);
    }
}

multiversion! {
    fn step(layer: &Lstm, params: &[f32], x: &SparseInput, cache: &mut StepCache) {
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
            if hj != 0.0 {
                axpy(hj, &r[j * g4..(j + 1) * g4], z);
            }
        }
        for k in 0..u {
            let i = sigmoid(z[k]);
            let f = sigmoid(z[u + k]);
            let g = z[2 * u + k].tanh();
            let o = sigmoid(z[3 * u + k]);
            z[k] = i;
            z[u + k] = f;
            z[2 * u + k] = g;
            z[3 * u + k] = o;
            let c = f * cache.c_prev[k] + i * g;
            cache.c[k] = c;
            cache.tanh_c[k] = c.tanh();
            cache.h[k] = o * cache.tanh_c[k];
        }
    }
}

multiversion! {
    fn backward_sequence(
        layer: &Lstm,
        params: &[f32],
        grads: &mut [f32],
        inputs: &[&SparseInput],
        caches: &[StepCache],
        dh: &[Vec<f32>],
        scratch: &mut Vec<f32>,
    ) {
        let u = layer.units;
        let g4 = 4 * u;
        scratch.clear();
        scratch.resize(6 * u, 0.0);
        let (dh_next, rest) = scratch.split_at_mut(u);
        let (dc_next, dz) = rest.split_at_mut(u);
        let r = &params[layer.r()];
        let (w_range, r_range, b_range) = (layer.w(), layer.r(), layer.b());
        for t in (0..caches.len()).rev() {
            let c = &caches[t];
            for k in 0..u {
                let (i, f, g, o) = (c.gates[k], c.gates[u + k], c.gates[2 * u + k], c.gates[3 * u + k]);
                let dhk = dh[t][k] + dh_next[k];
                let dc = dhk * o * (1.0 - c.tanh_c[k] * c.tanh_c[k]) + dc_next[k];
                dz[k] = dc * g * i * (1.0 - i);
                dz[u + k] = dc * c.c_prev[k] * f * (1.0 - f);
                dz[2 * u + k] = dc * i * (1.0 - g * g);
                dz[3 * u + k] = dhk * c.tanh_c[k] * o * (1.0 - o);
                dc_next[k] = dc * f;
            }
            for (gb, d) in grads[b_range.clone()].iter_mut().zip(dz.iter()) {
                *gb += d;
            }
            let gw = &mut grads[w_range.clone()];
            for &(i, v) in inputs[t] {
                axpy(v, dz, &mut gw[i as usize * g4..(i as usize + 1) * g4]);
            }
            let gr = &mut grads[r_range.clone()];
            for (j, &hj) in c.h_prev.iter().enumerate() {
                if hj != 0.0 {
                    axpy(hj, dz, &mut gr[j * g4..(j + 1) * g4]);
                }
                dh_next[j] = dot(&r[j * g4..(j + 1) * g4], dz);
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::nn::Dense;
    use rand::SeedableRng;

    /// LSTM + dense head over a 6-step sequence with one-hot and dense
    /// inputs; loss Σ_t Σ_k c_k out_{t,k}² / 2; every parameter's gradient
    /// against central differences.
    #[test]
    fn bptt_matches_finite_differences_over_a_sequence() {
        let (n_in, units, n_out) = (5, 4, 3);
        let lstm = Lstm::new(n_in, units, 0);
        let head = Dense::new(units, n_out, lstm.size());
        let mut rng = Rng::seed_from_u64(9);
        let mut params = vec![0.0; lstm.size() + head.size()];
        lstm.init(&mut params, &mut rng);
        head.init_glorot(&mut params, &mut rng);
        for (i, p) in params.iter_mut().enumerate() {
            *p += 0.05 * ((i * 7919 % 11) as f32 - 5.0) / 5.0;
        }
        let seq: Vec<Vec<(u32, f32)>> = vec![
            vec![(0, 1.0)],
            vec![(2, 1.0), (4, -0.7)],
            vec![],
            vec![(1, 0.5), (3, 1.2)],
            vec![(4, 1.0)],
            vec![(0, 1.0)],
        ];
        let coef: Vec<f32> = (0..n_out).map(|k| 0.4 + 0.3 * k as f32).collect();
        let run = |params: &[f32]| -> (f64, Vec<StepCache>, Vec<Vec<f32>>) {
            let mut caches = vec![];
            let mut outs = vec![];
            let mut state = StepCache::new(units);
            let mut loss = 0.0;
            for x in &seq {
                let mut c = StepCache::new(units);
                c.h_prev.copy_from_slice(&state.h);
                c.c_prev.copy_from_slice(&state.c);
                lstm.step(params, x, &mut c);
                let mut out = vec![0.0; n_out];
                head.forward_dense(params, &c.h, &mut out);
                loss += out.iter().zip(&coef).map(|(o, k)| (k * o * o / 2.0) as f64).sum::<f64>();
                state = c.clone();
                caches.push(c);
                outs.push(out);
            }
            (loss, caches, outs)
        };
        let (_, caches, outs) = run(&params);
        let mut grads = vec![0.0; params.len()];
        let mut dh = vec![];
        for (c, out) in caches.iter().zip(&outs) {
            let dout: Vec<f32> = out.iter().zip(&coef).map(|(o, k)| k * o).collect();
            let mut d = vec![0.0; units];
            head.backward_dense(&params, &mut grads, &c.h, &dout, &mut d);
            dh.push(d);
        }
        let inputs: Vec<&[(u32, f32)]> = seq.iter().map(|x| x.as_slice()).collect();
        let mut scratch = vec![];
        lstm.backward_sequence(&params, &mut grads, &inputs, &caches, &dh, &mut scratch);
        let eps = 1e-2f32;
        for i in 0..params.len() {
            let mut p = params.clone();
            p[i] += eps;
            let up = run(&p).0;
            p[i] -= 2.0 * eps;
            let down = run(&p).0;
            let numeric = (up - down) / (2.0 * eps as f64);
            let analytic = grads[i] as f64;
            let err = (numeric - analytic).abs() / (1e-3 + numeric.abs().max(analytic.abs()));
            assert!(err < 2e-2, "param {i}: analytic {analytic}, numeric {numeric}");
        }
    }

    /// A zero-padded window with an output at its last step only, through
    /// [`LstmNet::backward_sequence`].
    #[test]
    fn padded_window_gradient_matches_finite_differences() {
        let mut rng = Rng::seed_from_u64(4);
        let mut net = LstmNet::new(6, 3, 2, &mut rng);
        let seq: Vec<Vec<(u32, f32)>> = vec![vec![], vec![], vec![(1, 1.0), (4, 1.0)], vec![(2, 1.0)]];
        let run = |net: &LstmNet| -> (f64, Vec<StepCache>, Vec<f32>) {
            let caches = net.run(seq.iter().map(|x| x.as_slice()));
            let mut out = vec![0.0; 2];
            net.output(&caches.last().unwrap().h, &mut out);
            ((out[0] * 0.7 - out[1] * 1.3) as f64, caches, out)
        };
        let (_, caches, _) = run(&net);
        let douts = vec![None, None, None, Some(vec![0.7, -1.3])];
        let inputs: Vec<&[(u32, f32)]> = seq.iter().map(|x| x.as_slice()).collect();
        let mut scratch = vec![];
        net.backward_sequence(&inputs, &caches, &douts, &mut scratch);
        let analytic = net.grads.clone();
        for i in 0..net.params.len() {
            let keep = net.params[i];
            net.params[i] = keep + 1e-2;
            let up = run(&net).0;
            net.params[i] = keep - 1e-2;
            let down = run(&net).0;
            net.params[i] = keep;
            let numeric = (up - down) / 2e-2;
            assert!(
                (numeric - analytic[i] as f64).abs() < 1e-3 + 2e-2 * numeric.abs(),
                "param {i}: {} vs {numeric}",
                analytic[i]
            );
        }
    }

    #[test]
    fn forget_bias_starts_at_one() {
        let lstm = Lstm::new(3, 2, 0);
        let mut p = vec![0.0; lstm.size()];
        lstm.init(&mut p, &mut Rng::seed_from_u64(0));
        let b = &p[lstm.b()];
        assert_eq!(b, [0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    }
}

/// An LSTM layer and a dense head: the recurrent variant of [`super::Mlp`].
#[derive(Clone, Debug)]
pub struct LstmNet {
    /// The recurrent layer.
    pub lstm: Lstm,
    /// Units → outputs.
    pub head: super::Dense,
    /// All parameters: the LSTM's then the head's.
    pub params: Vec<f32>,
    /// Accumulated gradients, same layout.
    pub grads: Vec<f32>,
}

impl LstmNet {
    /// A freshly initialised network.
    pub fn new(n_in: usize, units: usize, n_out: usize, rng: &mut Rng) -> LstmNet {
        let lstm = Lstm::new(n_in, units, 0);
        let head = super::Dense::new(units, n_out, lstm.size());
        let n = lstm.size() + head.size();
        let mut params = vec![0.0; n];
        lstm.init(&mut params, rng);
        head.init_glorot(&mut params, rng);
        LstmNet { lstm, head, params, grads: vec![0.0; n] }
    }

    /// One step from the state in `cache.h_prev`/`cache.c_prev`.
    pub fn step(&self, x: &SparseInput, cache: &mut StepCache) {
        self.lstm.step(&self.params, x, cache);
    }

    /// Runs the network from a zero state over `inputs`, one cache per step
    /// (what [`LstmNet::backward_sequence`] takes).
    pub fn run<'x>(&self, inputs: impl IntoIterator<Item = &'x SparseInput>) -> Vec<StepCache> {
        let mut caches: Vec<StepCache> = Vec::new();
        for x in inputs {
            let mut c = StepCache::new(self.lstm.units);
            if let Some(prev) = caches.last() {
                c.h_prev.copy_from_slice(&prev.h);
                c.c_prev.copy_from_slice(&prev.c);
            }
            self.step(x, &mut c);
            caches.push(c);
        }
        caches
    }

    /// The head's output for state `h`.
    pub fn output(&self, h: &[f32], out: &mut [f32]) {
        head_forward(&self.head, &self.params, h, out);
    }

    /// Backpropagation through a sequence whose head-output gradients are
    /// `douts[t]` (`None` where the output was not used).
    pub fn backward_sequence(
        &mut self,
        inputs: &[&SparseInput],
        caches: &[StepCache],
        douts: &[Option<Vec<f32>>],
        scratch: &mut Vec<f32>,
    ) {
        let units = self.lstm.units;
        let dh: Vec<Vec<f32>> = caches
            .iter()
            .zip(douts)
            .map(|(c, d)| {
                let mut dh = vec![0.0; units];
                if let Some(d) = d {
                    self.head.backward_dense(&self.params, &mut self.grads, &c.h, d, &mut dh);
                }
                dh
            })
            .collect();
        self.lstm.backward_sequence(&self.params, &mut self.grads, inputs, caches, &dh, scratch);
    }
}

multiversion! {
    fn head_forward(head: &super::Dense, params: &[f32], h: &[f32], out: &mut [f32]) {
        head.forward_dense(params, h, out);
    }
}
