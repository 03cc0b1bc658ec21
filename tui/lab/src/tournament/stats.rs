//! Tournament statistics: seeded bootstrap intervals, McNemar's exact and mid-p tests on paired
//! success, and a paired bootstrap with a sign-flip test on differences.
//!
//! Resampling draws from the project's frozen RNG with a seed derived from the tournament, so the
//! same results give the same intervals on every machine and every run.

use sds_core::rng::Rng;
use serde::Serialize;

/// An estimate with a 95% interval; `NaN` and infinities serialise as `null`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// Point estimate (the sample mean).
    pub mean: f64,
    /// 2.5% bootstrap quantile.
    pub lo: f64,
    /// 97.5% bootstrap quantile.
    pub hi: f64,
    /// Samples.
    pub n: usize,
}

impl Interval {
    /// The estimate of an empty sample.
    pub const EMPTY: Interval = Interval { mean: f64::NAN, lo: f64::NAN, hi: f64::NAN, n: 0 };
}

/// Linear-interpolation quantile of sorted data (R's type 7, numpy's default).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Means of `resamples` bootstrap resamples of `xs`, sorted.
fn resampled_means(xs: &[f64], resamples: u32, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let n = xs.len();
    let mut means: Vec<f64> =
        (0..resamples).map(|_| (0..n).map(|_| xs[rng.below(n as u64) as usize]).sum::<f64>() / n as f64).collect();
    means.sort_by(f64::total_cmp);
    means
}

/// Mean of `xs` with a 95% percentile-bootstrap interval from `resamples` resamples.
///
/// An empty sample gives `NaN`; a single sample an infinite interval (as `sds run` reports it),
/// because one observation says nothing about spread.
pub fn bootstrap_mean(xs: &[f64], resamples: u32, seed: u64) -> Interval {
    let n = xs.len();
    match n {
        0 => Interval::EMPTY,
        1 => Interval { mean: xs[0], lo: f64::NEG_INFINITY, hi: f64::INFINITY, n },
        _ => {
            let mean = xs.iter().sum::<f64>() / n as f64;
            let means = resampled_means(xs, resamples, seed);
            Interval { mean, lo: quantile(&means, 0.025), hi: quantile(&means, 0.975), n }
        }
    }
}

/// McNemar's test on paired binary outcomes (did A succeed, did B succeed).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct McNemar {
    /// Pairs compared.
    pub pairs: usize,
    /// Pairs where only A succeeded.
    pub a_only: usize,
    /// Pairs where only B succeeded.
    pub b_only: usize,
    /// Exact two-sided p-value (binomial on the discordant pairs).
    pub p_exact: f64,
    /// Mid-p two-sided p-value: less conservative, closer to nominal size.
    pub p_mid: f64,
}

/// Binomial(n, 1/2) probabilities `P(X = k)` and `P(X <= k)`, summed in log space so large `n`
/// neither underflows nor loses precision.
fn binomial_half(n: usize, k: usize) -> (f64, f64) {
    let ln_half = std::f64::consts::LN_2 * -(n as f64);
    let mut ln_pmf = ln_half;
    let mut cdf = 0.0;
    let mut pmf = 0.0;
    for j in 0..=k {
        if j > 0 {
            ln_pmf += ((n - j + 1) as f64).ln() - (j as f64).ln();
        }
        pmf = ln_pmf.exp();
        cdf += pmf;
    }
    (pmf, cdf.min(1.0))
}

/// McNemar's exact and mid-p tests on paired success.
pub fn mcnemar(pairs: &[(bool, bool)]) -> McNemar {
    let a_only = pairs.iter().filter(|&&(a, b)| a && !b).count();
    let b_only = pairs.iter().filter(|&&(a, b)| !a && b).count();
    let n = a_only + b_only;
    let (p_exact, p_mid) = if n == 0 {
        (1.0, 1.0)
    } else {
        let (pmf, cdf) = binomial_half(n, a_only.min(b_only));
        ((2.0 * cdf).min(1.0), (2.0 * (cdf - 0.5 * pmf)).min(1.0))
    };
    McNemar { pairs: pairs.len(), a_only, b_only, p_exact, p_mid }
}

/// A paired difference (A minus B) with a bootstrap interval and a p-value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairedDiff {
    /// Pairs.
    pub n: usize,
    /// Mean difference.
    pub mean: f64,
    /// 2.5% bootstrap quantile of the mean difference.
    pub lo: f64,
    /// 97.5% bootstrap quantile.
    pub hi: f64,
    /// Two-sided p-value of "no difference", from the paired sign-flip test (`null` with no pairs).
    pub p: f64,
}

/// Pairs up to which the sign-flip test enumerates all 2^n sign patterns.
const EXACT_FLIPS: usize = 16;

/// Two-sided p-value of the paired sign-flip (permutation) test of mean difference zero.
///
/// Under the null, each difference is as likely negative as positive, so flipping signs gives
/// the null distribution of the mean. It is exact for any number of pairs, where a bootstrap
/// test is not: with two pairs a shifted bootstrap can report p < 0.001, the sign-flip test
/// gives 0.5. Exact enumeration up to `EXACT_FLIPS` (16) pairs, `resamples` random patterns beyond
/// (with the `+1` that keeps a Monte Carlo p-value valid).
pub fn sign_flip_p(diffs: &[f64], resamples: u32, seed: u64) -> f64 {
    let n = diffs.len();
    if n == 0 {
        return f64::NAN;
    }
    let observed = diffs.iter().sum::<f64>().abs();
    // Sums that equal the observed one up to rounding count as at least as extreme.
    let tol = 1e-9 * diffs.iter().map(|d| d.abs()).sum::<f64>().max(1e-300);
    let extreme = |signs: &mut dyn FnMut(usize) -> bool| {
        let s: f64 = diffs.iter().enumerate().map(|(i, d)| if signs(i) { -d } else { *d }).sum();
        s.abs() >= observed - tol
    };
    if n <= EXACT_FLIPS {
        let total = 1u64 << n;
        let count = (0..total).filter(|mask| extreme(&mut |i| mask >> i & 1 == 1)).count();
        count as f64 / total as f64
    } else {
        let mut rng = Rng::new(seed);
        let count = (0..resamples).filter(|_| extreme(&mut |_| rng.next_u64() >> 63 == 1)).count();
        (1 + count) as f64 / (f64::from(resamples) + 1.0)
    }
}

/// Paired comparison of differences `d = a - b`: the mean, its 95% percentile-bootstrap interval
/// (resampling pairs), and the sign-flip p-value.
pub fn paired_bootstrap(diffs: &[f64], resamples: u32, seed: u64) -> PairedDiff {
    let e = bootstrap_mean(diffs, resamples, seed);
    PairedDiff { n: e.n, mean: e.mean, lo: e.lo, hi: e.hi, p: sign_flip_p(diffs, resamples, seed ^ 0x5349_474E) }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol, "{a} vs {b}");
    }

    #[test]
    fn quantiles_match_type_7() {
        let x = [1.0, 2.0, 3.0, 4.0];
        close(quantile(&x, 0.5), 2.5, 1e-12);
        close(quantile(&x, 0.25), 1.75, 1e-12);
        close(quantile(&x, 0.975), 3.925, 1e-12);
        close(quantile(&[7.0], 0.3), 7.0, 0.0);
    }

    #[test]
    fn mcnemar_matches_exact_binomial_values() {
        let pairs = |a_only: usize, b_only: usize, both: usize| {
            let mut v = vec![(true, false); a_only];
            v.extend(vec![(false, true); b_only]);
            v.extend(vec![(true, true); both]);
            v
        };
        // 1 vs 9 discordant: P(X <= 1) = 11/1024, so p = 22/1024; mid-p = 2 (11 - 5) / 1024.
        let m = mcnemar(&pairs(1, 9, 5));
        assert_eq!((m.pairs, m.a_only, m.b_only), (15, 1, 9));
        close(m.p_exact, 22.0 / 1024.0, 1e-15);
        close(m.p_mid, 12.0 / 1024.0, 1e-15);
        // 0 vs 5: p = 2/32, mid-p = 1/32.
        let m = mcnemar(&pairs(5, 0, 0));
        close(m.p_exact, 0.0625, 1e-15);
        close(m.p_mid, 0.03125, 1e-15);
        // 40 vs 60: R's binom.test(40, 100) gives p = 0.05688793.
        close(mcnemar(&pairs(40, 60, 0)).p_exact, 0.056_887_93, 1e-8);
        // Ties and no discordant pairs cannot reject.
        assert_eq!(mcnemar(&pairs(3, 3, 4)).p_exact, 1.0);
        close(mcnemar(&pairs(3, 3, 4)).p_mid, 1.0, 1e-12);
        assert_eq!(mcnemar(&pairs(0, 0, 4)).p_mid, 1.0);
        // 2000 discordant pairs would underflow 0.5^n without log space.
        let m = mcnemar(&pairs(1000, 1000, 0));
        close(m.p_exact, 1.0, 1e-12);
        assert!(mcnemar(&pairs(900, 1100, 0)).p_exact < 1e-4);
    }

    #[test]
    fn bootstrap_interval_matches_theory() {
        // Mean of 1..=100 is 50.5 with standard error 29.01 / 10, so the normal-theory interval is
        // 50.5 ± 5.69; the percentile bootstrap with 4000 resamples lands within a few tenths.
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        let e = bootstrap_mean(&xs, 4000, 11);
        close(e.mean, 50.5, 1e-12);
        close(e.lo, 50.5 - 5.69, 0.4);
        close(e.hi, 50.5 + 5.69, 0.4);
        assert_eq!(e, bootstrap_mean(&xs, 4000, 11), "seeded, hence repeatable");
        assert_ne!(e.lo, bootstrap_mean(&xs, 4000, 12).lo, "the seed matters");
        // Two points: resample means are 0, 0.5, 1 with probabilities 1/4, 1/2, 1/4.
        let means = resampled_means(&[0.0, 1.0], 8000, 3);
        let half = means.iter().filter(|&&m| m == 0.5).count() as f64 / 8000.0;
        close(half, 0.5, 0.02);
        let c = bootstrap_mean(&[3.0, 3.0, 3.0], 500, 1);
        assert_eq!((c.lo, c.hi), (3.0, 3.0));
        assert!(bootstrap_mean(&[], 500, 1).mean.is_nan());
        assert!(bootstrap_mean(&[2.0], 500, 1).hi.is_infinite());
    }

    #[test]
    fn paired_bootstrap_separates_real_and_null_differences() {
        let shifted: Vec<f64> = (0..40).map(|i| 1.0 + f64::from(i % 5) * 0.1).collect();
        let d = paired_bootstrap(&shifted, 2000, 5);
        close(d.mean, 1.2, 1e-12);
        close(d.p, 1.0 / 2001.0, 1e-15);
        assert!(d.lo > 1.1 && d.hi < 1.3, "{d:?}");
        // Two pairs: of the four sign patterns, two give a mean at least as far from zero.
        close(paired_bootstrap(&[-16.27, -0.27], 2000, 5).p, 0.5, 1e-15);
        // Five pairs all positive: only all-plus and all-minus are as extreme, p = 2/32.
        close(sign_flip_p(&[1.0, 2.0, 3.0, 4.0, 5.0], 2000, 5), 0.0625, 1e-15);
        assert_eq!(sign_flip_p(&[3.0], 2000, 5), 1.0);
        let null: Vec<f64> = (0..40).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let d = paired_bootstrap(&null, 2000, 5);
        assert_eq!(d.mean, 0.0);
        assert_eq!(d.p, 1.0);
        // A shift of one standard error is not significant at 5%, two and a half are.
        let noise: Vec<f64> = (0..100).map(|i| if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let one_se: Vec<f64> = noise.iter().map(|x| x + 0.1).collect();
        let p = paired_bootstrap(&one_se, 4000, 9).p;
        assert!(p > 0.2 && p < 0.45, "{p}");
        let big: Vec<f64> = noise.iter().map(|x| x + 0.25).collect();
        assert!(paired_bootstrap(&big, 4000, 9).p < 0.03);
        assert!(paired_bootstrap(&[], 100, 1).p.is_nan());
    }
}
