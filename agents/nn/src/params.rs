//! The parameter view shared by every model, and gradient buffers shaped like it.

/// A model whose parameters are a fixed list of flat tensors, in a stable order.
pub trait Params {
    /// The parameter tensors, in the model's order.
    fn params(&self) -> Vec<&[f32]>;
    /// The same tensors, mutable, in the same order.
    fn params_mut(&mut self) -> Vec<&mut [f32]>;
    /// The total number of scalar parameters.
    fn param_count(&self) -> usize {
        self.params().iter().map(|p| p.len()).sum()
    }
}

/// Gradient accumulators, one flat tensor per model parameter tensor.
#[derive(Debug, Clone, PartialEq)]
pub struct Grads {
    /// One buffer per parameter tensor, in the model's [`Params`] order.
    pub tensors: Vec<Vec<f32>>,
}

impl Grads {
    /// Zero gradients shaped like `model`'s parameters.
    #[must_use]
    pub fn zeros(model: &impl Params) -> Self {
        Self { tensors: model.params().iter().map(|p| vec![0.0; p.len()]).collect() }
    }

    /// Resets every accumulator to zero.
    pub fn zero(&mut self) {
        for t in &mut self.tensors {
            t.fill(0.0);
        }
    }

    /// Multiplies every gradient by `factor` (e.g. `1 / batches` after accumulating).
    pub fn scale(&mut self, factor: f32) {
        for t in &mut self.tensors {
            for g in t.iter_mut() {
                *g *= factor;
            }
        }
    }

    /// The Euclidean norm over all gradients (summed in `f64`, in order).
    #[must_use]
    pub fn global_norm(&self) -> f32 {
        let sum: f64 = self.tensors.iter().flatten().map(|&g| f64::from(g) * f64::from(g)).sum();
        #[expect(clippy::cast_possible_truncation, reason = "the norm is wanted in f32")]
        let n = sum.sqrt() as f32;
        n
    }

    /// Scales the gradients down so that their global norm is at most `max_norm`; returns the
    /// norm before clipping.
    pub fn clip_global_norm(&mut self, max_norm: f32) -> f32 {
        let norm = self.global_norm();
        if norm > max_norm && norm.is_finite() {
            self.scale(max_norm / norm);
        }
        norm
    }
}
