//! The pinhole camera that looks at the scene.
//!
//! Camera frame: x right, y down, z forward (along the optical axis), metres. Pixel
//! convention: OpenCV, the centre of the top-left pixel is (0, 0), so pixel `(i, j)` covers
//! `[i - 0.5, i + 0.5] x [j - 0.5, j + 0.5]`. No lens distortion.

use follower_core::Intrinsics;

use super::math::Mat3;

/// Pinhole intrinsics plus the image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Image width in pixels.
    pub width: usize,
    /// Image height in pixels.
    pub height: usize,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl Default for Camera {
    /// The evaluation's camera: 640 x 480, fx = fy = 604, cx = 320, cy = 240.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 604.0,
            fy: 604.0,
            cx: 320.0,
            cy: 240.0,
        }
    }
}

impl Camera {
    /// A `width` x `height` camera with focal length `f` and the principal point at
    /// (`width / 2`, `height / 2`), as in the evaluation's camera.
    pub fn new(width: usize, height: usize, f: f64) -> Self {
        Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
        }
    }

    /// The intrinsics as `follower-core` spells them (the type the detector and the pose use).
    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }

    /// The intrinsic matrix K.
    pub fn matrix(&self) -> Mat3 {
        [
            [self.fx, 0.0, self.cx],
            [0.0, self.fy, self.cy],
            [0.0, 0.0, 1.0],
        ]
    }

    /// Pixel position of the camera-frame point `p`, or `None` if it is not in front of the
    /// camera (`z <= 0`).
    pub fn project(&self, p: [f64; 3]) -> Option<[f64; 2]> {
        (p[2] > 0.0).then(|| {
            [
                self.cx + self.fx * p[0] / p[2],
                self.cy + self.fy * p[1] / p[2],
            ]
        })
    }

    /// The viewing ray through pixel position `px`, as a camera-frame direction with `z = 1`.
    pub fn ray(&self, px: [f64; 2]) -> [f64; 3] {
        [
            (px[0] - self.cx) / self.fx,
            (px[1] - self.cy) / self.fy,
            1.0,
        ]
    }

    /// Whether the pixel position `px` lies on the image (within the pixels' area,
    /// `[-0.5, width - 0.5] x [-0.5, height - 0.5]`).
    pub fn contains(&self, px: [f64; 2]) -> bool {
        px[0] >= -0.5
            && px[1] >= -0.5
            && px[0] <= self.width as f64 - 0.5
            && px[1] <= self.height as f64 - 0.5
    }

    /// Checks that the size is non-zero and at most 16384 x 16384, the focal lengths positive
    /// and every value finite.
    pub fn validate(&self) -> Result<(), super::SceneError> {
        if self.width == 0 || self.height == 0 || self.width > 16384 || self.height > 16384 {
            return Err(super::SceneError::new(
                "camera.size",
                format!(
                    "must be 1..=16384 on each side, got {}x{}",
                    self.width, self.height
                ),
            ));
        }
        for (key, v) in [("camera.fx", self.fx), ("camera.fy", self.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(super::SceneError::new(
                    key,
                    format!("must be positive, got {v}"),
                ));
            }
        }
        super::SceneError::require_finite(&[("camera.cx", self.cx), ("camera.cy", self.cy)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_the_evaluation_camera() {
        let c = Camera::default();
        assert_eq!(
            (c.width, c.height, c.fx, c.fy, c.cx, c.cy),
            (640, 480, 604.0, 604.0, 320.0, 240.0)
        );
        assert_eq!(Camera::new(640, 480, 604.0), c);
        assert!(c.validate().is_ok());
    }

    #[test]
    fn project_and_ray_are_inverse() {
        let c = Camera::default();
        let p = c.project([0.1, -0.2, 2.0]).unwrap_or([0.0; 2]);
        assert!((p[0] - (320.0 + 604.0 * 0.05)).abs() < 1e-12);
        assert!((p[1] - (240.0 - 604.0 * 0.1)).abs() < 1e-12);
        let r = c.ray(p);
        assert!((r[0] - 0.05).abs() < 1e-12 && (r[1] + 0.1).abs() < 1e-12);
        assert!(c.project([0.0, 0.0, -1.0]).is_none());
    }
}
