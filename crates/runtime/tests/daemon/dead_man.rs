//! The guard's dead-man: commands stop coming (the control loop hangs), the motors stop
//! `motors.timeout_ms` (250 ms) after the last command, in simulated time, while the camera
//! still sees the marker; a fresh command moves them again.

use crate::support::*;

#[test]
fn a_hung_control_loop_is_stopped_by_the_dead_man_after_its_timeout() {
    let s = settings();
    let ahead = marker(2.0, 0.0);
    let script = Script::new().frames((0..=3000).step_by(100), &ahead);
    let mut rig = Rig::new(&s, script);
    assert!(rig.run_until(1000));
    assert!(
        rig.log.records()[1..].iter().all(driving),
        "{:?}",
        rig.log.records()
    );
    // The last command goes out at 1 s (the frame then, and the tick); then nothing.
    rig.daemon.pause_control(true);
    let commands = rig.daemon.summary().commands;
    assert!(rig.run_until(2000));
    assert_eq!(
        rig.daemon.summary().commands,
        commands,
        "no command while hung"
    );
    let timeout = s.motors.timeout_ms as f64;
    let r = rig.records(1000.5, 2000.0);
    assert_eq!(r.len(), 1, "{r:?}");
    assert!(r[0].is_stop());
    assert_eq!(r[0].t_ms, 1000.0 + timeout, "{r:?}");
    // Frames kept coming with the marker in view meanwhile: the stop is the dead-man's.
    assert!(rig.daemon.summary().detections > 11);
    // The loop comes back: the next tick drives again (the dead-man does not latch).
    rig.daemon.pause_control(false);
    assert!(rig.run_until(2000));
    let r = rig.records(2000.0, 2001.0);
    assert!(r.first().is_some_and(driving), "{r:?}");
}
