//! Frames shared by the detector's benchmarks (`stages` and `hough`).

use follower_detector::GrayView;
use follower_scene::{Background, Effects, GrayImage, MarkerPose, PlacedTarget, Scene, Target};

/// Eight cluttered frames: the marker at 0.5..2.5 m, tilted and rolled, some blurred.
pub fn frames() -> Vec<GrayImage> {
    (0..8u64)
        .map(|i| {
            let d = 0.5 + 0.3 * i as f64;
            let pose = MarkerPose::at(d, -15.0 + 4.0 * i as f64, 3.0)
                .yaw(7.0 * i as f64)
                .roll(10.0 * i as f64 - 30.0);
            let target = PlacedTarget::new(Target::marker().with_margin(1.0), pose, 0.096 / 8.0);
            let effects = if i % 2 == 0 {
                Effects::typical()
            } else {
                Effects::typical().motion_blur(3.0, 20.0)
            };
            Scene::default()
                .with_background(Background::Clutter { density: 1.0 })
                .with_target(target)
                .with_effects(effects)
                .with_seed(i)
                .render()
                .image
        })
        .collect()
}

/// The frames as the detector's views.
pub fn views(frames: &[GrayImage]) -> Vec<GrayView<'_>> {
    frames.iter().map(GrayImage::view).collect()
}
