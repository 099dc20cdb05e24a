//! The classifier model loader (`follower_detector::classifier::model::Model::from_bytes`):
//! the input is the model file; an accepted model builds its k-d tree, classifies feature
//! vectors (all zeros, from the file's own first weights, extreme values) and judges the
//! candidates of a rendered frame inside the detector.
#![no_main]

use follower_detector::classifier::model::Model;
use follower_detector::classifier::{Classifier, FEATURES};
use follower_detector::{Detector, DetectorConfig, GrayView};
use follower_fuzz::rendered_frames;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(model) = Model::from_bytes(data) else {
        return;
    };
    let classifier = Classifier::new(model);
    let mut f = [0.0f32; FEATURES];
    let _ = classifier.classify_features(&f);
    for (fi, w) in f.iter_mut().zip(&classifier.model().weights) {
        *fi = *w;
    }
    let votes = classifier.circle_votes(&f);
    assert!(votes <= classifier.model().k);
    let _ = classifier.classify_features(&[f32::MAX; FEATURES]);
    let _ = classifier.classify_features(&[-1e30; FEATURES]);
    let Ok(mut detector) = Detector::new(DetectorConfig::default()) else {
        return;
    };
    detector.set_classifier(Some(classifier));
    let frame = &rendered_frames()[1];
    if let Ok(view) = GrayView::new(&frame.data, frame.width, frame.height) {
        let _ = detector.detect(&view);
    }
});
