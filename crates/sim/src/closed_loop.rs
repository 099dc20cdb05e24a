//! The closed-loop world: a scenario's marker walking and a simulated robot driving, seen
//! through the robot's camera. The caller closes the loop: each step it renders the camera
//! view ([`ClosedLoop::render`]), runs its own perception and control on it, and hands the
//! motor duty back ([`ClosedLoop::advance`]), which moves the robot and the marker on by one
//! frame period of simulated time. `follower sim` runs the project's real pipeline this way
//! in-process; the `follower step` test runs it through the lockstep bridge.
//!
//! Rendering: the configured camera (by default 640 x 480, f = 604), a cluttered room
//! rendered once from the scenario's seed and used as a static picture behind the marker (it
//! does not move with the robot's turns: only the marker's geometry is simulated), and
//! [`Effects::typical`] (read and shot noise, vignetting) with a new noise seed every frame.
//! No motion blur. During an occlusion the marker is simply not drawn.

use crate::robot::{Robot, RobotParams};
use crate::scenario::{MarkerWalker, Scenario};
use crate::world::{self, CameraMount, MarkerPlacement, Pose2};
use crate::SimError;
use follower_scene::{Background, Camera, Effects, GrayImage, PlacedTarget, Scene};

/// The largest tilt at which the marker still counts as visible, degrees (the detector's
/// specified range).
pub const MAX_VISIBLE_TILT_DEG: f64 = 60.0;

/// The truth of one simulated instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Truth {
    /// Simulated time, seconds.
    pub t_s: f64,
    /// Camera centre to the marker's centre, metres.
    pub distance_m: f64,
    /// Bearing of the marker's centre from the optical axis, degrees, positive right.
    pub bearing_deg: f64,
    /// Angle between the print's normal and the line of sight, degrees (`None` when the
    /// marker is behind the camera).
    pub tilt_deg: Option<f64>,
    /// The whole marker is in the frame, in front of the camera and turned at most
    /// [`MAX_VISIBLE_TILT_DEG`] (an occlusion aside).
    pub in_view: bool,
    /// An occlusion hides the marker.
    pub occluded: bool,
    /// The robot (axle midpoint and heading).
    pub robot: Pose2,
    /// The robot's forward speed, m/s.
    pub robot_speed_m_s: f64,
    /// The marker.
    pub marker: MarkerPlacement,
}

impl Truth {
    /// Whether the camera sees the marker: in view and not occluded.
    pub fn visible(&self) -> bool {
        self.in_view && !self.occluded
    }
}

/// The simulated world of one scenario run.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    scenario: Scenario,
    camera: Camera,
    mount: CameraMount,
    marker_side_m: f64,
    background: Background,
    robot: Robot,
    walker: MarkerWalker,
    frame: usize,
}

impl ClosedLoop {
    /// The world at the start of `scenario`, with a robot of `params`, seen by `camera`, the
    /// marker's side being `marker_side_m` metres.
    pub fn new(
        scenario: Scenario,
        params: RobotParams,
        camera: Camera,
        marker_side_m: f64,
    ) -> Result<Self, SimError> {
        scenario.validate()?;
        camera.validate()?;
        if !(marker_side_m.is_finite() && marker_side_m > 0.0) {
            return Err(SimError::new(
                "marker_side_m",
                format!("must be above 0, got {marker_side_m}"),
            ));
        }
        let seed = scenario.seed();
        let robot = Robot::new(
            params,
            scenario.robot_start(),
            follower_scene::sub_seed(seed, 1),
        )?;
        let room = Scene::new(camera)
            .with_background(Background::Clutter { density: 1.0 })
            .with_seed(seed)
            .render()
            .image;
        Ok(Self {
            walker: MarkerWalker::new(&scenario),
            mount: scenario.camera_mount(),
            scenario,
            camera,
            marker_side_m,
            background: Background::Image(room),
            robot,
            frame: 0,
        })
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Index of the current frame (0 at the start).
    pub fn frame_index(&self) -> usize {
        self.frame
    }

    /// Whether the scenario's duration has been simulated.
    pub fn done(&self) -> bool {
        self.frame >= self.scenario.frames()
    }

    /// The time step (one frame period), seconds.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.scenario.fps()
    }

    /// Simulated time of the current frame, seconds.
    pub fn t_s(&self) -> f64 {
        self.frame as f64 / self.scenario.fps()
    }

    /// Simulated time of the current frame, whole microseconds (the frame's timestamp).
    pub fn t_us(&self) -> u64 {
        (self.t_s() * 1e6).round() as u64
    }

    fn placement(&self) -> MarkerPlacement {
        let cam = world::camera_position(&self.robot.pose(), &self.mount);
        self.walker.placement([cam[0], cam[1]])
    }

    /// The marker as the camera would draw it now (ignoring occlusions), if in front of it.
    fn placed_marker(&self, marker: &MarkerPlacement) -> Option<PlacedTarget> {
        world::marker_pose(&self.robot.pose(), &self.mount, marker)
            .map(|pose| PlacedTarget::marker(pose, self.marker_side_m))
    }

    /// The truth of the current instant.
    pub fn truth(&self) -> Truth {
        let marker = self.placement();
        let robot = self.robot.pose();
        let placed = self.placed_marker(&marker);
        let geometry = placed.as_ref().and_then(|pt| {
            Scene::new(self.camera)
                .with_target(pt.clone())
                .truth()
                .into_iter()
                .next()
        });
        let cam = world::camera_position(&robot, &self.mount);
        let bearing = {
            let d = [marker.position[0] - cam[0], marker.position[1] - cam[1]];
            // Positive right = clockwise from the heading.
            -world::wrap_angle(d[1].atan2(d[0]) - robot.heading_rad).to_degrees()
        };
        let t_s = self.t_s();
        Truth {
            t_s,
            distance_m: world::camera_distance(&robot, &self.mount, &marker),
            bearing_deg: bearing,
            tilt_deg: geometry.as_ref().map(|g| g.tilt_deg),
            in_view: geometry
                .as_ref()
                .is_some_and(|g| g.all_visible && g.tilt_deg <= MAX_VISIBLE_TILT_DEG),
            occluded: self.scenario.occluded(t_s),
            robot,
            robot_speed_m_s: self.robot.forward_speed(),
            marker,
        }
    }

    /// The scene the camera sees now.
    pub fn scene(&self) -> Scene {
        let mut scene = Scene::new(self.camera)
            .with_background(self.background.clone())
            .with_effects(Effects::typical())
            .with_seed(follower_scene::sub_seed(
                self.scenario.seed(),
                2 + self.frame as u64,
            ));
        if !self.scenario.occluded(self.t_s()) {
            if let Some(pt) = self.placed_marker(&self.placement()) {
                scene = scene.with_target(pt);
            }
        }
        scene
    }

    /// Renders the camera's view now, with the truth of the instant.
    pub fn render(&self) -> (GrayImage, Truth) {
        (self.scene().render().image, self.truth())
    }

    /// Gives the motors `left`/`right` duty (-1..=1) for one frame period, moving the robot
    /// and the marker on to the next frame.
    pub fn advance(&mut self, left: f64, right: f64) {
        let dt = self.dt_s();
        self.robot.step(left, right, dt);
        self.walker.step(dt);
        self.frame += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world(text: &str) -> ClosedLoop {
        let s = Scenario::from_toml(text, "t").unwrap();
        ClosedLoop::new(
            s,
            RobotParams::default(),
            Camera::new(160, 120, 151.0),
            0.096,
        )
        .unwrap()
    }

    #[test]
    fn the_marker_ahead_is_in_view_and_drawn() {
        let w = world(
            "duration_s = 1\n[robot]\ncamera_forward_m = 0.1\n[marker]\nstart = [0.6, 0.0]\nlegs = [{ to = [2, 0], speed_m_s = 0.3 }]\n",
        );
        let (img, truth) = w.render();
        assert_eq!((img.width, img.height), (160, 120));
        assert!(truth.in_view && truth.visible());
        assert!((truth.distance_m - 0.5).abs() < 1e-9 && truth.bearing_deg.abs() < 1e-9);
        assert_eq!(w.scene().targets.len(), 1);
        assert_eq!(w.t_us(), 0);
    }

    #[test]
    fn time_moves_the_marker_and_a_stopped_robot_stays() {
        let mut w = world(
            "duration_s = 1\nfps = 10\n[marker]\nstart = [1.0, 0.0]\nlegs = [{ to = [2, 0], speed_m_s = 0.5 }]\n[[occlusions]]\nstart_s = 0.5\nend_s = 0.7\n",
        );
        for _ in 0..5 {
            w.advance(0.0, 0.0);
        }
        let t = w.truth();
        assert!((t.marker.position[0] - 1.25).abs() < 1e-9);
        assert_eq!(t.robot, Pose2::new(0.0, 0.0, 0.0));
        assert!(t.occluded && !t.visible());
        assert!(w.scene().targets.is_empty());
        assert_eq!(w.t_us(), 500_000);
        for _ in 0..5 {
            w.advance(0.0, 0.0);
        }
        assert!(w.done());
    }

    #[test]
    fn a_marker_to_the_side_is_out_of_view() {
        let w = world("duration_s = 1\n[marker]\nstart = [0.5, 1.0]\nheading_deg = 180\n");
        let t = w.truth();
        assert!(!t.in_view);
        assert!(t.bearing_deg < -45.0);
        let behind = world("duration_s = 1\n[marker]\nstart = [-1.0, 0.0]\n");
        let t = behind.truth();
        assert!(!t.in_view && t.tilt_deg.is_none());
        assert!(behind.scene().targets.is_empty());
    }
}
