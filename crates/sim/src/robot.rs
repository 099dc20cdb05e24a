//! The simulated differential-drive robot: wheel duty in, motion on the floor out.
//!
//! Each step of `dt` seconds:
//!
//! 1. the duty command enters a delay line of [`RobotParams::latency_frames`] steps (the
//!    command applied now is the one given that many steps ago; zero before that);
//! 2. each wheel's target speed is `duty * max_wheel_speed_m_s`, times `1 + noise` where the
//!    noise is Gaussian with standard deviation [`RobotParams::speed_noise`] (seeded, drawn
//!    per wheel per step) while the wheel is driven;
//! 3. each wheel's speed follows its target through a first-order lag of time constant
//!    [`RobotParams::time_constant_s`] (exact discretisation: `v += (target - v) (1 -
//!    exp(-dt / tau))`);
//! 4. unicycle kinematics move the robot: forward speed `(vl + vr) / 2`, turn rate `(vr -
//!    vl) / wheel_base` (positive = left, counter-clockwise), integrated along the arc.
//!
//! The duty convention is the motor crate's (`-1..=1`, positive forward) and the mixer's
//! (`left = (v - w b / 2) / vmax`), so a command mixed for `(v, w)` drives the robot at `(v,
//! w)` once the lag has settled.

use std::collections::VecDeque;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

use crate::world::{wrap_angle, Pose2};
use crate::SimError;

/// Physical parameters of the simulated robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotParams {
    /// Distance between the wheels, metres.
    pub wheel_base_m: f64,
    /// Wheel speed at full duty, m/s.
    pub max_wheel_speed_m_s: f64,
    /// Time constant of each wheel's first-order speed response, seconds (0 = instant).
    pub time_constant_s: f64,
    /// Standard deviation of the relative wheel-speed noise (0.05 = 5 %), 0 = none.
    pub speed_noise: f64,
    /// Steps of delay between a command and the motors acting on it.
    pub latency_frames: usize,
    /// Deadband: a wheel given a duty of at most this magnitude does not turn (0 = none);
    /// above it the speed grows linearly from 0 at the deadband to full at duty 1.
    pub deadband_duty: f64,
    /// Per-wheel speed gain (left, right): 1.0 is the nominal wheel, 1.02 a wheel 2 % faster.
    pub wheel_gain: [f64; 2],
}

impl Default for RobotParams {
    /// The motor crate's default geometry (0.15 m wheel base, 0.5 m/s at full duty), a 0.1 s
    /// motor time constant, 2 % speed noise, one frame of latency, no deadband and equal
    /// wheels.
    fn default() -> Self {
        Self {
            wheel_base_m: 0.15,
            max_wheel_speed_m_s: 0.5,
            time_constant_s: 0.1,
            speed_noise: 0.02,
            latency_frames: 1,
            deadband_duty: 0.0,
            wheel_gain: [1.0, 1.0],
        }
    }
}

impl RobotParams {
    /// Checks every value; the error names the `robot.*` key.
    pub fn validate(&self) -> Result<(), SimError> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::new(key, format!("must be above 0, got {v}")))
            }
        };
        positive("robot.wheel_base_m", self.wheel_base_m)?;
        positive("robot.max_wheel_speed_m_s", self.max_wheel_speed_m_s)?;
        if !(self.time_constant_s.is_finite() && (0.0..=10.0).contains(&self.time_constant_s)) {
            return Err(SimError::new(
                "robot.time_constant_s",
                format!("must be in 0..=10 seconds, got {}", self.time_constant_s),
            ));
        }
        if !(self.speed_noise.is_finite() && (0.0..=1.0).contains(&self.speed_noise)) {
            return Err(SimError::new(
                "robot.speed_noise",
                format!("must be in 0..=1, got {}", self.speed_noise),
            ));
        }
        if !(self.deadband_duty.is_finite() && (0.0..1.0).contains(&self.deadband_duty)) {
            return Err(SimError::new(
                "robot.deadband_duty",
                format!("must be in 0..1, got {}", self.deadband_duty),
            ));
        }
        for g in self.wheel_gain {
            if !(g.is_finite() && (0.1..=10.0).contains(&g)) {
                return Err(SimError::new(
                    "robot.wheel_gain",
                    format!("each gain must be in 0.1..=10, got {g}"),
                ));
            }
        }
        if self.latency_frames > 1000 {
            return Err(SimError::new(
                "robot.latency_frames",
                format!("must be at most 1000, got {}", self.latency_frames),
            ));
        }
        Ok(())
    }
}

/// The robot: its pose, wheel speeds and pending commands.
#[derive(Clone, Debug)]
pub struct Robot {
    params: RobotParams,
    pose: Pose2,
    wheel_m_s: [f64; 2],
    pending: VecDeque<[f64; 2]>,
    rng: Pcg64,
}

/// One standard normal deviate (Box-Muller).
fn gaussian(rng: &mut Pcg64) -> f64 {
    let u1: f64 = rng.gen_range(f64::EPSILON..1.0);
    let u2: f64 = rng.gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The share of full speed a duty gives past a deadband: 0 up to `deadband`, then linear to
/// 1 at duty 1 (with the duty's sign).
fn effective_duty(duty: f64, deadband: f64) -> f64 {
    let magnitude = duty.abs();
    if magnitude <= deadband {
        0.0
    } else {
        duty.signum() * (magnitude - deadband) / (1.0 - deadband)
    }
}

impl Robot {
    /// A robot at rest at `pose`; `seed` drives the speed noise.
    pub fn new(params: RobotParams, pose: Pose2, seed: u64) -> Result<Self, SimError> {
        params.validate()?;
        Ok(Self {
            params,
            pose,
            wheel_m_s: [0.0; 2],
            pending: VecDeque::with_capacity(params.latency_frames + 1),
            rng: Pcg64::seed_from_u64(seed),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// Where the robot is (the axle's midpoint) and its heading.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Current (left, right) wheel speeds, m/s.
    pub fn wheel_speeds(&self) -> [f64; 2] {
        self.wheel_m_s
    }

    /// Current forward speed, m/s.
    pub fn forward_speed(&self) -> f64 {
        (self.wheel_m_s[0] + self.wheel_m_s[1]) / 2.0
    }

    /// Current turn rate, rad/s (positive = left).
    pub fn turn_rate(&self) -> f64 {
        (self.wheel_m_s[1] - self.wheel_m_s[0]) / self.params.wheel_base_m
    }

    /// Gives the motors the duty (`left`, `right`, each clamped to -1..=1; a non-finite value
    /// counts as 0) and moves the robot for `dt_s` seconds (a non-finite or negative `dt_s`
    /// moves nothing).
    pub fn step(&mut self, left: f64, right: f64, dt_s: f64) {
        let clean = |d: f64| {
            if d.is_finite() {
                d.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        };
        self.pending.push_back([clean(left), clean(right)]);
        let applied = if self.pending.len() > self.params.latency_frames {
            self.pending.pop_front().unwrap_or([0.0; 2])
        } else {
            [0.0; 2]
        };
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let p = self.params;
        let alpha = if p.time_constant_s > 0.0 {
            1.0 - (-dt_s / p.time_constant_s).exp()
        } else {
            1.0
        };
        for ((v, duty), gain) in self.wheel_m_s.iter_mut().zip(applied).zip(p.wheel_gain) {
            let mut target = effective_duty(duty, p.deadband_duty) * gain * p.max_wheel_speed_m_s;
            if p.speed_noise > 0.0 && duty != 0.0 {
                target *= 1.0 + p.speed_noise * gaussian(&mut self.rng);
            }
            *v += (target - *v) * alpha;
        }
        // Integrate with the speeds at the end of the step (the lag is fast next to a frame).
        let v = self.forward_speed();
        let w = self.turn_rate();
        let th = self.pose.heading_rad;
        let (dx, dy) = if (w * dt_s).abs() < 1e-9 {
            (v * dt_s * th.cos(), v * dt_s * th.sin())
        } else {
            let r = v / w;
            let th2 = th + w * dt_s;
            (r * (th2.sin() - th.sin()), -r * (th2.cos() - th.cos()))
        };
        self.pose = Pose2::new(
            self.pose.x + dx,
            self.pose.y + dy,
            wrap_angle(th + w * dt_s),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> RobotParams {
        RobotParams {
            speed_noise: 0.0,
            latency_frames: 0,
            ..RobotParams::default()
        }
    }

    #[test]
    fn full_duty_drives_straight_at_the_maximum_speed() {
        let mut r = Robot::new(quiet(), Pose2::new(0.0, 0.0, 0.0), 1).unwrap();
        for _ in 0..300 {
            r.step(1.0, 1.0, 0.01);
        }
        // 3 s at 0.5 m/s, less the lag's 0.1 s * 0.5 m/s.
        let p = r.pose();
        assert!((p.x - (1.5 - 0.05)).abs() < 0.01, "{p:?}");
        assert!(p.y.abs() < 1e-9 && p.heading_rad.abs() < 1e-9);
        assert!((r.forward_speed() - 0.5).abs() < 1e-6);
    }

    #[test]
    fn opposite_duty_turns_in_place_to_the_left() {
        let params = RobotParams {
            time_constant_s: 0.0,
            ..quiet()
        };
        let mut r = Robot::new(params, Pose2::new(1.0, 2.0, 0.0), 1).unwrap();
        // w = (0.25 - -0.25) / 0.15 rad/s for 0.5 s.
        for _ in 0..50 {
            r.step(-0.5, 0.5, 0.01);
        }
        let p = r.pose();
        assert!((p.heading_rad - 0.5 * 0.5 / 0.15).abs() < 1e-9, "{p:?}");
        assert!((p.x - 1.0).abs() < 1e-9 && (p.y - 2.0).abs() < 1e-9);
    }

    #[test]
    fn an_arc_has_the_mixed_radius() {
        let params = RobotParams {
            time_constant_s: 0.0,
            ..quiet()
        };
        let mut r = Robot::new(params, Pose2::new(0.0, 0.0, 0.0), 1).unwrap();
        // v = 0.2, w = 0.5 -> radius 0.4 m: a half turn ends at (0, 0.8).
        let b = params.wheel_base_m;
        let (l, rr) = ((0.2 - 0.5 * b / 2.0) / 0.5, (0.2 + 0.5 * b / 2.0) / 0.5);
        let steps = (std::f64::consts::PI / 0.5 / 0.01).round() as usize;
        for _ in 0..steps {
            r.step(l, rr, 0.01);
        }
        let p = r.pose();
        assert!(p.x.abs() < 0.01 && (p.y - 0.8).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn a_deadband_and_unequal_wheels_shape_the_speed() {
        let params = RobotParams {
            time_constant_s: 0.0,
            deadband_duty: 0.1,
            wheel_gain: [0.9, 1.1],
            ..quiet()
        };
        let mut r = Robot::new(params, Pose2::new(0.0, 0.0, 0.0), 1).unwrap();
        r.step(0.1, -0.1, 0.01);
        assert_eq!(r.wheel_speeds(), [0.0, 0.0]);
        // Duty 0.55 is half-way from the deadband to full: half speed, times each gain.
        r.step(0.55, -0.55, 0.01);
        let [left, right] = r.wheel_speeds();
        assert!((left - 0.5 * 0.9 * 0.5).abs() < 1e-12, "{left}");
        assert!((right + 0.5 * 1.1 * 0.5).abs() < 1e-12, "{right}");
        for bad in [
            RobotParams {
                deadband_duty: 1.0,
                ..quiet()
            },
            RobotParams {
                wheel_gain: [1.0, f64::NAN],
                ..quiet()
            },
        ] {
            assert!(Robot::new(bad, Pose2::new(0.0, 0.0, 0.0), 1).is_err());
        }
    }

    #[test]
    fn latency_delays_the_command_by_whole_steps() {
        let params = RobotParams {
            time_constant_s: 0.0,
            latency_frames: 3,
            ..quiet()
        };
        let mut r = Robot::new(params, Pose2::new(0.0, 0.0, 0.0), 1).unwrap();
        for _ in 0..3 {
            r.step(1.0, 1.0, 0.1);
            assert_eq!(r.forward_speed(), 0.0);
        }
        r.step(0.0, 0.0, 0.1);
        assert!((r.forward_speed() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn noise_is_seeded_and_bad_values_are_refused() {
        let params = RobotParams {
            speed_noise: 0.1,
            ..RobotParams::default()
        };
        let run = |seed| {
            let mut r = Robot::new(params, Pose2::new(0.0, 0.0, 0.0), seed).unwrap();
            for _ in 0..100 {
                r.step(0.6, 0.6, 0.033);
            }
            r.pose()
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4), run(5));
        // Garbage duty or time moves nothing badly.
        let mut r = Robot::new(quiet(), Pose2::new(0.0, 0.0, 0.0), 1).unwrap();
        r.step(f64::NAN, f64::INFINITY, 0.1);
        r.step(0.0, 0.0, f64::NAN);
        assert!(r.pose().x.is_finite() && r.forward_speed() == 0.0);
        for bad in [
            RobotParams {
                wheel_base_m: 0.0,
                ..quiet()
            },
            RobotParams {
                time_constant_s: -1.0,
                ..quiet()
            },
            RobotParams {
                speed_noise: f64::NAN,
                ..quiet()
            },
        ] {
            assert!(Robot::new(bad, Pose2::new(0.0, 0.0, 0.0), 1).is_err());
        }
    }
}
