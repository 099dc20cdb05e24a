//! # follower-sim
//!
//! The closed-loop simulator behind `follower sim` and the closed-loop tests, in simulated
//! time only (never the wall clock). It draws the robot's camera view with the scene renderer
//! (`follower-scene`) and moves a simulated robot from the motor duty the caller hands back:
//!
//! - [`world`]: floor-plan geometry of the robot, its camera and the marker, and the
//!   marker's [`follower_scene::MarkerPose`] as the robot's camera sees it;
//! - [`robot`]: the differential-drive robot (wheel base, motor lag, speed noise, command
//!   latency) moved by left/right duty;
//! - [`scenario`]: scenario files (duration, frame rate, robot, the marker's path,
//!   occlusions) and the shipped scenarios, embedded;
//! - [`closed_loop`]: one run's world: renders the camera view each frame and advances by one
//!   frame period given the motor duty;
//! - [`metrics`]: how well a run followed (the `follower sim` metrics);
//! - [`population`]: robots drawn from ranges and the scenarios of the robustness runs
//!   (`follower sim --population N`).
//!
//! The renderer is its own crate because everything that tests perception needs it (the
//! detector's and the pose's tests and benches, `follower render`), while only the closed
//! loop needs robots, scenarios and metrics: docs/architecture.md.

#![warn(missing_docs)]

pub mod closed_loop;
mod error;
pub mod metrics;
pub mod population;
pub mod robot;
pub mod scenario;
pub mod world;

pub use error::SimError;
