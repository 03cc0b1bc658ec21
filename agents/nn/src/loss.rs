//! Losses returning the mean loss and its gradient wrt the prediction.

fn mean_of(sum: f64, n: usize) -> f32 {
    #[expect(clippy::cast_precision_loss, clippy::cast_possible_truncation, reason = "counts are small; loss is f32")]
    let m = if n == 0 { 0.0 } else { (sum / n as f64) as f32 };
    m
}

fn inv(n: usize) -> f32 {
    #[expect(clippy::cast_precision_loss, reason = "counts are small")]
    let v = if n == 0 { 0.0 } else { 1.0 / n as f32 };
    v
}

/// Huber term and its derivative for residual `e`.
fn huber_term(e: f32, delta: f32) -> (f32, f32) {
    if e.abs() <= delta { (0.5 * e * e, e) } else { (delta * (e.abs() - 0.5 * delta), delta * e.signum()) }
}

/// Mean squared error over all elements: `mean((p − t)²)` and its gradient `2 (p − t) / n`.
#[must_use]
pub fn mse(pred: &[f32], target: &[f32]) -> (f32, Vec<f32>) {
    let n = pred.len().min(target.len());
    let k = 2.0 * inv(n);
    let mut sum = 0.0f64;
    let grad = pred.iter().zip(target).map(|(p, t)| {
        let e = p - t;
        sum += f64::from(e * e);
        k * e
    });
    let grad: Vec<f32> = grad.collect();
    (mean_of(sum, n), grad)
}

/// Huber loss with threshold `delta`, averaged over all elements, and its gradient.
#[must_use]
pub fn huber(pred: &[f32], target: &[f32], delta: f32) -> (f32, Vec<f32>) {
    let n = pred.len().min(target.len());
    let k = inv(n);
    let mut sum = 0.0f64;
    let grad: Vec<f32> = pred
        .iter()
        .zip(target)
        .map(|(p, t)| {
            let (l, d) = huber_term(p - t, delta);
            sum += f64::from(l);
            k * d
        })
        .collect();
    (mean_of(sum, n), grad)
}

/// [`mse`] over the elements where `mask` is true, averaged over their count; the gradient is
/// zero elsewhere (a DQN trains only the taken action's Q value).
#[must_use]
pub fn masked_mse(pred: &[f32], target: &[f32], mask: &[bool]) -> (f32, Vec<f32>) {
    let n = mask.iter().filter(|m| **m).count();
    let k = 2.0 * inv(n);
    let mut sum = 0.0f64;
    let grad: Vec<f32> = pred
        .iter()
        .zip(target)
        .zip(mask)
        .map(|((p, t), m)| {
            if !*m {
                return 0.0;
            }
            let e = p - t;
            sum += f64::from(e * e);
            k * e
        })
        .collect();
    (mean_of(sum, n), grad)
}

/// [`huber`] over the elements where `mask` is true, averaged over their count.
#[must_use]
pub fn masked_huber(pred: &[f32], target: &[f32], mask: &[bool], delta: f32) -> (f32, Vec<f32>) {
    let n = mask.iter().filter(|m| **m).count();
    let k = inv(n);
    let mut sum = 0.0f64;
    let grad: Vec<f32> = pred
        .iter()
        .zip(target)
        .zip(mask)
        .map(|((p, t), m)| {
            if !*m {
                return 0.0;
            }
            let (l, d) = huber_term(p - t, delta);
            sum += f64::from(l);
            k * d
        })
        .collect();
    (mean_of(sum, n), grad)
}
