//! [`MotorError`]: everything that can go wrong in this crate, with structured fields.

use std::path::PathBuf;

use crate::plan::{PinKey, PlanIssue};
use crate::safety::HaltReason;
use crate::Side;

/// A boxed error from a pin implementation or an external backend, kept as the `source`.
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What a pin was being asked to do when it failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PinAction {
    /// Acquiring the pin or PWM channel from the operating system.
    Open,
    /// Driving a digital output high or low.
    Write,
    /// Setting a PWM duty cycle.
    SetDuty,
}

impl std::fmt::Display for PinAction {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            PinAction::Open => "open",
            PinAction::Write => "write",
            PinAction::SetDuty => "set the duty cycle of",
        })
    }
}

/// Why a command could not be built or applied, or a backend could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum MotorError {
    /// A duty that is NaN or infinite.
    #[error("{side} duty must be a finite number, got {value}")]
    InvalidDuty {
        /// Which side.
        side: Side,
        /// The rejected value.
        value: f64,
    },
    /// A (linear, angular) velocity that is NaN or infinite.
    #[error("velocity must be finite, got linear {linear} m/s, angular {angular} rad/s")]
    InvalidVelocity {
        /// Requested linear velocity, m/s.
        linear: f64,
        /// Requested angular velocity, rad/s.
        angular: f64,
    },
    /// Mixer geometry that is not finite and positive.
    #[error("wheel base ({wheel_base_m} m) and maximum wheel speed ({max_wheel_speed_m_s} m/s) must be positive")]
    InvalidGeometry {
        /// The wheel base given, m.
        wheel_base_m: f64,
        /// The maximum wheel speed given, m/s.
        max_wheel_speed_m_s: f64,
    },
    /// A pin plan that cannot be wired (clashes, missing pins, pins that do not exist).
    #[error("invalid pin plan: {}", issues.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    InvalidPlan {
        /// Every problem found, not only the first.
        issues: Vec<PlanIssue>,
    },
    /// A GPIO or PWM operation failed. The backend has already tried to stop every motor it
    /// still could; `all_stopped` says whether that worked for every pin.
    #[error("could not {action} BCM {bcm} ({key}); motors stopped: {}", if *all_stopped { "all" } else { "not all" })]
    Pin {
        /// The pin's role, e.g. `left.pwm_pin`.
        key: PinKey,
        /// Its BCM number.
        bcm: u8,
        /// What was being done.
        action: PinAction,
        /// True when every other pin reached its stop state after the failure.
        all_stopped: bool,
        /// The pin implementation's error.
        #[source]
        source: BoxError,
    },
    /// A backend outside this crate failed.
    #[error("motor driver {driver} failed")]
    Backend {
        /// Name of the backend.
        driver: &'static str,
        /// Its error.
        #[source]
        source: BoxError,
    },
    /// The mock's motor log could not be written or read.
    #[error("motor log {}", path.as_ref().map_or_else(|| "(stream)".to_string(), |p| p.display().to_string()))]
    LogIo {
        /// The log file, when it is a file.
        path: Option<PathBuf>,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A motor-log line that is not `{"t_ms": .., "left": .., "right": ..}`.
    #[error("motor log line {line} is not a motor record")]
    LogParse {
        /// 1-based line number.
        line: usize,
        /// The JSON error.
        #[source]
        source: serde_json::Error,
    },
    /// The guard has halted (emergency stop, panic, or a driver fault) and refuses commands.
    #[error("motors halted: {reason}")]
    Halted {
        /// Why.
        reason: HaltReason,
    },
    /// The guard's thread could not be started.
    #[error("could not start the motor safety thread")]
    Spawn(#[source] std::io::Error),
    /// The guard's thread is gone (it panicked); the motors were stopped if at all possible.
    #[error("the motor safety thread has exited")]
    GuardGone,
}

impl MotorError {
    /// Pin `p` could not be opened (every pin opened before it is stopped and released).
    pub fn pin_open(p: &crate::plan::PlannedPin, source: BoxError) -> Self {
        MotorError::Pin {
            key: p.key,
            bcm: p.bcm,
            action: PinAction::Open,
            all_stopped: true,
            source,
        }
    }
}
