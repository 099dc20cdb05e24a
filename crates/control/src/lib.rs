//! # follower-control
//!
//! What happens between "the marker is there" and "turn the wheels", with no I/O and no clock
//! of its own (every call takes the time, so the same code runs live, in dry-run, in the
//! simulator and under `follower step`):
//!
//! - [`track`]: a constant-velocity Kalman tracker of the marker's image position, distance and
//!   bearing; it predicts through short misses, says when the target is lost, and suggests the
//!   region of the next frame the detector should search;
//! - [`control`]: the control law: the target's own speed and turn (the tracker's rates plus
//!   the robot's own motion, estimated through a model of its motors) fed forward, a PID on
//!   the distance error and on the bearing, braking within the robot's acceleration so it
//!   stops at the follow distance, back away (or hold) when too near, turn in place when the
//!   bearing is large, stop when too close or lost, then optionally search by rotating
//!   slowly.
//!
//! Both return body velocities (m/s, rad/s); the motor crate mixes, shapes and applies them.

#![warn(missing_docs)]

pub mod control;
pub mod error;
pub mod kalman;
pub mod track;

pub use control::{
    CloseBehaviour, ControlConfig, ControlInput, ControlOutput, Controller, Mode, PidGains,
    RobotModel, Target,
};
pub use follower_core::ConfigIssue;
pub use track::{Observation, Outcome, Region, TrackEstimate, TrackState, Tracker, TrackerConfig};
