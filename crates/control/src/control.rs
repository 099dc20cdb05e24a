//! The control law: body velocities (forward m/s, turn rad/s, positive = left) from the
//! tracked target and a model of the robot's own motion.
//!
//! - The robot's own speed and turn rate are estimated from the commands it sent, through a
//!   first-order motor model with the configured lag ([`RobotModel::lag_s`]) and the
//!   acceleration limit that the motor ramp applies. (A robot with wheel odometry could
//!   measure them instead; that input does not exist yet.)
//! - Speed: feed-forward of the target's own speed along the line of sight, which is the
//!   tracker's range rate plus the robot's own speed towards the target (`distance_rate +
//!   v_robot cos(bearing)`), plus a PID on the distance error `distance - follow_distance`
//!   with conditional-integration anti-windup. The sum is capped so the robot can still stop
//!   at the follow distance if the target stops now (`v <= v_target + v_stop(error)`, where
//!   `v_stop` is the speed from which lag and braking at the acceleration limit cover the
//!   error), capped at the robot's top speed and `max_linear_m_s`, changed by at most the
//!   acceleration limit per cycle, and scaled by `cos(bearing)` so a sideways target is
//!   turned to before it is chased.
//! - Closer than the follow distance: [`CloseBehaviour::BackAway`] (the default) reverses
//!   at most `back_away_max_m_s`; [`CloseBehaviour::Hold`] never reverses.
//! - Heading: a PID on the bearing (positive right, so the turn is `-pid(bearing)`), plus
//!   feed-forward of the target's own angular motion: the bearing rate less the part the
//!   robot's own turn causes (`bearing_rate - w_robot`).
//! - Turn in place: with the bearing beyond `turn_in_place_deg`, no forward speed.
//! - Too close: under `min_distance_m`, stop (no turn either).
//! - Lost: no target, stop; after `search_after_s` without one, turn slowly in the direction
//!   the target was last seen, for at most `search_max_s`, then stop for good.
//!
//! ```
//! use std::time::Duration;
//! use follower_control::{ControlConfig, ControlInput, Controller, Mode, Target};
//! let mut c = Controller::new(ControlConfig::default()).unwrap();
//! let out = c.update(&ControlInput { t: Duration::ZERO, target: Some(Target::still(2.0, 0.0)) });
//! assert_eq!(out.mode, Mode::Follow);
//! assert!(out.linear_m_s > 0.0 && out.angular_rad_s == 0.0);
//! ```

use std::time::Duration;

use follower_core::ConfigIssue;

use crate::error::check_range;

/// Gains of a PID term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PidGains {
    /// Proportional gain.
    pub kp: f64,
    /// Integral gain, per second.
    pub ki: f64,
    /// Derivative gain, seconds.
    pub kd: f64,
}

/// What the robot does when the target is closer than the follow distance (but not closer
/// than the minimum distance, where it stops).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CloseBehaviour {
    /// Reverse slowly (at most `back_away_max_m_s`) back to the follow distance.
    #[default]
    BackAway,
    /// Stand still until the target moves away again.
    Hold,
}

impl CloseBehaviour {
    /// The name in the configuration file: `back_away` or `hold`.
    pub fn name(self) -> &'static str {
        match self {
            CloseBehaviour::BackAway => "back_away",
            CloseBehaviour::Hold => "hold",
        }
    }
}

impl std::str::FromStr for CloseBehaviour {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "back_away" => Ok(CloseBehaviour::BackAway),
            "hold" => Ok(CloseBehaviour::Hold),
            other => Err(format!(
                "must be \"back_away\" or \"hold\", got \"{other}\""
            )),
        }
    }
}

/// The robot as the control law models it (`[motors]` in the configuration file): what it
/// can do and how fast it responds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotModel {
    /// Wheel speed at full duty, m/s: the fastest the robot can drive.
    pub max_speed_m_s: f64,
    /// Distance between the wheels, metres.
    pub wheel_base_m: f64,
    /// Time constant of the wheels' first-order speed response, seconds.
    pub lag_s: f64,
    /// Acceleration limit per wheel (the motor ramp), m/s².
    pub max_accel_m_s2: f64,
}

impl Default for RobotModel {
    /// The motor crate's defaults: 0.5 m/s, 0.15 m, 0.1 s, 3 m/s².
    fn default() -> Self {
        Self {
            max_speed_m_s: 0.5,
            wheel_base_m: 0.15,
            lag_s: 0.1,
            max_accel_m_s2: 3.0,
        }
    }
}

impl RobotModel {
    /// Every value out of its range, each named by its `motors.*` key; empty when valid.
    pub fn issues(&self) -> Vec<ConfigIssue> {
        [
            (
                "motors.max_wheel_speed_m_s",
                self.max_speed_m_s,
                1e-3,
                100.0,
            ),
            ("motors.wheel_base_m", self.wheel_base_m, 1e-3, 100.0),
            ("motors.lag_s", self.lag_s, 0.0, 2.0),
            ("motors.max_accel_m_s2", self.max_accel_m_s2, 1e-3, 100.0),
        ]
        .into_iter()
        .filter_map(|(key, v, lo, hi)| check_range(key, v, lo, hi))
        .collect()
    }

    /// The highest speed towards a target `gap_m` metres beyond the stopping point from
    /// which the robot still stops in time: the lag's run-on `v lag` plus the braking
    /// distance `v² / (2 a)` equal to the gap (0 for no gap).
    pub fn stopping_speed(&self, gap_m: f64) -> f64 {
        if gap_m <= 0.0 {
            return 0.0;
        }
        let (a, lag) = (self.max_accel_m_s2, self.lag_s);
        a * ((lag * lag + 2.0 * gap_m / a).sqrt() - lag)
    }
}

/// Controller settings (`[control]` in the configuration file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlConfig {
    /// Distance to keep from the marker, metres.
    pub follow_distance_m: f64,
    /// Closer than this the robot stops, metres.
    pub min_distance_m: f64,
    /// Fastest forward speed, m/s.
    pub max_linear_m_s: f64,
    /// Fastest turn, rad/s.
    pub max_angular_rad_s: f64,
    /// Speed from the distance error (m/s per metre of error).
    pub distance: PidGains,
    /// Turn rate from the bearing (rad/s per radian of bearing).
    pub heading: PidGains,
    /// Beyond this bearing the robot turns in place, degrees.
    pub turn_in_place_deg: f64,
    /// Without a target for this long, start searching, seconds (0 = never search).
    pub search_after_s: f64,
    /// Turn rate while searching, rad/s.
    pub search_rad_s: f64,
    /// Give up searching after this long, seconds.
    pub search_max_s: f64,
    /// Closer than the follow distance: back away or hold.
    pub close_behaviour: CloseBehaviour,
    /// Fastest reverse speed when backing away, m/s.
    pub back_away_max_m_s: f64,
    /// Weight of the target-motion feed-forward (1 = the target's estimated speed and turn,
    /// 0 = none: feedback alone).
    pub feed_forward: f64,
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            follow_distance_m: 1.0,
            min_distance_m: 0.4,
            max_linear_m_s: 0.5,
            max_angular_rad_s: 2.0,
            // With the target's speed fed forward, the PID only corrects what the estimate
            // misses; tuned over the simulator's robot population (docs/control.md).
            distance: PidGains {
                kp: 2.0,
                ki: 0.1,
                kd: 0.0,
            },
            heading: PidGains {
                kp: 2.5,
                ki: 0.0,
                kd: 0.1,
            },
            turn_in_place_deg: 30.0,
            search_after_s: 2.0,
            search_rad_s: 0.5,
            search_max_s: 15.0,
            close_behaviour: CloseBehaviour::BackAway,
            back_away_max_m_s: 0.15,
            feed_forward: 1.0,
        }
    }
}

impl ControlConfig {
    /// Every setting out of its range, each named by its `control.*` key; empty when valid.
    pub fn issues(&self) -> Vec<ConfigIssue> {
        let range = |fields: &[(&str, f64, f64, f64)]| -> Vec<ConfigIssue> {
            fields
                .iter()
                .filter_map(|&(key, v, lo, hi)| check_range(key, v, lo, hi))
                .collect()
        };
        let mut issues = range(&[
            (
                "control.follow_distance_m",
                self.follow_distance_m,
                0.05,
                20.0,
            ),
            ("control.min_distance_m", self.min_distance_m, 0.0, 20.0),
        ]);
        if issues.is_empty() && self.min_distance_m >= self.follow_distance_m {
            issues.push(ConfigIssue::new(
                "control.min_distance_m",
                format!(
                    "must be below control.follow_distance_m ({}), got {}",
                    self.follow_distance_m, self.min_distance_m
                ),
            ));
        }
        issues.extend(range(&[
            ("control.max_linear_m_s", self.max_linear_m_s, 0.0, 10.0),
            (
                "control.max_angular_rad_s",
                self.max_angular_rad_s,
                0.0,
                50.0,
            ),
            ("control.distance_kp", self.distance.kp, 0.0, 100.0),
            ("control.distance_ki", self.distance.ki, 0.0, 100.0),
            ("control.distance_kd", self.distance.kd, 0.0, 100.0),
            ("control.heading_kp", self.heading.kp, 0.0, 100.0),
            ("control.heading_ki", self.heading.ki, 0.0, 100.0),
            ("control.heading_kd", self.heading.kd, 0.0, 100.0),
            (
                "control.turn_in_place_deg",
                self.turn_in_place_deg,
                0.0,
                180.0,
            ),
            ("control.search_after_s", self.search_after_s, 0.0, 3600.0),
            ("control.search_rad_s", self.search_rad_s, 0.0, 10.0),
            ("control.search_max_s", self.search_max_s, 0.0, 3600.0),
            (
                "control.back_away_max_m_s",
                self.back_away_max_m_s,
                0.0,
                10.0,
            ),
            ("control.feed_forward", self.feed_forward, 0.0, 2.0),
        ]));
        issues
    }

    /// Checks every setting; the error is the first of [`ControlConfig::issues`].
    pub fn validate(&self) -> Result<(), ConfigIssue> {
        ConfigIssue::first(self.issues())
    }
}

/// What the controller is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Driving towards the follow distance while steering onto the target.
    Follow,
    /// The bearing is large: turning on the spot.
    TurnInPlace,
    /// Closer than the minimum distance: stopped.
    TooClose,
    /// No target: stopped.
    Lost,
    /// No target for a while: turning slowly to find it.
    Search,
}

impl Mode {
    /// Name for logs and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Follow => "follow",
            Mode::TurnInPlace => "turn_in_place",
            Mode::TooClose => "too_close",
            Mode::Lost => "lost",
            Mode::Search => "search",
        }
    }
}

/// The tracked target as the control law sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Distance, metres.
    pub distance_m: f64,
    /// Bearing, degrees, positive right.
    pub bearing_deg: f64,
    /// Rate of change of the distance, m/s (positive: moving away).
    pub distance_rate_m_s: f64,
    /// Rate of change of the bearing, degrees/s.
    pub bearing_rate_deg_s: f64,
}

impl Target {
    /// A target whose distance and bearing are not changing.
    pub fn still(distance_m: f64, bearing_deg: f64) -> Self {
        Self {
            distance_m,
            bearing_deg,
            distance_rate_m_s: 0.0,
            bearing_rate_deg_s: 0.0,
        }
    }

    fn is_finite(&self) -> bool {
        self.distance_m.is_finite()
            && self.bearing_deg.is_finite()
            && self.distance_rate_m_s.is_finite()
            && self.bearing_rate_deg_s.is_finite()
    }
}

/// One control cycle's input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput {
    /// Time of the cycle.
    pub t: Duration,
    /// The tracked target, or `None` when lost.
    pub target: Option<Target>,
}

/// One control cycle's output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// Forward speed, m/s.
    pub linear_m_s: f64,
    /// Turn rate, rad/s, positive = left (counter-clockwise from above).
    pub angular_rad_s: f64,
    /// What the controller is doing.
    pub mode: Mode,
}

#[derive(Clone, Copy, Debug, Default)]
struct Pid {
    integral: f64,
    last_error: Option<f64>,
}

impl Pid {
    /// `kp e + ki ∫e + kd de/dt`, clamped to `lo..=hi`; the integral only grows while the
    /// output is not saturated in the direction of the error.
    fn step(&mut self, g: &PidGains, e: f64, dt: f64, lo: f64, hi: f64) -> f64 {
        let de = match self.last_error {
            Some(prev) if dt > 0.0 => (e - prev) / dt,
            _ => 0.0,
        };
        self.last_error = Some(e);
        let trial = self.integral + e * dt;
        let raw = g.kp * e + g.ki * trial + g.kd * de;
        let out = raw.clamp(lo, hi);
        let saturated_with_error = (raw > hi && e > 0.0) || (raw < lo && e < 0.0);
        if !saturated_with_error {
            self.integral = trial;
        }
        out
    }

    fn reset(&mut self) {
        *self = Pid::default();
    }
}

/// The robot's motion as the controller believes it: what it asked for, that request after
/// the motor ramp, and the speed the wheels reached through the lag.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Motion {
    /// Last request: forward m/s, turn rad/s.
    request: (f64, f64),
    /// The request after the ramp's acceleration limit.
    command: (f64, f64),
    /// Estimated forward speed, m/s, and turn rate, rad/s.
    estimate: (f64, f64),
}

/// Moves `from` towards `to` by at most `step`.
fn towards(from: f64, to: f64, step: f64) -> f64 {
    from + (to - from).clamp(-step, step)
}

impl Motion {
    /// Advances the model by `dt` under the last request: the ramp moves the command towards
    /// it at the acceleration limit (a wheel's limit, so the turn rate's is `2 a / base`),
    /// and the wheels follow the command through the first-order lag.
    fn advance(&mut self, dt: f64, robot: &RobotModel) {
        let dv = robot.max_accel_m_s2 * dt;
        let dw = 2.0 * dv / robot.wheel_base_m;
        self.command = (
            towards(self.command.0, self.request.0, dv),
            towards(self.command.1, self.request.1, dw),
        );
        let alpha = if robot.lag_s > 0.0 {
            1.0 - (-dt / robot.lag_s).exp()
        } else {
            1.0
        };
        self.estimate.0 += (self.command.0 - self.estimate.0) * alpha;
        self.estimate.1 += (self.command.1 - self.estimate.1) * alpha;
    }
}

/// The controller. Call [`Controller::update`] once per control cycle, in time order, and
/// [`Controller::sent`] with what the motors were actually asked for when that differs
/// (mixing saturation).
#[derive(Clone, Debug)]
pub struct Controller {
    config: ControlConfig,
    robot: RobotModel,
    distance: Pid,
    heading: Pid,
    motion: Motion,
    last_t: Option<Duration>,
    lost_since: Option<Duration>,
    last_bearing_sign: f64,
}

impl Controller {
    /// A controller with validated settings for the default [`RobotModel`].
    pub fn new(config: ControlConfig) -> Result<Self, ConfigIssue> {
        Self::with_robot(config, RobotModel::default())
    }

    /// A controller with validated settings for `robot`.
    pub fn with_robot(config: ControlConfig, robot: RobotModel) -> Result<Self, ConfigIssue> {
        config.validate()?;
        ConfigIssue::first(robot.issues())?;
        Ok(Self {
            config,
            robot,
            distance: Pid::default(),
            heading: Pid::default(),
            motion: Motion::default(),
            last_t: None,
            lost_since: None,
            last_bearing_sign: 1.0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }

    /// The robot model.
    pub fn robot(&self) -> &RobotModel {
        &self.robot
    }

    /// The robot's estimated (forward m/s, turn rad/s) at the last update.
    pub fn motion_estimate(&self) -> (f64, f64) {
        self.motion.estimate
    }

    /// Tells the controller the velocities the motors were asked for after its last
    /// update, when they differ from its output (the mixer scales both down when a wheel
    /// would exceed full duty). Non-finite values are ignored.
    pub fn sent(&mut self, linear_m_s: f64, angular_rad_s: f64) {
        if linear_m_s.is_finite() && angular_rad_s.is_finite() {
            self.motion.request = (linear_m_s, angular_rad_s);
        }
    }

    /// Velocities for this cycle.
    pub fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let c = self.config;
        let robot = self.robot;
        let dt = self
            .last_t
            .map_or(0.0, |last| input.t.saturating_sub(last).as_secs_f64());
        self.last_t = Some(input.t);
        self.motion.advance(dt, &robot);
        let Some(target) = input.target.filter(|t| t.is_finite() && t.distance_m > 0.0) else {
            self.distance.reset();
            self.heading.reset();
            let since = *self.lost_since.get_or_insert(input.t);
            let lost_s = input.t.saturating_sub(since).as_secs_f64();
            let searching = c.search_after_s > 0.0
                && lost_s >= c.search_after_s
                && lost_s < c.search_after_s + c.search_max_s;
            if searching {
                // Turn towards where the target went: bearing right (positive) = turn right
                // (negative angular).
                let w = -self.last_bearing_sign * c.search_rad_s;
                self.motion.request = (0.0, w);
                return ControlOutput {
                    linear_m_s: 0.0,
                    angular_rad_s: w,
                    mode: Mode::Search,
                };
            }
            return self.stop(Mode::Lost);
        };
        self.lost_since = None;
        let (distance, bearing_deg) = (target.distance_m, target.bearing_deg);
        if bearing_deg != 0.0 {
            self.last_bearing_sign = bearing_deg.signum();
        }
        if distance < c.min_distance_m {
            self.distance.reset();
            self.heading.reset();
            return self.stop(Mode::TooClose);
        }
        let bearing = bearing_deg.to_radians();
        let (v_robot, w_robot) = self.motion.estimate;
        // The target's own angular motion: what the bearing does less what the robot's turn
        // does to it (a left turn, positive w, moves the bearing right, positive).
        let target_turn = target.bearing_rate_deg_s.to_radians() - w_robot;
        let w = (-self.heading.step(
            &c.heading,
            bearing,
            dt,
            -c.max_angular_rad_s,
            c.max_angular_rad_s,
        ) - c.feed_forward * target_turn)
            .clamp(-c.max_angular_rad_s, c.max_angular_rad_s);
        if bearing_deg.abs() > c.turn_in_place_deg {
            self.distance.reset();
            self.motion.request = (0.0, w);
            return ControlOutput {
                linear_m_s: 0.0,
                angular_rad_s: w,
                mode: Mode::TurnInPlace,
            };
        }
        let top = c.max_linear_m_s.min(robot.max_speed_m_s);
        let reverse = match c.close_behaviour {
            CloseBehaviour::BackAway => c.back_away_max_m_s.min(top),
            CloseBehaviour::Hold => 0.0,
        };
        // The target's own speed along the line of sight: the range rate plus the robot's own
        // closing speed.
        let target_speed = target.distance_rate_m_s + v_robot * bearing.cos();
        let feed_forward = c.feed_forward * target_speed;
        let e = distance - c.follow_distance_m;
        let feedback = self.distance.step(
            &c.distance,
            e,
            dt,
            -reverse - feed_forward,
            top - feed_forward,
        );
        // Never faster than lets the robot stop at the follow distance should the target
        // stop now.
        let brake_cap = target_speed.max(0.0) + robot.stopping_speed(e);
        let v = ((feed_forward + feedback).min(brake_cap) * bearing.cos()).clamp(-reverse, top);
        self.motion.request = (v, w);
        ControlOutput {
            linear_m_s: v,
            angular_rad_s: w,
            mode: Mode::Follow,
        }
    }

    /// A stop (the motor ramp brakes, and the motion model with it).
    fn stop(&mut self, mode: Mode) -> ControlOutput {
        self.motion.request = (0.0, 0.0);
        ControlOutput {
            linear_m_s: 0.0,
            angular_rad_s: 0.0,
            mode,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(ms: u64, target: Option<Target>) -> ControlInput {
        ControlInput {
            t: Duration::from_millis(ms),
            target,
        }
    }

    fn controller() -> Controller {
        Controller::new(ControlConfig::default()).unwrap()
    }

    #[test]
    fn speed_from_distance_and_turn_from_bearing() {
        let mut c = controller();
        // 0.2 m too far, straight ahead: kp 2.0 * 0.2 = 0.4 m/s (no integral yet, no turn).
        let o = c.update(&at(0, Some(Target::still(1.2, 0.0))));
        assert!((o.linear_m_s - 0.4).abs() < 1e-9 && o.angular_rad_s == 0.0);
        // 10 degrees to the right: turn right (negative), 2.5 * 0.1745 rad/s plus the
        // derivative kick of 0.1 * 0.1745 / 0.1 s (the bearing rate fed forward is 0).
        let o = c.update(&at(100, Some(Target::still(1.2, 10.0))));
        let b = 10f64.to_radians();
        assert!(
            (o.angular_rad_s + (2.5 * b + 0.1 * b / 0.1)).abs() < 1e-9,
            "{o:?}"
        );
        assert!(o.linear_m_s > 0.0 && o.mode == Mode::Follow);
        // At the follow distance, no speed.
        let mut c = controller();
        let o = c.update(&at(0, Some(Target::still(1.0, 0.0))));
        assert!(o.linear_m_s.abs() < 1e-9);
    }

    fn fast_robot() -> Controller {
        let config = ControlConfig {
            max_linear_m_s: 1.0,
            ..ControlConfig::default()
        };
        let robot = RobotModel {
            max_speed_m_s: 1.0,
            ..RobotModel::default()
        };
        Controller::with_robot(config, robot).unwrap()
    }

    fn moving(distance_m: f64, bearing_deg: f64, rate: f64, bearing_rate: f64) -> Option<Target> {
        Some(Target {
            distance_m,
            bearing_deg,
            distance_rate_m_s: rate,
            bearing_rate_deg_s: bearing_rate,
        })
    }

    #[test]
    fn a_receding_target_is_fed_forward_at_its_speed() {
        // At the follow distance, the robot at rest, the range growing at 0.5 m/s: the target
        // walks away at 0.5 m/s, and that is the command (no distance error, no braking cap:
        // the cap is the target's speed plus the stopping speed of no gap).
        let mut c = fast_robot();
        let o = c.update(&at(0, moving(1.0, 0.0, 0.5, 0.0)));
        assert!((o.linear_m_s - 0.5).abs() < 1e-12, "{o:?}");
        // Once the model's robot drives at 0.5 m/s (ramp 3 m/s², lag 0.1 s: long after), a
        // constant range means the target walks at the robot's speed.
        let mut t = 0;
        while t < 3000 {
            t += 33;
            c.update(&at(t, moving(1.0, 0.0, 0.5 - c.motion_estimate().0, 0.0)));
        }
        assert!(
            (c.motion_estimate().0 - 0.5).abs() < 1e-3,
            "{:?}",
            c.motion_estimate()
        );
        let o = c.update(&at(t + 33, moving(1.0, 0.0, 0.0, 0.0)));
        assert!((o.linear_m_s - 0.5).abs() < 2e-3, "{o:?}");
        // With the feed-forward off, the same case gets feedback only: nothing at no error.
        let mut c = Controller::with_robot(
            ControlConfig {
                feed_forward: 0.0,
                distance: PidGains {
                    kp: 2.0,
                    ki: 0.0,
                    kd: 0.0,
                },
                ..*fast_robot().config()
            },
            *fast_robot().robot(),
        )
        .unwrap();
        let o = c.update(&at(0, moving(1.0, 0.0, 0.5, 0.0)));
        assert_eq!(o.linear_m_s, 0.0);
    }

    #[test]
    fn the_target_turning_is_fed_forward() {
        // Straight ahead, the bearing growing at 10 deg/s with the robot not turning: the
        // target moves right at 10 deg/s, so the robot turns right at that rate.
        let mut c = fast_robot();
        let o = c.update(&at(0, moving(1.0, 0.0, 0.0, 10.0)));
        assert!(
            (o.angular_rad_s + 10f64.to_radians()).abs() < 1e-12,
            "{o:?}"
        );
    }

    #[test]
    fn braking_stops_at_the_follow_distance() {
        let robot = RobotModel::default();
        // v lag + v² / (2 a) is the gap.
        for gap in [0.01, 0.1, 0.5, 2.0] {
            let v = robot.stopping_speed(gap);
            let run_on = v * robot.lag_s + v * v / (2.0 * robot.max_accel_m_s2);
            assert!((run_on - gap).abs() < 1e-12, "{gap}: {v}");
        }
        assert_eq!(robot.stopping_speed(-0.1), 0.0);
        // A robot braking at 0.5 m/s², a standing target 0.3 m beyond the follow distance:
        // kp 2 * 0.3 = 0.6 m/s would not stop in 0.3 m; the command is the stopping speed of
        // 0.3 m (0.5 m/s).
        let robot = RobotModel {
            max_accel_m_s2: 0.5,
            ..*fast_robot().robot()
        };
        let mut c = Controller::with_robot(*fast_robot().config(), robot).unwrap();
        let o = c.update(&at(0, Some(Target::still(1.3, 0.0))));
        assert!(
            (o.linear_m_s - robot.stopping_speed(0.3)).abs() < 1e-12,
            "{o:?}"
        );
        assert!(o.linear_m_s < 0.6);
    }

    #[test]
    fn closer_than_the_follow_distance_backs_away_or_holds() {
        // 0.2 m too near: kp 2 * -0.2 = -0.4 m/s, capped at back_away_max_m_s.
        let mut c = controller();
        let o = c.update(&at(0, Some(Target::still(0.8, 0.0))));
        assert_eq!((o.linear_m_s, o.mode), (-0.15, Mode::Follow));
        let mut c = Controller::new(ControlConfig {
            close_behaviour: CloseBehaviour::Hold,
            ..ControlConfig::default()
        })
        .unwrap();
        let o = c.update(&at(0, Some(Target::still(0.8, 0.0))));
        assert_eq!(o.linear_m_s, 0.0);
        assert_eq!("hold".parse::<CloseBehaviour>(), Ok(CloseBehaviour::Hold));
        assert_eq!(CloseBehaviour::BackAway.name(), "back_away");
        assert!("flee".parse::<CloseBehaviour>().is_err());
    }

    #[test]
    fn the_motion_model_follows_the_lag_and_the_ramp() {
        // 1 m/s asked, ramp 3 m/s²: after 0.1 s the command is 0.3 m/s; the lag's estimate
        // is below it.
        let mut c = fast_robot();
        c.update(&at(0, Some(Target::still(3.0, 0.0))));
        c.sent(1.0, 0.0);
        c.update(&at(100, Some(Target::still(3.0, 0.0))));
        let (v, _) = c.motion_estimate();
        assert!((c.motion.command.0 - 0.3).abs() < 1e-12);
        assert!((v - 0.3 * (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{v}");
    }

    #[test]
    fn anti_windup_keeps_the_integral_from_growing_while_saturated() {
        let mut c = controller();
        // A standing target far away for 10 s (the range shrinks at the robot's own speed):
        // saturated at max speed all along.
        for i in 0..100 {
            let closing = -c.motion_estimate().0;
            let o = c.update(&at(i * 100, moving(5.0, 0.0, closing, 0.0)));
            assert!((o.linear_m_s - 0.5).abs() < 1e-9);
        }
        // Arriving at the follow distance: without anti-windup the 10 s of integral would keep
        // it driving at full speed; here the speed drops at once.
        let closing = -c.motion_estimate().0;
        let o = c.update(&at(10_000, moving(1.0, 0.0, closing, 0.0)));
        assert!(o.linear_m_s < 0.05, "{o:?}");
    }

    #[test]
    fn turn_in_place_too_close_lost_and_search() {
        let mut c = controller();
        let o = c.update(&at(0, Some(Target::still(2.0, -40.0))));
        assert_eq!(o.mode, Mode::TurnInPlace);
        assert_eq!(o.linear_m_s, 0.0);
        assert!(o.angular_rad_s > 0.0, "target on the left: turn left");
        let o = c.update(&at(100, Some(Target::still(0.3, 0.0))));
        assert_eq!(
            (o.mode, o.linear_m_s, o.angular_rad_s),
            (Mode::TooClose, 0.0, 0.0)
        );
        // Last seen on the left (bearing -40 then 0: the sign of the last non-zero bearing).
        let o = c.update(&at(200, None));
        assert_eq!(
            (o.mode, o.linear_m_s, o.angular_rad_s),
            (Mode::Lost, 0.0, 0.0)
        );
        let o = c.update(&at(2100, None));
        assert_eq!(
            (o.mode, o.linear_m_s, o.angular_rad_s),
            (Mode::Lost, 0.0, 0.0)
        );
        let o = c.update(&at(2300, None));
        assert_eq!(o.mode, Mode::Search);
        assert!(
            (o.angular_rad_s - 0.5).abs() < 1e-12,
            "turns left, where it was last seen"
        );
        let o = c.update(&at(2300 + 15_000, None));
        assert_eq!((o.mode, o.angular_rad_s), (Mode::Lost, 0.0), "gives up");
        // Found again: following resumes.
        let o = c.update(&at(20_000, Some(Target::still(2.0, 0.0))));
        assert_eq!(o.mode, Mode::Follow);
    }

    #[test]
    fn outputs_stay_within_the_limits() {
        let mut c = controller();
        for (i, (d, b)) in [(9.0, 29.0), (9.0, -29.0), (0.5, 179.0), (3.0, 0.1)]
            .iter()
            .enumerate()
        {
            let o = c.update(&at(i as u64 * 50, Some(Target::still(*d, *b))));
            assert!((0.0..=0.5).contains(&o.linear_m_s), "{o:?}");
            assert!(o.angular_rad_s.abs() <= 2.0 + 1e-12, "{o:?}");
        }
        let o = c.update(&at(500, Some(Target::still(f64::NAN, 0.0))));
        assert_eq!(o.mode, Mode::Lost);
    }

    #[test]
    fn bad_settings_name_their_key() {
        let cfg = ControlConfig {
            min_distance_m: 2.0,
            ..ControlConfig::default()
        };
        assert_eq!(
            Controller::new(cfg).unwrap_err().key,
            "control.min_distance_m"
        );
        let mut cfg = ControlConfig::default();
        cfg.heading.kp = -1.0;
        assert_eq!(Controller::new(cfg).unwrap_err().key, "control.heading_kp");
        cfg.search_rad_s = f64::NAN;
        let keys: Vec<String> = cfg.issues().into_iter().map(|i| i.key).collect();
        assert_eq!(keys, ["control.heading_kp", "control.search_rad_s"]);
    }
}
