//! Criterion benchmarks of the circle classifier per candidate, stage by stage: the feature
//! vector (patch resampling and normalisation), the SVM decisions, the kd-tree k-NN vote,
//! and the whole `is_circle`, over the connected-component candidates of rendered 640x480
//! cluttered frames, with the model shipped in `config/`. Throughput is per candidate.
//!
//! `cargo bench -p follower-detector --bench classifier`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use follower_detector::classifier::{features, Classifier, Model, FEATURES, MAX_SVMS};
use follower_detector::filter::Candidate;
use follower_detector::{Detector, DetectorConfig, GrayView};
use follower_scene::{Background, Effects, GrayImage, MarkerPose, PlacedTarget, Scene, Target};

/// The shipped model.
const MODEL: &[u8] = include_bytes!("../../../config/circle-classifier.bin");

/// Six cluttered frames, the marker in half of them.
fn frames() -> Vec<GrayImage> {
    (0..6u64)
        .map(|i| {
            let mut scene = Scene::default()
                .with_background(Background::Clutter { density: 1.5 })
                .with_effects(Effects::typical())
                .with_seed(100 + i);
            if i % 2 == 0 {
                let pose = MarkerPose::at(0.6 + 0.4 * i as f64, 5.0, 0.0).yaw(20.0);
                scene = scene.with_target(PlacedTarget::new(
                    Target::marker().with_margin(1.0),
                    pose,
                    0.096 / 8.0,
                ));
            }
            scene.render().image
        })
        .collect()
}

fn classifier(c: &mut Criterion) {
    let model = match Model::from_bytes(MODEL) {
        Ok(m) => m,
        Err(e) => panic!("the shipped model does not load: {e}"),
    };
    let clf = Classifier::new(model);
    let frames = frames();
    let views: Vec<GrayView<'_>> = frames.iter().map(GrayImage::view).collect();
    let mut det = Detector::new(DetectorConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let mut cands: Vec<(usize, Candidate)> = Vec::new();
    for (i, v) in views.iter().enumerate() {
        det.detect(v);
        cands.extend(det.candidates().iter().map(|c| (i, *c)));
    }
    let feats: Vec<[f32; FEATURES]> = cands
        .iter()
        .filter_map(|(i, c)| {
            let mut f = [0.0; FEATURES];
            features(&views[*i], c, &mut f).map(|()| f)
        })
        .collect();
    let mut g = c.benchmark_group("classifier");
    g.throughput(Throughput::Elements(cands.len() as u64));
    g.bench_function("features", |b| {
        b.iter(|| {
            let mut f = [0.0; FEATURES];
            for (i, c) in &cands {
                black_box(features(&views[*i], c, &mut f));
            }
        })
    });
    g.bench_function("is_circle", |b| {
        b.iter(|| {
            for (i, c) in &cands {
                black_box(clf.is_circle(&views[*i], c));
            }
        })
    });
    g.throughput(Throughput::Elements(feats.len() as u64));
    g.bench_function("svm_decisions", |b| {
        b.iter(|| {
            let mut d = [0.0; MAX_SVMS];
            for f in &feats {
                clf.decisions(black_box(f), &mut d);
                black_box(&d);
            }
        })
    });
    g.bench_function("svm_and_knn", |b| {
        b.iter(|| {
            for f in &feats {
                black_box(clf.classify_features(black_box(f)));
            }
        })
    });
    g.finish();
    eprintln!(
        "{} candidates in {} frames, model of {} training vectors",
        cands.len(),
        views.len(),
        clf.model().labels.len()
    );
}

criterion_group!(benches, classifier);
criterion_main!(benches);
