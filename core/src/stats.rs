//! Confidence intervals: Student's t for means, Wilson for proportions (95%).

use serde::Serialize;

/// A mean with its 95% confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Sample mean (or proportion).
    pub mean: f64,
    /// Lower end of the 95% interval.
    pub lo: f64,
    /// Upper end of the 95% interval.
    pub hi: f64,
    /// Number of samples.
    pub n: usize,
}

/// Two-sided 97.5% quantiles of Student's t for 1..=30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145, 2.131, 2.120,
    2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048, 2.045, 2.042,
];

/// The 97.5% quantile of Student's t with `df` degrees of freedom.
pub fn t_quantile_975(df: usize) -> f64 {
    match df {
        0 => f64::INFINITY,
        1..=30 => T975[df - 1],
        // Cornish-Fisher expansion around the normal quantile; error below 1e-3 past 30 df.
        _ => {
            let z: f64 = 1.959_964;
            let v = df as f64;
            z + (z.powi(3) + z) / (4.0 * v) + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        }
    }
}

/// Mean and t-based 95% interval of `xs`; an empty sample gives NaN, a single one an infinite interval.
pub fn mean_ci(xs: &[f64]) -> Estimate {
    let n = xs.len();
    if n == 0 {
        return Estimate { mean: f64::NAN, lo: f64::NAN, hi: f64::NAN, n };
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return Estimate { mean, lo: f64::NEG_INFINITY, hi: f64::INFINITY, n };
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    let half = t_quantile_975(n - 1) * (var / n as f64).sqrt();
    Estimate { mean, lo: mean - half, hi: mean + half, n }
}

/// Wilson score 95% interval for `k` successes out of `n`.
pub fn proportion_ci(k: usize, n: usize) -> Estimate {
    if n == 0 {
        return Estimate { mean: f64::NAN, lo: f64::NAN, hi: f64::NAN, n };
    }
    let z = 1.959_964f64;
    let nf = n as f64;
    let p = k as f64 / nf;
    let denom = 1.0 + z * z / nf;
    let center = (p + z * z / (2.0 * nf)) / denom;
    let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
    Estimate { mean: p, lo: (center - half).max(0.0), hi: (center + half).min(1.0), n }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let e = mean_ci(&[1.0, 2.0, 3.0, 4.0]);
        assert!((e.mean - 2.5).abs() < 1e-12);
        // sd = 1.29099, se = 0.645497, t(3) = 3.182
        assert!((e.hi - (2.5 + 3.182 * 0.645_497)).abs() < 1e-4, "{e:?}");
        let w = proportion_ci(0, 10);
        assert_eq!(w.lo, 0.0);
        assert!((w.hi - 0.2775).abs() < 1e-3, "{w:?}");
        let w = proportion_ci(5, 10);
        assert!((w.lo - 0.2366).abs() < 1e-3 && (w.hi - 0.7634).abs() < 1e-3, "{w:?}");
        assert!((t_quantile_975(60) - 2.000).abs() < 2e-3);
        assert!((t_quantile_975(120) - 1.980).abs() < 2e-3);
    }
}
