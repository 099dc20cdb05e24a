//! The pose on rendered scenes: one test binary (one module per area), each frame drawn by
//! `follower-scene` with its exact ground truth and detected by `follower-detector`'s default
//! detector; nothing here runs the `follower` binary.
//!
//! `cargo test --release -p follower-pose --test scenes -- --nocapture` prints the tables.

mod accuracy;

use follower_detector::{Detection, Detector, DetectorConfig};
use follower_scene::{
    Background, Camera, Effects, MarkerPose, PlacedTarget, Rendered, Scene, Target, TargetTruth,
};

/// Side of the default printed marker, metres (12 mm unit).
pub const MARKER_M: f64 = 0.096;

/// Side of the large print used from 3 m on, metres (25 mm unit).
pub const LARGE_MARKER_M: f64 = 0.2;

/// One scene: the genuine marker with a 1-unit paper margin at a pose over clutter of
/// density 1, with effects and a seed, seen by the default 640 x 480 camera (fx = fy = 604).
#[derive(Clone, Debug)]
pub struct Case {
    /// Short name for failure messages.
    pub name: String,
    /// Where the marker is.
    pub pose: MarkerPose,
    /// The marker's side, metres.
    pub side_m: f64,
    /// Degradations.
    pub effects: Effects,
    /// Scene seed (clutter and noise).
    pub seed: u64,
}

impl Case {
    /// The 96 mm marker at `pose`, sharp, seed 1.
    pub fn marker(name: impl Into<String>, pose: MarkerPose) -> Self {
        Self {
            name: name.into(),
            pose,
            side_m: MARKER_M,
            effects: Effects::none(),
            seed: 1,
        }
    }

    /// The same case with a marker of side `side_m`.
    pub fn side(mut self, side_m: f64) -> Self {
        self.side_m = side_m;
        self
    }

    /// The same case with `effects`.
    pub fn effects(mut self, effects: Effects) -> Self {
        self.effects = effects;
        self
    }

    /// The same case with `seed`.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// The scene.
    pub fn scene(&self) -> Scene {
        Scene::default()
            .with_background(Background::Clutter { density: 1.0 })
            .with_target(PlacedTarget::new(
                Target::marker().with_margin(1.0),
                self.pose,
                self.side_m / 8.0,
            ))
            .with_effects(self.effects)
            .with_seed(self.seed)
    }

    /// Everything that defines the scene, for failure messages.
    pub fn describe(&self) -> String {
        let p = &self.pose;
        format!(
            "[{}] side {:.3} m at d {} m bearing {} elev {} yaw {} pitch {} roll {}, seed {}{}",
            self.name,
            self.side_m,
            p.distance_m,
            p.bearing_deg,
            p.elevation_deg,
            p.yaw_deg,
            p.pitch_deg,
            p.roll_deg,
            self.seed,
            if self.effects == Effects::none() {
                ""
            } else {
                ", with effects"
            }
        )
    }
}

/// Runs a fresh default detector on `frame`.
pub fn detect(frame: &Rendered) -> Option<Detection> {
    Detector::new(DetectorConfig::default())
        .expect("the default config is valid")
        .detect(&frame.image.view())
}

/// The truth of the scene's only target.
pub fn truth(frame: &Rendered) -> &TargetTruth {
    frame.truth.first().expect("one target in the scene")
}

/// The pose whose anchor (the marker's centre) projects to pixel (`u`, `v`) of the default
/// camera at `distance_m`, facing the camera; from the pose convention of
/// `follower_scene::pose`: `u = cx + fx tan(b)`, `v = cy - fy tan(el) / cos(b)`.
pub fn pose_at_pixel(distance_m: f64, u: f64, v: f64) -> MarkerPose {
    MarkerPose::at_pixel(&Camera::default(), distance_m, u, v)
}
