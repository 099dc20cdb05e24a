//! Criterion benchmarks of the Hough backend on rendered 640x480 frames (the marker at
//! 0.5..2.5 m, turned up to 49 degrees, over procedural clutter, half of them with 3 px of
//! motion blur): its candidate finder alone, and the whole detection with it, beside the
//! connected-component detection for comparison.
//!
//! `cargo bench -p follower-detector --bench hough`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use follower_detector::filter::CandidateFilter;
use follower_detector::hough::HoughFinder;
use follower_detector::{Backend, Detector, DetectorConfig, GrayView};
use follower_sim::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};

/// Eight cluttered frames: the marker at 0.5..2.5 m, turned and rolled, some blurred.
fn frames() -> Vec<(usize, usize, Vec<u8>)> {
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
            let r = Scene::default()
                .with_background(Background::Clutter { density: 1.0 })
                .with_target(target)
                .with_effects(effects)
                .with_seed(i)
                .render();
            (r.image.width, r.image.height, r.image.data)
        })
        .collect()
}

fn hough(c: &mut Criterion) {
    let frames = frames();
    let views: Vec<GrayView<'_>> = frames
        .iter()
        .filter_map(|(w, h, d)| GrayView::new(d, *w, *h).ok())
        .collect();
    let cfg = DetectorConfig {
        backend: Backend::Hough,
        ..DetectorConfig::default()
    };
    let filter = CandidateFilter::new(&cfg);
    let mut finder = HoughFinder::default();
    let mut out = Vec::new();
    c.bench_function("hough/candidates 8 frames", |b| {
        b.iter(|| {
            for v in &views {
                out.clear();
                finder.find(black_box(v), &cfg, &filter, &mut out);
            }
            black_box(out.len())
        })
    });
    for (name, cfg) in [
        ("hough/detect 8 frames", cfg),
        ("cc/detect 8 frames", DetectorConfig::default()),
    ] {
        let mut det = Detector::new(cfg).expect("a valid config");
        c.bench_function(name, |b| {
            b.iter(|| {
                let mut found = 0;
                for v in &views {
                    found += usize::from(det.detect(black_box(v)).is_some());
                }
                found
            })
        });
    }
}

criterion_group!(benches, hough);
criterion_main!(benches);
