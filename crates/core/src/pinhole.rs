//! Pinhole camera intrinsics, the one camera type the detector, the renderer and the pose share.
//!
//! The detector itself works in pixels and needs no camera; distance, bearing and the full
//! pose (with lens distortion) live in the `follower-pose` crate.

use crate::ConfigIssue;

/// Pinhole intrinsics in pixels (no distortion).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point x.
    pub cx: f64,
    /// Principal point y.
    pub cy: f64,
}

impl Intrinsics {
    /// Checks that the focal lengths are positive and every value finite.
    pub fn validate(&self) -> Result<(), ConfigIssue> {
        for (key, v) in [
            ("fx", self.fx),
            ("fy", self.fy),
            ("cx", self.cx),
            ("cy", self.cy),
        ] {
            if !v.is_finite() {
                return Err(ConfigIssue::new(
                    key,
                    format!("must be a finite number, got {v}"),
                ));
            }
        }
        for (key, v) in [("fx", self.fx), ("fy", self.fy)] {
            if v <= 0.0 {
                return Err(ConfigIssue::new(key, format!("must be positive, got {v}")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_intrinsics_name_their_key() {
        let k = Intrinsics {
            fx: 0.0,
            fy: 604.0,
            cx: 320.0,
            cy: 240.0,
        };
        assert_eq!(k.validate().unwrap_err().key, "fx");
        let k = Intrinsics {
            fx: 600.0,
            fy: 604.0,
            cx: f64::NAN,
            cy: 240.0,
        };
        assert_eq!(k.validate().unwrap_err().key, "cx");
    }
}
