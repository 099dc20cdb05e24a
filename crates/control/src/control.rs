//! The control law: body velocities (forward m/s, turn rad/s, positive = left) from the
//! tracked target.
//!
//! - Heading: a PID on the bearing (positive right, so the turn is `-pid(bearing)`).
//! - Speed: a PID on the distance error `distance - follow_distance`, clamped to
//!   `0..=max_linear` (the robot never backs away), with conditional-integration anti-windup
//!   (the integral stops growing while the output is saturated) and scaled by `cos(bearing)`
//!   so a sideways target is turned to before it is chased. Near the follow distance the
//!   error, and so the speed, goes to zero.
//! - Turn in place: with the bearing beyond `turn_in_place_deg`, no forward speed.
//! - Too close: under `min_distance_m`, stop (no turn either).
//! - Lost: no target, stop; after `search_after_s` without one, turn slowly in the direction
//!   the target was last seen, for at most `search_max_s`, then stop for good.
//!
//! ```
//! use std::time::Duration;
//! use follower_control::{ControlConfig, ControlInput, Controller, Mode};
//! let mut c = Controller::new(ControlConfig::default()).unwrap();
//! let out = c.update(&ControlInput { t: Duration::ZERO, target: Some((2.0, 0.0)) });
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
}

impl Default for ControlConfig {
    fn default() -> Self {
        Self {
            follow_distance_m: 1.0,
            min_distance_m: 0.4,
            max_linear_m_s: 0.5,
            max_angular_rad_s: 2.0,
            // Measured in the closed-loop simulator (docs/simulation.md): with kp 0.8, ki 0.1 a
            // robot lagged a 0.2 m/s walker by 11-17 % of the follow distance; these keep the
            // mean error under 6 % in every shipped scenario.
            distance: PidGains {
                kp: 2.0,
                ki: 0.5,
                kd: 0.05,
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

/// One control cycle's input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlInput {
    /// Time of the cycle.
    pub t: Duration,
    /// The tracked target's (distance m, bearing degrees), or `None` when lost.
    pub target: Option<(f64, f64)>,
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

/// The controller. Call [`Controller::update`] once per control cycle, in time order.
#[derive(Clone, Debug)]
pub struct Controller {
    config: ControlConfig,
    distance: Pid,
    heading: Pid,
    last_t: Option<Duration>,
    lost_since: Option<Duration>,
    last_bearing_sign: f64,
}

impl Controller {
    /// A controller with validated settings.
    pub fn new(config: ControlConfig) -> Result<Self, ConfigIssue> {
        config.validate()?;
        Ok(Self {
            config,
            distance: Pid::default(),
            heading: Pid::default(),
            last_t: None,
            lost_since: None,
            last_bearing_sign: 1.0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ControlConfig {
        &self.config
    }

    /// Velocities for this cycle.
    pub fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let c = self.config;
        let dt = self
            .last_t
            .map_or(0.0, |last| input.t.saturating_sub(last).as_secs_f64());
        self.last_t = Some(input.t);
        let stop = |mode| ControlOutput {
            linear_m_s: 0.0,
            angular_rad_s: 0.0,
            mode,
        };
        let Some((distance, bearing_deg)) = input
            .target
            .filter(|(d, b)| d.is_finite() && *d > 0.0 && b.is_finite())
        else {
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
                return ControlOutput {
                    linear_m_s: 0.0,
                    angular_rad_s: -self.last_bearing_sign * c.search_rad_s,
                    mode: Mode::Search,
                };
            }
            return stop(Mode::Lost);
        };
        self.lost_since = None;
        if bearing_deg != 0.0 {
            self.last_bearing_sign = bearing_deg.signum();
        }
        if distance < c.min_distance_m {
            self.distance.reset();
            self.heading.reset();
            return stop(Mode::TooClose);
        }
        let bearing = bearing_deg.to_radians();
        let w = -self.heading.step(
            &c.heading,
            bearing,
            dt,
            -c.max_angular_rad_s,
            c.max_angular_rad_s,
        );
        if bearing_deg.abs() > c.turn_in_place_deg {
            self.distance.reset();
            return ControlOutput {
                linear_m_s: 0.0,
                angular_rad_s: w,
                mode: Mode::TurnInPlace,
            };
        }
        let e = distance - c.follow_distance_m;
        let v = self
            .distance
            .step(&c.distance, e, dt, 0.0, c.max_linear_m_s)
            * bearing.cos();
        ControlOutput {
            linear_m_s: v.max(0.0),
            angular_rad_s: w,
            mode: Mode::Follow,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(ms: u64, target: Option<(f64, f64)>) -> ControlInput {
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
        let o = c.update(&at(0, Some((1.2, 0.0))));
        assert!((o.linear_m_s - 0.4).abs() < 1e-9 && o.angular_rad_s == 0.0);
        // 10 degrees to the right: turn right (negative), 2.5 * 0.1745 rad/s minus the
        // derivative kick of 0.1 * 0.1745 / 0.1 s.
        let o = c.update(&at(100, Some((1.2, 10.0))));
        let b = 10f64.to_radians();
        assert!(
            (o.angular_rad_s + (2.5 * b + 0.1 * b / 0.1)).abs() < 1e-9,
            "{o:?}"
        );
        assert!(o.linear_m_s > 0.0 && o.mode == Mode::Follow);
        // At the follow distance, almost no speed (the small integral remains).
        let mut c = controller();
        let o = c.update(&at(0, Some((1.0, 0.0))));
        assert!(o.linear_m_s.abs() < 1e-9);
    }

    #[test]
    fn anti_windup_keeps_the_integral_from_growing_while_saturated() {
        let mut c = controller();
        // Far away for 10 s: saturated at max speed all along.
        for i in 0..100 {
            let o = c.update(&at(i * 100, Some((5.0, 0.0))));
            assert!((o.linear_m_s - 0.5).abs() < 1e-9);
        }
        // Arriving at the follow distance: without anti-windup the 10 s of integral would keep
        // it driving at full speed; here the speed drops at once.
        let o = c.update(&at(10_000, Some((1.0, 0.0))));
        assert!(o.linear_m_s < 0.05, "{o:?}");
    }

    #[test]
    fn turn_in_place_too_close_lost_and_search() {
        let mut c = controller();
        let o = c.update(&at(0, Some((2.0, -40.0))));
        assert_eq!(o.mode, Mode::TurnInPlace);
        assert_eq!(o.linear_m_s, 0.0);
        assert!(o.angular_rad_s > 0.0, "target on the left: turn left");
        let o = c.update(&at(100, Some((0.3, 0.0))));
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
        let o = c.update(&at(20_000, Some((2.0, 0.0))));
        assert_eq!(o.mode, Mode::Follow);
    }

    #[test]
    fn outputs_stay_within_the_limits() {
        let mut c = controller();
        for (i, (d, b)) in [(9.0, 29.0), (9.0, -29.0), (0.5, 179.0), (3.0, 0.1)]
            .iter()
            .enumerate()
        {
            let o = c.update(&at(i as u64 * 50, Some((*d, *b))));
            assert!((0.0..=0.5).contains(&o.linear_m_s), "{o:?}");
            assert!(o.angular_rad_s.abs() <= 2.0 + 1e-12, "{o:?}");
        }
        let o = c.update(&at(500, Some((f64::NAN, 0.0))));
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
