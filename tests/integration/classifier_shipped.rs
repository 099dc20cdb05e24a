//! The circle classifier shipped in `config/circle-classifier.bin` on rendered frames: it
//! keeps the marker's circles (every detection survives with the classifier on, with the
//! same circles) and removes false candidates from cluttered marker-free renders, judged
//! by the renderer's truth (the marker's circles, and the round shapes the clutter drew).

use follower_detector::classifier::{Classifier, Model};
use follower_detector::{Detector, DetectorConfig};
use follower_sim::{Background, Effects, MarkerPose, PlacedTarget, Scene, Target};

fn shipped() -> Classifier {
    let model = Model::from_bytes(include_bytes!("../../config/circle-classifier.bin"))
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
        // Every visible marker circle that had a candidate still has one.
        let truth = r.marker().expect("a marker");
        for tc in truth.circles.iter().filter(|c| c.visible) {
            let on = |det: &Detector| {
                det.candidates().iter().any(|c| {
                    (c.center[0] - tc.center_px[0]).hypot(c.center[1] - tc.center_px[1])
                        <= (0.15 * tc.diameter_px).max(1.5)
                })
            };
            plain.detect(&view);
            let before = on(&plain);
            with.detect(&view);
            assert!(!before || on(&with), "scene {i}: circle {:?} lost", tc.role);
        }
    }
}

#[test]
fn the_shipped_model_removes_false_candidates_from_clutter() {
    let (mut plain, mut with) = detectors();
    let (mut before, mut after, mut removed_off_round) = (0, 0, 0);
    for seed in 0..6u64 {
        let scene = Scene::default()
            .with_background(Background::Clutter { density: 2.5 })
            .with_effects(Effects::typical())
            .with_seed(900 + seed);
        let round = scene.background_round_shapes();
        let r = scene.render();
        let view = r.image.view();
        assert!(plain.detect(&view).is_none() && with.detect(&view).is_none());
        plain.detect(&view);
        with.detect(&view);
        let kept = with.candidates().to_vec();
        before += plain.candidates().len();
        after += kept.len();
        // The classifier only removes: whatever it keeps was a candidate before.
        assert!(kept.iter().all(|k| plain.candidates().contains(k)));
        // Removed candidates that lie on none of the round shapes the clutter drew are
        // real non-circles (rectangle corners, ring and line pieces, texture).
        removed_off_round += plain
            .candidates()
            .iter()
            .filter(|c| !kept.contains(c))
            .filter(|c| {
                round.iter().all(|s| {
                    let d = (s.center_px[0] - c.center[0]).hypot(s.center_px[1] - c.center[1]);
                    d > s.semi_axes_px[0].max(2.0)
                })
            })
            .count();
    }
    assert!(before > 0, "the clutter gave no candidates");
    assert!(after < before, "nothing removed: {after} of {before} kept");
    assert!(
        removed_off_round > 0,
        "no removed candidate was a real non-circle ({after} of {before} kept)"
    );
    eprintln!("kept {after} of {before} candidates; {removed_off_round} removed non-circles");
}
