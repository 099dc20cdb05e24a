//! The circle classifier shipped in `config/circle-classifier.bin` on rendered frames: it
//! keeps the marker's circles (every detection survives with the classifier on, with the
//! same circles, and recognition had it judge candidates) and removes false candidates
//! from cluttered marker-free renders, judged by the renderer's truth (the marker's
//! circles, and the round shapes the clutter drew).

use follower_detector::classifier::{Classifier, Model};
use follower_detector::{Detector, DetectorConfig, Role};
use follower_scene::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};

fn shipped() -> Classifier {
    let model = Model::from_bytes(include_bytes!("../../../../config/circle-classifier.bin"))
        .expect("the shipped model loads");
    Classifier::new(model)
}

fn detectors() -> (Detector, Detector) {
    let plain = Detector::new(DetectorConfig::default()).expect("default config");
    let mut with = Detector::new(DetectorConfig::default()).expect("default config");
    with.set_classifier(Some(shipped()));
    (plain, with)
}

#[test]
fn the_shipped_model_keeps_the_markers_circles() {
    let (mut plain, mut with) = detectors();
    for (i, (d, yaw, roll, blur)) in [
        (0.6, 0.0, 0.0, 0.0),
        (1.0, 35.0, 40.0, 0.0),
        (1.6, -50.0, -120.0, 4.0),
        (0.8, 20.0, 170.0, 8.0),
        (2.2, 10.0, 60.0, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut effects = Effects::typical();
        if blur > 0.0 {
            effects = effects.motion_blur(blur, 30.0);
        }
        let r = Scene::default()
            .with_background(Background::Clutter { density: 1.0 })
            .with_effects(effects)
            .with_seed(500 + i as u64)
            .with_target(PlacedTarget::new(
                Target::marker().with_margin(1.0),
                MarkerPose::at(d, 5.0, 0.0).yaw(yaw).roll(roll),
                0.096 / 8.0,
            ))
            .render();
        let view = r.image.view();
        let a = plain.detect(&view).expect("found without the classifier");
        let b = with.detect(&view);
        assert_eq!(b.map(|b| b.count()), Some(a.count()), "scene {i}: {b:?}");
        let b = b.expect("found with the classifier");
        // The same circles, and recognition asked the classifier about the ones it used.
        for role in Role::ALL {
            let (ca, cb) = (a.circle(role), b.circle(role));
            assert_eq!(ca.is_some(), cb.is_some(), "scene {i}: {role:?}");
            if let (Some(ca), Some(cb)) = (ca, cb) {
                let d = (ca.center[0] - cb.center[0]).hypot(ca.center[1] - cb.center[1]);
                assert!(d < 1e-9, "scene {i}: {role:?} moved {d} px");
            }
        }
        assert_eq!(with.candidates(), plain.candidates(), "scene {i}");
        assert!(with.stats().judged >= 2, "scene {i}: {:?}", with.stats());
        assert!(plain.verdicts().iter().all(Option::is_none));
        // No visible marker circle's candidate was judged a non-circle.
        let truth = r.marker().expect("a marker");
        for tc in truth.circles.iter().filter(|c| c.visible) {
            for (c, v) in with.candidates().iter().zip(with.verdicts()) {
                let on = (c.center[0] - tc.center_px[0]).hypot(c.center[1] - tc.center_px[1])
                    <= (0.15 * tc.diameter_px).max(1.5);
                assert!(
                    !on || *v != Some(false),
                    "scene {i}: circle {:?} rejected",
                    tc.role
                );
            }
        }
    }
}

#[test]
fn the_shipped_model_removes_false_candidates_from_clutter() {
    let (mut plain, mut with) = detectors();
    let classifier = shipped();
    let (mut before, mut removed, mut removed_off_round) = (0, 0, 0);
    for seed in 0..6u64 {
        let scene = Scene::default()
            .with_background(Background::Clutter { density: 2.5 })
            .with_effects(Effects::typical())
            .with_seed(900 + seed);
        let round = scene.background_round_shapes();
        let r = scene.render();
        let view = r.image.view();
        assert!(plain.detect(&view).is_none() && with.detect(&view).is_none());
        // In the detector, every verdict is the classifier's on that candidate.
        for (c, v) in with.candidates().iter().zip(with.verdicts()) {
            if let Some(v) = v {
                assert_eq!(*v, classifier.is_circle(&view, c));
            }
        }
        before += plain.candidates().len();
        for c in plain.candidates() {
            if classifier.is_circle(&view, c) {
                continue;
            }
            removed += 1;
            // Removed candidates that lie on none of the round shapes the clutter drew are
            // real non-circles (rectangle corners, ring and line pieces, texture).
            let off_round = round.iter().all(|s| {
                let d = (s.center_px[0] - c.center[0]).hypot(s.center_px[1] - c.center[1]);
                d > s.semi_axes_px[0].max(2.0)
            });
            removed_off_round += usize::from(off_round);
        }
    }
    assert!(before > 0, "the clutter gave no candidates");
    assert!(removed > 0, "nothing removed of {before}");
    assert!(
        removed_off_round > 0,
        "no removed candidate was a real non-circle ({removed} of {before} removed)"
    );
    eprintln!("removed {removed} of {before} candidates; {removed_off_round} off the round shapes");
}
