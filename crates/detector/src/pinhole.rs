//! Distance and bearing from a detection through a pinhole camera.
//!
//! With four circles the fitted homography fixes the marker plane's pose: distance, bearing
//! and tilt come from it (the planar pose of a homography with known intrinsics). With two or
//! three circles the thesis' simple model serves, improved by taking every seen circle:
//! distance from the circles' apparent size (their major axes, which tilt does not shorten),
//! bearing from the marker centre's column. Camera calibration, lens distortion and the
//! two-fold ambiguity of a planar target belong to the pose issue that builds on this.

use crate::detection::{Detection, Fit};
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
    /// Tilt of the marker plane from facing the camera (the angle between its normal and the
    /// line of sight), degrees, from the homography (`None` with fewer than four circles).
    pub tilt_deg: Option<f64>,
}

/// Estimates distance and bearing of `det` for a marker of side `marker_size_m`.
pub fn range_bearing(det: &Detection, k: &Intrinsics, marker_size_m: f64) -> RangeBearing {
    if det.fit == Fit::FourCircles {
        if let Some(rb) = from_homography(det, k, marker_size_m) {
            return rb;
        }
    }
    from_sizes(det, k, marker_size_m)
}

/// The planar pose of the marker from its homography `H` (marker units to pixels): with
/// `M = K^-1 H`, the columns are `lambda * (s r1, s r2, t)` for the unit `s` in metres, the
/// rotation's first two columns `r1`, `r2` and the translation `t`. The marker centre in
/// camera coordinates is `M (4, 4, 1) / lambda`.
fn from_homography(det: &Detection, k: &Intrinsics, marker_size_m: f64) -> Option<RangeBearing> {
    let unit_m = marker_size_m / MARKER_SIDE_UNITS;
    let h = &det.homography;
    // K^-1 applied to each column of H.
    let col = |c: usize| {
        let (x, y, w) = (h[0][c], h[1][c], h[2][c]);
        [(x - k.cx * w) / k.fx, (y - k.cy * w) / k.fy, w]
    };
    let (m1, m2, m3) = (col(0), col(1), col(2));
    let len = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut lambda = 0.5 * (len(m1) + len(m2)) / unit_m;
    if !(lambda.is_finite() && lambda > 0.0) {
        return None;
    }
    if m3[2] < 0.0 {
        lambda = -lambda; // the marker is in front of the camera
    }
    let c = [
        (4.0 * m1[0] + 4.0 * m2[0] + m3[0]) / lambda,
        (4.0 * m1[1] + 4.0 * m2[1] + m3[1]) / lambda,
        (4.0 * m1[2] + 4.0 * m2[2] + m3[2]) / lambda,
    ];
    let distance_m = len(c);
    // The plane's normal r1 x r2, against the line of sight to the centre.
    let n = [
        m1[1] * m2[2] - m1[2] * m2[1],
        m1[2] * m2[0] - m1[0] * m2[2],
        m1[0] * m2[1] - m1[1] * m2[0],
    ];
    let cos_tilt = ((n[0] * c[0] + n[1] * c[1] + n[2] * c[2]) / (len(n) * distance_m)).abs();
    if !(distance_m.is_finite() && distance_m > 0.0 && cos_tilt.is_finite()) {
        return None;
    }
    Some(RangeBearing {
        distance_m,
        bearing_deg: c[0].atan2(c[2]).to_degrees(),
        elevation_deg: (-c[1]).atan2(c[0].hypot(c[2])).to_degrees(),
        tilt_deg: Some(cos_tilt.min(1.0).acos().to_degrees()),
    })
}

/// Distance from the circles' apparent sizes, bearing from the centre's column.
fn from_sizes(det: &Detection, k: &Intrinsics, marker_size_m: f64) -> RangeBearing {
    let unit_m = marker_size_m / MARKER_SIDE_UNITS;
    let [u, v] = det.center_px;
    let (xn, yn) = ((u - k.cx) / k.fx, (v - k.cy) / k.fy);
    // Depth from the seen circles' major axes (unshortened by tilt): each circle gives
    // z = f d / major; weighting them by their size, that is f (sum d) / (sum major).
    let f = (k.fx * k.fy).sqrt();
    let (mut d_sum, mut major_sum) = (0.0, 0.0);
    for c in det.seen().filter(|c| c.major_px > 0.0) {
        d_sum += c.role.diameter() * unit_m;
        major_sum += c.major_px;
    }
    let z = if major_sum > 0.0 {
        f * d_sum / major_sum
    } else {
        f64::NAN
    };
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
    use crate::detection::CircleObservation;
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
    fn planar_pose_from_the_homography_of_a_known_pose() {
        let k = Intrinsics {
            fx: 600.0,
            fy: 610.0,
            cx: 330.0,
            cy: 235.0,
        };
        let s = 0.2 / 8.0; // a 0.2 m print
                           // The marker yawed 40 degrees about its vertical axis, its centre at (0.3, -0.1, 1.8).
        let (sy, cy) = 40f64.to_radians().sin_cos();
        let r1 = [cy, 0.0, -sy];
        let r2 = [0.0, 1.0, 0.0];
        let centre = [0.3, -0.1, 1.8];
        // t is the image of marker point (0, 0): centre - 4 s (r1 + r2).
        let t: Vec<f64> = (0..3)
            .map(|i| centre[i] - 4.0 * s * (r1[i] + r2[i]))
            .collect();
        let cols = [
            [s * r1[0], s * r1[1], s * r1[2]],
            [s * r2[0], s * r2[1], s * r2[2]],
            [t[0], t[1], t[2]],
        ];
        let mut h = [[0.0; 3]; 3];
        for (c, m) in cols.iter().enumerate() {
            h[0][c] = k.fx * m[0] + k.cx * m[2];
            h[1][c] = k.fy * m[1] + k.cy * m[2];
            h[2][c] = m[2];
        }
        let mut det = facing(1.0, 0.0, 0.0, &k);
        det.homography = h;
        let rb = range_bearing(&det, &k, 0.2);
        let d = (0.3f64 * 0.3 + 0.01 + 1.8 * 1.8).sqrt();
        assert!((rb.distance_m - d).abs() < 1e-9, "{}", rb.distance_m);
        assert!((rb.bearing_deg - 0.3f64.atan2(1.8).to_degrees()).abs() < 1e-9);
        assert!((rb.elevation_deg - 0.1f64.atan2(0.3f64.hypot(1.8)).to_degrees()).abs() < 1e-9);
        // Tilt: the angle between the normal r1 x r2 = (sin 40, 0, cos 40) and the sight line.
        let n = [sy, 0.0, cy];
        let cos = (n[0] * centre[0] + n[2] * centre[2]) / d;
        assert!((rb.tilt_deg.unwrap_or(f64::NAN) - cos.acos().to_degrees()).abs() < 1e-9);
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
