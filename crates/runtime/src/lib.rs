//! # follower-runtime
//!
//! The follower daemon as a library: everything `follower run` and `follower step` do between
//! reading the configuration and moving a motor, with seams for the camera (a
//! `follower_capture::FrameSource`), the motors (a `follower_motor::MotorDriver`) and the
//! clock, so the whole daemon runs in-process in tests with a recorded source, the recording
//! mock and a fake clock. The binary only parses arguments, calls this crate and maps its
//! [`Error`] to an exit code.
//!
//! One module per job:
//!
//! * [`config`]: the TOML configuration file, every problem named by its full key;
//! * [`settings`]: the resolved [`Settings`] (the file's values, then plain [`Overrides`]);
//! * [`pipeline`]: perception (detector and pose) and guidance (tracker, control law,
//!   mixing), shared by the daemon, the bridge, the simulator and `detect --track`;
//! * [`clock`]: the [`Clock`] seam, the system's monotonic clock and a fake one;
//! * [`daemon`]: the threads and the control loop of `follower run`, and how a source and a
//!   driver are opened from the settings;
//! * [`bridge`]: the lockstep bridge behind `follower step`;
//! * [`live`]: what the loop publishes for the live view's web server (telemetry, camera
//!   frames) and the operator's STOP / RESUME coming back;
//! * [`error`]: the typed [`Error`].

#![warn(missing_docs)]

pub mod bridge;
pub mod clock;
pub mod config;
pub mod daemon;
pub mod error;
pub mod live;
pub mod pipeline;
pub mod settings;

pub use clock::{Clock, FakeClock, SystemClock};
pub use error::Error;
pub use settings::{Overrides, Settings};
