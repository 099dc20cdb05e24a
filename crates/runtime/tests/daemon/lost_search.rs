//! Lost, search, stop: the marker leaves the view (frames keep coming). The tracker keeps
//! predicting for `tracking.lost_timeout_s` (0.4 s) after the last detection and the control
//! law coasts on up to `control.coast_s` (1.5 s) after it; then the controller stops (lost),
//! turns towards where the marker was last seen `control.search_after_s` later, and gives up
//! `control.search_max_s` after that.
use crate::support::*;

#[test]
fn the_marker_leaves_the_view_lost_then_search_then_stop() {
    let mut s = settings();
    s.control.search_after_s = 1.0;
    s.control.search_max_s = 2.0;
    // Slightly right of centre: the search turns right.
    let seen = marker(2.0, 5.0);
    let empty = empty();
    let script = Script::new()
        .frames((0..=1000).step_by(100), &seen)
        .frames((1100..=6000).step_by(100), &empty);
    let mut rig = Rig::new(&s, script);
    assert!(!rig.run_until(10_000), "the run ends with the script");
    // Following until the target is lost: the last detection is at 1 s, the tracker's
    // estimate lasts 0.4 s and the control law's coast on its dead reckoning up to
    // `control.coast_s` (1.5 s) after the detection, so the first tick without either is at
    // 2.52 s. Coasting, the robot drives straight on.
    let follow = rig.records(0.5, 2520.0);
    assert!(
        !follow.is_empty() && follow.iter().all(|r| r.left > 0.3),
        "{follow:?}"
    );
    let coast = rig.records(1500.0, 2520.0);
    assert!(
        coast.iter().all(|r| r.left == r.right),
        "straight on: {coast:?}"
    );
    // Then: lost (stop) at 2.52 s, searching from 2.52 + 1.0 s, given up at 2.52 + 3.0 s; the
    // same duty is not written twice, and the run's final stop is already written.
    let r = rig.records(2520.0, 1e9);
    let times: Vec<f64> = r.iter().map(|x| x.t_ms).collect();
    assert_eq!(times, [2520.0, 3520.0, 5520.0], "{r:?}");
    assert!(r[0].is_stop());
    assert!(
        turning_right(&r[1], turn_duty(s.control.search_rad_s)),
        "{:?}",
        r[1]
    );
    assert!(r[2].is_stop());
    let summary = rig.daemon.summary();
    assert_eq!(
        (summary.frames, summary.detections),
        (61, 11),
        "{summary:?}"
    );
    assert_eq!(summary.ended_by, "end of recording");
}
