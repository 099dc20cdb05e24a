//! The rendered scenes `cli_track` hands to the binary: the genuine marker placed by the
//! pixel its centre projects to, over clutter, drawn by `follower-scene`.

use follower_scene::{Background, Camera, Effects, MarkerPose, PlacedTarget, Scene, Target};

/// One scene: the genuine 96 mm marker with a 1-unit paper margin at a pose over clutter of
/// density 1, with effects and a seed, seen by the default 640 x 480 camera.
#[derive(Clone, Debug)]
pub struct Case {
    /// Where the marker is.
    pub pose: MarkerPose,
    /// Degradations.
    pub effects: Effects,
    /// Scene seed (clutter and noise).
    pub seed: u64,
}

impl Case {
    /// The 96 mm marker at `pose`, sharp, seed 1.
    pub fn marker(pose: MarkerPose) -> Self {
        Self {
            pose,
            effects: Effects::none(),
            seed: 1,
        }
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
                0.096 / 8.0,
            ))
            .with_effects(self.effects)
            .with_seed(self.seed)
    }
}

/// The pose whose anchor (the marker's centre) projects to pixel (`u`, `v`) of the default
/// camera at `distance_m`, facing the camera; from the pose convention of
/// `follower_scene::pose`: `u = cx + fx tan(b)`, `v = cy - fy tan(el) / cos(b)`.
pub fn pose_at_pixel(distance_m: f64, u: f64, v: f64) -> MarkerPose {
    MarkerPose::at_pixel(&Camera::default(), distance_m, u, v)
}
