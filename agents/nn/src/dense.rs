//! Dense layers and multi-layer perceptrons with explicit-tape backpropagation.

use crate::error::NnError;
use crate::linalg::{LinearShape, linear_backward, linear_forward};
use crate::params::{Grads, Params};
use crate::rng::Rng;
use crate::tensor_file::{Tensor, expect_shape, find};

/// An elementwise activation after a dense layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// `f(x) = x`.
    Identity,
    /// `f(x) = max(x, 0)`.
    Relu,
}

impl Activation {
    fn apply(self, y: &mut [f32]) {
        if self == Activation::Relu {
            for v in y {
                *v = v.max(0.0);
            }
        }
    }

    /// Turns `g` (gradient wrt the activation's output `y`) into the gradient wrt its input.
    fn backward(self, y: &[f32], g: &mut [f32]) {
        if self == Activation::Relu {
            for (gi, yi) in g.iter_mut().zip(y) {
                if *yi <= 0.0 {
                    *gi = 0.0;
                }
            }
        }
    }
}

/// A fully connected layer `y = W x + b`.
#[derive(Debug, Clone, PartialEq)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Weights, `outputs × inputs` row-major.
    pub w: Vec<f32>,
    /// Biases, `outputs`.
    pub b: Vec<f32>,
}

/// Glorot-uniform samples for a `fan_out × fan_in` matrix.
pub(crate) fn glorot(rng: &mut Rng, fan_in: usize, fan_out: usize) -> Vec<f32> {
    #[expect(clippy::cast_precision_loss, reason = "layer widths are small")]
    let limit = (6.0 / (fan_in + fan_out) as f32).sqrt();
    (0..fan_in * fan_out).map(|_| rng.uniform(-limit, limit)).collect()
}

impl Dense {
    /// A layer with Glorot-uniform weights and zero biases (Keras' defaults).
    #[must_use]
    pub fn new(inputs: usize, outputs: usize, rng: &mut Rng) -> Self {
        Self { inputs, outputs, w: glorot(rng, inputs, outputs), b: vec![0.0; outputs] }
    }

    /// `y = x Wᵀ + b` for `x: batch × inputs`.
    #[must_use]
    pub fn forward(&self, x: &[f32], batch: usize) -> Vec<f32> {
        linear_forward(x, batch, &self.w, &self.b, self.inputs, self.outputs)
    }

    /// Accumulates `gw`, `gb` for the batch `x` and output gradient `gy`; returns `gx`.
    pub fn backward(&self, x: &[f32], batch: usize, gy: &[f32], gw: &mut [f32], gb: &mut [f32]) -> Vec<f32> {
        let mut gx = vec![0.0; batch * self.inputs];
        let s = LinearShape { batch, inputs: self.inputs, outputs: self.outputs };
        linear_backward(&s, x, &self.w, gy, gw, gb, Some(&mut gx));
        gx
    }

    /// The number of scalar parameters.
    #[must_use]
    pub fn param_count(&self) -> usize {
        self.w.len() + self.b.len()
    }
}

impl Params for Dense {
    fn params(&self) -> Vec<&[f32]> {
        vec![&self.w, &self.b]
    }
    fn params_mut(&mut self) -> Vec<&mut [f32]> {
        vec![&mut self.w, &mut self.b]
    }
}

/// A stack of dense layers, each followed by its activation.
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    /// The layers in order.
    pub layers: Vec<(Dense, Activation)>,
}

/// What a training forward pass keeps for the backward pass.
#[derive(Debug, Clone, PartialEq)]
pub struct MlpTape {
    batch: usize,
    /// `acts[0]` is the input, `acts[i + 1]` the output of layer `i` after its activation.
    acts: Vec<Vec<f32>>,
}

impl Mlp {
    /// Layers `sizes[0] → sizes[1] → …`, `hidden` after every layer but the last, `output`
    /// after the last.
    #[must_use]
    pub fn new(sizes: &[usize], hidden: Activation, output: Activation, rng: &mut Rng) -> Self {
        let n = sizes.len().saturating_sub(1);
        let layers = (0..n)
            .map(|i| (Dense::new(sizes[i], sizes[i + 1], rng), if i + 1 == n { output } else { hidden }))
            .collect();
        Self { layers }
    }

    /// Input width (0 for an empty stack).
    #[must_use]
    pub fn inputs(&self) -> usize {
        self.layers.first().map_or(0, |(d, _)| d.inputs)
    }

    /// Output width (0 for an empty stack).
    #[must_use]
    pub fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |(d, _)| d.outputs)
    }

    /// Inference for `x: batch × inputs`; returns `batch × outputs`.
    #[must_use]
    pub fn forward(&self, x: &[f32], batch: usize) -> Vec<f32> {
        let mut h = x.to_vec();
        for (d, a) in &self.layers {
            h = d.forward(&h, batch);
            a.apply(&mut h);
        }
        h
    }

    /// Forward pass that records the activations for [`Mlp::backward`].
    #[must_use]
    pub fn forward_train(&self, x: &[f32], batch: usize) -> (Vec<f32>, MlpTape) {
        let mut acts = Vec::with_capacity(self.layers.len() + 1);
        acts.push(x.to_vec());
        for (d, a) in &self.layers {
            let mut h = d.forward(acts.last().map_or(&[][..], Vec::as_slice), batch);
            a.apply(&mut h);
            acts.push(h);
        }
        let out = acts.last().cloned().unwrap_or_default();
        (out, MlpTape { batch, acts })
    }

    /// Accumulates parameter gradients for `grad_out` (gradient of the loss wrt the output)
    /// into `grads`; returns the gradient wrt the input.
    pub fn backward(&self, tape: &MlpTape, grad_out: &[f32], grads: &mut Grads) -> Vec<f32> {
        self.backward_into(tape, grad_out, &mut grads.tensors)
    }

    /// [`Mlp::backward`] into a slice of gradient tensors (for models that embed an `Mlp`).
    pub(crate) fn backward_into(&self, tape: &MlpTape, grad_out: &[f32], grads: &mut [Vec<f32>]) -> Vec<f32> {
        let mut g = grad_out.to_vec();
        for (i, (d, a)) in self.layers.iter().enumerate().rev() {
            a.backward(&tape.acts[i + 1], &mut g);
            let (gw, gb) = grads[2 * i..2 * i + 2].split_at_mut(1);
            g = d.backward(&tape.acts[i], tape.batch, &g, &mut gw[0], &mut gb[0]);
        }
        g
    }

    /// The number of scalar parameters.
    #[must_use]
    pub fn param_count(&self) -> usize {
        self.layers.iter().map(|(d, _)| d.param_count()).sum()
    }

    /// The parameters as named tensors `{prefix}dense{i}.w` (`[outputs, inputs]`) and
    /// `{prefix}dense{i}.b` (`[outputs]`).
    #[must_use]
    pub fn to_tensors_prefixed(&self, prefix: &str) -> Vec<Tensor> {
        let mut out = Vec::with_capacity(2 * self.layers.len());
        for (i, (d, _)) in self.layers.iter().enumerate() {
            out.push(Tensor::new(format!("{prefix}dense{i}.w"), vec![d.outputs, d.inputs], d.w.clone()));
            out.push(Tensor::new(format!("{prefix}dense{i}.b"), vec![d.outputs], d.b.clone()));
        }
        out
    }

    /// The parameters as named tensors `dense{i}.w`, `dense{i}.b`.
    #[must_use]
    pub fn to_tensors(&self) -> Vec<Tensor> {
        self.to_tensors_prefixed("")
    }

    /// Builds an `Mlp` from tensors `{prefix}dense0.w`, `{prefix}dense0.b`, … (as many layers as
    /// are present), inferring the sizes and checking that consecutive layers fit.
    pub fn from_tensors_prefixed(
        tensors: &[Tensor],
        prefix: &str,
        hidden: Activation,
        output: Activation,
    ) -> Result<Self, NnError> {
        let mut dense = Vec::new();
        loop {
            let wname = format!("{prefix}dense{}.w", dense.len());
            let Some(w) = tensors.iter().find(|t| t.name == wname) else { break };
            let &[outputs, inputs] = w.shape.as_slice() else {
                return Err(NnError::BadTensor { name: wname, reason: format!("shape {:?} is not 2-d", w.shape) });
            };
            if let Some(prev) = dense.last().map(|d: &Dense| d.outputs)
                && prev != inputs
            {
                return Err(NnError::ShapeMismatch {
                    name: wname,
                    expected: vec![outputs, prev],
                    actual: w.shape.clone(),
                });
            }
            let b = find(tensors, &format!("{prefix}dense{}.b", dense.len()))?;
            expect_shape(b, &[outputs])?;
            dense.push(Dense { inputs, outputs, w: w.data.clone(), b: b.data.clone() });
        }
        if dense.is_empty() {
            return Err(NnError::MissingTensor { name: format!("{prefix}dense0.w") });
        }
        let n = dense.len();
        let layers =
            dense.into_iter().enumerate().map(|(i, d)| (d, if i + 1 == n { output } else { hidden })).collect();
        Ok(Self { layers })
    }

    /// [`Mlp::from_tensors_prefixed`] without a prefix.
    pub fn from_tensors(tensors: &[Tensor], hidden: Activation, output: Activation) -> Result<Self, NnError> {
        Self::from_tensors_prefixed(tensors, "", hidden, output)
    }

    /// Overwrites this model's parameters from `tensors`, requiring every name and shape.
    pub fn load_tensors(&mut self, tensors: &[Tensor]) -> Result<(), NnError> {
        for want in self.to_tensors() {
            expect_shape(find(tensors, &want.name)?, &want.shape)?;
        }
        for (i, (d, _)) in self.layers.iter_mut().enumerate() {
            d.w.clone_from(&find(tensors, &format!("dense{i}.w"))?.data);
            d.b.clone_from(&find(tensors, &format!("dense{i}.b"))?.data);
        }
        Ok(())
    }
}

impl Params for Mlp {
    fn params(&self) -> Vec<&[f32]> {
        self.layers.iter().flat_map(|(d, _)| [d.w.as_slice(), d.b.as_slice()]).collect()
    }
    fn params_mut(&mut self) -> Vec<&mut [f32]> {
        self.layers.iter_mut().flat_map(|(d, _)| [d.w.as_mut_slice(), d.b.as_mut_slice()]).collect()
    }
}
