//! Distance and bearing from a detection through a pinhole camera.
//!
//! This is the simple model the thesis used, improved only by taking the size of every seen
//! circle: distance from the circles' apparent size (their major axes, which tilt does not
//! shorten), bearing from the marker centre's column. The full pose from the four centres
//! belongs to the pose module that builds on this crate.

use crate::detection::Detection;
use crate::error::ConfigError;
use crate::marker::MARKER_SIDE_UNITS;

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
    /// Intrinsics for a `width` x `height` image with focal length `f`, principal point at the
    /// image centre (OpenCV convention: pixel centres at integers).
    pub fn centered(f: f64, width: usize, height: usize) -> Self {
        Self {
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
        }
    }

    /// Checks that the focal lengths are positive and every value finite.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (key, v) in [
            ("fx", self.fx),
            ("fy", self.fy),
            ("cx", self.cx),
            ("cy", self.cy),
        ] {
            if !v.is_finite() {
                return Err(ConfigError {
                    key,
                    problem: format!("must be a finite number, got {v}"),
                });
            }
        }
        for (key, v) in [("fx", self.fx), ("fy", self.fy)] {
            if v <= 0.0 {
                return Err(ConfigError {
                    key,
                    problem: format!("must be positive, got {v}"),
                });
            }
        }
        Ok(())
    }
}

/// Distance, bearing and tilt of a detected marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeBearing {
    /// Camera centre to marker centre, metres.
    pub distance_m: f64,
    /// Horizontal angle of the marker centre, degrees, positive to the right.
    pub bearing_deg: f64,
    /// Vertical angle of the marker centre, degrees, positive up.
    pub elevation_deg: f64,
    /// Tilt of the marker plane from facing the camera, degrees, from the circles' axis ratio
    /// (`None` with fewer than four circles).
    pub tilt_deg: Option<f64>,
}

/// Estimates distance and bearing of `det` for a marker of side `marker_size_m`.
pub fn range_bearing(det: &Detection, k: &Intrinsics, marker_size_m: f64) -> RangeBearing {
    let unit_m = marker_size_m / MARKER_SIDE_UNITS;
    let [u, v] = det.center_px;
    let (xn, yn) = ((u - k.cx) / k.fx, (v - k.cy) / k.fy);
    // Depth from each seen circle's major axis (unshortened by tilt), weighted by size.
    let (mut wsum, mut zsum) = (0.0, 0.0);
    let f = (k.fx * k.fy).sqrt();
    for c in det.seen() {
        let d_m = c.role.diameter() * unit_m;
        if c.major_px > 0.0 {
            let w = c.major_px;
            zsum += w * f * d_m / c.major_px;
            wsum += w;
        }
    }
    let z = if wsum > 0.0 { zsum / wsum } else { f64::NAN };
    let distance_m = z * (1.0 + xn * xn + yn * yn).sqrt();
    let bearing_deg = xn.atan().to_degrees();
    let elevation_deg = (-yn).atan2((1.0 + xn * xn).sqrt()).to_degrees();
    let tilt_deg = if det.count() == 4 {
        let (mut w, mut s) = (0.0, 0.0);
        for c in det.seen() {
            let r = (c.minor_px / c.major_px).clamp(0.0, 1.0);
            s += c.major_px * r.acos();
            w += c.major_px;
        }
        Some((s / w).to_degrees())
    } else {
        None
    };
    RangeBearing {
        distance_m,
        bearing_deg,
        elevation_deg,
        tilt_deg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::detection::{CircleObservation, Fit};
    use crate::marker::Role;

    /// A marker facing the camera at depth `z` with its centre at pixel (`u`, `v`).
    fn facing(z: f64, u: f64, v: f64, k: &Intrinsics) -> Detection {
        let unit_px = k.fx * 0.012 / z;
        let mut circles = [None; 4];
        for r in Role::ALL {
            let d = r.diameter() * unit_px;
            circles[r.index()] = Some(CircleObservation {
                role: r,
                center: [
                    u + (r.center()[0] - 4.0) * unit_px,
                    v + (r.center()[1] - 4.0) * unit_px,
                ],
                diameter_px: d,
                major_px: d,
                minor_px: d,
                angle_rad: 0.0,
            });
        }
        Detection {
            circles,
            center_px: [u, v],
            homography: [
                [unit_px, 0.0, u - 4.0 * unit_px],
                [0.0, unit_px, v - 4.0 * unit_px],
                [0.0, 0.0, 1.0],
            ],
            fit: Fit::FourCircles,
            confidence: 1.0,
            residual_px: 0.0,
        }
    }

    #[test]
    fn distance_and_bearing_of_a_facing_marker() {
        let k = Intrinsics {
            fx: 604.0,
            fy: 604.0,
            cx: 320.0,
            cy: 240.0,
        };
        let rb = range_bearing(&facing(1.5, 320.0, 240.0, &k), &k, 0.096);
        assert!((rb.distance_m - 1.5).abs() < 1e-9 && rb.bearing_deg.abs() < 1e-9);
        assert_eq!(rb.tilt_deg, Some(0.0));
        // 10 degrees to the right and 5 up, at depth 2 m.
        let (u, v) = (
            320.0 + 604.0 * 10f64.to_radians().tan(),
            240.0 - 604.0 * 0.1,
        );
        let rb = range_bearing(&facing(2.0, u, v, &k), &k, 0.096);
        assert!((rb.bearing_deg - 10.0).abs() < 1e-9);
        assert!(rb.elevation_deg > 5.0 && rb.elevation_deg < 6.0);
        let x = 2.0 * 10f64.to_radians().tan();
        let expected = (2.0f64.powi(2) + x * x + 0.2f64.powi(2)).sqrt();
        assert!((rb.distance_m - expected).abs() < 1e-9);
    }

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
