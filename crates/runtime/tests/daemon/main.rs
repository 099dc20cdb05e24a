//! The daemon in-process: the whole of `follower run` (perception, the control loop, the
//! motor guard's decisions) with an in-memory frame source, the recording mock motors and a
//! fake clock, stepped in simulated time by `follower_runtime::daemon::stepped::Stepper`.
//! Every time asserted is a simulated one; nothing sleeps. `threaded` also runs the
//! production threads and tokio loop in-process, asserting no times.

mod camera_errors;
mod dead_man;
mod faults;
mod lost_search;
mod phantom;
mod stale_camera;
mod statistics;
mod support;
mod threaded;
