//! Typed errors of the detector crate (an unusable image is `follower_core::ImageError`).

use thiserror::Error;

/// A detector configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("detector.{key}: {problem}")]
pub struct ConfigError {
    /// The configuration key (relative to the `detector` table).
    pub key: &'static str,
    /// What is wrong with it.
    pub problem: String,
}
