//! Typed errors of the detector crate: an unusable image is `follower_core::ImageError`, a
//! setting out of range a `follower_core::ConfigIssue` named by its full key
//! (`detector.min_axis_ratio`), and a setting's name that is none of its choices an
//! [`UnknownName`].

use thiserror::Error;

/// A name that is none of a setting's choices (`detector.backend = "sobel"`, `--backend x`).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown {what} {given:?} (expected one of: {})", .expected.join(", "))]
pub struct UnknownName {
    /// What was being named (`backend`).
    pub what: &'static str,
    /// The name given.
    pub given: String,
    /// The names accepted.
    pub expected: &'static [&'static str],
}
