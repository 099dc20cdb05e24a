//! The `--dry-run` rig: follower-sim's differential-drive robot in front of a static marker,
//! the marker rendered from the robot's camera each frame with the scene renderer (the
//! cluttered room of `follower sim` behind it, typical camera noise) and seen through the
//! real detector and pose estimator, in simulated time.
//!
//! The robot moves in 1 ms steps between frames (the motors' lag and the kinematics then
//! follow the continuous model to well under a millisecond), and its command latency is
//! `latency_frames` whole frame periods: a command sent at a frame acts that many frames
//! later, as in `follower sim`.

use std::collections::VecDeque;
use std::path::Path;

use anyhow::{anyhow, Result};
use follower_detector::GrayView;
use follower_runtime::pipeline::Perception;
use follower_runtime::Settings;
use follower_scene::{Background, Camera, Effects, PlacedTarget, Scene};
use follower_sim::robot::{Robot, RobotParams};
use follower_sim::scenario::RobotSection;
use follower_sim::world::{self, CameraMount, MarkerPlacement, Pose2};

use super::{DriveRig, Frame, Sighting, SimRobotArgs, Simulated};
use crate::error::CliError;

/// Robot steps per second between frames.
const STEPS_PER_S: f64 = 1000.0;

/// The simulated rig.
pub struct SimRig {
    robot: Robot,
    mount: CameraMount,
    marker: MarkerPlacement,
    marker_side_m: f64,
    camera: Camera,
    background: Background,
    perception: Perception,
    seed: u64,
    frame: u64,
    fps: f64,
    latency_frames: usize,
    pending: VecDeque<[f64; 2]>,
    duty: [f64; 2],
}

/// The `[robot]` table of `path`.
fn robot_section(path: &Path) -> Result<RobotSection, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("--robot {}: {e}", path.display())))?;
    #[derive(serde::Deserialize)]
    struct File {
        #[serde(default)]
        robot: RobotSection,
    }
    toml::from_str::<File>(&text)
        .map(|f| f.robot)
        .map_err(|e| CliError::usage(format!("--robot {}: {e}", path.display())))
}

impl SimRig {
    /// The rig of the command line's simulated robot, with the simulated truth.
    pub fn from_args(setup: &Settings, args: &SimRobotArgs) -> Result<(Self, Simulated), CliError> {
        let section = match &args.robot {
            Some(p) => robot_section(p)?,
            None => RobotSection::default(),
        };
        let d = RobotParams::default();
        let gain = match args.robot_gain.as_deref() {
            Some([l, r]) => [*l, *r],
            _ => section.wheel_gain.unwrap_or(d.wheel_gain),
        };
        let params = RobotParams {
            wheel_base_m: args
                .robot_wheel_base
                .or(section.wheel_base_m)
                .unwrap_or(setup.motors.wheel_base_m),
            max_wheel_speed_m_s: args
                .robot_max_speed
                .or(section.max_wheel_speed_m_s)
                .unwrap_or(setup.motors.max_wheel_speed_m_s),
            time_constant_s: args
                .robot_lag
                .or(section.time_constant_s)
                .unwrap_or(d.time_constant_s),
            speed_noise: args
                .robot_noise
                .or(section.speed_noise)
                .unwrap_or(d.speed_noise),
            latency_frames: args
                .robot_latency_frames
                .or(section.latency_frames)
                .unwrap_or(d.latency_frames),
            deadband_duty: args
                .robot_deadband
                .or(section.deadband_duty)
                .unwrap_or(d.deadband_duty),
            wheel_gain: gain,
        };
        let m = CameraMount::default();
        let mount = CameraMount {
            forward_m: section.camera_forward_m.unwrap_or(m.forward_m),
            height_m: section.camera_height_m.unwrap_or(m.height_m),
        };
        let rig = Self::new(
            setup,
            params,
            mount,
            args.marker_distance,
            args.fps,
            args.seed,
        )?;
        let simulated = Simulated {
            top_speed_m_s: [
                params.wheel_gain[0] * params.max_wheel_speed_m_s,
                params.wheel_gain[1] * params.max_wheel_speed_m_s,
            ],
            deadband: params.deadband_duty,
            lag_s: params.time_constant_s,
            delay_s: params.latency_frames as f64 / args.fps,
            wheel_base_m: params.wheel_base_m,
            speed_noise: params.speed_noise,
        };
        Ok((rig, simulated))
    }

    /// A robot of `params` at rest, its camera on `mount`, the marker `distance_m` straight
    /// ahead of the camera at the camera's height, facing it.
    pub fn new(
        setup: &Settings,
        params: RobotParams,
        mount: CameraMount,
        distance_m: f64,
        fps: f64,
        seed: u64,
    ) -> Result<Self, CliError> {
        // The rig delays commands itself, by whole frames.
        let robot_params = RobotParams {
            latency_frames: 0,
            ..params
        };
        let robot = Robot::new(robot_params, Pose2::new(0.0, 0.0, 0.0), seed)
            .map_err(|e| CliError::usage(format!("the simulated robot: {e}")))?;
        let camera = crate::sim::camera(setup);
        let room = Scene::new(camera)
            .with_background(Background::Clutter { density: 1.0 })
            .with_seed(seed)
            .render()
            .image;
        Ok(Self {
            robot,
            marker: MarkerPlacement {
                position: [mount.forward_m + distance_m, 0.0],
                height_m: mount.height_m,
                facing_rad: std::f64::consts::PI,
            },
            mount,
            marker_side_m: setup.marker_size_m,
            camera,
            background: Background::Image(room),
            perception: Perception::new(setup)?,
            seed,
            frame: 0,
            fps,
            latency_frames: params.latency_frames,
            pending: VecDeque::with_capacity(params.latency_frames + 1),
            duty: [0.0; 2],
        })
    }

    /// Where the camera sits ahead of the axle, metres.
    pub fn camera_forward_m(&self) -> f64 {
        self.mount.forward_m
    }
}

impl DriveRig for SimRig {
    fn now(&self) -> f64 {
        self.frame as f64 / self.fps
    }

    fn send(&mut self, duty: [f64; 2]) -> Result<f64> {
        self.duty = duty;
        Ok(self.now())
    }

    fn next_frame(&mut self) -> Result<Frame> {
        self.pending.push_back(self.duty);
        let applied = if self.pending.len() > self.latency_frames {
            self.pending.pop_front().unwrap_or([0.0; 2])
        } else {
            [0.0; 2]
        };
        let steps = (STEPS_PER_S / self.fps).round().max(1.0) as usize;
        let h = 1.0 / self.fps / steps as f64;
        for _ in 0..steps {
            self.robot.step(applied[0], applied[1], h);
        }
        self.frame += 1;
        let mut scene = Scene::new(self.camera)
            .with_background(self.background.clone())
            .with_effects(Effects::typical())
            .with_seed(follower_scene::sub_seed(self.seed, 2 + self.frame));
        if let Some(pose) = world::marker_pose(&self.robot.pose(), &self.mount, &self.marker) {
            scene = scene.with_target(PlacedTarget::marker(pose, self.marker_side_m));
        }
        let image = scene.render().image;
        let view = GrayView::new(&image.data, image.width, image.height)
            .map_err(|e| anyhow!("the rendered frame: {e}"))?;
        let look = self.perception.look(&view, None)?;
        Ok(Frame {
            t_s: self.now(),
            seen: look.seen.map(|s| Sighting {
                distance_m: s.estimate.distance_m,
                bearing_deg: s.estimate.bearing_deg,
                elevation_deg: s.estimate.elevation_deg,
            }),
        })
    }

    fn stop(&mut self) -> Result<()> {
        self.duty = [0.0; 2];
        Ok(())
    }
}
