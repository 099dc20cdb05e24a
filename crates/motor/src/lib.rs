//! # follower-motor
//!
//! Turns duty commands into wheel motion through a motor driver board, and keeps the robot
//! safe on its own, whatever its caller does.
//!
//! - [`command`]: [`DifferentialCommand`] (a left/right duty pair in -1..=1, validated) and
//!   [`Side`];
//! - [`driver`]: [`MotorDriver`], the one trait every backend implements, and [`StopMode`];
//! - [`shaping`]: differential-drive mixing, ramp (slew) limit, deadband compensation, maximum
//!   duty, reversal through zero, duplicate-write skipping — pure and deterministic;
//! - [`plan`]: board profiles (L298N, TB6612FNG, DRV8833) -> a validated pin plan (BCM pins,
//!   hardware PWM channels or software PWM, clashes, boot-high pins), checked without
//!   hardware;
//! - [`hbridge`]: the boards' truth tables over embedded-hal 1.0 pins;
//! - `rppal_backend` (cargo feature `rppal`, on by default): the Raspberry Pi adapter,
//!   through `/dev/gpiomem`, Pi only;
//! - `gpiocdev_backend` (cargo feature `gpiocdev`, on by default): the GPIO character device
//!   (uAPI v2) and PWM sysfs adapter, for every Pi and any other Linux board (the default
//!   `[motors] backend`);
//! - [`mock`]: the recording backend and the motor-log (JSON lines) reader;
//! - [`safety`]: [`MotorGuard`], the handle the daemon uses: a thread that owns the driver,
//!   shapes commands, and stops the motors on a stale command (dead-man), on drop, on panic,
//!   on an emergency stop (signals), and on a driver fault;
//! - [`guard_core`]: the guard's decisions (dead-man, ramp steps, halt) as a synchronous
//!   state machine driven by a time argument, shared by the guard's thread and fake-time
//!   callers;
//! - [`config`]: the `[motors]` table of `follower.toml` (see `docs/wiring.md`).
//!
//! ```
//! use std::time::Duration;
//! use follower_motor::{mock::MockDriver, DifferentialCommand, GuardConfig, MotorGuard};
//!
//! let mock = MockDriver::new();
//! let log = mock.log();
//! let guard = MotorGuard::spawn(mock, GuardConfig::default()).unwrap();
//! guard.send(DifferentialCommand::new(0.5, 0.5).unwrap()).unwrap();
//! while log.len() < 2 {
//!     std::thread::sleep(Duration::from_millis(1));
//! }
//! drop(guard); // the last line of the log is a stop
//! let records = log.records();
//! assert!(records.first().unwrap().is_stop() && records.last().unwrap().is_stop());
//! assert_eq!(records[1].left, 0.5);
//! ```

pub mod command;
pub mod config;
pub mod driver;
pub mod error;
#[cfg(feature = "gpiocdev")]
pub mod gpiocdev_backend;
pub mod guard_core;
pub mod hbridge;
pub mod mock;
pub mod plan;
#[cfg(feature = "rppal")]
pub mod rppal_backend;
pub mod safety;
pub mod shaping;

pub use command::{DifferentialCommand, Side};
pub use driver::{MotorDriver, StopMode};
pub use error::MotorError;
pub use safety::{EmergencyStop, GuardConfig, HaltReason, MotorGuard};
