//! The shared error vocabulary: an image buffer that cannot be viewed, and one problem in a
//! configuration named by its key.

use std::fmt;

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

/// One problem in a configuration (a file, a scene, a scenario), named by its key.
///
/// The key is a dotted path (`camera.fx`, `targets[0].pose.distance_m`); a value checked on
/// its own names its own field, and the caller that knows where it sits prefixes the section
/// with [`ConfigIssue::within`].
///
/// ```
/// use follower_core::ConfigIssue;
/// let issue = ConfigIssue::new("fx", "must be positive, got 0").within("camera");
/// assert_eq!(issue.to_string(), "camera.fx: must be positive, got 0");
/// ```
#[derive(Clone, Debug, PartialEq, Eq, Error)]
pub struct ConfigIssue {
    /// Dotted key of the offending value, a section name, or the file for a syntax error.
    pub key: String,
    /// What is wrong with it.
    pub problem: String,
}

impl ConfigIssue {
    /// A problem with `key`.
    pub fn new(key: impl Into<String>, problem: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// The same problem with its key placed under `prefix` (`fx` within `camera` is
    /// `camera.fx`; a key starting with `[`, an index, is appended without a dot; an empty
    /// key becomes the prefix itself).
    #[must_use]
    pub fn within(mut self, prefix: &str) -> Self {
        self.key = if self.key.is_empty() {
            prefix.to_owned()
        } else if self.key.starts_with('[') {
            format!("{prefix}{}", self.key)
        } else {
            format!("{prefix}.{}", self.key)
        };
        self
    }

    /// The first of `issues` as a validation result: `Ok` when there are none.
    pub fn first(issues: Vec<ConfigIssue>) -> Result<(), ConfigIssue> {
        match issues.into_iter().next() {
            Some(issue) => Err(issue),
            None => Ok(()),
        }
    }

    /// The first of `fields` (key, value) that is not a finite number, as a problem.
    pub fn require_finite(fields: &[(&str, f64)]) -> Result<(), ConfigIssue> {
        match fields.iter().find(|(_, v)| !v.is_finite()) {
            Some((key, v)) => Err(ConfigIssue::new(*key, format!("must be finite, got {v}"))),
            None => Ok(()),
        }
    }
}

impl fmt::Display for ConfigIssue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.key, self.problem)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_joins_keys_indices_and_empty_keys() {
        assert_eq!(
            ConfigIssue::new("fx", "p").within("camera").key,
            "camera.fx"
        );
        assert_eq!(
            ConfigIssue::new("[2].speed", "p").within("legs").key,
            "legs[2].speed"
        );
        assert_eq!(ConfigIssue::new("", "p").within("motors").key, "motors");
        assert_eq!(
            ConfigIssue::new("a", "p")
                .within("b")
                .within("c")
                .to_string(),
            "c.b.a: p"
        );
    }

    #[test]
    fn require_finite_names_the_first_bad_field() {
        assert!(ConfigIssue::require_finite(&[("a", 1.0), ("b", 2.0)]).is_ok());
        let e = ConfigIssue::require_finite(&[("a", 1.0), ("b", f64::NAN), ("c", f64::INFINITY)])
            .unwrap_err();
        assert_eq!(e.key, "b");
    }
}
