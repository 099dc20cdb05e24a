//! The control crate's settings problems: each a `follower_core::ConfigIssue` named by its key
//! in the configuration file (`tracking.lost_timeout_s`, `control.follow_distance_m`).

use follower_core::ConfigIssue;

/// The problem of `value` under `key` unless it is finite and in `lo..=hi`.
pub(crate) fn check_range(key: &str, value: f64, lo: f64, hi: f64) -> Option<ConfigIssue> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        None
    } else {
        Some(ConfigIssue::new(
            key,
            format!("must be a number in {lo}..={hi}, got {value}"),
        ))
    }
}
