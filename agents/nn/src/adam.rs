//! The Adam optimiser with optional clipping by global gradient norm.

use crate::params::{Grads, Params};

/// Adam (Kingma & Ba) with bias correction; `eps` is added to `√v̂` as in the paper's algorithm.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Learning rate.
    pub lr: f32,
    /// First-moment decay.
    pub beta1: f32,
    /// Second-moment decay.
    pub beta2: f32,
    /// Denominator offset.
    pub eps: f32,
    /// Clip gradients to this global norm before the update, if set.
    pub clip_norm: Option<f32>,
    /// Steps taken.
    pub t: u64,
    /// First moments, one tensor per parameter tensor (empty until the first step).
    pub m: Vec<Vec<f32>>,
    /// Second moments, likewise.
    pub v: Vec<Vec<f32>>,
    beta1_t: f32,
    beta2_t: f32,
}

impl Adam {
    /// Adam with Keras' defaults (`β₁ = 0.9`, `β₂ = 0.999`, `ε = 1e-7`) and learning rate `lr`.
    #[must_use]
    pub fn new(lr: f32) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-7,
            clip_norm: None,
            t: 0,
            m: Vec::new(),
            v: Vec::new(),
            beta1_t: 1.0,
            beta2_t: 1.0,
        }
    }

    /// The same optimiser clipping gradients to global norm `max_norm`.
    #[must_use]
    pub fn with_clip_norm(mut self, max_norm: f32) -> Self {
        self.clip_norm = Some(max_norm);
        self
    }

    /// One update of `model` from `grads` (shaped by [`Grads::zeros`] for the same model).
    /// Tensors whose sizes do not match the model's are skipped.
    pub fn step(&mut self, model: &mut impl Params, grads: &Grads) {
        let mut params = model.params_mut();
        if self.m.len() != params.len() {
            self.m = params.iter().map(|p| vec![0.0; p.len()]).collect();
            self.v = self.m.clone();
        }
        let scale = match self.clip_norm {
            Some(c) => {
                let norm = grads.global_norm();
                if norm > c && norm.is_finite() { c / norm } else { 1.0 }
            }
            None => 1.0,
        };
        self.t += 1;
        // Running products instead of `powi`, so the bias correction is exact and portable.
        self.beta1_t *= self.beta1;
        self.beta2_t *= self.beta2;
        let c1 = 1.0 / (1.0 - self.beta1_t);
        let c2 = 1.0 / (1.0 - self.beta2_t);
        let (b1, b2, lr, eps) = (self.beta1, self.beta2, self.lr, self.eps);
        for (((p, g), m), v) in params.iter_mut().zip(&grads.tensors).zip(&mut self.m).zip(&mut self.v) {
            if p.len() != g.len() || p.len() != m.len() {
                continue;
            }
            for i in 0..p.len() {
                let gi = g[i] * scale;
                m[i] = b1 * m[i] + (1.0 - b1) * gi;
                v[i] = b2 * v[i] + (1.0 - b2) * gi * gi;
                let mhat = m[i] * c1;
                let vhat = v[i] * c2;
                p[i] -= lr * mhat / (vhat.sqrt() + eps);
            }
        }
    }
}
