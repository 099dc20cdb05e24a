//! Criterion benchmark of the pose step alone, on detections of rendered frames: four-circle
//! planar poses (IPPE, both candidates refined, the choice scored) and two-circle poses
//! (centres and ellipses), with and without lens distortion.
//!
//! `cargo bench -p follower-pose --bench pose`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use follower_detector::{Detection, Detector, DetectorConfig, Intrinsics};
use follower_pose::{CameraModel, PoseEstimator, PoseModel};
use follower_scene::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};

/// Detections of the marker at 0.5..2 m, tilted; `at_edge` puts its centre past the right
/// edge so that only two circles are seen.
fn detections(at_edge: bool) -> Vec<Detection> {
    let mut detector = match Detector::new(DetectorConfig::default()) {
        Ok(d) => d,
        Err(e) => panic!("default detector config: {e}"),
    };
    (0..6u64)
        .filter_map(|i| {
            let d = 0.5 + 0.3 * i as f64;
            let bearing = if at_edge {
                (((640.0 + 2.0) - 320.0) / 604.0f64).atan().to_degrees()
            } else {
                -12.0 + 5.0 * i as f64
            };
            let pose = MarkerPose::at(d, bearing, 2.0)
                .yaw(8.0 * i as f64)
                .roll(12.0 * i as f64 - 30.0);
            let target = PlacedTarget::new(Target::marker().with_margin(1.0), pose, 0.096 / 8.0);
            let r = Scene::default()
                .with_background(Background::Clutter { density: 1.0 })
                .with_target(target)
                .with_effects(Effects::typical())
                .with_seed(i)
                .render();
            detector.detect(&r.image.view())
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let k = Intrinsics {
        fx: 604.0,
        fy: 604.0,
        cx: 320.0,
        cy: 240.0,
    };
    for (name, at_edge) in [("four_circles", false), ("two_circles", true)] {
        let dets = detections(at_edge);
        assert!(!dets.is_empty(), "{name}: nothing detected to benchmark");
        for (cam_name, cam) in [
            ("pinhole", CameraModel::pinhole(k)),
            ("distorted", CameraModel::new(k, -0.25, 0.05)),
        ] {
            let est = match PoseEstimator::new(cam, 0.096, PoseModel::Geometric) {
                Ok(e) => e,
                Err(e) => panic!("estimator: {e}"),
            };
            c.bench_function(&format!("pose/{name}/{cam_name}"), |b| {
                b.iter(|| {
                    for d in &dets {
                        black_box(est.estimate(black_box(d), None));
                    }
                })
            });
        }
        eprintln!("pose/{name}: {} detections per iteration", dets.len());
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
