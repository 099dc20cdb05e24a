//! Criterion benchmarks of the Hough backend on rendered 640x480 frames (the marker at
//! 0.5..2.5 m, turned up to 49 degrees, over procedural clutter, half of them with 3 px of
//! motion blur): its candidate finder alone, and the whole detection with it, beside the
//! connected-component detection for comparison.
//!
//! `cargo bench -p follower-detector --bench hough`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use follower_detector::filter::CandidateFilter;
use follower_detector::hough::HoughFinder;
use follower_detector::{Backend, Detector, DetectorConfig};

mod support;
use support::{frames, views};

fn hough(c: &mut Criterion) {
    let frames = frames();
    let views = views(&frames);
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
