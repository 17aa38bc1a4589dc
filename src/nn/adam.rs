//! Adam (Kingma & Ba 2014) over a flat parameter vector.
//!
//! `m ← β1 m + (1−β1) g`, `v ← β2 v + (1−β2) g²`,
//! `θ ← θ − lr · sqrt(1−β2ᵗ)/(1−β1ᵗ) · m / (sqrt(v) + ε)`:
//! the form Keras 2 implements (bias correction folded into the step size,
//! ε outside the square root), so that updates match the published code.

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
        for (((p, g), m), v) in params.iter_mut().zip(grads.iter_mut()).zip(&mut self.m).zip(&mut self.v) {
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

    /// Minimises a quadratic; checks the moments are carried over steps.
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
