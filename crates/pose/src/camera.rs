//! The camera model: pinhole intrinsics and an optional two-term radial distortion.
//!
//! Pixel coordinates follow the detector's convention (pixel centres at integer coordinates,
//! x right, y down). A pixel `(u, v)` relates to the *normalized* image point `(x, y)` (the
//! ray `(x, y, 1)` in camera coordinates: x right, y down, z forward) by the Brown–Conrady
//! radial model that OpenCV and ROS use with their first two coefficients:
//!
//! ```text
//! r² = x² + y²,   s = 1 + k1 r² + k2 r⁴,   u = fx s x + cx,   v = fy s y + cy
//! ```
//!
//! Only the few points a pose needs are undistorted ([`CameraModel::normalize`]); the image
//! itself never is.
//!
//! ```
//! use follower_detector::Intrinsics;
//! use follower_pose::CameraModel;
//! let k = Intrinsics { fx: 600.0, fy: 600.0, cx: 320.0, cy: 240.0 };
//! let cam = CameraModel::new(k, -0.2, 0.05);
//! let px = cam.pixel([0.3, -0.2]);
//! let back = cam.normalize(px);
//! assert!((back[0] - 0.3).abs() < 1e-12 && (back[1] + 0.2).abs() < 1e-12);
//! // Barrel distortion pulls points towards the centre.
//! assert!(px[0] < 320.0 + 600.0 * 0.3);
//! ```

use follower_detector::Intrinsics;

use crate::error::ConfigIssue;

/// Pinhole intrinsics plus radial distortion coefficients `k1`, `k2` (both 0: no distortion).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraModel {
    /// Focal lengths and principal point, pixels.
    pub intrinsics: Intrinsics,
    /// Second-order radial coefficient (negative: barrel, as most wide lenses).
    pub k1: f64,
    /// Fourth-order radial coefficient.
    pub k2: f64,
}

impl CameraModel {
    /// A camera with distortion.
    pub fn new(intrinsics: Intrinsics, k1: f64, k2: f64) -> Self {
        Self { intrinsics, k1, k2 }
    }

    /// A distortion-free pinhole camera.
    pub fn pinhole(intrinsics: Intrinsics) -> Self {
        Self::new(intrinsics, 0.0, 0.0)
    }

    /// True when both distortion coefficients are zero.
    pub fn is_pinhole(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0
    }

    /// Geometric mean of the focal lengths, pixels: the scale that turns a normalized
    /// residual into pixels.
    pub fn focal(&self) -> f64 {
        (self.intrinsics.fx * self.intrinsics.fy).sqrt()
    }

    /// Checks every value, and that the distortion maps the whole `width` x `height` frame
    /// one-to-one (a radial factor whose radius stops growing inside the frame has no inverse
    /// there: a sign of a wrong or mistyped coefficient).
    pub fn validate(&self, width: usize, height: usize) -> Result<(), ConfigIssue> {
        let k = &self.intrinsics;
        for (key, v) in [
            ("camera.fx", k.fx),
            ("camera.fy", k.fy),
            ("camera.cx", k.cx),
            ("camera.cy", k.cy),
            ("camera.k1", self.k1),
            ("camera.k2", self.k2),
        ] {
            if !v.is_finite() {
                return Err(ConfigIssue::new(
                    key,
                    format!("must be a finite number, got {v}"),
                ));
            }
        }
        for (key, v) in [("camera.fx", k.fx), ("camera.fy", k.fy)] {
            if v <= 0.0 {
                return Err(ConfigIssue::new(key, format!("must be positive, got {v}")));
            }
        }
        // Largest undistorted radius the frame's corners need.
        let (w, h) = (width as f64, height as f64);
        let corners = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]];
        let rd_max = corners
            .iter()
            .map(|c| ((c[0] - k.cx) / k.fx).hypot((c[1] - k.cy) / k.fy))
            .fold(0.0, f64::max);
        // The distorted radius rd(r) = r (1 + k1 r² + k2 r⁴) must keep growing up to the
        // radius that reaches the corners.
        let steps = 256;
        let mut prev = 0.0;
        for i in 1..=steps {
            let r = 2.0 * rd_max * i as f64 / steps as f64;
            let rd = self.radial(r * r) * r;
            if rd <= prev {
                return Err(ConfigIssue::new(
                    if self.k2 != 0.0 {
                        "camera.k2"
                    } else {
                        "camera.k1"
                    },
                    format!(
                        "distortion k1 = {}, k2 = {} folds the image back at radius {:.3} \
                         (normalized), inside the {width}x{height} frame: check the signs \
                         and the calibration",
                        self.k1, self.k2, prev
                    ),
                ));
            }
            if rd >= rd_max {
                return Ok(());
            }
            prev = rd;
        }
        Err(ConfigIssue::new(
            "camera.k1",
            format!(
                "distortion k1 = {}, k2 = {} compresses the frame's corners beyond twice \
                 their radius",
                self.k1, self.k2
            ),
        ))
    }

    /// The radial factor `1 + k1 r² + k2 r⁴` at `r2 = r²`.
    #[inline]
    fn radial(&self, r2: f64) -> f64 {
        1.0 + r2 * (self.k1 + r2 * self.k2)
    }

    /// The pixel where the ray through the normalized point `p` lands.
    pub fn pixel(&self, p: [f64; 2]) -> [f64; 2] {
        let s = self.radial(p[0] * p[0] + p[1] * p[1]);
        let k = &self.intrinsics;
        [k.fx * s * p[0] + k.cx, k.fy * s * p[1] + k.cy]
    }

    /// The normalized, undistorted image point of pixel `px`: Newton's method on the radius
    /// (exact to rounding after a few steps on any lens that [`CameraModel::validate`] accepts).
    pub fn normalize(&self, px: [f64; 2]) -> [f64; 2] {
        let k = &self.intrinsics;
        let d = [(px[0] - k.cx) / k.fx, (px[1] - k.cy) / k.fy];
        if self.is_pinhole() {
            return d;
        }
        let rd = d[0].hypot(d[1]);
        if rd == 0.0 {
            return d;
        }
        let mut r = rd;
        for _ in 0..12 {
            let r2 = r * r;
            let f = r * self.radial(r2) - rd;
            let df = 1.0 + r2 * (3.0 * self.k1 + 5.0 * self.k2 * r2);
            if df <= 0.0 {
                break;
            }
            let step = f / df;
            r -= step;
            if step.abs() < 1e-15 * rd.max(1.0) {
                break;
            }
        }
        let s = r / rd;
        [d[0] * s, d[1] * s]
    }

    /// How much the distortion magnifies a small shape at the normalized point `p`: the
    /// geometric mean of the radial (`d(r s)/dr`) and tangential (`s`) stretch, 1 without
    /// distortion.
    pub fn local_scale(&self, p: [f64; 2]) -> f64 {
        let r2 = p[0] * p[0] + p[1] * p[1];
        let s = self.radial(r2);
        let ds = 1.0 + r2 * (3.0 * self.k1 + 5.0 * self.k2 * r2);
        (s * ds).abs().sqrt()
    }

    /// Pixel `px` as an ideal pinhole camera with the same intrinsics would have seen it.
    pub fn undistort_px(&self, px: [f64; 2]) -> [f64; 2] {
        let n = self.normalize(px);
        let k = &self.intrinsics;
        [k.fx * n[0] + k.cx, k.fy * n[1] + k.cy]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn k() -> Intrinsics {
        Intrinsics {
            fx: 604.0,
            fy: 600.0,
            cx: 320.0,
            cy: 240.0,
        }
    }

    #[test]
    fn pinhole_is_the_plain_division() {
        let cam = CameraModel::pinhole(k());
        assert_eq!(cam.normalize([924.0, 840.0]), [1.0, 1.0]);
        assert_eq!(cam.pixel([1.0, 1.0]), [924.0, 840.0]);
        assert!(cam.validate(640, 480).is_ok());
    }

    #[test]
    fn known_radial_value() {
        // r² = 0.25 -> s = 1 - 0.2 * 0.25 + 0.04 * 0.0625 = 0.9525.
        let cam = CameraModel::new(k(), -0.2, 0.04);
        let px = cam.pixel([0.3, 0.4]);
        assert!((px[0] - (604.0 * 0.9525 * 0.3 + 320.0)).abs() < 1e-9);
        assert!((px[1] - (600.0 * 0.9525 * 0.4 + 240.0)).abs() < 1e-9);
    }

    #[test]
    fn folding_distortion_is_refused_with_its_key() {
        // rd = r (1 - 0.9 r²) peaks at r = 0.61, inside a 640x480 frame at f = 300.
        let mut i = k();
        i.fx = 300.0;
        i.fy = 300.0;
        let e = CameraModel::new(i, -0.9, 0.0)
            .validate(640, 480)
            .unwrap_err();
        assert_eq!(e.key, "camera.k1");
        let e = CameraModel::new(k(), 0.0, f64::NAN)
            .validate(640, 480)
            .unwrap_err();
        assert_eq!(e.key, "camera.k2");
        let mut bad = k();
        bad.fy = -1.0;
        assert_eq!(
            CameraModel::pinhole(bad)
                .validate(640, 480)
                .unwrap_err()
                .key,
            "camera.fy"
        );
        // A typical wide-angle webcam is fine.
        assert!(CameraModel::new(k(), -0.3, 0.1).validate(640, 480).is_ok());
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]
        #[test]
        fn normalize_inverts_pixel(x in -0.6f64..0.6, y in -0.45f64..0.45, k1 in -0.35f64..0.2, k2 in -0.05f64..0.15) {
            let cam = CameraModel::new(k(), k1, k2);
            prop_assume!(cam.validate(640, 480).is_ok());
            let back = cam.normalize(cam.pixel([x, y]));
            prop_assert!((back[0] - x).abs() < 1e-10 && (back[1] - y).abs() < 1e-10, "{back:?}");
        }
    }
}
