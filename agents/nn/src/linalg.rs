//! Dense kernels over contiguous row-major slices, written so that LLVM vectorises them and
//! every sum runs in a fixed order.

/// `a · b` with eight independent accumulators combined in a fixed tree.
pub(crate) fn dot(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f32; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0f32;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))) + tail
}

/// `y += a · x` elementwise.
pub(crate) fn axpy(y: &mut [f32], a: f32, x: &[f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

/// `y = x Wᵀ + b` for `x: batch × inputs`, `w: outputs × inputs`, `y: batch × outputs`.
pub(crate) fn linear_forward(x: &[f32], batch: usize, w: &[f32], b: &[f32], inputs: usize, outputs: usize) -> Vec<f32> {
    let mut y = vec![0.0; batch * outputs];
    // Output-major: one weight row stays in L1 while it meets every batch row.
    for o in 0..outputs {
        let wr = &w[o * inputs..(o + 1) * inputs];
        for bi in 0..batch {
            y[bi * outputs + o] = dot(&x[bi * inputs..(bi + 1) * inputs], wr) + b[o];
        }
    }
    y
}

/// Shapes of one linear layer's backward pass.
pub(crate) struct LinearShape {
    pub batch: usize,
    pub inputs: usize,
    pub outputs: usize,
}

/// Accumulates `gw += gyᵀ x`, `gb += Σ gy`, and if asked overwrites `gx = gy W`.
pub(crate) fn linear_backward(
    s: &LinearShape,
    x: &[f32],
    w: &[f32],
    gy: &[f32],
    gw: &mut [f32],
    gb: &mut [f32],
    mut gx: Option<&mut [f32]>,
) {
    let LinearShape { batch, inputs, outputs } = *s;
    if let Some(gx) = gx.as_deref_mut() {
        gx.fill(0.0);
    }
    for o in 0..outputs {
        let wr = &w[o * inputs..(o + 1) * inputs];
        let gwr = &mut gw[o * inputs..(o + 1) * inputs];
        for bi in 0..batch {
            let g = gy[bi * outputs + o];
            // Exact zeros (dead ReLUs, masked outputs) contribute nothing: skip them.
            if g == 0.0 {
                continue;
            }
            gb[o] += g;
            axpy(gwr, g, &x[bi * inputs..(bi + 1) * inputs]);
            if let Some(gx) = gx.as_deref_mut() {
                axpy(&mut gx[bi * inputs..(bi + 1) * inputs], g, wr);
            }
        }
    }
}

/// The logistic function with `libm`'s `expf`.
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + libm::expf(-x))
}
