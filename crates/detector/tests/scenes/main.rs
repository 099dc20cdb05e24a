//! The detector on rendered scenes: one test binary with one module per area, each frame
//! drawn by `follower-scene` with its exact ground truth. Nothing here runs the `follower`
//! binary or reads files other than the shipped classifier model.
//!
//! `cargo test -p follower-detector --test scenes` (the ignored sweeps:
//! `cargo test --release -p follower-detector --test scenes -- --ignored`).

mod accuracy;
mod classifier_shipped;
mod degradation;
mod hough;
mod recognition;
mod robustness;
mod support;
