//! Lost, search, stop: the marker leaves the view (frames keep coming). The tracker keeps
//! predicting for `tracking.lost_timeout_s` (0.4 s) after the last detection; then the
//! controller stops (lost), turns towards where the marker was last seen after
//! `control.search_after_s`, and gives up `control.search_max_s` later.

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
    // estimate lasts 0.4 s, so the first tick without one is at 1.44 s.
    let follow = rig.records(0.5, 1440.0);
    assert!(
        !follow.is_empty() && follow.iter().all(|r| r.left > 0.3),
        "{follow:?}"
    );
    // Then: lost (stop) at 1.44 s, searching from 1.44 + 1.0 s, given up at 1.44 + 3.0 s; the
    // same duty is not written twice, and the run's final stop is already written.
    let r = rig.records(1440.0, 1e9);
    let times: Vec<f64> = r.iter().map(|x| x.t_ms).collect();
    assert_eq!(times, [1440.0, 2440.0, 4440.0], "{r:?}");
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
