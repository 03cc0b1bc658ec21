//! GRU layers (PyTorch's equations, Keras' `reset_after=True`) and the paper's GRU predictor
//! network, with full backpropagation through time.
//!
//! Gate order is r, z, n. For input `x` and previous state `h`:
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
//! Initialisation follows Keras: Glorot-uniform input kernels, an orthogonal recurrent kernel
//! per gate (Gram–Schmidt on normal samples), zero biases.

use crate::dense::{Activation, Mlp, MlpTape, glorot};
use crate::error::NnError;
use crate::linalg::{LinearShape, linear_backward, linear_forward, sigmoid};
use crate::params::{Grads, Params};
use crate::rng::Rng;
use crate::tensor_file::{Tensor, expect_shape, find};

/// One GRU layer.
#[derive(Debug, Clone, PartialEq)]
pub struct Gru {
    /// Input width.
    pub inputs: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Input kernels `[W_ir; W_iz; W_in]`, `3·hidden × inputs` row-major.
    pub w_ih: Vec<f32>,
    /// Recurrent kernels `[W_hr; W_hz; W_hn]`, `3·hidden × hidden` row-major.
    pub w_hh: Vec<f32>,
    /// Input biases, `3·hidden`.
    pub b_ih: Vec<f32>,
    /// Recurrent biases, `3·hidden`.
    pub b_hh: Vec<f32>,
}

/// What a GRU training pass keeps for backpropagation through time.
#[derive(Debug, Clone, PartialEq)]
pub struct GruTape {
    batch: usize,
    steps: usize,
    /// The input, `batch × steps × inputs`.
    x: Vec<f32>,
    /// Hidden states, time-major `(steps + 1) × batch × hidden`; step 0 is the zero state.
    h: Vec<f32>,
    /// Gates and `W_hn h + b_hn`, time-major `steps × batch × hidden`.
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    ghn: Vec<f32>,
}

/// An orthogonal `n × n` matrix: modified Gram–Schmidt on normal samples.
fn orthogonal(rng: &mut Rng, n: usize) -> Vec<f32> {
    let mut m: Vec<f64> = (0..n * n).map(|_| f64::from(rng.normal())).collect();
    for i in 0..n {
        for j in 0..i {
            let d: f64 = (0..n).map(|k| m[i * n + k] * m[j * n + k]).sum();
            for k in 0..n {
                m[i * n + k] -= d * m[j * n + k];
            }
        }
        let norm = (0..n).map(|k| m[i * n + k] * m[i * n + k]).sum::<f64>().sqrt();
        let inv = if norm > 1e-12 { 1.0 / norm } else { 0.0 };
        for k in 0..n {
            m[i * n + k] *= inv;
        }
    }
    #[expect(clippy::cast_possible_truncation, reason = "weights are f32")]
    let out = m.into_iter().map(|v| v as f32).collect();
    out
}

impl Gru {
    /// A layer with Keras-style initialisation (see the module docs).
    #[must_use]
    pub fn new(inputs: usize, hidden: usize, rng: &mut Rng) -> Self {
        // Keras draws one Glorot matrix of shape (inputs, 3·hidden).
        let w_ih = glorot(rng, inputs, 3 * hidden);
        let mut w_hh = Vec::with_capacity(3 * hidden * hidden);
        for _ in 0..3 {
            w_hh.extend(orthogonal(rng, hidden));
        }
        Self { inputs, hidden, w_ih, w_hh, b_ih: vec![0.0; 3 * hidden], b_hh: vec![0.0; 3 * hidden] }
    }

    /// The number of scalar parameters, `3·(inputs·hidden + hidden² + 2·hidden)`.
    #[must_use]
    pub fn param_count(&self) -> usize {
        self.w_ih.len() + self.w_hh.len() + self.b_ih.len() + self.b_hh.len()
    }

    /// One step for a batch: `gi` rows are `W_i x + b_i` (stride `gi_stride`, `3·hidden` used),
    /// `h` the previous state `batch × hidden`; returns the new state and optionally the gates.
    fn cell(
        &self,
        gi: &[f32],
        gi_rows: &[usize],
        h: &[f32],
        batch: usize,
        mut tape: Option<[&mut [f32]; 4]>,
    ) -> Vec<f32> {
        let hd = self.hidden;
        let gh = linear_forward(h, batch, &self.w_hh, &self.b_hh, hd, 3 * hd);
        let mut out = vec![0.0; batch * hd];
        for b in 0..batch {
            let gir = &gi[gi_rows[b] * 3 * hd..(gi_rows[b] + 1) * 3 * hd];
            let ghr = &gh[b * 3 * hd..(b + 1) * 3 * hd];
            for j in 0..hd {
                let r = sigmoid(gir[j] + ghr[j]);
                let z = sigmoid(gir[hd + j] + ghr[hd + j]);
                let ghn = ghr[2 * hd + j];
                let n = libm::tanhf(gir[2 * hd + j] + r * ghn);
                let hp = h[b * hd + j];
                out[b * hd + j] = (1.0 - z) * n + z * hp;
                if let Some([tr, tz, tn, tg]) = tape.as_mut() {
                    tr[b * hd + j] = r;
                    tz[b * hd + j] = z;
                    tn[b * hd + j] = n;
                    tg[b * hd + j] = ghn;
                }
            }
        }
        out
    }

    /// Inference over `x: batch × steps × inputs` from the zero state; returns every hidden
    /// state, `batch × steps × hidden`.
    #[must_use]
    pub fn forward(&self, x: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        let hd = self.hidden;
        let gi = linear_forward(x, batch * steps, &self.w_ih, &self.b_ih, self.inputs, 3 * hd);
        let mut h = vec![0.0; batch * hd];
        let mut out = vec![0.0; batch * steps * hd];
        for t in 0..steps {
            let rows: Vec<usize> = (0..batch).map(|b| b * steps + t).collect();
            h = self.cell(&gi, &rows, &h, batch, None);
            for b in 0..batch {
                out[(b * steps + t) * hd..(b * steps + t + 1) * hd].copy_from_slice(&h[b * hd..(b + 1) * hd]);
            }
        }
        out
    }

    /// [`Gru::forward`] that also records the tape for [`Gru::backward`].
    #[must_use]
    pub fn forward_train(&self, x: &[f32], batch: usize, steps: usize) -> (Vec<f32>, GruTape) {
        let hd = self.hidden;
        let bh = batch * hd;
        let gi = linear_forward(x, batch * steps, &self.w_ih, &self.b_ih, self.inputs, 3 * hd);
        let mut tape = GruTape {
            batch,
            steps,
            x: x.to_vec(),
            h: vec![0.0; (steps + 1) * bh],
            r: vec![0.0; steps * bh],
            z: vec![0.0; steps * bh],
            n: vec![0.0; steps * bh],
            ghn: vec![0.0; steps * bh],
        };
        let mut out = vec![0.0; batch * steps * hd];
        for t in 0..steps {
            let rows: Vec<usize> = (0..batch).map(|b| b * steps + t).collect();
            let span = t * bh..(t + 1) * bh;
            let h = self.cell(
                &gi,
                &rows,
                &tape.h[span.clone()],
                batch,
                Some([
                    &mut tape.r[span.clone()],
                    &mut tape.z[span.clone()],
                    &mut tape.n[span.clone()],
                    &mut tape.ghn[span],
                ]),
            );
            for b in 0..batch {
                out[(b * steps + t) * hd..(b * steps + t + 1) * hd].copy_from_slice(&h[b * hd..(b + 1) * hd]);
            }
            tape.h[(t + 1) * bh..(t + 2) * bh].copy_from_slice(&h);
        }
        (out, tape)
    }

    /// Backpropagation through time. `grad_h` is the loss gradient wrt every output hidden state
    /// (`batch × steps × hidden`; zeros where unused). Accumulates into `grads`
    /// (`[w_ih, w_hh, b_ih, b_hh]`) and returns the gradient wrt the input.
    pub fn backward(&self, tape: &GruTape, grad_h: &[f32], grads: &mut Grads) -> Vec<f32> {
        self.backward_into(tape, grad_h, &mut grads.tensors)
    }

    pub(crate) fn backward_into(&self, tape: &GruTape, grad_h: &[f32], grads: &mut [Vec<f32>]) -> Vec<f32> {
        let (hd, batch, steps) = (self.hidden, tape.batch, tape.steps);
        let bh = batch * hd;
        let [gw_ih, gw_hh, gb_ih, gb_hh] = grads else { return vec![0.0; batch * steps * self.inputs] };
        let mut dgi = vec![0.0; batch * steps * 3 * hd];
        let mut dgh = vec![0.0; batch * 3 * hd];
        let mut dh = vec![0.0; bh];
        let mut dh_rec = vec![0.0; bh];
        let rec = LinearShape { batch, inputs: hd, outputs: 3 * hd };
        for t in (0..steps).rev() {
            let span = t * bh..(t + 1) * bh;
            let (r, z, n, ghn) = (&tape.r[span.clone()], &tape.z[span.clone()], &tape.n[span.clone()], &tape.ghn[span]);
            let hprev = &tape.h[t * bh..(t + 1) * bh];
            for b in 0..batch {
                let row = (b * steps + t) * 3 * hd;
                for j in 0..hd {
                    let k = b * hd + j;
                    let d = dh[k] + grad_h[(b * steps + t) * hd + j];
                    let dn = d * (1.0 - z[k]);
                    let dz = d * (hprev[k] - n[k]);
                    dh[k] = d * z[k];
                    let dn_pre = dn * (1.0 - n[k] * n[k]);
                    let dr_pre = dn_pre * ghn[k] * r[k] * (1.0 - r[k]);
                    let dz_pre = dz * z[k] * (1.0 - z[k]);
                    dgi[row + j] = dr_pre;
                    dgi[row + hd + j] = dz_pre;
                    dgi[row + 2 * hd + j] = dn_pre;
                    dgh[b * 3 * hd + j] = dr_pre;
                    dgh[b * 3 * hd + hd + j] = dz_pre;
                    dgh[b * 3 * hd + 2 * hd + j] = dn_pre * r[k];
                }
            }
            linear_backward(&rec, hprev, &self.w_hh, &dgh, gw_hh, gb_hh, Some(&mut dh_rec));
            for (a, b) in dh.iter_mut().zip(&dh_rec) {
                *a += b;
            }
        }
        let mut dx = vec![0.0; batch * steps * self.inputs];
        let inp = LinearShape { batch: batch * steps, inputs: self.inputs, outputs: 3 * hd };
        linear_backward(&inp, &tape.x, &self.w_ih, &dgi, gw_ih, gb_ih, Some(&mut dx));
        dx
    }

    fn to_tensors(&self, name: &str) -> Vec<Tensor> {
        let (i, h) = (self.inputs, self.hidden);
        vec![
            Tensor::new(format!("{name}.w_ih"), vec![3 * h, i], self.w_ih.clone()),
            Tensor::new(format!("{name}.w_hh"), vec![3 * h, h], self.w_hh.clone()),
            Tensor::new(format!("{name}.b_ih"), vec![3 * h], self.b_ih.clone()),
            Tensor::new(format!("{name}.b_hh"), vec![3 * h], self.b_hh.clone()),
        ]
    }

    fn from_tensors(tensors: &[Tensor], name: &str) -> Result<Self, NnError> {
        let w_ih = find(tensors, &format!("{name}.w_ih"))?;
        let &[h3, inputs] = w_ih.shape.as_slice() else {
            return Err(NnError::BadTensor {
                name: w_ih.name.clone(),
                reason: format!("shape {:?} is not 2-d", w_ih.shape),
            });
        };
        if !h3.is_multiple_of(3) || h3 == 0 {
            return Err(NnError::BadTensor { name: w_ih.name.clone(), reason: format!("{h3} rows is not 3·hidden") });
        }
        let hidden = h3 / 3;
        let w_hh = find(tensors, &format!("{name}.w_hh"))?;
        expect_shape(w_hh, &[h3, hidden])?;
        let b_ih = find(tensors, &format!("{name}.b_ih"))?;
        expect_shape(b_ih, &[h3])?;
        let b_hh = find(tensors, &format!("{name}.b_hh"))?;
        expect_shape(b_hh, &[h3])?;
        Ok(Self {
            inputs,
            hidden,
            w_ih: w_ih.data.clone(),
            w_hh: w_hh.data.clone(),
            b_ih: b_ih.data.clone(),
            b_hh: b_hh.data.clone(),
        })
    }
}

impl Params for Gru {
    fn params(&self) -> Vec<&[f32]> {
        vec![&self.w_ih, &self.w_hh, &self.b_ih, &self.b_hh]
    }
    fn params_mut(&mut self) -> Vec<&mut [f32]> {
        vec![&mut self.w_ih, &mut self.w_hh, &mut self.b_ih, &mut self.b_hh]
    }
}

/// Sizes of a [`GruNet`]; the default is the paper's Table A.2 with 28 inputs and 20 outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GruNetConfig {
    /// Features per time step.
    pub inputs: usize,
    /// Hidden width of the first GRU.
    pub hidden0: usize,
    /// Hidden width of the second GRU.
    pub hidden1: usize,
    /// Width of the ReLU dense layer.
    pub dense: usize,
    /// Outputs of the final linear layer.
    pub outputs: usize,
}

impl Default for GruNetConfig {
    fn default() -> Self {
        Self { inputs: 28, hidden0: 64, hidden1: 64, dense: 40, outputs: 20 }
    }
}

/// The paper's predictor: GRU → GRU (last state) → Dense(ReLU) → Dense (linear).
#[derive(Debug, Clone, PartialEq)]
pub struct GruNet {
    /// First recurrent layer (returns the whole sequence).
    pub gru0: Gru,
    /// Second recurrent layer (only its last state is used).
    pub gru1: Gru,
    /// The dense head: `hidden1 → dense` (ReLU) `→ outputs` (identity).
    pub head: Mlp,
}

/// What a [`GruNet`] training pass keeps for the backward pass.
#[derive(Debug, Clone, PartialEq)]
pub struct GruNetTape {
    batch: usize,
    steps: usize,
    t0: GruTape,
    t1: GruTape,
    head: MlpTape,
}

impl GruNet {
    /// The paper's sizes (64, 64, 40) for `inputs` features and `outputs` outputs.
    #[must_use]
    pub fn new(inputs: usize, outputs: usize, rng: &mut Rng) -> Self {
        Self::with_config(&GruNetConfig { inputs, outputs, ..GruNetConfig::default() }, rng)
    }

    /// A network of the given sizes.
    #[must_use]
    pub fn with_config(cfg: &GruNetConfig, rng: &mut Rng) -> Self {
        let gru0 = Gru::new(cfg.inputs, cfg.hidden0, rng);
        let gru1 = Gru::new(cfg.hidden0, cfg.hidden1, rng);
        let head = Mlp::new(&[cfg.hidden1, cfg.dense, cfg.outputs], Activation::Relu, Activation::Identity, rng);
        Self { gru0, gru1, head }
    }

    /// The sizes of this network.
    #[must_use]
    pub fn config(&self) -> GruNetConfig {
        GruNetConfig {
            inputs: self.gru0.inputs,
            hidden0: self.gru0.hidden,
            hidden1: self.gru1.hidden,
            dense: self.head.layers.first().map_or(0, |(d, _)| d.outputs),
            outputs: self.head.outputs(),
        }
    }

    fn last_states(&self, hs: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        let hd = self.gru1.hidden;
        let mut last = Vec::with_capacity(batch * hd);
        for b in 0..batch {
            let row = (b * steps + steps.saturating_sub(1)) * hd;
            last.extend_from_slice(&hs[row..row + hd]);
        }
        last
    }

    /// Inference for `seq: batch × steps × inputs`; returns `batch × outputs`.
    #[must_use]
    pub fn forward(&self, seq: &[f32], batch: usize, steps: usize) -> Vec<f32> {
        if steps == 0 {
            return self.head.forward(&vec![0.0; batch * self.gru1.hidden], batch);
        }
        let h0 = self.gru0.forward(seq, batch, steps);
        let h1 = self.gru1.forward(&h0, batch, steps);
        self.head.forward(&self.last_states(&h1, batch, steps), batch)
    }

    /// [`GruNet::forward`] that records the tape for [`GruNet::backward`] (`steps ≥ 1`).
    #[must_use]
    pub fn forward_train(&self, seq: &[f32], batch: usize, steps: usize) -> (Vec<f32>, GruNetTape) {
        let (h0, t0) = self.gru0.forward_train(seq, batch, steps);
        let (h1, t1) = self.gru1.forward_train(&h0, batch, steps);
        let (out, head) = self.head.forward_train(&self.last_states(&h1, batch, steps), batch);
        (out, GruNetTape { batch, steps, t0, t1, head })
    }

    /// Full backpropagation through time; accumulates into `grads` and returns the gradient wrt
    /// the input sequence.
    pub fn backward(&self, tape: &GruNetTape, grad_out: &[f32], grads: &mut Grads) -> Vec<f32> {
        let (batch, steps) = (tape.batch, tape.steps);
        let (g0, rest) = grads.tensors.split_at_mut(4);
        let (g1, gh) = rest.split_at_mut(4);
        let g_last = self.head.backward_into(&tape.head, grad_out, gh);
        let hd = self.gru1.hidden;
        let mut g_h1 = vec![0.0; batch * steps * hd];
        for b in 0..batch {
            let row = (b * steps + steps.saturating_sub(1)) * hd;
            g_h1[row..row + hd].copy_from_slice(&g_last[b * hd..(b + 1) * hd]);
        }
        let g_h0 = self.gru1.backward_into(&tape.t1, &g_h1, g1);
        self.gru0.backward_into(&tape.t0, &g_h0, g0)
    }

    /// The number of scalar parameters.
    #[must_use]
    pub fn param_count(&self) -> usize {
        self.gru0.param_count() + self.gru1.param_count() + self.head.param_count()
    }

    /// Named tensors `gru0.*`, `gru1.*` (`w_ih`, `w_hh`, `b_ih`, `b_hh`), `dense0.*`, `dense1.*`.
    #[must_use]
    pub fn to_tensors(&self) -> Vec<Tensor> {
        let mut t = self.gru0.to_tensors("gru0");
        t.extend(self.gru1.to_tensors("gru1"));
        t.extend(self.head.to_tensors());
        t
    }

    /// Builds a network from the tensors of [`GruNet::to_tensors`], inferring and checking sizes.
    pub fn from_tensors(tensors: &[Tensor]) -> Result<Self, NnError> {
        let gru0 = Gru::from_tensors(tensors, "gru0")?;
        let gru1 = Gru::from_tensors(tensors, "gru1")?;
        if gru1.inputs != gru0.hidden {
            return Err(NnError::ShapeMismatch {
                name: "gru1.w_ih".into(),
                expected: vec![3 * gru1.hidden, gru0.hidden],
                actual: vec![3 * gru1.hidden, gru1.inputs],
            });
        }
        let head = Mlp::from_tensors(tensors, Activation::Relu, Activation::Identity)?;
        if head.inputs() != gru1.hidden {
            return Err(NnError::ShapeMismatch {
                name: "dense0.w".into(),
                expected: vec![head.layers[0].0.outputs, gru1.hidden],
                actual: vec![head.layers[0].0.outputs, head.inputs()],
            });
        }
        Ok(Self { gru0, gru1, head })
    }
}

impl Params for GruNet {
    fn params(&self) -> Vec<&[f32]> {
        let mut p = self.gru0.params();
        p.extend(self.gru1.params());
        p.extend(self.head.params());
        p
    }
    fn params_mut(&mut self) -> Vec<&mut [f32]> {
        let mut p = self.gru0.params_mut();
        p.extend(self.gru1.params_mut());
        p.extend(self.head.params_mut());
        p
    }
}
