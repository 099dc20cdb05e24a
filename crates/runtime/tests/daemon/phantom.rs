//! Phantoms and re-acquisition: the daemon acts only on a track the tracker trusts. A
//! detection below `tracking.start_confidence` starts a track only when the next frames
//! confirm it, one far from a live track moves nothing, predictions stop driving the robot
//! `tracking.lost_timeout_s` after the last detection, and the marker coming back after a
//! 1 s occlusion drives the robot on its first frame when confident, on its second (33 ms
//! later at 30 fps) when not.
//!
//! The "phantom" is the marker rendered far to the left at 2.9 m (what a false detection
//! looks like to the tracker: a target somewhere else at another range); which detections
//! count as confident is set through `start_confidence` against the frames' own
//! confidences, so the tests hold whatever number the detector gives.

use follower_runtime::pipeline::Perception;
use follower_runtime::Settings;
use follower_scene::GrayImage;

use crate::support::*;

/// The frame period, ms (30 fps, on the fake clock's whole milliseconds).
const FRAME_MS: u64 = 33;

/// The detector's confidence in `image` (which must hold a detection).
fn confidence(s: &Settings, image: &GrayImage) -> f64 {
    let mut perception = Perception::new(s).expect("perception");
    let look = perception.look(&image.view(), None).expect("a look");
    look.seen.expect("a detection").detection.confidence
}

/// Frame times from `from` (inclusive) to `to` (exclusive), one every `FRAME_MS`.
fn frames(from: u64, to: u64) -> impl Iterator<Item = u64> {
    (from..to).step_by(FRAME_MS as usize)
}

/// The first time at or after `from_ms` the motors were told to drive.
fn first_drive(rig: &Rig, from_ms: f64) -> Option<f64> {
    rig.records(from_ms, 1e9)
        .into_iter()
        .find(|r| !r.is_stop())
        .map(|r| r.t_ms)
}

#[test]
fn a_weak_phantom_never_moves_the_robot_and_a_weak_marker_drives_on_its_confirming_frame() {
    let mut s = settings();
    // No coast and no search turn in this run: lost (after the tracker's lost timeout) is a
    // stop, and what is seen is when the tracker's track drives again.
    s.control.coast_s = 0.0;
    s.control.search_after_s = 30.0;
    let seen = marker(2.0, 0.0);
    let phantom = marker(2.9, -20.0);
    let empty = empty();
    let weakest = confidence(&s, &seen).max(confidence(&s, &phantom));
    assert!(weakest < 1.0, "a confidence below 1 to be above: {weakest}");
    s.tracking.start_confidence = 1.0;

    // 0-400 ms: the phantom in one frame of three, never twice within three frames.
    let mut script = Script::new();
    for (i, t) in frames(0, 400).enumerate() {
        script = script.frames([t], if i % 3 == 0 { &phantom } else { &empty });
    }
    // 400-1000 ms: the marker, every frame.
    let marker_from = 400 + (FRAME_MS - 400 % FRAME_MS) % FRAME_MS;
    script = script.frames(frames(marker_from, 1000), &seen);
    // 1000-1400 ms: the phantom in every other frame, the marker in the others.
    let mut phantoms = 0;
    let mut last_marker = 0;
    for (i, t) in frames(frames(marker_from, 1000).last().unwrap() + FRAME_MS, 1400).enumerate() {
        if i % 2 == 0 {
            phantoms += 1;
            script = script.frames([t], &phantom);
        } else {
            last_marker = t;
            script = script.frames([t], &seen);
        }
    }
    // Then 1 s without the marker, and the marker back where it was.
    let hidden_to = last_marker + 1000;
    script = script.frames(frames(last_marker + FRAME_MS, hidden_to), &empty);
    let back = hidden_to + FRAME_MS;
    script = script.frames(frames(back, back + 300), &seen);

    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(10_000), "the run ends with the script");

    // The flickering phantom never started a track: the motors stayed stopped.
    assert!(
        rig.records(0.0, marker_from as f64)
            .iter()
            .all(|r| r.is_stop()),
        "{:?}",
        rig.records(0.0, marker_from as f64)
    );
    // The weak marker drives from its second frame, the one that confirms it.
    assert_eq!(
        first_drive(&rig, 0.0),
        Some((marker_from + FRAME_MS) as f64)
    );
    // The phantom frames among the marker's moved nothing: straight on towards the
    // marker, never turning towards the phantom on the left.
    let among = rig.records(1000.0, last_marker as f64);
    assert!(
        among
            .iter()
            .all(|r| driving(r) && (r.left - r.right).abs() < 0.05),
        "{among:?}"
    );
    // Predictions drive for the lost timeout after the last detection, then stop.
    let lost_ms = (last_marker + 400) / PERIOD_MS * PERIOD_MS + PERIOD_MS;
    let coasting = rig.records(last_marker as f64, lost_ms as f64);
    assert!(coasting.iter().all(driving), "{coasting:?}");
    let stopped = rig.records(lost_ms as f64, back as f64);
    assert!(
        !stopped.is_empty() && stopped.iter().all(|r| r.is_stop()),
        "{stopped:?}"
    );
    assert_eq!(stopped[0].t_ms, lost_ms as f64, "{stopped:?}");
    // Back after 1 s: driving on the confirming frame, 33 ms after the marker reappeared.
    assert_eq!(
        first_drive(&rig, back as f64),
        Some((back + FRAME_MS) as f64)
    );

    let summary = rig.daemon.summary();
    assert_eq!(summary.rejected_detections, phantoms, "{summary:?}");
    // The flickering phantom's frames, and the first frame of the marker each time.
    let flickers = frames(0, 400).step_by(3).count() as u64;
    assert_eq!(summary.tentative_detections, flickers + 2, "{summary:?}");
    assert!(summary.predicted_frames >= phantoms, "{summary:?}");
}

#[test]
fn a_confident_marker_back_after_a_1_s_occlusion_drives_on_its_first_frame() {
    let mut s = settings();
    // No coast (the robot would drive through the occlusion) and no search: the robot
    // stands once the tracker gives the marker up, and what is seen is when it drives again.
    s.control.coast_s = 0.0;
    s.control.search_after_s = 30.0;
    let seen = marker(2.0, 0.0);
    s.tracking.start_confidence = confidence(&s, &seen);
    let empty = empty();
    let last = frames(0, 500).last().unwrap();
    let back = last + FRAME_MS + 1000;
    let script = Script::new()
        .frames(frames(0, 500), &seen)
        .frames(frames(last + FRAME_MS, back), &empty)
        .frames(frames(back, back + 300), &seen);
    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(10_000));
    assert_eq!(first_drive(&rig, 0.0), Some(0.0));
    let before = rig.records(last as f64 + 400.0 + PERIOD_MS as f64, back as f64);
    assert!(before.iter().all(|r| r.is_stop()), "{before:?}");
    assert_eq!(first_drive(&rig, back as f64 - 1.0), Some(back as f64));
    let summary = rig.daemon.summary();
    assert_eq!(summary.tentative_detections, 0, "{summary:?}");
    assert_eq!(summary.rejected_detections, 0, "{summary:?}");
}
