//! The detector is allocation-free in steady state (docs/detector.md): once it has seen a set of
//! frames of one size, detecting on frames of that size again allocates nothing.
//!
//! `follower_scene::alloc_count`'s counting allocator counts the allocations of this thread
//! only. The frames are rendered by `follower-scene` (before any counting starts): the
//! 96 mm marker over clutter, rolled, turned upside down and tilted, and cut by the image
//! edge, and one frame without a marker.

use follower_detector::{Detection, Detector, DetectorConfig, Fit};
use follower_scene::alloc_count::{count_allocations, Counting};
use follower_scene::{Background, Camera, GrayImage, MarkerPose, Scene};

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Side of the printed marker, metres.
const MARKER_M: f64 = 0.096;

/// The distance at which the default camera (fx 604) sees one marker unit as `unit_px`.
fn distance_for(unit_px: f64) -> f64 {
    Camera::default().fx * MARKER_M / 8.0 / unit_px
}

/// A 640 x 480 frame of clutter (density 1) from `seed`, with the marker at `marker` if any.
fn frame(marker: Option<MarkerPose>, seed: u64) -> GrayImage {
    let mut scene = Scene::default()
        .with_background(Background::Clutter { density: 1.0 })
        .with_seed(seed);
    if let Some(pose) = marker {
        scene = scene.with_marker(pose, MARKER_M);
    }
    scene.render().image
}

/// The test frames: three markers in view (one rolled, one turned upside down and tilted 40
/// degrees, one with its centre on the left edge so that only TR and BR are in view) and one
/// frame without a marker.
fn frames() -> Vec<GrayImage> {
    // The bearing whose ray meets the left edge (u = 0) of the default camera.
    let cam = Camera::default();
    let left_edge_deg = (-cam.cx / cam.fx).atan().to_degrees();
    vec![
        frame(
            Some(MarkerPose::at(distance_for(10.0), -6.0, 4.0).roll(20.0)),
            1,
        ),
        frame(
            Some(
                MarkerPose::at(distance_for(7.0), 12.0, -12.0)
                    .yaw(40.0)
                    .roll(190.0),
            ),
            2,
        ),
        frame(
            Some(MarkerPose::at(distance_for(9.0), left_edge_deg, 0.0)),
            3,
        ),
        frame(None, 4),
    ]
}

fn detect_all(d: &mut Detector, frames: &[GrayImage], out: &mut [Option<Detection>]) {
    for (f, o) in frames.iter().zip(out.iter_mut()) {
        *o = d.detect(&f.view());
    }
}

fn assert_steady_state_allocates_nothing(config: DetectorConfig, name: &str) {
    let frames = frames();
    let mut d = Detector::new(config).expect("a valid config");
    let mut warm = [None; 4];
    // The first pass does allocate (the buffers grow), which the counter must see.
    let first = count_allocations(|| detect_all(&mut d, &frames, &mut warm));
    assert!(first > 0, "{name}: no allocation counted while warming up");
    detect_all(&mut d, &frames, &mut warm);
    let mut again = [None; 4];
    let n = count_allocations(|| {
        for _ in 0..3 {
            detect_all(&mut d, &frames, &mut again);
        }
    });
    assert_eq!(
        n, 0,
        "{name}: {n} allocations in 3 passes over 4 warmed-up frames"
    );
    assert_eq!(again, warm, "{name}: the answers changed");
}

/// One test (the counter is global, so two counting tests must not run at once).
#[test]
fn steady_state_detection_allocates_nothing() {
    let _one_at_a_time = COUNTING.lock().unwrap_or_else(|e| e.into_inner());
    // The counter works: a Vec allocates once.
    let n = count_allocations(|| {
        let v: Vec<u8> = Vec::with_capacity(64);
        std::hint::black_box(&v);
    });
    assert_eq!(n, 1, "the counting allocator does not count");

    // The frames are what they should be for the default detector: the two whole markers
    // are found with four circles and the marker-free frame gives nothing, so the count
    // covers the whole pipeline, recognition included; the cut marker is found by its two
    // circles in view, through the recogniser's image-edge paths.
    let frames = frames();
    let mut d = Detector::new(DetectorConfig::default()).expect("the default config");
    let mut got = [None; 4];
    detect_all(&mut d, &frames, &mut got);
    for (i, g) in got.iter().take(2).enumerate() {
        assert_eq!(g.map(|g| g.count()), Some(4), "frame {i}: {g:?}");
    }
    assert!(got[3].is_none(), "marker-free frame: {:?}", got[3]);
    assert_eq!(
        got[2].map(|g| g.fit),
        Some(Fit::TwoCircles),
        "cut frame: {:?}",
        got[2]
    );

    assert_steady_state_allocates_nothing(DetectorConfig::default(), "default");
    assert_steady_state_allocates_nothing(DetectorConfig::seed(), "seed");
}

/// Held by each counting test: the counter is one global sum over the threads that count,
/// so two tests must not count at once.
static COUNTING: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The Hough backend too: its pyramid, gradients, edge buckets, votes and histograms are
/// reused.
#[test]
fn hough_steady_state_detection_allocates_nothing() {
    let _one_at_a_time = COUNTING.lock().unwrap_or_else(|e| e.into_inner());
    let config = DetectorConfig {
        backend: follower_detector::Backend::Hough,
        ..DetectorConfig::default()
    };
    assert_steady_state_allocates_nothing(config, "hough");
}

/// With the circle classifier on (the model shipped in `config/`), steady state allocates
/// nothing either: the feature vector, the SVM decisions and the kd-tree search use fixed
/// arrays, and recognition's per-candidate verdicts have grown while warming up.
#[test]
fn steady_state_with_the_classifier_allocates_nothing() {
    let _one_at_a_time = COUNTING.lock().unwrap_or_else(|e| e.into_inner());
    use follower_detector::classifier::{Classifier, Model};
    let model = Model::from_bytes(include_bytes!("../../../config/circle-classifier.bin"))
        .expect("the shipped model loads");
    let frames = frames();
    let mut plain = Detector::new(DetectorConfig::default()).expect("the default config");
    let mut d = Detector::new(DetectorConfig::default()).expect("the default config");
    d.set_classifier(Some(Classifier::new(model)));
    let (mut without, mut warm) = ([None; 4], [None; 4]);
    detect_all(&mut plain, &frames, &mut without);
    let first = count_allocations(|| detect_all(&mut d, &frames, &mut warm));
    assert!(first > 0, "no allocation counted while warming up");
    // The classifier keeps the markers these frames hold.
    assert_eq!(
        warm.map(|g| g.map(|g| g.count())),
        without.map(|g| g.map(|g| g.count()))
    );
    detect_all(&mut d, &frames, &mut warm);
    // The classifier was asked: recognition judged candidates of the frames.
    let mut judged = 0;
    for f in &frames {
        d.detect(&f.view());
        judged += d.stats().judged;
    }
    assert!(judged > 0, "the classifier judged no candidate");
    let mut again = [None; 4];
    let n = count_allocations(|| {
        for _ in 0..3 {
            detect_all(&mut d, &frames, &mut again);
        }
    });
    assert_eq!(n, 0, "{n} allocations in 3 passes with the classifier on");
    assert_eq!(again, warm, "the answers changed");
}
