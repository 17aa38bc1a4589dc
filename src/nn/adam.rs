//! Adam (Kingma & Ba 2014) over a flat parameter vector.
//!
//! `m ← β1 m + (1−β1) g`, `v ← β2 v + (1−β2) g²`,
//! `θ ← θ − lr · sqrt(1−β2ᵗ)/(1−β1ᵗ) · m / (sqrt(v) + ε)`:
//! the form Keras 2 implements (bias correction folded into the step size,
//! ε outside the square root), so that updates match the published code.

use super::simd::multiversion;

/// Adam's hyperparameters; the defaults are Keras 2's with the paper's
/// learning rate 0.001.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize, serde::Serialize)]
pub struct AdamConfig {
    /// Step size (paper: 0.001).
    pub learning_rate: f32,
    /// Decay of the first moment (0.9).
    pub beta1: f32,
    /// Decay of the second moment (0.999).
    pub beta2: f32,
    /// Added to `sqrt(v)` (1e-8, Keras 2.0's default).
    pub epsilon: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig { learning_rate: 0.001, beta1: 0.9, beta2: 0.999, epsilon: 1e-8 }
    }
}

/// Adam's state for one network.
#[derive(Clone, Debug)]
pub struct Adam {
    config: AdamConfig,
    t: i32,
    /// β1ᵗ and β2ᵗ, kept as running products.
    beta1_t: f32,
    beta2_t: f32,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Adam {
    /// State for a network of `n` parameters.
    pub fn new(n: usize, config: AdamConfig) -> Adam {
        Adam { config, t: 0, beta1_t: 1.0, beta2_t: 1.0, m: vec![0.0; n], v: vec![0.0; n] }
    }

    /// Steps taken so far.
    pub fn steps(&self) -> i32 {
        self.t
    }

    /// One step: moves `params` against `grads`, and sets `grads` to zero
    /// for the next accumulation (in the same pass, which saves one over
    /// memory: this loop is most of a TreeMaze run).
    pub fn step(&mut self, params: &mut [f32], grads: &mut [f32]) {
        assert_eq!(params.len(), self.m.len());
        assert_eq!(grads.len(), self.m.len());
        self.t += 1;
        let AdamConfig { learning_rate, beta1, beta2, epsilon } = self.config;
        self.beta1_t *= beta1;
        self.beta2_t *= beta2;
        let lr_t = learning_rate * (1.0 - self.beta2_t).sqrt() / (1.0 - self.beta1_t);
        update(params, grads, &mut self.m, &mut self.v, [lr_t, beta1, beta2, epsilon]);
    }
}

multiversion! {
    fn update(params: &mut [f32], grads: &mut [f32], m: &mut [f32], v: &mut [f32], c: [f32; 4]) {
        let [lr_t, beta1, beta2, epsilon] = c;
        for (((p, g), m), v) in params.iter_mut().zip(grads.iter_mut()).zip(m).zip(v) {
            *m = beta1 * *m + (1.0 - beta1) * *g;
            *v = beta2 * *v + (1.0 - beta2) * *g * *g;
            *p -= lr_t * *m / (v.sqrt() + epsilon);
            *g = 0.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first step moves every parameter by almost exactly lr against the
    /// sign of its gradient (m̂ / sqrt(v̂) = g / |g|).
    #[test]
    fn first_step_is_lr_times_sign() {
        let mut adam = Adam::new(3, AdamConfig::default());
        let mut p = vec![1.0, 1.0, 1.0];
        let mut g = [0.5, -2.0, 0.0];
        adam.step(&mut p, &mut g);
        assert_eq!(g, [0.0; 3]);
        assert!((p[0] - 0.999).abs() < 1e-6);
        assert!((p[1] - 1.001).abs() < 1e-6);
        assert_eq!(p[2], 1.0);
    }

    /// Three steps worked by hand (lr 0.1, β1 0.9, β2 0.999, ε 1e-8), for
    /// two parameters starting at 1 with gradients (0.5, −1, 2) and
    /// (−0.25, 0, 0.75):
    ///
    /// ```text
    /// t  g      m = β1 m + 0.1 g   v = β2 v + 0.001 g²    θ −= 0.1 √(1−β2ᵗ)/(1−β1ᵗ) m/(√v + ε)
    /// 1  0.5    0.05               2.5e-4                0.900000063
    /// 2  −1     −0.055             1.24975e-3            0.936610406
    /// 3  2      0.1505             5.2485003e-3          0.894644850
    /// 1  −0.25  −0.025             6.25e-5               1.099999874
    /// 2  0      −0.0225            6.24375e-5            1.167005614   (moves on a zero gradient)
    /// 3  0.75   0.05475            6.2487506e-4          1.122760889
    /// ```
    ///
    /// Plain gradient descent would end at 0.85 and 0.95; without the bias
    /// correction the first step would be 0.316 instead of 0.1; RMSprop (no
    /// first moment) would not move on the zero gradient.
    #[test]
    fn three_steps_match_the_hand_computed_moments_and_bias_correction() {
        let mut adam = Adam::new(2, AdamConfig { learning_rate: 0.1, ..Default::default() });
        let mut p = vec![1.0f32, 1.0];
        let steps = [
            ([0.5, -0.25], [0.900_000_063, 1.099_999_874]),
            ([-1.0, 0.0], [0.936_610_406, 1.167_005_614]),
            ([2.0, 0.75], [0.894_644_850, 1.122_760_889]),
        ];
        for (t, (g, expected)) in steps.into_iter().enumerate() {
            let mut g = g;
            adam.step(&mut p, &mut g);
            assert_eq!(adam.steps(), t as i32 + 1);
            for k in 0..2 {
                assert!(
                    (p[k] as f64 - expected[k]).abs() < 2e-6,
                    "step {}, parameter {k}: {} against {}",
                    t + 1,
                    p[k],
                    expected[k]
                );
            }
        }
        let expected_m = [0.1505f32, 0.05475];
        let expected_v = [5.248_500_3e-3f32, 6.248_751e-4];
        for k in 0..2 {
            // f32 holds 1 − β2 as 1.0000467e-3: v is off the decimal value by 5e-5 of itself.
            assert!(
                (adam.m[k] - expected_m[k]).abs() < 1e-6 && (adam.v[k] - expected_v[k]).abs() < 1e-4 * expected_v[k],
                "moments {k}: m {}, v {}",
                adam.m[k],
                adam.v[k]
            );
        }
    }

    /// Minimises a quadratic.
    #[test]
    fn minimises_a_quadratic() {
        let mut adam = Adam::new(2, AdamConfig { learning_rate: 0.05, ..Default::default() });
        let mut p = vec![3.0f32, -2.0];
        for _ in 0..2000 {
            let mut g = [2.0 * (p[0] - 1.0), 2.0 * (p[1] + 0.5)];
            adam.step(&mut p, &mut g);
        }
        assert!((p[0] - 1.0).abs() < 1e-2 && (p[1] + 0.5).abs() < 1e-2, "{p:?}");
    }
}
