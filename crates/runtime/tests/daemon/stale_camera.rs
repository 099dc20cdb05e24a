//! The stale-camera stop: with no frame for three frame periods (as measured; 1 / 30 s
//! nominal, `capture.fps`, until three intervals are in; at most `tracking.lost_timeout_s`)
//! the command is a stop whatever the control law says.

use crate::support::*;

/// Frames without the marker: the controller is lost from the start and searches (a turn
/// to the right, the default side) from `control.search_after_s` on. The camera goes quiet
/// after the frame at 2 s: the search turn stops at the first control tick more than three
/// frame periods (0.3 s at these 10 fps frames) later, not before, although the control law would go on searching for 15 s; the next
/// frame (at 6 s) brings the search back.
#[test]
fn no_frame_for_the_frame_timeout_stops_a_search_turn() {
    let mut s = settings();
    s.control.search_after_s = 0.5;
    let empty = empty();
    let script = Script::new()
        .frames((0..=2000).step_by(100), &empty)
        .frames([6000], &empty);
    let mut rig = Rig::new(&s, script);
    assert!(rig.run_until(5000));
    let duty = turning_right_duty(&s);
    // Ticks every 40 ms: the search starts at the first tick at or after 0.5 s (0.52 s); the
    // last frame is at 2 s, so the camera is stale at the first tick after 2.3 s (2.32 s).
    let r = rig.log.records();
    let times: Vec<f64> = r.iter().map(|x| x.t_ms).collect();
    assert_eq!(times, [0.0, 520.0, 2320.0], "{r:?}");
    assert!(r[0].is_stop());
    assert!(turning_right(&r[1], duty), "{:?}", r[1]);
    assert!(r[2].is_stop());
    // The frame at 6 s: the camera is back, the control law is still searching.
    assert!(!rig.run_until(7000), "the run ends with the script");
    let r = rig.records(2321.0, 1e9);
    assert!(turning_right(&r[0], duty) && r[0].t_ms == 6000.0, "{r:?}");
    assert!(r.last().is_some_and(|x| x.is_stop()), "ends stopped: {r:?}");
}

/// The camera never delivers: the start counts as the last frame, and nothing but stops is
/// written.
#[test]
fn a_camera_that_never_delivers_never_moves_the_motors() {
    let mut s = settings();
    s.control.search_after_s = 0.1;
    let script = Script::new().frames([3000], &empty());
    let mut rig = Rig::new(&s, script);
    assert!(rig.run_until(2900));
    let r = rig.log.records();
    // The search would start at 0.12 s, but the camera is stale from the first tick after
    // three nominal frame periods (0.1 s): 0.12 s too. Only the initial stop is written.
    let times: Vec<f64> = r.iter().map(|x| x.t_ms).collect();
    assert_eq!(times, [0.0], "{r:?}");
    assert_eq!(rig.daemon.summary().camera_stalls, 1);
}

fn turning_right_duty(s: &follower_runtime::Settings) -> f64 {
    turn_duty(s.control.search_rad_s)
}
