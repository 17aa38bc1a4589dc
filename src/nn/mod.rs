//! Small neural networks written for this workload: f32, batch 1 when
//! acting, an episode buffer when learning, inputs that are mostly one-hot.
//!
//! A network keeps all its parameters in one flat `Vec<f32>` and its
//! gradients in another of the same layout, so that [`Adam`] is a single
//! vectorisable loop and a network is saved by writing one slice. Layers such
//! as [`Dense`] are descriptors (sizes and offsets into that vector); they own
//! no memory, so a forward or backward pass allocates nothing.
//!
//! Sparse inputs are `&[(u32, f32)]` lists of non-zero entries: multiplying by
//! a one-hot vector becomes adding one column of weights.
//!
//! Every gradient is checked against finite differences in the tests.

mod adam;
mod dense;
mod mlp;

pub use adam::{Adam, AdamConfig};
pub use dense::Dense;
pub use mlp::Mlp;

/// A sparse input vector: (index, value) of its non-zero entries.
pub type SparseInput = [(u32, f32)];

/// Dot product with a fixed summation order (16 interleaved partial sums,
/// then a fixed tree), so that LLVM vectorises it and the result does not
/// depend on the vector width of the machine.
#[inline]
pub fn dot(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    const L: usize = 16;
    let mut acc = [0.0f32; L];
    let n = a.len() / L * L;
    for (ca, cb) in a[..n].chunks_exact(L).zip(b[..n].chunks_exact(L)) {
        for l in 0..L {
            acc[l] += ca[l] * cb[l];
        }
    }
    let mut tail = 0.0;
    for (x, y) in a[n..].iter().zip(&b[n..]) {
        tail += x * y;
    }
    let mut w = L;
    while w > 1 {
        w /= 2;
        for l in 0..w {
            acc[l] += acc[l + w];
        }
    }
    acc[0] + tail
}

/// `y += alpha * x`.
#[inline]
pub fn axpy(alpha: f32, x: &[f32], y: &mut [f32]) {
    debug_assert_eq!(x.len(), y.len());
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Numerically stable logistic sigmoid.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_naive_sum_for_all_lengths() {
        for n in 0..70 {
            let a: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..n).map(|i| (i as f32 * 0.11).cos()).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| *x as f64 * *y as f64).sum();
            assert!((dot(&a, &b) as f64 - naive).abs() < 1e-4, "n = {n}");
        }
    }

    #[test]
    fn sigmoid_is_stable_and_symmetric() {
        assert_eq!(sigmoid(0.0), 0.5);
        assert!((sigmoid(3.0) + sigmoid(-3.0) - 1.0).abs() < 1e-6);
        assert_eq!(sigmoid(-200.0), 0.0);
        assert_eq!(sigmoid(200.0), 1.0);
        assert!(sigmoid(-200.0).is_finite());
    }
}
