//! Drive shaping: pure, deterministic pieces between "what the controller wants" and "what the
//! driver board gets". Time is always passed in, never read, so every piece is unit-tested
//! with literal numbers.
//!
//! - [`Mixer`]: (linear m/s, angular rad/s) -> left/right duty, saturated so the turn ratio
//!   (and so the path's curvature) is kept;
//! - [`SlewLimiter`]: at most `rate` duty per second of change (a faster `brake` rate where
//!   a wheel slows down), along a straight line in (left, right) space so a ramp does not
//!   bend the path either;
//! - [`DutyRange`]: deadband compensation (the minimum duty that moves a wheel) and the
//!   maximum duty, as one affine map of 0..1 onto `min..max`;
//! - [`Shaper`]: the stateful pipeline that [`crate::safety::MotorGuard`] runs: slew limit,
//!   reversal through zero (with a dwell at zero), duty range, and duplicate-write skipping.

use std::time::Duration;

use crate::{DifferentialCommand, MotorError, Side};

/// Differential-drive mixing: wheel speeds from body velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mixer {
    wheel_base_m: f64,
    max_wheel_speed_m_s: f64,
}

impl Mixer {
    /// A mixer for wheels `wheel_base_m` apart whose full duty drives a wheel at
    /// `max_wheel_speed_m_s`. Both must be finite and positive, else
    /// [`MotorError::InvalidGeometry`].
    pub fn new(wheel_base_m: f64, max_wheel_speed_m_s: f64) -> Result<Self, MotorError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(wheel_base_m) || !ok(max_wheel_speed_m_s) {
            return Err(MotorError::InvalidGeometry {
                wheel_base_m,
                max_wheel_speed_m_s,
            });
        }
        Ok(Self {
            wheel_base_m,
            max_wheel_speed_m_s,
        })
    }

    /// Left/right duty for a forward speed `linear` (m/s) and a turn rate `angular` (rad/s,
    /// positive = counter-clockwise seen from above = turning left).
    ///
    /// Wheel speeds are `linear -/+ angular * wheel_base / 2`, divided by the maximum wheel
    /// speed. When either exceeds 1, both are scaled by the same factor, so the ratio between
    /// them (the turn radius) is what was asked for and only the speed is lower.
    pub fn mix(&self, linear: f64, angular: f64) -> Result<DifferentialCommand, MotorError> {
        if !linear.is_finite() || !angular.is_finite() {
            return Err(MotorError::InvalidVelocity { linear, angular });
        }
        let half_turn = angular * self.wheel_base_m / 2.0;
        let mut left = (linear - half_turn) / self.max_wheel_speed_m_s;
        let mut right = (linear + half_turn) / self.max_wheel_speed_m_s;
        let peak = left.abs().max(right.abs());
        if peak > 1.0 {
            left /= peak;
            right /= peak;
        }
        DifferentialCommand::new(left, right)
    }
}

/// Rate limit on duty changes, in duty units per second (1.0 = from stop to full in 1 s):
/// one rate for a wheel speeding up, another (at least as fast) for a wheel slowing down
/// towards zero or reversing (which passes zero first).
///
/// ```
/// use std::time::Duration;
/// use follower_motor::shaping::SlewLimiter;
/// let ramp = SlewLimiter::with_brake(1.0, 2.0);
/// let tick = Duration::from_millis(100);
/// // Speeding up: 0.1 per 100 ms.
/// assert_eq!(ramp.step((0.5, 0.5), (1.0, 1.0), tick), (0.6, 0.6));
/// // Slowing down: 0.2 per 100 ms.
/// assert_eq!(ramp.step((0.5, 0.5), (0.0, 0.0), tick), (0.3, 0.3));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlewLimiter {
    rate_per_s: f64,
    brake_per_s: f64,
}

/// A rate, with NaN or one not positive taken as unlimited.
fn rate_or_unlimited(rate_per_s: f64) -> f64 {
    if rate_per_s > 0.0 {
        rate_per_s
    } else {
        f64::INFINITY
    }
}

impl SlewLimiter {
    /// A limiter allowing `rate_per_s` duty per second either way; `f64::INFINITY` means
    /// unlimited. A rate that is NaN or not positive is treated as unlimited too (the config
    /// layer rejects those before they get here).
    pub fn new(rate_per_s: f64) -> Self {
        Self::with_brake(rate_per_s, rate_per_s)
    }

    /// A limiter allowing `rate_per_s` duty per second where a wheel speeds up, and
    /// `brake_per_s` (never below `rate_per_s`) where it slows down towards zero or reverses.
    pub fn with_brake(rate_per_s: f64, brake_per_s: f64) -> Self {
        let rate_per_s = rate_or_unlimited(rate_per_s);
        Self {
            rate_per_s,
            brake_per_s: rate_or_unlimited(brake_per_s).max(rate_per_s),
        }
    }

    /// The rate for a wheel speeding up, duty per second.
    pub fn rate_per_s(&self) -> f64 {
        self.rate_per_s
    }

    /// The rate for a wheel slowing down, duty per second.
    pub fn brake_per_s(&self) -> f64 {
        self.brake_per_s
    }

    /// The rate that applies to one wheel going from `from` to `to`: braking while it slows
    /// down, or reverses (which passes through zero first, where the next step starts).
    fn rate_for(&self, from: f64, to: f64) -> f64 {
        if follower_core::ramp::slows_down(from, to) {
            self.brake_per_s
        } else {
            self.rate_per_s
        }
    }

    /// The next value after `dt` going from `current` toward `target`. The step is along the
    /// straight line from `current` to `target`, limited so that neither side moves more
    /// than its rate times `dt`: both sides arrive together.
    pub fn step(&self, current: (f64, f64), target: (f64, f64), dt: Duration) -> (f64, f64) {
        if self.rate_per_s.is_infinite() {
            return target;
        }
        let dt = dt.as_secs_f64();
        let (dl, dr) = (target.0 - current.0, target.1 - current.1);
        // The fraction of the way each side may go this step; the smaller one binds.
        let fraction = |d: f64, from: f64, to: f64| {
            if d == 0.0 {
                f64::INFINITY
            } else {
                self.rate_for(from, to) * dt / d.abs()
            }
        };
        let k = fraction(dl, current.0, target.0).min(fraction(dr, current.1, target.1));
        if k >= 1.0 {
            return target;
        }
        (current.0 + dl * k, current.1 + dr * k)
    }
}

/// The duty a motor actually gets: zero stays zero, any other magnitude in 0..=1 is mapped
/// linearly onto `min_duty..=max_duty`.
///
/// `min_duty` is deadband compensation: the smallest duty that overcomes static friction, so
/// a small request still moves the wheel. `max_duty` caps the output (for a motor rated below
/// the supply voltage, or a gentler robot) without flattening commands near full: the map is
/// a scale, not a clamp, so the ordering of commands survives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DutyRange {
    min_duty: f64,
    max_duty: f64,
}

impl DutyRange {
    /// The identity map (no deadband, full duty allowed).
    pub const FULL: DutyRange = DutyRange {
        min_duty: 0.0,
        max_duty: 1.0,
    };

    /// A range `min_duty..=max_duty`; needs `0 <= min_duty < max_duty <= 1`. Returns `None`
    /// otherwise (the config layer reports which bound is wrong).
    pub fn new(min_duty: f64, max_duty: f64) -> Option<Self> {
        (min_duty >= 0.0 && min_duty < max_duty && max_duty <= 1.0)
            .then_some(Self { min_duty, max_duty })
    }

    /// The hardware duty for a logical duty `x` in -1..=1 (sign kept).
    pub fn map(&self, x: f64) -> f64 {
        if x == 0.0 {
            return 0.0;
        }
        let magnitude = x.abs().min(1.0);
        (self.min_duty + (self.max_duty - self.min_duty) * magnitude).copysign(x)
    }
}

/// Settings of the [`Shaper`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapingConfig {
    /// Ramp limit (duty per second).
    pub slew: SlewLimiter,
    /// Deadband and maximum duty.
    pub range: DutyRange,
    /// How long a side that reverses stays at zero before driving the other way.
    pub reversal_dwell: Duration,
}

impl Default for ShapingConfig {
    /// No ramp limit, full duty range, 20 ms at zero on a reversal.
    fn default() -> Self {
        Self {
            slew: SlewLimiter::new(f64::INFINITY),
            range: DutyRange::FULL,
            reversal_dwell: Duration::from_millis(20),
        }
    }
}

/// What one [`Shaper::step`] produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shaped {
    /// The hardware duty to write, or `None` when it equals the last write (skipped).
    pub write: Option<DifferentialCommand>,
    /// True when the output has reached the target: no further steps are needed until a new
    /// target arrives. While false, the caller must step again (the guard does, every tick).
    pub settled: bool,
}

/// Per-side memory for "reversals pass through zero".
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct ReversalState {
    /// Sign (-1, 0, 1) of the last non-zero output; 0 before any.
    last_sign: i8,
    /// When the output became zero (None while it is non-zero).
    zero_since: Option<Duration>,
}

/// The stateful shaping pipeline: target duty in, hardware duty out.
///
/// Per step: the logical output ramps toward the target ([`SlewLimiter`]); a side whose sign
/// would flip is held at exactly zero first, for at least one write and at least
/// `reversal_dwell`; the result is mapped through [`DutyRange`]; a write equal to the previous
/// one is skipped.
#[derive(Clone, Debug)]
pub struct Shaper {
    config: ShapingConfig,
    /// Logical (pre-range) output, -1..=1 per side.
    current: (f64, f64),
    reversal: [ReversalState; 2],
    last_time: Option<Duration>,
    last_written: Option<DifferentialCommand>,
}

fn sign(x: f64) -> i8 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

impl Shaper {
    /// A shaper at rest that has written nothing yet.
    pub fn new(config: ShapingConfig) -> Self {
        Self {
            config,
            current: (0.0, 0.0),
            reversal: [ReversalState::default(); 2],
            last_time: None,
            last_written: None,
        }
    }

    /// The settings.
    pub fn config(&self) -> &ShapingConfig {
        &self.config
    }

    /// The last hardware duty written (through [`Shaper::step`] or [`Shaper::force_stop`]).
    pub fn last_written(&self) -> Option<DifferentialCommand> {
        self.last_written
    }

    /// One step toward `target` at time `now` (any monotonic origin).
    ///
    /// The ramp only counts time spent ramping: the first step after the shaper settled (or
    /// was force-stopped) has `dt = 0`, so a new target after a long pause ramps from the
    /// next step on instead of jumping.
    pub fn step(&mut self, target: DifferentialCommand, now: Duration) -> Shaped {
        let dt = self
            .last_time
            .map_or(Duration::ZERO, |t| now.saturating_sub(t));
        self.last_time = Some(now);
        let goal = (target.left(), target.right());
        let (mut left, mut right) = self.config.slew.step(self.current, goal, dt);

        let mut holding = false;
        for side in Side::BOTH {
            let value = match side {
                Side::Left => &mut left,
                Side::Right => &mut right,
            };
            let state = &mut self.reversal[side_index(side)];
            let s = sign(*value);
            if s == 0 {
                state.zero_since.get_or_insert(now);
            } else if state.last_sign == 0 || state.last_sign == s {
                state.last_sign = s;
                state.zero_since = None;
            } else {
                // A reversal: zero first, for at least one write and the dwell.
                let since = *state.zero_since.get_or_insert(now);
                let dwelt = now.saturating_sub(since) >= self.config.reversal_dwell;
                if dwelt && since != now {
                    state.last_sign = s;
                    state.zero_since = None;
                } else {
                    *value = 0.0;
                    holding = true;
                }
            }
        }
        self.current = (left, right);

        let range = self.config.range;
        let out = DifferentialCommand::new(range.map(left), range.map(right))
            .unwrap_or(DifferentialCommand::STOP);
        let settled = !holding && self.current == goal;
        if settled {
            self.last_time = None;
        }
        let write = (self.last_written != Some(out)).then_some(out);
        self.last_written = Some(out);
        Shaped { write, settled }
    }

    /// Records an immediate stop written outside the ramp (a safety stop): the logical output
    /// jumps to zero and the next command ramps up from there. Returns true when the driver
    /// still needs the stop written (the last write was not already a stop).
    pub fn force_stop(&mut self, now: Duration) -> bool {
        self.current = (0.0, 0.0);
        self.last_time = None;
        for state in &mut self.reversal {
            state.zero_since.get_or_insert(now);
        }
        let needed = self.last_written != Some(DifferentialCommand::STOP);
        self.last_written = Some(DifferentialCommand::STOP);
        needed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(l: f64, r: f64) -> DifferentialCommand {
        DifferentialCommand::new(l, r).unwrap()
    }

    fn ms(v: u64) -> Duration {
        Duration::from_millis(v)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn mixer_straight_turn_and_spin() {
        // wheel base 0.2 m, full duty = 0.5 m/s.
        let m = Mixer::new(0.2, 0.5).unwrap();
        let c = m.mix(0.25, 0.0).unwrap();
        assert_eq!((c.left(), c.right()), (0.5, 0.5));
        // 0.25 m/s and 1 rad/s: wheels at 0.25 -/+ 0.1 = 0.15 / 0.35 m/s -> 0.3 / 0.7 duty.
        let c = m.mix(0.25, 1.0).unwrap();
        assert!(close(c.left(), 0.3) && close(c.right(), 0.7), "{c:?}");
        // Spin in place, 2 rad/s: -/+ 0.2 m/s -> -0.4 / 0.4.
        let c = m.mix(0.0, 2.0).unwrap();
        assert!(close(c.left(), -0.4) && close(c.right(), 0.4), "{c:?}");
        assert!(m.mix(f64::NAN, 0.0).is_err());
        assert!(m.mix(0.0, f64::INFINITY).is_err());
        assert!(Mixer::new(0.0, 0.5).is_err());
        assert!(Mixer::new(0.2, -1.0).is_err());
    }

    #[test]
    fn mixer_saturation_keeps_the_turn_ratio() {
        let m = Mixer::new(0.2, 0.5).unwrap();
        // 0.5 m/s and 2 rad/s: wheels 0.3 / 0.7 m/s -> 0.6 / 1.4 duty; the peak 1.4 scales
        // both to 0.6/1.4 = 0.428571.. and 1.0. The ratio 0.6 : 1.4 = 3 : 7 survives.
        let c = m.mix(0.5, 2.0).unwrap();
        assert!(close(c.right(), 1.0));
        assert!(close(c.left(), 3.0 / 7.0), "{c:?}");
        assert!(close(c.left() / c.right(), 0.6 / 1.4));
        // Backwards and saturated: -1.0 m/s straight -> -2 -> both -1.
        let c = m.mix(-1.0, 0.0).unwrap();
        assert_eq!((c.left(), c.right()), (-1.0, -1.0));
        // A clamp would have given (0.6, 1.0) and turned tighter than asked.
        assert!(c.left() != 0.6);
    }

    #[test]
    fn braking_is_faster_and_each_side_keeps_its_own_rate() {
        let ramp = SlewLimiter::with_brake(1.0, 2.0);
        let tick = Duration::from_millis(100);
        let close =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12;
        // A reversal brakes towards zero at the braking rate.
        assert!(close(ramp.step((0.5, 0.5), (-0.5, -0.5), tick), (0.3, 0.3)));
        // From zero it is a start: the acceleration rate.
        assert!(close(
            ramp.step((0.0, 0.0), (-0.5, -0.5), tick),
            (-0.1, -0.1)
        ));
        // Left slows (0.2 of 0.3 allowed), right speeds up (0.1 of 0.3): the slower side
        // binds, and both go a third of the way, along the straight line.
        assert!(close(ramp.step((0.5, 0.2), (0.2, 0.5), tick), (0.4, 0.3)));
        // A braking rate below the acceleration rate is raised to it.
        assert_eq!(SlewLimiter::with_brake(2.0, 1.0).brake_per_s(), 2.0);
    }

    #[test]
    fn slew_limits_along_a_straight_line() {
        let s = SlewLimiter::new(2.0); // 2 duty per second = 0.02 per 10 ms
        let (l, r) = s.step((0.0, 0.0), (1.0, 0.5), ms(10));
        // The bigger change (left, 1.0) gets 0.02; the right gets half of that.
        assert!(close(l, 0.02) && close(r, 0.01), "{l} {r}");
        // Close enough: lands on the target exactly.
        assert_eq!(s.step((0.99, 0.5), (1.0, 0.5), ms(10)), (1.0, 0.5));
        // Decelerating is limited the same way.
        let (l, r) = s.step((1.0, 1.0), (0.0, 0.0), ms(100));
        assert!(close(l, 0.8) && close(r, 0.8));
        // Unlimited and nonsense rates jump.
        assert_eq!(
            SlewLimiter::new(f64::INFINITY).step((0.0, 0.0), (1.0, -1.0), ms(0)),
            (1.0, -1.0)
        );
        assert_eq!(
            SlewLimiter::new(-3.0).step((0.0, 0.0), (1.0, -1.0), ms(1)),
            (1.0, -1.0)
        );
    }

    #[test]
    fn duty_range_deadband_and_maximum() {
        let d = DutyRange::new(0.2, 0.8).unwrap();
        assert_eq!(d.map(0.0), 0.0);
        assert!(close(d.map(1.0), 0.8));
        assert!(close(d.map(-1.0), -0.8));
        // 0.5 -> 0.2 + 0.6 * 0.5 = 0.5; 0.01 -> 0.206 (still enough to move the wheel).
        assert!(close(d.map(0.5), 0.5));
        assert!(close(d.map(0.01), 0.206));
        assert!(close(d.map(-0.25), -0.35));
        assert_eq!(DutyRange::FULL.map(0.37), 0.37);
        assert!(DutyRange::new(0.5, 0.5).is_none());
        assert!(DutyRange::new(-0.1, 1.0).is_none());
        assert!(DutyRange::new(0.0, 1.2).is_none());
        assert!(DutyRange::new(f64::NAN, 1.0).is_none());
    }

    #[test]
    fn shaper_ramps_then_settles_and_skips_duplicates() {
        let mut s = Shaper::new(ShapingConfig {
            slew: SlewLimiter::new(1.0), // 0.1 per 100 ms
            reversal_dwell: ms(0),
            range: DutyRange::FULL,
        });
        let target = cmd(0.3, 0.3);
        let first = s.step(target, ms(0));
        // dt = 0 on the first step: nothing moves yet, and the first write is a stop.
        assert_eq!(first.write, Some(DifferentialCommand::STOP));
        assert!(!first.settled);
        let mut seen = vec![];
        for t in [100, 200, 300, 400] {
            let out = s.step(target, ms(t));
            seen.push((out.write.map(|c| c.left()), out.settled));
        }
        assert!(close(seen[0].0.unwrap(), 0.1));
        assert!(close(seen[1].0.unwrap(), 0.2));
        assert!(close(seen[2].0.unwrap(), 0.3));
        assert!(seen[2].1, "settled once at the target");
        assert_eq!(seen[3], (None, true), "the same duty is not written twice");
    }

    #[test]
    fn shaper_reversal_passes_through_zero_with_dwell() {
        let mut s = Shaper::new(ShapingConfig {
            slew: SlewLimiter::new(f64::INFINITY),
            reversal_dwell: ms(50),
            range: DutyRange::FULL,
        });
        assert_eq!(s.step(cmd(0.5, 0.5), ms(0)).write, Some(cmd(0.5, 0.5)));
        // Left reverses, right keeps going: left is held at zero.
        let out = s.step(cmd(-0.5, 0.5), ms(10));
        assert_eq!(out.write, Some(cmd(0.0, 0.5)));
        assert!(!out.settled);
        // Still within the 50 ms dwell (since 10 ms): zero, not re-written.
        let out = s.step(cmd(-0.5, 0.5), ms(40));
        assert_eq!(out.write, None);
        assert!(!out.settled);
        // 60 ms - 10 ms >= 50 ms: now it reverses.
        let out = s.step(cmd(-0.5, 0.5), ms(60));
        assert_eq!(out.write, Some(cmd(-0.5, 0.5)));
        assert!(out.settled);
    }

    #[test]
    fn shaper_zero_dwell_still_writes_one_zero() {
        let mut s = Shaper::new(ShapingConfig {
            reversal_dwell: Duration::ZERO,
            ..ShapingConfig::default()
        });
        s.step(cmd(1.0, -1.0), ms(0));
        // Same instant: the zero must be written first, even with no dwell.
        assert_eq!(s.step(cmd(-1.0, 1.0), ms(5)).write, Some(cmd(0.0, 0.0)));
        assert_eq!(s.step(cmd(-1.0, 1.0), ms(5)).write, None);
        assert_eq!(s.step(cmd(-1.0, 1.0), ms(6)).write, Some(cmd(-1.0, 1.0)));
    }

    #[test]
    fn shaper_ramped_reversal_never_skips_zero() {
        // A slow ramp from +0.05 to -0.05 would step over zero in one 100 ms step
        // (rate 1.0/s => 0.1 per step); the zero is inserted anyway, and with a deadband the
        // hardware duty goes 0.24 -> 0 -> -0.24, never straight across.
        let mut s = Shaper::new(ShapingConfig {
            slew: SlewLimiter::new(1.0),
            reversal_dwell: ms(0),
            range: DutyRange::new(0.2, 1.0).unwrap(),
        });
        s.step(cmd(0.05, 0.05), ms(0));
        let w = s.step(cmd(0.05, 0.05), ms(100)).write.unwrap();
        assert!(close(w.left(), 0.24));
        // Settled at 0.05: the new target's first step has dt = 0 (no change).
        assert_eq!(s.step(cmd(-0.05, -0.05), ms(200)).write, None);
        let w = s.step(cmd(-0.05, -0.05), ms(300)).write.unwrap();
        assert!(w.is_stop(), "{w:?}");
        let w = s.step(cmd(-0.05, -0.05), ms(400)).write.unwrap();
        assert!(close(w.left(), -0.24), "{w:?}");
    }

    #[test]
    fn shaper_force_stop_resets_the_ramp() {
        let mut s = Shaper::new(ShapingConfig {
            slew: SlewLimiter::new(1.0),
            reversal_dwell: ms(0),
            range: DutyRange::FULL,
        });
        s.step(cmd(1.0, 1.0), ms(0));
        s.step(cmd(1.0, 1.0), ms(500));
        assert!(s.force_stop(ms(600)));
        assert!(!s.force_stop(ms(601)), "already stopped");
        // Ramps from zero again: nothing at the first step, 0.1 after 100 ms more.
        assert_eq!(s.step(cmd(1.0, 1.0), ms(701)).write, None);
        let w = s.step(cmd(1.0, 1.0), ms(801)).write.unwrap();
        assert!(close(w.left(), 0.1), "{w:?}");
        // After settling, a long pause does not count as ramp time.
        let mut s = Shaper::new(ShapingConfig {
            slew: SlewLimiter::new(1.0),
            ..ShapingConfig::default()
        });
        s.step(DifferentialCommand::STOP, ms(0));
        assert!(s.step(DifferentialCommand::STOP, ms(1)).settled);
        assert_eq!(s.step(cmd(1.0, 1.0), ms(10_000)).write, None);
        let w = s.step(cmd(1.0, 1.0), ms(10_050)).write.unwrap();
        assert!(close(w.left(), 0.05), "{w:?}");
    }
}
