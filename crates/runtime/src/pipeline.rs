//! The following pipeline shared by `run`, `step`, `sim`, `bench --track` and `detect
//! --track`: perception (detector and pose on a frame, or on the window the tracker suggests)
//! and guidance (tracker, control law and differential mixing). Time always comes from the
//! caller (the daemon's clock when the detector takes a frame, a frame's timestamp in `step`,
//! simulated time in `sim`), never from the wall clock here, so a recording, a simulation and
//! the live camera run the same code.

use std::time::{Duration, Instant};

use follower_control::{
    ControlInput, ControlOutput, Controller, Observation, Outcome, Region, RobotModel, Target,
    TrackEstimate, TrackState, Tracker,
};
use follower_detector::{Detection, Detector, GrayView};
use follower_motor::plan::PwmLayout;
use follower_motor::shaping::{Mixer, Shaper, ShapingConfig};
use follower_motor::DifferentialCommand;
use follower_pose::{Estimate, Pose, PoseEstimator};

use crate::settings::Settings;
use crate::Error;

/// What perception made of one frame.
#[derive(Clone, Copy, Debug)]
pub struct Seen {
    /// The detection, in whole-frame pixels.
    pub detection: Detection,
    /// Distance, bearing and pose.
    pub estimate: Estimate,
    /// Apparent side of the marker, pixels.
    pub side_px: f64,
}

/// One frame's perception result and cost.
#[derive(Clone, Copy, Debug)]
pub struct Look {
    /// The marker, if found.
    pub seen: Option<Seen>,
    /// Detector time (window plus, on a miss there, the full frame), microseconds.
    pub latency_us: f64,
    /// Whether only a window was searched successfully.
    pub windowed: bool,
}

/// Detector and pose estimator; the estimator follows the frame size.
pub struct Perception {
    detector: Detector,
    setup: Settings,
    estimator: Option<((usize, usize), PoseEstimator)>,
    last_pose: Option<Pose>,
}

impl Perception {
    /// Perception with `setup`'s detector, camera and pose model.
    pub fn new(setup: &Settings) -> Result<Self, Error> {
        Ok(Self {
            detector: setup.detector()?,
            setup: setup.clone(),
            estimator: None,
            last_pose: None,
        })
    }

    fn estimator(&mut self, width: usize, height: usize) -> Result<&PoseEstimator, Error> {
        let stale = self
            .estimator
            .as_ref()
            .is_none_or(|(size, _)| *size != (width, height));
        if stale {
            self.estimator = Some(((width, height), self.setup.estimator(width, height)?));
        }
        match &self.estimator {
            Some((_, e)) => Ok(e),
            None => Err(Error::invalid(
                "camera",
                "no pose estimator for the frame size",
            )),
        }
    }

    /// Looks for the marker in `frame`, in `region` first when given (and in the whole frame
    /// if it is not there). The previous frame's pose breaks a tie between mirror poses.
    /// Fails only when the camera model does not fit the frame size.
    pub fn look(&mut self, frame: &GrayView<'_>, region: Option<Region>) -> Result<Look, Error> {
        let start = Instant::now();
        let mut windowed = false;
        let mut detection = None;
        if let Some(r) = region {
            if let Some(window) = frame.window(r.x, r.y, r.width, r.height) {
                detection = self
                    .detector
                    .detect(&window)
                    .map(|d| d.translated(r.x as f64, r.y as f64));
                windowed = detection.is_some();
            }
        }
        if detection.is_none() {
            detection = self.detector.detect(frame);
        }
        let latency_us = start.elapsed().as_secs_f64() * 1e6;
        let previous = self.last_pose;
        let estimator = self.estimator(frame.width(), frame.height())?;
        let seen = detection.map(|d| {
            let estimate = estimator.estimate(&d, previous.as_ref());
            let a = d.project([0.0, 0.0]);
            let b = d.project([8.0, 8.0]);
            Seen {
                detection: d,
                estimate,
                side_px: (a[0] - b[0]).hypot(a[1] - b[1]) / std::f64::consts::SQRT_2,
            }
        });
        self.last_pose = seen.and_then(|s| s.estimate.pose);
        Ok(Look {
            seen,
            latency_us,
            windowed,
        })
    }
}

/// The observation the tracker takes from what perception saw at `t`.
pub fn observation(seen: &Seen, t: Duration) -> Observation {
    Observation {
        t,
        center_px: seen.detection.center_px,
        side_px: seen.side_px,
        distance_m: seen.estimate.distance_m,
        bearing_deg: seen.estimate.bearing_deg,
        confidence: seen.detection.confidence,
    }
}

/// The control law's model of the robot from `[motors]`: the top wheel speed, the wheel
/// base, the lag, and the acceleration and braking the ramp lets it reach.
pub fn robot_model(motors: &follower_motor::config::MotorsConfig) -> RobotModel {
    RobotModel {
        max_speed_m_s: motors.max_wheel_speed_m_s,
        wheel_base_m: motors.wheel_base_m,
        lag_s: motors.lag_s,
        max_accel_m_s2: motors.accel_m_s2(),
        max_decel_m_s2: motors.decel_m_s2(),
    }
}

/// One control cycle.
#[derive(Clone, Copy, Debug)]
pub struct Cycle {
    /// The tracker's belief at `t` (`None`: lost, or only a tentative detection): what the
    /// control law acts on.
    pub track: Option<TrackEstimate>,
    /// What the tracker has at `t`: following the latest frame's detection, predicted,
    /// tentative or lost.
    pub state: TrackState,
    /// The control law's output.
    pub control: ControlOutput,
    /// The mixed duty command (before the motor crate's shaping).
    pub command: DifferentialCommand,
}

/// Tracker, control law and mixer.
pub struct Guidance {
    tracker: Tracker,
    controller: Controller,
    mixer: Mixer,
    shaping: ShapingConfig,
    robot: RobotModel,
}

impl Guidance {
    /// Guidance with `setup`'s `[tracking]`, `[control]` and `[motors]` settings (the
    /// robot model: top wheel speed, wheel base, lag, and the acceleration the ramp allows).
    pub fn new(setup: &Settings) -> Result<Self, Error> {
        let motors = setup.motor_setup(PwmLayout::Bcm283x)?;
        let robot = robot_model(&setup.motors);
        Ok(Self {
            tracker: Tracker::new(setup.tracking)?,
            controller: Controller::with_robot(setup.control, robot)?,
            mixer: motors.mixer,
            shaping: motors.guard.shaping,
            robot,
        })
    }

    /// A motor shaper (ramp, deadband, maximum duty, reversal dwell) with `[motors]`'s
    /// settings, for the paths that shape in simulated time (`step`, `sim`); `run` shapes in
    /// the motor crate's guard thread instead.
    pub fn shaper(&self) -> Shaper {
        Shaper::new(self.shaping)
    }

    /// The tracker (for its search window).
    pub fn tracker_mut(&mut self) -> &mut Tracker {
        &mut self.tracker
    }

    /// Takes in what perception saw in the frame taken at `t`, and says what the tracker
    /// did with it.
    pub fn observe(&mut self, seen: &Seen, t: Duration) -> Outcome {
        self.tracker.observe(&observation(seen, t))
    }

    /// A frame in which perception found nothing.
    pub fn miss(&mut self) {
        self.tracker.miss();
    }

    /// The control cycle at `t`.
    pub fn cycle(&mut self, t: Duration) -> Cycle {
        let track = self.tracker.estimate(t);
        let state = self.tracker.state(t);
        let control = self.controller.update(&ControlInput {
            t,
            target: track.map(|e| Target {
                distance_m: e.distance_m,
                bearing_deg: e.bearing_deg,
                distance_rate_m_s: e.distance_rate_m_s,
                bearing_rate_deg_s: e.bearing_rate_deg_s,
                since_seen_s: e.since_seen.as_secs_f64(),
            }),
        });
        // Mixing fails only on a non-finite velocity, which the controller never gives:
        // stop if it ever does.
        let command = self
            .mixer
            .mix(control.linear_m_s, control.angular_rad_s)
            .unwrap_or(DifferentialCommand::STOP);
        // What the mixed command asks of the robot (less than the law's output when a wheel
        // saturated), for the law's model of its own motion.
        let vmax = self.robot.max_speed_m_s;
        let (left, right) = (command.left() * vmax, command.right() * vmax);
        self.controller.sent(
            (left + right) / 2.0,
            (right - left) / self.robot.wheel_base_m,
        );
        Cycle {
            track,
            state,
            control,
            command,
        }
    }
}

/// One frame's perception as the daemon's detector thread does it: the tracker's window at
/// `t`, perception there (or on the whole frame), and the observation handed to the tracker.
/// Returns the look and the window searched first, if any.
pub fn perceive(
    perception: &mut Perception,
    guidance: &mut Guidance,
    view: &GrayView<'_>,
    t: Duration,
) -> Result<(Look, Option<Region>), Error> {
    let region = guidance
        .tracker_mut()
        .region(t, view.width(), view.height());
    let look = perception.look(view, region)?;
    match &look.seen {
        Some(seen) => {
            guidance.observe(seen, t);
        }
        None => guidance.miss(),
    }
    Ok((look, region))
}

/// One frame in simulated time, as `step` and `sim` run it: [`perceive`], the control cycle
/// at `t`, and the shaper. Returns the look, the cycle and the duty the shaper wrote (stop
/// before it has written any).
pub fn lockstep(
    perception: &mut Perception,
    guidance: &mut Guidance,
    shaper: &mut Shaper,
    view: &GrayView<'_>,
    t: Duration,
) -> Result<(Look, Cycle, DifferentialCommand), Error> {
    let (look, _, cycle, duty) = lockstep_windowed(perception, guidance, shaper, view, t)?;
    Ok((look, cycle, duty))
}

/// [`lockstep`], with the window the detector was given (for the live view's overlay).
pub fn lockstep_windowed(
    perception: &mut Perception,
    guidance: &mut Guidance,
    shaper: &mut Shaper,
    view: &GrayView<'_>,
    t: Duration,
) -> Result<(Look, Option<Region>, Cycle, DifferentialCommand), Error> {
    let (look, region) = perceive(perception, guidance, view, t)?;
    let cycle = guidance.cycle(t);
    shaper.step(cycle.command, t);
    let duty = shaper.last_written().unwrap_or(DifferentialCommand::STOP);
    Ok((look, region, cycle, duty))
}
