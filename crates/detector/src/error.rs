//! Typed errors of the detector crate.

use thiserror::Error;

/// A buffer that cannot be viewed as an image.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ImageError {
    /// The buffer holds fewer bytes than the dimensions need.
    #[error("image buffer too small: need {needed} bytes, got {got}")]
    BufferTooSmall {
        /// Bytes needed for the given width, height and stride.
        needed: usize,
        /// Bytes in the buffer.
        got: usize,
    },
    /// The row stride is smaller than the width.
    #[error("row stride {stride} is smaller than the width {width}")]
    StrideTooSmall {
        /// Image width in pixels.
        width: usize,
        /// Row stride in bytes.
        stride: usize,
    },
    /// The dimensions overflow the address space.
    #[error("image of {width}x{height} is too large")]
    TooLarge {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
    },
}

/// A detector configuration value out of its valid range.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("detector.{key}: {problem}")]
pub struct ConfigError {
    /// The configuration key (relative to the `detector` table).
    pub key: &'static str,
    /// What is wrong with it.
    pub problem: String,
}
