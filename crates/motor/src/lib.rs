//! # follower-motor
//!
//! The vocabulary that the rest of `follower` uses to talk to motors, and nothing more yet:
//!
//! - [`DifferentialCommand`]: a left/right duty pair in -1..=1, validated on construction;
//! - [`MotorDriver`]: the one trait every motor backend will implement;
//! - [`MotorError`]: what can go wrong.
//!
//! **Not here yet:** the rppal GPIO/PWM backends (L298N, TB6612FNG and DRV8833 wiring
//! profiles), the mock driver that records every command, differential-drive mixing, ramping,
//! deadband, and the safety layer (stop on drop, on panic, on a stale command) all arrive with
//! the later motor issue. No code in this crate drives a motor today.
//!
//! ```
//! use follower_motor::DifferentialCommand;
//! let cmd = DifferentialCommand::new(0.5, 1.7).unwrap();
//! assert_eq!((cmd.left(), cmd.right()), (0.5, 1.0)); // clamped to the duty range
//! assert!(DifferentialCommand::new(f64::NAN, 0.0).is_err());
//! assert!(DifferentialCommand::STOP.is_stop());
//! ```

use thiserror::Error;

/// One side of a differential drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The left wheel or track.
    Left,
    /// The right wheel or track.
    Right,
}

impl std::fmt::Display for Side {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Side::Left => "left",
            Side::Right => "right",
        })
    }
}

/// Duty for the two sides of a differential drive, each in -1..=1 (positive drives forward).
///
/// The fields are private so that every value in circulation is finite and in range: build
/// one with [`DifferentialCommand::new`] or use [`DifferentialCommand::STOP`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DifferentialCommand {
    left: f64,
    right: f64,
}

impl DifferentialCommand {
    /// Both sides at zero duty.
    pub const STOP: DifferentialCommand = DifferentialCommand {
        left: 0.0,
        right: 0.0,
    };

    /// A command with each duty clamped to -1..=1. A NaN or infinite duty is rejected with
    /// [`MotorError::InvalidDuty`] (an infinity is a bug upstream, not a request for full
    /// speed). `-0.0` is stored as `0.0`.
    pub fn new(left: f64, right: f64) -> Result<Self, MotorError> {
        let check = |side, value: f64| {
            if value.is_finite() {
                Ok(value.clamp(-1.0, 1.0) + 0.0)
            } else {
                Err(MotorError::InvalidDuty { side, value })
            }
        };
        Ok(Self {
            left: check(Side::Left, left)?,
            right: check(Side::Right, right)?,
        })
    }

    /// Left duty, -1..=1.
    pub fn left(&self) -> f64 {
        self.left
    }

    /// Right duty, -1..=1.
    pub fn right(&self) -> f64 {
        self.right
    }

    /// True when both duties are zero.
    pub fn is_stop(&self) -> bool {
        self.left == 0.0 && self.right == 0.0
    }
}

impl Default for DifferentialCommand {
    /// [`DifferentialCommand::STOP`].
    fn default() -> Self {
        Self::STOP
    }
}

/// A motor backend: something that turns duty commands into wheel motion.
pub trait MotorDriver {
    /// Applies `cmd` until the next call.
    fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError>;

    /// Stops both sides. The default applies [`DifferentialCommand::STOP`].
    fn stop(&mut self) -> Result<(), MotorError> {
        self.apply(DifferentialCommand::STOP)
    }
}

impl<D: MotorDriver + ?Sized> MotorDriver for Box<D> {
    fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
        (**self).apply(cmd)
    }

    fn stop(&mut self) -> Result<(), MotorError> {
        (**self).stop()
    }
}

/// Why a command could not be built or applied.
#[derive(Debug, Error)]
pub enum MotorError {
    /// A duty that is NaN or infinite.
    #[error("{side} duty must be a finite number, got {value}")]
    InvalidDuty {
        /// Which side.
        side: Side,
        /// The rejected value.
        value: f64,
    },
    /// The backend failed to apply a command.
    #[error("motor driver {driver}: {message}")]
    Driver {
        /// Name of the backend.
        driver: String,
        /// What failed.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructor_clamps_and_rejects_non_finite() {
        let c = DifferentialCommand::new(0.25, -0.75).unwrap();
        assert_eq!((c.left(), c.right()), (0.25, -0.75));
        let c = DifferentialCommand::new(-3.0, 2.0).unwrap();
        assert_eq!((c.left(), c.right()), (-1.0, 1.0));
        let c = DifferentialCommand::new(-0.0, 0.0).unwrap();
        assert!(c.is_stop());
        assert!(c.left().is_sign_positive());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(
                DifferentialCommand::new(bad, 0.0),
                Err(MotorError::InvalidDuty {
                    side: Side::Left,
                    ..
                })
            ));
            assert!(matches!(
                DifferentialCommand::new(0.0, bad),
                Err(MotorError::InvalidDuty {
                    side: Side::Right,
                    ..
                })
            ));
        }
        assert_eq!(DifferentialCommand::default(), DifferentialCommand::STOP);
    }

    #[test]
    fn default_stop_applies_a_zero_command() {
        struct Last(Option<DifferentialCommand>);
        impl MotorDriver for Last {
            fn apply(&mut self, cmd: DifferentialCommand) -> Result<(), MotorError> {
                self.0 = Some(cmd);
                Ok(())
            }
        }
        let mut d = Last(None);
        d.apply(DifferentialCommand::new(0.5, 0.5).unwrap())
            .unwrap();
        assert_eq!(d.0.map(|c| c.left()), Some(0.5));
        d.stop().unwrap();
        assert_eq!(d.0, Some(DifferentialCommand::STOP));
        let mut boxed: Box<dyn MotorDriver> = Box::new(d);
        boxed.stop().unwrap();
        let e = MotorError::InvalidDuty {
            side: Side::Right,
            value: f64::NAN,
        };
        assert_eq!(e.to_string(), "right duty must be a finite number, got NaN");
    }
}
