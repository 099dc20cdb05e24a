//! Numbers as the commands report them: rounding that never yields a non-number, and one
//! summary of a sample (median, p99, mean, extremes) used by every timing report.

/// Rounds `x` to `decimals` places; `None` for NaN or an infinity, so that no output ever
/// holds a non-number.
///
/// ```
/// use follower_core::stats::round;
/// assert_eq!(round(1.23456, 3), Some(1.235));
/// assert_eq!(round(f64::NAN, 3), None);
/// ```
pub fn round(x: f64, decimals: i32) -> Option<f64> {
    if !x.is_finite() {
        return None;
    }
    let scale = 10f64.powi(decimals);
    let r = (x * scale).round() / scale;
    // Keep values too large to scale as they are; turn -0.0 into 0.0.
    Some(if r.is_finite() { r + 0.0 } else { x })
}

/// A sample's summary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    /// The median (the mean of the two middle values for an even count).
    pub median: f64,
    /// The 99th percentile, nearest rank (the smallest value with at least 99% at or below).
    pub p99: f64,
    /// The 99.9th percentile, nearest rank.
    pub p999: f64,
    /// The arithmetic mean.
    pub mean: f64,
    /// The smallest value.
    pub min: f64,
    /// The largest value.
    pub max: f64,
}

/// Nearest-rank quantile `q` (0..=1) of `sorted` (ascending, not empty).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    let n = sorted.len();
    sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1]
}

/// Summarises `samples` (sorted in place); `None` when there are none.
///
/// ```
/// use follower_core::stats::summarize;
/// let mut v = vec![4.0, 1.0, 3.0, 2.0];
/// let s = summarize(&mut v).unwrap();
/// assert_eq!((s.median, s.p99, s.min, s.max, s.mean), (2.5, 4.0, 1.0, 4.0, 2.5));
/// assert!(summarize(&mut []).is_none());
/// ```
pub fn summarize(samples: &mut [f64]) -> Option<Summary> {
    if samples.is_empty() {
        return None;
    }
    // Unstable: no allocation, and the same order (`total_cmp` ties are identical bits).
    samples.sort_unstable_by(f64::total_cmp);
    let n = samples.len();
    let median = if n % 2 == 1 {
        samples[n / 2]
    } else {
        (samples[n / 2 - 1] + samples[n / 2]) / 2.0
    };
    Some(Summary {
        median,
        p99: quantile_sorted(samples, 0.99),
        p999: quantile_sorted(samples, 0.999),
        mean: samples.iter().sum::<f64>() / n as f64,
        min: samples[0],
        max: samples[n - 1],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_never_yields_non_numbers() {
        assert_eq!(round(1.23456, 3), Some(1.235));
        assert_eq!(round(-0.00001, 3), Some(0.0));
        assert!(round(-0.00001, 3).unwrap().is_sign_positive());
        assert_eq!(round(f64::NAN, 3), None);
        assert_eq!(round(f64::INFINITY, 1), None);
        assert_eq!(round(1e308, 4), Some(1e308));
    }

    #[test]
    fn nearest_rank_quantiles() {
        let v: Vec<f64> = (1..=1000).map(f64::from).collect();
        assert_eq!(quantile_sorted(&v, 0.5), 500.0);
        assert_eq!(quantile_sorted(&v, 0.99), 990.0);
        assert_eq!(quantile_sorted(&v, 0.999), 999.0);
        assert_eq!(quantile_sorted(&v, 1.0), 1000.0);
        assert_eq!(quantile_sorted(&[7.0], 0.99), 7.0);
        let mut odd = vec![3.0, 1.0, 2.0];
        assert_eq!(summarize(&mut odd).map(|s| s.median), Some(2.0));
    }
}
