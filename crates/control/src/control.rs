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
//! - Blind: never faster than lets the robot stop before `min_distance_m` of where the
//!   target was last seen, counting the path driven since (so a target that stopped the
//!   moment it was hidden is never run into, whatever the prediction said).
//! - Coast: when the tracker gives the target up (`tracking.lost_timeout_s` without a
//!   sighting), keep following it on its last motion (dead reckoning) until `coast_s` after
//!   the last sighting, under the blind rule; a 1 s occlusion of a walking target then costs
//!   no stop and no gap to close.
//! - Lost: no target (and the coast over), stop; `search_after_s` later, turn slowly in the
//!   direction the target was last seen, for at most `search_max_s`, then stop for good.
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
    /// Braking limit per wheel (the motor ramp where a wheel slows down), m/s².
    pub max_decel_m_s2: f64,
}

impl Default for RobotModel {
    /// The motor crate's defaults: 0.5 m/s, 0.15 m, 0.1 s, 3 m/s² up and 6 m/s² down.
    fn default() -> Self {
        Self {
            max_speed_m_s: 0.5,
            wheel_base_m: 0.15,
            lag_s: 0.1,
            max_accel_m_s2: 3.0,
            max_decel_m_s2: 6.0,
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
            ("motors.max_decel_m_s2", self.max_decel_m_s2, 1e-3, 100.0),
        ]
        .into_iter()
        .filter_map(|(key, v, lo, hi)| check_range(key, v, lo, hi))
        .collect()
    }

    /// The highest speed towards a target `gap_m` metres beyond the stopping point from
    /// which the robot still stops in time: the lag's run-on `v lag` plus the braking
    /// distance `v² / (2 a)` (`a` the braking limit) equal to the gap (0 for no gap).
    pub fn stopping_speed(&self, gap_m: f64) -> f64 {
        if gap_m <= 0.0 {
            return 0.0;
        }
        let (a, lag) = (self.max_decel_m_s2, self.lag_s);
        a * ((lag * lag + 2.0 * gap_m / a).sqrt() - lag)
    }

    /// [`RobotModel::stopping_speed`] for wheels that still turn at `wheel_m_s` (faster than
    /// the command while they lag behind a slow-down): their run-on `wheel lag` leaves the
    /// rest of the gap for braking the command, `c² / (2 a)`.
    pub fn stopping_speed_from(&self, gap_m: f64, wheel_m_s: f64) -> f64 {
        let rest = gap_m - self.lag_s * wheel_m_s.max(0.0);
        let braking = (2.0 * self.max_decel_m_s2 * rest.max(0.0)).sqrt();
        self.stopping_speed(gap_m).min(braking)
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
    /// Longest drive without a sighting, seconds from the last one: once the tracker has
    /// given the target up, the robot keeps following its last motion until then (never
    /// closer than `min_distance_m` to where it was last seen), and stops after (0 = stop as
    /// soon as the tracker gives it up).
    pub coast_s: f64,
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
            coast_s: 1.5,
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
            ("control.coast_s", self.coast_s, 0.0, 60.0),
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
    /// The tracker has given the target up: following its last motion, blind, for at most
    /// `coast_s` after the last sighting.
    Coast,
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
            Mode::Coast => "coast",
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
    /// How long ago the marker was last seen, seconds (the tracker's prediction covers the
    /// time since; 0 = seen in the frame of this instant).
    pub since_seen_s: f64,
}

impl Target {
    /// A target whose distance and bearing are not changing, seen just now.
    pub fn still(distance_m: f64, bearing_deg: f64) -> Self {
        Self {
            distance_m,
            bearing_deg,
            distance_rate_m_s: 0.0,
            bearing_rate_deg_s: 0.0,
            since_seen_s: 0.0,
        }
    }

    fn is_valid(&self) -> bool {
        self.distance_m.is_finite()
            && self.bearing_deg.is_finite()
            && self.distance_rate_m_s.is_finite()
            && self.bearing_rate_deg_s.is_finite()
            && self.since_seen_s.is_finite()
            && self.since_seen_s >= 0.0
            && self.distance_m > 0.0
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

/// A target seen at most this long ago is fresh, seconds: the tracker's estimate is acted on
/// as it is. An older one (two or more frames missed at 15 fps) is coasted on by the
/// controller's own dead reckoning, which, unlike the tracker's constant range rate, follows
/// the robot's own changing speed.
pub const FRESH_S: f64 = 0.15;

/// Time constant of the average of the target's speed that coasting carries on, seconds.
pub const RECKON_SPEED_S: f64 = 0.5;

/// The last sighting of the target, for the blind rule.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sighting {
    /// When it was seen.
    at: Duration,
    /// Its distance then, metres.
    distance_m: f64,
    /// The robot's forward path since, metres.
    travel_m: f64,
}

/// The target as dead reckoning carries it on once the tracker has given it up: its last
/// estimate, moved on by its own last motion and the robot's.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Reckoned {
    /// Distance, metres, and bearing, radians (positive right).
    distance_m: f64,
    bearing_rad: f64,
    /// The target's own speed along the line of sight, m/s, as last estimated (it is given
    /// no turn of its own: the robot drives straight while coasting).
    speed_m_s: f64,
}

impl Reckoned {
    /// The target after `dt` seconds of its own motion and the robot's (`v` m/s forward,
    /// `w` rad/s, positive left: a left turn moves the bearing right).
    fn advance(&mut self, dt: f64, v: f64, w: f64) {
        self.distance_m += (self.speed_m_s - v * self.bearing_rad.cos()) * dt;
        self.bearing_rad += w * dt;
    }

    /// As the control law takes a target in.
    fn target(&self, v: f64, w: f64, since_seen_s: f64) -> Target {
        Target {
            distance_m: self.distance_m,
            bearing_deg: self.bearing_rad.to_degrees(),
            distance_rate_m_s: self.speed_m_s - v * self.bearing_rad.cos(),
            bearing_rate_deg_s: w.to_degrees(),
            since_seen_s,
        }
    }
}

/// Moves `from` towards `to` by at most `step`.
fn towards(from: f64, to: f64, step: f64) -> f64 {
    from + (to - from).clamp(-step, step)
}

impl Motion {
    /// Advances the model by `dt` under the last request: the ramp moves the command towards
    /// it at the acceleration limit, or the braking limit where it slows down (a wheel's
    /// limit, so the turn rate's is `2 a / base`), and the wheels follow the command through
    /// the first-order lag.
    fn advance(&mut self, dt: f64, robot: &RobotModel) {
        let limit = |from: f64, to: f64| {
            if follower_core::ramp::slows_down(from, to) {
                robot.max_decel_m_s2 * dt
            } else {
                robot.max_accel_m_s2 * dt
            }
        };
        let dv = limit(self.command.0, self.request.0);
        let dw = 2.0 * limit(self.command.1, self.request.1) / robot.wheel_base_m;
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
    sighting: Option<Sighting>,
    reckoned: Option<Reckoned>,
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
            sighting: None,
            reckoned: None,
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
        let dt = self
            .last_t
            .map_or(0.0, |last| input.t.saturating_sub(last).as_secs_f64());
        self.last_t = Some(input.t);
        self.motion.advance(dt, &self.robot);
        let (v_robot, w_robot) = self.motion.estimate;
        if let Some(s) = &mut self.sighting {
            s.travel_m += v_robot.max(0.0) * dt;
        }
        let target = input.target.filter(Target::is_valid);
        let fresh = target.filter(|t| t.since_seen_s <= FRESH_S);
        // Seconds since the last sighting, while a coast on the reckoning is due.
        let coast_since = self
            .sighting
            .map(|s| input.t.saturating_sub(s.at).as_secs_f64())
            .filter(|&s| fresh.is_none() && self.reckoned.is_some() && s <= c.coast_s);
        if let Some(target) = fresh {
            self.lost_since = None;
            self.note_sighting(&target, input.t);
            // Reckoned on blind: its speed along the line of sight, averaged over the last
            // RECKON_SPEED_S (one frame's estimate can be a transient of the chase), and no
            // turn of its own (the robot drives straight while coasting).
            let bearing = target.bearing_deg.to_radians();
            let speed = target.distance_rate_m_s + v_robot * bearing.cos();
            let alpha = dt / (RECKON_SPEED_S + dt);
            let speed = self
                .reckoned
                .map_or(speed, |r| r.speed_m_s + (speed - r.speed_m_s) * alpha);
            self.reckoned = Some(Reckoned {
                distance_m: target.distance_m,
                bearing_rad: bearing,
                speed_m_s: speed,
            });
            return self.follow(&target, dt);
        }
        if let (Some(since), Some(r)) = (coast_since, &mut self.reckoned) {
            r.advance(dt, v_robot, w_robot);
            let reckoned = r.target(v_robot, w_robot, since);
            let out = self.follow(&reckoned, dt);
            if out.mode != Mode::Follow {
                return out;
            }
            // Forward and straight on only: blind, an estimate that the target came closer
            // or turned is the least reliable part (a wrong turn would take it out of view
            // for good; reversing blind is reversing without looking).
            let v = out.linear_m_s.max(0.0);
            self.motion.request = (v, 0.0);
            return ControlOutput {
                linear_m_s: v,
                angular_rad_s: 0.0,
                mode: Mode::Coast,
            };
        }
        if let Some(target) = target {
            // A prediction of the tracker's, with coasting off (or past it).
            self.lost_since = None;
            self.note_sighting(&target, input.t);
            return self.follow(&target, dt);
        }
        self.lost(input.t)
    }

    /// Records a sighting when `target` comes from a newer one than the last recorded, and
    /// the side the target is on (where a search turns to).
    fn note_sighting(&mut self, target: &Target, t: Duration) {
        if target.bearing_deg != 0.0 {
            self.last_bearing_sign = target.bearing_deg.signum();
        }
        // (`since_seen_s` is finite and not negative here; one too large for a Duration is
        // a sighting at the start of time.)
        let ago = Duration::try_from_secs_f64(target.since_seen_s).unwrap_or(Duration::MAX);
        let at = t.saturating_sub(ago);
        if self.sighting.is_none_or(|s| at > s.at) {
            self.sighting = Some(Sighting {
                at,
                distance_m: target.distance_m,
                travel_m: 0.0,
            });
        }
    }

    /// No target, and no coasting: stop, or search after a while.
    fn lost(&mut self, t: Duration) -> ControlOutput {
        let c = self.config;
        self.distance.reset();
        self.heading.reset();
        self.reckoned = None;
        let since = *self.lost_since.get_or_insert(t);
        let lost_s = t.saturating_sub(since).as_secs_f64();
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
        self.stop(Mode::Lost)
    }

    /// The law for a target (tracked, predicted or reckoned), `dt` after the last cycle.
    fn follow(&mut self, target: &Target, dt: f64) -> ControlOutput {
        let c = self.config;
        let robot = self.robot;
        let (distance, bearing_deg) = (target.distance_m, target.bearing_deg);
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
        // stop now, nor than lets it stop short of the minimum distance from where the
        // target was last seen should it have stopped there (counting the cycle this
        // command holds for).
        let brake_cap = target_speed.max(0.0) + robot.stopping_speed(e);
        let blind_cap = self.sighting.map_or(f64::INFINITY, |s| {
            let ahead = v_robot.max(0.0) * dt;
            let gap = s.distance_m - s.travel_m - ahead - c.min_distance_m;
            robot.stopping_speed_from(gap, v_robot)
        });
        let v = ((feed_forward + feedback).min(brake_cap) * bearing.cos())
            .min(blind_cap)
            .clamp(-reverse, top);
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
            since_seen_s: 0.0,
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
            let run_on = v * robot.lag_s + v * v / (2.0 * robot.max_decel_m_s2);
            assert!((run_on - gap).abs() < 1e-12, "{gap}: {v}");
        }
        assert_eq!(robot.stopping_speed(-0.1), 0.0);
        // A robot braking at 0.5 m/s², a standing target 0.3 m beyond the follow distance:
        // kp 2 * 0.3 = 0.6 m/s would not stop in 0.3 m; the command is the stopping speed of
        // 0.3 m (0.5 m/s).
        let robot = RobotModel {
            max_accel_m_s2: 0.5,
            max_decel_m_s2: 0.5,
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
        // No coasting: lost the moment the tracker gives the target up.
        let mut c = Controller::new(ControlConfig {
            coast_s: 0.0,
            ..ControlConfig::default()
        })
        .unwrap();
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
        // A target that is not finite is no target: coasting on the last one.
        let o = c.update(&at(500, Some(Target::still(f64::NAN, 0.0))));
        assert_eq!(o.mode, Mode::Coast);
        assert!((0.0..=0.5).contains(&o.linear_m_s) && o.angular_rad_s == 0.0);
        // Past coast_s after the last sighting (at 150 ms): lost.
        let o = c.update(&at(1700, None));
        assert_eq!((o.mode, o.linear_m_s), (Mode::Lost, 0.0));
    }

    /// Drives the controller's own motion model at 30 Hz from `from_ms` for `ms`, the target
    /// given by `target` (None: not seen); returns the forward path driven and the outputs.
    fn drive(
        c: &mut Controller,
        from_ms: u64,
        ms: u64,
        target: impl Fn(u64) -> Option<Target>,
    ) -> (f64, Vec<ControlOutput>) {
        let (mut path, mut outs) = (0.0, Vec::new());
        let mut t = from_ms;
        while t < from_ms + ms {
            let o = c.update(&at(t, target(t)));
            path += c.motion_estimate().0.max(0.0) * 0.0333;
            outs.push(o);
            t += 33;
        }
        (path, outs)
    }

    /// Follows, at 30 Hz from 0 to `ms`, a target straight ahead at `distance_m` that walks
    /// away at `speed_m_s` (the range grows at that speed less the robot's own); returns the
    /// time of the next cycle.
    fn chase(c: &mut Controller, distance_m: f64, speed_m_s: f64, ms: u64) -> u64 {
        let mut t = 0;
        while t < ms {
            let rate = speed_m_s - c.motion_estimate().0;
            c.update(&at(t, moving(distance_m, 0.0, rate, 0.0)));
            t += 33;
        }
        t
    }

    #[test]
    fn coasting_carries_a_walking_target_through_an_occlusion() {
        // Following a target that walks away at 0.5 m/s at the follow distance: the range
        // grows at 0.5 m/s less the robot's own speed.
        let mut c = fast_robot();
        let t = chase(&mut c, 1.0, 0.5, 3000);
        assert!((c.motion_estimate().0 - 0.5).abs() < 0.01);
        // Hidden for 1 s: the robot keeps driving straight on at about the target's speed.
        let (path, outs) = drive(&mut c, t, 1000, |_| None);
        assert!(outs
            .iter()
            .all(|o| o.mode == Mode::Coast && o.angular_rad_s == 0.0));
        assert!(outs.iter().all(|o| o.linear_m_s > 0.3), "{outs:?}");
        // Never closer than the minimum distance (0.4 m) to where it was last seen (1 m
        // ahead), had it stopped there: at most 0.6 m driven.
        assert!(path > 0.3 && path <= 0.6, "{path}");
        // coast_s (1.5 s) after the last sighting: lost, stopped.
        let (_, outs) = drive(&mut c, t + 1000, 600, |_| None);
        assert_eq!(outs.last().map(|o| o.mode), Some(Mode::Lost));
        assert_eq!(outs.last().map(|o| o.linear_m_s), Some(0.0));
    }

    /// One update of a fresh fast robot with `target`.
    fn fresh_robot_update(target: Target) -> ControlOutput {
        fast_robot().update(&at(0, Some(target)))
    }

    #[test]
    fn blind_the_robot_stops_short_of_where_the_target_was_last_seen() {
        // A fast robot at full speed towards a target 1.2 m away that then vanishes: the
        // reckoned target would keep going, but the robot stops within 1.2 - 0.4 = 0.8 m
        // (to within what 30 Hz cycles resolve of the ramp and the lag: 1 cm at 1 m/s).
        let mut c = fast_robot();
        let t = chase(&mut c, 1.5, 1.0, 2000);
        c.update(&at(t, moving(1.2, 0.0, 1.0 - c.motion_estimate().0, 0.0)));
        let (path, outs) = drive(&mut c, t + 33, 1500, |_| None);
        assert!(path > 0.7 && path <= 0.81, "{path}");
        assert_eq!(outs.last().map(|o| o.linear_m_s), Some(0.0));
        // The tracker's own prediction counts as blind too once it is older than FRESH_S.
        let mut c = fast_robot();
        c.update(&at(0, Some(Target::still(2.0, 0.0))));
        let stale = Target {
            since_seen_s: 0.5,
            ..Target::still(2.0, 0.0)
        };
        let o = c.update(&at(500, Some(stale)));
        assert_eq!(o.mode, Mode::Coast);
        // A sighting too long ago for a Duration is no panic: the coast is long over.
        let ancient = Target {
            since_seen_s: 1e300,
            ..Target::still(2.0, 0.0)
        };
        let o = fresh_robot_update(ancient);
        assert_eq!(
            o.mode,
            Mode::Follow,
            "the tracker's own prediction, coast over"
        );
        // Coasting never reverses: a target last seen coming closer is stopped for.
        let mut c = fast_robot();
        c.update(&at(0, moving(0.9, 0.0, -0.3, 0.0)));
        let (_, outs) = drive(&mut c, 33, 500, |_| None);
        assert!(outs
            .iter()
            .all(|o| o.linear_m_s >= 0.0 && o.mode == Mode::Coast));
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
