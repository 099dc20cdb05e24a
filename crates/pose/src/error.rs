//! The pose crate's settings problems: a camera or pose-model value out of its range is a
//! `follower_core::ConfigIssue` named by its key in the configuration file (`camera.k1`,
//! `pose.bearing_table`, `marker.size_m`).

pub use follower_core::ConfigIssue;
