//! A fully connected layer `out = W x + b`, as a view into a flat parameter
//! vector.
//!
//! Shapes: `W` is stored input-major, `n_in` rows of `n_out` weights (row `i`
//! holds the weights leaving input `i`), followed by `b` (`n_out`). Input-major
//! makes a one-hot input a single row addition, and every other product an
//! `axpy`, which vectorises without reordering a sum. A layer with one output
//! (a value head) uses [`dot`] instead, because there the row is one number.

use super::{axpy, dot, SparseInput};
use crate::Rng;
use rand::Rng as _;

/// A dense layer occupying `params[offset .. offset + size()]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dense {
    /// Number of inputs.
    pub n_in: usize,
    /// Number of outputs.
    pub n_out: usize,
    /// Where its weights start in the network's parameter vector.
    pub offset: usize,
}

impl Dense {
    /// A layer whose parameters start at `offset`.
    pub fn new(n_in: usize, n_out: usize, offset: usize) -> Dense {
        Dense { n_in, n_out, offset }
    }

    /// Number of parameters (weights and biases).
    pub fn size(&self) -> usize {
        self.n_in * self.n_out + self.n_out
    }

    #[inline(always)]
    fn w_range(&self) -> std::ops::Range<usize> {
        self.offset..self.offset + self.n_in * self.n_out
    }

    #[inline(always)]
    fn b_range(&self) -> std::ops::Range<usize> {
        let s = self.offset + self.n_in * self.n_out;
        s..s + self.n_out
    }

    /// Glorot-uniform weights (limit `sqrt(6 / (n_in + n_out))`), zero biases:
    /// the Keras defaults the published code used.
    pub fn init_glorot(&self, params: &mut [f32], rng: &mut Rng) {
        let limit = (6.0 / (self.n_in + self.n_out) as f32).sqrt();
        for w in &mut params[self.w_range()] {
            *w = rng.random_range(-limit..limit);
        }
        params[self.b_range()].fill(0.0);
    }

    /// `out = W x + b` for a sparse `x`.
    #[inline(always)]
    pub fn forward_sparse(&self, params: &[f32], x: &SparseInput, out: &mut [f32]) {
        let w = &params[self.w_range()];
        out.copy_from_slice(&params[self.b_range()]);
        for &(i, v) in x {
            let row = &w[i as usize * self.n_out..(i as usize + 1) * self.n_out];
            if v == 1.0 {
                for (o, r) in out.iter_mut().zip(row) {
                    *o += r;
                }
            } else {
                axpy(v, row, out);
            }
        }
    }

    /// `out = W x + b` for a dense `x`.
    #[inline(always)]
    pub fn forward_dense(&self, params: &[f32], x: &[f32], out: &mut [f32]) {
        let w = &params[self.w_range()];
        let b = &params[self.b_range()];
        if self.n_out == 1 {
            out[0] = b[0] + dot(w, x);
            return;
        }
        out.copy_from_slice(b);
        for (i, &v) in x.iter().enumerate() {
            if v != 0.0 {
                axpy(v, &w[i * self.n_out..(i + 1) * self.n_out], out);
            }
        }
    }

    /// Accumulates `dW += dout xᵀ`, `db += dout` for a sparse `x`.
    #[inline(always)]
    pub fn backward_sparse(&self, grads: &mut [f32], x: &SparseInput, dout: &[f32]) {
        let (gw, gb) = grads[self.offset..self.offset + self.size()].split_at_mut(self.n_in * self.n_out);
        for (g, d) in gb.iter_mut().zip(dout) {
            *g += d;
        }
        for &(i, v) in x {
            axpy(v, dout, &mut gw[i as usize * self.n_out..(i as usize + 1) * self.n_out]);
        }
    }

    /// Accumulates `dW += dout xᵀ`, `db += dout` for a dense `x`, and writes
    /// `dx = Wᵀ dout`.
    #[inline(always)]
    pub fn backward_dense(&self, params: &[f32], grads: &mut [f32], x: &[f32], dout: &[f32], dx: &mut [f32]) {
        let w = &params[self.w_range()];
        let (gw, gb) = grads[self.offset..self.offset + self.size()].split_at_mut(self.n_in * self.n_out);
        for (g, d) in gb.iter_mut().zip(dout) {
            *g += d;
        }
        if self.n_out == 1 {
            axpy(dout[0], x, gw);
            for (d, wi) in dx.iter_mut().zip(w) {
                *d = wi * dout[0];
            }
            return;
        }
        for i in 0..self.n_in {
            let r = i * self.n_out..(i + 1) * self.n_out;
            dx[i] = dot(&w[r.clone()], dout);
            axpy(x[i], dout, &mut gw[r]);
        }
    }
}
