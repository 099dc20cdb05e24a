//! World geometry of the closed-loop simulation: where the robot, its camera and the marker
//! are on the floor, and the [`MarkerPose`] of the marker as the robot's camera sees it.
//!
//! World frame: `x`, `y` on the floor (metres), `z` up; headings are measured from `+x`
//! towards `+y` (counter-clockwise seen from above), in radians. The robot's camera sits on
//! the robot's centre line, `forward_m` ahead of the wheel axle's midpoint (the point the
//! robot's [`Pose2`] gives), `height_m` above the floor, looking straight ahead and level.
//!
//! The marker is a vertical print whose centre is `height_m` above the floor; its printed
//! face looks along `facing_rad` (the outward normal of the print, horizontal). Camera frame
//! and target axes are [`follower_scene::pose`]'s: camera x right, y down, z forward; target x
//! right and y down along the print, z into the print.

use follower_scene::math::{self, Mat3};
use follower_scene::MarkerPose;

/// A position and heading on the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    /// Position along the world x axis, metres.
    pub x: f64,
    /// Position along the world y axis, metres.
    pub y: f64,
    /// Heading, radians, counter-clockwise from `+x`.
    pub heading_rad: f64,
}

impl Pose2 {
    /// At (`x`, `y`), heading `heading_rad`.
    pub fn new(x: f64, y: f64, heading_rad: f64) -> Self {
        Self { x, y, heading_rad }
    }

    /// The unit vector of the heading.
    pub fn forward(&self) -> [f64; 2] {
        let (s, c) = self.heading_rad.sin_cos();
        [c, s]
    }

    /// The point `distance_m` ahead along the heading.
    pub fn ahead(&self, distance_m: f64) -> [f64; 2] {
        let f = self.forward();
        [self.x + f[0] * distance_m, self.y + f[1] * distance_m]
    }
}

/// Where the camera is mounted on the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraMount {
    /// Ahead of the axle's midpoint, metres.
    pub forward_m: f64,
    /// Above the floor, metres.
    pub height_m: f64,
}

impl Default for CameraMount {
    /// 8 cm ahead of the axle, 25 cm above the floor.
    fn default() -> Self {
        Self {
            forward_m: 0.08,
            height_m: 0.25,
        }
    }
}

/// Where the marker is and which way its print faces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarkerPlacement {
    /// Position of the print's centre on the floor plan, metres.
    pub position: [f64; 2],
    /// Height of the print's centre above the floor, metres.
    pub height_m: f64,
    /// Direction the printed face looks towards (its outward normal), radians.
    pub facing_rad: f64,
}

/// The camera centre in world coordinates (x, y, z), for a robot at `robot`.
pub fn camera_position(robot: &Pose2, mount: &CameraMount) -> [f64; 3] {
    let p = robot.ahead(mount.forward_m);
    [p[0], p[1], mount.height_m]
}

/// World vector `v` in the camera frame (x right, y down, z forward) of a camera looking
/// along `heading_rad`.
fn to_camera(heading_rad: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = heading_rad.sin_cos();
    // Forward (c, s, 0), right (s, -c, 0), down (0, 0, -1).
    [v[0] * s - v[1] * c, -v[2], v[0] * c + v[1] * s]
}

/// The marker's pose relative to the robot's camera (pose.rs's convention), or `None` when
/// its centre is not in front of the camera (it cannot be rendered then).
pub fn marker_pose(
    robot: &Pose2,
    mount: &CameraMount,
    marker: &MarkerPlacement,
) -> Option<MarkerPose> {
    let cam = camera_position(robot, mount);
    let d = [
        marker.position[0] - cam[0],
        marker.position[1] - cam[1],
        marker.height_m - cam[2],
    ];
    let t = to_camera(robot.heading_rad, d);
    if !(t[2] > 1e-3 && t.iter().all(|v| v.is_finite())) {
        return None;
    }
    // The print's axes in the world: z into the print (against its outward normal), y down,
    // x = y cross z.
    let (s, c) = marker.facing_rad.sin_cos();
    let z_w = [-c, -s, 0.0];
    let y_w = [0.0, 0.0, -1.0];
    let x_w = [
        y_w[1] * z_w[2] - y_w[2] * z_w[1],
        y_w[2] * z_w[0] - y_w[0] * z_w[2],
        y_w[0] * z_w[1] - y_w[1] * z_w[0],
    ];
    let (x_c, y_c, z_c) = (
        to_camera(robot.heading_rad, x_w),
        to_camera(robot.heading_rad, y_w),
        to_camera(robot.heading_rad, z_w),
    );
    let r_cam: Mat3 = [
        [x_c[0], y_c[0], z_c[0]],
        [x_c[1], y_c[1], z_c[1]],
        [x_c[2], y_c[2], z_c[2]],
    ];
    let base = MarkerPose::from_translation(t, 0.0, 0.0, 0.0);
    // rotation = Ry(b) Rx(el) * own, own = Ry(yaw) Rx(pitch) Rz(roll).
    let los = math::mul(
        &math::rot_y(base.bearing_deg.to_radians()),
        &math::rot_x(base.elevation_deg.to_radians()),
    );
    let own = math::mul(&math::transpose(&los), &r_cam);
    let (yaw, pitch, roll) = yaw_pitch_roll(&own);
    Some(MarkerPose::from_translation(
        t,
        yaw.to_degrees(),
        pitch.to_degrees(),
        roll.to_degrees(),
    ))
}

/// The angles of `m = Ry(yaw) Rx(pitch) Rz(roll)`, radians.
fn yaw_pitch_roll(m: &Mat3) -> (f64, f64, f64) {
    let pitch = (-m[1][2]).clamp(-1.0, 1.0).asin();
    let yaw = m[0][2].atan2(m[2][2]);
    let roll = m[1][0].atan2(m[1][1]);
    (yaw, pitch, roll)
}

/// Distance from the camera centre to the marker's centre, metres (3-D).
pub fn camera_distance(robot: &Pose2, mount: &CameraMount, marker: &MarkerPlacement) -> f64 {
    let cam = camera_position(robot, mount);
    math::norm([
        marker.position[0] - cam[0],
        marker.position[1] - cam[1],
        marker.height_m - cam[2],
    ])
}

/// Wraps an angle into `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f64::consts::PI {
        w - tau
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn robot_at_origin() -> (Pose2, CameraMount) {
        (
            Pose2::new(0.0, 0.0, 0.0),
            CameraMount {
                forward_m: 0.1,
                height_m: 0.3,
            },
        )
    }

    #[test]
    fn marker_straight_ahead_facing_back_faces_the_camera() {
        let (robot, mount) = robot_at_origin();
        let marker = MarkerPlacement {
            position: [1.1, 0.0],
            height_m: 0.3,
            facing_rad: std::f64::consts::PI,
        };
        let p = marker_pose(&robot, &mount, &marker).unwrap();
        assert!(close(p.distance_m, 1.0, 1e-12));
        assert!(close(p.bearing_deg, 0.0, 1e-9) && close(p.elevation_deg, 0.0, 1e-9));
        assert!(close(p.yaw_deg, 0.0, 1e-9) && close(p.pitch_deg, 0.0, 1e-9));
        assert!(close(p.roll_deg, 0.0, 1e-9));
    }

    #[test]
    fn marker_to_the_left_and_above_has_negative_bearing_and_positive_elevation() {
        let (robot, mount) = robot_at_origin();
        let marker = MarkerPlacement {
            position: [1.1, 0.5],
            height_m: 0.5,
            facing_rad: std::f64::consts::PI,
        };
        let p = marker_pose(&robot, &mount, &marker).unwrap();
        assert!(close(
            p.bearing_deg,
            -(0.5f64.atan2(1.0)).to_degrees(),
            1e-9
        ));
        assert!(p.elevation_deg > 0.0);
        assert!(close(
            camera_distance(&robot, &mount, &marker),
            p.distance_m,
            1e-12
        ));
        // Behind the camera: no pose.
        let behind = MarkerPlacement {
            position: [-1.0, 0.0],
            ..marker
        };
        assert!(marker_pose(&robot, &mount, &behind).is_none());
    }

    #[test]
    fn the_pose_reproduces_the_world_orientation() {
        // Any robot heading, any facing: the pose's rotation maps the print's normal onto
        // the world normal seen in the camera frame, and its down axis onto world down.
        for (heading, facing, pos) in [
            (0.3, 2.5, [2.0, 1.5]),
            (-1.2, 1.0, [0.5, -2.0]),
            (2.8, -0.2, [-2.0, 0.7]),
        ] {
            let robot = Pose2::new(0.0, 0.0, heading);
            let mount = CameraMount::default();
            let marker = MarkerPlacement {
                position: pos,
                height_m: 0.9,
                facing_rad: facing,
            };
            let Some(p) = marker_pose(&robot, &mount, &marker) else {
                continue;
            };
            let r = p.rotation();
            let into = to_camera(heading, [-f64::cos(facing), -f64::sin(facing), 0.0]);
            let down = to_camera(heading, [0.0, 0.0, -1.0]);
            for i in 0..3 {
                assert!(close(r[i][2], into[i], 1e-9), "{heading} {facing}");
                assert!(close(r[i][1], down[i], 1e-9), "{heading} {facing}");
            }
            // And the translation is the camera-frame offset.
            let cam = camera_position(&robot, &mount);
            let t = to_camera(heading, [pos[0] - cam[0], pos[1] - cam[1], 0.9 - cam[2]]);
            let tp = p.translation();
            for i in 0..3 {
                assert!(close(tp[i], t[i], 1e-9));
            }
        }
    }

    #[test]
    fn a_turned_print_has_the_yaw_of_its_turn() {
        // Print straight ahead, turned 30 degrees: tilt 30.
        let (robot, mount) = robot_at_origin();
        let marker = MarkerPlacement {
            position: [2.1, 0.0],
            height_m: 0.3,
            facing_rad: std::f64::consts::PI + 30f64.to_radians(),
        };
        let p = marker_pose(&robot, &mount, &marker).unwrap();
        assert!(close(p.tilt_deg(), 30.0, 1e-9));
        assert!(close(p.pitch_deg, 0.0, 1e-9));
    }

    #[test]
    fn wrapping() {
        assert!(close(
            wrap_angle(3.0 * std::f64::consts::PI),
            std::f64::consts::PI,
            1e-12
        ));
        assert!(close(wrap_angle(-0.5), -0.5, 1e-12));
        assert!(close(wrap_angle(7.0), 7.0 - std::f64::consts::TAU, 1e-12));
    }
}
