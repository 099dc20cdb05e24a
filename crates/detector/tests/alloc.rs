//! The detector is allocation-free in steady state (design.md): once it has seen a set of
//! frames of one size, detecting on frames of that size again allocates nothing.
//!
//! `follower_scene::alloc_count`'s counting allocator counts the allocations of this thread
//! only. The frames are drawn here (the scene renderer would hand over its own copy of the
//! detector's types, since `follower-sim` depends on this crate): the marker's white
//! square with its four discs at design.md's geometry, through an affine map (rotated, and
//! squeezed as a tilt would), over a grey background with random dark blobs; one frame cuts
//! the marker by the image edge and one holds no marker.

use follower_detector::marker::CIRCLES;
use follower_detector::{Detection, Detector, DetectorConfig, Fit, GrayView};
use follower_scene::alloc_count::{count_allocations, Counting};

#[global_allocator]
static GLOBAL: Counting = Counting;

const W: usize = 640;
const H: usize = 480;

/// Where the marker goes: pixel of its top-left corner, pixels per unit, roll (radians,
/// clockwise) and the squeeze of its x axis (cos of a tilt).
#[derive(Clone, Copy)]
struct Placement {
    origin: [f64; 2],
    unit_px: f64,
    roll: f64,
    squeeze: f64,
}

impl Placement {
    /// Marker units of pixel position `p` (the inverse of the affine map).
    fn units_of(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.roll.sin_cos();
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        // Forward: p = origin + unit * R(roll) * diag(squeeze, 1) * u.
        let (rx, ry) = (c * dx + s * dy, -s * dx + c * dy);
        [rx / (self.unit_px * self.squeeze), ry / self.unit_px]
    }
}

/// SplitMix64 for the blobs.
fn mix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A frame: grey background (level 120) with 25 random dark blobs from `seed`, then the
/// marker (paper 220, ink 25, 4 x 4 supersampled) if placed.
fn frame(marker: Option<Placement>, seed: u64) -> Vec<u8> {
    let mut img = vec![120u8; W * H];
    let mut s = seed;
    for _ in 0..25 {
        let cx = (mix(&mut s) % W as u64) as f64;
        let cy = (mix(&mut s) % H as u64) as f64;
        let r = 2.0 + (mix(&mut s) % 14) as f64;
        let level = (mix(&mut s) % 70) as u8;
        for y in (cy - r).max(0.0) as usize..((cy + r + 1.0) as usize).min(H) {
            for x in (cx - r).max(0.0) as usize..((cx + r + 1.0) as usize).min(W) {
                if (x as f64 - cx).powi(2) + (y as f64 - cy).powi(2) <= r * r {
                    img[y * W + x] = level;
                }
            }
        }
    }
    let Some(m) = marker else {
        return img;
    };
    for y in 0..H {
        for x in 0..W {
            let mut sum = 0.0;
            let mut on_paper = false;
            for sy in 0..4 {
                for sx in 0..4 {
                    let p = [
                        x as f64 - 0.375 + 0.25 * f64::from(sx),
                        y as f64 - 0.375 + 0.25 * f64::from(sy),
                    ];
                    let [u, v] = m.units_of(p);
                    if !((0.0..=8.0).contains(&u) && (0.0..=8.0).contains(&v)) {
                        sum += f64::from(img[y * W + x]);
                        continue;
                    }
                    on_paper = true;
                    let ink = CIRCLES.iter().any(|c| {
                        (u - c.center[0]).powi(2) + (v - c.center[1]).powi(2)
                            <= (c.diameter / 2.0).powi(2)
                    });
                    sum += if ink { 25.0 } else { 220.0 };
                }
            }
            if on_paper {
                img[y * W + x] = (sum / 16.0).round() as u8;
            }
        }
    }
    img
}

/// The test frames: three markers in view (one rolled, one turned upside down and squeezed
/// as by a 40-degree tilt, one cut by the left edge so that only TR and BR are in view) and
/// one frame without a marker.
fn frames() -> Vec<Vec<u8>> {
    let deg = std::f64::consts::PI / 180.0;
    vec![
        frame(
            Some(Placement {
                origin: [250.0, 150.0],
                unit_px: 10.0,
                roll: 20.0 * deg,
                squeeze: 1.0,
            }),
            1,
        ),
        frame(
            Some(Placement {
                origin: [450.0, 400.0],
                unit_px: 7.0,
                roll: 190.0 * deg,
                squeeze: (40.0 * deg).cos(),
            }),
            2,
        ),
        frame(
            Some(Placement {
                origin: [-36.0, 200.0],
                unit_px: 9.0,
                roll: 0.0,
                squeeze: 1.0,
            }),
            3,
        ),
        frame(None, 4),
    ]
}

fn detect_all(d: &mut Detector, frames: &[Vec<u8>], out: &mut [Option<Detection>]) {
    for (f, o) in frames.iter().zip(out.iter_mut()) {
        let view = GrayView::new(f, W, H).expect("a 640x480 buffer");
        *o = d.detect(&view);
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
        d.detect(&GrayView::new(f, W, H).expect("a 640x480 buffer"));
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
