//! The pose step allocates nothing: estimating the pose of detections (four circles, two
//! circles at the image edge), with and without lens distortion and with the thesis' table
//! model, makes no heap allocation on the calling thread.

use follower_detector::{Detection, Detector, DetectorConfig, Intrinsics};
use follower_pose::{BearingTable, CameraModel, PoseEstimator, PoseModel, ThesisModel};
use follower_scene::alloc_count::{count_allocations, Counting};
use follower_scene::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};

#[global_allocator]
static GLOBAL: Counting = Counting;

fn detections() -> Vec<Detection> {
    let mut detector = Detector::new(DetectorConfig::default()).unwrap();
    let edge = ((642.0 - 320.0) / 604.0f64).atan().to_degrees();
    [
        (0.6, 5.0, 20.0, 15.0),
        (1.2, -10.0, 35.0, -20.0),
        (0.7, edge, 0.0, 0.0),
    ]
    .iter()
    .enumerate()
    .filter_map(|(i, &(d, bearing, yaw, roll))| {
        let pose = MarkerPose::at(d, bearing, 0.0).yaw(yaw).roll(roll);
        let target = PlacedTarget::new(Target::marker().with_margin(1.0), pose, 0.012);
        let r = Scene::default()
            .with_background(Background::Clutter { density: 1.0 })
            .with_target(target)
            .with_effects(Effects::typical())
            .with_seed(i as u64)
            .render();
        detector.detect(&r.image.view())
    })
    .collect()
}

#[test]
fn estimating_a_pose_allocates_nothing() {
    let dets = detections();
    assert_eq!(dets.len(), 3, "every scene is detected");
    assert!(
        dets.iter().any(|d| d.count() == 2),
        "one view has two circles"
    );
    let k = Intrinsics {
        fx: 604.0,
        fy: 604.0,
        cx: 320.0,
        cy: 240.0,
    };
    let table = BearingTable::new(vec![[-300.0, -26.0], [0.0, 0.0], [300.0, 26.0]]).unwrap();
    let estimators = [
        PoseEstimator::new(CameraModel::pinhole(k), 0.096, PoseModel::Geometric).unwrap(),
        PoseEstimator::new(
            CameraModel::new(k, -0.25, 0.05),
            0.096,
            PoseModel::Geometric,
        )
        .unwrap(),
        PoseEstimator::new(
            CameraModel::pinhole(k),
            0.096,
            PoseModel::Thesis(ThesisModel {
                k_px_m: 21.77,
                bearing_table: Some(table),
            }),
        )
        .unwrap(),
    ];
    let mut sum = 0.0;
    let n = count_allocations(|| {
        for est in &estimators {
            let mut previous = None;
            for d in &dets {
                let e = est.estimate(d, previous.as_ref());
                previous = e.pose;
                sum += e.distance_m;
            }
        }
    });
    assert!(sum.is_finite() && sum > 0.0);
    assert_eq!(n, 0, "the pose step allocated {n} times");
}
