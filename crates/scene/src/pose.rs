//! Where a target is, seen from the camera.
//!
//! A [`MarkerPose`] places a target's anchor point (the marker's centre (4, 4)) by range and
//! angles, and orients its plane relative to the line of sight. This is the evaluation set's
//! convention (its `pose` fields reproduce its truth through [`MarkerPose::rotation`]):
//!
//! * translation `t = d * (cos(el) sin(b), -sin(el), cos(el) cos(b))` in the camera frame
//!   (x right, y down, z forward), so `bearing = atan2(X, Z)` (positive right) and
//!   `elevation = asin(-Y / d)` (positive up);
//! * rotation `R = Ry(b) Rx(el) * Ry(yaw) Rx(pitch) Rz(roll)`: the first factor turns the
//!   camera's axes onto the line of sight, so yaw = pitch = 0 means the target faces the
//!   camera squarely wherever it is in the image; roll turns it in its own plane.
//!   The target's own axes are x right and y down along its print, z into the print (away
//!   from the camera when facing it).
//!
//! With `Rx(a) = [[1,0,0],[0,cos a,-sin a],[0,sin a,cos a]]`, `Ry(a) = [[cos a,0,sin a],
//! [0,1,0],[-sin a,0,cos a]]`, `Rz(a) = [[cos a,-sin a,0],[sin a,cos a,0],[0,0,1]]`: a positive
//! yaw brings the target's right edge nearer the camera; a positive pitch brings its top edge
//! nearer; a positive roll turns the print clockwise in the image.
//!
//! The tilt is the angle between the target's normal and the line of sight:
//! `cos(tilt) = cos(yaw) cos(pitch)`.

use super::math::{self, Mat3};

/// Position (range, bearing, elevation of the anchor) and orientation (yaw, pitch, roll
/// relative to the line of sight) of a target. Angles in degrees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerPose {
    /// Camera centre to the target's anchor (the marker's centre), metres.
    pub distance_m: f64,
    /// Horizontal angle of the anchor, `atan2(X, Z)`, positive to the right.
    pub bearing_deg: f64,
    /// Vertical angle of the anchor, `asin(-Y / distance)`, positive up.
    pub elevation_deg: f64,
    /// Turn of the plane about the target's vertical axis; 0 = facing the camera.
    pub yaw_deg: f64,
    /// Turn of the plane about the target's horizontal axis; 0 = facing the camera.
    pub pitch_deg: f64,
    /// Turn of the print in its own plane (clockwise in the image when positive).
    pub roll_deg: f64,
}

impl Default for MarkerPose {
    /// One metre straight ahead, facing the camera.
    fn default() -> Self {
        Self::facing(1.0)
    }
}

impl MarkerPose {
    /// On the optical axis at `distance_m`, facing the camera.
    pub fn facing(distance_m: f64) -> Self {
        Self::at(distance_m, 0.0, 0.0)
    }

    /// At `distance_m`, `bearing_deg` (positive right), `elevation_deg` (positive up), facing
    /// the camera.
    pub fn at(distance_m: f64, bearing_deg: f64, elevation_deg: f64) -> Self {
        Self {
            distance_m,
            bearing_deg,
            elevation_deg,
            yaw_deg: 0.0,
            pitch_deg: 0.0,
            roll_deg: 0.0,
        }
    }

    /// At `distance_m`, facing the camera, with its anchor on the ray of `camera`'s pixel
    /// (`u`, `v`): from the bearing and elevation convention above, `u = cx + fx tan(b)` and
    /// `v = cy - fy tan(el) / cos(b)`.
    ///
    /// ```
    /// use follower_scene::{Camera, MarkerPose};
    /// let cam = Camera::default();
    /// let pose = MarkerPose::at_pixel(&cam, 1.5, 500.0, 100.0);
    /// let p = cam.project(pose.translation()).unwrap();
    /// assert!((p[0] - 500.0).abs() < 1e-9 && (p[1] - 100.0).abs() < 1e-9);
    /// ```
    pub fn at_pixel(camera: &super::Camera, distance_m: f64, u: f64, v: f64) -> Self {
        let b = ((u - camera.cx) / camera.fx).atan();
        let el = (-(v - camera.cy) * b.cos() / camera.fy).atan();
        Self::at(distance_m, b.to_degrees(), el.to_degrees())
    }

    /// The pose whose anchor is at the camera-frame point `t_m`, with the given orientation.
    pub fn from_translation(t_m: [f64; 3], yaw_deg: f64, pitch_deg: f64, roll_deg: f64) -> Self {
        let d = math::norm(t_m);
        let (bearing_deg, elevation_deg) = if d > 0.0 {
            (
                t_m[0].atan2(t_m[2]).to_degrees(),
                (-t_m[1] / d).clamp(-1.0, 1.0).asin().to_degrees(),
            )
        } else {
            (0.0, 0.0)
        };
        Self {
            distance_m: d,
            bearing_deg,
            elevation_deg,
            yaw_deg,
            pitch_deg,
            roll_deg,
        }
    }

    /// The same pose with `yaw_deg` set.
    pub fn yaw(mut self, yaw_deg: f64) -> Self {
        self.yaw_deg = yaw_deg;
        self
    }

    /// The same pose with `pitch_deg` set.
    pub fn pitch(mut self, pitch_deg: f64) -> Self {
        self.pitch_deg = pitch_deg;
        self
    }

    /// The same pose with `roll_deg` set.
    pub fn roll(mut self, roll_deg: f64) -> Self {
        self.roll_deg = roll_deg;
        self
    }

    /// The anchor in the camera frame, metres.
    pub fn translation(&self) -> [f64; 3] {
        let (sb, cb) = self.bearing_deg.to_radians().sin_cos();
        let (se, ce) = self.elevation_deg.to_radians().sin_cos();
        let d = self.distance_m;
        [d * ce * sb, -d * se, d * ce * cb]
    }

    /// The rotation from the target's axes (x right, y down along the print, z into it) to
    /// the camera frame: `Ry(bearing) Rx(elevation) Ry(yaw) Rx(pitch) Rz(roll)`.
    pub fn rotation(&self) -> Mat3 {
        let los = math::mul(
            &math::rot_y(self.bearing_deg.to_radians()),
            &math::rot_x(self.elevation_deg.to_radians()),
        );
        let own = math::mul(
            &math::mul(
                &math::rot_y(self.yaw_deg.to_radians()),
                &math::rot_x(self.pitch_deg.to_radians()),
            ),
            &math::rot_z(self.roll_deg.to_radians()),
        );
        math::mul(&los, &own)
    }

    /// Angle between the target's normal and the line of sight, degrees (0 = facing the
    /// camera, 90 = edge on): `acos(cos(yaw) cos(pitch))`.
    pub fn tilt_deg(&self) -> f64 {
        let c = self.yaw_deg.to_radians().cos() * self.pitch_deg.to_radians().cos();
        c.abs().clamp(0.0, 1.0).acos().to_degrees()
    }

    /// Linear interpolation between `self` (`s = 0`) and `other` (`s = 1`), field by field.
    pub fn lerp(&self, other: &MarkerPose, s: f64) -> MarkerPose {
        let l = |a: f64, b: f64| a + (b - a) * s;
        MarkerPose {
            distance_m: l(self.distance_m, other.distance_m),
            bearing_deg: l(self.bearing_deg, other.bearing_deg),
            elevation_deg: l(self.elevation_deg, other.elevation_deg),
            yaw_deg: l(self.yaw_deg, other.yaw_deg),
            pitch_deg: l(self.pitch_deg, other.pitch_deg),
            roll_deg: l(self.roll_deg, other.roll_deg),
        }
    }

    /// Checks that every field is finite and the distance positive.
    pub fn validate(&self) -> Result<(), super::SceneError> {
        if !(self.distance_m.is_finite() && self.distance_m > 0.0) {
            return Err(super::SceneError::new(
                "pose.distance_m",
                format!("must be positive, got {}", self.distance_m),
            ));
        }
        super::SceneError::require_finite(&[
            ("pose.bearing_deg", self.bearing_deg),
            ("pose.elevation_deg", self.elevation_deg),
            ("pose.yaw_deg", self.yaw_deg),
            ("pose.pitch_deg", self.pitch_deg),
            ("pose.roll_deg", self.roll_deg),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn translation_roundtrip_and_signs() {
        let p = MarkerPose::at(2.0, 10.0, 5.0);
        let t = p.translation();
        assert!(t[0] > 0.0 && t[1] < 0.0 && t[2] > 0.0);
        assert!(close(math::norm(t), 2.0, 1e-12));
        let q = MarkerPose::from_translation(t, 0.0, 0.0, 0.0);
        assert!(close(q.bearing_deg, 10.0, 1e-9) && close(q.elevation_deg, 5.0, 1e-9));
        assert!(close(t[0].atan2(t[2]).to_degrees(), 10.0, 1e-9));
    }

    #[test]
    fn facing_pose_normal_is_the_line_of_sight() {
        let p = MarkerPose::at(1.5, 20.0, -12.0);
        let r = p.rotation();
        let n = [r[0][2], r[1][2], r[2][2]];
        let t = p.translation();
        let d = math::norm(t);
        for i in 0..3 {
            assert!(close(n[i], t[i] / d, 1e-12));
        }
        assert!(close(p.tilt_deg(), 0.0, 1e-9));
    }

    #[test]
    fn tilt_from_yaw_and_pitch() {
        assert!(close(
            MarkerPose::facing(1.0).yaw(40.0).tilt_deg(),
            40.0,
            1e-9
        ));
        assert!(close(
            MarkerPose::facing(1.0).pitch(-30.0).tilt_deg(),
            30.0,
            1e-9
        ));
        let p = MarkerPose::facing(1.0).yaw(30.0).pitch(40.0).roll(70.0);
        let expect = (30f64.to_radians().cos() * 40f64.to_radians().cos())
            .acos()
            .to_degrees();
        assert!(close(p.tilt_deg(), expect, 1e-9));
        // The normal really makes that angle with the line of sight.
        let r = p.rotation();
        assert!(close(r[2][2].acos().to_degrees(), expect, 1e-9));
    }

    #[test]
    fn positive_yaw_brings_the_right_edge_nearer() {
        let r = MarkerPose::facing(1.0).yaw(30.0).rotation();
        // The target's +x axis in the camera frame has a negative z component.
        assert!(r[2][0] < 0.0);
        let r = MarkerPose::facing(1.0).pitch(30.0).rotation();
        // Its -y axis (up along the print) points towards the camera.
        assert!(-r[2][1] < 0.0);
    }
}
