//! Confidence bounds for binomial proportions (Clopper-Pearson), through the Beta quantiles
//! of `statrs`.

use statrs::distribution::{Beta, ContinuousCDF};

/// One-sided upper confidence bound on `p` after `k` successes in `n` trials: the largest `p`
/// with `P(X <= k | n, p) >= 1 - confidence`. 1 when `n = 0`.
pub fn clopper_pearson_upper(k: u64, n: u64, confidence: f64) -> f64 {
    if n == 0 || k >= n {
        return 1.0;
    }
    beta_quantile(confidence, k as f64 + 1.0, (n - k) as f64)
}

/// Two-sided Clopper-Pearson interval at level `confidence` (e.g. 0.95).
pub fn clopper_pearson(k: u64, n: u64, confidence: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let alpha = 1.0 - confidence;
    let lo = if k == 0 {
        0.0
    } else {
        beta_quantile(alpha / 2.0, k as f64, (n - k + 1) as f64)
    };
    let hi = if k == n {
        1.0
    } else {
        beta_quantile(1.0 - alpha / 2.0, k as f64 + 1.0, (n - k) as f64)
    };
    (lo, hi)
}

fn beta_quantile(q: f64, a: f64, b: f64) -> f64 {
    Beta::new(a, b)
        .expect("positive shape parameters")
        .inverse_cdf(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_successes_have_the_closed_form_upper_bound() {
        // P(X = 0) = (1 - p)^n = 0.05  =>  p = 1 - 0.05^(1/n).
        for n in [1u64, 10, 100, 10_000] {
            let expect = 1.0 - 0.05f64.powf(1.0 / n as f64);
            let got = clopper_pearson_upper(0, n, 0.95);
            assert!((got - expect).abs() < 1e-9, "n = {n}: {got} vs {expect}");
        }
    }

    #[test]
    fn two_sided_interval_matches_reference_values() {
        // Reference: k = 5, n = 20 -> [0.0866, 0.4910] (standard tables).
        let (lo, hi) = clopper_pearson(5, 20, 0.95);
        assert!(
            (lo - 0.08657).abs() < 1e-4 && (hi - 0.49105).abs() < 1e-4,
            "{lo} {hi}"
        );
        assert_eq!(clopper_pearson(0, 10, 0.95).0, 0.0);
        assert_eq!(clopper_pearson(10, 10, 0.95).1, 1.0);
        let (lo, _) = clopper_pearson(10, 10, 0.95);
        assert!((lo - 0.025f64.powf(0.1)).abs() < 1e-9);
    }
}
