//! Criterion benchmarks of the detector, stage by stage and whole, on rendered 640x480
//! frames: the marker at several poses over procedural clutter, with and without blur.
//!
//! `cargo bench -p follower-detector --bench stages`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use follower_detector::filter::CandidateFilter;
use follower_detector::label::Labeler;
use follower_detector::morphology::{open3x3_with, OpenBuffers};
use follower_detector::recognize::Recognizer;
use follower_detector::threshold::{BitImage, Thresholder};
use follower_detector::{Detector, DetectorConfig};

mod support;
use support::{frames, views};

fn stages(c: &mut Criterion) {
    let frames = frames();
    let views = views(&frames);
    for (name, cfg) in [
        ("adaptive", DetectorConfig::default()),
        ("seed", DetectorConfig::seed()),
    ] {
        let mut th = Thresholder::default();
        let mut bits = BitImage::default();
        c.bench_function(&format!("threshold/{name}"), |b| {
            b.iter(|| {
                for v in &views {
                    black_box(th.binarize(v, &cfg, &mut bits));
                }
            })
        });
    }
    let cfg = DetectorConfig::default();
    let mut th = Thresholder::default();
    let binary: Vec<BitImage> = views
        .iter()
        .map(|v| {
            let mut bits = BitImage::default();
            th.binarize(v, &cfg, &mut bits);
            bits
        })
        .collect();
    let mut opened = BitImage::default();
    let mut buf = OpenBuffers::default();
    c.bench_function("opening", |b| {
        b.iter(|| {
            for bits in &binary {
                open3x3_with(bits, &mut opened, &mut buf);
                black_box(&opened);
            }
        })
    });
    let opened: Vec<BitImage> = binary
        .iter()
        .map(|bits| {
            let mut o = BitImage::default();
            open3x3_with(bits, &mut o, &mut buf);
            o
        })
        .collect();
    let mut labeler = Labeler::default();
    c.bench_function("labeling", |b| {
        b.iter(|| {
            for o in &opened {
                labeler.label(o);
                black_box(labeler.blobs().len());
            }
        })
    });
    let mut filter = CandidateFilter::new(&cfg);
    let blobs: Vec<_> = opened
        .iter()
        .map(|o| {
            labeler.label(o);
            labeler.blobs().to_vec()
        })
        .collect();
    let mut cands = Vec::new();
    c.bench_function("filters", |b| {
        b.iter(|| {
            for (v, bl) in views.iter().zip(&blobs) {
                cands.clear();
                filter.select(v, bl, None, &mut cands);
                black_box(cands.len());
            }
        })
    });
    let candidates: Vec<Vec<_>> = views
        .iter()
        .zip(&blobs)
        .map(|(v, bl)| {
            let mut c = Vec::new();
            filter.select(v, bl, None, &mut c);
            c
        })
        .collect();
    let mut rec = Recognizer::default();
    c.bench_function("recognition", |b| {
        b.iter(|| {
            for (v, cs) in views.iter().zip(&candidates) {
                black_box(rec.recognize(v, cs, &cfg, None));
            }
        })
    });
}

fn whole(c: &mut Criterion) {
    let frames = frames();
    let views = views(&frames);
    for (name, cfg) in [
        ("adaptive", DetectorConfig::default()),
        ("seed", DetectorConfig::seed()),
    ] {
        let Ok(mut det) = Detector::new(cfg) else {
            return;
        };
        c.bench_function(&format!("detect/{name}/8 frames"), |b| {
            b.iter(|| {
                for v in &views {
                    black_box(det.detect(v));
                }
            })
        });
    }
}

criterion_group!(benches, stages, whole);
criterion_main!(benches);
